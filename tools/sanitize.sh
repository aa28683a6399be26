#!/usr/bin/env bash
# Builds the whole suite, and the libFuzzer targets, with clang's AddressSanitizer
# and UndefinedBehaviorSanitizer in build-asan/ (or $DEEPREF_SANITIZE_BUILD_DIR;
# tools/sanitized-build.sh says how) and runs the suite; any sanitizer report
# fails its test. Extra arguments go to ctest (e.g. -L unit). Prints the build and
# run times. tools/test.sh (and so CI) runs it after the normal suite, then
# tools/fuzz.sh on each target in the same folder.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck source=tools/sanitized-build.sh
source "$root/tools/sanitized-build.sh"
build="$(deepref_sanitized_dir "$root")"
"$root/tools/install-deps.sh"
start=$(date +%s)
deepref_configure_sanitized "$root" "$build"
cmake --build "$build" -j "$(nproc)"
built=$(date +%s)
set +e
(cd "$build" && ctest --output-on-failure -j "$(nproc)" "$@")
status=$?
set -e
done_=$(date +%s)
echo "sanitize: build $((built - start)) s, tests $((done_ - built)) s, total $((done_ - start)) s (exit $status)"
exit $status
