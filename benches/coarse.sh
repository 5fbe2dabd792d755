#!/usr/bin/env bash
# Wheels only vs wheels + coarse hats (src/nullspace/multiscale.rs) on the hexagonal L x L lattice.
# Usage: benches/coarse.sh L [SAMPLES] [BURN_IN]   (defaults 4000, 200; 2 chains)
# Prints per variant: CPU seconds of the whole `fne sample` (perf stat task-clock, both
# threads), ESS of the slowest force (batch means) and bulk ESS / R-hat / value of the pooled
# <f^2>, and the ESS per CPU second of each.
set -euo pipefail
cd "$(dirname "$0")/.."
L=$1; SAMPLES=${2:-4000}; BURN=${3:-200}
FNE=${FNE:-./target/release/fne}
[ -x "$FNE" ] || cargo build --release
TMP=$(mktemp -d /tmp/fne-coarse.XXXXXX)
"$FNE" generate hexagonal --lx "$L" --ly "$L" --out "$TMP/g.json" >/dev/null 2>&1
for lv in 0 8; do
  perf stat -x, -e task-clock -o "$TMP/perf" "$FNE" sample "$TMP/g.json" --samples "$SAMPLES" \
    --burn-in "$BURN" --chains 2 --coarse-levels "$lv" --out "$TMP/o$lv" --quiet --checkpoint-secs 1e9
  python3 - "$TMP/o$lv" "$TMP/perf" "$L" "$lv" <<'P'
import json, sys
d = json.load(open(sys.argv[1] + "/summary.json"))
cpu = float(open(sys.argv[2]).read().strip().splitlines()[-1].split(",")[0]) / 1000
r = d["results"]; c = [x for x in r["classes"] if x["name"] == "all"][0]
m2 = c["second_moment_diag"]; s = r["slowest_force"]["ess"]
print(f"| hex-{int(sys.argv[3])**2} | {sys.argv[4]} | {d['moves_per_sweep']} | {cpu:.2f} | {s:.0f} | {s/cpu:.1f} "
      f"| {c['second_moment']:.5f} | {m2['rhat']:.3f} | {m2['ess_bulk']:.0f} | {m2['ess_bulk']/cpu:.1f} |")
P
done
rm -rf "$TMP"
