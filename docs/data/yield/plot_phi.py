"""Figures of docs/yield.md from the ensemble summaries in this directory (matplotlib).

    python docs/data/yield/plot_phi.py        # writes docs/figures/yield-phi-n.svg, yield-phi-dilution.svg

Each summary-*.json is the summary.json of one `fne yield --ensemble ...` run (commands in
docs/yield.md); error bars are standard errors over the packings.
"""
import glob
import json
import os
import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
figures = os.path.join(here, "..", "..", "figures")


def load(pattern):
    out = []
    for p in sorted(glob.glob(os.path.join(here, pattern))):
        m = re.search(r"summary-(.+)\.json$", p)
        s = json.load(open(p))["summary"]
        out.append((m.group(1), s))
    return out


def bar(ax, xs, ss, key, **kw):
    ax.errorbar(xs, [s[key]["mean"] for s in ss], yerr=[s[key]["se"] for s in ss],
                capsize=3, marker="o", **kw)


# phi(N) for the bidisperse jammed packings, with the polydisperse ones at their N
fig, ax = plt.subplots(figsize=(5.5, 4))
bi = sorted(((int(k.split("-")[1]), s) for k, s in load("summary-jammed-*.json")))
xs, ss = [n for n, _ in bi], [s for _, s in bi]
bar(ax, xs, ss, "phi_mean_deg", label="bidisperse 1.4: mean over θ")
bar(ax, xs, ss, "phi_min_deg", label="weakest angle", linestyle="--")
bar(ax, xs, ss, "phi_max_deg", label="strongest angle", linestyle=":")
for law in ("lognormal0.2", "uniform0.3"):
    pts = sorted((int(k.split("-")[-1]), s) for k, s in load(f"summary-{law}-*.json"))
    if pts:
        ax.errorbar([n * 1.06 for n, _ in pts], [s["phi_mean_deg"]["mean"] for _, s in pts],
                    yerr=[s["phi_mean_deg"]["se"] for _, s in pts], capsize=3, marker="s",
                    linestyle="-" if len(pts) > 1 else "none", label=law + ": mean over θ")
ax.set_xscale("log", base=2)
ax.set_xlabel("N (disks)")
ax.set_ylabel("friction angle φ (degrees)")
ax.set_title("Jammed packings (φ_J + 0.01): Mohr–Coulomb φ")
ax.text(0.02, 0.02, "N = 2048: K = 8, N = 4096: K = 2; else K = 10-20", transform=ax.transAxes, fontsize=7)
ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(os.path.join(figures, "yield-phi-n.svg"))

# phi(dilution) for the diluted lattices, and the fraction of packings with a surface
fig, (ax, bx) = plt.subplots(2, 1, figsize=(5.5, 6), sharex=True)
for n in (16, 32):
    rows = []
    for k, s in load(f"summary-diluted{n}-*.json"):
        d = float(k.split("-")[1])
        total = s["k"] + len(s["excluded"])
        nop = sum(1 for e in s["excluded"] if "no repulsive" in e)
        rows.append((d, s, total, nop))
    rows.sort(key=lambda r: r[0])
    if not rows:
        continue
    ds = [r[0] for r in rows]
    bar(ax, ds, [r[1] for r in rows], "phi_mean_deg", label=f"{n}x{n}: mean over θ")
    bar(ax, ds, [r[1] for r in rows], "phi_min_deg", label=f"{n}x{n}: weakest angle", linestyle="--")
    bx.plot(ds, [r[1]["k"] / r[2] for r in rows], marker="o", label=f"{n}x{n}: isotropic load carried")
    bx.plot(ds, [1 - r[3] / r[2] for r in rows], marker="x", linestyle=":", label=f"{n}x{n}: pressure carried")
ax.set_ylabel("friction angle φ (degrees)")
ax.set_title("Bond-diluted triangular lattice")
ax.legend(fontsize=7)
bx.set_xlabel("fraction of bonds removed")
bx.set_ylabel("fraction of 20 packings")
bx.legend(fontsize=7)
fig.tight_layout()
fig.savefig(os.path.join(figures, "yield-phi-dilution.svg"))
print("wrote yield-phi-n.svg, yield-phi-dilution.svg")
