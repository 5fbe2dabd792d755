"""The table of benches/peers/side_by_side.sh from the runs under OUT.

Usage: python3 side_by_side_table.py OUT SCENE:SAMPLES:SEEDS:BUDGET:MODE ...

Writes OUT/SCENE/fne-runs.csv (work scenes: one row per fne run) or OUT/SCENE/target-runs.csv
(target scenes), prints the markdown tables and writes them to OUT/table.md.
"""

import csv
import json
import math
import os
import sys


def cpu_of(path):
    u, s, e = open(path).read().split()[-3:]
    return float(u) + float(s), float(e)


def fne_run(d):
    j = json.load(open(f"{d}/summary.json"))
    cpu, wall = cpu_of(f"{d}.time")
    r = j["results"]
    c = {c["name"]: c for c in r["classes"]}
    a = c["all"]
    return j, r, c, a, cpu, wall


def adv(x):
    return f"{x:.0f}x" if x >= 10 else f"{x:.2g}x"


def work_scene(out, s, samples, seeds):
    rows = []
    for k in range(1, seeds + 1):
        d = f"{out}/{s}/fne-s{samples}-seed{k}"
        try:
            j, r, c, a, cpu, wall = fne_run(d)
        except (OSError, ValueError, KeyError):
            continue
        rows.append({
            "seed": k, "samples": samples, "var_rel": a["variance"] / a["mean"] ** 2,
            "cpu_s": cpu, "wall_s": wall, "burn_in_sweeps": r["burn_in"]["sweeps"],
            "burn_in_reached_cap": r["burn_in"]["reached_cap"],
            "rhat_f2": a["second_moment_diag"]["rhat"],
            "ess_f2": a["second_moment_diag"]["ess_bulk"],
            "ess_slowest_force": r["slowest_force"]["ess"],
            "basis": j["counts"]["basis"], "moves": j["moves"],
            "rounding": j["rounding"]["applied"], "n_forces": j["counts"]["n_forces"],
            "dimension": j["counts"]["dimension"],
        })
    if rows:
        with open(f"{out}/{s}/fne-runs.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return rows


def target_scene(out, s, samples, seeds):
    rows = []
    for k in range(1, seeds + 1):
        d = f"{out}/{s}/fne-s{samples}-seed{k}"
        try:
            j, r, c, a, cpu, wall = fne_run(d)
        except (OSError, ValueError, KeyError):
            continue
        means = [(n, v["mean_diag"]) for n, v in c.items() if v["mean_diag"]["rhat"] is not None]
        cols = [("<f^2> all", a["second_moment_diag"])] + [(f"<f> {n}", m) for n, m in means]
        st = r["stopping"]
        rows.append({
            "seed": k, "chains": j["settings"]["chains"], "cpu_s": cpu, "wall_s": wall,
            "samples_per_chain": st["samples_per_chain"], "stopped_because": st["stopped_because"],
            "burn_in_sweeps": r["burn_in"]["sweeps"], "burn_in_reached_cap": r["burn_in"]["reached_cap"],
            "max_rhat": max(m["rhat"] for _, m in cols),
            "max_rhat_of": max(cols, key=lambda x: x[1]["rhat"])[0],
            "min_ess_bulk": min(m["ess_bulk"] for _, m in cols),
            "min_ess_bulk_of": min(cols, key=lambda x: x[1]["ess_bulk"])[0],
            "rhat_f2": a["second_moment_diag"]["rhat"], "ess_f2": a["second_moment_diag"]["ess_bulk"],
            "ess_slowest_force": r["slowest_force"]["ess"],
            "var_rel": a["variance"] / a["mean"] ** 2, "n_forces": j["counts"]["n_forces"],
            "dimension": j["counts"]["dimension"], "basis": j["counts"]["basis"],
            "rounding": j["rounding"]["applied"], "moves": j["moves"],
            "checks": len(st["checks"]),
        })
    if rows:
        with open(f"{out}/{s}/target-runs.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return rows


def main():
    out, specs = sys.argv[1], sys.argv[2:]
    work, target = [], []
    for spec in specs:
        s, samples, seeds, budget, mode = spec.split(":")
        samples, seeds = int(samples), int(seeds)
        if mode == "target":
            for r in target_scene(out, s, samples, seeds):
                t = "yes" if r["max_rhat"] < 1.01 and r["min_ess_bulk"] >= 400 else "no"
                target.append(
                    f"| {s} | {r['n_forces']} | {r['dimension']} | {r['basis']}, rounding "
                    f"{'on' if r['rounding'] else 'off'} | {r['seed']} | {r['chains']} | "
                    f"{r['burn_in_sweeps']}{' (cap)' if r['burn_in_reached_cap'] else ''} | "
                    f"{r['samples_per_chain']} ({r['stopped_because']}) | {r['cpu_s']:.1f} | "
                    f"{r['wall_s']:.1f} | {r['max_rhat']:.4f} ({r['max_rhat_of']}) | "
                    f"{r['min_ess_bulk']:.0f} ({r['min_ess_bulk_of']}) | "
                    f"{r['ess_slowest_force']:.0f} | {t} | {r['var_rel']:.5f} |")
            continue
        rows = work_scene(out, s, samples, seeds)
        h = None
        hp = f"{out}/{s}/hopsy-b{budget}.json"
        if os.path.exists(hp):
            h = json.load(open(hp))
        n = len(rows)
        if n < 2:
            work.append(f"| {s} | | | {n} runs | | | | | | |")
            continue
        v = [r["var_rel"] for r in rows]
        m = sum(v) / n
        se = math.sqrt(sum((x - m) ** 2 for x in v) / (n - 1) / n)
        cpu = sum(r["cpu_s"] for r in rows) / n
        fw = se * se * cpu
        burn = sum(r["burn_in_sweeps"] for r in rows) / n
        caps = sum(1 for r in rows if r["burn_in_reached_cap"])
        r0 = rows[0]
        fne_txt = (f"{m:.5f} ± {se:.5f} | {cpu:.2f} | {fw:.2e}")
        if h:
            z = (m - h["var_rel"]) / math.hypot(se, h["var_rel_se"])
            hop = (f"{h['var_rel']:.5f} ± {h['var_rel_se']:.5f} | {h['sweeps']} sweeps, "
                   f"{h['cpu_s']:.1f} (SVD {h['svd_cpu_s']:.1f}) | {h['work']:.2e} | "
                   f"**{adv(h['work'] / fw)}** | {z:+.1f}")
        else:
            hop = "not run | | | | "
        work.append(
            f"| {s} | {r0['n_forces']} | {r0['dimension']} | {r0['basis']}, "
            f"{'rounded' if r0['rounding'] else 'not rounded'}; {samples} samples, "
            f"burn-in {burn:.0f} sweeps mean{f' ({caps} at cap)' if caps else ''} | {n} | "
            f"{fne_txt} | {hop} |")
    lines = []
    if work:
        lines += [
            "| scene | forces | D | fne route; samples per run; automatic burn-in | fne seeds | "
            "fne var(f/⟨f⟩) mean ± SE | fne CPU-s per run | fne work | hopsy var(f/⟨f⟩) ± SE "
            "(40 batch means) | hopsy: measured sweeps, CPU-s (SVD, not charged) | hopsy work | "
            "fne advantage (hopsy work / fne work) | z |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ] + work
    if target:
        lines += [
            "",
            "| scene | forces | D | route | seed | chains | burn-in sweeps | samples per chain "
            "(stop) | CPU-s | wall-s | max R-hat (of) | min bulk ESS (of) | slowest-force ESS | "
            "R-hat < 1.01 and ESS ≥ 400 | var(f/⟨f⟩) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ] + target
    txt = "\n".join(lines)
    print(txt)
    open(f"{out}/table.md", "w").write(txt + "\n")


if __name__ == "__main__":
    main()
