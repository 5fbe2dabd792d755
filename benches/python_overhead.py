"""Overhead of a Python call over the CLI for the same run (docs/benchmarks.md, "Python call vs
the CLI").

    python benches/python_overhead.py [GEOMETRY] [SAMPLES] [REPEATS] [CHAINS]

Runs, alternately and REPEATS times each, two whole processes doing the same run (same
geometry, settings and seed 1, both writing their result files into a new directory):

    fne sample GEOMETRY --samples S --chains C --seed 1 --out DIR --quiet
    python -c "import fne; fne.sample(GEOMETRY, samples=S, chains=C, seed=1, out=DIR)"

and prints, side by side, the CPU seconds (user + system, from the kernel's accounting of the
finished child: interpreter start-up, numpy and module import included) and the wall seconds
of each, then the medians and the ratio python/cli of the CPU medians. The two runs' summaries
are checked to hold the same results (the same chains), so the work compared is the same.
"""

import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]
geometry = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "geometries" / "jammed-256.json")
samples = int(sys.argv[2]) if len(sys.argv) > 2 else 4000
repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 3
chains = int(sys.argv[4]) if len(sys.argv) > 4 else 4
exe = str(ROOT / "target" / "release" / "fne")


def timed(cmd):
    """CPU seconds (user + sys) and wall seconds of the child process running cmd."""
    t = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t
    p.returncode = os.waitstatus_to_exitcode(status)
    if p.returncode != 0:
        raise SystemExit(f"{cmd[0]} exited with {p.returncode}")
    return ru.ru_utime + ru.ru_stime, wall


cli, py = [], []
tmp = tempfile.mkdtemp()
print(f"{geometry}: {samples} samples x {chains} chains, seed 1")
print(f"{'run':>4} {'cli CPU s':>10} {'python CPU s':>13} {'cli wall s':>11} {'python wall s':>14}")
try:
    for k in range(repeats):
        c_out, p_out = f"{tmp}/cli{k}", f"{tmp}/py{k}"
        cli.append(timed([exe, "sample", geometry, "--samples", str(samples), "--chains",
                          str(chains), "--seed", "1", "--out", c_out, "--quiet"]))
        code = (f"import fne; fne.sample({geometry!r}, samples={samples}, chains={chains}, "
                f"seed=1, out={p_out!r})")
        py.append(timed([sys.executable, "-c", code]))
        a = json.loads(pathlib.Path(c_out, "summary.json").read_text())["results"]
        b = json.loads(pathlib.Path(p_out, "summary.json").read_text())["results"]
        if a != b:
            raise SystemExit("the CLI and Python runs differ: not the same work")
        print(f"{k:>4} {cli[-1][0]:>10.2f} {py[-1][0]:>13.2f} {cli[-1][1]:>11.2f} "
              f"{py[-1][1]:>14.2f}", flush=True)
finally:
    shutil.rmtree(tmp)
mc = statistics.median(c for c, _ in cli)
mp = statistics.median(c for c, _ in py)
wc = statistics.median(w for _, w in cli)
wp = statistics.median(w for _, w in py)
print(f"median: cli {mc:.2f} CPU s ({wc:.2f} wall), python {mp:.2f} CPU s ({wp:.2f} wall); "
      f"python/cli CPU = {mp / mc:.3f}")
