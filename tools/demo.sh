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
for case in overlapA overlapB legacyA; do
  "$deepref" testcase "$case" -o "$out/$case.deep.exr" >/dev/null
  "$deepref" flatten "$out/$case.deep.exr" -o "$out/$case.flat.exr" >/dev/null
  "$deepref" flatten "$out/$case.deep.exr" --zoom 32 --background 0.18,0.18,0.18 -o "$out/$case.png" >/dev/null
  "$deepref" flatten "$out/$case.deep.exr" --legacy --zoom 32 --background 0.18,0.18,0.18 \
    -o "$out/$case.legacy.png" >/dev/null
  written+=("$out/$case.deep.exr" "$out/$case.flat.exr" "$out/$case.png" "$out/$case.legacy.png")
done
echo "demo: overlap A, exact flatten (expected R G B A = 0.5 0 0 0.5):"
"$deepref" inspect "$out/overlapA.deep.exr" 0 0 | sed -n '/^flattened/,$p'

# ---------------------------------------------------------------------------
# Section: rendered scene. (Reserved: the renderer's demo goes here.)
# ---------------------------------------------------------------------------

echo
echo "demo: wrote ${#written[@]} files under ${out#"$root"/}/:"
for f in "${written[@]}"; do echo "  ${f#"$root"/}"; done
