"""hopsy's side of the issue-13 table (benches/peers/side_by_side.sh): one run of uniform coordinate
hit-and-run on the polytope of `fne export`, and the pooled var(f/<f>) with its SE from batch means.

Usage: python hopsy_side.py EXPORT.json OUT.json [--budget CPU_S] [--burn FRACTION] [--batches B]
                            [--seed S]

The equalities are removed before hopsy sees them, as in hopsy_compare.py: f = x0 + N z with N an
orthonormal basis of null(A_eq) (scipy.linalg.null_space, a dense SVD) and x0 the export's interior
point; hopsy samples z in {z : -N z <= x0} with UniformCoordinateHitAndRunProposal, one chain,
thinning = D (one "sweep" per recorded sample, as fne), started at z = 0, i.e. at x0: the
export's interior point or, when it has none (jammed packings), the max-min-force LP point (max t
s.t. A f = b, f >= t, HiGHS; its CPU time is reported, not charged).

Timing: CPU seconds (time.process_time) of the measured hopsy.sample calls only. Not charged: the
SVD, the calibration (doubling until 2 % of the budget) and the burn-in (FRACTION of the budget,
default 0.25). The measured run is B consecutive batches (default 40) of equal length; each batch
gives m1 = mean f and m2 = mean f^2 over its samples and all forces, and var(f/<f>) = m2/m1^2 - 1.
Estimate: the same from the pooled m1, m2; SE = sd(batch values)/sqrt(B) (the batches are assumed
independent: their lag-1 autocorrelation is reported). Work = SE^2 x measured CPU seconds.
"""

import argparse
import json
import sys
import time

import hopsy
import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("export")
    ap.add_argument("out")
    ap.add_argument("--budget", type=float, default=80.0, help="measured CPU seconds")
    ap.add_argument("--burn", type=float, default=0.25, help="burn-in, fraction of the budget")
    ap.add_argument("--batches", type=int, default=40)
    ap.add_argument("--seed", type=int, default=11)
    a = ap.parse_args()

    e = json.load(open(a.export))
    n = e["n_forces"]
    c0 = time.process_time()
    A = scipy.sparse.csr_matrix((e["eq_vals"], (e["eq_rows"], e["eq_cols"])), shape=(e["n_eq"], n))
    b = np.array(e["b_eq"])
    start = "the export's class-uniform interior point"
    if e.get("interior_point"):
        x0 = np.array(e["interior_point"])
    else:  # jammed packings: the max-min-force LP point, max t s.t. A f = b, f >= t
        m = e["n_eq"]
        lp = scipy.optimize.linprog(
            np.r_[np.zeros(n), -1.0],
            A_ub=scipy.sparse.hstack([-scipy.sparse.eye(n), np.ones((n, 1))]), b_ub=np.zeros(n),
            A_eq=scipy.sparse.hstack([A, scipy.sparse.csr_matrix((m, 1))]), b_eq=b,
            bounds=[(0, None)] * n + [(0, None)], method="highs")
        if lp.status != 0 or lp.x[-1] <= 0:
            sys.exit(f"{a.export}: no interior point (LP: {lp.message})")
        x0 = lp.x[:n]
        start = f"the max-min-force LP point (min force {lp.x[-1]:.3g})"
    c1 = time.process_time()
    N = scipy.linalg.null_space(A.toarray())
    d = N.shape[1]
    svd_cpu = time.process_time() - c1
    lp_cpu = c1 - c0
    resid = float(np.abs(A @ x0 - b).max())
    print(f"{e['scene']}: {n} forces, D = {d}, SVD {svd_cpu:.1f} CPU s, |A x0 - b| {resid:.1e}, "
          f"min x0 {x0.min():.3g}", flush=True)

    problem = hopsy.Problem(-N, x0.copy())
    chain = [hopsy.MarkovChain(problem, hopsy.UniformCoordinateHitAndRunProposal,
                               starting_point=np.zeros(d))]
    rng = [hopsy.RandomNumberGenerator(seed=a.seed)]

    def draw(k):
        c = time.process_time()
        acc, s = hopsy.sample(chain, rng, n_samples=k, thinning=d, n_procs=1)
        return np.asarray(s)[0], time.process_time() - c

    k, per = 16, None
    while per is None:
        _, dc = draw(k)
        if dc >= 0.02 * a.budget:
            per = dc / k
        k *= 2
    n_burn = max(100, int(a.burn * a.budget / per))
    _, burn_cpu = draw(n_burn)
    blen = max(10, int(a.budget / per / a.batches))
    m1, m2, cpu = [], [], 0.0
    fmin = np.inf
    for _ in range(a.batches):
        s, dc = draw(blen)
        cpu += dc
        f = x0 + s @ N.T
        m1.append(f.mean())
        m2.append((f * f).mean())
        fmin = min(fmin, float(f.min()))
    m1, m2 = np.array(m1), np.array(m2)
    obs_b = m2 / m1**2 - 1
    obs = m2.mean() / m1.mean() ** 2 - 1
    se = float(obs_b.std(ddof=1) / np.sqrt(a.batches))
    dd = obs_b - obs_b.mean()
    rho1 = float((dd[:-1] * dd[1:]).sum() / (dd * dd).sum())
    r = {
        "scene": e["scene"], "n_forces": n, "dimension": d, "hopsy": hopsy.__version__,
        "method": "UniformCoordinateHitAndRunProposal, orthonormal SVD basis, thinning D, 1 chain",
        "seed": a.seed, "start": start, "start_cpu_s": lp_cpu,
        "svd_cpu_s": svd_cpu, "burn_in_sweeps": n_burn, "burn_in_cpu_s": burn_cpu,
        "sweeps": blen * a.batches, "batches": a.batches, "cpu_s": cpu,
        "us_per_step": 1e6 * cpu / (blen * a.batches * d),
        "var_rel": float(obs), "var_rel_se": se, "batch_lag1_autocorr": rho1,
        "work": se * se * cpu, "min_force_seen": fmin, "batch_values": obs_b.tolist(),
    }
    json.dump(r, open(a.out, "w"), indent=1)
    print(f"hopsy: {r['sweeps']} sweeps ({a.batches} batches) after {n_burn} burn-in, "
          f"{cpu:.1f} CPU s ({r['us_per_step']:.2f} us/step), var(f/<f>) {obs:.5f} +- {se:.5f} "
          f"(batch lag-1 rho {rho1:+.2f}), work {r['work']:.2e}", flush=True)


if __name__ == "__main__":
    main()
