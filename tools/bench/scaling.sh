#!/usr/bin/env bash
# Thread scaling of the whole render (issue 12): the same `deepref render` at
# 1, 2, ... N threads, each timed from process start to exit (wall clock) and
# by the report's own seconds.trace, with the speed-up over one thread and the
# parallel efficiency (speed-up / threads); then checks that every run wrote
# the same deep file, byte for byte. Each thread count runs --repeat times
# (interleaved: 1 2 .. N 1 2 .. N ...) and the minimum is kept, since the
# machine may be shared. Also prints each count's least CPU time (user + system,
# /usr/bin/time -v: what the threads cost, which a busy machine does not inflate
# as it does wall time) and peak memory (maximum resident set size).
# Usage: tools/bench/scaling.sh [BUILD_DIR] [--scene FILE] [--resolution WxH] [--max-threads N]
#                               [--repeat R] [-- EXTRA RENDER FLAGS...]
#   defaults: scenes/demo.json at its own resolution, N = nproc, R = 3
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$root/build"
scene="$root/scenes/demo.json"
resolution=""
maxThreads="$(nproc)"
repeat=3
extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --scene) scene="$2"; shift 2 ;;
    --resolution) resolution="$2"; shift 2 ;;
    --max-threads) maxThreads="$2"; shift 2 ;;
    --repeat) repeat="$2"; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -*) echo "scaling: unknown option $1" >&2; exit 2 ;;
    *) build="$1"; shift ;;
  esac
done
deepref="$build/tools/deepref"
[ -x "$deepref" ] || { echo "scaling: no $deepref (build first)" >&2; exit 1; }
[ -x /usr/bin/time ] || { echo "scaling: /usr/bin/time is missing (apt-get install time)" >&2; exit 1; }
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
flags=()
[ -n "$resolution" ] && flags+=(--resolution "$resolution")

declare -A best bestTrace bestCpu peak
for ((r = 1; r <= repeat; ++r)); do
  for ((t = 1; t <= maxThreads; ++t)); do
    echo "scaling: run $r of $repeat, $t thread(s)" >&2
    out="$dir/t$t.exr"
    /usr/bin/time -v -o "$dir/time.txt" "$deepref" render "$scene" -o "$out" --report "$dir/t$t.report.json" \
      --threads "$t" --quiet "${flags[@]}" "${extra[@]}" >"$dir/log.txt" 2>&1 || { cat "$dir/log.txt" >&2; exit 1; }
    wall=$(awk -F': ' '/Elapsed \(wall clock\)/{n=split($2,a,":"); s=0; for(i=1;i<=n;i++) s=s*60+a[i]; print s}' "$dir/time.txt")
    rss=$(awk -F': ' '/Maximum resident set size/{print $2}' "$dir/time.txt")
    cpu=$(awk -F': ' '/User time|System time/{s+=$2} END{print s}' "$dir/time.txt")
    trace=$(/usr/bin/python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['seconds']['trace'])" "$dir/t$t.report.json")
    if [ -z "${best[$t]:-}" ] || /usr/bin/python3 -c "import sys; sys.exit(not float(sys.argv[1]) < float(sys.argv[2]))" "$wall" "${best[$t]}"; then
      best[$t]=$wall
    fi
    if [ -z "${bestTrace[$t]:-}" ] || /usr/bin/python3 -c "import sys; sys.exit(not float(sys.argv[1]) < float(sys.argv[2]))" "$trace" "${bestTrace[$t]}"; then
      bestTrace[$t]=$trace
    fi
    peak[$t]=$(( ${peak[$t]:-0} > rss ? ${peak[$t]:-0} : rss ))
    if [ -z "${bestCpu[$t]:-}" ] || /usr/bin/python3 -c "import sys; sys.exit(not float(sys.argv[1]) < float(sys.argv[2]))" "$cpu" "${bestCpu[$t]}"; then
      bestCpu[$t]=$cpu
    fi
  done
done

echo "scaling: $(basename "$scene") ${resolution:-at its own resolution}, best of $repeat runs"
printf '%8s %10s %9s %11s %10s %9s %11s %9s %10s\n' threads wall_s speedup efficiency trace_s speedup efficiency cpu_s peak_MB
for ((t = 1; t <= maxThreads; ++t)); do
  /usr/bin/python3 -c "
import sys
t, w1, w, r1, r, cpu, kb = int(sys.argv[1]), *map(float, sys.argv[2:8])
print('%8d %10.3f %9.3f %11.3f %10.3f %9.3f %11.3f %9.2f %10.1f' % (t, w, w1 / w, w1 / w / t, r, r1 / r, r1 / r / t, cpu, kb / 1024))
" "$t" "${best[1]}" "${best[$t]}" "${bestTrace[1]}" "${bestTrace[$t]}" "${bestCpu[$t]}" "${peak[$t]}"
done
same=yes
for ((t = 2; t <= maxThreads; ++t)); do cmp -s "$dir/t1.exr" "$dir/t$t.exr" || same=no; done
echo "deep files byte-identical for 1..$maxThreads threads: $same"
[ "$same" = yes ]
