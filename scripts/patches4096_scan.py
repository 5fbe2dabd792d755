"""Table of the patch-layout scan: python3 scan_summary.py OUTJSON REFJSON TRANSIENTJSON scan-*.json
(each scan-TAG.json: the line of examples/patch_scan; scan-TAG/summary.json; scan-TAG.time)."""
import json, sys, re, math
out, refp, trp, files = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:]
sd_draw = json.load(open(trp))["per_draw_sd_second_half"]
ref = json.load(open(refp))
pooled = ref["pooled_over_seeds"]
nref = len(ref["runs"])
rows = []
for f in files:
    tag = f[:-5]
    line = json.loads(open(f).read().strip().splitlines()[-1])
    s = json.load(open(f"{tag}/summary.json"))
    r = s["results"]
    tv = open(f"{tag}.time").read()
    user = float(re.search(r"User time \(seconds\): ([\d.]+)", tv).group(1))
    sys_ = float(re.search(r"System time \(seconds\): ([\d.]+)", tv).group(1))
    samples = s["settings"]["samples_per_chain"]
    burn = r["burn_in"]["sweeps"]
    sweeps = samples + burn
    ms = line["chain_s"] / sweeps * 1000
    sample_s = line["chain_s"] * samples / sweeps
    ess = {}
    z = {}
    for c in r["classes"]:
        n = c["name"]
        ess[f"mean[{n}]"] = c["mean_diag"]["ess_bulk"]
        ess[f"m2[{n}]"] = c["second_moment_diag"]["ess_bulk"]
        # z of the class mean against the reference (pooled over seeds, SE over seeds)
        m, se = pooled[n]["mean"]
        z[f"mean[{n}]"] = (c["mean"] - m) / math.hypot(c["mean_se"], se)
    # var(f/<f>) of `all`: run-to-run sd from the reference seeds, scaled by the ESS ratio
    va = r["classes"][0]["second_moment"] / r["classes"][0]["mean"] ** 2 - 1
    vm, vse = pooled["all"]["var_over_mean2"]
    # the run's error: the per-draw sd of var(f/<f>) (a transient run's second half) / sqrt(ESS <f^2>)
    sd_run = sd_draw / math.sqrt(ess["m2[all]"])
    z["var_all"] = (va - vm) / math.hypot(sd_run, vse)
    sf = r["slowest_force"]["ess"] if r["slowest_force"] else None
    emin = min(ess.values())
    # CPU-s to ESS 400 of every class mean and <f^2>: setup + this burn-in + samples at this rate
    t400 = line["setup_s"] + line["chain_s"] * burn / sweeps + 400 / (emin / sample_s)
    rows.append(dict(tag=tag, radius=line["radius"], stride=line["stride"], min_coverage=line["min_coverage"],
                     columns=line["columns"], rank=line["rank"], complement=line["complement"],
                     directions=s["moves_per_sweep"], setup_cpu_s=line["setup_s"], chain_cpu_s=line["chain_s"],
                     process_cpu_s=user + sys_, ms_per_sweep=ms, burn_in=burn, samples=samples,
                     ess=ess, ess_per_sample_cpu_s={k: v / sample_s for k, v in ess.items()},
                     ess_min=emin, slowest_force=r["slowest_force"], tau_max=r["batches"]["tau_max"],
                     var_all=va, z_vs_reference=z, cpu_s_to_ess400=t400,
                     rhat_max=max(max(c["mean_diag"]["rhat"], c["second_moment_diag"]["rhat"]) for c in r["classes"])))
json.dump({"command": "RAYON_NUM_THREADS=1 nice -n 10 /usr/bin/time -v target/release/examples/patch_scan j4096.json scan-TAG RADIUS STRIDE COVERAGE 10000 20000 1",
           "note": "ess: bulk ESS of 20000 samples, 1 chain; ess_per_sample_cpu_s: per CPU-s of the sampling phase; cpu_s_to_ess400: setup + burn-in + the sampling CPU-s that ESS 400 of the slowest class moment needs at this rate; z_vs_reference: class means against the pooled reference (SE over seeds and batch-means SE), var_all against it with the run's error = per-draw sd of var(f/<f>) (0.0072, the default route's transient run, second half) / sqrt(bulk ESS of <f^2> all)",
           "rows": rows}, open(out, "w"), indent=1)
print("| radius | stride | threshold | columns (rank) + complement | setup CPU-s | ms/sweep | ESS <f^2> | ESS class means | ESS min / sample CPU-s | slowest force ESS (tau) | CPU-s to ESS 400 | var(f/<f>) all (z) | max z class means | max R-hat |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for x in rows:
    e = x["ess"]
    means = [v for k, v in e.items() if k.startswith("mean")]
    zm = max(abs(v) for k, v in x["z_vs_reference"].items() if k.startswith("mean"))
    sf = x["slowest_force"]
    print(f"| {x['radius']} | {x['stride']} | {x['min_coverage']} | {x['columns']} ({x['rank']}) + {x['complement']} | {x['setup_cpu_s']:.1f} | {x['ms_per_sweep']:.2f} | {e['m2[all]']:.0f} | {min(means):.0f}-{max(means):.0f} | {x['ess_min'] / (x['chain_cpu_s']*x['samples']/(x['samples']+x['burn_in'])):.2f} | {sf['ess']:.0f} ({x['tau_max']:.0f}) | {x['cpu_s_to_ess400']:.0f} | {x['var_all']:.5f} ({x['z_vs_reference']['var_all']:+.1f}) | {zm:.1f} | {x['rhat_max']:.4f} |")
