#!/usr/bin/env bash
# Renders every shipped scene and proof scene small, runs the compositing tools
# on the contract's cases, and prints one "sha256  name" line per output file.
# Used to show that a refactor changes no output byte:
#   tools/output-digests.sh BUILD_A /tmp/a > a.txt
#   tools/output-digests.sh BUILD_B /tmp/b > b.txt
#   diff a.txt b.txt
# Reports (.report.json) hold timings and are left out.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:?usage: output-digests.sh BUILD_DIR OUT_DIR}"
out="${2:?usage: output-digests.sh BUILD_DIR OUT_DIR}"
deepref="$build/tools/deepref"
[ -x "$deepref" ] || { echo "output-digests: no $deepref" >&2; exit 1; }
rm -rf "$out"
mkdir -p "$out/scenes" "$out/cases" "$out/tools"
build="$(cd "$build" && pwd)"
deepref="$build/tools/deepref"

# Scene paths are given relative to the project root: renders record them in
# the deep file's header, so absolute paths would differ between checkouts.
cd "$root"
out="$(cd "$out" && pwd)"
scenes/make_vdbs.sh "$deepref" >/dev/null  # the grids the VDB scenes read (not committed)
for json in scenes/*.json scenes/proofs/*.json; do
  name="$(basename "$(dirname "$json")")_$(basename "$json" .json)"
  echo "output-digests: $name" >&2
  "$deepref" render "$json" -o "$out/scenes/$name.exr" --resolution 64x48 --threads 2 >/dev/null 2>&1
  "$deepref" render "$json" -o "$out/scenes/$name.spp2.exr" --resolution 32x24 --spp-per-cell 2 \
    --threads 1 --legacy "$out/scenes/$name.spp2.legacy.exr" >/dev/null 2>&1
  "$deepref" flatten "$out/scenes/$name.exr" -o "$out/scenes/$name.flat.exr" >/dev/null
done

"$deepref" testcase --all "$out/cases" >/dev/null
c="$out/cases"
t="$out/tools"
"$deepref" merge "$c/overlapA.deep.exr" "$c/volumes.deep.exr" -o "$t/merged.exr" >/dev/null
"$deepref" merge "$c/overlapA.deep.exr" "$c/volumes.deep.exr" "$c/logsplit.deep.exr" --tidy -o "$t/tidy.exr" >/dev/null
"$deepref" holdout "$c/overlapB.deep.exr" --by "$c/matteleft.deep.exr" -o "$t/held.exr" >/dev/null
"$deepref" holdout "$c/volumes.deep.exr" --by "$c/matteleft.deep.exr" --destructive -o "$t/cut.exr" >/dev/null
"$deepref" premult "$c/overlapB.deep.exr" --by-coverage -o "$t/folded.exr" >/dev/null
"$deepref" legacy "$c/mixed.deep.exr" -o "$t/legacy.exr" >/dev/null
"$deepref" defocus "$out/scenes/scenes_depth_of_field.exr" --fstop 2 --focus 5 --max-coc 3 -o "$t/defocus.exr" >/dev/null
for f in "$c"/*.deep.exr "$t"/merged.exr "$t"/tidy.exr "$t"/held.exr "$t"/cut.exr; do
  "$deepref" flatten "$f" -o "${f%.exr}.flat.exr" >/dev/null
done

cd "$out"
find . -type f ! -name '*.report.json' -print0 | sort -z | xargs -0 sha256sum
