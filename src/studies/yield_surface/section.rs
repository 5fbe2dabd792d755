//! Thresholds at any loading angle from the polygon, and statistics over angles.

use super::polygon;
use super::{AngleRow, SectionShear, Stats, YieldSurface};
use crate::lp::LpStatus;

fn worst(a: LpStatus, b: LpStatus) -> LpStatus {
    if a == LpStatus::Solved {
        b
    } else {
        a
    }
}

impl YieldSurface {
    /// The polygon's vertices `[X, Y]`, counter-clockwise.
    pub fn vertices(&self) -> Vec<[f64; 2]> {
        self.hull
            .iter()
            .map(|&i| [self.support[i].x, self.support[i].y])
            .collect()
    }

    /// The thresholds `(τ_min, τ_max)` at loading angle `theta_deg` with the shear in the
    /// loading axes as `shear` says, and the worst LP status of the edges that bound them;
    /// None when no network carries the load at this angle (the line misses `S`).
    pub fn section(&self, theta_deg: f64, shear: SectionShear) -> Option<(f64, f64, LpStatus)> {
        let v = self.vertices();
        let t = (2.0 * theta_deg).to_radians();
        let d = [t.cos(), t.sin()];
        let status_of = |edge: usize| {
            if edge == usize::MAX || self.hull.is_empty() {
                return self
                    .support
                    .iter()
                    .fold(LpStatus::Solved, |a, p| worst(a, p.status));
            }
            let n = self.hull.len();
            worst(
                self.support[self.hull[edge]].status,
                self.support[self.hull[(edge + 1) % n]].status,
            )
        };
        let offset = match shear {
            SectionShear::Zero => 0.0,
            SectionShear::Fixed(s) => s,
            SectionShear::Free => {
                let (hi, i) = polygon::support(&v, d);
                let (lo, j) = polygon::support(&v, [-d[0], -d[1]]);
                let st = worst(
                    self.support[self.hull[i]].status,
                    self.support[self.hull[j]].status,
                );
                return Some((-lo, hi, st));
            }
        };
        let base = [-d[1] * offset, d[0] * offset];
        let c = polygon::chord(&v, base, d)?;
        Some((
            c.lo,
            c.hi,
            worst(status_of(c.lo_edge), status_of(c.hi_edge)),
        ))
    }

    /// One row per angle of `angles` (degrees), with the shear convention `shear`.
    pub fn rows(&self, angles: &[f64], shear: SectionShear) -> Vec<AngleRow> {
        let asin = |t: f64| t.clamp(-1.0, 1.0).asin().to_degrees();
        angles
            .iter()
            .map(|&th| match self.section(th, shear) {
                Some((lo, hi, st)) => AngleRow {
                    theta_deg: th,
                    tau_max: Some(hi),
                    tau_min: Some(lo),
                    phi_plus_deg: Some(asin(hi)),
                    phi_minus_deg: Some(asin(-lo)),
                    status: st.to_string(),
                },
                None => AngleRow {
                    theta_deg: th,
                    tau_max: None,
                    tau_min: None,
                    phi_plus_deg: None,
                    phi_minus_deg: None,
                    status: "Infeasible".into(),
                },
            })
            .collect()
    }
}

/// The angles with those equal modulo 180 degrees (to 1e-9 degrees) kept once, in order:
/// θ and θ + 180° are the same loading.
pub fn distinct_angles(angles: &[f64]) -> Vec<f64> {
    let mut seen = std::collections::BTreeSet::new();
    angles
        .iter()
        .copied()
        .filter(|a| seen.insert((a.rem_euclid(180.0) * 1e9).round() as i64 % 180_000_000_000))
        .collect()
}

/// φ+ and φ− statistics over the rows (feasible angles only, angles equal modulo 180°
/// counted once), degrees.
pub fn phi_stats(rows: &[AngleRow]) -> (Option<Stats>, Option<Stats>) {
    let keep = distinct_angles(&rows.iter().map(|r| r.theta_deg).collect::<Vec<_>>());
    let mut k = keep.iter().peekable();
    let distinct: Vec<&AngleRow> = rows
        .iter()
        .filter(|r| {
            if k.peek()
                .is_some_and(|&&a| a.to_bits() == r.theta_deg.to_bits())
            {
                k.next();
                true
            } else {
                false
            }
        })
        .collect();
    (
        Stats::of(distinct.iter().filter_map(|r| r.phi_plus_deg)),
        Stats::of(distinct.iter().filter_map(|r| r.phi_minus_deg)),
    )
}

/// The lattice's closed form (docs/threshold.md) as a yield surface: τ_c(θ) of a perfect
/// triangular lattice whose bonds lie at `lattice_deg + 0, 60, 120` degrees, with zero shear
/// in the loading axes: `(τ_min, τ_max)` = [`crate::studies::threshold::triangular_lattice_thresholds`]
/// at `θ − lattice_deg`.
pub fn lattice_closed_form(theta_deg: f64, lattice_deg: f64) -> (f64, f64) {
    crate::studies::threshold::triangular_lattice_thresholds(theta_deg - lattice_deg)
}
