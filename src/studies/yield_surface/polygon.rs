//! Plane geometry of the yield polygon: chords of a line, support values, and the extremes
//! of the radial function. Points are `[X, Y]` in the normalised deviatoric plane of
//! [`super`]; the polygon's vertices are in counter-clockwise order, without repeats.

/// Points closer than this (in the units of X, Y) are the same point of the polygon.
pub(super) const SAME_POINT: f64 = 1e-13;

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// The outward unit normal of the edge from `a` to `b` of a counter-clockwise polygon, or
/// None when the two points coincide.
pub(super) fn outward_normal(a: [f64; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let e = sub(b, a);
    let l = norm(e);
    if l <= SAME_POINT {
        return None;
    }
    Some([e[1] / l, -e[0] / l])
}

/// Where a line crosses the polygon: `t` in `[lo, hi]`, and the index `i` of the edge
/// (from vertex `i` to `i + 1`) that bounds each end (`usize::MAX` for a polygon of fewer
/// than three vertices).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Chord {
    pub lo: f64,
    pub hi: f64,
    pub lo_edge: usize,
    pub hi_edge: usize,
}

/// The chord of the line `base + t d` (`d` a unit vector) through the convex polygon `v`, or
/// None if the line misses it. Degenerate polygons (one point, one segment) are accepted;
/// the line then has to pass within [`SAME_POINT`] of them.
pub(super) fn chord(v: &[[f64; 2]], base: [f64; 2], d: [f64; 2]) -> Option<Chord> {
    let perp = [-d[1], d[0]];
    match v.len() {
        0 => None,
        1 => {
            let q = sub(v[0], base);
            (dot(q, perp).abs() <= SAME_POINT).then(|| {
                let t = dot(q, d);
                Chord {
                    lo: t,
                    hi: t,
                    lo_edge: usize::MAX,
                    hi_edge: usize::MAX,
                }
            })
        }
        2 => {
            // The segment a + s (b - a), s in [0, 1].
            let (qa, qb) = (sub(v[0], base), sub(v[1], base));
            let (ha, hb) = (dot(qa, perp), dot(qb, perp));
            if ha.abs() <= SAME_POINT && hb.abs() <= SAME_POINT {
                let (ta, tb) = (dot(qa, d), dot(qb, d));
                return Some(Chord {
                    lo: ta.min(tb),
                    hi: ta.max(tb),
                    lo_edge: usize::MAX,
                    hi_edge: usize::MAX,
                });
            }
            if ha * hb > 0.0 {
                return None;
            }
            let s = ha / (ha - hb);
            let t = dot(qa, d) + s * (dot(qb, d) - dot(qa, d));
            Some(Chord {
                lo: t,
                hi: t,
                lo_edge: usize::MAX,
                hi_edge: usize::MAX,
            })
        }
        n => {
            let mut c = Chord {
                lo: f64::NEG_INFINITY,
                hi: f64::INFINITY,
                lo_edge: usize::MAX,
                hi_edge: usize::MAX,
            };
            for i in 0..n {
                let (a, b) = (v[i], v[(i + 1) % n]);
                let Some(m) = outward_normal(a, b) else {
                    continue;
                };
                // m . (base + t d) <= m . a
                let md = dot(m, d);
                let rhs = dot(m, sub(a, base));
                if md.abs() < 1e-15 {
                    if rhs < -SAME_POINT {
                        return None;
                    }
                } else if md > 0.0 {
                    let t = rhs / md;
                    if t < c.hi {
                        c.hi = t;
                        c.hi_edge = i;
                    }
                } else {
                    let t = rhs / md;
                    if t > c.lo {
                        c.lo = t;
                        c.lo_edge = i;
                    }
                }
            }
            if c.lo > c.hi {
                // A line that touches a vertex may come out crossed by round-off.
                if c.lo - c.hi > SAME_POINT {
                    return None;
                }
                let t = 0.5 * (c.lo + c.hi);
                c.lo = t;
                c.hi = t;
            }
            (c.lo.is_finite() && c.hi.is_finite()).then_some(c)
        }
    }
}

/// The support value `max_i d . v_i` and the index of a vertex that attains it.
pub(super) fn support(v: &[[f64; 2]], d: [f64; 2]) -> (f64, usize) {
    v.iter()
        .enumerate()
        .map(|(i, p)| (dot(*p, d), i))
        .fold((f64::NEG_INFINITY, 0), |a, b| if b.0 > a.0 { b } else { a })
}

/// The smallest and largest distance from the origin to the boundary of a polygon that
/// contains the origin strictly: `(h_min, edge)` the nearest edge line (with its foot on the
/// edge, by convexity) and `(r_max, vertex)` the farthest vertex. None if the origin is not
/// strictly inside (or the polygon has fewer than three vertices).
pub(super) fn radial_extremes(v: &[[f64; 2]]) -> Option<((f64, usize), (f64, usize))> {
    let n = v.len();
    if n < 3 {
        return None;
    }
    let mut near = (f64::INFINITY, usize::MAX);
    for i in 0..n {
        let Some(m) = outward_normal(v[i], v[(i + 1) % n]) else {
            continue;
        };
        let h = dot(m, v[i]);
        if h <= SAME_POINT {
            return None;
        }
        if h < near.0 {
            near = (h, i);
        }
    }
    let far = v
        .iter()
        .enumerate()
        .map(|(i, p)| (norm(*p), i))
        .fold((0.0, 0), |a, b| if b.0 > a.0 { b } else { a });
    Some((near, far))
}

/// The weight `w` with `foot = w a + (1 - w) b` for the point of segment `ab` nearest to
/// `foot`, clamped to [0, 1].
pub(super) fn segment_weight(a: [f64; 2], b: [f64; 2], foot: [f64; 2]) -> f64 {
    let e = sub(a, b);
    let l2 = dot(e, e);
    if l2 <= SAME_POINT * SAME_POINT {
        return 1.0;
    }
    (dot(sub(foot, b), e) / l2).clamp(0.0, 1.0)
}

/// Indices of the convex hull of `pts`, counter-clockwise from the lowest-leftmost point,
/// without collinear or repeated points (Andrew's monotone chain). A convex polygon's edge
/// normals turn monotonically, so a very short edge between two nearly equal support points
/// cannot cut into the polygon.
pub(super) fn convex_hull(pts: &[[f64; 2]]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..pts.len()).collect();
    idx.sort_by(|&a, &b| {
        pts[a][0]
            .total_cmp(&pts[b][0])
            .then(pts[a][1].total_cmp(&pts[b][1]))
    });
    idx.dedup_by(|a, b| norm(sub(pts[*a], pts[*b])) <= SAME_POINT);
    if idx.len() < 3 {
        return idx;
    }
    let cross = |o: usize, a: usize, b: usize| {
        let (u, v) = (sub(pts[a], pts[o]), sub(pts[b], pts[o]));
        u[0] * v[1] - u[1] * v[0]
    };
    let mut h: Vec<usize> = Vec::with_capacity(2 * idx.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &usize>> = if pass == 0 {
            Box::new(idx.iter())
        } else {
            Box::new(idx.iter().rev())
        };
        for &i in it {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], i) <= 0.0 {
                h.pop();
            }
            h.push(i);
        }
        h.pop();
    }
    h
}
