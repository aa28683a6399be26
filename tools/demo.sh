#!/usr/bin/env bash
# The deepref demo: installs what is missing, builds, and writes a few deep
# files and their flattened previews under out/demo/. Each section below is
# independent; add new ones (e.g. a rendered scene) as their own section.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${DEEPREF_BUILD_DIR:-$root/build}"
out="$root/out/demo"

"$root/tools/install-deps.sh"
"$root/tools/build.sh"
deepref="$build/tools/deepref"
mkdir -p "$out"
written=()

# ---------------------------------------------------------------------------
# Section: the paper's overlap cases (docs/deep-format.md section 6).
# Red in front of blue, both covering the left half (A) or blue on the right
# half (B). Masked flattening gets both right; a legacy file, whose coverage
# is folded into alpha, gives the same wrong purple for both.
# ---------------------------------------------------------------------------
bg=0.18,0.18,0.18  # linear grey behind the previews, so alpha shows
for case in overlapA overlapB legacyA; do
  "$deepref" testcase "$case" -o "$out/$case.deep.exr" >/dev/null
  "$deepref" flatten "$out/$case.deep.exr" -o "$out/$case.flat.exr" >/dev/null
  "$deepref" flatten "$out/$case.deep.exr" --zoom 32 --background "$bg" -o "$out/$case.png" >/dev/null
  "$deepref" flatten "$out/$case.deep.exr" --legacy --zoom 32 --background "$bg" -o "$out/$case.legacy.png" >/dev/null
  written+=("$out/$case.deep.exr" "$out/$case.flat.exr" "$out/$case.png" "$out/$case.legacy.png")
done
for case in overlapA overlapB; do
  "$deepref" flatten "$out/$case.deep.exr" --subpixels --zoom 16 --background "$bg" \
    -o "$out/$case.subpixels.png" >/dev/null
  written+=("$out/$case.subpixels.png")
done
echo "demo: overlap A, one pixel (expected exact R G B A = 0.5 0 0 0.5):"
"$deepref" inspect "$out/overlapA.deep.exr" 0 0 | sed -n '/^flattened/,$p'

# The README figure (docs/images/overlap.png), when oiiotool is there: rows
# overlap A and B; columns: one pixel's 64 subpixels, the masked flatten, the
# legacy file's flatten (the same for A and B).
if command -v oiiotool >/dev/null 2>&1; then
  for case in overlapA overlapB; do
    oiiotool "$out/$case.subpixels.png" --crop 128x128+0+0 --origin +0+0 --fullpixels -o "$out/$case.pixel.png"
  done
  oiiotool --nosoftwareattrib "$out/overlapA.pixel.png" "$out/overlapA.png" "$out/legacyA.png" \
    "$out/overlapB.pixel.png" "$out/overlapB.png" "$out/legacyA.png" --mosaic:pad=8 3x2 -o "$out/overlap_figure.png"
  written+=("$out/overlap_figure.png")
fi

# ---------------------------------------------------------------------------
# Section: rendered scene. scenes/demo.json (overlapping cards, intersecting
# planes, a transparent sphere, a volume with an object inside, a motion-
# blurred cube) ray traced to a deep EXR with subpixel masks, its beauty, an
# sRGB preview and a JSON report; then the deep file flattened by `deepref
# flatten`, which must reproduce the beauty (the report's integrity error).
# ---------------------------------------------------------------------------
"$deepref" render "$root/scenes/demo.json" -o "$out/demo.deep.exr" --beauty "$out/demo.beauty.exr" \
  --preview "$out/demo.png" --report "$out/demo.report.json" >/dev/null
"$deepref" flatten "$out/demo.deep.exr" -o "$out/demo.flat.png" >/dev/null
written+=("$out/demo.deep.exr" "$out/demo.beauty.exr" "$out/demo.png" "$out/demo.report.json" "$out/demo.flat.png")
echo "demo: rendered scenes/demo.json; integrity (flatten(deep) vs beauty):"
grep -E '"(maxAbs|meanAbs)"' "$out/demo.report.json" | sed 's/^ */  /' || true

echo
echo "demo: wrote ${#written[@]} files under ${out#"$root"/}/:"
for f in "${written[@]}"; do echo "  ${f#"$root"/}"; done
