#!/usr/bin/env bash
# `deepref stitch` refuses parts that overlap, leave a gap, come from another
# scene or other settings, are truncated or damaged, or are of the other kind:
# exit status 1, exactly one line on stderr naming the part (or the uncovered
# pixel), and no output file.
#   stitch_refusal_test.sh DEEPREF SCENES_DIR SCRATCH_DIR
set -euo pipefail
deepref="$1" scenes="$2" work="$3"
rm -rf "$work" && mkdir -p "$work"
common=(--resolution 32x20 --threads 2 --quiet)
r() { local name="$1" scene="$2"; shift 2; "$deepref" render "$scenes/$scene" "${common[@]}" -o "$work/$name.exr" "$@" >/dev/null; }

r top demo.json --crop 0,0,32,10
r bottom demo.json --crop 0,10,32,20
r bottom_tall demo.json --crop 0,9,32,20     # overlaps top on row 9
r bottom_short demo.json --crop 0,11,32,20   # leaves row 10 empty
r bottom_seed demo.json --crop 0,10,32,20 --seed 7
r bottom_other transparent_sphere.json --crop 0,10,32,20
r bottom_big demo.json --crop 0,10,32,20 --resolution 32x21
cp "$work/bottom.exr" "$work/bottom_truncated.exr"
truncate -s $(( $(stat -c %s "$work/bottom.exr") - 200 )) "$work/bottom_truncated.exr"
cp "$work/bottom.exr" "$work/bottom_damaged.exr"
size=$(stat -c %s "$work/bottom.exr")
# Overwrite 64 bytes in the middle of the compressed pixel data.
printf '%064d' 0 | tr 0 '\377' | dd of="$work/bottom_damaged.exr" bs=1 seek=$(( size * 3 / 4 )) conv=notrunc status=none

# The good pair stitches (so the refusals below are about the one bad part).
"$deepref" stitch "$work/top.exr" "$work/bottom.exr" -o "$work/good.exr" >/dev/null
[ -f "$work/good.exr" ] || { echo "FAIL: the good pair did not stitch"; exit 1; }

fail=0
refused() {  # refused LABEL EXPECTED_TEXT PARTS...
  local label="$1" expect="$2"; shift 2
  local out="$work/$label.out.exr" status=0
  "$deepref" stitch "$@" -o "$out" >"$work/$label.stdout" 2>"$work/$label.stderr" || status=$?
  local lines; lines=$(wc -l < "$work/$label.stderr")
  if [ "$status" -eq 1 ] && [ "$lines" -eq 1 ] && grep -q -- "$expect" "$work/$label.stderr" && [ ! -e "$out" ] &&
     [ -z "$(ls "$work" | grep "^$label.out.exr")" ]; then
    echo "ok: $label: $(cat "$work/$label.stderr")"
  else
    echo "FAIL: $label: status $status, $lines line(s), output $( [ -e "$out" ] && echo left || echo none ):"
    cat "$work/$label.stderr"
    fail=1
  fi
}
refused overlap "bottom_tall.exr: overlaps" "$work/top.exr" "$work/bottom_tall.exr"
refused gap "no part covers pixel (0, 10)" "$work/top.exr" "$work/bottom_short.exr"
refused missing "no part covers pixel (0, 10)" "$work/top.exr"
refused settings "bottom_seed.exr: fingerprint" "$work/top.exr" "$work/bottom_seed.exr"
refused scene "bottom_other.exr: fingerprint" "$work/top.exr" "$work/bottom_other.exr"
refused size "bottom_big.exr: display window" "$work/top.exr" "$work/bottom_big.exr"
refused truncated "bottom_truncated.exr" "$work/top.exr" "$work/bottom_truncated.exr"
refused damaged "bottom_damaged.exr" "$work/top.exr" "$work/bottom_damaged.exr"
refused kind "top.beauty.exr: is a flat image" "$work/top.exr" "$work/top.beauty.exr"
refused beauty_settings "bottom_seed.beauty.exr: fingerprint" "$work/top.beauty.exr" "$work/bottom_seed.beauty.exr"
refused beauty_overlap "bottom_tall.beauty.exr: overlaps" "$work/top.beauty.exr" "$work/bottom_tall.beauty.exr"
refused twice "bottom.exr: overlaps" "$work/top.exr" "$work/bottom.exr" "$work/bottom.exr"

# Every part is held open to the end of a stitch. 20 row bands need 20 + 16 open files: under a
# soft limit of 30 the command raises the soft limit (up to the hard one) and stitches them, the
# same file as the whole render; under a hard limit of 30 it refuses them in one line, naming the
# limit, before it reads any.
"$deepref" render "$scenes/demo.json" "${common[@]}" -o "$work/whole.exr" >/dev/null
bands=()
for i in $(seq 0 19); do r "band$i" demo.json --tile "$i/20"; bands+=("$work/band$i.exr"); done
if (ulimit -Sn 30 && "$deepref" stitch "${bands[@]}" -o "$work/bands.exr" >/dev/null) &&
   cmp -s "$work/bands.exr" "$work/whole.exr"; then
  echo "ok: 20 parts under a soft limit of 30 files stitch into the whole render"
else
  echo "FAIL: 20 parts under a soft limit of 30 files did not stitch into the whole render"
  fail=1
fi
status=0
(ulimit -n 30 && exec "$deepref" stitch "${bands[@]}" -o "$work/limit.exr") >/dev/null 2>"$work/limit.stderr" || status=$?
expect="stitch: 20 parts are held open together, but this process may open only 30 files at once (ulimit -n; 16 kept for the output and the process): at most 14 parts"
if [ "$status" -eq 1 ] && [ "$(cat "$work/limit.stderr")" = "deepref: error: $expect" ] && [ ! -e "$work/limit.exr" ]; then
  echo "ok: limit: $(cat "$work/limit.stderr")"
else
  echo "FAIL: limit: status $status, output $( [ -e "$work/limit.exr" ] && echo left || echo none ):"
  cat "$work/limit.stderr"
  fail=1
fi
exit $fail
