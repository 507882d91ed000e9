#!/usr/bin/env bash
# Installs every Debian 12 package that offnet-vk's build, tests and demo need. Idempotent and
# quiet when everything is already there. Run as root (or with sudo available).
set -euo pipefail
PACKAGES=(
  build-essential cmake pkg-config git
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools glslang-tools
  libeigen3-dev libopencv-dev libgtest-dev libzip-dev libqhull-dev
  clang-14 libclang-rt-14-dev  # libFuzzer + sanitizers for scripts/ci/fuzz.sh
  clang-format-14 clang-tidy-14  # scripts/ci/lint.sh
  python3 python3-numpy python3-torch python3-scipy python3-opencv
  nlohmann-json3-dev  # JSON reports and records
  libyaml-cpp-dev  # ROS camera_info YAML
  parallel slurm-wlm munge  # tests/cluster: the GNU parallel recipe and a one-node Slurm cluster
  python3-dev pybind11-dev python3-pybind11 python3-pytest  # the Python package (python/) and its tests
  python3-pip python3-setuptools python3-build python3-venv mypy  # pip install ., the wheel, the stubs
  help2man  # the man page, made from --help
  file  # CPack's dpkg-shlibdeps step finds the package's ELF files with it
  chromium  # tests/test_portability.cpp renders the portability report page headless
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then exit 0; fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
# Package scripts must not start daemons (slurmctld, slurmd and munged would start with no
# configuration, fail, and fail the install on a machine without systemd; tests/cluster starts
# its own): a policy-rc.d that forbids it for the length of the install, as Docker images ship.
if [ ! -e /usr/sbin/policy-rc.d ]; then
  printf '#!/bin/sh\n# offnet-vk scripts/setup.sh: no daemon starts during the install\nexit 101\n' |
    $SUDO tee /usr/sbin/policy-rc.d >/dev/null
  $SUDO chmod 755 /usr/sbin/policy-rc.d
  trap '$SUDO rm -f /usr/sbin/policy-rc.d' EXIT
fi
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
