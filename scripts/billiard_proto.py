"""Prototype: billiard walk (Polyak-Gryazina) on the force polytope of `fne export`, in the
Dikin-scaled coordinates g = f / x (x = typical forces), against fne's coordinate hit-and-run.

Cost unit: one 'op' = one O(M D) dense operation (a projection P e_i or P z); a coordinate
sweep of fne is also D moves x O(M) = one op. tau is reported in ops.
usage: python billiard.py EXPORT.json LMEAN_FACTOR NTRAJ [RMAX] [SEED]
"""
import json
import sys
import time

import numpy as np
import scipy.linalg as sl
import scipy.optimize as so
import scipy.sparse as sp


def tau_int(x, c=5.0):
    x = np.asarray(x, float) - np.mean(x)
    n = len(x)
    f = np.fft.rfft(x, 2 * n)
    acf = np.fft.irfft(f * np.conj(f))[:n]
    acf /= acf[0]
    tau = 1.0
    for w in range(1, n):
        tau = 1.0 + 2.0 * np.sum(acf[1 : w + 1])
        if w >= c * tau:
            break
    return tau


def main():
    path = sys.argv[1]
    lfac = float(sys.argv[2])
    ntraj = int(sys.argv[3])
    rmax = int(sys.argv[4]) if len(sys.argv) > 4 else 10**6
    seed = int(sys.argv[5]) if len(sys.argv) > 5 else 1
    rng = np.random.default_rng(seed)
    e = json.load(open(path))
    n, m = e["n_forces"], e["n_eq"]
    A = sp.csr_matrix((e["eq_vals"], (e["eq_rows"], e["eq_cols"])), shape=(m, n))
    b = np.array(e["b_eq"])
    lp = so.linprog(
        np.r_[np.zeros(n), -1.0],
        A_ub=sp.hstack([-sp.eye(n), np.ones((n, 1))]), b_ub=np.zeros(n),
        A_eq=sp.hstack([A, sp.csr_matrix((m, 1))]), b_eq=b,
        bounds=[(0, None)] * (n + 1), method="highs")
    f = lp.x[:n].copy()
    sparse = len(sys.argv) > 6 and sys.argv[6] == "sparse"
    Ad = None if sparse else A.toarray()

    # independent rows: drop empty rows and one x- and one y-balance row (periodic sums)
    nnz_row = np.diff(A.indptr)
    keep = np.where(nnz_row > 0)[0]
    Ak = A[keep]
    # drop rows until the Gram matrix factorises: the first two non-empty balance rows
    Ak = Ak[int(sys.argv[7]) if len(sys.argv) > 7 else 0:]
    import scipy.sparse.linalg as sla

    class Proj:
        def __init__(self, x):
            self.B = (Ak @ sp.diags(x)).tocsc()
            self.lu = sla.splu((self.B @ self.B.T).tocsc(), permc_spec="MMD_AT_PLUS_A")
            self.BT = self.B.T.tocsr()
            # diag of P = 1 - diag(B^T G^-1 B): computed lazily per facet
            self.shape = (n, 0)

        def apply(self, z):
            y = self.lu.solve(self.B @ z)
            return z - self.BT @ y

    def basis(x):
        if sparse:
            return Proj(x)
        Q = sl.null_space(Ad * x[None, :], rcond=1e-10)
        return Q

    def run(x, Q, g, nt, lmean, record):
        ops = 0
        acc = 0
        out = []
        for k in range(nt):
            if sparse:
                z = Q.apply(rng.standard_normal(n))
            else:
                z = Q @ rng.standard_normal(Q.shape[1])
            ops += 1
            v = z / np.linalg.norm(z)
            L = -lmean * np.log(rng.random())
            y = g.copy()
            refl = 0
            ok = True
            while True:
                neg = v < 0
                t = np.full(n, np.inf)
                t[neg] = -y[neg] / v[neg]
                i = int(np.argmin(t))
                ts = t[i]
                if L <= ts:
                    y += L * v
                    break
                y += ts * v
                y[i] = 0.0
                L -= ts
                refl += 1
                if refl > rmax:
                    ok = False
                    break
                if sparse:
                    ei = np.zeros(n)
                    ei[i] = 1.0
                    p = Q.apply(ei)
                else:
                    p = Q @ Q[i]
                ops += 1
                v = v - (2.0 * v[i] / p[i]) * p
            if ok:
                g = np.maximum(y, 0.0)
                acc += 1
            if record:
                ff = x * g
                out.append((ops, ff.astype(np.float32)))
        return g, ops, acc, out

    # rounding: x = f0, then twice the mean of a pilot
    x = np.maximum(f, 1e-300)
    t0 = time.process_time()
    noround = len(sys.argv) > 8 and sys.argv[8] == "noround"
    if noround:
        x = np.full(n, np.mean(f))
    for r in range(3):
        Q = basis(x)
        D = n - Ak.shape[0] if sparse else Q.shape[1]
        g = f / x
        # typical chord ~ lmean: in g-coordinates every force is O(1); diameter ~ sqrt(D)
        lmean = lfac * np.sqrt(D)
        g, ops, acc, out = run(x, Q, g, 300 if r < 2 else 0, lmean, True)
        if r < 2 and not noround:
            fs = np.array([o[1] for o in out[100:]], float)
            f = x * g
            x = fs.mean(axis=0)
    print(f"# {path}: n {n} D {D}, lmean {lmean:.3g} (factor {lfac}), setup+pilot CPU {time.process_time()-t0:.1f}s")
    t0 = time.process_time()
    g, ops, acc, out = run(x, Q, g, ntraj, lmean, True)
    cpu = time.process_time() - t0
    burn = len(out) // 10
    out = out[burn:]
    fs = np.array([o[1] for o in out], float)
    opsl = np.array([o[0] for o in out])
    ops_per = (opsl[-1] - opsl[0]) / (len(opsl) - 1)
    m1 = fs.mean(axis=1)
    m2 = (fs**2).mean(axis=1)
    var = m2 / m1**2 - 1.0
    t_var = tau_int(var)
    # slowest force: max tau over a sample of forces
    idx = rng.choice(n, size=min(n, 400), replace=False)
    taus = np.array([tau_int(fs[:, i]) for i in idx])
    print(f"trajectories {len(out)} accepted {acc}/{ntraj}, ops/traj {ops_per:.2f}, CPU {cpu:.1f}s")
    print(f"var(f/<f>) = {var.mean():.5f}; tau(var) = {t_var:.1f} traj = {t_var*ops_per:.1f} ops")
    print(f"tau forces: median {np.median(taus):.1f} traj, max {taus.max():.1f} traj = {taus.max()*ops_per:.1f} ops")


main()
