#!/usr/bin/env bash
# A real one-node Slurm cluster on this machine runs tools/slurm.sh: a munge
# key and a slurm.conf for localhost are generated in the scratch folder,
# munged, slurmctld and slurmd are started in the foreground (as background
# processes of this script, with every state, spool, log, pid and socket file
# in the scratch folder), a 4-tile x 2-frame render of scenes/motion_blur.json
# is submitted and waited for (bounded), and the stitched deep and beauty files
# are compared with cmp against single-process renders of the same frames.
# Whatever happens, every daemon started here is stopped by its pid (trap).
# There is no skip: without root or the Slurm and munge programs the test
# says why and fails.
#   farm_slurm_test.sh DEEPREF SOURCE_DIR SCRATCH_DIR
set -uo pipefail
deepref="$1" src="$2" work="$3"
fail() { echo "FarmSlurm: FAIL: $*"; exit 1; }
[ "$(id -u)" -eq 0 ] || fail "needs root (slurmd runs as root); run tools/test.sh as root"
for tool in munged slurmctld slurmd sbatch squeue scancel; do
  command -v "$tool" >/dev/null || fail "$tool not found: tools/install-deps.sh installs slurm-wlm and munge"
done
rm -rf "$work" && mkdir -p "$work"/{state,spool,out,single}
work="$(cd "$work" && pwd)"
chmod 700 "$work"

pids=()
stop_daemons() {
  if [ -n "${SLURM_CONF:-}" ] && [ ${#pids[@]} -gt 1 ]; then scancel --quiet --full -u root >/dev/null 2>&1 || true; fi
  local pid i
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do
    pid="${pids[$i]}"
    kill -TERM "$pid" 2>/dev/null || continue
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
  pids=()
}
trap stop_daemons EXIT
trap 'exit 1' INT TERM

# Two free TCP ports on localhost for slurmctld and slurmd.
read -r ctld_port slurmd_port < <(/usr/bin/python3 - <<'PY'
import socket
s = [socket.socket() for _ in range(2)]
for x in s: x.bind(("127.0.0.1", 0))
print(*(x.getsockname()[1] for x in s))
PY
)
host="$(hostname -s)"
dd if=/dev/urandom of="$work/munge.key" bs=1024 count=1 status=none && chmod 400 "$work/munge.key"
cat > "$work/slurm.conf" <<CONF
ClusterName=deepreftest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctld_port
SlurmdPort=$slurmd_port
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge.socket
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SchedulerParameters=sched_interval=1
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MpiDefault=none
ReturnToService=2
SlurmdTimeout=60
InactiveLimit=0
KillWait=5
MinJobAge=300
NodeName=deepref-node NodeHostname=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=farmtest Nodes=deepref-node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"

munged --foreground --force --key-file="$work/munge.key" --socket="$work/munge.socket" \
  --pid-file="$work/munged.pid" --log-file="$work/munged.log" --seed-file="$work/munged.seed" 2>"$work/munged.err" &
pids+=($!)
for _ in $(seq 50); do [ -S "$work/munge.socket" ] && break; sleep 0.1; done
[ -S "$work/munge.socket" ] || fail "munged did not start: $(cat "$work/munged.err" "$work/munged.log" 2>/dev/null | tail -3)"
slurmctld -D -f "$work/slurm.conf" > "$work/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$work/slurm.conf" -N deepref-node > "$work/slurmd.out" 2>&1 &
pids+=($!)
up=0
for _ in $(seq 120); do
  if sinfo -h -N -o '%T' 2>/dev/null | grep -qE '^(idle|mixed|allocated)'; then up=1; break; fi
  sleep 0.25
done
[ "$up" -eq 1 ] || fail "the node did not come up: $(grep -h "error" "$work/slurmctld.log" "$work/slurmd.log" 2>/dev/null | tail -4 | tr "\n" " ")"
echo "FarmSlurm: cluster up (slurmctld port $ctld_port, slurmd port $slurmd_port)"

# deepref behind a wrapper that fails the first attempt of tile 1 of each frame, so
# that the tasks' retry is exercised (the summary must show 2 attempts for them).
cat > "$work/flaky-deepref" <<WRAP
#!/usr/bin/env bash
if [ "\$1" = render ] && [[ " \$* " == *" 1/4 "* ]]; then
  marker="$work/flaky.\$(echo "\$*" | md5sum | cut -c1-16)"
  [ -e "\$marker" ] || { touch "\$marker"; echo "flaky-deepref: failing this attempt on purpose" >&2; exit 1; }
fi
exec $(printf %q "$deepref") "\$@"
WRAP
chmod +x "$work/flaky-deepref"

scene="$src/scenes/motion_blur.json"
flags=(--resolution 48x32 --threads 1)
"$src/tools/slurm.sh" --out "$work/out" --tiles 4 --frames 1-2 --name mb --deepref "$work/flaky-deepref" --retries 1 \
  --wait --timeout 180 "$scene" -- "${flags[@]}" || {
  cat "$work/out/summary.txt" 2>/dev/null; tail -5 "$work"/out/logs/*.log 2>/dev/null; fail "tools/slurm.sh did not finish"; }

"$deepref" render "$scene" "${flags[@]}" --frames 1-2 --quiet -o "$work/single/mb.####.exr" >/dev/null ||
  fail "single-process render"
status=0
for f in 0001 0002; do
  for kind in exr beauty.exr; do
    if cmp "$work/single/mb.$f.$kind" "$work/out/mb.$f.$kind"; then echo "ok: frame $f $kind: stitched = single render"
    else status=1; echo "FAIL: frame $f $kind differs"; fi
  done
done
[ "$(grep -c '^task ok' "$work/out/summary.txt")" -eq 8 ] || { status=1; echo "FAIL: not 8 tasks ok in the summary"; }
retried="$(grep '^task ok' "$work/out/summary.txt" | grep ' attempts=2 ' | sed 's/^task ok \([0-9]*\).*/\1/' | tr '\n' ' ')"
[ "$retried" = "1 5 " ] && echo "ok: tasks 1 and 5 (tile 1) failed once and were retried" ||
  { status=1; echo "FAIL: retried tasks are '$retried', expected '1 5 '"; }
stop_daemons
for pid in $(cat "$work"/*.pid 2>/dev/null); do
  kill -0 "$pid" 2>/dev/null && { status=1; echo "FAIL: daemon $pid still running"; }
done
[ $status -eq 0 ] && echo "FarmSlurm: ok" || echo "FarmSlurm: FAIL"
exit $status
