#!/usr/bin/env bash
# The whole set-up and the whole test suite: installs missing Debian packages,
# builds, and runs every CTest test. Extra arguments go to ctest, e.g.
#   tools/test.sh -L unit          (only the unit tests)
#   tools/test.sh -R SubpixelMask  (tests whose name matches)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DEEPREF_BUILD_DIR:-$root/build}"
"$root/tools/install-deps.sh"
"$root/tools/build.sh"
cd "$build"
ctest --output-on-failure -j "$(nproc)" "$@"
