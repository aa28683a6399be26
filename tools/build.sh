#!/usr/bin/env bash
# Configures and builds deepref (Release, Ninja) into build/ (or $DEEPREF_BUILD_DIR).
# Used by demo.sh and test.sh; run it alone after editing code.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DEEPREF_BUILD_DIR:-$root/build}"
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "$(nproc)"
