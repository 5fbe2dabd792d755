#!/bin/bash
# Side by side on one packing: the patch route with the localised complement (radius R) and
# without it, S seeds, one chain, fixed burn-in (docs/patches.md, "The localised complement").
# usage: benches/patch-complement.sh SCENE.json OUT "12 0" "1 2 3 4" [extra fne sample flags]
# then:  python3 scripts/side_by_side_4096.py OUT/r12 OUT/r0
set -eu
scene=$1; out=$2; radii=$3; seeds=$4; shift 4
fne=${FNE:-target/release/fne}
export RAYON_NUM_THREADS=1
mkdir -p "$out"
for seed in $seeds; do for r in $radii; do
  d="$out/r$r-s$seed"; [ -f "$d/summary.json" ] && continue
  /usr/bin/time -f "%U %S" -o "$d.time" "$fne" sample "$scene" --basis patches \
    --complement-radius "$r" --chains 1 --burn-in 6400 --samples 12000 --seed "$seed" \
    --out "$d" --quiet --checkpoint-secs 1e9 "$@"
done; done
