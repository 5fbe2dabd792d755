"""Replay the automatic burn-in's trend test on a chain traced from its start, with two
errors of a window mean: 16 batch means (the rule's) and the initial positive sequence
(Geyer, no batch length); also tau_int (Sokal, c = 5) over the second half and block means.
usage: fne sample SCENE --chains 1 --seed S --burn-in 0 --samples N --trace 0 --out RUN
       python3 scripts/burn_in_trend.py RUN/trace.npy [COLUMN BLOCK]   (needs numpy)"""
import json
import sys

import numpy as np

trace = sys.argv[1]
x = np.load(trace)[0]
names = json.load(open(trace.replace(".npy", ".json")))["columns"]


def acf(y):
    y = y - y.mean()
    n = len(y)
    f = np.fft.rfft(y, 2 * n)
    return np.fft.irfft(f * np.conj(f))[:n] / n


def tau_sokal(y, c=5):
    a = acf(y)
    a = a / a[0]
    t = 1.0
    for m in range(1, len(a)):
        t += 2 * a[m]
        if m >= c * t:
            break
    return t


def bm_var(y, nb=16):
    b = np.array([c.mean() for c in np.array_split(y, nb)])
    return b.var(ddof=1) / nb


def geyer_var(y):
    a = acf(y)
    s, m = 0.0, 0
    while 2 * m + 1 < len(a):
        g = a[2 * m] + a[2 * m + 1]
        if g <= 0:
            break
        s += g
        m += 1
    return (2 * s - a[0]) / len(y)


half = x[len(x) // 2:]
print("tau_int (Sokal) over the second half, sweeps:")
for q, n in enumerate(names):
    print(f"  {n:24s} {tau_sokal(half[:, q]):7.1f}")
ends = [100 * 2 ** j for j in range(20) if 100 * 2 ** j <= len(x)]
for j in range(1, len(ends)):
    a, b, c = (ends[j - 2] if j >= 2 else 0), ends[j - 1], ends[j]
    prev, cur = x[a:b], x[b:c]
    d = cur.mean(0) - prev.mean(0)
    z_bm = [d[q] / np.sqrt(bm_var(cur[:, q]) + bm_var(prev[:, q])) for q in range(x.shape[1])]
    z_g = [d[q] / np.sqrt(geyer_var(cur[:, q]) + geyer_var(prev[:, q])) for q in range(x.shape[1])]
    print(f"window ending at {c}: z (16 batches) {np.round(z_bm, 1)}\n"
          f"{'':22s}z (Geyer)      {np.round(z_g, 1)}")
if len(sys.argv) > 3:
    q, blk = int(sys.argv[2]), int(sys.argv[3])
    y = x[: len(x) // blk * blk, q]
    bl = y.reshape(-1, blk).mean(1)
    ref = x[len(x) // 2:, q].mean()
    print(f"{names[q]}: means of {blk}-sweep blocks minus the second half's mean (x 1e4):")
    print(np.round((bl - ref) * 1e4, 1))
    print(f"sd of the second half's block means (x 1e4): {bl[len(bl) // 2:].std(ddof=1) * 1e4:.1f}")
