//! The recursion that finds the polygon `S` from support LPs.
//!
//! Between two neighbouring support points `P_a`, `P_b` (normals at angles `a0 < a1`, support
//! values `h_a`, `h_b`) the boundary of `S` lies in the triangle `T = (P_a, P_b, X)`, `X` the
//! crossing of the two supporting lines (at the LPs' dual bounds on the support values, so
//! that an LP that stopped short cannot shrink it). Its depth beyond the chord, `m · (X − P_a)` with `m`
//! the chord's outward normal, bounds how far `S` can stick out there. A segment is settled
//!
//! - when its depth is at most `edge_tol` (no LP needed), or its points coincide;
//! - when the LP along `m` bounds `S` to within `edge_tol` beyond the chord (an edge);
//! - with `Need::Lines`, also when no needed line crosses `T` and `T` cannot hold the
//!   extremes of τ_c (the chord's distance from the origin is not below the smallest support
//!   value found, and `max(|P_a|, |P_b|, |X|)` is not above the largest |P| found): then the
//!   polygon there is left as the chord, which does not change any needed threshold.
//!
//! Otherwise the LP's point splits the segment.

use super::polygon::{self, SAME_POINT};
use super::{Problem, SupportPoint, YieldSettings};
use crate::error::{FneError, Result};
use rayon::prelude::*;

/// What the polygon must resolve exactly.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Need {
    /// The whole boundary (every vertex of `S`, to `edge_tol`).
    Full,
    /// The chords of these lines `base + t d` (`d` a unit vector) and the extremes of τ_c.
    Lines(Vec<([f64; 2], [f64; 2])>),
}

/// Outcome of [`refine`].
pub(super) struct Refined {
    pub support: Vec<SupportPoint>,
    pub hull: Vec<usize>,
    pub max_edge_excess: f64,
    pub rounds: usize,
    /// Largest depth of a segment left unresolved because nothing needed it (0 for
    /// `Need::Full`).
    pub max_unresolved_depth: f64,
    /// Segments settled by their depth bound alone, without an LP.
    pub settled_by_depth: usize,
}

#[derive(Clone, Copy, PartialEq)]
enum Seg {
    Open,
    Done,
    Unneeded(f64),
}

fn crosses(line: &([f64; 2], [f64; 2]), tri: [[f64; 2]; 3]) -> bool {
    let (b, d) = line;
    let side = |p: [f64; 2]| (p[0] - b[0]) * d[1] - (p[1] - b[1]) * d[0];
    let s: Vec<f64> = tri.iter().map(|&p| side(p)).collect();
    let pos = s.iter().any(|&x| x >= -SAME_POINT);
    let neg = s.iter().any(|&x| x <= SAME_POINT);
    pos && neg
}

/// See the module docs. Returns the support points sorted by normal angle and their hull.
pub(super) fn refine(problem: &Problem, s: &YieldSettings, need: &Need) -> Result<Refined> {
    let m = s.initial_directions;
    let two_pi = std::f64::consts::TAU;
    let first: Vec<f64> = (0..m).map(|k| two_pi * k as f64 / m as f64).collect();
    let mut ring: Vec<(f64, SupportPoint)> = first
        .par_iter()
        .map(|&a| problem.solve(a).map(|p| (a, p)))
        .collect::<Result<Vec<_>>>()?;
    let mut state = vec![Seg::Open; ring.len()];
    let mut n_lps = ring.len();
    let mut excess_max: f64 = 0.0;
    let mut rounds = 1;
    let mut settled_by_depth = 0;
    let min_gap = s.min_gap_deg.to_radians();
    loop {
        let len = ring.len();
        // Bounds for the extremes from what is known.
        let h_best = ring
            .iter()
            .map(|(_, p)| p.bound)
            .fold(f64::INFINITY, f64::min);
        let r_best = ring.iter().map(|(_, p)| p.x.hypot(p.y)).fold(0.0, f64::max);
        let mut queries: Vec<(usize, f64, [f64; 2])> = Vec::new();
        for i in 0..len {
            if state[i] != Seg::Open {
                continue;
            }
            let j = (i + 1) % len;
            let a0 = ring[i].0;
            let a1 = if j == 0 {
                ring[0].0 + two_pi
            } else {
                ring[j].0
            };
            let (pa, pb) = (&ring[i].1, &ring[j].1);
            let (va, vb) = ([pa.x, pa.y], [pb.x, pb.y]);
            let close = (va[0] - vb[0]).hypot(va[1] - vb[1]) <= s.edge_tol;
            let Some(nm) = polygon::outward_normal(va, vb) else {
                state[i] = Seg::Done;
                continue;
            };
            if close || a1 - a0 <= min_gap {
                state[i] = Seg::Done;
                continue;
            }
            let mut ang = nm[1].atan2(nm[0]);
            while ang < a0 {
                ang += two_pi;
            }
            if ang >= a1 {
                state[i] = Seg::Done;
                continue;
            }
            // The apex X of the uncertainty triangle.
            let (na, nb) = ([a0.cos(), a0.sin()], [a1.cos(), a1.sin()]);
            let det = na[0] * nb[1] - na[1] * nb[0];
            let apex = (det > 1e-9).then(|| {
                let (ha, hb) = (pa.bound.max(pa.value), pb.bound.max(pb.value));
                [
                    (ha * nb[1] - hb * na[1]) / det,
                    (na[0] * hb - nb[0] * ha) / det,
                ]
            });
            if let Some(x) = apex {
                let depth = nm[0] * (x[0] - va[0]) + nm[1] * (x[1] - va[1]);
                if depth <= s.edge_tol {
                    state[i] = Seg::Done;
                    settled_by_depth += 1;
                    continue;
                }
                if let Need::Lines(lines) = need {
                    let tri = [va, vb, x];
                    let chord_h = nm[0] * va[0] + nm[1] * va[1];
                    let r_top = va[0]
                        .hypot(va[1])
                        .max(vb[0].hypot(vb[1]))
                        .max(x[0].hypot(x[1]));
                    let needed = chord_h < h_best - s.edge_tol
                        || r_top > r_best + s.edge_tol
                        || lines.iter().any(|l| crosses(l, tri));
                    if !needed {
                        state[i] = Seg::Unneeded(depth);
                        continue;
                    }
                }
            }
            queries.push((i, ang, nm));
        }
        if queries.is_empty() {
            break;
        }
        n_lps += queries.len();
        if n_lps > s.max_lps {
            return Err(FneError::Numerical {
                stage: "yield surface".into(),
                detail: format!(
                    "more than max_lps = {} support LPs; raise edge_tol or max_lps",
                    s.max_lps
                ),
            });
        }
        rounds += 1;
        let solved: Vec<SupportPoint> = queries
            .par_iter()
            .map(|&(_, ang, _)| problem.solve(ang))
            .collect::<Result<Vec<_>>>()?;
        let mut insert: Vec<Option<(f64, SupportPoint)>> = (0..len).map(|_| None).collect();
        for ((i, ang, nm), sp) in queries.into_iter().zip(solved) {
            let pa = &ring[i].1;
            let excess = sp.bound.max(sp.value) - (nm[0] * pa.x + nm[1] * pa.y);
            if excess <= s.edge_tol {
                state[i] = Seg::Done;
                excess_max = excess_max.max(excess);
            } else {
                insert[i] = Some((ang, sp));
            }
        }
        let mut next = Vec::with_capacity(len * 2);
        let mut next_state = Vec::with_capacity(len * 2);
        for (i, (item, new)) in ring.into_iter().zip(insert).enumerate() {
            next.push(item);
            match new {
                Some(p) => {
                    next_state.push(Seg::Open);
                    next.push(p);
                    next_state.push(Seg::Open);
                }
                None => next_state.push(state[i]),
            }
        }
        // Every inserted angle lies strictly inside its segment and below 2π (the first
        // normal is at angle 0), so the ring stays sorted.
        ring = next;
        state = next_state;
    }
    let max_unresolved_depth = state
        .iter()
        .map(|s| match s {
            Seg::Unneeded(d) => *d,
            _ => 0.0,
        })
        .fold(0.0, f64::max);
    let support: Vec<SupportPoint> = ring.into_iter().map(|(_, p)| p).collect();
    let pts: Vec<[f64; 2]> = support.iter().map(|p| [p.x, p.y]).collect();
    let hull = polygon::convex_hull(&pts);
    Ok(Refined {
        support,
        hull,
        max_edge_excess: excess_max,
        rounds,
        max_unresolved_depth,
        settled_by_depth,
    })
}
