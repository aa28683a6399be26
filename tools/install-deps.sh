#!/usr/bin/env bash
# Installs every Debian 12 package deepref needs to build, test and demo.
# Idempotent: packages already present are skipped; runs apt-get only when
# something is missing. Works as root or through sudo.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config ccache clang-tidy
  libembree-dev libopenexr-dev zlib1g-dev libtinygltf-dev libglm-dev libosd-dev
  libgtest-dev libtbb-dev nlohmann-json3-dev libpng-dev libcli11-dev libopenvdb-dev
  openexr openimageio-tools embree-tools time
  pybind11-dev python3-dev python3-pybind11 python3-numpy python3-pytest python3-matplotlib
  chromium python3 python3-websocket
  clang libclang-rt-14-dev
  slurm-wlm munge
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  sudo=()
elif command -v sudo >/dev/null 2>&1; then
  sudo=(sudo)
else
  echo "install-deps: error: need root or sudo to install: ${missing[*]}" >&2
  exit 1
fi

echo "install-deps: installing ${missing[*]}"
"${sudo[@]}" apt-get update -qq
DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
echo "install-deps: done"
