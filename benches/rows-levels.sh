#!/usr/bin/env bash
# Which row families get transfer columns (issue 13 item 6, session 9): two fne binaries
# side by side on the periodic triangular lattice, `fne sample` defaults (--row-moves auto,
# so rows only under anisotropy) with --reflect 0.9.
# Usage: OLD=path NEW=path benches/rows-levels.sh "L1 L2" "A1 A2 ..." SEEDS [SAMPLES]
#   (defaults "32 64", "0 0.25 0.5", 5, 10000; OLD defaults to NEW = target/release/fne)
# Each run: fne sample hex-L-A.json --basis local --chains 1 --samples S --seed K --quiet
# --reflect 0.9, default automatic burn-in, RAYON_NUM_THREADS=1, nice 10, timed by
# /usr/bin/time (user + sys of the whole process, setup included). Seeds are the outer loop
# and the two binaries alternate, so both see the same machine load. Isotropic targets
# (A = 0, no rows) run with NEW only. Runs stay in $OUT (default /tmp/fne-rows-levels);
# TABLE_ONLY=1 prints the table from them without running.
# Prints per (L, A, binary): moves per sweep, row columns, families given rows, burn-in,
# ESS of the pooled <f^2> (class all, second_moment_diag.ess_bulk) per seed, R-hat max, mean
# CPU-s, ESS/CPU-s = mean ESS / mean CPU-s, its ratio to the isotropic run at the same L,
# and the pooled <f^2> as mean ± SE over seeds.
set -euo pipefail
cd "$(dirname "$0")/.."
LS=${1:-"32 64"}; AS=${2:-"0 0.25 0.5"}; SEEDS=${3:-5}; SAMPLES=${4:-10000}
NEW=${NEW:-$PWD/target/release/fne}; OLD=${OLD:-$NEW}
OUT=${OUT:-/tmp/fne-rows-levels}
mkdir -p "$OUT"
export RAYON_NUM_THREADS=1
if [ -z "${TABLE_ONLY:-}" ]; then
  for L in $LS; do
    "$NEW" generate hexagonal --lx "$L" --ly "$L" --out "$OUT/hex-$L-0.json" >/dev/null
    for A in $AS; do
      python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d['target']['anisotropy']=float(sys.argv[3]); json.dump(d,open(sys.argv[2],'w'))" \
        "$OUT/hex-$L-0.json" "$OUT/hex-$L-$A.json" "$A"
    done
  done
  for K in $(seq 1 "$SEEDS"); do for L in $LS; do for A in $AS; do
    for V in new old; do
      if [ "$V" = old ] && python3 -c "import sys; sys.exit(float(sys.argv[1]) != 0)" "$A"; then continue; fi
      B=$NEW; [ "$V" = old ] && B=$OLD
      D="$OUT/run-$V-$L-$A-$K"
      [ -f "$D/summary.json" ] && continue
      rm -rf "$D"
      nice -n 10 /usr/bin/time -f "%U %S" -o "$D.time" "$B" sample "$OUT/hex-$L-$A.json" --basis local \
        --chains 1 --samples "$SAMPLES" --seed "$K" --quiet --reflect 0.9 --out "$D"
    done
  done; done; done
fi
python3 - "$OUT" "$LS" "$AS" "$SEEDS" <<'P'
import json, math, sys
out, Ls, As, seeds = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), int(sys.argv[4])
def run(v, L, A, k):
    d = json.load(open(f"{out}/run-{v}-{L}-{A}-{k}/summary.json"))
    u, s = map(float, open(f"{out}/run-{v}-{L}-{A}-{k}.time").read().split()[-2:])
    c = [x for x in d["results"]["classes"] if x["name"] == "all"][0]
    rm = d.get("counts", {}).get("row_moves") or {}
    return (c["second_moment_diag"]["ess_bulk"], c["second_moment_diag"]["rhat"], u + s, c["second_moment"],
            d["results"]["burn_in"]["sweeps"], d["moves_per_sweep"], rm.get("columns", 0), rm.get("loaded_families", rm.get("coarse_families", "-")))
print("| L | anisotropy | binary | moves/sweep | row columns | families with rows | burn-in sweeps per seed | ESS <f²> per seed | R̂ max | CPU-s mean | ESS/CPU-s | vs isotropic | <f²> mean ± SE over seeds |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
iso = {}
for L in Ls:
    for A in As:
        for v in (("new",) if float(A) == 0 else ("old", "new")):
            rs = [run(v, L, A, k) for k in range(1, seeds + 1)]
            ess = [x[0] for x in rs]; cpu = sum(x[2] for x in rs) / seeds
            rate = sum(ess) / seeds / cpu
            m = [x[3] for x in rs]; mm = sum(m) / seeds
            se = math.sqrt(sum((x - mm) ** 2 for x in m) / (seeds - 1) / seeds) if seeds > 1 else float("nan")
            if float(A) == 0: iso[L] = rate
            fam = rs[0][7] if v == "new" else ("all" if rs[0][6] else "-")
            print(f"| {L}x{L} | {A} | {v} | {rs[0][5]} | {rs[0][6]} | {fam} | {', '.join(str(x[4]) for x in rs)} "
                  f"| {', '.join(f'{e:.0f}' for e in ess)} | {max(x[1] for x in rs):.3f} "
                  f"| {cpu:.2f} | {rate:.1f} | {rate / iso[L]:.2f} | {mm:.5f} ± {se:.5f} |")
P
