//! Clipping segments to an axis-parallel box (Liang–Barsky), for the lines of a chart (box
//! in transformed axis coordinates) and for the contacts of a periodic force network (box
//! [0, l0] × [0, l1]).

use crate::plot::axis::{fwd, inv, Axis};

/// A point (x, y).
type Point = [f64; 2];

/// Liang–Barsky: the parameter interval [t0, t1] ⊆ [0, 1] of the part of the segment
/// p + t (q - p) that lies in the box `lo` ≤ (x, y) ≤ `hi`; `None` if the segment misses it.
/// The interval may be a single parameter (t0 = t1) when the segment only touches the box.
fn inside_interval(p: Point, q: Point, lo: Point, hi: Point) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let d = q[k] - p[k];
        // Each (pk, qk) is one side of the box: inside where pk t <= qk.
        for (pk, qk) in [(-d, p[k] - lo[k]), (d, hi[k] - p[k])] {
            if pk == 0.0 {
                if qk < 0.0 {
                    return None;
                }
            } else {
                let r = qk / pk;
                if pk < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// The point at parameter `t` of the segment p -> q.
fn point_at(p: Point, q: Point, t: f64) -> Point {
    [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
}

/// The part of the segment p -> q inside the box `lo` ≤ (x, y) ≤ `hi`, in the direction
/// p -> q; a segment that only touches the box gives a single point (twice).
pub(crate) fn clip_segment(p: Point, q: Point, lo: Point, hi: Point) -> Option<(Point, Point)> {
    let (t0, t1) = inside_interval(p, q, lo, hi)?;
    Some((point_at(p, q, t0), point_at(p, q, t1)))
}

/// The part of the segment a -> b inside the box [0, l0] × [0, l1] that has a positive
/// length in the parameter (a segment that only touches the box gives `None`).
pub(crate) fn clip_to_box(a: Point, b: Point, l: Point) -> Option<(Point, Point)> {
    let (t0, t1) = inside_interval(a, b, [0.0, 0.0], l)?;
    (t0 < t1).then(|| (point_at(a, b, t0), point_at(a, b, t1)))
}

/// Clips polylines (data coordinates) to the box of the axes `xa` × `ya`; returns the pieces
/// inside, in data coordinates. A piece needs two points: lone points are dropped.
pub(crate) fn clip_polylines(
    lines: &[Vec<(f64, f64)>],
    xa: &Axis,
    ya: &Axis,
) -> Vec<Vec<(f64, f64)>> {
    let (lo, hi) = ([xa.t_lo(), ya.t_lo()], [xa.t_hi(), ya.t_hi()]);
    let to_t = |p: (f64, f64)| [fwd(xa.scale, p.0), fwd(ya.scale, p.1)];
    let to_d = |p: Point| (inv(xa.scale, p[0]), inv(ya.scale, p[1]));
    let mut out = Vec::new();
    let mut flush = |cur: &mut Vec<Point>| {
        if cur.len() >= 2 {
            out.push(cur.iter().map(|&p| to_d(p)).collect::<Vec<_>>());
        }
        cur.clear();
    };
    for line in lines {
        // Pieces are built in transformed coordinates; an unclipped start point is exactly
        // the previous end point, so continuity can be tested with ==.
        let mut cur: Vec<Point> = Vec::new();
        for w in line.windows(2) {
            let (p, q) = (to_t(w[0]), to_t(w[1]));
            match clip_segment(p, q, lo, hi) {
                Some((c0, c1)) => {
                    if cur.last() != Some(&c0) {
                        flush(&mut cur);
                        cur.push(c0);
                    }
                    cur.push(c1);
                    if c1 != q {
                        flush(&mut cur);
                    }
                }
                None => flush(&mut cur),
            }
        }
        // A single drawable point of a line is not drawn (a line needs two points).
        flush(&mut cur);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_to_the_box() {
        let l = [2.0, 1.0];
        let (a, b) = clip_to_box([1.0, 0.5], [3.0, 0.5], l).unwrap();
        assert_eq!((a, b), ([1.0, 0.5], [2.0, 0.5]));
        let (a, b) = clip_to_box([-1.0, -1.0], [3.0, 3.0], l).unwrap();
        assert!((a[0] - 0.0).abs() < 1e-12 && (a[1] - 0.0).abs() < 1e-12);
        assert!((b[0] - 1.0).abs() < 1e-12 && (b[1] - 1.0).abs() < 1e-12);
        assert!(clip_to_box([3.0, 0.5], [4.0, 0.5], l).is_none());
    }

    #[test]
    fn touching_the_box_is_a_point_for_lines_and_nothing_for_contacts() {
        // The segment touches the corner (2, 1) of the box only.
        let (p, q) = ([1.0, 2.0], [3.0, 0.0]);
        let (a, b) = clip_segment(p, q, [0.0, 0.0], [2.0, 1.0]).unwrap();
        assert_eq!((a, b), ([2.0, 1.0], [2.0, 1.0]));
        assert!(clip_to_box(p, q, [2.0, 1.0]).is_none());
        // A segment parallel to a side and outside it.
        assert!(clip_segment([0.0, 2.0], [1.0, 2.0], [0.0, 0.0], [2.0, 1.0]).is_none());
    }
}
