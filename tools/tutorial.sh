#!/usr/bin/env bash
# Regenerates every picture of docs/tutorial.md from scratch, from the contract's
# cases (deepref testcase) and the shipped demo scene, and writes an explorer page
# for each step of the lesson.
#
#   tools/tutorial.sh [OUT_DIR]      (default out/tutorial)
#
# OUT_DIR/work/      the deep files and pictures as the commands make them
# OUT_DIR/pages/NN-name/index.html   the explorer page of each step
# OUT_DIR/pictures.tsv               picture name <TAB> the command that made it
# docs/images/tutorial/*.png         the pictures (or $TUTORIAL_IMAGES)
#
# The deepref binary is $DEEPREF or build/tools/deepref (tools/build.sh makes it);
# the regression step needs oiiotool (openimageio-tools). Deterministic: a rerun
# writes byte-identical pictures (the TutorialPictures test checks the committed ones).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="$(mkdir -p "${1:-$root/out/tutorial}" && cd "${1:-$root/out/tutorial}" && pwd)"
images="${TUTORIAL_IMAGES:-$root/docs/images/tutorial}"
deepref="${DEEPREF:-$root/build/tools/deepref}"
[ -x "$deepref" ] || { echo "tutorial: error: no $deepref (run tools/build.sh, or set DEEPREF)" >&2; exit 1; }
command -v oiiotool >/dev/null || { echo "tutorial: error: oiiotool missing (tools/install-deps.sh)" >&2; exit 1; }
export PATH="$(cd "$(dirname "$deepref")" && pwd):$PATH"
[ "$(command -v deepref)" -ef "$deepref" ] || { echo "tutorial: error: $deepref must be named deepref" >&2; exit 1; }

rm -rf "$out/work" "$out/pages" "$out/pictures.tsv"
mkdir -p "$out/work" "$out/pages" "$images"
rm -f "$images"/*.png
work="$out/work"
cd "$work"

# A command as the tutorial shows it: arguments with spaces or braces in single quotes.
shown() {
  local s="" a
  for a in "$@"; do
    if [[ $a =~ [[:space:]{}] ]]; then s+=" '$a'"; else s+=" $a"; fi
  done
  echo "${s# }"
}
# pic NAME.png COMMAND...: COMMAND writes NAME.png in the work folder; it is copied
# to the pictures and logged with its command. pic_from NAME.png FILE COMMAND...:
# the same for a command that writes FILE (a status of 1, "differs", is allowed).
# pic_from NAME FROM CMD...: run CMD, keep FROM as the picture NAME. CMD may exit
# up to $max_status (1; the regression step: 2, "a case differs", which is its point).
max_status=1
pic_from() {
  local name=$1 from=$2 status=0
  shift 2
  "$@" >/dev/null || status=$?
  [ "$status" -le "$max_status" ] || { echo "tutorial: error: $(shown "$@") exited $status" >&2; exit 1; }
  cp "$from" "$images/$name"
  printf '%s\t%s\n' "$name" "$(shown "$@")" >>"$out/pictures.tsv"
}
pic() { pic_from "$1" "$@"; }
# page NN-name IN.exr... [--crop ...]: the step's explorer page.
page() {
  local name=$1
  shift
  deepref explore "$@" -o "$out/pages/$name" >/dev/null
}
bg=(--background 0.18,0.18,0.18)

deepref testcase --all cases >/dev/null

# 1. What is a deep pixel
pic 01_overlapA_mask.png deepref mask cases/overlapA.deep.exr 0 0 --png 01_overlapA_mask.png
page 01-deep-pixel cases/overlapA.deep.exr

# 2. Overlap A and B: what the masks fix
pic 02_overlapB_mask.png deepref mask cases/overlapB.deep.exr 0 0 --png 02_overlapB_mask.png
pic 02_overlapA_exact.png deepref flatten cases/overlapA.deep.exr --zoom 48 "${bg[@]}" -o 02_overlapA_exact.png
pic 02_overlapB_exact.png deepref flatten cases/overlapB.deep.exr --zoom 48 "${bg[@]}" -o 02_overlapB_exact.png
pic 02_overlapB_legacy.png deepref flatten cases/overlapB.deep.exr --legacy --zoom 48 "${bg[@]}" -o 02_overlapB_legacy.png
pic 02_legacyB_exact.png deepref flatten cases/legacyB.deep.exr --zoom 48 "${bg[@]}" -o 02_legacyB_exact.png
page 02-overlap cases/overlapA.deep.exr cases/overlapB.deep.exr cases/legacyA.deep.exr cases/legacyB.deep.exr

# 3. Intersections and the hard-surface flag
deepref surface-type cases/hardhard.deep.exr --volumetric -o hardhard_volumetric.exr >/dev/null
pic 03_hardhard_mask.png deepref mask cases/hardhard.deep.exr 0 0 --png 03_hardhard_mask.png
pic 03_hardhard_volumetric_mask.png deepref mask hardhard_volumetric.exr 0 0 --png 03_hardhard_volumetric_mask.png
pic 03_linsplit_mask.png deepref mask cases/linsplit.deep.exr 0 0 --png 03_linsplit_mask.png
page 03-intersections cases/hardhard.deep.exr hardhard_volumetric.exr cases/linsplit.deep.exr

# 4. Volumes
pic 04_volumes_mask.png deepref mask cases/volumes.deep.exr 0 0 --png 04_volumes_mask.png
pic 04_logsplit_mask.png deepref mask cases/logsplit.deep.exr 0 0 --png 04_logsplit_mask.png
pic 04_mixed_mask.png deepref mask cases/mixed.deep.exr 0 0 --png 04_mixed_mask.png
page 04-volumes cases/volumes.deep.exr cases/logsplit.deep.exr cases/mixed.deep.exr

# 5. Mattes and holdouts
deepref holdout cases/overlapB.deep.exr --by cases/matteleft.deep.exr -o held.exr >/dev/null
deepref holdout cases/overlapB.deep.exr --by cases/matteleft.deep.exr --destructive -o cut.exr >/dev/null
pic 05_matteleft_mask.png deepref mask cases/matteleft.deep.exr 0 0 --png 05_matteleft_mask.png
pic 05_held_mask.png deepref mask held.exr 0 0 --png 05_held_mask.png
pic 05_cut_mask.png deepref mask cut.exr 0 0 --png 05_cut_mask.png
page 05-mattes cases/matteleft.deep.exr held.exr cut.exr cases/overlapB.deep.exr

# 6. Partial coverage
deepref premult cases/overlapB.deep.exr --by-coverage -o folded.exr >/dev/null
pic 06_partial_mask.png deepref mask cases/partial.deep.exr 0 0 --png 06_partial_mask.png
pic 06_additive_mask.png deepref mask cases/additive.deep.exr 0 0 --png 06_additive_mask.png
pic 06_additiveflags0_mask.png deepref mask cases/additiveflags0.deep.exr 0 0 --png 06_additiveflags0_mask.png
pic 06_folded_legacy.png deepref flatten folded.exr --legacy --zoom 48 "${bg[@]}" -o 06_folded_legacy.png
page 06-partial cases/partial.deep.exr cases/additive.deep.exr cases/additiveflags0.deep.exr folded.exr

# 7. Clustering and its error bound
deepref render "$root/scenes/demo.json" --resolution 64x36 --threads 2 --no-cluster -o demo_raw.exr >/dev/null 2>&1
deepref render "$root/scenes/demo.json" --resolution 64x36 --threads 2 -o demo.exr >/dev/null 2>&1
pic 07_demo.png deepref flatten demo.exr --zoom 4 "${bg[@]}" -o 07_demo.png
pic 07_demo_raw_heat.png deepref stats demo_raw.exr --heatmap 07_demo_raw_heat.png
pic 07_demo_heat.png deepref stats demo.exr --heatmap 07_demo_heat.png
page 07-clustering demo.exr demo_raw.exr --crop 28,6,51,27

# 8. Checking another compositor
mkdir -p suite
cat >suite/suite.json <<'EOF'
{"name": "tutorial", "description": "a few of the contract's cases",
 "cases": [{"testcase": "overlapA"}, {"testcase": "overlapB"}, {"testcase": "partial"},
           {"testcase": "matteleft"}, {"testcase": "hardhard"}, {"testcase": "additive"}]}
EOF
max_status=2  # regress: 0 agree, 1 warn, 2 a case differs (3 and up: broken)
pic_from 08_regress_contact_sheet.png regress/contact_sheet.png \
  deepref regress --compositor 'oiiotool {in} --flatten -o {out}' suite --report regress
page 08-regress cases/matteleft.deep.exr cases/additive.deep.exr cases/hardhard.deep.exr

echo "tutorial: $(wc -l <"$out/pictures.tsv") pictures in $images, pages in $out/pages/"
