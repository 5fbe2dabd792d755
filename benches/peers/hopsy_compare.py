"""Sample the polytope of `fne export` with hopsy and compare with an fne run of the same scene.

Usage: python hopsy_compare.py EXPORT.json FNE_RUN_DIR [--budget S] [--methods a,b] [--chains C]
                                [--basis BASIS.json]

The equality system A_eq f = b_eq is removed *before* hopsy sees it: f = x0 + N z with N an
orthonormal basis of null(A_eq) (scipy.linalg.null_space, dense SVD) and x0 the exported
class-uniform interior point, so hopsy samples z in {z : -N z <= x0} of dimension D with no
equality constraints and no rounding (N is orthonormal, so the z-polytope is as round as the
force polytope). With --basis BASIS.json (`fne export --basis-out`), N is instead fne's sparse
wheel basis W (one dependent wheel dropped; entries +-1, not orthonormal), handed to hopsy as a
dense matrix: no SVD, so N = 4096 disks is feasible (12288 x 4095 doubles, 400 MB). In the
W-coordinates hopsy's coordinate hit-and-run moves one wheel at a time, i.e. the same Markov
chain as fne's Coordinate move on the local basis; in orthonormal coordinates it is a different
chain. Each method gets a fixed wall-time budget per run (a short calibration run
picks the number of samples); thinning = D steps per recorded sample (one "sweep", as fne).

Reported per method: sampling seconds, min over forces of hopsy.ess (bulk, arviz-style, on
the forces f = x0 + N z) and of the batch-means ESS (20 batches per chain, the estimator of
fne's summary.json results.slowest_force.ess), ESS/s of the slowest force. The fne side is
read from FNE_RUN_DIR (summary.json, timing.json: chain_seconds_this_process). P(f): the
pooled histogram of all forces of hopsy's best method on fne's bin edges, with batch-means
errors, compared bin by bin with fne's class `all` (max |z| and chi^2 per bin over bins with
>= 50 counts in both).
"""

import argparse
import json
import sys
import time

import numpy as np
import scipy.linalg
import scipy.sparse
import hopsy

N_BATCHES = 20
MIN_COUNT = 50


def batch_tau(bm):
    """bm: (chains, M, k) batch means of k quantities. Returns (var_batch, tau) per quantity:
    the sample variance of all batch means about their pooled mean and tau_b = 1 + 2 sum rho
    of the batch-mean series (autocovariances within chains, centred on the pooled mean, 1/M
    normalised, Geyer initial positive + monotone sequence over lag pairs, clamped >= 1):
    the estimator of fne's diagnostics::batch_means_variance, vectorised over quantities."""
    c, m, k = bm.shape
    total = c * m
    mu = bm.reshape(-1, k).mean(axis=0)
    d = bm - mu

    def gamma(lag):
        return (d[:, : m - lag, :] * d[:, lag:, :]).sum(axis=(0, 1)) / total

    g0 = gamma(0)
    var_batch = g0 * total / (total - 1)
    tau = np.full(k, -1.0)
    prev = np.full(k, np.inf)
    alive = g0 > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        lag = 0
        while 2 * lag + 1 < m:
            pair = (gamma(2 * lag) + gamma(2 * lag + 1)) / g0
            alive &= pair > 0
            pair = np.minimum(pair, prev)
            prev = np.where(alive, pair, prev)
            tau = np.where(alive, tau + 2 * pair, tau)
            lag += 1
    return var_batch, np.maximum(tau, 1.0)


def batch_means_ess(x):
    """x: (chains, draws, n). ESS per column from batch means (N_BATCHES per chain), pooled
    over chains and corrected for the correlation of the batch means (as fne)."""
    c, d, n = x.shape
    blen = d // N_BATCHES
    xs = x[:, : blen * N_BATCHES, :]
    total = c * blen * N_BATCHES
    var = xs.reshape(-1, n).var(axis=0)
    bm = xs.reshape(c, N_BATCHES, blen, n).mean(axis=2)
    vb, tau = batch_tau(bm)
    sigma2 = blen * vb * tau
    with np.errstate(divide="ignore", invalid="ignore"):
        ess = np.where(sigma2 > 0, total * var / sigma2, np.inf)
    return ess


def histogram(x, edges):
    """Pooled density of all entries of x (chains, draws, n) on edges, batch-means errors
    (corrected for batch-mean correlation, as fne)."""
    c, d, n = x.shape
    blen = d // N_BATCHES
    w = np.diff(edges)
    counts = np.zeros(len(w))
    dens_b = np.zeros((c, N_BATCHES, len(w)))
    for ch in range(c):
        for j in range(N_BATCHES):
            h, _ = np.histogram(x[ch, j * blen : (j + 1) * blen, :].ravel(), bins=edges)
            counts += h
            dens_b[ch, j] = h / (blen * n * w)
    dens = counts / (c * N_BATCHES * blen * n * w)
    vb, tau = batch_tau(dens_b)
    se = np.sqrt(vb * tau / (c * N_BATCHES))
    return counts, dens, se


def fne_histogram(summary):
    """fne's pooled class `all`: bin edges, density, standard error and count per bin."""
    allc = [c for c in summary["results"]["classes"] if c["name"] == "all"][0]
    edges = np.array([b["lo"] for b in allc["bins"]] + [allc["bins"][-1]["hi"]])
    pick = lambda k: np.array([b[k] for b in allc["bins"]])
    return edges, pick("density"), pick("density_se"), pick("count")


def compare_pf(f, summary):
    """P(f) of forces f (chains, draws, n) against fne's class `all`, bin by bin over bins
    with >= MIN_COUNT counts in both: (bins used, max |z|, chi^2 per bin)."""
    edges, fne_d, fne_se, fne_c = fne_histogram(summary)
    counts, dens, se = histogram(f, edges)
    ok = (counts >= MIN_COUNT) & (fne_c >= MIN_COUNT)
    z = (dens - fne_d)[ok] / np.sqrt(se[ok] ** 2 + fne_se[ok] ** 2)
    return int(ok.sum()), float(np.abs(z).max()), float(np.mean(z ** 2))


def warm_start(path, x0, N, Ws):
    """Coordinates z with x0 + N z = f for the forces f in `path` (contact,force CSV)."""
    f = np.loadtxt(path, delimiter=",", skiprows=1)[:, 1]
    if f.shape != x0.shape:
        sys.exit(f"{path}: {f.shape[0]} forces, the export has {x0.shape[0]}")
    if Ws is None:
        z = N.T @ (f - x0)  # N orthonormal
    else:
        import scipy.sparse.linalg
        z = scipy.sparse.linalg.spsolve((Ws.T @ Ws).tocsc(), Ws.T @ (f - x0))
    r = np.abs(x0 + N @ z - f).max()
    slack = (x0 + N @ z).min()
    print(f"warm start {path}: |x0 + N z - f| = {r:.1e}, min force {slack:.3g}")
    if r > 1e-9 or slack <= 0:
        sys.exit(f"{path}: not a point of this polytope (residual {r:.1e}, min force {slack:.3g})")
    return z


def make_proposal(name, problem, x0, d):
    p = getattr(hopsy, name)
    if name in ("UniformCoordinateHitAndRunProposal", "UniformHitAndRunProposal"):
        return p
    # step-size proposals: a step of the order of the inscribed radius
    return p(problem, starting_point=x0, stepsize=0.1)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("export")
    ap.add_argument("fne_run")
    ap.add_argument("--budget", type=float, default=30.0, help="sampling seconds per method")
    ap.add_argument(
        "--methods",
        default="UniformCoordinateHitAndRunProposal,UniformHitAndRunProposal",
    )
    ap.add_argument("--chains", type=int, default=2)
    ap.add_argument("--procs", type=int, default=1, help="hopsy n_procs (2 failed to unpickle this Problem in hopsy 1.7.0)")
    ap.add_argument("--basis", help="wheel basis triplets from `fne export --basis-out` (skip the SVD)")
    ap.add_argument("--fne-cpu", help="file with fne's user and system CPU seconds")
    ap.add_argument("--thinning", type=int, default=0, help="steps per sample (0: D)")
    ap.add_argument("--orthonormalize", action="store_true",
                    help="with --basis: hand hopsy Q of the QR of W (orthonormal, like null_space)")
    ap.add_argument("--save", help="write hopsy's forces of the best method to this .npy")
    ap.add_argument("--start", help="comma-separated force CSVs (fne's last-sample.csv), one per "
                    "chain: warm starts drawn from fne's stationary chains instead of x0")
    a = ap.parse_args()

    e = json.load(open(a.export))
    n = e["n_forces"]
    t0 = time.time()
    A = scipy.sparse.csr_matrix(
        (e["eq_vals"], (e["eq_rows"], e["eq_cols"])), shape=(e["n_eq"], n))
    b = np.array(e["b_eq"])
    if not e.get("interior_point"):
        sys.exit("the export has no interior point")
    x0 = np.array(e["interior_point"])
    res = np.abs(A @ x0 - b).max()
    if a.basis:
        wb = json.load(open(a.basis))
        if wb["n_forces"] != n:
            sys.exit(f"basis has {wb['n_forces']} forces, export {n}")
        Ws = scipy.sparse.csc_matrix(
            (wb["vals"], (wb["rows"], wb["cols"])), shape=(n, wb["n_directions"]))
        aw = abs(A @ Ws).max()
        N = Ws.toarray()
        kind = f"wheel basis (dropped {wb['dropped']}), |A W| = {aw:.1e}"
        if a.orthonormalize:
            N, _ = np.linalg.qr(N)  # an orthonormal basis of null(A) without the dense SVD
            Ws = None
            kind += f", orthonormalised (QR), |A Q| = {abs(A @ N).max():.1e}"
    else:
        Ws = None
        N = scipy.linalg.null_space(A.toarray())
        kind = "null_space"
    del A
    d = N.shape[1]
    t_null = time.time() - t0
    print(f"scene: {n} forces, {e['n_eq']} equality rows, null space D = {d} "
          f"({kind}, {t_null:.1f} s), |A x0 - b| = {res:.1e}, min x0 = {x0.min():.3g}")
    problem = hopsy.Problem(-N, x0.copy())
    z0 = np.zeros(d)
    starts = [z0] * a.chains
    if a.start:
        files = a.start.split(",")
        if len(files) != a.chains:
            sys.exit(f"--start: {len(files)} files for {a.chains} chains")
        starts = [warm_start(fn, x0, N, Ws) for fn in files]
    thin = a.thinning or d

    fne_s = json.load(open(f"{a.fne_run}/summary.json"))
    fne_t = json.load(open(f"{a.fne_run}/timing.json"))
    r = fne_s["results"]
    fne_ess = r["slowest_force"]["ess"]
    fne_secs = fne_t["chain_seconds_this_process"]
    fne_rate = fne_ess / fne_secs
    moves = sum(ch["moves"] for ch in r["chains"])
    fne_cpu = None
    if a.fne_cpu:
        fne_cpu = sum(float(x) for x in open(a.fne_cpu).read().split()[-2:])
    cpu_txt = f", {fne_cpu:.2f} CPU s in all, ESS/CPU-s {fne_ess / fne_cpu:.3g}" if fne_cpu else ""
    print(f"fne ({fne_s['counts']['basis']}): chain {fne_secs:.2f} s, {moves:.3g} moves, "
          f"min ESS (batch means) {fne_ess:.1f}, ESS/s {fne_rate:.3g}{cpu_txt}")

    best = None
    for name in a.methods.split(","):
        try:
            prop = make_proposal(name, problem, z0, d)
            mk = lambda: [hopsy.MarkovChain(problem, prop, starting_point=z) for z in starts]
            rngs = [hopsy.RandomNumberGenerator(seed=11 + i) for i in range(a.chains)]
            chains = mk()
            # calibration (doubling until 5 % of the budget), then burn-in of 10 % of the
            # budget; the same chains continue into the measured run
            k, per = N_BATCHES, None
            while per is None:
                t1 = time.time()
                hopsy.sample(chains, rngs, n_samples=k, thinning=thin, n_procs=a.procs)
                dt = time.time() - t1
                if dt >= 0.05 * a.budget or k >= 1 << 22:
                    per = dt / k
                k *= 2
            n_burn = max(N_BATCHES, int(0.1 * a.budget / per))
            hopsy.sample(chains, rngs, n_samples=n_burn, thinning=thin, n_procs=a.procs)
            n_samp = max(5 * N_BATCHES, int(a.budget / per))
            t1, c1 = time.time(), time.process_time()
            acc, s = hopsy.sample(chains, rngs, n_samples=n_samp, thinning=thin, n_procs=a.procs)
            dt, dc = time.time() - t1, time.process_time() - c1
        except Exception as ex:  # a proposal that does not apply here is reported, not fatal
            print(f"hopsy {name}: failed: {ex}")
            continue
        s = np.asarray(s)  # (chains, draws, d)
        if Ws is None:
            f = x0 + s @ N.T
        else:
            f = x0 + (Ws @ s.reshape(-1, d).T).T.reshape(s.shape[0], s.shape[1], n)
        ess_bulk = np.asarray(hopsy.ess(f)).ravel()
        ess_bm = batch_means_ess(f)
        eb, em = float(np.min(ess_bulk)), float(np.min(ess_bm))
        rate = em / dt
        print(f"hopsy {name}: {a.chains} chains x {n_samp} samples, thinning {thin}, "
              f"{dt:.1f} s wall (n_procs {a.procs}), acceptance {np.mean(acc):.2f}, "
              f"min ESS bulk {eb:.1f}, batch means {em:.1f}, ESS/s {rate:.3g} "
              f"(bulk {eb / dt:.3g}), {dc:.1f} CPU s, ESS/CPU-s {em / dc:.3g}; "
              f"min f seen {f.min():.2e}")
        if best is None or rate > best[1]:
            best = (name, rate, f, em / dc)
    if best is None:
        sys.exit("no hopsy method ran")
    name, rate, f, cpu_rate = best
    if a.save:
        np.save(a.save, f.astype(np.float32))
        print(f"wrote {a.save} (float32 forces, shape {f.shape})")
    print(f"fne/hopsy ESS/s of the slowest force: {fne_rate / rate:.3g} (hopsy best: {name})")
    if fne_cpu:
        print(f"fne/hopsy ESS per CPU second: {fne_ess / fne_cpu / cpu_rate:.3g}")
    used, zmax, chi2 = compare_pf(f, fne_s)
    print(f"P(f) hopsy ({name}) vs fne on {used} bins: max |z| {zmax:.2f}, chi^2/bin {chi2:.2f}")


if __name__ == "__main__":
    main()
