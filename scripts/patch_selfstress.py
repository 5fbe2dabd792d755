"""Local self-stresses of a jammed packing: for square patches of side s, the dimension of the
self-stress space supported inside the patch (contacts with both ends inside, no wrap)."""
import json, sys
import numpy as np
p = json.load(open(sys.argv[1]))
L = np.array(p["periodic_box"])
X = np.array([q["position"] for q in p["particles"]])
C = p["contacts"]
N = len(X)
ci = np.array([c["i"] for c in C]); cj = np.array([c["j"] for c in C])
sh = np.array([c["shift"] for c in C], float)
d = X[cj] + sh * L - X[ci]
nrm = d / np.linalg.norm(d, axis=1)[:, None]
def local_dim(lo, s):
    # particles with positions in [lo, lo+s) (periodic), unwrapped relative to lo
    rel = (X - lo) % L
    inside = np.all(rel < s, axis=1)
    idx = np.where(inside)[0]
    # contacts with both inside and not crossing the patch's wrap
    ok = inside[ci] & inside[cj]
    rj = rel[cj] ; ri = rel[ci]
    ok &= np.all(np.abs(ri + d - rj) < 1e-6, axis=1)
    cs = np.where(ok)[0]
    if len(cs) == 0:
        return 0, len(idx), 0
    pos = -np.ones(N, int); pos[idx] = np.arange(len(idx))
    A = np.zeros((2 * len(idx), len(cs)))
    for k, c in enumerate(cs):
        a, b = pos[ci[c]], pos[cj[c]]
        A[2*a:2*a+2, k] += -nrm[c]; A[2*b:2*b+2, k] += nrm[c]
    sv = np.linalg.svd(A, compute_uv=False)
    r = np.sum(sv > 1e-9 * sv[0])
    return len(cs) - r, len(idx), len(cs)
for frac in [float(x) for x in sys.argv[2:]]:
    s = frac * L[0]
    dims = []
    for k in range(6):
        lo = np.random.default_rng(k).random(2) * L
        dims.append(local_dim(lo, s))
    dd = [x[0] for x in dims]
    print(f"side {frac:.3f} L: particles ~{np.mean([x[1] for x in dims]):.0f}, contacts ~{np.mean([x[2] for x in dims]):.0f}, local self-stresses {dd}")

def local_vectors(lo, s):
    rel = (X - lo) % L
    inside = np.all(rel < s, axis=1)
    idx = np.where(inside)[0]
    ok = inside[ci] & inside[cj]
    ok &= np.all(np.abs(rel[ci] + d - rel[cj]) < 1e-6, axis=1)
    cs = np.where(ok)[0]
    if len(cs) == 0:
        return np.zeros((len(C), 0))
    pos = -np.ones(N, int); pos[idx] = np.arange(len(idx))
    A = np.zeros((2 * len(idx), len(cs)))
    for k, c in enumerate(cs):
        a, b = pos[ci[c]], pos[cj[c]]
        A[2*a:2*a+2, k] += -nrm[c]; A[2*b:2*b+2, k] += nrm[c]
    u, sv, vt = np.linalg.svd(A)
    r = np.sum(sv > 1e-9 * sv[0])
    V = vt[r:].T
    out = np.zeros((len(C), V.shape[1])); out[cs] = V
    return out
import os
if os.environ.get("SPAN"):
    for side, stride in [(0.25, 0.125), (0.375, 0.125), (0.25, 0.0625)]:
        vs = []
        k = int(round(1 / stride))
        for a in range(k):
            for b in range(k):
                vs.append(local_vectors(np.array([a, b]) * stride * L, side * L[0]))
        W = np.hstack(vs)
        sv = np.linalg.svd(W, compute_uv=False)
        r = np.sum(sv > 1e-8 * sv[0])
        nnz = np.mean(np.sum(np.abs(W) > 1e-12, axis=0))
        print(f"side {side} stride {stride}: {W.shape[1]} columns, mean nnz {nnz:.0f}, span rank {r}")
