#!/usr/bin/env bash
# Rounding measurements (docs/benchmarks.md, "Rounding"): near-threshold scenes sampled
# with and without rounding by examples/rounding_bench.rs, same seeds.
#
# Usage: benches/rounding.sh [OUTDIR] [JAMMED]   (default /tmp/fne-rounding; JAMMED is the
# path of a jammed packing, default geometries/jammed-256.json, skipped if absent)
# Env:   SAMPLES=10000 CHAINS=4 SEEDS="1 2".
# Needs: cargo build --release --example rounding_bench, python3.
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-/tmp/fne-rounding}
JAM=${2:-geometries/jammed-256.json}
SAMPLES=${SAMPLES:-10000}
CHAINS=${CHAINS:-4}
SEEDS=${SEEDS:-1 2}
FNE=./target/release/fne
BENCH=./target/release/examples/rounding_bench
mkdir -p "$OUT"
cargo build --release --quiet
cargo build --release --quiet --example rounding_bench

# scene file with the target's anisotropy set to TAU: with_tau IN OUT TAU
with_tau() {
  python3 - "$1" "$2" "$3" <<'PY'
import json, sys
g = json.load(open(sys.argv[1]))
g["target"]["anisotropy"] = float(sys.argv[3])
g["name"] += "-tau" + sys.argv[3]
json.dump(g, open(sys.argv[2], "w"))
PY
}
# tau_c from `fne threshold` (threshold.json tau_max / tau_min): tau_c FILE max|min
tau_c() {
  "$FNE" threshold "$1" --out "$OUT/thr" --quiet
  python3 -c "import json; print(repr(json.load(open('$OUT/thr/threshold.json'))['threshold']['tau_$2']))"
}

"$FNE" generate hexagonal --lx 6 --ly 6 --angle 0 --out "$OUT/hex6-0.json" --quiet
"$FNE" generate hexagonal --lx 6 --ly 6 --angle 15 --out "$OUT/hex6-15.json" --quiet
SCENES=()
for a in 0 15; do
  # tau_c: 1 at 0 degrees, 1/sqrt(3) at 15 degrees (docs/threshold.md, closed form)
  tc=$(python3 -c "import math; print(1.0 if $a == 0 else 1/math.sqrt(3))")
  for e in 1e-3 1e-6; do
    t=$(python3 -c "print(repr($tc * (1 - $e)))")
    with_tau "$OUT/hex6-$a.json" "$OUT/hex6-$a-$e.json" "$t"
    SCENES+=("$OUT/hex6-$a-$e.json")
  done
done
tmin=$(tau_c geometries/diluted-16x16.json min)
for e in 1e-3 1e-6; do
  with_tau geometries/diluted-16x16.json "$OUT/dil-min-$e.json" "$(python3 -c "print(repr($tmin * (1 - $e)))")"
  SCENES+=("$OUT/dil-min-$e.json")
done
if [ -f "$JAM" ]; then
  tc=$(tau_c "$JAM" max)
  for e in 1e-3 1e-6; do
    with_tau "$JAM" "$OUT/jam-max-$e.json" "$(python3 -c "print(repr($tc * (1 - $e)))")"
    SCENES+=("$OUT/jam-max-$e.json")
  done
  SCENES+=("$JAM")
fi
SCENES+=(geometries/diluted-16x16.json geometries/snooker-6.json geometries/fcc-2.json)
"$FNE" generate hexagonal --lx 6 --ly 6 --out "$OUT/hex6-iso.json" --quiet
SCENES+=("$OUT/hex6-iso.json")

for s in "${SCENES[@]}"; do
  first=1
  for seed in $SEEDS; do
    v=off,on
    [ $first = 1 ] && v=off,cov,affine,on
    "$BENCH" "$s" "$SAMPLES" "$CHAINS" "$seed" "$v" | tee -a "$OUT/results.txt"
    first=0
  done
done
