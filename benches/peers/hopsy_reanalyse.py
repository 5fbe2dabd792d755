"""Compare hopsy forces saved by `hopsy_compare.py --save` with another fne run of the same scene
(e.g. fne with different flags), without sampling hopsy again.

Usage: python hopsy_reanalyse.py HOPSY.npy HOPSY_CPU_S FNE_RUN_DIR FNE_CPU_FILE

HOPSY_CPU_S: process CPU seconds of hopsy's measured sampling call (printed by hopsy_compare.py);
FNE_CPU_FILE: "user sys" seconds of the whole `fne sample` process (/usr/bin/time -f "%U %S").
Same estimators as hopsy_compare.py (batch-means ESS with the tau_b correction, 20 batches per
chain; P(f) on fne's bins of class `all`).
"""

import json
import sys

import numpy as np

from hopsy_compare import batch_means_ess, compare_pf


def main():
    npy, hopsy_cpu, run, fne_cpu_file = sys.argv[1:5]
    f = np.load(npy).astype(np.float64)
    hopsy_cpu = float(hopsy_cpu)
    em = float(np.min(batch_means_ess(f)))
    s = json.load(open(f"{run}/summary.json"))
    r = s["results"]
    fne_ess = r["slowest_force"]["ess"]
    fne_cpu = sum(float(x) for x in open(fne_cpu_file).read().split()[-2:])
    print(f"hopsy: {f.shape[0]} chains x {f.shape[1]} samples, min ESS (batch means) {em:.1f}, "
          f"{hopsy_cpu:.1f} CPU s, ESS/CPU-s {em / hopsy_cpu:.3g}")
    print(f"fne: min ESS (batch means) {fne_ess:.1f}, {fne_cpu:.2f} CPU s, "
          f"ESS/CPU-s {fne_ess / fne_cpu:.3g}")
    print(f"fne/hopsy ESS per CPU second: {fne_ess / fne_cpu / (em / hopsy_cpu):.3g}")
    used, zmax, chi2 = compare_pf(f, s)
    print(f"P(f) hopsy vs fne on {used} bins: max |z| {zmax:.2f}, chi^2/bin {chi2:.2f}")

if __name__ == "__main__":
    main()
