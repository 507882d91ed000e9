#!/usr/bin/env bash
# fetch_backport_mesa.sh [DEST]  (DEST defaults to <repo>/build/mesa-backport)
#
# What: fetches Mesa's lavapipe (libvulkan_lvp.so) from Debian bookworm-backports (25.x)
# and unpacks it into DEST, next to the system's lavapipe (bookworm: 22.3.6), which stays
# untouched. Why: to test offnet on a second, much newer software Vulkan driver (Vulkan 1.4,
# more features) without root, without touching the system's driver, apt sources or state.
#
# How: a private apt configuration under DEST/.apt (own sources list, lists and cache;
# nothing in /etc/apt or /var/lib/apt changes), `apt-get download`, `dpkg -x`; then
# DEST/lvp_icd.json with an absolute library_path, and DEST/env.sh that exports it.
# Only packages lavapipe needs are fetched: the 25.0.7 backport is built against bookworm's
# own LLVM 15 and uses only libdrm symbols bookworm's libdrm 2.4.114 has (its Depends on
# libdrm >= 2.4.121 is for radv & co.), so `ldd -r` resolves everything against the system
# and mesa-vulkan-drivers alone (~11 MB) is enough. If a later backport needs newer
# libraries, the unmet Depends are fetched too and env.sh then also sets LD_LIBRARY_PATH.
#
# Use:   . DEST/env.sh   (or VK_ICD_FILENAMES=DEST/lvp_icd.json offnet ...)
# Check: OFFNET_VALIDATE=1 VK_ICD_FILENAMES=DEST/lvp_icd.json build/offnet validate --size 64x64
# (scripts/portability.sh runs the whole report on both drivers and compares them.)
# Re-running when done only prints the result. Offline: fails at `apt-get update`.
set -euo pipefail

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
dest=$(realpath -m "${1:-$repo/build/mesa-backport}")
mirror=${MESA_BPO_MIRROR:-http://deb.debian.org/debian}
libdir=$dest/usr/lib/$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo "$(uname -m)-linux-gnu")
lvp=$libdir/libvulkan_lvp.so
icd=$dest/lvp_icd.json
stamp=$dest/.fetched # the summary of a finished fetch; its presence makes re-runs quick
sys_icd=/usr/share/vulkan/icd.d/lvp_icd.$(uname -m).json
apt_dir=$dest/.apt
apt_opts=(-o "Dir::Etc::SourceList=$apt_dir/sources.list" -o Dir::Etc::SourceParts=/dev/null
  -o "Dir::State::Lists=$apt_dir/lists" -o "Dir::Cache=$apt_dir/cache"
  -o APT::Sandbox::User=root -o Acquire::Languages=none -o APT::Update::Error-Mode=any)

die() { echo "fetch_backport_mesa: error: $*" >&2; exit 1; }

# Unresolved libraries or symbols of the extracted driver, as ldd -r sees them (empty: loads).
unresolved() { ldd -r "$lvp" 2>&1 | grep -E 'not found|undefined symbol' || true; }

mb() { awk -v b="$1" 'BEGIN { printf "%.2f", b / 1e6 }'; }

# Downloads the given packages from bookworm-backports into .apt/debs, unpacks them into DEST.
fetch() {
  (cd "$apt_dir/debs" && apt-get "${apt_opts[@]}" -qq download "${@/%//bookworm-backports}") \
    || die "apt-get download $* failed"
  for p in "$@"; do
    debs=("$apt_dir/debs/${p}"_*.deb)
    dpkg -x "${debs[0]}" "$dest"
    printf '  %-22s %-20s %6s MB\n' "$p" "$(dpkg-deb -f "${debs[0]}" Version)" \
      "$(mb "$(stat -c %s "${debs[0]}")")" >>"$stamp.tmp"
  done
}

if [[ ! -f $stamp || ! -f $icd || ! -f $lvp ]]; then
  command -v apt-get >/dev/null || die "needs apt-get and dpkg-deb (Debian)"
  [[ ! -d $dest || -d $apt_dir || -z $(ls -A "$dest") ]] || die "$dest is not empty and not ours"
  rm -rf "${dest:?}/usr" "$apt_dir" "$stamp" && mkdir -p "$apt_dir/lists/partial" "$apt_dir/cache/archives/partial" "$apt_dir/debs"
  echo "deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] $mirror bookworm-backports main" \
    >"$apt_dir/sources.list"
  echo "fetch_backport_mesa: downloading: apt-get update, bookworm-backports, private apt state in $apt_dir"
  log=$(apt-get "${apt_opts[@]}" -q update 2>&1) \
    || die "could not fetch the bookworm-backports index from $mirror (no network?):"$'\n'"$log"
  sed -n 's/^Fetched \([^ ]* [^ ]*\).*/  (apt index: \1)/p' <<<"$log" >"$stamp.tmp"
  fetch mesa-vulkan-drivers
  [[ -f $lvp ]] || die "no libvulkan_lvp.so in the downloaded mesa-vulkan-drivers"
  ld_path=
  if [[ -n $(unresolved) ]]; then # needs newer libraries than the system's: fetch the unmet Depends
    extra=()
    debs=("$apt_dir"/debs/mesa-vulkan-drivers_*.deb)
    IFS=, read -ra deps <<<"$(dpkg-deb -f "${debs[0]}" Depends)"
    for d in "${deps[@]}"; do # "name (op version) | alt": the first alternative
      d=${d%%|*} && name=$(awk '{print $1}' <<<"$d") && name=${name%%:*}
      want=$(sed -n 's/.*(\(.*\)).*/\1/p' <<<"$d")
      have=$(dpkg-query -W -f='${Version}' "$name" 2>/dev/null || true)
      if [[ -z $have ]] || { [[ -n $want ]] && ! dpkg --compare-versions "$have" "${want% *}" "${want#* }"; }; then
        extra+=("$name")
      fi
    done
    if [[ ${#extra[@]} -gt 0 ]]; then fetch "${extra[@]}"; fi
    ld_path=$libdir
    problems=$(LD_LIBRARY_PATH=$ld_path unresolved)
    [[ -z $problems ]] || die "libvulkan_lvp.so still does not load: $problems"
  fi
  sed "s|\"library_path\": *\"[^\"]*\"|\"library_path\": \"$lvp\"|" \
    "$dest/usr/share/vulkan/icd.d/lvp_icd.json" >"$icd"
  { echo "# source me: selects the bookworm-backports lavapipe in $dest"
    echo "export VK_ICD_FILENAMES=$icd"
    [[ -z $ld_path ]] || echo "export LD_LIBRARY_PATH=$ld_path\${LD_LIBRARY_PATH:+:\$LD_LIBRARY_PATH}"
  } >"$dest/env.sh"
  total=$(du -cb "$apt_dir"/debs/*.deb | tail -1 | cut -f1)
  printf '  %-43s %6s MB\n' "total .deb download" "$(mb "$total")" >>"$stamp.tmp"
  rm -rf "$apt_dir/lists" "$apt_dir/cache" # the index is only needed for this fetch
  mv "$stamp.tmp" "$stamp"
fi

echo "fetch_backport_mesa: packages from bookworm-backports, unpacked into $dest:"
cat "$stamp"
echo "select it with:  . $dest/env.sh   which sets:"
sed -n 's/^export /  /p' "$dest/env.sh"
offnet=$repo/build/offnet
if [[ -x $offnet ]]; then
  echo "--- system lavapipe ($sys_icd):"
  VK_ICD_FILENAMES=$sys_icd "$offnet" devices
  echo "--- backport lavapipe ($icd):"
  # shellcheck source=/dev/null
  out=$(. "$dest/env.sh" && "$offnet" devices) || die "offnet devices failed with the new driver"
  echo "$out"
  debs=("$apt_dir"/debs/mesa-vulkan-drivers_*.deb)
  version=$(dpkg-deb -f "${debs[0]}" Version)
  grep -qF "Mesa ${version%%-*}" <<<"$out" || die "the new driver does not report Mesa ${version%%-*}"
else
  echo "($offnet not built: skipping the driver identity check)"
fi
