#!/bin/bash
# Independent single-chain runs of `fne sample` on one scene, one per seed, each timed as a
# whole process (CPU seconds, setup included), for work = SE^2 x CPU-s over seeds.
# usage: benches/seeds.sh SCENE.json OUT LABEL "1 2 3 4" [fne sample flags]
#   writes OUT/LABEL-sSEED/ and OUT/LABEL-sSEED.time ("user sys"); then
#   python3 scripts/side_by_side_4096.py OUT/LABEL [OUT/OTHER ...]
set -eu
scene=$1; out=$2; label=$3; seeds=$4; shift 4
fne=${FNE:-target/release/fne}
export RAYON_NUM_THREADS=1
mkdir -p "$out"
for seed in $seeds; do
  d="$out/$label-s$seed"; [ -f "$d/summary.json" ] && continue
  /usr/bin/time -f "%U %S" -o "$d.time" "$fne" sample "$scene" --chains 1 --seed "$seed" \
    --out "$d" --quiet --checkpoint-secs 1e9 "$@"
done
