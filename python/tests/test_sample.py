"""The 3-ball triangle through the Python API: the exact densities of Sec. 6.4.1 within
5 standard errors per bin, and wrong laws rejected; from_arrays equals load; bad input."""

import json
import math

import numpy as np
import pytest

import fne

S3 = math.sqrt(3.0)


def max_abs_z(result, cls, cdf, min_count=50):
    """Largest |sampled - exact| / se over bins with at least min_count counts."""
    c = next(c for c in result._classes if c["name"] == cls)
    worst, used = 0.0, 0
    for b in c["bins"]:
        se = b["density_se"]
        if b["count"] < min_count or se is None or not se > 0:
            continue
        exact = (cdf(b["hi"]) - cdf(b["lo"])) / (b["hi"] - b["lo"])
        worst = max(worst, abs(b["density"] - exact) / se)
        used += 1
    return worst, used


@pytest.fixture(scope="module")
def three_ball():
    p = fne.Packing.load(__import__("conftest").ROOT / "geometries" / "snooker-3.json")
    return fne.sample(p, samples=50000, chains=4, seed=11)


def test_three_ball_exact_law(three_ball):
    r = three_ball
    assert r.class_names()[0] == "all"
    assert {"interparticle", "wall"} <= set(r.class_names())
    # means are fixed by the rows: walls 1, interparticle sqrt3/3
    assert abs(r["wall"].mean - 1.0) < 1e-12
    assert abs(r["interparticle"].mean - S3 / 3) < 1e-12

    def ip(f):
        f = min(max(f, 0.0), S3)
        return (2.0 / 3.0) * (S3 * f - f * f / 2.0)

    z, used = max_abs_z(r, "interparticle", ip)
    assert used >= 30
    assert z < 5.0, f"interparticle P(f) off (2/3)(sqrt3 - f) by {z:.2f} sigma"
    wrong = lambda f: 1.0 - (1.0 - min(max(f, 0.0), S3) / S3) ** 3
    zw, _ = max_abs_z(r, "interparticle", wrong)
    assert zw > 5.0, f"wrong interparticle law not rejected ({zw:.2f})"

    def tent(f):
        f = min(max(f, 0.0), 2.0)
        return f * f / 2 if f <= 1 else 1 - (2 - f) ** 2 / 2

    z, used = max_abs_z(r, "wall", tent)
    assert used >= 30 and z < 5.0, f"wall P(f) off the tent by {z:.2f} sigma"
    zw, _ = max_abs_z(r, "wall", lambda f: min(max(f, 0.0), 2.0) / 2)
    assert zw > 5.0, f"uniform wall law not rejected ({zw:.2f})"


def test_histogram_arrays(three_ball):
    edges, dens, se = three_ball.histogram("wall")
    assert edges.shape == (41,) and dens.shape == (40,) and se.shape == (40,)
    # normalised over the recorded forces (none above the range: f_max is exact)
    assert abs(np.sum(dens * np.diff(edges)) - 1.0) < 1e-9
    x, dx, _ = three_ball.histogram("wall", scaled=True)
    assert np.allclose(x, edges / three_ball["wall"].mean)
    s = three_ball.summary
    assert [c["name"] for c in s["results"]["classes"]] == three_ball.class_names()
    assert s["settings"]["samples_per_chain"] == 50000


def test_summary_equals_the_cli(tmp_path, geometries):
    """fne.sample's summary is the CLI's summary.json (same settings and seed), but for the
    geometry path it names."""
    import subprocess, os, shutil
    exe = __import__("conftest").ROOT / "target" / "release" / "fne"
    if not exe.exists():
        pytest.skip("the fne binary is not built (cargo build --release)")
    g = geometries / "snooker-6.json"
    subprocess.run([str(exe), "sample", str(g), "--samples", "500", "--chains", "2",
                    "--out", str(tmp_path / "cli"), "--quiet"], check=True)
    cli = json.loads((tmp_path / "cli" / "summary.json").read_text())
    r = fne.sample(fne.Packing.load(g), samples=500, chains=2)
    py = r.summary
    assert cli["geometry"] == str(g) and py["geometry"] == str(g)
    assert json.dumps(py["results"], sort_keys=True) == json.dumps(cli["results"], sort_keys=True)
    assert py["settings"] == cli["settings"]


def test_from_arrays_equals_load(geometries):
    for name in ["snooker-3.json", "jammed-256.json", "hexagonal-16x16.json"]:
        path = geometries / name
        d = json.loads(path.read_text())
        loaded = fne.Packing.load(path)
        pos = np.array([p["position"] for p in d["particles"]])
        rad = np.array([p["radius"] for p in d["particles"]])
        c = d.get("contacts", [])
        pairs = np.array([[x["i"], x["j"]] for x in c])
        shifts = None
        if d.get("periodic_box") and all("shift" in x for x in c):
            shifts = np.array([x["shift"] for x in c])
        labels = [x.get("label") for x in c]
        made = fne.Packing.from_arrays(
            pos, rad, box=d.get("periodic_box"), walls=d.get("walls"), contacts=pairs,
            shifts=shifts, labels=labels, contact_tolerance=d.get("contact_tolerance"),
            target=d["target"], name=d.get("name", ""))
        assert made.to_json() == loaded.to_json(), name
        a = fne.sample(loaded, samples=200, chains=2, seed=3)
        b = fne.sample(made, samples=200, chains=2, seed=3)
        assert json.dumps(a.summary["results"]) == json.dumps(b.summary["results"]), name


def test_from_arrays_detects_the_contacts_of_a_jammed_packing(geometries):
    d = json.loads((geometries / "jammed-256.json").read_text())
    pos = np.array([p["position"] for p in d["particles"]])
    rad = np.array([p["radius"] for p in d["particles"]])
    made = fne.Packing.from_arrays(pos, rad, box=d["periodic_box"], overlapping_only=True,
                                   contact_tolerance=d["contact_tolerance"])
    want = sorted((c["i"], c["j"]) for c in d["contacts"])
    assert sorted(map(tuple, made.contacts.tolist())) == want
    assert made.import_report["rattlers"] == 6


def test_bad_arrays_raise_value_error():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8]])
    with pytest.raises(ValueError, match="shape"):
        fne.Packing.from_arrays(np.zeros((3, 4)), np.ones(3))
    with pytest.raises(ValueError, match="shape"):
        fne.Packing.from_arrays(np.zeros(3), np.ones(3))
    with pytest.raises(ValueError, match=r"positions\[1\] is not finite"):
        fne.Packing.from_arrays(np.array([[0, 0], [np.nan, 0.0], [1, 1]]), np.ones(3))
    with pytest.raises(ValueError, match=r"radii\[2\] = -0.5 is not positive"):
        fne.Packing.from_arrays(pos, [0.5, 0.5, -0.5])
    with pytest.raises(ValueError, match="3 entries for 2"):
        fne.Packing.from_arrays(pos[:2], [0.5, 0.5, 0.5])
    with pytest.raises(ValueError, match="contacts must have shape"):
        fne.Packing.from_arrays(pos, [0.5] * 3, contacts=[0, 1])
    with pytest.raises(ValueError, match="outside"):
        fne.Packing.from_arrays(pos, [0.5] * 3, contacts=[[0, 7]])


def test_fne_errors_become_exceptions_with_fne_messages(tmp_path, geometries):
    with pytest.raises(fne.FileError, match="cannot read the file"):
        fne.Packing.load(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    d = json.loads((geometries / "snooker-3.json").read_text())
    d["particles"][1]["radius"] = -1
    bad.write_text(json.dumps(d))
    with pytest.raises(fne.GeometryError, match=r"bad.json: particles\[1\].radius"):
        fne.Packing.load(bad)
    with pytest.raises(ValueError):  # GeometryError is a ValueError
        fne.Packing.load(bad)
    p = fne.Packing.load(geometries / "snooker-3.json")
    with pytest.raises(fne.SettingError, match="invalid setting 'chains'"):
        fne.sample(p, chains=0)
    with pytest.raises(fne.SettingError, match="unknown setting"):
        fne.sample(p, samplez=10)
    with pytest.raises(fne.SettingError, match="trace"):
        fne.sample(p, samples=100, trace=[99])
    # an overlap beyond the tolerance, detected from arrays
    with pytest.raises(fne.GeometryError, match="overlap by"):
        fne.Packing.from_arrays([[0, 0], [0.5, 0]], [0.5, 0.5])


def test_numpy_scalars_and_non_finite_settings(geometries):
    p = fne.Packing.load(geometries / "snooker-3.json")
    a = fne.sample(p, samples=np.int64(200), chains=np.int32(2), seed=np.uint64(5))
    b = fne.sample(p, samples=200, chains=2, seed=5)
    assert a.summary["results"] == b.summary["results"]
    with pytest.raises(fne.SettingError, match="invalid setting 'fmax': must be a finite number"):
        fne.sample(p, samples=100, fmax=float("nan"))
    with pytest.raises(fne.SettingError, match="invalid setting 'reflect'"):
        fne.sample(p, samples=100, reflect=np.float64("inf"))


def test_burn_in_auto_fixed_and_the_cap_match_the_cli(tmp_path, geometries):
    """burn_in: the automatic rule by default (as the CLI), a number burns in exactly that,
    max_burn_in caps the rule (reached_cap, as the CLI), a number with a cap is refused."""
    import subprocess
    exe = __import__("conftest").ROOT / "target" / "release" / "fne"
    if not exe.exists():
        pytest.skip("the fne binary is not built (cargo build --release)")
    g = geometries / "hexagonal-16x16.json"
    p = fne.Packing.load(g)
    auto = fne.sample(p, samples=100, chains=2).summary["results"]["burn_in"]
    assert auto["rule"] == "auto" and auto["sweeps"] > 200 and not auto["reached_cap"]
    fixed = fne.sample(p, samples=100, chains=2, burn_in=50).summary["results"]["burn_in"]
    assert fixed == {**fixed, "rule": "fixed", "sweeps": 50, "checks": []}
    capped = fne.sample(p, samples=100, chains=2, burn_in="auto", max_burn_in=300).summary
    subprocess.run([str(exe), "sample", str(g), "--samples", "100", "--chains", "2",
                    "--max-burn-in", "300", "--out", str(tmp_path / "cli"), "--quiet"],
                   check=True)
    cli = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert capped["results"]["burn_in"]["reached_cap"] is True
    assert json.dumps(capped["results"], sort_keys=True) == json.dumps(cli["results"],
                                                                       sort_keys=True)
    with pytest.raises(fne.SettingError, match="max_burn_in"):
        fne.sample(p, samples=100, burn_in=100, max_burn_in=300)
    with pytest.raises(fne.SettingError, match="burn_in"):
        fne.sample(p, samples=100, burn_in=2.5)
