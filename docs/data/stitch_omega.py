"""Stitch a central ln Omega scan and geometric tip scans into one curve relative to tau = 0.
usage: stitch.py DIR TAU_MAX TAU_MIN OUT.csv ; DIR holds central/, max-X/, min-X/ (scan outputs,
X the distance of the range's end to the threshold)."""
import csv, math, sys, glob
d, tmax, tmin, out = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
def load(p):
    r = list(csv.DictReader(open(p + '/omega.csv')))
    return [(float(x['tau_lo']), float(x['tau_hi']), float(x['ln_omega']), float(x['ln_omega_se']), int(x['count'])) for x in r]
def centre(b): return 0.5 * (b[0] + b[1])
def interp(bins, t):
    pts = [(centre(b), b[2], b[3]) for b in bins if math.isfinite(b[2])]
    pts.sort()
    for (t0, l0, s0), (t1, l1, s1) in zip(pts, pts[1:]):
        if t0 <= t <= t1:
            a = (t - t0) / (t1 - t0)
            return l0 + a * (l1 - l0), max(s0, s1)
    return None
central = load(d + '/central')
rows = [(b, 'central', 0.0, 0.0) for b in central]  # (bin, piece, offset, offset_se)
for side, tc in [('max', tmax), ('min', tmin)]:
    sgn = 1 if side == 'max' else -1
    pieces = sorted(glob.glob(f'{d}/{side}-*'), key=lambda s: -float(s.split('-')[-1]))
    prev, prev_off, prev_se, prev_name = central, 0.0, 0.0, 'central'
    # x = distance to threshold; each piece keeps x below the middle of its overlap with the previous
    cut_prev = None
    for p in pieces:
        bins = load(p)
        # offset from the overlap: differences at this piece's populated bin centres
        diffs = []
        for b in bins:
            if not math.isfinite(b[2]):
                continue
            q = interp(prev, centre(b))
            if q is not None:
                diffs.append((q[0] + prev_off - b[2], b[3] ** 2 + q[1] ** 2))
        if not diffs:
            sys.exit(f'{p}: no overlap with {prev_name}')
        w = [1 / v for _, v in diffs]
        off = sum(x * wi for (x, _), wi in zip(diffs, w)) / sum(w)
        off_se = math.sqrt(prev_se ** 2 + 1 / sum(w))
        xs = [abs(tc - centre(b)) for b in bins]
        ov = [abs(tc - t) for t in [centre(b) for b in bins] if interp(prev, t) is not None]
        cut = math.sqrt(min(ov) * max(ov))  # boundary: geometric middle of the overlap
        # previous piece keeps x > cut, this one x <= cut
        rows = [r for r in rows if not (r[1] == prev_name and abs(tc - centre(r[0])) <= cut and sgn * centre(r[0]) > 0)]
        rows += [(b, p.split('/')[-1], off, off_se) for b in bins if abs(tc - centre(b)) <= cut]
        prev, prev_off, prev_se, prev_name = bins, off, off_se, p.split('/')[-1]
rows.sort(key=lambda r: centre(r[0]))
# reference: central's bin containing 0 has ln Omega 0 already
with open(out, 'w') as f:
    f.write('tau_lo,tau_hi,ln_omega,ln_omega_se,count,piece\n')
    for b, name, off, ose in rows:
        l = b[2] + off if math.isfinite(b[2]) else float('-inf')
        se = math.sqrt(b[3] ** 2 + ose ** 2) if math.isfinite(b[3]) else float('nan')
        f.write(f'{b[0]:.8f},{b[1]:.8f},{l:.6e},{se:.3e},{b[4]},{name}\n')
print('wrote', out, len(rows), 'bins')
