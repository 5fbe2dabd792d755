#!/usr/bin/env bash
# Row moves (src/nullspace/rows.rs, --row-moves) on the periodic triangular lattice under
# anisotropic stress (issue 13, item 6).
# Usage: benches/rows.sh "L1 L2" "A1 A2 ..." SEEDS [SAMPLES]   (defaults: "32 64", "0 0.25 0.5", 3, 10000)
# Each run: fne sample hex-L-A.json --basis local --chains 1 --samples S --seed K --quiet
# --reflect R [--row-moves on], R in {0, 0.9}, default automatic burn-in, timed by
# /usr/bin/time (user + sys of the whole process, setup included). Runs stay in $OUT
# (default /tmp/fne-rows); TABLE_ONLY=1 prints the table from them without running.
# Prints per (L, anisotropy, rows, reflect): mean over seeds of the bulk ESS of the pooled
# <f^2> (class all), CPU-s, ESS per CPU-s, the ratio to the isotropic run of the same
# variant, and the pooled <f^2> as mean ± SE over seeds.
set -euo pipefail
cd "$(dirname "$0")/.."
LS=${1:-"32 64"}; AS=${2:-"0 0.25 0.5"}; SEEDS=${3:-3}; SAMPLES=${4:-10000}
FNE=${FNE:-$PWD/target/release/fne}
OUT=${OUT:-/tmp/fne-rows}
mkdir -p "$OUT"
export RAYON_NUM_THREADS=1
if [ -z "${TABLE_ONLY:-}" ]; then
  for L in $LS; do
    "$FNE" generate hexagonal --lx "$L" --ly "$L" --out "$OUT/hex-$L-0.json" >/dev/null
    for A in $AS; do
      python3 -c "import json,sys; d=json.load(open(sys.argv[1])); d['target']['anisotropy']=float(sys.argv[3]); json.dump(d,open(sys.argv[2],'w'))" \
        "$OUT/hex-$L-0.json" "$OUT/hex-$L-$A.json" "$A"
      for RM in off on; do for R in 0 0.9; do for K in $(seq 1 "$SEEDS"); do
        D="$OUT/run-$L-$A-$RM-$R-$K"
        [ -f "$D/summary.json" ] && continue
        rm -rf "$D"
        /usr/bin/time -f "%U %S" -o "$D.time" "$FNE" sample "$OUT/hex-$L-$A.json" --basis local \
          --chains 1 --samples "$SAMPLES" --seed "$K" --quiet --reflect "$R" --row-moves "$RM" --out "$D"
      done; done; done
    done
  done
fi
python3 - "$OUT" "$LS" "$AS" "$SEEDS" <<'P'
import json, math, sys
out, Ls, As, seeds = sys.argv[1], sys.argv[2].split(), sys.argv[3].split(), int(sys.argv[4])
def run(L, A, rm, r, k):
    d = json.load(open(f"{out}/run-{L}-{A}-{rm}-{r}-{k}/summary.json"))
    u, s = map(float, open(f"{out}/run-{L}-{A}-{rm}-{r}-{k}.time").read().split()[-2:])
    c = [x for x in d["results"]["classes"] if x["name"] == "all"][0]
    return (c["second_moment_diag"]["ess_bulk"], c["second_moment_diag"]["rhat"], u + s, c["second_moment"],
            d["results"]["burn_in"]["sweeps"], d["moves_per_sweep"])
print("| L | anisotropy | rows | reflect | moves/sweep | seeds | burn-in sweeps per seed | ESS <f²> per seed | R̂ max | CPU-s mean | ESS/CPU-s | vs isotropic, same variant | vs isotropic default (rows off) | <f²> mean ± SE over seeds |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
iso = {}
for L in Ls:
    for A in As:
        for rm in ("off", "on"):
            for r in ("0", "0.9"):
                rs = [run(L, A, rm, r, k) for k in range(1, seeds + 1)]
                ess = [x[0] for x in rs]; cpu = sum(x[2] for x in rs) / seeds
                rate = sum(ess) / seeds / cpu
                m = [x[3] for x in rs]; mm = sum(m) / seeds
                se = math.sqrt(sum((v - mm) ** 2 for v in m) / (seeds - 1) / seeds) if seeds > 1 else float("nan")
                if float(A) == 0: iso[(L, rm, r)] = rate
                ratio = rate / iso[(L, rm, r)] if (L, rm, r) in iso else float("nan")
                base = rate / iso[(L, "off", r)] if (L, "off", r) in iso else float("nan")
                print(f"| {L}x{L} | {A} | {rm} | {r} | {rs[0][5]} | {seeds} | {', '.join(str(x[4]) for x in rs)} "
                      f"| {', '.join(f'{e:.0f}' for e in ess)} | {max(x[1] for x in rs):.3f} "
                      f"| {cpu:.2f} | {rate:.1f} | {ratio:.2f} | {base:.2f} | {mm:.5f} ± {se:.5f} |")
P
