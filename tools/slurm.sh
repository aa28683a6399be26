#!/usr/bin/env bash
# Renders a scene on a Slurm cluster (docs/farm.md): one job-array task per
# tile and frame (`deepref render --tile I/N --frames F`), then one stitch job
# per submission that runs when every task has succeeded
# (--dependency=afterok) and assembles each frame's deep and beauty files
# (`deepref stitch`), then a summary job that runs whatever happened
# (afterany) and writes DIR/summary.txt. Each task retries a failed render
# (--retries); every task logs to DIR/logs/. deepref itself knows nothing of
# Slurm: this script only calls sbatch, squeue and sacct around it.
#
#   tools/slurm.sh --out DIR [--tiles N] [--frames A-B[:STEP]] [--name NAME]
#                  [--deepref PATH] [--retries K] [--wait [--timeout S]]
#                  [--sbatch "ARGS"] SCENE [-- RENDER_FLAGS...]
#
# Outputs: DIR/NAME.exr and DIR/NAME.beauty.exr (with --frames:
# DIR/NAME.####.exr, DIR/NAME.####.beauty.exr), the parts and their reports
# under DIR/parts/, the job scripts under DIR/jobs/. --wait waits for the
# summary job (at most --timeout seconds, default 3600), prints the summary and
# exits 0 only when every frame was stitched.
set -euo pipefail

usage() { sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
die() { echo "slurm.sh: error: $*" >&2; exit "${2:-1}"; }

tiles=4 frames="" name="" out="" deepref="" retries=1 wait=0 timeout=3600 sbatch_args="" scene=""
render_flags=()
while [ $# -gt 0 ]; do
  case "$1" in
    --tiles) tiles="${2:?}"; shift 2 ;;
    --frames) frames="${2:?}"; shift 2 ;;
    --name) name="${2:?}"; shift 2 ;;
    --out) out="${2:?}"; shift 2 ;;
    --deepref) deepref="${2:?}"; shift 2 ;;
    --retries) retries="${2:?}"; shift 2 ;;
    --wait) wait=1; shift ;;
    --timeout) timeout="${2:?}"; shift 2 ;;
    --sbatch) sbatch_args="${2?}"; shift 2 ;;
    -h|--help) usage ;;
    --) shift; render_flags=("$@"); break ;;
    -*) die "unknown option $1" 2 ;;
    *) [ -z "$scene" ] || die "one SCENE only ('$scene', '$1')" 2; scene="$1"; shift ;;
  esac
done
[ -n "$scene" ] && [ -n "$out" ] || usage
[[ "$tiles" =~ ^[1-9][0-9]*$ ]] || die "--tiles wants a whole number >= 1, not '$tiles'" 2
[[ "$retries" =~ ^[0-9]+$ ]] || die "--retries wants a whole number >= 0, not '$retries'" 2
[ -f "$scene" ] || die "$scene: no such file"
for tool in sbatch squeue; do command -v "$tool" >/dev/null || die "$tool not found (is this a Slurm submit host?)"; done
if [ -z "$deepref" ]; then
  deepref="$(command -v deepref || true)"
  [ -n "$deepref" ] || deepref="$(cd "$(dirname "$0")/.." && pwd)/build/tools/deepref"
fi
[ -x "$deepref" ] || die "$deepref: not an executable (give --deepref)"
deepref="$(cd "$(dirname "$deepref")" && pwd)/$(basename "$deepref")"
scene="$(cd "$(dirname "$scene")" && pwd)/$(basename "$scene")"
[ -n "$name" ] || { name="$(basename "$scene")"; name="${name%.*}"; }

# The frame list, as deepref's --frames reads it (validated by deepref on the submit host).
frame_list=()
if [ -n "$frames" ]; then
  [[ "$frames" =~ ^(-?[0-9]+)(-(-?[0-9]+))?(:([1-9][0-9]*))?$ ]] || die "--frames wants A-B[:STEP], not '$frames'" 2
  a="${BASH_REMATCH[1]}" b="${BASH_REMATCH[3]:-${BASH_REMATCH[1]}}" step="${BASH_REMATCH[5]:-1}"
  [ "$a" -le "$b" ] || die "--frames $frames: A is after B" 2
  for ((f = a; f <= b; f += step)); do frame_list+=("$f"); done
fi
nframes=${#frame_list[@]}
tasks=$(( tiles * (nframes > 0 ? nframes : 1) ))

mkdir -p "$out/parts" "$out/logs" "$out/jobs" "$out/status"
out="$(cd "$out" && pwd)"
rm -f "$out"/status/* "$out/summary.txt"

# Everything a job needs, baked into its script (nodes see the same paths).
{
  printf 'deepref=%q\nscene=%q\nout=%q\nname=%q\ntiles=%q\nretries=%q\n' \
    "$deepref" "$scene" "$out" "$name" "$tiles" "$retries"
  printf 'frames=(%s)\n' "$(printf '%q ' "${frame_list[@]}")"
  printf 'render_flags=(%s)\n' "$(printf '%q ' "${render_flags[@]}")"
  cat <<'VARS'
elapsed() {  # elapsed START_NS: seconds since, with 3 decimals
  local ms=$(( ($(date +%s%N) - $1) / 1000000 ))
  printf '%d.%03d' $(( ms / 1000 )) $(( ms % 1000 ))
}
part() {  # part TILE [FRAME]: the part's deep file (FRAME may be the pattern ####)
  local t; t=$(printf '%04dof%04d' "$1" "$tiles")
  if [ "${2:-}" = "####" ]; then printf '%s/parts/%s.tile%s.####.exr' "$out" "$name" "$t"
  elif [ -n "${2:-}" ]; then printf '%s/parts/%s.tile%s.%04d.exr' "$out" "$name" "$t" "$2"
  else printf '%s/parts/%s.tile%s.exr' "$out" "$name" "$t"; fi
}
image() {  # image [FRAME]: the stitched deep file
  if [ -n "${1:-}" ]; then printf '%s/%s.%04d.exr' "$out" "$name" "$1"; else printf '%s/%s.exr' "$out" "$name"; fi
}
VARS
} > "$out/jobs/settings.sh"

cat > "$out/jobs/task.sh" <<'TASK'
#!/usr/bin/env bash
# One tile of one frame; retried up to $retries times. Writes status/task-ID.
set -uo pipefail
source @SETTINGS@  # Slurm runs a copy of this script: the path is absolute
id="${SLURM_ARRAY_TASK_ID:?not run as an array task}"
tile=$(( id % tiles )) frame=""
frame_args=()
if [ ${#frames[@]} -gt 0 ]; then frame="${frames[$(( id / tiles ))]}"; frame_args=(--frames "$frame"); fi
deep="$(part "$tile" "$frame")"
echo "task $id: tile $tile/$tiles${frame:+, frame $frame} on $(hostname) -> $deep"
for ((attempt = 1; attempt <= retries + 1; attempt++)); do
  start=$(date +%s%N)
  if "$deepref" render "$scene" "${render_flags[@]}" --tile "$tile/$tiles" "${frame_args[@]}" -o "$(part "$tile" "${frame:+####}")" --quiet; then
    seconds=$(elapsed "$start")
    echo "ok $id tile=$tile frame=${frame:--} attempts=$attempt seconds=$seconds host=$(hostname)" > "$out/status/task-$id"
    exit 0
  fi
  echo "task $id: attempt $attempt failed" >&2
done
echo "failed $id tile=$tile frame=${frame:--} attempts=$(( retries + 1 )) host=$(hostname)" > "$out/status/task-$id"
exit 1
TASK

cat > "$out/jobs/stitch.sh" <<'STITCH'
#!/usr/bin/env bash
# Every frame's parts into its deep and beauty files.
set -euo pipefail
source @SETTINGS@  # Slurm runs a copy of this script: the path is absolute
list=("${frames[@]}"); [ ${#list[@]} -gt 0 ] || list=("")
for frame in "${list[@]}"; do
  deep=() beauty=()
  for ((t = 0; t < tiles; t++)); do p="$(part "$t" "$frame")"; deep+=("$p"); beauty+=("${p%.exr}.beauty.exr"); done
  target="$(image "$frame")"
  start=$(date +%s%N)
  "$deepref" stitch "${deep[@]}" -o "$target"
  "$deepref" stitch "${beauty[@]}" -o "${target%.exr}.beauty.exr"
  echo "ok ${frame:--} $target seconds=$(elapsed "$start")" >> "$out/status/stitch"
done
STITCH

cat > "$out/jobs/summary.sh" <<'SUMMARY'
#!/usr/bin/env bash
# What happened, whatever happened: every task's status and every frame's output.
set -uo pipefail
source @SETTINGS@  # Slurm runs a copy of this script: the path is absolute
ntasks="$1"
{
  ok=0 failed=0 missing=0
  for ((id = 0; id < ntasks; id++)); do
    if [ -f "$out/status/task-$id" ]; then
      line="$(cat "$out/status/task-$id")"; echo "task $line"
      case "$line" in ok*) ok=$((ok + 1)) ;; *) failed=$((failed + 1)) ;; esac
    else
      echo "task $id: no status (never ran or was killed; see logs/task-$id.log)"; missing=$((missing + 1))
    fi
  done
  list=("${frames[@]}"); [ ${#list[@]} -gt 0 ] || list=("")
  stitched=0
  for frame in "${list[@]}"; do
    target="$(image "$frame")"
    if [ -f "$target" ] && [ -f "${target%.exr}.beauty.exr" ]; then echo "image $target"; stitched=$((stitched + 1))
    else echo "image MISSING $target"; fi
  done
  [ -f "$out/status/stitch" ] && sed 's/^/stitch /' "$out/status/stitch"
  echo "summary: $ok of $ntasks tasks ok, $failed failed, $missing without status; $stitched of ${#list[@]} images stitched"
  [ "$stitched" -eq ${#list[@]} ] && echo "result: ok" || echo "result: FAILED (rerun the failed tasks: see docs/farm.md)"
} > "$out/summary.txt.tmp"
mv "$out/summary.txt.tmp" "$out/summary.txt"
SUMMARY
settings_path="$(printf '%q' "$out/jobs/settings.sh")"
for job in task stitch summary; do
  sed -i "s|@SETTINGS@|${settings_path//|/\\|}|" "$out/jobs/$job.sh"
done
chmod +x "$out"/jobs/*.sh

# shellcheck disable=SC2086
array=$(sbatch --parsable $sbatch_args --job-name="deepref-$name" --array=0-$((tasks - 1)) \
  --output="$out/logs/task-%a.log" "$out/jobs/task.sh")
array="${array%%;*}"
# shellcheck disable=SC2086
stitch=$(sbatch --parsable $sbatch_args --job-name="deepref-$name-stitch" --dependency="afterok:$array" \
  --kill-on-invalid-dep=yes --output="$out/logs/stitch.log" "$out/jobs/stitch.sh")
stitch="${stitch%%;*}"
# shellcheck disable=SC2086
summary=$(sbatch --parsable $sbatch_args --job-name="deepref-$name-summary" --dependency="afterany:$array:$stitch" \
  --output="$out/logs/summary.log" "$out/jobs/summary.sh" "$tasks")
summary="${summary%%;*}"
echo "slurm.sh: $tasks task(s) ($tiles tile(s) x ${nframes:-0} frame(s)) in array job $array; stitch job $stitch; summary job $summary"
echo "$array $stitch $summary" > "$out/jobs/ids"
[ "$wait" -eq 1 ] || exit 0

deadline=$(( $(date +%s) + timeout ))
while squeue -h -j "$array,$stitch,$summary" 2>/dev/null | grep -q .; do
  [ "$(date +%s)" -lt "$deadline" ] || { echo "slurm.sh: timed out after ${timeout}s; jobs left running: $array $stitch $summary" >&2; exit 1; }
  sleep 1
done
[ -f "$out/summary.txt" ] || die "the summary job $summary left no $out/summary.txt (see $out/logs/summary.log)"
cat "$out/summary.txt"
grep -q '^result: ok' "$out/summary.txt"
