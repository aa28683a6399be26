#!/usr/bin/env bash
# install_consumer.sh BUILD_DIR SOURCE_DIR SCRATCH [PYTHON]: the CTest test
# install_consumer (tests/install.cmake). Installs BUILD_DIR into a fresh
# prefix, checks the installed headers (no internal header, every include of
# an installed header installed too), builds examples/cpp against that prefix
# alone with find_package(deepref CONFIG) and with pkg-config, runs both on a
# contract case written by the installed `deepref`, and imports the installed
# Python package (when PYTHON is given).
set -euo pipefail
build="$1" src="$2" scratch="$3" python="${4:-}"
prefix="$scratch/prefix"
rm -rf "$scratch"
mkdir -p "$scratch"
fail() { echo "install_consumer: FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" >"$scratch/install.log"
echo "installed into $prefix: $(find "$prefix" -type f | wc -l) files"
[ -x "$prefix/bin/deepref" ] || fail "no bin/deepref"
inc="$prefix/include/deepref"
for h in deep/image.h deep/flatten.h deep/exr/deep_exr.h renderer/render.h common/error.h; do
  [ -f "$inc/$h" ] || fail "public header $h not installed"
done
internal=$(cd "$inc" && find . -name '*_detail.h' -o -name gltf_context.h -o -name exr_support.h)
[ -z "$internal" ] || fail "internal headers installed: $internal"
# Every project include of an installed header must be installed (public headers are self-contained).
missing=0
while IFS= read -r h; do
  while IFS= read -r dep; do
    if [ ! -f "$inc/$dep" ]; then echo "  $h includes $dep, which is not installed" >&2; missing=1; fi
  done < <(sed -n 's/^#include "\([^"]*\)".*/\1/p' "$h")
done < <(find "$inc" -name '*.h')
[ $missing -eq 0 ] || fail "installed headers include uninstalled ones"
for f in "$prefix"/lib*/cmake/deepref/deeprefConfig.cmake "$prefix"/lib*/pkgconfig/deepref.pc \
         "$prefix"/lib*/deepref/libdeepref_openvdb.so; do
  [ -f "$f" ] || fail "missing $f"
done

# The consumer, configured against the prefix alone (no package registry, nothing from the build tree).
cmake -S "$src/examples/cpp" -B "$scratch/example" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF >"$scratch/configure.log" \
  || { cat "$scratch/configure.log"; fail "examples/cpp does not configure"; }
found=$(sed -n 's/^deepref_DIR:PATH=//p' "$scratch/example/CMakeCache.txt")
case "$found" in "$prefix"/*) ;; *) fail "find_package(deepref) found '$found', not the prefix" ;; esac
cmake --build "$scratch/example" >"$scratch/build.log" || { cat "$scratch/build.log"; fail "examples/cpp does not build"; }

"$prefix/bin/deepref" testcase overlapB -o "$scratch/overlapB.exr" >/dev/null
out=$("$scratch/example/deep_pixel" "$scratch/overlapB.exr" 1 2)
echo "$out"
# The contract's overlap B: red over the left half, blue over the right half, both opaque.
grep -q "pixel (1, 2): 2 samples" <<<"$out" || fail "deep_pixel: wrong sample count"
grep -q "^exact  0.5 0 0.5 1 z 1$" <<<"$out" || fail "deep_pixel: exact flatten is not (0.5, 0, 0.5, 1)"
out=$("$scratch/example/scene_summary" "$src/scenes/overlap_b.gltf")
echo "$out"
grep -q "meshes" <<<"$out" || fail "scene_summary printed nothing"

# The OpenVDB plugin (renderer/volume/vdb_plugin.h): not loaded by a command that reads no
# grid; the installed one (beside the installed executable) loaded by one that does.
plugin=$(ls "$prefix"/lib*/deepref/libdeepref_openvdb.so)
LD_DEBUG=files "$prefix/bin/deepref" --version 2>"$scratch/ld-version.log" >/dev/null
! grep -q "libopenvdb" "$scratch/ld-version.log" || fail "deepref --version loads libopenvdb"
LD_DEBUG=files "$prefix/bin/deepref" makevdb box --resolution 4 -o "$scratch/box.vdb" 2>"$scratch/ld-makevdb.log" >/dev/null \
  || fail "the installed deepref makevdb fails"
grep -q "file=$plugin .*dynamically loaded" "$scratch/ld-makevdb.log" \
  || fail "the installed deepref did not load the installed plugin $plugin"
echo "installed deepref makevdb loaded $plugin"

# pkg-config: the compositing libraries.
export PKG_CONFIG_PATH="$(dirname "$(ls "$prefix"/lib*/pkgconfig/deepref.pc)")"
flags=$(pkg-config --cflags --libs deepref) || fail "pkg-config deepref"
c++ -std=c++17 -O1 "$src/examples/cpp/deep_pixel.cpp" -o "$scratch/deep_pixel_pc" $flags \
  || fail "deep_pixel does not build with pkg-config deepref ($flags)"
"$scratch/deep_pixel_pc" "$scratch/overlapB.exr" 0 0 | grep -q "^exact  0.5 0 0.5 1 z 1$" \
  || fail "pkg-config build of deep_pixel gives a different result"

if [ -n "$python" ]; then
  site=$(ls -d "$prefix"/lib/python3*/dist-packages)
  out=$(cd "$scratch" && PYTHONPATH="$site" "$python" -c \
    "import deepref; print(deepref.__file__); print(deepref.flatten(deepref.read('overlapB.exr'))[0,0])")
  echo "$out"
  grep -q "^$site/deepref/__init__.py$" <<<"$out" || fail "imported deepref from elsewhere than $site"
  grep -q "^\[0.5 0.  0.5 1. \]$" <<<"$out" || fail "installed deepref flattens overlapB wrongly"
  # A render with a VDB volume from the installed package loads the installed plugin.
  cp "$src/scenes/overlap_b.gltf" "$scratch/overlap_b.gltf"
  printf '%s\n' '{"scene": "overlap_b.gltf", "resolution": [8, 8],' \
    '"volumes": [{"name": "box", "vdb": "box.vdb", "grid": "density"}]}' >"$scratch/vdb_scene.json"
  (cd "$scratch" && LD_DEBUG=files PYTHONPATH="$site" "$python" -c \
    "import deepref; deepref.render('vdb_scene.json', output='vdb.exr', beauty='vdb_beauty.exr', report='vdb.json')" \
    2>"$scratch/ld-python.log") || { tail -3 "$scratch/ld-python.log"; fail "the installed module's VDB render fails"; }
  grep -q "file=$plugin .*dynamically loaded" "$scratch/ld-python.log" \
    || fail "the installed Python module did not load the installed plugin $plugin"
  echo "installed Python module's VDB render loaded $plugin"
fi
echo "install_consumer: ok"
