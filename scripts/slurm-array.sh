#!/usr/bin/env bash
# Run one large `fne sample` as a Slurm job array of shards, then merge them (docs/cluster.md).
#
#   scripts/slurm-array.sh GEOMETRY OUTDIR [fne sample options...]
#
# submits
#   1. an array job of SHARDS tasks; task i runs `fne sample --shard i/SHARDS` into
#      OUTDIR/shard-i (on requeue or resubmission it continues from OUTDIR/shard-i/checkpoint.bin
#      with `fne sample --resume`), and
#   2. a merge job, started only when every task has succeeded (afterok), running
#      `fne merge --out OUTDIR/merged OUTDIR/shard-*`.
#
# Environment (all optional):
#   SHARDS      number of array tasks (default 8; at most --chains, which must be given
#               explicitly among the sample options when SHARDS > 4, the default chain count)
#   FNE         path of the fne binary (default: target/release/fne next to this script)
#   SBATCH_ARGS extra sbatch options for both jobs, e.g. "--partition=short --account=me"
#   TIME        time limit per task (default 04:00:00); CPUS cpus per task (default 2)
#
# Everything that defines the run (seed, chains, samples, bins, ...) must be the same for all
# tasks: it is, because every task gets the same options. The merged result is then byte for
# byte the unsharded run's (tests/merge_and_reproducibility.rs,
# shards_merge_into_the_unsharded_run_bit_for_bit; on a real Slurm, with a requeued task:
# scripts/slurm-selftest.sh). Give the burn-in explicitly (e.g. --burn-in 200): every shard
# must burn in the same number of sweeps.
set -euo pipefail

if [ $# -lt 2 ]; then
  sed -n '2,25p' "$0" >&2
  exit 2
fi
geometry="$(realpath "$1")"
outdir="$(realpath -m "$2")"
shift 2
shards="${SHARDS:-8}"
here="$(cd "$(dirname "$0")/.." && pwd)"
fne="$(realpath "${FNE:-$here/target/release/fne}")"
time_limit="${TIME:-04:00:00}"
cpus="${CPUS:-2}"

[ -x "$fne" ] || { echo "fne binary not found at $fne (cargo build --release, or set FNE)" >&2; exit 2; }
[ -f "$geometry" ] || { echo "no geometry file $geometry" >&2; exit 2; }
case "$shards" in ''|*[!0-9]*|0) echo "SHARDS must be a positive integer" >&2; exit 2 ;; esac
command -v sbatch >/dev/null || { echo "sbatch not found: run this on the cluster's login node" >&2; exit 2; }
mkdir -p "$outdir/logs"

# The options are passed to the tasks through a file (quoted once, read back with `source`).
printf '%q ' "$@" > "$outdir/sample-options"
printf '%s\n' "$geometry" > "$outdir/geometry"

# The job scripts are bash files: `sbatch --wrap` runs its command with /bin/sh, which on
# Debian is dash (no `set -o pipefail`, no arrays), found by scripts/slurm-selftest.sh.
cat >"$outdir/shard.sbatch" <<'EOF'
#!/usr/bin/env bash
set -euo pipefail
export RAYON_NUM_THREADS="${SLURM_CPUS_PER_TASK:-1}"
dir="$FNE_OUT/shard-$SLURM_ARRAY_TASK_ID"
if [ -f "$dir/checkpoint.bin" ]; then
  echo "continuing $dir from its checkpoint (restart ${SLURM_RESTART_COUNT:-0})"
  exec "$FNE_BIN" sample --resume "$dir" --quiet
fi
eval "set -- $(cat "$FNE_OUT/sample-options")"
exec "$FNE_BIN" sample "$(cat "$FNE_OUT/geometry")" --out "$dir" \
  --shard "$SLURM_ARRAY_TASK_ID/$FNE_SHARDS" --quiet "$@"
EOF
cat >"$outdir/merge.sbatch" <<'EOF'
#!/usr/bin/env bash
set -euo pipefail
dirs=()
for ((i = 0; i < FNE_SHARDS; i++)); do dirs+=("$FNE_OUT/shard-$i"); done
"$FNE_BIN" merge --out "$FNE_OUT/merged" "${dirs[@]}"
EOF

# shellcheck disable=SC2086
array_id=$(sbatch --parsable ${SBATCH_ARGS:-} \
  --job-name=fne-shard --array="0-$((shards - 1))" --requeue \
  --cpus-per-task="$cpus" --time="$time_limit" \
  --output="$outdir/logs/shard-%a.out" \
  --export=ALL,FNE_BIN="$fne",FNE_OUT="$outdir",FNE_SHARDS="$shards" \
  "$outdir/shard.sbatch")

# shellcheck disable=SC2086
merge_id=$(sbatch --parsable ${SBATCH_ARGS:-} \
  --job-name=fne-merge --dependency="afterok:$array_id" \
  --cpus-per-task=1 --time=00:30:00 \
  --output="$outdir/logs/merge.out" \
  --export=ALL,FNE_BIN="$fne",FNE_OUT="$outdir",FNE_SHARDS="$shards" \
  "$outdir/merge.sbatch")

echo "submitted shards: job array $array_id (${shards} tasks), merge: job $merge_id"
echo "results will be in $outdir/merged/ (histograms.csv, summary.json); logs in $outdir/logs/"
