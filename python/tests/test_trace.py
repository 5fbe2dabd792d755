"""Traces: ArviZ's rank-normalised R-hat and bulk/tail ESS on fne's trace agree with fne's own
summary (the same estimators on the same draws, Vehtari et al. 2021), and a deliberately
wrong reference (the ESS of independent draws) is rejected. Also the CLI's trace.npy."""

import json
import subprocess

import numpy as np
import pytest

import fne

az = pytest.importorskip("arviz")


@pytest.fixture(scope="module")
def traced():
    root = __import__("conftest").ROOT
    p = fne.Packing.load(root / "geometries" / "snooker-6.json")
    # 4000 draws per chain: below fne's trace cap (8192), so fne's diagnostics see every draw
    return fne.sample(p, samples=4000, chains=4, seed=7, moves="coordinate", trace=6)


def test_trace_shape_and_columns(traced):
    t = traced.trace()
    names = traced.trace_index["columns"]
    assert t.shape == (4, 4000, 6 + 2 * len(traced.classes))
    assert names[:6] == [f"f[{i}]" for i in [0, 3, 7, 10, 14, 17]]
    assert "mean[all]" in names and "m2[typeI]" in names
    # the class mean of each draw is the mean of the recorded class moments
    m = traced.trace(["mean[typeI]"])[:, :, 0]
    assert abs(m.mean() - traced["typeI"].mean) < 1e-9 * traced["typeI"].mean


def test_arviz_agrees_with_fne_diagnostics(traced):
    idata = traced.to_arviz()
    rhat = az.rhat(idata, method="rank")
    bulk = az.ess(idata, method="bulk")
    tail = az.ess(idata, method="tail")
    checked = 0
    for c in traced.classes:
        for moment, diag in [("mean", c.diagnostics["mean"]), ("m2", c.diagnostics["second_moment"])]:
            var = f"{moment}_{c.name}"
            if diag["ess_bulk"] is None:  # a constant series (a mean fixed by the rows)
                continue
            a_rhat = float(rhat[var])
            a_bulk = float(bulk[var])
            a_tail = float(tail[var])
            # same estimator, same draws: agreement far inside the estimators' own noise
            # (the ESS of ~1e4 draws is uncertain by ~10 %)
            assert abs(a_rhat - diag["rhat"]) < 1e-3, (var, a_rhat, diag["rhat"])
            assert abs(a_bulk - diag["ess_bulk"]) < 0.02 * a_bulk, (var, a_bulk, diag["ess_bulk"])
            assert abs(a_tail - diag["ess_tail"]) < 0.02 * a_tail, (var, a_tail, diag["ess_tail"])
            # wrong reference: the draws as if independent (ESS = chains x draws) is rejected
            n = 4 * 4000
            assert abs(n - diag["ess_bulk"]) > 0.02 * a_bulk, (var, diag["ess_bulk"])
            checked += 1
    assert checked >= 4


def test_cli_trace_npy(tmp_path):
    root = __import__("conftest").ROOT
    exe = root / "target" / "release" / "fne"
    if not exe.exists():
        pytest.skip("the fne binary is not built (cargo build --release)")
    g = root / "geometries" / "snooker-6.json"
    subprocess.run([str(exe), "sample", str(g), "--samples", "300", "--chains", "2",
                    "--trace", "0,5,", "--out", str(tmp_path / "run"), "--quiet"], check=True)
    t = np.load(tmp_path / "run" / "trace.npy")
    idx = json.loads((tmp_path / "run" / "trace.json").read_text())
    assert t.shape == (2, 300, 2 + 2 * len(idx["classes"]))
    assert idx["columns"][:2] == ["f[0]", "f[5]"]
    r = fne.sample(fne.Packing.load(g), samples=300, chains=2, trace=[0, 5])
    assert np.array_equal(r.trace(), t)
