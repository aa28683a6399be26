#!/usr/bin/env bash
# tools/bench/vdb_scene.sh [BUILD_DIR] [RUNS]: time and peak memory of the shipped
# VDB scene (scenes/vdb_cloud.json: the character inside a moving OpenVDB cloud) at
# 640x360 against the same scene without the volume, in the same run, alternating
# (with, without, with, without, ...) so that the shared machine's load hits both.
# Prints each run and the ratios of the medians (with / without) of the render's
# own wall time (report seconds.total), its tracing time (seconds.trace) and the
# peak RSS (/usr/bin/time -f %M). Run it with nice on a shared machine.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
runs="${2:-3}"
deepref="$build/tools/deepref"
[ -x "$deepref" ] || { echo "vdb_scene: no $deepref (tools/build.sh builds it)" >&2; exit 1; }
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
# The scene and its grid (recipe of scenes/make_vdbs.sh), beside a copy without the volume.
"$deepref" makevdb cloud --resolution 64 --voxel-size 0.04 --density 1 --seed 7 -o "$work/vdb_cloud.vdb" >/dev/null
/usr/bin/python3 - "$root/scenes/vdb_cloud.json" "$work" <<'PY'
import json, os, sys
src, work = sys.argv[1], sys.argv[2]
s = json.load(open(src))
s["scene"] = os.path.join(os.path.dirname(os.path.abspath(src)), s["scene"])
json.dump(s, open(os.path.join(work, "with.json"), "w"))
del s["volumes"]
json.dump(s, open(os.path.join(work, "without.json"), "w"))
PY
for i in $(seq 1 "$runs"); do
  for kind in with without; do
    /usr/bin/time -f %M -o "$work/$kind.$i.rss" "$deepref" render "$work/$kind.json" -o "$work/$kind.$i.exr" \
      --resolution 640x360 --threads 2 >/dev/null 2>"$work/$kind.$i.err" || { cat "$work/$kind.$i.err" >&2; exit 1; }
    /usr/bin/python3 - "$work/$kind.$i.report.json" "$work/$kind.$i.rss" "$kind" "$i" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
rss = int(open(sys.argv[2]).read().split()[-1])
print(f"run {sys.argv[4]} {sys.argv[3]:>7}: total {r['seconds']['total']:.2f} s, trace {r['seconds']['trace']:.2f} s, "
      f"peak RSS {rss / 1024:.1f} MiB, {r['fragments']} fragments, {r['deepSamples']} deep samples")
PY
    printf '%s %s\n' "$(/usr/bin/python3 -c "import json;r=json.load(open('$work/$kind.$i.report.json'));print(r['seconds']['total'], r['seconds']['trace'])")" \
      "$(tail -1 "$work/$kind.$i.rss")" >>"$work/$kind.txt"
  done
done
/usr/bin/python3 - "$work/with.txt" "$work/without.txt" <<'PY'
import statistics, sys
def cols(path):
    rows = [list(map(float, l.split())) for l in open(path)]
    return [statistics.median(c) for c in zip(*rows)]
w, wo = cols(sys.argv[1]), cols(sys.argv[2])
print(f"medians with volume: total {w[0]:.2f} s, trace {w[1]:.2f} s, peak RSS {w[2] / 1024:.1f} MiB")
print(f"medians without:     total {wo[0]:.2f} s, trace {wo[1]:.2f} s, peak RSS {wo[2] / 1024:.1f} MiB")
print(f"ratio with / without: total {w[0] / wo[0]:.2f}x, trace {w[1] / wo[1]:.2f}x, peak RSS {w[2] / wo[2]:.2f}x")
PY
