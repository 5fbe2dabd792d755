//! Polishing a support LP's point onto its optimal face exactly.
//!
//! An interior-point optimum lies in the relative interior of the optimal face `F`, so the
//! forces that vanish on `F` are the small ones (the widest gap, at least a factor 100, in
//! log scale among the forces below 1e-2 force_unit; else 1e-7 force_unit). The affine hull
//! of `F` is `{A f = b, f_Z = 0}` and the objective is constant on it, so the least-norm
//! correction onto that set (a sparse Cholesky factor of `A_S A_Sᵀ`, the projector of
//! [`crate::nullspace::projector`] with `Z` pinned) moves the point onto `F` exactly up to
//! round-off. The result is used when it stays repulsive (no force below −1e-12
//! force_unit), satisfies `A f = b` to 1e-12 force_unit and moved the objective by less
//! than 1e-6; otherwise the LP point is kept.

use crate::constraints::ForceNetwork;
use crate::nullspace::projector::{ProjectionWork, Projector, ProjectorSettings};

fn zero_threshold(f: &[f64], unit: f64) -> f64 {
    let mut small: Vec<f64> = f
        .iter()
        .map(|&x| x.max(1e-300 * unit) / unit)
        .filter(|&x| x <= 1e-2)
        .collect();
    small.sort_by(f64::total_cmp);
    if let Some(above) = f
        .iter()
        .map(|&x| x / unit)
        .filter(|&x| x > 1e-2)
        .min_by(f64::total_cmp)
    {
        small.push(above);
    }
    let mut best = (1.0, 1e-7);
    for w in small.windows(2) {
        let ratio = w[1] / w[0];
        if ratio > best.0 && ratio >= 100.0 {
            best = (ratio, (w[0] * w[1]).sqrt());
        }
    }
    best.1 * unit
}

/// The polished forces, or None when the polish fails its checks. `objective` evaluates the
/// LP's objective on a force vector.
pub(super) fn polish(
    net: &ForceNetwork,
    f: &[f64],
    objective: impl Fn(&[f64]) -> f64,
) -> Option<Vec<f64>> {
    let unit = net.force_unit;
    let z = zero_threshold(f, unit);
    let mut pinned = net.clone();
    pinned.pins = (0..f.len()).filter(|&i| f[i] <= z).collect();
    let proj = Projector::new(&pinned, &ProjectorSettings::default()).ok()?;
    let mut g = f.to_vec();
    let mut work = ProjectionWork::default();
    proj.correct(&mut g, &mut work).ok()?;
    let min = g.iter().cloned().fold(f64::INFINITY, f64::min);
    let rows = net.rows();
    let res = rows
        .mul_vec(&g)
        .iter()
        .zip(net.rhs())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let moved = (objective(&g) - objective(f)).abs();
    (min >= -1e-12 * unit && res <= 1e-12 * unit && moved <= 1e-6).then(|| {
        g.iter_mut().for_each(|x| *x = x.max(0.0));
        g
    })
}
