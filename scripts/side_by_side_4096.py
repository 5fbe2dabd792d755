"""Pool the runs of benches/patch-complement.sh: per prefix (OUT/r12 reads OUT/r12-s*/), the
CPU-s per run (user + sys from the .time files), var(f/<f>) of class `all` with its SE over
seeds, work = SE^2 x CPU-s, the smallest bulk ESS over the class means and the pooled <f^2>,
the largest R-hat, and the slowest force's ESS.
usage: python3 scripts/side_by_side_4096.py OUT/r12 OUT/r0"""
import glob
import json
import statistics as st
import sys

for prefix in sys.argv[1:]:
    res = []
    for d in sorted(glob.glob(f"{prefix}-s*/")):
        try:
            s = json.load(open(d + "summary.json"))
        except FileNotFoundError:  # a run still going, or killed
            continue
        r = s["results"]
        u, y = open(d[:-1] + ".time").read().split()[:2]
        cl = {c["name"]: c for c in r["classes"]}
        a = cl["all"]
        ess = [c["mean_diag"]["ess_bulk"] for c in r["classes"]]
        ess.append(a["second_moment_diag"]["ess_bulk"])
        rh = [c["mean_diag"]["rhat"] for c in r["classes"]]
        rh.append(a["second_moment_diag"]["rhat"])
        res.append(dict(cpu=float(u) + float(y), v=a["variance"] / a["mean"] ** 2,
                        ess=min(ess), rhat=max(rh), slow=r["slowest_force"]["ess"]))
    if len(res) < 2:
        print(f"{prefix}: {len(res)} runs (need 2)")
        continue
    cpu = st.mean(x["cpu"] for x in res)
    v = [x["v"] for x in res]
    se = st.stdev(v) / len(v) ** 0.5
    print(f"{prefix}: runs {len(res)}, CPU-s {cpu:.1f}, var(f/<f>) {st.mean(v):.5f} +- {se:.5f}, "
          f"work {se * se * cpu:.2e}, min class ESS {[round(x['ess']) for x in res]} "
          f"({st.mean(x['ess'] for x in res) / cpu:.2f} per CPU-s), max R-hat "
          f"{[round(x['rhat'], 4) for x in res]}, slowest-force ESS {[round(x['slow']) for x in res]}")
