#!/usr/bin/env bash
# End-to-end flattening against OpenImageIO, in the same run: `deepref flatten IN -o OUT.exr`
# and `oiiotool IN --flatten -o OUT.exr`, each timed from process start to exit (reading,
# flattening and writing included), in interleaved rounds so a busy machine slows both alike.
#
#   tools/bench/flatten_vs_oiiotool.sh [BUILD_DIR] [IN.exr] [ROUNDS]
#
# IN.exr defaults to Weta's Leaves.exr (points, no masks) from ../shared/testdata; ROUNDS to 7.
# Prints, for each tool, the minimum and median wall seconds and the minimum and median CPU
# seconds (user + system, all threads), then the oiiotool/deepref ratios of the wall minima,
# the wall medians and the CPU medians. The target (issue 12): wall ratio >= 3. Both write
# their default: deepref FLOAT R, G, B, A, Z (zips), oiiotool the input's HALF R, G, B, A and
# FLOAT Z (zips); a third line times `oiiotool ... -d float` (FLOAT like deepref's) for the
# like-for-like comparison. Needs oiiotool (Debian openimageio-tools) and python3.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
input="${2:-$root/../shared/testdata/openexr-images/v2/LowResLeftView/Leaves.exr}"
rounds="${3:-7}"
deepref="$build/tools/deepref"
[ -x "$deepref" ] || { echo "flatten_vs_oiiotool: no $deepref (build first)" >&2; exit 1; }
command -v oiiotool >/dev/null || { echo "flatten_vs_oiiotool: oiiotool is missing (apt-get install openimageio-tools)" >&2; exit 1; }
[ -f "$input" ] || { echo "flatten_vs_oiiotool: no input file $input" >&2; exit 1; }
work="$(mktemp -d "${TMPDIR:-/tmp}/flatten_vs_oiiotool.XXXXXX")"
trap 'rm -rf "$work"' EXIT

python3 - "$deepref" "$input" "$rounds" "$work" <<'EOF'
import os, resource, statistics, subprocess, sys, time
deepref, src, rounds, work = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
commands = {
    "deepref flatten": [deepref, "flatten", src, "-o", os.path.join(work, "deepref.exr")],
    "oiiotool --flatten": ["oiiotool", src, "--flatten", "-o", os.path.join(work, "oiio.exr")],
    "oiiotool --flatten -d float": ["oiiotool", src, "--flatten", "-d", "float", "-o", os.path.join(work, "oiio_float.exr")],
}
wall = {name: [] for name in commands}
cpu = {name: [] for name in commands}
for r in range(rounds):
    print(f"flatten_vs_oiiotool: round {r + 1} of {rounds}", file=sys.stderr)
    for name, cmd in commands.items():
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        start = time.perf_counter()
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        wall[name].append(time.perf_counter() - start)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu[name].append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
print(f"input {src}, {rounds} interleaved rounds, {os.cpu_count()} hardware threads")
for name in commands:
    print(f"{name:30s} wall min {min(wall[name]):.3f} s median {statistics.median(wall[name]):.3f} s   "
          f"cpu min {min(cpu[name]):.3f} s median {statistics.median(cpu[name]):.3f} s")
d = "deepref flatten"
for other in ("oiiotool --flatten", "oiiotool --flatten -d float"):
    print(f"{other} / deepref flatten: wall min ratio {min(wall[other]) / min(wall[d]):.2f}, "
          f"wall median ratio {statistics.median(wall[other]) / statistics.median(wall[d]):.2f}, "
          f"cpu median ratio {statistics.median(cpu[other]) / statistics.median(cpu[d]):.2f}")
EOF
