#!/usr/bin/env bash
# Stops the one-node Slurm cluster that start_local_cluster.sh started: slurmd, slurmctld and
# munged, each by the pid in its pid file under the scratch folder (so daemons started any other
# way are never touched). Jobs of this cluster still queued or running are cancelled first.
#
# usage: scripts/cluster/stop_local_cluster.sh [SCRATCH_DIR]      (default /tmp/offnet-slurm)
# Safe to run when nothing is running. The scratch folder (state, logs, key) is kept.
set -euo pipefail

DIR="${1:-/tmp/offnet-slurm}"
if [ ! -d "$DIR/run" ]; then
  echo "stop_local_cluster: nothing to stop ($DIR/run does not exist)"
  exit 0
fi

stop() {  # stop NAME...: TERM the pids in run/NAME.pid together, wait up to 15 s, then KILL
  local name pidfile pid pids=() names=()
  for name in "$@"; do
    pidfile="$DIR/run/$name.pid"
    if [ ! -s "$pidfile" ]; then
      echo "stop_local_cluster: $name not running (no $pidfile)"
      continue
    fi
    pid="$(cat "$pidfile")"
    # A stale pid file may name a reused pid: only signal the daemon the file is about.
    if ! kill -0 "$pid" 2>/dev/null || ! grep -qa "$name" "/proc/$pid/cmdline" 2>/dev/null; then
      echo "stop_local_cluster: $name not running (stale pid $pid in $pidfile)"
      rm -f "$pidfile"
      continue
    fi
    kill -TERM "$pid"
    pids+=("$pid") names+=("$name")
  done
  # Each daemon takes about 2 s to notice TERM; waiting for them together saves that per daemon.
  local i alive
  for _ in $(seq 150); do
    alive=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" -eq 0 ] && break
    sleep 0.1
  done
  for i in "${!pids[@]}"; do
    if kill -0 "${pids[$i]}" 2>/dev/null; then
      echo "stop_local_cluster: ${names[$i]} (pid ${pids[$i]}) ignored TERM for 15 s, killing it" >&2
      kill -KILL "${pids[$i]}" 2>/dev/null || true
    fi
    rm -f "$DIR/run/${names[$i]}.pid"
    echo "stop_local_cluster: stopped ${names[$i]} (pid ${pids[$i]})"
  done
}

# Cancel this cluster's jobs first: slurmstepd processes would outlive slurmd otherwise.
if [ -s "$DIR/run/slurmctld.pid" ] && kill -0 "$(cat "$DIR/run/slurmctld.pid")" 2>/dev/null &&
  [ -f "$DIR/slurm.conf" ]; then
  jobs="$(SLURM_CONF="$DIR/slurm.conf" squeue -h -o '%F' 2>/dev/null | sort -u || true)"
  if [ -n "$jobs" ]; then
    echo "stop_local_cluster: cancelling jobs ${jobs//$'\n'/ }"
    # shellcheck disable=SC2086  # one job id a word (%F: an array's id, so all its tasks go)
    SLURM_CONF="$DIR/slurm.conf" scancel $jobs || true
    for _ in $(seq 20); do
      [ -z "$(SLURM_CONF="$DIR/slurm.conf" squeue -h -t R,CG -o '%A' 2>/dev/null)" ] && break
      sleep 0.5
    done
  fi
fi

# The Slurm daemons first (together), munged last: they authenticate through it until they exit.
stop slurmd slurmctld
stop munged
