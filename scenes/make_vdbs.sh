#!/usr/bin/env bash
# scenes/make_vdbs.sh [DEEPREF]: writes the OpenVDB grids the shipped scenes use
# (nothing binary is committed; .gitignore keeps them out). vdb_cloud.json and
# proofs/vdb_cloud*.json read vdb_cloud.vdb: a 64^3 noise cloud of 0.04 voxels
# (2.56 units across), seed 7. `deepref prove` makes its own copy in its output
# folder with the same recipe (tools/deepref/cmd_prove.cpp, kVdbCloud).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
deepref="${1:-$here/../build/tools/deepref}"
for dir in "$here" "$here/proofs"; do
  "$deepref" makevdb cloud --resolution 64 --voxel-size 0.04 --density 1 --seed 7 -o "$dir/vdb_cloud.vdb"
done
