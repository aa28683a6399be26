#!/usr/bin/env bash
# Tiles and crops of one shipped scene, stitched, against the whole render,
# compared byte for byte with cmp (deep and beauty files): 1, 2, 3 and 7 row
# bands (--tile I/N) and 1, 2, 3 and 7 rectangular crops (--crop). The expected
# file is the single-process render itself, not anything the stitcher computes.
#   stitch_test.sh DEEPREF SCENE.json SCRATCH_DIR
set -euo pipefail
deepref="$1" scene="$2" work="$3"
W=40 H=24
rm -rf "$work" && mkdir -p "$work"
common=(--resolution ${W}x${H} --threads 2 --quiet)

render() {  # render NAME [flags...]: deep NAME.exr, beauty NAME.beauty.exr
  local name="$1"; shift
  "$deepref" render "$scene" "${common[@]}" -o "$work/$name.exr" "$@" >/dev/null
}

render whole
fail=0
check() {  # check LABEL PART_NAMES...
  local label="$1"; shift
  local deep=() beauty=()
  for p in "$@"; do deep+=("$work/$p.exr"); beauty+=("$work/$p.beauty.exr"); done
  "$deepref" stitch "${deep[@]}" -o "$work/$label.stitched.exr" >/dev/null
  "$deepref" stitch "${beauty[@]}" -o "$work/$label.stitched.beauty.exr" >/dev/null
  for kind in exr beauty.exr; do
    if cmp -s "$work/whole.$kind" "$work/$label.stitched.$kind"; then
      echo "ok: $label ($kind)"
    else
      echo "DIFFERS: $label ($kind): $(cmp "$work/whole.$kind" "$work/$label.stitched.$kind" 2>&1 | head -1)"
      fail=1
    fi
  done
}

for n in 1 2 3 7; do
  names=()
  for ((i = n - 1; i >= 0; i--)); do  # rendered out of order on purpose
    render "tile$n.$i" --tile "$i/$n"
    names+=("tile$n.$i")
  done
  check "tiles$n" "${names[@]}"
done

# Rectangular crops (X0,Y0,X1,Y1 half-open), with column boundaries that are
# not multiples of the renderer's 16-pixel tiles and differ between rows.
crops1=("0,0,$W,$H")
crops2=("0,0,17,$H" "17,0,$W,$H")
crops3=("0,0,13,$H" "13,0,$W,9" "13,9,$W,$H")
crops7=("0,0,5,7" "5,0,21,7" "21,0,33,7" "33,0,$W,7" "0,7,11,$H" "11,7,29,$H" "29,7,$W,$H")
for n in 1 2 3 7; do
  eval "crops=(\"\${crops$n[@]}\")"
  names=()
  for i in "${!crops[@]}"; do
    render "crop$n.$i" --crop "${crops[$i]}"
    names+=("crop$n.$i")
  done
  check "crops$n" "${names[@]}"
done
exit $fail
