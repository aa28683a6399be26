#!/usr/bin/env bash
# End to end against Embree's own viewer (issue 12): writes a UV sphere of about
# 1M triangles as glTF (with a camera at (0, 0, 3.5) looking at the origin,
# vertical field of view 34.4 degrees) and the same mesh as OBJ, then in the
# same run
#   1. `deepref render sphere.gltf` at 1024x1024, 64 rays per pixel (the
#      default: one ray in each of the 64 subpixel cells), timed from process
#      start to exit (load, BVH, trace, shade, cluster, write the deep file,
#      the beauty, the preview and the report);
#   2. `viewer -i sphere.obj --size 1024 1024 --vp 0 0 3.5 --vi 0 0 0 --fov 34.4
#      --shader eyelight --benchmark 1 8` (Debian embree-tools), whose
#      BENCHMARK_RENDER_MRAYPS_AVG line is its primary rays per second while
#      rendering (loading and the BVH not counted);
# and prints both rates and their ratio (deepref / viewer; >= 1: deepref is at
# least as fast). Rerun a few times on a shared machine: the ratio is noisy.
# Usage: tools/bench/end_to_end.sh [BUILD_DIR] [--threads N] [--segments N] [--keep DIR]
#   --threads N   worker threads for both (default: every core)
#   --segments N  the sphere's stacks = slices (default 708: 1,002,528 triangles)
#   --keep DIR    write the meshes and outputs to DIR and keep them (default: a temporary folder)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="$root/build"
threads=0
segments=708
keep=""
while [ $# -gt 0 ]; do
  case "$1" in
    --threads) threads="$2"; shift 2 ;;
    --segments) segments="$2"; shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    -*) echo "end_to_end: unknown option $1" >&2; exit 2 ;;
    *) build="$1"; shift ;;
  esac
done
deepref="$build/tools/deepref"
[ -x "$deepref" ] || { echo "end_to_end: no $deepref (build first)" >&2; exit 1; }
command -v viewer >/dev/null || { echo "end_to_end: Embree's viewer is missing (apt-get install embree-tools)" >&2; exit 1; }
[ "$threads" -gt 0 ] 2>/dev/null || threads="$(nproc)"
if [ -n "$keep" ]; then
  mkdir -p "$keep"
  dir="$(cd "$keep" && pwd)"
else
  dir="$(mktemp -d)"
  trap 'rm -rf "$dir"' EXIT
fi

echo "end_to_end: writing the sphere ($segments x $segments) as glTF and OBJ in $dir" >&2
/usr/bin/python3 - "$dir" "$segments" <<'EOF'
import base64, json, math, sys
import numpy as np
out, n = sys.argv[1], int(sys.argv[2])
theta = np.pi * np.arange(n + 1) / n
phi = 2 * np.pi * np.arange(n + 1) / n
t, p = np.meshgrid(theta, phi, indexing="ij")
pos = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], -1).reshape(-1, 3).astype(np.float32)
i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
a = (i * (n + 1) + j).ravel().astype(np.uint32)
b = a + np.uint32(n + 1)
# Counter-clockwise seen from outside (the glTF front face), as bench_trace's sphere.
tri = np.stack([np.stack([a, a + 1, b], -1), np.stack([a + 1, b + 1, b], -1)], 1).reshape(-1, 3).astype(np.uint32)
normals = pos.copy()
blob = pos.tobytes() + normals.tobytes() + tri.tobytes()
with open(f"{out}/sphere.bin", "wb") as f:
    f.write(blob)
nv, nt = len(pos), len(tri)
gltf = {
    "asset": {"version": "2.0", "generator": "deepref tools/bench/end_to_end.sh"},
    "scene": 0,
    "scenes": [{"nodes": [0, 1]}],
    "nodes": [{"name": "sphere", "mesh": 0},
              {"name": "camera", "camera": 0, "translation": [0.0, 0.0, 3.5]}],
    "cameras": [{"type": "perspective",
                 "perspective": {"yfov": math.radians(34.4), "aspectRatio": 1.0, "znear": 0.01}}],
    "meshes": [{"name": "sphere", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
    "buffers": [{"uri": "sphere.bin", "byteLength": len(blob)}],
    "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 12 * nv},
                    {"buffer": 0, "byteOffset": 12 * nv, "byteLength": 12 * nv},
                    {"buffer": 0, "byteOffset": 24 * nv, "byteLength": 12 * nt}],
    "accessors": [{"bufferView": 0, "componentType": 5126, "count": nv, "type": "VEC3",
                   "min": pos.min(0).tolist(), "max": pos.max(0).tolist()},
                  {"bufferView": 1, "componentType": 5126, "count": nv, "type": "VEC3"},
                  {"bufferView": 2, "componentType": 5125, "count": 3 * nt, "type": "SCALAR"}],
}
with open(f"{out}/sphere.gltf", "w") as f:
    json.dump(gltf, f)
with open(f"{out}/sphere.obj", "w") as f:
    np.savetxt(f, pos, fmt="v %.8g %.8g %.8g")
    np.savetxt(f, normals, fmt="vn %.8g %.8g %.8g")
    faces = (tri + 1).astype(np.int64)
    np.savetxt(f, np.repeat(faces, 2, axis=1), fmt="f %d//%d %d//%d %d//%d")
print(f"end_to_end: {nt} triangles, {nv} vertices", file=sys.stderr)
EOF

rays=$((1024 * 1024 * 64))
echo "end_to_end: deepref render (1024x1024, 64 rays per pixel, $threads threads)" >&2
start=$(date +%s.%N)
"$deepref" render "$dir/sphere.gltf" -o "$dir/sphere.deep.exr" --resolution 1024x1024 --threads "$threads" \
  >"$dir/render.log" 2>&1 || { cat "$dir/render.log" >&2; exit 1; }
end=$(date +%s.%N)
ours=$(/usr/bin/python3 -c "print('%.3f' % ($rays / ($end - $start) * 1e-6))")
seconds=$(/usr/bin/python3 -c "print('%.2f' % ($end - $start))")

echo "end_to_end: Embree viewer (eyelight, benchmark 1 8, $threads threads)" >&2
viewer -i "$dir/sphere.obj" --size 1024 1024 --vp 0 0 3.5 --vi 0 0 0 --fov 34.4 --shader eyelight \
  --benchmark 1 8 --threads "$threads" >"$dir/viewer.log" 2>&1 || { cat "$dir/viewer.log" >&2; exit 1; }
theirs=$(awk '/^BENCHMARK_RENDER_MRAYPS_AVG /{print $2}' "$dir/viewer.log")
[ -n "$theirs" ] || { echo "end_to_end: no BENCHMARK_RENDER_MRAYPS_AVG line from viewer" >&2; cat "$dir/viewer.log" >&2; exit 1; }

echo "deepref render, process start to exit: $ours Mrays/s ($rays rays in $seconds s)"
echo "embree viewer BENCHMARK_RENDER_MRAYPS_AVG: $theirs Mrays/s"
/usr/bin/python3 -c "print('ratio deepref / viewer: %.3f' % ($ours / $theirs))"
