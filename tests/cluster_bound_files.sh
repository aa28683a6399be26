#!/usr/bin/env bash
# The clustering error bound on real renders, measured independently: every
# scene of a set rendered small at the default --max-error and at 1e-4, the deep
# file flattened with `deepref flatten`, and the flattened file compared with
# the written beauty by `oiiotool --diff` on R, G, B, A. Passes when oiiotool's
# max error is at most the bound on every render. Scenes that cannot render
# (glTF extensions the loader refuses, e.g. Duck-Draco) must be listed in
# MUST_FAIL and must fail with one error line.
#   cluster_bound_files.sh DEEPREF WORK_DIR DEFAULT_BOUND SCENE... [--must-fail SCENE...]
set -euo pipefail
deepref="$1" work="$2" default_bound="$3"
shift 3
scenes=() must_fail=()
target=scenes
for a in "$@"; do
  if [[ "$a" == --must-fail ]]; then target=must_fail; continue; fi
  if [[ $target == scenes ]]; then scenes+=("$a"); else must_fail+=("$a"); fi
done
if [[ ${#scenes[@]} -eq 0 && ${#must_fail[@]} -eq 0 ]]; then
  # Only the glTF set can be empty: its models are ../shared/testdata/gltf, absent on a machine without the test data.
  echo "SKIP: no scenes to render (the glTF set comes from ../shared/testdata/gltf, which is not here)"
  exit 77
fi
rm -rf "$work" && mkdir -p "$work"
W=24 H=18
fail=0 count=0
bounds=("$default_bound" 1e-4)
declare -A pairs  # per bound: the oiiotool arguments comparing each flattened file with its beauty
for scene in "${scenes[@]}"; do
  name=$(basename "${scene%.*}")
  for bound in "${bounds[@]}"; do
    out="$work/$name.$bound"
    flags=(--resolution ${W}x${H} --threads 2 --quiet -o "$out.exr" --beauty "$out.beauty.exr"
           --preview "$out.png" --report "$out.json")
    [[ "$bound" == "$default_bound" ]] || flags+=(--max-error "$bound")
    if ! "$deepref" render "$scene" "${flags[@]}" >/dev/null 2>"$out.err"; then
      echo "RENDER FAILED: $scene: $(head -1 "$out.err")"; fail=1; continue
    fi
    "$deepref" flatten "$out.exr" -o "$out.flat.exr" >/dev/null
    pairs[$bound]+=" $out.flat.exr --ch R,G,B,A $out.beauty.exr --ch R,G,B,A --diff --pop --pop"
    count=$((count + 1))
  done
done
# One oiiotool run per bound (it is slow to start): a block per pair, from
# 'Computing diff of "A" vs "B"' to PASS / WARNING / FAILURE, with "Max error = X"
# when the images differ at all (none when they are identical).
for bound in "${bounds[@]}"; do
  [[ -n "${pairs[$bound]:-}" ]] || continue
  # shellcheck disable=SC2086  # the pair list is split on purpose (no spaces in the paths)
  oiiotool --fail "$bound" ${pairs[$bound]} >"$work/diff.$bound.txt" 2>&1 || true
  verdicts=$(awk -v b="$bound" '
    /^Computing diff of/ { if (file != "") print "NO VERDICT: " file; file = $4; max = 0; next }
    /Max error/ { for (i = 1; i <= NF; ++i) if ($i == "=") { max = $(i + 1); break } }
    /^(PASS|WARNING|FAILURE)/ {
      ok = (max + 0 <= b + 0) && $1 != "FAILURE"
      printf "%s: %s bound %s: oiiotool max error %s\n", ok ? "ok" : "OVER THE BOUND", file, b, max
      file = ""
    }
    END { if (file != "") print "NO VERDICT: " file }' "$work/diff.$bound.txt")
  echo "$verdicts"
  if grep -qv '^ok: ' <<<"$verdicts"; then fail=1; fi
  n=$(grep -c '^ok: ' <<<"$verdicts" || true)
  echo "bound $bound: $n compared within the bound"
done
for scene in "${must_fail[@]}"; do
  name=$(basename "${scene%.*}")
  if "$deepref" render "$scene" --resolution ${W}x${H} --quiet -o "$work/$name.exr" >/dev/null 2>"$work/$name.err"; then
    echo "RENDERED, BUT MUST FAIL: $scene"; fail=1
  elif [[ $(wc -l <"$work/$name.err") -ne 1 || -e "$work/$name.exr" ]]; then
    echo "BAD FAILURE: $scene: $(cat "$work/$name.err")"; fail=1
  else
    echo "ok: $name fails as it must: $(cat "$work/$name.err")"
  fi
done
echo "$count renders compared"
[[ $count -gt 0 ]] || fail=1
exit $fail
