#!/usr/bin/env bash
# --max-error and clustering.maxError / depthBand on the command line and in a settings
# file: out-of-range values are refused with one error line naming the flag or key and
# write nothing; the report's errorBound block gives the bound that was used.
#   cluster_bound_cli.sh DEEPREF SCENES_DIR WORK_DIR
set -euo pipefail
deepref="$1" scenes=$(cd "$2" && pwd) work="$3"
rm -rf "$work" && mkdir -p "$work"
fail=0
refuse() {  # refuse STATUS NEEDLE ARGS...: the command fails with STATUS, one line naming NEEDLE, no output file
  local want="$1" needle="$2"; shift 2
  set +e; "$deepref" "$@" >/dev/null 2>"$work/err"; local got=$?; set -e
  if [[ $got -ne $want ]] || ! grep -q -- "$needle" "$work/err" || [[ $(grep -c . "$work/err") -ne 1 ]] || [[ -e "$work/out.exr" ]]; then
    echo "BAD: deepref $*: status $got (want $want): $(cat "$work/err")"; fail=1
  else
    echo "ok: refused ($needle): $(cat "$work/err")"
  fi
}
refuse 2 "--max-error" render "$scenes/overlap_a.json" --max-error 2 -o "$work/out.exr"
refuse 2 "--max-error" render "$scenes/overlap_a.json" --max-error -1 -o "$work/out.exr"
refuse 2 "--depth-band" render "$scenes/overlap_a.json" --depth-band -0.1 -o "$work/out.exr"
for bad in '"maxError": 1.5' '"maxError": "small"' '"depthBand": -1'; do
  key=$(sed 's/"\([a-zA-Z]*\)".*/\1/' <<<"$bad")
  printf '{"scene": "%s/overlap_a.gltf", "resolution": [8, 6], "clustering": {%s}}\n' "$scenes" "$bad" >"$work/bad.json"
  refuse 1 "clustering.$key" render "$work/bad.json" -o "$work/out.exr"
done
printf '{"scene": "%s/overlap_a.gltf", "resolution": [8, 6], "clustering": {"maxError": 0.0005, "depthBand": 0.5}}\n' "$scenes" >"$work/good.json"
"$deepref" render "$work/good.json" --quiet -o "$work/good.exr" --report "$work/good.json.report" >/dev/null
if grep -q '"bound": 0.0005' "$work/good.json.report" && grep -q '"depthBand": 0.5' "$work/good.json.report"; then
  echo "ok: the settings file's bound and band reach the report"
else
  echo "BAD: report: $(grep -A3 errorBound "$work/good.json.report")"; fail=1
fi
"$deepref" render "$work/good.json" --quiet --max-error 0.25 -o "$work/flag.exr" --report "$work/flag.report" >/dev/null
grep -q '"bound": 0.25' "$work/flag.report" && echo "ok: --max-error overrides the file" || { echo "BAD: --max-error did not override"; fail=1; }
# Refined pixels are the same whatever the thread count: demo (volumes crossing surfaces,
# many refined pixels) at 1e-4 with 1 and 2 threads, deep and beauty files byte for byte.
for t in 1 2; do
  "$deepref" render "$scenes/demo.json" --quiet --resolution 32x18 --max-error 1e-4 --threads $t \
    -o "$work/demo.t$t.exr" --report "$work/demo.t$t.report" >/dev/null
done
refined=$(sed -n 's/.*"pixelsRefined": *\([0-9]*\).*/\1/p' "$work/demo.t1.report")
if cmp -s "$work/demo.t1.exr" "$work/demo.t2.exr" && cmp -s "$work/demo.t1.beauty.exr" "$work/demo.t2.beauty.exr" &&
   [[ "${refined:-0}" -gt 0 ]]; then
  echo "ok: demo at 1e-4 ($refined pixels refined) is byte-identical with 1 and 2 threads"
else
  echo "BAD: demo at 1e-4 differs between 1 and 2 threads (or refined nothing: ${refined:-none})"; fail=1
fi
exit $fail
