#!/usr/bin/env bash
# Self-test of scripts/slurm-array.sh on a real one-node Slurm (docs/cluster.md, "Self-test").
#
#   scripts/slurm-selftest.sh [WORKDIR]
#
# Starts a private munged, slurmctld and slurmd on this machine (configuration, key, sockets,
# spool, state and logs all in WORKDIR, default a new /tmp/fne-slurm.XXXXXX; non-default ports),
# then
#   1. runs the reference: one unsharded `fne sample` with the options below;
#   2. submits scripts/slurm-array.sh with SHARDS tasks and the same options;
#   3. requeues task REQUEUE (`scontrol requeue`, as a preemption does) while it is running,
#      after it has written a checkpoint and before it has finished;
#   4. waits for the merge job and checks that
#      - every task and the merge job COMPLETED with exit code 0,
#      - the requeued task ran twice (Restarts=1) and its second run continued from the
#        checkpoint ("continuing ... (restart 1)" in its log, `fne sample --resume`),
#      - OUTDIR/merged/histograms.csv and summary.json are byte for byte the reference's (the
#        promise of docs/cluster.md).
# Prints PASS and exits 0, or names the first failed check and exits 1; exits 2 if Slurm or
# munge is missing. The daemons it started are stopped on exit (by their pids); WORKDIR is kept
# for inspection (logs in WORKDIR/log and WORKDIR/run/logs).
#
# Needs: slurm-wlm and munge (Debian: apt-get install -y slurm-wlm munge), run as root (slurmd
# launches the tasks), and a release build of fne (cargo build --release, or set FNE).
# Environment (all optional): FNE (binary), GEOMETRY (default geometries/snooker-6.json),
# SHARDS (4), CHAINS (4), SAMPLES (per chain, 10000000: each task runs ~15 s), SEED (7), REQUEUE (task to requeue, 1),
# PORT (slurmctld port, default 16817; slurmd uses PORT+1), TIMEOUT (seconds, 900).
# Every sample gets `--burn-in 200`: sharded runs need a fixed burn-in.
set -euo pipefail

here="$(cd "$(dirname "$0")/.." && pwd)"
fne="$(realpath "${FNE:-$here/target/release/fne}")"
geometry="$(realpath "${GEOMETRY:-$here/geometries/snooker-6.json}")"
shards="${SHARDS:-4}"
chains="${CHAINS:-4}"
samples="${SAMPLES:-10000000}"
seed="${SEED:-7}"
requeue="${REQUEUE:-1}"
port="${PORT:-16817}"
timeout="${TIMEOUT:-900}"

for c in munged munge slurmctld slurmd sbatch scontrol squeue sinfo; do
  command -v "$c" >/dev/null || {
    echo "slurm-selftest: $c not found (Debian: apt-get install -y slurm-wlm munge)" >&2
    exit 2
  }
done
[ "$(id -u)" = 0 ] || { echo "slurm-selftest: run as root (slurmd launches the tasks)" >&2; exit 2; }
[ -x "$fne" ] || { echo "slurm-selftest: no fne binary at $fne (cargo build --release, or set FNE)" >&2; exit 2; }
[ -f "$geometry" ] || { echo "slurm-selftest: no geometry file $geometry" >&2; exit 2; }

if [ $# -ge 1 ]; then
  work="$(realpath -m "$1")"
  mkdir -p "$work"
  [ -z "$(ls -A "$work")" ] || { echo "slurm-selftest: $work is not empty" >&2; exit 2; }
else
  work="$(mktemp -d /tmp/fne-slurm.XXXXXX)"
fi
chmod 700 "$work"
mkdir -p "$work"/{munge,log,spool,state}
chmod 700 "$work/munge"

started=()
stop_daemons() {
  local pidfile pid
  for pidfile in "${started[@]}"; do
    pid="$(cat "$pidfile" 2>/dev/null || true)"
    if [ -n "$pid" ]; then kill "$pid" 2>/dev/null || true; fi
  done
}
trap stop_daemons EXIT
fail() { echo "slurm-selftest: FAIL: $*" >&2; echo "logs: $work/log, $work/run/logs" >&2; exit 1; }
log() { echo "[$(date -u +%H:%M:%S)] $*"; }

# --- munge: a fresh key and a private socket ----------------------------------------------
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
sock="$work/munge/munge.socket"
munged --force --key-file="$work/munge/munge.key" --socket="$sock" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/log/munged.log" \
  --seed-file="$work/munge/munged.seed"
started+=("$work/munge/munged.pid")
munge -n -S "$sock" | unmunge -S "$sock" >/dev/null || fail "munge does not round-trip"

# --- slurm.conf: this machine as the only node --------------------------------------------
node="$(hostname -s)"
hw="$(slurmd -C | head -n 1 | sed 's/^NodeName=[^ ]* //')"
conf="$work/slurm.conf"
cat >"$conf" <<EOF
ClusterName=fneselftest
SlurmctldHost=$node(127.0.0.1)
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$sock
CredType=cred/munge
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool/slurmd-%n
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
JobRequeue=1
MinJobAge=3600
MailProg=/bin/true
NodeName=$node NodeAddr=127.0.0.1 $hw State=UNKNOWN
PartitionName=selftest Nodes=$node Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$conf"

slurmctld -f "$conf"
started+=("$work/slurmctld.pid")
slurmd -f "$conf" -N "$node"
started+=("$work/slurmd.pid")

log "waiting for node $node"
for _ in $(seq 60); do
  state="$(sinfo -h -n "$node" -o %T 2>/dev/null || true)"
  [ "$state" = idle ] && break
  sleep 1
done
[ "$state" = idle ] || fail "node $node is '${state:-unknown}', not idle (see $work/log/slurmd.log)"
log "slurm up: node $node idle ($hw)"

# --- 1. the reference: the unsharded run --------------------------------------------------
opts=(--chains "$chains" --samples "$samples" --seed "$seed" --burn-in 200 --checkpoint-secs 1)
log "reference: fne sample $(basename "$geometry") ${opts[*]}"
t0=$(date +%s)
"$fne" sample "$geometry" --out "$work/unsharded" --quiet "${opts[@]}"
log "reference done in $(($(date +%s) - t0)) s"

# --- 2. the job array ---------------------------------------------------------------------
# --open-mode=append keeps the first run's log of a requeued task above the second's.
submitted="$(SHARDS="$shards" CPUS=1 TIME=00:30:00 FNE="$fne" SBATCH_ARGS="--open-mode=append" \
  "$here/scripts/slurm-array.sh" "$geometry" "$work/run" "${opts[@]}")"
echo "$submitted"
array_id="$(sed -n 's/^submitted shards: job array \([0-9]*\) .*/\1/p' <<<"$submitted")"
merge_id="$(sed -n 's/.*merge: job \([0-9]*\)$/\1/p' <<<"$submitted")"
[ -n "$array_id" ] && [ -n "$merge_id" ] || fail "could not read the job ids from slurm-array.sh"

# --- 3. requeue one task mid-run ----------------------------------------------------------
task="${array_id}_${requeue}"
dir="$work/run/shard-$requeue"
deadline=$(($(date +%s) + timeout))
# samples per chain recorded in a checkpoint (its JSON header: run.observations[0].samples)
ck_samples() {
  LC_ALL=C grep -ao '"observations":\[{"samples":[0-9]*' "$1" 2>/dev/null | head -n 1 | grep -o '[0-9]*$' || true
}
log "waiting for $task to be running with a checkpoint written while sampling"
while :; do
  st="$(squeue -h -j "$task" -o %T 2>/dev/null || true)"
  if [ "$st" = RUNNING ] && cp "$dir/checkpoint.bin" "$work/requeued-checkpoint.bin" 2>/dev/null; then
    done_samples="$(ck_samples "$work/requeued-checkpoint.bin")"
    [ "${done_samples:-0}" -gt 0 ] && break
  fi
  [ -f "$dir/summary.json" ] && fail "$task finished before it could be requeued (raise SAMPLES)"
  [ "$(date +%s)" -lt "$deadline" ] || fail "timeout waiting for $task"
  sleep 0.5
done
scontrol requeue "$task"
[ -f "$dir/summary.json" ] && fail "$task finished before it was requeued (raise SAMPLES)"
log "requeued $task while running: its checkpoint had $done_samples of $samples samples per chain, no summary.json yet"

# --- 4. wait for everything ---------------------------------------------------------------
while [ -n "$(squeue -h -j "$array_id,$merge_id" -o %i 2>/dev/null)" ]; do
  [ "$(date +%s)" -lt "$deadline" ] || fail "timeout: jobs still queued: $(squeue -h -j "$array_id,$merge_id" -o '%i %T %r' | tr '\n' ';')"
  sleep 2
done
log "all jobs left the queue"

job_field() { scontrol -o show job "$1" | tr ' ' '\n' | sed -n "s/^$2=//p" | head -n 1; }
for ((i = 0; i < shards; i++)); do
  st="$(job_field "${array_id}_$i" JobState)"
  ec="$(job_field "${array_id}_$i" ExitCode)"
  [ "$st" = COMPLETED ] && [ "$ec" = 0:0 ] || fail "task ${array_id}_$i: $st exit $ec"
done
st="$(job_field "$merge_id" JobState)"
ec="$(job_field "$merge_id" ExitCode)"
[ "$st" = COMPLETED ] && [ "$ec" = 0:0 ] || fail "merge job $merge_id: $st exit $ec"
restarts="$(job_field "$task" Restarts)"
[ "$restarts" = 1 ] || fail "$task: Restarts=$restarts, expected 1"
out="$work/run/logs/shard-$requeue.out"
grep -q "CANCELLED AT .* DUE TO JOB REQUEUE" "$out" || fail "$task: its first run was not cancelled by the requeue (see $out)"
grep -q "continuing $dir from its checkpoint (restart 1)" "$out" ||
  fail "$task: its second run did not continue from the checkpoint (see $out)"
grep -q '"checkpoint_read_seconds":0.0,' "$dir/timing.json" &&
  fail "$task: its last process did not read a checkpoint ($dir/timing.json)"
log "every task and the merge COMPLETED 0:0; $task restarted once and resumed from its checkpoint"

for f in histograms.csv summary.json; do
  cmp "$work/unsharded/$f" "$work/run/merged/$f" || fail "merged $f differs from the unsharded run's"
  log "merged $f == unsharded $f ($(stat -c %s "$work/run/merged/$f") bytes, sha256 $(sha256sum "$work/run/merged/$f" | cut -c1-16))"
done
echo "slurm-selftest: PASS ($shards shards of $chains chains x $samples samples, $task requeued; work dir $work)"
