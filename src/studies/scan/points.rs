//! The fixed-anisotropy ensembles of a scan: moments of every force class and the
//! force-weighted fabric at each tau.

use super::{Anisotropy, ScanSettings};
use crate::error::FneError;
use crate::geometry::{Packing, TargetSpec};
use crate::run;
use serde::Serialize;

/// Moments at one fixed anisotropy.
#[derive(Debug, Clone, Serialize)]
pub struct ScanPoint {
    /// The fixed anisotropy (dimensionless).
    pub tau: f64,
    /// Dimension of the sampled polytope at this tau (0 when sampling failed).
    pub dimension: usize,
    /// Forces pinned to zero by implicit equalities at this tau.
    pub implicit_zeros: usize,
    /// Mean and variance of every force class (empty when sampling failed).
    pub classes: Vec<ClassMoments>,
    /// Force-weighted fabric (1/N_c) sum_c <f_c> u_c u_c^T: [xx, yy, xy], in force units.
    pub fabric: [f64; 3],
    /// \<f cos^2 phi> / \<f> over all contacts, phi the angle to the (rotated) x axis.
    pub f_cos2_over_f: f64,
    /// Why this tau has no ensemble (the error message), or None.
    pub error: Option<String>,
}

/// Mean and variance of one class at one tau.
#[derive(Debug, Clone, Serialize)]
pub struct ClassMoments {
    /// The force class (e.g. "all").
    pub name: String,
    /// Mean force of the class, in force units.
    pub mean: f64,
    /// Batch-means standard error of `mean`, in force units.
    pub mean_se: f64,
    /// Variance of the class's forces, in force units squared.
    pub variance: f64,
    /// Bulk ESS of the class's second moment (per-sample class averages).
    pub ess_second_moment: f64,
}

/// The anisotropies of the fixed-tau ensembles: `steps` values from `from` to `to`
/// inclusive, or `from` alone for `steps <= 1`.
fn taus(s: &ScanSettings) -> Vec<f64> {
    if s.steps <= 1 {
        vec![s.from]
    } else {
        (0..s.steps)
            .map(|j| s.from + (s.to - s.from) * j as f64 / (s.steps - 1) as f64)
            .collect()
    }
}

/// A point without an ensemble, carrying `error`.
fn failed_point(tau: f64, error: &FneError) -> ScanPoint {
    ScanPoint {
        tau,
        dimension: 0,
        implicit_zeros: 0,
        classes: Vec::new(),
        fabric: [f64::NAN; 3],
        f_cos2_over_f: f64::NAN,
        error: Some(error.to_string()),
    }
}

/// Sample the fixed-anisotropy ensembles of a scan, one [`ScanPoint`] per tau.
///
/// A tau whose ensemble fails (no repulsive network, a solver failure, ...) gets a point
/// carrying the error. So do all points when the settings are invalid
/// ([`ScanSettings::validate`]) or `packing` is not the one `an` was built from (another
/// number of contacts).
pub fn fixed_tau_points(an: &Anisotropy, packing: &Packing, s: &ScanSettings) -> Vec<ScanPoint> {
    let taus = taus(s);
    let invalid = s.validate().err().or_else(|| {
        (packing.contacts.len() != an.free.n_forces()).then(|| {
            FneError::setting(
                "packing",
                format!(
                    "{} contacts, but the anisotropy has {} forces",
                    packing.contacts.len(),
                    an.free.n_forces()
                ),
            )
        })
    });
    if let Some(e) = invalid {
        return taus.iter().map(|&tau| failed_point(tau, &e)).collect();
    }
    let angle = match &packing.target {
        TargetSpec::Stress { angle_deg, .. } => angle_deg.unwrap_or(0.0).to_radians(),
        _ => 0.0,
    };
    taus.iter()
        .map(|&tau| match run::sample(an.at(tau), &s.sample) {
            Ok((setup, run, res)) => {
                let n = setup.network.n_forces();
                let mut mean_f = vec![0.0; n];
                let total: f64 = run.observations.iter().map(|o| o.samples as f64).sum();
                for o in &run.observations {
                    for (m, t) in mean_f.iter_mut().zip(o.force_totals(n)) {
                        *m += t / total;
                    }
                }
                let (fab, fsum) = fabric(packing, &mean_f, angle);
                ScanPoint {
                    tau,
                    dimension: setup.nullspace.dimension,
                    implicit_zeros: setup.implicit_zeros.len(),
                    classes: res
                        .classes
                        .iter()
                        .map(|c| ClassMoments {
                            name: c.name.clone(),
                            mean: c.mean,
                            mean_se: c.mean_se,
                            variance: c.variance,
                            ess_second_moment: c.second_moment_diag.ess_bulk,
                        })
                        .collect(),
                    fabric: fab,
                    f_cos2_over_f: fab[0] / fsum,
                    error: None,
                }
            }
            Err(e) => failed_point(tau, &e),
        })
        .collect()
}

/// The force-weighted fabric [xx, yy, xy] in the axes rotated by `angle` (radians) and the
/// mean force, both over all `n` contacts, from the mean force of each contact.
fn fabric(packing: &Packing, mean_f: &[f64], angle: f64) -> ([f64; 3], f64) {
    let n = mean_f.len();
    let (c, sn) = (angle.cos(), angle.sin());
    let mut fab = [0.0; 3];
    let mut fsum = 0.0;
    for (ct, &m) in packing.contacts.iter().zip(mean_f) {
        let u = &ct.direction;
        let (x, y) = (c * u[0] + sn * u[1], -sn * u[0] + c * u[1]);
        fab[0] += m * x * x / n as f64;
        fab[1] += m * y * y / n as f64;
        fab[2] += m * x * y / n as f64;
        fsum += m / n as f64;
    }
    (fab, fsum)
}
