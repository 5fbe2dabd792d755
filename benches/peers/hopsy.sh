#!/usr/bin/env bash
# Peer comparison: the same scene with fne and with hopsy (benches/peers/hopsy_compare.py).
# Usage: benches/peers/hopsy.sh GEOMETRY|hex:L [BUDGET_S] [FNE_SAMPLES] [METHODS] [BASIS]
#   hex:L generates the periodic hexagonal L x L lattice (N = L^2 disks).
#   BUDGET_S: hopsy sampling seconds per method (default 30); FNE_SAMPLES per chain (2000).
#   METHODS: comma-separated hopsy proposal class names (default coordinate and isotropic
#   hit-and-run); BASIS: fne --basis (default local).
#   FNE_ARGS: extra `fne sample` flags (e.g. "--coarse-levels 0").
#   Rates are reported per wall second (fne: 2 chains on 2 threads; hopsy: 1 process) and per
#   CPU second (fne: user+sys of the whole `fne sample` process, setup and burn-in included;
#   hopsy: process CPU time of its measured sampling call).
#   HOPSY_BASIS=wheel: give hopsy fne's wheel basis (fne export --basis-out) instead of the
#   dense orthonormal null space (scipy SVD, infeasible at N = 4096). HOPSY_BASIS=wheel-qr:
#   an orthonormal basis from numpy's QR of the wheel basis (what a hopsy user would sample
#   in, as with the SVD, but feasible at N = 4096).
#   HOPSY_START=fne: start hopsy's chains from equilibrated fne states (the last sample of two
#   extra one-chain fne runs, seeds 101 and 102, START_BURN burn-in sweeps, default 2000)
#   instead of the interior point x0: removes hopsy's burn-in transient (not charged to it).
#   HOPSY_SAVE=PATH.npy: keep hopsy's forces (float32) for re-analysis.
# Creates a venv in ${VENV:-/tmp/fne-hopsy-venv} with hopsy, numpy and scipy.
set -euo pipefail
cd "$(dirname "$0")/../.."
GEOM=$1; BUDGET=${2:-30}; SAMPLES=${3:-2000}
METHODS=${4:-UniformCoordinateHitAndRunProposal,UniformHitAndRunProposal}; BASIS=${5:-local}
VENV=${VENV:-/tmp/fne-hopsy-venv}
FNE=./target/release/fne
[ -x "$FNE" ] || cargo build --release
[ -x "$VENV/bin/python" ] || { python3 -m venv "$VENV"; "$VENV/bin/pip" install -q hopsy numpy scipy; }
TMP=$(mktemp -d /tmp/fne-peer.XXXXXX)
if [[ $GEOM == hex:* ]]; then
  l=${GEOM#hex:}; "$FNE" generate hexagonal --lx "$l" --ly "$l" --out "$TMP/geom.json" 2>/dev/null
  GEOM=$TMP/geom.json
fi
EXTRA=()
if [[ ${HOPSY_BASIS:-orthonormal} == wheel || ${HOPSY_BASIS:-} == wheel-qr ]]; then
  "$FNE" export "$GEOM" --out "$TMP/polytope.json" --basis-out "$TMP/basis.json"
  EXTRA=(--basis "$TMP/basis.json")
  [[ $HOPSY_BASIS == wheel-qr ]] && EXTRA+=(--orthonormalize)
else
  "$FNE" export "$GEOM" --out "$TMP/polytope.json"
fi
/usr/bin/time -f "%U %S" -o "$TMP/fne-cpu.txt" \
  "$FNE" sample "$GEOM" --out "$TMP/fne" --basis "$BASIS" --samples "$SAMPLES" --burn-in 200 \
  --chains 2 --checkpoint-secs 1e9 --quiet ${FNE_ARGS:-}
if [[ ${HOPSY_START:-x0} == fne ]]; then
  for i in 1 2; do
    "$FNE" sample "$GEOM" --out "$TMP/start-$i" --basis "$BASIS" --samples 20 --chains 1 \
      --seed $((100 + i)) --burn-in "${START_BURN:-2000}" --checkpoint-secs 1e9 --quiet
  done
  EXTRA+=(--start "$TMP/start-1/last-sample.csv,$TMP/start-2/last-sample.csv")
fi
[ -n "${HOPSY_SAVE:-}" ] && EXTRA+=(--save "$HOPSY_SAVE")
"$VENV/bin/python" benches/peers/hopsy_compare.py "$TMP/polytope.json" "$TMP/fne" \
  --budget "$BUDGET" --methods "$METHODS" --fne-cpu "$TMP/fne-cpu.txt" "${EXTRA[@]}"
rm -rf "$TMP"
