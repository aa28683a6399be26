#!/usr/bin/env bash
# Builds the whole suite with AddressSanitizer and UndefinedBehaviorSanitizer
# in build-asan/ (or $DEEPREF_SANITIZE_BUILD_DIR) and runs it; any sanitizer
# report fails its test. Extra arguments go to ctest (e.g. -L unit). Prints
# the build and run times. tools/test.sh (and so CI) runs it after the normal suite.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DEEPREF_SANITIZE_BUILD_DIR:-$root/build-asan}"
"$root/tools/install-deps.sh"
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
launcher=()
if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
# Also for the build: gtest_discover_tests runs every test executable.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
start=$(date +%s)
cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" \
  -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
cmake --build "$build" -j "$(nproc)"
built=$(date +%s)
set +e
(cd "$build" && ctest --output-on-failure -j "$(nproc)" "$@")
status=$?
set -e
done_=$(date +%s)
echo "sanitize: build $((built - start)) s, tests $((done_ - built)) s, total $((done_ - start)) s (exit $status)"
exit $status
