# Sourced by tools/sanitize.sh and tools/fuzz.sh (not run on its own).
# One clang build with AddressSanitizer + UBSan and libFuzzer's coverage
# instrumentation (cmake -DDEEPREF_FUZZ=ON, cmake/Fuzz.cmake) serves both the
# sanitized test suite and the fuzz targets, so CI compiles the project with
# sanitizers once. Folder: build-asan/, or $DEEPREF_SANITIZE_BUILD_DIR
# (DEEPREF_FUZZ_BUILD_DIR is read too, for older scripts).

# deepref_sanitized_dir ROOT: the build folder.
deepref_sanitized_dir() {
  echo "${DEEPREF_SANITIZE_BUILD_DIR:-${DEEPREF_FUZZ_BUILD_DIR:-$1/build-asan}}"
}

# deepref_configure_sanitized ROOT BUILD: configures BUILD unless it already is
# this build (a folder configured with another compiler is configured afresh).
deepref_configure_sanitized() {
  local root="$1" build="$2"
  if [ -f "$build/CMakeCache.txt" ] && grep -q '^DEEPREF_FUZZ:BOOL=ON' "$build/CMakeCache.txt" &&
    grep -q '^DEEPREF_BUILD_TESTS:BOOL=ON' "$build/CMakeCache.txt"; then
    return 0
  fi
  rm -f "$build/CMakeCache.txt"
  rm -rf "$build/CMakeFiles"
  local launcher=()
  if command -v ccache >/dev/null 2>&1; then launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache); fi
  CC=clang CXX=clang++ cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DDEEPREF_FUZZ=ON -DDEEPREF_BUILD_TESTS=ON "${launcher[@]}" >/dev/null
}

# Every report is fatal; leaks count. Debian's libopenvdb leaks what it had
# allocated when it throws on a damaged file (found by the first fuzz run: a
# 270 KB buffer, "Expected to read a 56-byte uncompressed chunk"): that library
# is not ours and not instrumented, so its leaks are suppressed (tools/lsan.supp);
# a leak with a frame of ours only still fails. These also apply while building:
# gtest_discover_tests runs every test executable.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
export LSAN_OPTIONS="suppressions=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"
