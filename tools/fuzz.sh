#!/usr/bin/env bash
# tools/fuzz.sh TARGET SECONDS [libFuzzer flags...]
# Builds (if needed) and runs one libFuzzer target of fuzz/ for SECONDS, then
# prints its executions and coverage. TARGET: deep_exr, gltf, settings or vdb.
# The build is clang with ASan+UBSan in build-asan/, the folder tools/sanitize.sh
# builds the sanitized suite in (tools/sanitized-build.sh); the seed corpus is
# made afresh from ../shared/testdata, the project's scenes and
# `deepref testcase --all` (nothing binary is committed); the corpus the
# fuzzer grows is kept in build-asan/fuzz-work/TARGET/corpus between runs.
# A crash, sanitizer report, leak, timeout or OOM is left in .../artifacts/
# and the script exits 1; turn each one into a regression test (docs/robustness.md).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { echo "usage: tools/fuzz.sh deep_exr|gltf|settings|vdb SECONDS [libFuzzer flags...]" >&2; exit 2; }
[ $# -ge 2 ] || usage
target="$1" seconds="$2"
shift 2
case "$target" in deep_exr|gltf|settings|vdb) ;; *) usage ;; esac
[[ "$seconds" =~ ^[0-9]+$ ]] || usage
# shellcheck source=tools/sanitized-build.sh
source "$root/tools/sanitized-build.sh"
build="$(deepref_sanitized_dir "$root")"
testdata="${DEEPREF_TESTDATA_DIR:-$root/../shared/testdata}"
work="$build/fuzz-work/$target"
deepref_configure_sanitized "$root" "$build"
cmake --build "$build" --target "fuzz_$target" -j "$(nproc)"

# Seeds: copied under content names, files under $DEEPREF_FUZZ_SEED_KB KB only
# (default 512). For deep_exr, 32 KB was tried and is worse: the real deep
# files reach a third more coverage, and the slow executions come from mutants
# whose headers make OpenEXR allocate a lot, not from the seeds' size.
seed_kb="${DEEPREF_FUZZ_SEED_KB:-512}"
seeds="$work/seeds"
rm -rf "$seeds"
mkdir -p "$seeds" "$work/corpus" "$work/artifacts"
add_seeds() { # DIR [find tests...]: DIR's small files that pass the tests (none, said, when DIR is absent)
  local dir="$1"
  shift
  if [ ! -d "$dir" ]; then
    echo "fuzz: no $dir: the seeds from it are left out" >&2
    return 0
  fi
  find "$dir" "$@" -type f -size -"${seed_kb}k" 2>/dev/null | while read -r f; do
    cp "$f" "$seeds/$(sha1sum <"$f" | cut -c1-16)"
  done
}
extra=()
case "$target" in
  deep_exr)
    add_seeds "$testdata" -name '*.exr'
    deepref="${DEEPREF_BUILD_DIR:-$root/build}/tools/deepref"
    if [ -x "$deepref" ]; then
      "$deepref" testcase --all "$work/cases" >/dev/null && add_seeds "$work/cases" -name '*.exr'
      rm -rf "$work/cases"
    else
      echo "fuzz: no $deepref: the testcase seeds are left out (tools/build.sh builds it)" >&2
    fi
    ;;
  gltf)
    add_seeds "$testdata" \( -name '*.gltf' -o -name '*.glb' \)
    add_seeds "$root/scenes" -name '*.gltf'
    ;;
  vdb)
    # Grids of every kind made by `deepref makevdb` (small: 8 to 16 voxels a side).
    deepref="${DEEPREF_BUILD_DIR:-$root/build}/tools/deepref"
    [ -x "$deepref" ] || { echo "fuzz: vdb seeds need $deepref (tools/build.sh builds it)" >&2; exit 1; }
    mkdir -p "$work/grids"
    for kind in box sphere cloud sheet; do
      for n in 8 16; do "$deepref" makevdb "$kind" --resolution "$n" -o "$work/grids/$kind$n.vdb" >/dev/null; done
    done
    "$deepref" makevdb box --resolution 8 --type vec3 -o "$work/grids/vec3.vdb" >/dev/null
    # The other encodings the loader's pre-check walks (renderer/volume/openvdb/vdb_precheck.h): half
    # floats, zip, mask-only and no compression, and an instanced second grid.
    "$deepref" makevdb sphere --resolution 8 --half -o "$work/grids/half.vdb" >/dev/null
    for c in zip mask none; do
      "$deepref" makevdb cloud --resolution 8 --compression "$c" -o "$work/grids/$c.vdb" >/dev/null
    done
    "$deepref" makevdb sphere --resolution 8 --grid original --instance density -o "$work/grids/instance.vdb" >/dev/null
    add_seeds "$work/grids" -name '*.vdb'
    rm -rf "$work/grids"
    # (Debian's libopenvdb leaks when it throws: tools/lsan.supp, which sanitized-build.sh sets.)
    ;;
  settings)
    add_seeds "$root/scenes" -name '*.json'
    add_seeds "$root/tests" -name '*.json'
    # A dictionary of the settings' keys and words, quoted as they appear in JSON.
    grep -oh '"[A-Za-z][A-Za-z0-9_]*"' "$root"/renderer/scene/settings*.cpp | sort -u |
      sed 's/"/\\"/g; s/.*/"&"/' >"$work/settings.dict"
    extra+=(-dict="$work/settings.dict")
    ;;
esac
echo "fuzz: $target: $(ls "$seeds" | wc -l) seeds, $(ls "$work/corpus" | wc -l) inputs in the kept corpus, ${seconds} s"

log="$work/last-run.log"
set +e
(cd "$work" && "$build/fuzz/fuzz_$target" -max_total_time="$seconds" -print_final_stats=1 -timeout=10 \
  -rss_limit_mb=2048 -malloc_limit_mb=2048 -artifact_prefix="$work/artifacts/" "${extra[@]}" "$@" \
  "$work/corpus" "$seeds") >"$log" 2>&1
status=$?
set -e

final="$(grep -E '^#[0-9]+' "$log" | tail -1 || true)"
runs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -1)"
cov="$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$final")"
ft="$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$final")"
corp="$(sed -n 's/.* corp: \([^ ]*\).*/\1/p' <<<"$final")"
echo "fuzz: $target: ${runs:-?} executions in ${seconds} s (${rate:-?}/s), coverage ${cov:-?} edges, ${ft:-?} features, corpus ${corp:-?} (log: $log)"
if [ "$status" -ne 0 ]; then
  grep -E 'ERROR|SUMMARY|==[0-9]+==|Test unit written|deadly signal|timeout|out-of-memory' "$log" | head -20 >&2
  echo "fuzz: $target: FAILED (exit $status); reproducers in $work/artifacts/" >&2
  exit 1
fi
echo "fuzz: $target: clean"
