#!/usr/bin/env bash
# Configures and builds deepref (Release, Ninja) into build/ (or $DEEPREF_BUILD_DIR).
# Used by demo.sh and test.sh; run it alone after editing code. Uses ccache
# when it is installed (install-deps.sh installs it). Then writes the OpenVDB
# grids the shipped scenes read (scenes/make_vdbs.sh; generated, not committed),
# so every scene in scenes/ renders after a build.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DEEPREF_BUILD_DIR:-$root/build}"
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
cmake --build "$build" -j "$(nproc)"
"$root/scenes/make_vdbs.sh" "$build/tools/deepref" >/dev/null
