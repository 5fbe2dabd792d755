"""Per-seed and pooled summary of the jammed-4096 patch-route reference runs.
usage: python3 summarize.py OUTJSON DIR1 [DIR2 ...] (each DIR holds summary.json, timing.json,
and DIR.time from /usr/bin/time -v)."""
import json, sys, math, re
out, dirs = sys.argv[1], sys.argv[2:]
runs = []
for d in dirs:
    s = json.load(open(f"{d}/summary.json"))
    t = json.load(open(f"{d}/timing.json"))
    r = s["results"]
    tv = open(f"{d}.time").read()
    user = float(re.search(r"User time \(seconds\): ([\d.]+)", tv).group(1))
    sys_ = float(re.search(r"System time \(seconds\): ([\d.]+)", tv).group(1))
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", tv).group(1)
    classes = {}
    for c in r["classes"]:
        classes[c["name"]] = {
            "mean": c["mean"], "mean_se": c["mean_se"],
            "second_moment": c["second_moment"],
            "variance": c["variance"],
            "var_over_mean2": c["second_moment"] / c["mean"] ** 2 - 1.0,
            "mean_rhat": c["mean_diag"]["rhat"], "mean_ess_bulk": c["mean_diag"]["ess_bulk"],
            "m2_rhat": c["second_moment_diag"]["rhat"], "m2_ess_bulk": c["second_moment_diag"]["ess_bulk"],
        }
    runs.append({
        "dir": d, "seed": s["settings"]["seed"],
        "samples_per_chain": s["settings"]["samples_per_chain"],
        "burn_in_sweeps": r["burn_in"]["sweeps"],
        "basis_counts": s["counts"]["basis_note"].split(";")[0],
        "cpu_s_user": user, "cpu_s_sys": sys_, "wall": wall,
        "setup_seconds": t["setup_seconds"], "chain_seconds": t["chain_seconds_this_process"],
        "tau_max_samples": r["batches"]["tau_max"], "tau_max_of": r["batches"]["tau_max_of"],
        "slowest_force": r["slowest_force"],
        "final_residual": r["final_residual"],
        "classes": classes, "warnings": s["warnings"],
    })
pooled = {}
for name in runs[0]["classes"]:
    pooled[name] = {}
    for q in ["mean", "second_moment", "var_over_mean2", "variance"]:
        v = [x["classes"][name][q] for x in runs]
        m = sum(v) / len(v)
        se = math.sqrt(sum((a - m) ** 2 for a in v) / (len(v) - 1) / len(v)) if len(v) > 1 else float("nan")
        pooled[name][q] = [m, se]
json.dump({"command": "RAYON_NUM_THREADS=1 nice -n 10 /usr/bin/time -v fne sample j4096.json --basis patches --chains 1 --burn-in 20000 --samples 60000 --seed S --out ref-sS --quiet (fne at d82b5c8; j4096.json = fne generate jammed --n 4096 --seed 1, sha256 cd957f73...)",
           "note": "var_over_mean2 = second_moment/mean^2 - 1 (var(f/<f>)); `variance` is summary.json's var(f) in the file's force unit; pooled = [mean, SE] over seeds",
           "runs": runs, "pooled_over_seeds": pooled}, open(out, "w"), indent=1)
for x in runs:
    c = x["classes"]
    print(f"seed {x['seed']}: cpu {x['cpu_s_user']:.1f}+{x['cpu_s_sys']:.1f} s, tau_max {x['tau_max_samples']:.0f} ({x['tau_max_of']}), slowest ESS {x['slowest_force']['ess']:.1f}")
    for n, v in c.items():
        print(f"   {n:12s} mean {v['mean']:.6f}±{v['mean_se']:.6f} m2 {v['second_moment']:.5f} var/m2 {v['var_over_mean2']:.5f} Rhat {v['mean_rhat']:.4f}/{v['m2_rhat']:.4f} ESS {v['mean_ess_bulk']:.0f}/{v['m2_ess_bulk']:.0f}")
for n, v in pooled.items():
    print("pooled", n, {q: f"{a:.6f}±{b:.6f}" for q, (a, b) in v.items()})
