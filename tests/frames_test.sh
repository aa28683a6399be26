#!/usr/bin/env bash
# `deepref render --frames`: output names from #### and %04d patterns, one
# render per frame at time F/fps with the shutter relative to it. The expected
# pixels are those of a render without --frames whose --shutter is the frame's
# interval computed here (in Python, as 32-bit floats), compared after
# `deepref flatten` (flat files carry no header attributes) with cmp.
#   frames_test.sh DEEPREF SCENES_DIR SCRATCH_DIR
set -euo pipefail
deepref="$1" scenes="$2" work="$3"
rm -rf "$work" && mkdir -p "$work"
py=/usr/bin/python3; [ -x "$py" ] || py=python3
common=(--resolution 32x20 --threads 2 --quiet)
scene="$scenes/motion_blur.json"   # animated, shutter 0..0.5 (checked below)
fail=0
say() { echo "$1"; [ "${1%%:*}" = ok ] || fail=1; }

"$deepref" render "$scene" "${common[@]}" --frames 3-7:2 --fps 12 -o "$work/a.####.exr" >/dev/null
for f in 0003 0005 0007; do
  for kind in exr beauty.exr png report.json; do
    [ -f "$work/a.$f.$kind" ] && say "ok: a.$f.$kind" || say "FAIL: no a.$f.$kind"
  done
done
[ "$(ls "$work" | grep -c '^a\.')" -eq 12 ] && say "ok: 12 files for 3 frames" || say "FAIL: $(ls "$work")"
"$deepref" render "$scene" "${common[@]}" --frames 5 --fps 12 -o "$work/b.%04d.exr" >/dev/null
[ -f "$work/b.0005.exr" ] && say "ok: %04d" || say "FAIL: %04d pattern"
cmp -s "$work/a.0005.exr" "$work/b.0005.exr" && say "ok: frame 5 alone is frame 5 of the range" ||
  say "FAIL: frame 5 differs between --frames 3-7:2 and --frames 5"

# Frame 5 at 12 fps: shutter [5/12 + open, 5/12 + close] of the settings file.
read -r open close < <("$py" - "$scene" <<'PY'
import json, struct, sys
s = json.load(open(sys.argv[1]))["shutter"]
f32 = lambda v: struct.unpack("f", struct.pack("f", v))[0]
t = 5 / 12
print("%.9g %.9g" % (f32(t + f32(s["open"])), f32(t + f32(s["close"]))))
PY
)
"$deepref" render "$scene" "${common[@]}" --shutter "$open,$close" -o "$work/c.exr" >/dev/null
"$deepref" flatten "$work/a.0005.exr" -o "$work/a5.flat.exr" >/dev/null
"$deepref" flatten "$work/c.exr" -o "$work/c.flat.exr" >/dev/null
cmp -s "$work/a5.flat.exr" "$work/c.flat.exr" && say "ok: frame 5 = shutter $open,$close" ||
  say "FAIL: frame 5 is not the render at shutter $open,$close"
"$deepref" render "$scene" "${common[@]}" -o "$work/d.exr" >/dev/null
"$deepref" flatten "$work/d.exr" -o "$work/d.flat.exr" >/dev/null
cmp -s "$work/a5.flat.exr" "$work/d.flat.exr" && say "FAIL: frame 5 looks like time 0 (the scene does not move?)" ||
  say "ok: frame 5 differs from time 0"

# A frame range needs a pattern in every output name.
status=0; "$deepref" render "$scene" "${common[@]}" --frames 1-2 -o "$work/nopattern.exr" 2>"$work/err.txt" >/dev/null || status=$?
[ "$status" -eq 2 ] && grep -q "no frame pattern" "$work/err.txt" && [ ! -e "$work/nopattern.exr" ] &&
  say "ok: no pattern refused: $(cat "$work/err.txt")" || say "FAIL: no pattern: status $status $(cat "$work/err.txt")"
for bad in 5-3 1-2:0 x 1-; do
  status=0; "$deepref" render "$scene" "${common[@]}" --frames "$bad" -o "$work/bad.####.exr" 2>/dev/null >/dev/null || status=$?
  [ "$status" -eq 2 ] && say "ok: --frames $bad refused" || say "FAIL: --frames $bad: status $status"
done
exit $fail
