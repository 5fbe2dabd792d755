#!/usr/bin/env bash
# Issue 13's side-by-side table: fne against hopsy on the same polytope, the same observable.
#
#   benches/peers/side_by_side.sh [SCENE ...]      (default: every scene, in priority order)
#
# Scenes: j256 (geometries/jammed-256.json), j1024 / j4096 / j16384 (`fne generate jammed --n N
# --seed 1`), hL-A (`fne generate hexagonal --lx L --ly L` with the target's anisotropy set to A,
# e.g. h16-0.25), dil16 (geometries/diluted-16x16.json).
#
# Work scenes (all but j4096, j16384): fne runs `fne sample SCENE --chains 1 --samples S --seed K
# --reflect 0.9 --checkpoint-secs 1e9 --quiet` (otherwise its defaults: automatic burn-in, basis,
# moves and rounding), RAYON_NUM_THREADS=1, seeds 1..SEEDS, one at a time, timed by /usr/bin/time
# (user + sys of the whole process, setup included). Observable: the pooled var(f/<f>) of class
# `all` (variance / mean^2 of summary.json). fne's SE = sd over seeds / sqrt(seeds); work = SE^2 x
# mean CPU-s. hopsy (benches/peers/hopsy_side.py, if HOPSY_BUDGET > 0): one chain of coordinate
# hit-and-run on the orthonormal SVD basis of `fne export SCENE`, thinning D, HOPSY_BUDGET measured
# CPU seconds; its SE from 40 batch means; its SVD, calibration and burn-in are not charged.
#
# Target scenes (j4096, j16384): `fne sample SCENE --target-ess 400 --reflect 0.9 --seed K
# --checkpoint-secs 1e9 --quiet` (4 chains, one thread), CPU-s to the stop, and the columns of the
# issue: R-hat and bulk ESS of the pooled <f^2> and of every class mean.
#
# Runs whose summary.json (fne) or hopsy.json exist are kept; TABLE_ONLY=1 only prints the table.
# Environment: FNE (binary), OUT (default /tmp/peer), VENV (hopsy venv, default
# /tmp/fne-hopsy-venv, created with pip if missing), SEEDS, SAMPLES, HOPSY_BUDGET (override the
# scene's), STAGE (fne, hopsy or both: run only one side, e.g. the two in parallel), DATA (copy the per-scene fne-runs.csv / hopsy.json / target-runs.csv there).
set -euo pipefail
here=$(cd "$(dirname "$0")/../.." && pwd)
FNE=${FNE:-$here/target/release/fne}
OUT=${OUT:-/tmp/peer}
VENV=${VENV:-/tmp/fne-hopsy-venv}
export RAYON_NUM_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
mkdir -p "$OUT/scenes"
all="j256 j1024 h16-0 h16-0.25 h16-0.5 j4096 h32-0 h32-0.25 h32-0.5 dil16 h64-0 h64-0.25 h64-0.5 j16384"
scenes=${*:-$all}

# SCENE -> "samples seeds hopsy_budget mode"
config() {
  case $1 in
    j256) echo "200000 12 80 work" ;;
    j1024) echo "40000 12 100 work" ;;
    h16-*) echo "100000 12 80 work" ;;
    h32-*) echo "50000 8  40 work" ;;
    dil16) echo "20000 12 80 work" ;;
    h64-*) echo "20000 4 0 work" ;;
    j4096) echo "1000 1 0 target" ;;
    j16384) echo "1000 1 0 target" ;;
    *) echo "unknown scene $1" >&2; exit 2 ;;
  esac
}

# SCENE -> path of its packing file (generated once into $OUT/scenes)
geometry() {
  local s=$1 g=$OUT/scenes/$1.json
  if [ ! -f "$g" ]; then
    case $s in
      j256) cp "$here/geometries/jammed-256.json" "$g" ;;
      dil16) cp "$here/geometries/diluted-16x16.json" "$g" ;;
      j*) nice -n 10 /usr/bin/time -f "%U %S %e" -o "$g.gen.time" \
            "$FNE" generate jammed --n "${s#j}" --seed 1 --out "$g.tmp" > "$g.gen.log" 2>&1
          mv "$g.tmp" "$g" ;;
      h*) local l=${s%%-*}; l=${l#h}
          "$FNE" generate hexagonal --lx "$l" --ly "$l" --out "$g.tmp" --quiet
          python3 - "$g.tmp" "${s#*-}" <<'EOF'
import json, sys
p = json.load(open(sys.argv[1]))
p["target"]["anisotropy"] = float(sys.argv[2])
json.dump(p, open(sys.argv[1], "w"))
EOF
          mv "$g.tmp" "$g" ;;
    esac
  fi
  echo "$g"
}

run_fne() {  # SCENE GEOM SAMPLES SEED MODE
  local d=$OUT/$1/fne-s$3-seed$4
  [ -f "$d/summary.json" ] && return 0
  rm -rf "$d"
  local extra=(--chains 1 --samples "$3")
  [ "$5" = target ] && extra=(--target-ess 400 --samples "$3")
  if ! nice -n 10 /usr/bin/time -f "%U %S %e" -o "$d.time" "$FNE" sample "$2" "${extra[@]}" \
      --seed "$4" --reflect 0.9 --checkpoint-secs 1e9 --quiet --out "$d" > "$d.log" 2>&1; then
    echo "# $1 seed $4 failed: $(tail -n 3 "$d.log" | tr '\n' ' ')"
  fi
}

run_hopsy() {  # SCENE GEOM BUDGET
  local r=$OUT/$1/hopsy-b$3.json
  [ -f "$r" ] && return 0
  [ -x "$VENV/bin/python" ] || { python3 -m venv "$VENV"; "$VENV/bin/pip" install -q hopsy numpy scipy; }
  [ -f "$OUT/$1/export.json" ] || "$FNE" export "$2" --out "$OUT/$1/export.json" > /dev/null
  nice -n 10 /usr/bin/time -f "%U %S %e" -o "$r.time" "$VENV/bin/python" \
    "$here/benches/peers/hopsy_side.py" "$OUT/$1/export.json" "$r.tmp" --budget "$3" \
    > "$OUT/$1/hopsy-b$3.log" 2>&1 && mv "$r.tmp" "$r" || echo "# $1 hopsy failed: $(tail -n 3 "$OUT/$1/hopsy-b$3.log" | tr '\n' ' ')"
}

echo "# $(date -u '+%Y-%m-%d %H:%M UTC'), $(getconf _NPROCESSORS_ONLN) cores, load average at start: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "# binary $FNE ($("$FNE" --version)), git $(git -C "$here" rev-parse --short HEAD)"
rows=()
for s in $scenes; do
  read -r samples seeds budget mode <<< "$(config "$s")"
  samples=${SAMPLES:-$samples}; seeds=${SEEDS:-$seeds}
  [ "$mode" = work ] && budget=${HOPSY_BUDGET:-$budget}
  mkdir -p "$OUT/$s"
  if [ "${TABLE_ONLY:-0}" != 1 ]; then
    g=$(geometry "$s")
    if [ "${STAGE:-both}" != hopsy ]; then
      for k in $(seq 1 "$seeds"); do run_fne "$s" "$g" "$samples" "$k" "$mode"; done
    fi
    if [ "$budget" != 0 ] && [ "${STAGE:-both}" != fne ]; then run_hopsy "$s" "$g" "$budget"; fi
  fi
  rows+=("$s:$samples:$seeds:$budget:$mode")
  echo "# $s done $(date -u +%H:%M), load $(cut -d' ' -f1-3 /proc/loadavg)"
done
python3 "$here/benches/peers/side_by_side_table.py" "$OUT" "${rows[@]}"
if [ -n "${DATA:-}" ]; then
  mkdir -p "$DATA"
  for s in $scenes; do
    for f in "$OUT/$s"/fne-runs.csv "$OUT/$s"/target-runs.csv "$OUT/$s"/hopsy-b*.json; do
      [ -f "$f" ] && cp "$f" "$DATA/$s-$(basename "$f")"
    done
  done
  cp "$OUT/table.md" "$DATA/table.md"
fi
