//! The bisection cross-check of the thresholds: feasibility at fixed τ by the max-min-force
//! LP, with the independent rows selected once for all τ.

use super::{stress_target, with_target, Bisection, ThresholdSettings};
use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::geometry::Packing;
use crate::lp::interior::{max_min_force, max_min_force_with, InteriorSettings};

/// Whether a strictly repulsive network exists at anisotropy `tau`, with its margin
/// `t / force_unit` (None when the margin LP is infeasible). Errors: invalid settings
/// ([`ThresholdSettings::validate`]), no 2D stress target, solver failures.
pub fn feasible_at(
    p: &Packing,
    tau: f64,
    angle_deg: Option<f64>,
    settings: &ThresholdSettings,
) -> Result<(bool, Option<f64>)> {
    settings.validate()?;
    let (_, _, file_angle) = stress_target(p)?;
    let angle = angle_deg.unwrap_or(file_angle);
    let q = with_target(p, Some(tau), angle);
    let net = ForceNetwork::from_packing(&q)?;
    let is = InteriorSettings {
        margin_rtol: settings.margin_rtol,
        rank_rtol: settings.rank_rtol,
        ..Default::default()
    };
    match max_min_force(&net, &is) {
        Ok(ip) => {
            let m = ip.margin / net.force_unit;
            Ok((m > settings.margin_rtol, Some(m)))
        }
        Err(FneError::Infeasible(_)) => Ok((false, None)),
        Err(e) => Err(e),
    }
}

/// The fixed-anisotropy networks of one packing and angle, with the dense independent-row
/// selection computed once: the constraint matrix does not depend on τ (only the anisotropy
/// row's right-hand side `τ p` does), so one selection serves every τ of a bisection.
struct FixedTau<'a> {
    packing: &'a Packing,
    angle: f64,
    settings: &'a ThresholdSettings,
    /// Selected rows of `ForceNetwork::rows()` (indices) and their coefficients.
    sel: Vec<usize>,
    eq: Vec<Vec<(usize, f64)>>,
    rows: crate::constraints::SparseRows,
}

impl<'a> FixedTau<'a> {
    fn new(
        packing: &'a Packing,
        angle_deg: Option<f64>,
        settings: &'a ThresholdSettings,
    ) -> Result<Self> {
        let (_, _, file_angle) = stress_target(packing)?;
        let angle = angle_deg.unwrap_or(file_angle);
        let net = ForceNetwork::from_packing(&with_target(packing, Some(0.0), angle))?;
        let rows = net.rows();
        let sel = crate::nullspace::independent_rows(&rows, settings.rank_rtol)?;
        let eq = crate::constraints::selected_rows(&rows, &sel);
        Ok(FixedTau {
            packing,
            angle,
            settings,
            sel,
            eq,
            rows,
        })
    }

    /// [`feasible_at`] with the cached row selection.
    fn feasible(&self, tau: f64) -> Result<(bool, Option<f64>)> {
        let net = ForceNetwork::from_packing(&with_target(self.packing, Some(tau), self.angle))?;
        if net.rows() != self.rows {
            return Err(FneError::Numerical {
                stage: "bisection".into(),
                detail: format!("the constraint matrix at tau = {tau} differs from tau = 0's"),
            });
        }
        let rhs = net.rhs();
        let eq_rhs: Vec<f64> = self.sel.iter().map(|&r| rhs[r]).collect();
        match max_min_force_with(&net, self.eq.clone(), eq_rhs) {
            Ok(ip) => {
                let m = ip.margin / net.force_unit;
                Ok((m > self.settings.margin_rtol, Some(m)))
            }
            Err(FneError::Infeasible(_)) => Ok((false, None)),
            Err(e) => Err(e),
        }
    }
}

/// Cross-check of [`threshold`](super::threshold()) by bisection on τ with the max-min-force
/// LP: the upper threshold in [0, 1), the lower in (−1, 0], each to `settings.bisect_tol`.
///
/// Errors: invalid settings ([`ThresholdSettings::validate`]), no strictly repulsive network
/// at τ = 0 (then bisection from 0 is meaningless: [`FneError::Infeasible`]), solver
/// failures.
pub fn bisect(
    p: &Packing,
    angle_deg: Option<f64>,
    settings: &ThresholdSettings,
) -> Result<Bisection> {
    settings.validate()?;
    let fixed = FixedTau::new(p, angle_deg, settings)?;
    let mut lps = 0;
    let mut test = |tau: f64| -> Result<(bool, Option<f64>)> {
        lps += 1;
        fixed.feasible(tau)
    };
    let (ok0, m0) = test(0.0)?;
    if !ok0 {
        return Err(FneError::Infeasible(
            "no strictly repulsive force network at zero anisotropy (margin t = 0): bisection from tau = 0 needs an interior point".into(),
        ));
    }
    // Upper threshold: invariant lo feasible, hi infeasible (τ = 1 is taken as infeasible:
    // σ22 = 0 with every force > 0 needs every contact along the 1 axis).
    let mut run = |mut good: f64, mut bad: f64| -> Result<[f64; 2]> {
        while (bad - good).abs() > settings.bisect_tol {
            let mid = 0.5 * (good + bad);
            if test(mid)?.0 {
                good = mid;
            } else {
                bad = mid;
            }
        }
        Ok([good, bad])
    };
    let up = run(0.0, 1.0)?;
    let down = run(0.0, -1.0)?;
    Ok(Bisection {
        tau_max_bracket: up,
        tau_min_bracket: [down[1], down[0]],
        tau_max: 0.5 * (up[0] + up[1]),
        tau_min: 0.5 * (down[0] + down[1]),
        lps,
        margin_at_zero: m0.unwrap_or(0.0),
    })
}
