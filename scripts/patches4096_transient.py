"""var(f/<f>) of class `all` per draw from a trace (fne sample --trace, burn-in 0): block means
from the start. usage: python3 transient.py DIR REF_VAR"""
import json, struct, sys, math
d, ref = sys.argv[1], float(sys.argv[2])
meta = json.load(open(f"{d}/trace.json"))
raw = open(f"{d}/trace.npy", "rb").read()
assert raw[:6] == b"\x93NUMPY"
hl = struct.unpack("<H", raw[8:10])[0]
data = raw[10 + hl:]
ch, n, k = meta["shape"]
vals = struct.unpack(f"<{ch*n*k}d", data)
cols = meta["columns"]
im, i2 = cols.index("mean[all]"), cols.index("m2[all]")
v = [vals[j*k + i2] / vals[j*k + im] ** 2 - 1 for j in range(n)]  # chain 0
edges = [0, 1, 10, 100, 200, 500, 1000, 2000, 5000, 10000, 20000, 40000]
edges = [e for e in edges if e < n] + [n]
tail = v[n // 2:]
mt = sum(tail) / len(tail)
sd = math.sqrt(sum((x - mt) ** 2 for x in tail) / (len(tail) - 1))
out = {"dir": d, "draws": n, "reference": ref, "per_draw_sd_second_half": sd, "blocks": []}
for a, b in zip(edges, edges[1:]):
    m = sum(v[a:b]) / (b - a)
    out["blocks"].append([a, b, m, m - ref])
    print(f"draws [{a},{b}): var(f/<f>) {m:.5f}  minus reference {m-ref:+.5f}")
print(f"first draw {v[0]:.5f}; per-draw sd (second half) {sd:.5f}")
json.dump(out, open(f"{d}.transient.json", "w"), indent=1)
