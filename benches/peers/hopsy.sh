#!/usr/bin/env bash
# Peer comparison: sample the polytope of `fne export` with hopsy and report ESS/s.
# Usage: benches/peers/hopsy.sh GEOMETRY [SAMPLES] [THINNING]
# Creates a venv in ${VENV:-/tmp/fne-hopsy-venv} with hopsy and numpy.
set -euo pipefail
cd "$(dirname "$0")/../.."
GEOM=$1; SAMPLES=${2:-1000}; THIN=${3:-1}
VENV=${VENV:-/tmp/fne-hopsy-venv}
[ -x "$VENV/bin/python" ] || { python3 -m venv "$VENV"; "$VENV/bin/pip" install -q hopsy numpy; }
OUT=$(mktemp /tmp/fne-polytope.XXXXXX.json)
./target/release/fne export "$GEOM" --out "$OUT"
"$VENV/bin/python" - "$OUT" "$SAMPLES" "$THIN" <<'PY'
import json, sys, time
import numpy as np, hopsy
path, n_samples, thin = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
e = json.load(open(path))
n = e["n_forces"]
A_eq = np.zeros((e["n_eq"], n))
A_eq[e["eq_rows"], e["eq_cols"]] = e["eq_vals"]
b_eq = np.array(e["b_eq"])
t0 = time.time()
# f >= 0  <=>  -f <= 0
problem = hopsy.Problem(-np.eye(n), np.zeros(n))
problem = hopsy.add_equality_constraints(problem, A_eq, b_eq)
x0 = np.array(e["interior_point"]) if e["interior_point"] else hopsy.compute_chebyshev_center(problem)
setup = time.time() - t0
best = None
for name, prop in [("coordinate hit-and-run", hopsy.UniformCoordinateHitAndRunProposal),
                   ("hit-and-run", hopsy.UniformHitAndRunProposal)]:
    chains = [hopsy.MarkovChain(problem, prop, starting_point=x0) for _ in range(2)]
    rngs = [hopsy.RandomNumberGenerator(seed=11 + i) for i in range(2)]
    t1 = time.time()
    acc, s = hopsy.sample(chains, rngs, n_samples=n_samples, thinning=thin)
    dt = time.time() - t1
    ess = np.asarray(hopsy.ess(s)).ravel()
    slow = float(np.min(ess))
    print(f"hopsy {name}: dim {s.shape[-1]}, {n_samples} samples x 2 chains, thinning {thin}, "
          f"{dt:.1f} s, min ESS {slow:.1f}, ESS/s (slowest coordinate) {slow/dt:.3g}; setup {setup:.1f} s")
    if best is None or slow / dt > best[1]:
        best = (name, slow / dt)
print(f"best: {best[0]} {best[1]:.3g} ESS/s")
PY
rm -f "$OUT"
