"""fne from Python: load a packing, sample its force network ensemble, plot P(f/<f>) and
compare two stress states.

    pip install ./python matplotlib      # once, in a virtual environment
    python examples/python/quickstart.py  # writes out/python-quickstart.png

The 256-disk triangular lattice (geometries/hexagonal-16x16.json) is sampled at isotropic
stress and at anisotropy tau = 0.3 (same pressure): the shear load loads the bonds along the
compression axis and P(f/<f>) of the whole packing widens. 24000 samples per chain: the
sheared state mixes slower (after its automatic burn-in of 12800 sweeps, at 8000 samples its
R-hat of <f^2> is 1.019, at 24000 1.004; ~4 CPU s per state).
"""

import os
import pathlib

import fne

ROOT = pathlib.Path(__file__).resolve().parents[2]


def main():
    packing = fne.Packing.load(ROOT / "geometries" / "hexagonal-16x16.json")
    print(packing)
    target = packing.target
    sheared = packing.with_target(dict(target, anisotropy=0.3))
    runs = {}
    for label, p in [("isotropic", packing), ("tau = 0.3", sheared)]:
        r = fne.sample(p, samples=24000, chains=4, seed=1)
        c = r["all"]
        print(f"{label:>10}: <f> = {c.mean:.5f} +- {c.se:.1e}, var(f) = {c.variance:.5f}, "
              f"R-hat {c.rhat_m2:.3f}, ESS {c.ess_m2:.0f}")
        for w in r.summary["warnings"]:
            print(f"{'':>10}  warning: {w}")
        runs[label] = r
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure (pip install matplotlib)")
        return
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for label, r in runs.items():
        x, density, se = r.histogram("all", scaled=True)
        mid = 0.5 * (x[1:] + x[:-1])
        ax.errorbar(mid, density, yerr=se, fmt="o-", ms=3, label=label)
    ax.set_xlabel("f / <f>")
    ax.set_ylabel("P(f / <f>)")
    ax.set_title("hexagonal 16x16: force network ensemble")
    ax.legend()
    out = ROOT / "out"
    os.makedirs(out, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out / "python-quickstart.png", dpi=120)
    print(f"wrote {out / 'python-quickstart.png'}")


if __name__ == "__main__":
    main()
