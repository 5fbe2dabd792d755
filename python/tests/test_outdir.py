"""fne.sample(out=DIR) claims DIR as `fne sample --out DIR` does (src/io/outdir.rs): a second
writer while one holds it is refused with the holder's name, a finished run is never written
over, and a refused or failed call leaves nothing behind."""

import json
import os
import subprocess
import sys
import threading
import time

import pytest

import fne
from conftest import ROOT

EXE = ROOT / "target" / "release" / "fne"
LOCK = ".fne.lock"


def wait_for_lock(d, timeout=120.0):
    """Wait until a writer has claimed d (the lock file names its holder)."""
    t = time.monotonic()
    while time.monotonic() - t < timeout:
        f = d / LOCK
        if f.exists() and f.read_text().strip():
            return f.read_text().strip()
        time.sleep(0.02)
    raise AssertionError(f"nobody claimed {d} within {timeout} s")


@pytest.fixture(scope="module")
def packing():
    return fne.Packing.load(ROOT / "geometries" / "jammed-256.json")


def test_a_second_python_writer_is_refused(tmp_path, packing):
    d = tmp_path / "run"
    first = {}

    def run():
        try:
            first["result"] = fne.sample(packing, samples=50000, chains=2, seed=1, out=d)
        except BaseException as e:  # noqa: BLE001 - reported by the assertion below
            first["error"] = e

    th = threading.Thread(target=run)
    th.start()
    try:
        holder = wait_for_lock(d)
        assert holder.startswith(f"fne process {os.getpid()} on "), holder
        with pytest.raises(fne.FileError, match=r"is in use: .* is writing it \(lock file"):
            fne.sample(packing, samples=100, chains=2, seed=2, out=d)
        # the refused call wrote nothing: the first run is still the only writer
        assert not (d / "summary.json").exists()
    finally:
        th.join()
    assert "error" not in first, first.get("error")
    s = json.loads((d / "summary.json").read_text())
    assert s["results"] == first["result"].summary["results"]
    assert s["settings"]["seed"] == 1
    assert not (d / LOCK).exists(), "the lock file outlived the run"


def test_python_refused_while_the_cli_writes(tmp_path, packing):
    if not EXE.exists():
        pytest.skip("the fne binary is not built (cargo build --release)")
    d = tmp_path / "run"
    proc = subprocess.Popen([str(EXE), "sample", str(ROOT / "geometries" / "jammed-256.json"),
                             "--samples", "1000000", "--chains", "2", "--out", str(d), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        holder = wait_for_lock(d)
        assert holder.startswith(f"fne process {proc.pid} on "), holder
        # the CLI writes a checkpoint soon after it starts; from then on the directory holds
        # a run, and that is the refusal (as for a second `fne sample --out` on it)
        with pytest.raises(fne.FileError,
                           match=rf"{d}: (is in use: fne process {proc.pid} on |already holds "
                                 r"a run \(checkpoint)"):
            fne.sample(packing, samples=100, chains=2, out=d)
    finally:
        proc.kill()
        proc.wait()


def test_a_writer_in_another_process_is_refused_and_a_killed_one_taken_over(tmp_path, packing):
    d = tmp_path / "run"
    code = (f"import fne; fne.sample({str(ROOT / 'geometries' / 'jammed-256.json')!r}, "
            f"samples=1000000, chains=2, out={str(d)!r})")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    try:
        holder = wait_for_lock(d)
        assert holder.startswith(f"fne process {proc.pid} on "), holder
        with pytest.raises(fne.FileError, match=rf"is in use: .*{proc.pid}"):
            fne.sample(packing, samples=100, chains=2, out=d)
    finally:
        proc.kill()
        proc.wait()
    # the killed writer left its (unlocked) lock file and nothing else: the next claim
    # takes the directory over
    assert sorted(p.name for p in d.iterdir()) == [LOCK]
    r = fne.sample(packing, samples=200, chains=2, seed=4, out=d)
    s = json.loads((d / "summary.json").read_text())
    assert s["results"] == r.summary["results"]
    assert not (d / LOCK).exists()


def test_the_cli_refused_while_python_writes(tmp_path, packing):
    if not EXE.exists():
        pytest.skip("the fne binary is not built (cargo build --release)")
    d = tmp_path / "run"
    th = threading.Thread(target=lambda: fne.sample(packing, samples=50000, chains=2, out=d))
    th.start()
    try:
        wait_for_lock(d)
        p = subprocess.run([str(EXE), "sample", str(ROOT / "geometries" / "snooker-3.json"),
                            "--samples", "100", "--out", str(d), "--quiet"],
                           capture_output=True, text=True)
        assert p.returncode == 2, p.stderr
        assert "is in use" in p.stderr, p.stderr
    finally:
        th.join()
    assert (d / "summary.json").exists()


def test_a_finished_run_is_never_written_over(tmp_path):
    p = fne.Packing.load(ROOT / "geometries" / "snooker-3.json")
    d = tmp_path / "run"
    fne.sample(p, samples=300, chains=2, seed=1, out=d)
    before = {f.name: f.read_bytes() for f in d.iterdir()}
    assert {"summary.json", "histograms.csv", "last-sample.csv"} <= set(before)
    with pytest.raises(fne.FileError,
                       match=r"already holds a run .*fne sample --resume"):
        fne.sample(p, samples=300, chains=2, seed=2, out=d)
    assert {f.name: f.read_bytes() for f in d.iterdir()} == before
    # a result of another command is refused as well
    t = tmp_path / "thr"
    fne.threshold(ROOT / "geometries" / "hexagonal-16x16.json", out=t)
    with pytest.raises(fne.FileError, match="already holds a threshold result"):
        fne.sample(p, samples=100, out=t)
    # and a run directory the CLI finished
    if EXE.exists():
        c = tmp_path / "cli"
        subprocess.run([str(EXE), "sample", str(ROOT / "geometries" / "snooker-3.json"),
                        "--samples", "100", "--out", str(c), "--quiet"], check=True)
        with pytest.raises(fne.FileError, match="already holds a run"):
            fne.sample(p, samples=100, out=c)


def test_a_refused_or_failed_call_leaves_no_directory(tmp_path):
    p = fne.Packing.load(ROOT / "geometries" / "snooker-3.json")
    with pytest.raises(fne.SettingError):
        fne.sample(p, chains=0, out=tmp_path / "a")
    assert not (tmp_path / "a").exists()
    with pytest.raises(fne.SettingError):
        fne.sample(p, samples=100, trace=[99], out=tmp_path / "b")
    assert not (tmp_path / "b").exists()
    # an empty directory (or one with other files) is a valid output directory
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "notes.txt").write_text("mine")
    fne.sample(p, samples=100, chains=2, out=tmp_path / "c")
    assert (tmp_path / "c" / "summary.json").exists()
    assert (tmp_path / "c" / "notes.txt").read_text() == "mine"
    # a file is not a directory
    (tmp_path / "f").write_text("x")
    with pytest.raises(fne.FileError, match="is a file, not a directory"):
        fne.sample(p, samples=100, out=tmp_path / "f")
