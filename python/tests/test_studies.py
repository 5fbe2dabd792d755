"""fne.threshold, fne.scan and fne.random_matrices against the CLI (`fne threshold|scan|random`
with the same settings and seed): the same files byte for byte (timing.json, seconds, aside),
the returned values equal to the files; and bad input raising with fne's messages."""

import json
import subprocess

import numpy as np
import pytest

import fne
from conftest import ROOT

EXE = ROOT / "target" / "release" / "fne"


@pytest.fixture(scope="module")
def exe():
    if not EXE.exists():
        pytest.skip("the fne binary is not built (cargo build --release)")
    return str(EXE)


def cli(exe, *args):
    subprocess.run([exe, *map(str, args)], check=True, capture_output=True)


def same_files(a, b, names):
    for n in names:
        x, y = (a / n).read_bytes(), (b / n).read_bytes()
        assert x == y, f"{n} differs between the CLI ({a}) and Python ({b})"


@pytest.fixture(scope="module")
def lattice(exe, tmp_path_factory):
    """The 4x4 triangular lattice at 15 degrees (periodic, fixed pressure) of tests/golden.rs."""
    p = tmp_path_factory.mktemp("lattice") / "p.json"
    cli(exe, "generate", "--quiet", "hexagonal", "--lx", 4, "--ly", 4, "--angle", 15, "--out", p)
    return p


@pytest.mark.parametrize("name,args", [
    ("hexagonal-16x16.json", dict(angle=15.0)),
    ("diluted-16x16.json", dict(bisect=True)),
])
def test_threshold_equals_the_cli_exactly(exe, tmp_path, geometries, name, args):
    g = geometries / name
    flags = []
    if "angle" in args:
        flags += ["--angle", args["angle"]]
    if args.get("bisect"):
        flags.append("--bisect")
    cli(exe, "threshold", g, *flags, "--out", tmp_path / "cli", "--quiet")
    t = fne.threshold(fne.Packing.load(g), out=tmp_path / "py", **args)
    same_files(tmp_path / "cli", tmp_path / "py",
               ["threshold.json", "extremal-max.csv", "extremal-min.csv"])
    f = json.loads((tmp_path / "cli" / "threshold.json").read_text())
    # the returned dict is the file's, exactly (the thresholds to the last bit)
    assert t["threshold"] == f["threshold"]
    assert t["bisection"] == f["bisection"]
    assert (t["bisection"] is not None) == bool(args.get("bisect"))
    th = t["threshold"]
    assert th["tau_min"] < 0 < th["tau_max"]
    # without out= nothing is written and the numbers are the same
    again = fne.threshold(g, **args)
    assert again == t


def test_threshold_bad_input(tmp_path, geometries):
    p = fne.Packing.load(geometries / "hexagonal-16x16.json")
    with pytest.raises(fne.SettingError, match="angle"):
        fne.threshold(p, angle=float("nan"))
    # a packing without a stress target (walls, total force) has no biaxial threshold
    with pytest.raises(fne.FneError, match="stress"):
        fne.threshold(geometries / "snooker-6.json")
    # a directory that holds a result is never written over
    fne.threshold(p, angle=15.0, out=tmp_path / "t")
    before = (tmp_path / "t" / "threshold.json").read_bytes()
    with pytest.raises(fne.FileError, match="already holds a threshold result"):
        fne.threshold(p, out=tmp_path / "t")
    assert (tmp_path / "t" / "threshold.json").read_bytes() == before


SCAN = dict(steps=3, windows=4, samples=300, chains=2, burn_in=50)
SCAN_FILES = ["scan.json", "scan.csv", "omega.csv", "windows.csv"]


def scan_flags(o):
    flags = []
    for k, v in o.items():
        flag = "--" + k.rstrip("_").replace("_", "-")
        if v is True:
            flags.append(flag)
        else:
            flags += [flag, v]
    return flags


@pytest.mark.parametrize("opts", [
    SCAN,
    dict(steps=2, windows=3, fixed_windows=True, samples=2000, chains=2, burn_in=50, seed=5),
    dict(from_=-0.2, to=0.3, steps=2, windows=0, samples=400, chains=2, seed=2),
])
def test_scan_equals_the_cli(exe, tmp_path, lattice, opts):
    cli(exe, "scan", lattice, *scan_flags(opts), "--quiet", "--out", tmp_path / "cli")
    r = fne.scan(fne.Packing.load(lattice), out=tmp_path / "py", **dict(opts))
    written = [n for n in SCAN_FILES if (tmp_path / "cli" / n).exists()]
    assert "scan.json" in written and "scan.csv" in written
    assert ("omega.csv" in written) == (opts.get("windows", 10) > 0)
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == sorted(written)
    same_files(tmp_path / "cli", tmp_path / "py", written)
    f = json.loads((tmp_path / "cli" / "scan.json").read_text())
    assert [p["tau"] for p in r["points"]] == [p["tau"] for p in f["points"]]
    assert [p["classes"][0]["mean"] for p in r["points"]] == \
        [p["classes"][0]["mean"] for p in f["points"]]
    assert r["tau_min"] == f["tau_min"] and r["tau_max"] == f["tau_max"]
    if opts.get("windows", 10) > 0:
        assert r["omega"]["ln_omega"] == f["omega"]["ln_omega"]
    else:
        assert r["omega"] is None


def test_scan_seed_changes_the_numbers(tmp_path, lattice):
    p = fne.Packing.load(lattice)
    o = dict(steps=2, windows=0, samples=300, chains=2)
    a = fne.scan(p, seed=1, **o)
    b = fne.scan(p, seed=2, **o)
    c = fne.scan(p, seed=np.int64(1), **o)  # numpy scalars are numbers
    assert a == c
    assert a["points"][0]["classes"][0]["variance"] != b["points"][0]["classes"][0]["variance"]


def test_scan_bad_input(tmp_path, lattice, geometries):
    p = fne.Packing.load(lattice)
    bad = [
        (dict(stepz=3), "unknown option of fne.scan"),
        (dict(steps=0), "invalid setting 'steps'"),
        (dict(steps=-1), "invalid setting 'steps': must be a non-negative integer, got -1"),
        (dict(samples=1.5), "invalid setting 'samples': must be a non-negative integer"),
        (dict(samples="many"), "invalid setting 'samples'"),
        (dict(chains=0), "invalid setting 'chains'"),
        (dict(from_=0.3, to=0.1), "invalid setting 'from/to': need from < to"),
        (dict(from_=float("nan")), "invalid setting 'from': must be a finite number"),
        (dict(max_windows=0), "invalid setting 'max_windows'"),
        (dict(shared_fraction=1.0), "invalid setting 'shared_fraction'"),
        (dict(fixed_windows="yes"), "invalid setting 'fixed_windows': must be True or False"),
    ]
    for k, (opts, msg) in enumerate(bad):
        out = tmp_path / f"s{k}"
        with pytest.raises(fne.SettingError, match=msg.replace("(", r"\(").replace(")", r"\)")):
            fne.scan(p, out=out, **opts)
        assert not out.exists(), f"{opts}: a refused scan left {out}"
    # not a periodic packing at fixed pressure
    with pytest.raises(fne.FneError):
        fne.scan(geometries / "snooker-6.json", steps=1, windows=0, samples=100)
    # an existing result is never written over
    fne.scan(p, out=tmp_path / "done", steps=1, windows=0, samples=100, chains=2)
    with pytest.raises(fne.FileError, match="already holds a scan"):
        fne.scan(p, out=tmp_path / "done", steps=1, windows=0, samples=100, chains=2)


RANDOM_CASES = [
    ("snooker-6.json", dict(realizations=2, samples=500)),
    ("snooker-10.json", dict(kind="sparse,dense", entries=["gaussian", "cauchy"],
                             realizations=2, samples=300, seed=4)),
]
RANDOM_FILES = ["comparison.json", "histograms.csv", "realizations.csv"]


def random_flags(o):
    flags = []
    for k, v in o.items():
        if isinstance(v, list):
            v = ",".join(v)
        flags += ["--" + k.replace("_", "-"), v]
    return flags


@pytest.mark.parametrize("name,opts", RANDOM_CASES)
def test_random_matrices_equal_the_cli(exe, tmp_path, geometries, name, opts):
    g = geometries / name
    cli(exe, "random", "--like", g, *random_flags(opts), "--quiet", "--out", tmp_path / "cli")
    r = fne.random_matrices(fne.Packing.load(g), out=tmp_path / "py", **opts)
    same_files(tmp_path / "cli", tmp_path / "py", RANDOM_FILES)
    assert (tmp_path / "py" / "timing.json").exists()
    f = json.loads((tmp_path / "cli" / "comparison.json").read_text())
    labels = [c["label"] for c in r]
    assert labels == [c["label"] for c in f["comparisons"]]
    assert r == f["comparisons"]


def test_random_matrices_bad_input(tmp_path, geometries):
    p = fne.Packing.load(geometries / "snooker-6.json")
    bad = [
        (dict(kind="bogus"), "invalid setting 'kind'"),
        (dict(kind=[]), "invalid setting 'kind': must be a non-empty list of names"),
        (dict(entries=["uniform", 3]), "invalid setting 'entries'"),
        (dict(stress_rows="maybe"), "invalid setting 'stress_rows'"),
        (dict(realizations=0), "invalid setting 'realizations'"),
        (dict(samples=-5), "invalid setting 'samples': must be a non-negative integer"),
        (dict(x_max="big"), "invalid setting 'x_max': must be a finite number"),
        (dict(x_max=-1.0), "invalid setting"),
        (dict(realisations=3), "unknown option of fne.random_matrices"),
    ]
    for k, (opts, msg) in enumerate(bad):
        out = tmp_path / f"r{k}"
        with pytest.raises(fne.SettingError, match=msg):
            fne.random_matrices(p, out=out, **opts)
        assert not out.exists(), f"{opts}: a refused study left {out}"
    fne.random_matrices(p, out=tmp_path / "done", kind="none", realizations=1, samples=100)
    with pytest.raises(fne.FileError, match="already holds a random-matrix study"):
        fne.random_matrices(p, out=tmp_path / "done", kind="none", realizations=1,
                            samples=100)
