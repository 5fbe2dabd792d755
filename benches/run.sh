#!/usr/bin/env bash
# End-to-end benchmarks of `fne sample` (docs/benchmarks.md).
#
# Usage: benches/run.sh [OUTDIR]   (default /tmp/fne-bench)
# Env:   SCALE=1 multiplies every sample count (SCALE=0.5 halves them); CHAINS=2.
#        ONLY="hex-4096 hex-16384" restricts the scenes.
#
# For each scene it records: basis, forces, dimension, setup seconds, chain seconds
# (burn-in + sampling, no checkpoint writes), CPU seconds of the whole process (user + sys,
# every thread, setup included: the number to compare on a shared machine), moves/s, ESS of
# the slowest force and of the pooled <f^2> of all forces (R-hat of <f^2> next to it), ESS/s
# (ESS over chain seconds), ESS per CPU second, peak RSS (/usr/bin/time -v).
# Needs: cargo build --release, python3, /usr/bin/time (apt-get install time).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-/tmp/fne-bench}
SCALE=${SCALE:-1}
CHAINS=${CHAINS:-2}
FNE=./target/release/fne
mkdir -p "$OUT"
[ -x "$FNE" ] || cargo build --release
[ -x /usr/bin/time ] || { echo "need /usr/bin/time (apt-get install time)"; exit 1; }

# name | geometry | basis | samples | burn-in sweeps
SCENES=(
  "snooker-3|geometries/snooker-3.json|auto|20000|200"
  "snooker-6|geometries/snooker-6.json|auto|20000|200"
  "jammed-256|geometries/jammed-256.json|auto|20000|200"
  "hex-256-dense|hex:16|dense|200|50"
  "hex-256|hex:16|local|4000|200"
  "hex-1024|hex:32|local|2000|200"
  "hex-4096|hex:64|local|1000|200"
  "hex-16384|hex:128|local|400|500"
  "hex-65536|hex:256|local|200|1000"
  "hex-256-projected|hex:16|projected|200|50"
  "hex-1024-projected|hex:32|projected|100|20"
  "diluted-16-dense|geometries/diluted-16x16.json|dense|400|50"
  "diluted-16-projected|geometries/diluted-16x16.json|projected|400|50"
)

row() { # name dir time-file
  python3 - "$1" "$2" "$3" <<'PY'
import json, re, sys
name, d, tf = sys.argv[1:]
s = json.load(open(f"{d}/summary.json")); t = json.load(open(f"{d}/timing.json"))
r = s["results"]; c = s["counts"]
moves = sum(ch["moves"] for ch in r["chains"])
cs = t["chain_seconds_this_process"]
tt = open(tf).read()
cpu = float(re.search(r"User time \(seconds\): ([\d.]+)", tt).group(1)) + float(re.search(r"System time \(seconds\): ([\d.]+)", tt).group(1))
all_ = [k for k in r["classes"] if k["name"] == "all"][0]
ess_all = all_["second_moment_diag"]["ess_bulk"] or float("nan")
rh = all_["second_moment_diag"].get("rhat") or float("nan")
sf = r["slowest_force"]["ess"] if r["slowest_force"] else float("nan")
rss = int(re.search(r"Maximum resident set size \(kbytes\): (\d+)", tt).group(1)) / 1024
print(f"| {name} | {c['basis']} | {c['n_forces']} | {c['dimension']} | {t['setup_seconds']:.2f} | {cs:.2f} | {cpu:.2f} | "
      f"{moves/cs:.3g} | {sf:.0f} | {ess_all:.0f} ({rh:.3f}) | {sf/cs:.3g} | {ess_all/cs:.3g} | {sf/cpu:.3g} | {ess_all/cpu:.3g} | {rss:.0f} |")
PY
}

echo "| scene | basis | forces | dim | setup s | chain s | CPU s | moves/s | ESS slowest | ESS <f^2> (R-hat) | ESS/s slowest | ESS/s <f^2> | ESS/CPU-s slowest | ESS/CPU-s <f^2> | peak MB |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for spec in "${SCENES[@]}"; do
  IFS='|' read -r name geom basis samples burn <<<"$spec"
  if [ -n "${ONLY:-}" ] && [[ " $ONLY " != *" $name "* ]]; then continue; fi
  if [[ $geom == hex:* ]]; then
    l=${geom#hex:}; g="$OUT/hex-$l.json"
    [ -f "$g" ] || "$FNE" generate hexagonal --lx "$l" --ly "$l" --out "$g" 2>/dev/null
    geom=$g
  fi
  samples=$(python3 -c "print(max(20, int($samples * $SCALE)))")
  d="$OUT/$name"; rm -rf "$d"
  /usr/bin/time -v -o "$OUT/$name.time" "$FNE" sample "$geom" --out "$d" --basis "$basis" \
    --samples "$samples" --burn-in "$burn" --chains "$CHAINS" --checkpoint-secs 1e9 --quiet
  row "$name" "$d" "$OUT/$name.time" | tee -a "$OUT/table.md"
done
