#!/usr/bin/env bash
# The whole set-up and the whole test suite: installs missing Debian packages,
# builds, and runs every CTest test; then (docs/robustness.md, "In CI") the suite
# again built with clang's AddressSanitizer + UBSan (tools/sanitize.sh,
# build-asan/) and each libFuzzer target, from the same build, for
# DEEPREF_CI_FUZZ_SECONDS (default 20) on its seed corpus (tools/fuzz.sh).
# Prints the time of each stage. DEEPREF_TEST_SANITIZE=0 leaves the sanitizer
# and fuzz stages out.
# Extra arguments go to ctest and run only the normal suite, e.g.
#   tools/test.sh -L unit          (only the unit tests)
#   tools/test.sh -R SubpixelMask  (tests whose name matches)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DEEPREF_BUILD_DIR:-$root/build}"
start=$(date +%s)
"$root/tools/install-deps.sh"
"$root/tools/build.sh"
(cd "$build" && ctest --output-on-failure -j "$(nproc)" "$@")
normal=$(date +%s)
echo "test: build and suite $((normal - start)) s"
if [ $# -gt 0 ] || [ "${DEEPREF_TEST_SANITIZE:-1}" = 0 ]; then exit 0; fi

# Under ASan+UBSan every test runs but these, which cannot or need not:
#   browser  headless Chromium driving `deepref explore` (a browser's timing, not our memory)
#   farm     a one-node Slurm cluster (daemons as root, minutes of set-up)
#   install  installs and builds a consumer project (packaging, no new code paths)
#   python   the module is loaded by a python3 that is not built with ASan (needs LD_PRELOAD)
#   lint, arch  static checks of the sources, the same for any build
"$root/tools/sanitize.sh" -LE '^(browser|farm|install|python|lint|arch)$'
sanitized=$(date +%s)
seconds="${DEEPREF_CI_FUZZ_SECONDS:-20}"
# A fixed seed: CI mutates the same way every run, so a CI failure is a regression, not luck.
for target in deep_exr gltf settings vdb; do "$root/tools/fuzz.sh" "$target" "$seconds" -seed=1; done
fuzzed=$(date +%s)
echo "test: suite $((normal - start)) s, sanitizer build and suite $((sanitized - normal)) s," \
  "fuzzing $((fuzzed - sanitized)) s, total $((fuzzed - start)) s"
