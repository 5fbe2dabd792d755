"""Overhead of a Python call over the CLI for the same run (docs/benchmarks.md, "Python").

    python benches/python_overhead.py [GEOMETRY] [SAMPLES] [REPEATS]

Runs `fne sample GEOMETRY --samples S --out DIR --quiet` and `fne.sample(Packing.load(GEOMETRY),
samples=S, out=DIR)` alternately, REPEATS times each, and prints the wall seconds of each and
the ratio of the medians. Both write the same files (the CLI also writes checkpoints).
"""

import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import fne

ROOT = pathlib.Path(__file__).resolve().parents[1]
geometry = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "geometries" / "jammed-256.json")
samples = int(sys.argv[2]) if len(sys.argv) > 2 else 4000
repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 3
exe = str(ROOT / "target" / "release" / "fne")

cli, py = [], []
tmp = tempfile.mkdtemp()
try:
    for k in range(repeats):
        out = f"{tmp}/cli{k}"
        t = time.perf_counter()
        subprocess.run([exe, "sample", geometry, "--samples", str(samples), "--out", out,
                        "--quiet"], check=True)
        cli.append(time.perf_counter() - t)
        t = time.perf_counter()
        fne.sample(fne.Packing.load(geometry), samples=samples, out=f"{tmp}/py{k}")
        py.append(time.perf_counter() - t)
        print(f"run {k}: cli {cli[-1]:.2f} s, python {py[-1]:.2f} s", flush=True)
finally:
    shutil.rmtree(tmp)
mc, mp = statistics.median(cli), statistics.median(py)
print(f"median: cli {mc:.2f} s, python {mp:.2f} s, python/cli = {mp / mc:.3f}")
