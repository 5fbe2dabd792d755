#!/usr/bin/env python3
"""Integrated autocorrelation times of the row totals of a triangular lattice (issue 13 item 6).

usage: row_modes.py PACKING.json RUN_DIR
RUN_DIR from `fne sample PACKING --chains 1 --trace all --out RUN_DIR`. A row is a closed
chain of same-label contacts (union-find over shared particles: each particle has two
contacts of each bond family). For each family the row totals R_k are ordered along the
family's row-adjacency cycle and their Fourier amplitudes at k = 1, 2 (cos and sin) are
taken; prints the integrated autocorrelation time (Sokal window, c = 5) of those modes, of
the largest single-row total tau, and of the pooled <f^2> of class all (in draws =
sweeps at --thin 1). Pure Python (no numpy).
"""
import json, math, struct, sys

def read_npy(path):
    with open(path, 'rb') as f:
        magic = f.read(6); ver = f.read(2)
        hlen = struct.unpack('<H', f.read(2))[0]
        header = eval(f.read(hlen).decode())
        shape = header['shape']
        import array
        a = array.array('d'); a.frombytes(f.read())
    return shape, a

def iat(x, c=5.0):
    n = len(x); m = sum(x) / n
    y = [v - m for v in x]
    c0 = sum(v * v for v in y) / n
    if c0 == 0: return float('nan')
    tau = 1.0
    for t in range(1, n // 2):
        ct = sum(y[i] * y[i + t] for i in range(n - t)) / n
        tau += 2 * ct / c0
        if t >= c * tau: break
    return tau

def main():
    pk, run = sys.argv[1], sys.argv[2]
    p = json.load(open(pk))
    contacts = p['contacts']
    tj = json.load(open(run + '/trace.json'))
    shape, a = read_npy(run + '/trace.npy')
    _, draws, k = shape
    cols = tj['columns']
    nf = len(contacts)
    assert cols[:nf] == ['f[%d]' % i for i in range(nf)], 'trace all expected'
    # rows: union-find of same-label contacts sharing a particle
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
    rows = {}
    for c in range(nf):
        rows.setdefault(root(c), []).append(c)
    fams = {}
    for r, cs in rows.items():
        fams.setdefault(contacts[cs[0]]['label'], []).append(r)
    # particle -> row of each family; adjacency cycle
    prow = {}
    for r, cs in rows.items():
        lab = contacts[cs[0]]['label']
        for c in cs:
            for q in (contacts[c]['i'], contacts[c]['j']):
                prow[(lab, q)] = r
    j2 = cols.index('second_moment[all]') if 'second_moment[all]' in cols else None
    if j2 is None:
        j2 = [i for i, n in enumerate(cols) if 'all' in n and ('2' in n or 'second' in n)][0]
    series = {}
    for lab, rs in fams.items():
        adj = {r: set() for r in rs}
        for ct in contacts:
            a1, b1 = prow[(lab, ct['i'])], prow[(lab, ct['j'])]
            if a1 != b1:
                adj[a1].add(b1); adj[b1].add(a1)
        order = [rs[0]]
        while len(order) < len(rs):
            nxt = [r for r in adj[order[-1]] if r not in order]
            if not nxt: break
            order.append(nxt[0])
        m = len(order)
        tot = [[0.0] * draws for _ in order]
        for ri, r in enumerate(order):
            t = tot[ri]
            for c in rows[r]:
                for d in range(draws):
                    t[d] += a[d * k + c]
        for kk in (1, 2):
            if 2 * kk > m: continue
            for trig, fn in (('cos', math.cos), ('sin', math.sin)):
                w = [fn(2 * math.pi * kk * i / m) for i in range(m)]
                series['%s rows=%d k=%d %s' % (lab, m, kk, trig)] = [sum(w[i] * tot[i][d] for i in range(m)) for d in range(draws)]
        series['%s single row 0' % lab] = tot[0]
    series['<f^2> all (%s)' % cols[j2]] = [a[d * k + j2] for d in range(draws)]
    for name, x in series.items():
        print('%-40s tau_int = %8.1f draws' % (name, iat(x)))

main()
