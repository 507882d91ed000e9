#!/usr/bin/python3
"""Runs the hostile-input cases that make_cases.py wrote and checks, for each one:

  - no signal (a crash, or a signal the tool does not handle) and no timeout;
  - the exit code is one of the case's (1 bad data / I/O, 2 usage error; 0 for controls and
    valid files; 130 / 143 after SIGINT / SIGTERM);
  - stderr names the file or flag (stderr_has, stderr_regex) and has none of the messages of an
    unhandled exception (internal error, std::bad_alloc, basic_string::..., filesystem error);
  - nothing is left behind: the case's `absent` paths do not exist, its `empty` folders hold no
    file, and every file left in the case's scratch folder is complete and has a final name
    (.png/.npy/.json/.safetensors that parse completely; anything else is a leftover);
  - peak RSS stays under the case's cap: max(512 MB, 50 x the size of the input files of its
    command line) unless the case says otherwise. A watchdog reads VmRSS from /proc every 10 ms and
    kills the process once it exceeds the cap; the peak is getrusage's ru_maxrss of the process.
    RLIMIT_AS is set as well, far above the cap (--as-limit-gb, default 12 GiB), as a backstop only:
    Vulkan on lavapipe works under it (measured: `net` and `infer` at 64x64 run under 1 GiB), but a
    low RLIMIT_AS would turn ballooning into a tidy bad_alloc and hide it. An AddressSanitizer build
    (detected from the binary) gets no RLIMIT_AS and 4x the caps (shadow memory, quarantine).

Each case runs in its own empty scratch folder (also its working directory), with stdin from
/dev/null; signal cases run one at a time after the others. A run whose binary is being rebuilt
(exec fails, or exit 127 "error while loading shared libraries") is retried for up to 2 minutes.

Prints one line per case (PASS/FAIL/SKIP, id, class, exit code, peak RSS, reason) and a summary
per class; exits 1 if any case failed.

Usage: run_cases.py [--cases DIR] [--binary BIN] [--filter REGEX] [--list] [--json REPORT]
                    [--jobs N] [--timeout S] [--no-kill] [--keep]
"""
import argparse
import json
import os
import re
import resource
import shutil
import signal
import struct
import subprocess
import sys
import threading
import time
import zlib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MB = 1024 * 1024

# Messages of an exception nobody turned into a clear error.
# And internal names (issue 33): a helper's namespace, a shader dispatch, a device buffer's name,
# pybind11's bare cast message; a message speaks of the user's files, flags and limits.
FORBIDDEN_STDERR = [r"internal error", r"std::bad_alloc", r"bad_alloc", r"basic_string", r"filesystem error",
                    r"terminate called", r"Assertion .* failed", r"vector::_M", r"stoi|stoll|stod\b",
                    r"AddressSanitizer", r"runtime error:",
                    r"\b(ref|gpu|vk|detail|blocks|torch_io|json|python)::", r"dispatch of '",
                    r"\bframe\.(keys|sparse|owner|dense|normals|triangles|points|sn|rgb)\b", r"Unable to cast"]


# ---------------------------------------------------------------------------------------------
# Completeness of output files
# ---------------------------------------------------------------------------------------------

def check_png(data):
    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "not a PNG signature"
    pos, idat, ihdr, seen_end = 8, [], None, False
    while pos < len(data):
        if pos + 8 > len(data):
            return "cut inside a chunk header at byte %d" % pos
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if pos + 12 + n > len(data):
            return "chunk %r cut (needs %d bytes, file has %d)" % (kind, pos + 12 + n, len(data))
        body = data[pos + 8:pos + 8 + n]
        crc = struct.unpack(">I", data[pos + 8 + n:pos + 12 + n])[0]
        if zlib.crc32(kind + body) & 0xFFFFFFFF != crc:
            return "bad CRC in chunk %r" % kind
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        pos += 12 + n
        if kind == b"IEND":
            seen_end = True
            break
    if not seen_end:
        return "no IEND chunk (truncated)"
    if pos != len(data):
        return "%d bytes after IEND" % (len(data) - pos)
    if ihdr is None:
        return "no IHDR"
    w, h, depth, ctype, _, _, interlace = ihdr
    try:
        raw = zlib.decompress(b"".join(idat))
    except zlib.error as e:
        return "image data does not inflate (%s)" % e
    if interlace == 0:
        channels = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}.get(ctype, 1)
        row = 1 + (w * channels * depth + 7) // 8
        if len(raw) != row * h:
            return "image data is %d bytes, %dx%d needs %d" % (len(raw), w, h, row * h)
    return None


def check_npy(data):
    if not data.startswith(b"\x93NUMPY") or len(data) < 10:
        return "not a .npy"
    major = data[6]
    if major == 1:
        hlen, start = struct.unpack("<H", data[8:10])[0], 10
    else:
        hlen, start = struct.unpack("<I", data[8:12])[0], 12
    header = data[start:start + hlen].decode("latin-1")
    m = re.search(r"'shape':\s*\(([^)]*)\)", header)
    d = re.search(r"'descr':\s*'([<>|]?)([a-z])(\d+)'", header)
    if not m or not d or not header.endswith("\n"):
        return "header incomplete"
    n = 1
    for x in m.group(1).split(","):
        if x.strip():
            n *= int(x)
    want = start + hlen + n * int(d.group(3))
    if len(data) != want:
        return "%d bytes, header says %d" % (len(data), want)
    return None


def check_json(data):
    try:
        json.loads(data.decode("utf-8"))
    except Exception as e:
        return "not complete JSON (%s)" % str(e)[:60]
    return None


def check_safetensors(data):
    if len(data) < 8:
        return "shorter than 8 bytes"
    n = struct.unpack("<Q", data[:8])[0]
    if 8 + n > len(data):
        return "header cut"
    try:
        h = json.loads(data[8:8 + n])
    except Exception:
        return "header not JSON"
    end = max([v["data_offsets"][1] for k, v in h.items() if k != "__metadata__"] or [0])
    if 8 + n + end != len(data):
        return "%d bytes, header says %d" % (len(data), 8 + n + end)
    return None


CHECKERS = {".png": check_png, ".npy": check_npy, ".json": check_json, ".safetensors": check_safetensors}


def incomplete_files(folder):
    """[(path, why)] for every file under folder that is partial or not under a final name."""
    bad = []
    for root, dirs, files in os.walk(folder):
        for name in files:
            p = Path(root) / name
            if p.is_symlink() or not p.is_file():
                continue
            check = CHECKERS.get(p.suffix.lower())
            if check is None:
                bad.append((p, "leftover file with no final name (temporary?)"))
                continue
            try:
                why = check(p.read_bytes())
            except Exception as e:  # a checker bug must not pass a file
                why = "unreadable (%s)" % e
            if why:
                bad.append((p, "partial: " + why))
    return bad


def files_under(folder):
    return [Path(r) / f for r, _, fs in os.walk(folder) for f in fs]


# ---------------------------------------------------------------------------------------------
# Running one case
# ---------------------------------------------------------------------------------------------

class Subst:
    def __init__(self, values):
        self.values = values

    def text(self, s):
        for k, v in self.values.items():
            s = s.replace("{" + k + "}", v)
        return s

    def regex(self, s):
        for k, v in self.values.items():
            s = s.replace("{" + k + "}", re.escape(v))
        return s


def input_bytes(argv):
    """Size of the files (and folders' files) named on the command line, the binary excluded."""
    total = 0
    for a in argv[1:]:
        if not a.startswith("/") or a.startswith(("/dev/", "/proc/")):
            continue
        p = Path(a)
        try:
            if p.is_file():
                total += p.stat().st_size
            elif p.is_dir():
                total += sum(f.stat().st_size for f in files_under(p) if f.is_file())
        except OSError:
            pass
    return total


def read_status(pid, key):
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError):
        pass
    return None


def proc_state(pid):
    try:
        with open("/proc/%d/stat" % pid) as f:
            return f.read().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "gone"


def signal_caught(pid, signum):
    """Whether the process has a handler for signum (SigCgt of /proc/PID/status)."""
    try:
        with open("/proc/%d/status" % pid) as f:
            for line in f:
                if line.startswith("SigCgt:"):
                    return bool(int(line.split()[1], 16) >> (signum - 1) & 1)
    except (OSError, ValueError):
        pass
    return False


def run_process(argv, env, timeout, cap_bytes, kill_on_cap, as_limit, fsize_limit, stdout_to, sig_spec, subst, cwd):
    """-> dict(status, code, signal, rss, killed_rss, timed_out, stdout, stderr, sig_sent, sig_late)."""
    def preexec():
        if as_limit:
            resource.setrlimit(resource.RLIMIT_AS, (as_limit, as_limit))
        if fsize_limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize_limit, fsize_limit))
        os.setpgrp()

    out_f = open(stdout_to, "wb") if stdout_to else subprocess.PIPE
    for attempt in range(60):  # the binary may be missing or half-written while it is rebuilt
        try:
            start = time.time()
            p = subprocess.Popen(argv, stdout=out_f, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, env=env,
                                 preexec_fn=preexec, cwd=cwd)
            break
        except (PermissionError, FileNotFoundError, OSError) as e:
            if attempt == 59 or getattr(e, "filename", None) != argv[0]:
                raise
            time.sleep(2)
    if stdout_to:
        out_f.close()
    res = dict(stdout=b"", stderr=b"", killed_rss=None, timed_out=False, sig_sent=None, sig_late=False,
               watch_hwm=0)
    done = threading.Event()
    out_lines = []
    out_event = threading.Condition()

    def read_stream(stream, key):
        chunks = []
        for chunk in iter(lambda: stream.read1(65536) if hasattr(stream, "read1") else stream.read(65536), b""):
            chunks.append(chunk)
            # Triggers watch both streams: progress lines go to stderr, results to stdout.
            with out_event:
                out_lines.append(chunk)
                out_event.notify_all()
            if sum(len(c) for c in chunks) > 4 * MB:  # keep the last part only
                chunks = [b"".join(chunks)[-2 * MB:]]
        res[key] = b"".join(chunks)

    threads = [threading.Thread(target=read_stream, args=(p.stderr, "stderr"), daemon=True)]
    if not stdout_to:
        threads.append(threading.Thread(target=read_stream, args=(p.stdout, "stdout"), daemon=True))
    for t in threads:
        t.start()

    def kill(why):
        try:
            os.killpg(p.pid, signal.SIGKILL)
        except OSError:
            pass

    def watchdog():
        while not done.wait(0.01):
            rss = read_status(p.pid, "VmRSS")
            hwm = read_status(p.pid, "VmHWM")
            if hwm:
                res["watch_hwm"] = max(res["watch_hwm"], hwm)
            if rss is not None and rss > cap_bytes and kill_on_cap and res["killed_rss"] is None:
                res["killed_rss"] = rss
                kill("rss")
            if time.time() - start > timeout and not res["timed_out"]:
                res["timed_out"] = True
                kill("timeout")

    def signaller():
        trig = sig_spec["trigger"]
        signum = getattr(signal, sig_spec["name"])
        if "caught" in trig:
            # past start-up: the tool has installed its handler (or gave no sign of it in N s)
            t_end = time.time() + trig["caught"]
            while not done.is_set() and time.time() < t_end and not signal_caught(p.pid, signum):
                time.sleep(0.002)
        if "delay" in trig:
            if done.wait(trig["delay"]):
                res["sig_late"] = True
                return
        elif "file_under" in trig:
            folder = subst.text(trig["file_under"])
            while not done.is_set():
                if os.path.isdir(folder) and files_under(folder):
                    break
                time.sleep(0.001)
        elif "output" in trig:
            rx = re.compile(trig["output"].encode())
            with out_event:
                while not done.is_set() and not rx.search(b"".join(out_lines)):
                    out_event.wait(0.05)
        if done.is_set() or proc_state(p.pid) in ("Z", "X", "gone"):
            res["sig_late"] = True
            return
        try:
            os.kill(p.pid, signum)
            res["sig_sent"] = round(time.time() - start, 3)
        except OSError:
            res["sig_late"] = True

    helpers = [threading.Thread(target=watchdog, daemon=True)]
    if sig_spec:
        helpers.append(threading.Thread(target=signaller, daemon=True))
    for t in helpers:
        t.start()
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = status  # Popen must not wait again
    done.set()
    for t in threads + helpers:
        t.join(5)
    res["wall"] = time.time() - start
    res["rss"] = ru.ru_maxrss * 1024
    if os.WIFSIGNALED(status):
        res["signal"] = os.WTERMSIG(status)
        res["code"] = None
    else:
        res["signal"] = None
        res["code"] = os.WEXITSTATUS(status)
    return res


def run_case(case, opts):
    cid = case["id"]
    if case.get("skip"):
        return dict(id=cid, cls=case["class"], result="SKIP", reason=case["skip"], code=None, rss_mb=None, wall=0)
    scratch = Path(opts.scratch) / re.sub(r"[^A-Za-z0-9_.-]", "_", cid)
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True)
    subst = Subst({"bin": opts.binary, "cases": str(opts.cases), "scratch": str(scratch), "repo": str(REPO)})
    argv = [subst.text(a) for a in case["argv"]]
    env = dict(os.environ)
    for k, v in case.get("env", {}).items():
        if v is None:  # null: unset it (a case that must run outside some environment)
            env.pop(k, None)
        else:
            env[k] = subst.text(v)
    inp = input_bytes(argv)
    cap = case.get("rss_cap_mb")
    cap_bytes = int(cap * MB) if cap else max(512 * MB, 50 * inp)
    if opts.asan:
        cap_bytes *= 4
    as_limit = max(int(opts.as_limit_gb * 1024 * MB), 4 * cap_bytes) if opts.as_limit_gb else 0
    timeout = min(case.get("timeout", opts.timeout), opts.timeout)
    attempts = 3 if case.get("signal") else 1
    attempt = 0
    while True:
        r = run_process(argv, env, timeout, cap_bytes, not opts.no_kill, as_limit, case.get("fsize_limit"),
                        subst.text(case["stdout_to"]) if case.get("stdout_to") else None, case.get("signal"), subst,
                        str(scratch))
        attempt += 1
        # The binary's shared library is being rebuilt: wait and run again.
        relink = r["code"] == 127 and b"error while loading shared libraries" in r["stderr"]
        late = case.get("signal") and r["sig_late"]
        if not ((relink and attempt < 60) or (late and attempt < 3)):
            break
        time.sleep(2 if relink else 0)
        shutil.rmtree(scratch)
        scratch.mkdir(parents=True)
    stderr = r["stderr"].decode("utf-8", "replace")
    stdout = r["stdout"].decode("utf-8", "replace")
    rss = max(r["rss"], r["watch_hwm"])
    reasons = []
    code_s = "sig %s" % signal.Signals(r["signal"]).name if r["signal"] else str(r["code"])
    if r["timed_out"]:
        reasons.append("timed out after %.0f s" % timeout)
    elif r["killed_rss"] is not None:
        reasons.append("RSS %.0f MB exceeded the cap %.0f MB: killed" % (r["killed_rss"] / MB, cap_bytes / MB))
    elif case.get("signal") and r["sig_late"]:
        reasons.append("the run ended before %s could be sent (exit %s): the case's trigger came too late" %
                       (case["signal"]["name"], code_s))
    elif (case.get("signal") and "exit_within_s" in case["signal"] and r.get("sig_sent") is not None and
          r["wall"] - r["sig_sent"] > case["signal"]["exit_within_s"]):
        reasons.append("exited %.1f s after %s, more than the case's %.1f s" %
                       (r["wall"] - r["sig_sent"], case["signal"]["name"], case["signal"]["exit_within_s"]))
    elif r["signal"] is not None:
        name = signal.Signals(r["signal"]).name
        if case.get("signal") and name == case["signal"]["name"]:
            reasons.append("killed by %s (not handled: expected exit %s)" % (name, "/".join(map(str, case["expect_exit"]))))
        else:
            reasons.append("killed by signal %s" % name)
    elif r["code"] not in case["expect_exit"]:
        reasons.append("exit %s, expected %s" % (r["code"], "/".join(map(str, case["expect_exit"]))))
    if rss > cap_bytes and r["killed_rss"] is None:
        reasons.append("peak RSS %.0f MB over the cap %.0f MB" % (rss / MB, cap_bytes / MB))
    for rx in FORBIDDEN_STDERR:
        m = re.search(rx, stderr)
        if m:
            reasons.append("stderr shows an unhandled exception (%r)" % m.group(0))
            break
    crashed = r["timed_out"] or r["killed_rss"] is not None or r["signal"] is not None
    if not crashed and r["code"] != 0:
        for lit in case.get("stderr_has", []):
            lit = subst.text(lit)
            if lit not in stderr:
                reasons.append("stderr does not name %r" % lit)
        for rx in case.get("stderr_regex", []):
            if not re.search(subst.regex(rx), stderr):
                reasons.append("stderr does not match /%s/" % rx)
    # A usage error (exit 2) must come before any work; an I/O error (exit 1) may come later.
    usage = r["code"] == 2 or case["expect_exit"] == [2]
    for rx in case.get("stdout_not_regex", []) if usage else []:
        m = re.search(subst.regex(rx), stdout)
        if m:
            reasons.append("ran before failing (stdout has %r)" % m.group(0))
            break
    for pth in case.get("absent", []):
        pth = subst.text(pth)
        if os.path.lexists(pth):
            reasons.append("left behind: %s" % os.path.relpath(pth, scratch) if pth.startswith(str(scratch)) else pth)
    for d in case.get("empty", []):
        d = subst.text(d)
        if os.path.isdir(d) and files_under(d):
            reasons.append("left %d file(s) in %s" % (len(files_under(d)), os.path.relpath(d, scratch)))
    for pth in case.get("cleanup", []):  # outside the scratch folder: only our own unique names
        pth = subst.text(pth)
        if "offnet_hostile" in pth and os.path.lexists(pth):
            shutil.rmtree(pth) if os.path.isdir(pth) and not os.path.islink(pth) else os.unlink(pth)
    for f, why in incomplete_files(scratch)[:3]:
        reasons.append("%s: %s" % (os.path.relpath(f, scratch), why))
    for f in case.get("expect_files", []):
        f = subst.text(f)
        if not os.path.isfile(f):
            reasons.append("expected output missing: %s" % os.path.relpath(f, scratch))
    result = "FAIL" if reasons else "PASS"
    first_err = next((l for l in stderr.splitlines() if l.strip()), "")
    out = dict(id=cid, cls=case["class"], result=result, code=r["code"], signal=r["signal"] and
               signal.Signals(r["signal"]).name, code_s=code_s, rss_mb=round(rss / MB, 1),
               cap_mb=round(cap_bytes / MB), wall=round(r["wall"], 2), reason="; ".join(reasons),
               stderr_first=first_err[:300], sig_sent=r["sig_sent"], argv=argv)
    if not opts.keep:
        shutil.rmtree(scratch, ignore_errors=True)
    return out


# ---------------------------------------------------------------------------------------------

def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=None, help="folder with cases.json (default: ./hostile_cases)")
    ap.add_argument("--generate", action="store_true", help="first run make_cases.py into the --cases folder")
    ap.add_argument("--binary", default=str(REPO / "build" / "offnet"), help="the offnet CLI")
    ap.add_argument("--filter", default=None, help="only the cases whose id or class matches this regex")
    ap.add_argument("--list", action="store_true", help="list the cases and exit")
    ap.add_argument("--json", default=None, help="write machine-readable results here")
    ap.add_argument("--jobs", type=int, default=2, help="cases run at the same time (signal cases run alone)")
    ap.add_argument("--timeout", type=float, default=120, help="per-case timeout in seconds (default 120)")
    ap.add_argument("--scratch", default=None, help="scratch root (default: CASES/../hostile_scratch)")
    ap.add_argument("--as-limit-gb", type=float, default=12, help="RLIMIT_AS backstop in GiB (default 12)")
    ap.add_argument("--no-kill", action="store_true", help="measure peak RSS without killing at the cap")
    ap.add_argument("--keep", action="store_true", help="keep every case's scratch folder (default: removed)")
    opts = ap.parse_args()
    opts.cases = Path(opts.cases or "hostile_cases").resolve()
    if opts.generate:
        t = time.time()
        subprocess.run([sys.executable, str(Path(__file__).with_name("make_cases.py")), "--out", str(opts.cases)],
                       check=True)
        print("run_cases: cases generated in %.1f s" % (time.time() - t))
    spec = json.loads((opts.cases / "cases.json").read_text())
    cases = spec["cases"]
    if opts.filter:
        rx = re.compile(opts.filter)
        cases = [c for c in cases if rx.search(c["id"]) or rx.search(c["class"])]
    if opts.list:
        for c in cases:
            print("%-48s %-14s exit %-8s %s" % (c["id"], c["class"], "/".join(map(str, c["expect_exit"])),
                                                c.get("note", "")))
        print("%d cases" % len(cases))
        return 0
    opts.binary = str(Path(opts.binary).resolve())
    for _ in range(30):  # the binary may be rebuilt right now
        if os.access(opts.binary, os.X_OK):
            break
        time.sleep(2)
    else:
        print("run_cases: %s is not an executable" % opts.binary)
        return 1
    # An ASan build reserves terabytes of address space and needs ~3x the memory: no RLIMIT_AS, caps x4.
    with open(opts.binary, "rb") as f:
        opts.asan = b"__asan_init" in f.read()
    if opts.asan:
        opts.as_limit_gb = 0
        print("run_cases: %s is built with AddressSanitizer: no RLIMIT_AS, RSS caps x4" % opts.binary)
    opts.scratch = Path(opts.scratch or opts.cases.parent / "hostile_scratch").resolve()
    opts.scratch.mkdir(parents=True, exist_ok=True)

    t0 = time.time()
    results = {}
    lock = threading.Lock()

    def one(c):
        r = run_case(c, opts)
        with lock:
            results[c["id"]] = r
            print("%-4s %-48s %-14s exit %-10s rss %7s MB %6.1fs  %s" % (
                r["result"], r["id"], r["cls"], r.get("code_s", "-"),
                "-" if r["rss_mb"] is None else "%.0f" % r["rss_mb"], r["wall"], r["reason"]), flush=True)
        return r

    parallel = [c for c in cases if not c.get("signal")]
    serial = [c for c in cases if c.get("signal")]
    with ThreadPoolExecutor(max_workers=max(1, opts.jobs)) as ex:
        list(ex.map(one, parallel))
    for c in serial:
        one(c)
    elapsed = time.time() - t0

    ordered = [results[c["id"]] for c in cases]
    per_class = {}
    for r in ordered:
        d = per_class.setdefault(r["cls"], {"PASS": 0, "FAIL": 0, "SKIP": 0})
        d[r["result"]] += 1
    print("\nsummary (%.0f s, binary %s):" % (elapsed, opts.binary))
    print("  %-16s %5s %5s %5s" % ("class", "pass", "fail", "skip"))
    for k in sorted(per_class):
        d = per_class[k]
        print("  %-16s %5d %5d %5d" % (k, d["PASS"], d["FAIL"], d["SKIP"]))
    tot = {k: sum(d[k] for d in per_class.values()) for k in ("PASS", "FAIL", "SKIP")}
    print("  %-16s %5d %5d %5d" % ("total", tot["PASS"], tot["FAIL"], tot["SKIP"]))
    if opts.json:
        with open(opts.json, "w") as f:
            json.dump({"binary": opts.binary, "elapsed_s": round(elapsed, 1), "summary": per_class,
                       "results": ordered}, f, indent=1)
    return 1 if tot["FAIL"] else 0


if __name__ == "__main__":
    sys.exit(main())
