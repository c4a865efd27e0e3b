#!/usr/bin/env bash
# Installs the Debian packages capwatch needs that are missing on this machine (apt-get only).
set -euo pipefail
packages=(
  cmake ninja-build g++ pkg-config git
  libeigen3-dev libboost-program-options-dev libboost-system-dev libboost-dev
  libfcl-dev libccd-dev libbullet-dev libhwy-dev
  liburdfdom-dev libassimp-dev nlohmann-json3-dev
  libgtest-dev libbenchmark-dev gcovr clang libfuzzer-14-dev
  python3 python3-matplotlib python3-numpy
  libjs-three chromium python3-pil
  python3-dev pybind11-dev python3-venv python3-pip python3-setuptools python3-wheel
  python3-pytest python3-dask python3-distributed
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "capwatch: installing ${missing[*]}" >&2
  sudo_cmd=()
  [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
fi
