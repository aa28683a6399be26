#!/usr/bin/env bash
# Peak memory of a textured glTF render against an untextured one, in the same run.
#
#   tools/bench/texture_memory.sh [BUILD_DIR] [SIZE]
#
# Writes (to a scratch folder) a SIZE x SIZE RGBA PNG (default 4096: 64 MiB as 8-bit
# RGBA, 256 MiB as float RGBA), a quad that uses it as its base colour texture and the
# same quad without a texture, renders each with `deepref render --resolution 64x64`
# under `/usr/bin/time -v`, and prints both maximum resident set sizes, their difference
# and that difference over the decoded 8-bit texture size. The target (issue 13): the
# textured peak within the baseline plus twice the decoded 8-bit size (the geometry is
# the same quad in both). Exit status 1 when the target is missed. Needs /usr/bin/time
# (Debian package `time`) and python3.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build="${1:-$root/build}"
size="${2:-4096}"
deepref="$build/tools/deepref"
[ -x "$deepref" ] || { echo "texture_memory: no $deepref (build first)" >&2; exit 1; }
[ -x /usr/bin/time ] || { echo "texture_memory: /usr/bin/time is missing (apt-get install time)" >&2; exit 1; }
work="$(mktemp -d "${TMPDIR:-/tmp}/texture_memory.XXXXXX")"
trap 'rm -rf "$work"' EXIT

echo "texture_memory: writing a ${size}x${size} PNG and two quads to $work" >&2
python3 - "$work" "$size" <<'EOF'
import base64, json, os, struct, sys, zlib
work, n = sys.argv[1], int(sys.argv[2])

def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xffffffff)

xs = bytes(x & 255 for x in range(n))
raw = bytearray()
for y in range(n):
    row = bytearray(4 * n)
    row[0::4] = xs
    row[1::4] = bytes([y & 255]) * n
    row[2::4] = bytes((x ^ y) & 255 for x in range(n))
    row[3::4] = b"\xff" * n
    raw += b"\x00" + row
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", n, n, 8, 6, 0, 0, 0))
png += chunk(b"IDAT", zlib.compress(bytes(raw), 6)) + chunk(b"IEND", b"")
open(os.path.join(work, "texture.png"), "wb").write(png)

positions = [-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0]
uvs = [0, 1, 1, 1, 1, 0, 0, 0]
indices = [0, 1, 2, 0, 2, 3]
blob = struct.pack("<12f", *positions) + struct.pack("<8f", *uvs) + struct.pack("<6H", *indices) + b"\0\0"
for name, textured in (("textured", True), ("plain", False)):
    material = {"pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1]}}
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"mesh": 0}], "materials": [material],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
           "buffers": [{"byteLength": len(blob),
                        "uri": "data:application/octet-stream;base64," + base64.b64encode(blob).decode()}],
           "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 48},
                           {"buffer": 0, "byteOffset": 48, "byteLength": 32},
                           {"buffer": 0, "byteOffset": 80, "byteLength": 12}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                          "min": [-1, -1, 0], "max": [1, 1, 0]},
                         {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
                         {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}]}
    if textured:
        material["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
        doc["textures"] = [{"source": 0}]
        doc["images"] = [{"uri": "texture.png"}]
    json.dump(doc, open(os.path.join(work, name + ".gltf"), "w"))
EOF

peak_kib() {  # peak RSS in KiB of one render of $1
  /usr/bin/time -v "$deepref" render "$work/$1.gltf" -o "$work/$1.exr" --resolution 64x64 --camera auto \
    --threads 2 --quiet 2>"$work/$1.time" >/dev/null
  awk -F': ' '/Maximum resident set size/ {print $2}' "$work/$1.time"
}
echo "texture_memory: rendering the untextured quad" >&2
plain=$(peak_kib plain)
echo "texture_memory: rendering the textured quad" >&2
textured=$(peak_kib textured)
png_bytes=$(stat -c %s "$work/texture.png")
decoded_kib=$((size * size * 4 / 1024))
python3 - "$plain" "$textured" "$decoded_kib" "$png_bytes" "$size" <<'EOF'
import sys
plain, textured, decoded, png, n = (int(v) for v in sys.argv[1:])
mib = lambda kib: kib / 1024.0
extra = textured - plain
print("texture %dx%d: decoded 8-bit RGBA %.1f MiB (float RGBA would be %.1f MiB); PNG file %.1f MiB"
      % (n, n, mib(decoded), mib(4 * decoded), png / 1048576.0))
print("peak RSS: untextured quad %.1f MiB, textured quad %.1f MiB, difference %.1f MiB" % (mib(plain), mib(textured), mib(extra)))
print("difference / decoded 8-bit size: %.3f (target <= 2); target peak %.1f MiB: %s"
      % (extra / decoded, mib(plain + 2 * decoded), "met" if textured <= plain + 2 * decoded else "MISSED"))
sys.exit(0 if textured <= plain + 2 * decoded else 1)
EOF
