#!/usr/bin/env python3
"""Split the second moment of each bond family into its between-row and within-row parts.

usage: row_split.py PACKING.json RUN_DIR
RUN_DIR from `fne sample PACKING --chains 1 --trace all --out RUN_DIR`. Rows are found as in
row_modes.py (union-find of same-label contacts sharing a particle). Per draw and family,
with n contacts and rows r of n_r contacts and totals R_r:
  f2 = sum f^2 / n,  between = sum_r R_r^2 / n_r / n,  within = f2 - between,
so `between` is what the row totals carry and `within` the spread of the forces along the
rows. Prints the variance over draws and the integrated autocorrelation time (Sokal's window,
c = 5, in draws) of each part. Pure Python (no numpy).
"""
import array, json, struct, sys

def iat(x, c=5.0):
    n = len(x); m = sum(x) / n
    y = [v - m for v in x]
    c0 = sum(v * v for v in y) / n
    if c0 == 0: return float('nan')
    tau = 1.0
    for t in range(1, n // 2):
        tau += 2 * sum(y[i] * y[i + t] for i in range(n - t)) / n / c0
        if t >= c * tau: break
    return tau

def var(x):
    m = sum(x) / len(x)
    return sum((v - m) ** 2 for v in x) / len(x)

def main():
    pk, run = sys.argv[1], sys.argv[2]
    contacts = json.load(open(pk))['contacts']
    cols = json.load(open(run + '/trace.json'))['columns']
    nf = len(contacts)
    assert cols[:nf] == ['f[%d]' % i for i in range(nf)], 'trace all expected'
    with open(run + '/trace.npy', 'rb') as f:
        f.read(8)
        hlen = struct.unpack('<H', f.read(2))[0]
        _, draws, k = eval(f.read(hlen).decode())['shape']
        a = array.array('d'); a.frombytes(f.read())
    parent = list(range(nf))
    def root(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]; x = parent[x]
        return x
    by = {}
    for c, ct in enumerate(contacts):
        for q in (ct['i'], ct['j']):
            key = (ct['label'], q)
            if key in by:
                ra, rb = root(c), root(by[key]); parent[max(ra, rb)] = min(ra, rb)
            else:
                by[key] = c
    fams = {}
    for c in range(nf):
        fams.setdefault(contacts[c]['label'], {}).setdefault(root(c), []).append(c)
    for lab, rows in fams.items():
        n = sum(len(r) for r in rows.values())
        f2, between = [], []
        for d in range(draws):
            x = a[d * k:(d + 1) * k]
            f2.append(sum(x[c] ** 2 for r in rows.values() for c in r) / n)
            between.append(sum(sum(x[c] for c in r) ** 2 / len(r) for r in rows.values()) / n)
        within = [u - v for u, v in zip(f2, between)]
        print('%-8s %3d rows  var f2 %.3e between %.3e within %.3e   tau f2 %.1f between %.1f within %.1f draws'
              % (lab, len(rows), var(f2), var(between), var(within), iat(f2), iat(between), iat(within)))

main()
