//! Interior feasible point of the repulsive force polytope, by the LP
//! `max t  s.t.  A f = b,  f_i >= t,  g.f + t |g| <= h` (clarabel).
//!
//! - `t > 0`: a strictly interior start for the sampler.
//! - `t = 0` up to tolerance: some forces vanish in every solution (implicit equalities);
//!   [`implicit_zeros`] finds them so the face they leave can be sampled.
//! - infeasible: no repulsive force network exists ([`FneError::Infeasible`]).
//! - a polytope that is not bounded (no force scale) is reported as [`FneError::Unbounded`].

use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::lp::{LinearProgram, LpOutcome, LpResult, LpSolution};
use crate::nullspace::{independent_rows, DEFAULT_RANK_RTOL};

/// Default [`InteriorSettings::margin_rtol`].
pub const DEFAULT_MARGIN_RTOL: f64 = 1e-9;
/// Default [`InteriorSettings::positive_rtol`].
pub const DEFAULT_POSITIVE_RTOL: f64 = 1e-7;

/// Settings of the interior-point search. Tolerances are relative to the network's
/// `force_unit` (margins, forces) or to the largest pivot (ranks).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct InteriorSettings {
    /// Margins `t <= margin_rtol * force_unit` count as zero (degenerate polytope); in
    /// [0, 1). Default [`DEFAULT_MARGIN_RTOL`].
    pub margin_rtol: f64,
    /// A force counts as able to be positive when it reaches `positive_rtol * force_unit`
    /// in the implicit-equality LPs; in (0, 1). Default [`DEFAULT_POSITIVE_RTOL`].
    pub positive_rtol: f64,
    /// Relative rank tolerance for choosing independent equality rows; in [0, 1). Default
    /// [`DEFAULT_RANK_RTOL`].
    pub rank_rtol: f64,
}

impl Default for InteriorSettings {
    fn default() -> Self {
        InteriorSettings {
            margin_rtol: DEFAULT_MARGIN_RTOL,
            positive_rtol: DEFAULT_POSITIVE_RTOL,
            rank_rtol: DEFAULT_RANK_RTOL,
        }
    }
}

impl InteriorSettings {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        let unit_interval = |name: &str, v: f64, zero_ok: bool| {
            if v.is_finite() && v < 1.0 && (v > 0.0 || (zero_ok && v == 0.0)) {
                Ok(())
            } else {
                let range = if zero_ok { "[0, 1)" } else { "(0, 1)" };
                Err(FneError::setting(
                    name,
                    format!("{v:e} is not in {range} (relative to the force unit or pivot)"),
                ))
            }
        };
        unit_interval("interior.margin_rtol", self.margin_rtol, true)?;
        unit_interval("interior.positive_rtol", self.positive_rtol, false)?;
        unit_interval("interior.rank_rtol", self.rank_rtol, true)
    }
}

/// The max-min-force point.
#[derive(Debug, Clone)]
pub struct InteriorPoint {
    /// The forces at the LP optimum, in force units (all of them; pinned ones 0).
    pub forces: Vec<f64>,
    /// The margin t = min_i f_i (and distance to extra rows) at the optimum, in force units.
    pub margin: f64,
    /// The LP record (status text, residuals) as summaries report it.
    pub lp: LpSolution,
}

/// Equality rows as (column, value) lists with their right-hand sides, the form LPs take.
pub type LpRows = (Vec<Vec<(usize, f64)>>, Vec<f64>);

/// The equality rows handed to LPs: a maximal independent subset (dependent rows, e.g. the d
/// redundant balance rows of a periodic packing, would make the KKT system singular).
pub fn lp_equalities(net: &ForceNetwork, rank_rtol: f64) -> Result<LpRows> {
    let rows = net.rows();
    let rhs = net.rhs();
    let sel = independent_rows(&rows, rank_rtol)?;
    Ok((
        crate::constraints::selected_rows(&rows, &sel),
        sel.iter().map(|&r| rhs[r]).collect(),
    ))
}

/// Whether some equality row is strictly positive on every non-pinned force with a positive
/// right-hand side: then `f >= 0` bounds every force and the polytope is bounded.
fn has_positive_row(net: &ForceNetwork) -> bool {
    let n = net.n_forces();
    let mut pinned = vec![false; n];
    for &p in &net.pins {
        pinned[p] = true;
    }
    (0..net.scale.n_rows()).any(|r| {
        let (c, v) = net.scale.row(r);
        let mut covered = pinned.clone();
        let mut ok = net.scale_rhs[r] > 0.0;
        for (&j, &x) in c.iter().zip(v) {
            ok &= x > 0.0;
            covered[j] = true;
        }
        ok && covered.iter().all(|&b| b)
    })
}

/// Check that the repulsive polytope is bounded: no non-zero `f >= 0` with `A f = 0` and
/// `g.f <= 0`. One LP unless a positive row makes it evident.
pub fn check_bounded(net: &ForceNetwork, settings: &InteriorSettings) -> Result<()> {
    settings.validate()?;
    if has_positive_row(net) {
        return Ok(());
    }
    let (eq, _) = lp_equalities(net, settings.rank_rtol)?;
    check_bounded_with(net, eq)
}

/// [`check_bounded`] with independent equality rows chosen by the caller (equivalent to
/// `A f = b`, as for [`max_min_force_with`]).
pub fn check_bounded_with(net: &ForceNetwork, eq: Vec<Vec<(usize, f64)>>) -> Result<()> {
    if has_positive_row(net) {
        return Ok(());
    }
    let n = net.n_forces();
    let mut lp = LinearProgram::new(n);
    for row in eq {
        lp.add_eq(row, 0.0);
    }
    for i in 0..n {
        lp.add_le(vec![(i, -1.0)], 0.0);
        lp.objective[i] = -1.0;
    }
    for g in &net.inequalities {
        lp.add_le(g.coeffs.clone(), 0.0);
    }
    lp.add_le((0..n).map(|i| (i, 1.0)).collect(), 1.0);
    let sol = lp.solve()?;
    sol.require_optimal("boundedness check")?;
    if -sol.objective > 1e-7 {
        let x = &sol.x;
        let mut idx: Vec<usize> = (0..n).filter(|&i| x[i] > 1e-6).collect();
        idx.truncate(12);
        return Err(FneError::Unbounded(format!(
            "a repulsive force network with zero load exists (forces {idx:?} can grow without limit); the scale or stress rows do not fix the force scale — add a wall load, total force or pressure target"
        )));
    }
    Ok(())
}

/// Solve the max-min-force LP.
pub fn max_min_force(net: &ForceNetwork, settings: &InteriorSettings) -> Result<InteriorPoint> {
    settings.validate()?;
    let (eq, eq_rhs) = lp_equalities(net, settings.rank_rtol)?;
    max_min_force_with(net, eq, eq_rhs)
}

/// The max-min-force LP with equality rows chosen by the caller (they must be linearly
/// independent and equivalent to `A f = b`), e.g. the sparse selection of a periodic packing
/// that drops one particle's d balance rows without a dense rank decision.
pub fn max_min_force_with(
    net: &ForceNetwork,
    eq: Vec<Vec<(usize, f64)>>,
    eq_rhs: Vec<f64>,
) -> Result<InteriorPoint> {
    let n = net.n_forces();
    let unit = net.force_unit;
    let t = n; // index of the margin variable
    let mut lp = LinearProgram::new(n + 1);
    for (row, r) in eq.into_iter().zip(eq_rhs) {
        lp.add_eq(row, r);
    }
    let mut pinned = vec![false; n];
    for &p in &net.pins {
        pinned[p] = true;
    }
    for (i, &p) in pinned.iter().enumerate() {
        if p {
            lp.add_le(vec![(i, -1.0)], 0.0);
        } else {
            lp.add_le(vec![(i, -1.0), (t, 1.0)], 0.0);
        }
    }
    for g in &net.inequalities {
        let mut row = g.coeffs.clone();
        row.push((t, g.norm()));
        lp.add_le(row, g.upper);
    }
    let cap = 1e3 * unit;
    lp.add_le(vec![(t, 1.0)], cap);
    lp.objective[t] = -1.0;
    let sol = solve_in_units(lp, unit)?;
    match sol.status.outcome() {
        LpOutcome::Optimal => {}
        LpOutcome::Infeasible => {
            return Err(FneError::Infeasible(
                "the LP max t s.t. A f = b, f >= t is primal infeasible: the target cannot be carried by repulsive forces on this packing".into(),
            ))
        }
        LpOutcome::Unbounded => return Err(FneError::Unbounded("the max-min-force LP is unbounded".into())),
        LpOutcome::Failed => {
            return Err(FneError::Solver {
                problem: "max-min-force interior point".into(),
                status: sol.status.to_string(),
            })
        }
    }
    let margin = sol.x[t];
    if margin >= 0.999 * cap {
        return Err(FneError::Unbounded(
            "the smallest force can be made arbitrarily large: the force scale is not fixed".into(),
        ));
    }
    if margin < -1e-6 * unit {
        return Err(FneError::Infeasible(format!(
            "the best smallest force is {margin:.3e} < 0: some force must be attractive"
        )));
    }
    Ok(InteriorPoint {
        forces: sol.x[..n].to_vec(),
        margin,
        lp: sol.into(),
    })
}

/// Forces that vanish in every repulsive solution (implicit equalities), found by LPs over the
/// cone of the polytope, `max Σ_u s_u  s.t.  A f = τ b,  g.f <= τ h,  f >= 0,
/// f_u >= s_u,  0 <= s_u <= force_unit,  1 <= τ <= HOMOGENEOUS_CAP`, over the forces u not yet
/// shown to be able to be positive. Scaling (τ) lets every force that can be positive reach
/// `force_unit` at once (the sum of the scaled solutions that make each one positive), so
/// one LP usually settles all of them (one force per LP could trade off against another
/// without it). A force counts as able to be positive when `s_u / τ`, its value in the
/// polytope point `f / τ`, exceeds `positive_rtol * force_unit` (the LP's round-off grows
/// with τ, so an absolute test in the cone would call some zeros positive). Repeated until
/// an LP shows no further force can be positive: then the
/// optimum 0 proves every remaining force is zero in every solution (of `τ P` for some
/// `τ >= 1`, hence of P). `τ >= 1` keeps an empty polytope infeasible.
pub fn implicit_zeros(net: &ForceNetwork, settings: &InteriorSettings) -> Result<Vec<usize>> {
    settings.validate()?;
    let (eq, eq_rhs) = lp_equalities(net, settings.rank_rtol)?;
    implicit_zeros_with(net, eq, eq_rhs, settings)
}

/// Largest scale τ of the implicit-equality LPs: forces whose largest value is below
/// `force_unit / HOMOGENEOUS_CAP` need a further LP.
pub const HOMOGENEOUS_CAP: f64 = 1e3;

/// [`implicit_zeros`] with independent equality rows chosen by the caller (as for
/// [`max_min_force_with`]).
pub fn implicit_zeros_with(
    net: &ForceNetwork,
    eq: Vec<Vec<(usize, f64)>>,
    eq_rhs: Vec<f64>,
    settings: &InteriorSettings,
) -> Result<Vec<usize>> {
    settings.validate()?;
    let n = net.n_forces();
    let unit = net.force_unit;
    // τ is dimensionless: its column carries b / unit and its bounds unit and cap * unit,
    // so that in the LP's force units (solve_in_units) 1 <= τ <= cap.
    let u = if unit.is_finite() && unit > 0.0 {
        unit
    } else {
        1.0
    };
    let mut pinned = vec![false; n];
    for &p in &net.pins {
        pinned[p] = true;
    }
    let mut unknown: Vec<usize> = (0..n).filter(|&i| !pinned[i]).collect();
    loop {
        if unknown.is_empty() {
            return Ok(Vec::new());
        }
        let k = unknown.len();
        let tau = n + k;
        let mut lp = LinearProgram::new(n + k + 1);
        for (row, r) in eq.iter().zip(&eq_rhs) {
            let mut row = row.clone();
            if *r != 0.0 {
                row.push((tau, -r / u));
            }
            lp.add_eq(row, 0.0);
        }
        for i in 0..n {
            lp.add_le(vec![(i, -1.0)], 0.0);
        }
        for g in &net.inequalities {
            let mut row = g.coeffs.clone();
            if g.upper != 0.0 {
                row.push((tau, -g.upper / u));
            }
            lp.add_le(row, 0.0);
        }
        lp.add_le(vec![(tau, -1.0)], -u);
        lp.add_le(vec![(tau, 1.0)], HOMOGENEOUS_CAP * u);
        for (s, &f) in unknown.iter().enumerate() {
            lp.add_le(vec![(f, -1.0), (n + s, 1.0)], 0.0);
            lp.add_le(vec![(n + s, 1.0)], unit);
            lp.add_le(vec![(n + s, -1.0)], 0.0);
            lp.objective[n + s] = -1.0;
        }
        let sol = solve_in_units(lp, unit)?;
        match sol.status.outcome() {
            LpOutcome::Optimal => {}
            LpOutcome::Infeasible => {
                return Err(FneError::Infeasible(
                    "no repulsive force network exists".into(),
                ))
            }
            _ => {
                return Err(FneError::Solver {
                    problem: "implicit-equality search".into(),
                    status: sol.status.to_string(),
                })
            }
        }
        // (f, s) / τ is a solution of the polytope itself: a force counts as able to be
        // positive when it reaches positive_rtol * force_unit there (as at τ = 1).
        let scale = (sol.x[tau] / u).max(1.0);
        let before = unknown.len();
        unknown = unknown
            .iter()
            .enumerate()
            .filter(|(s, _)| sol.x[n + s] <= settings.positive_rtol * unit * scale)
            .map(|(_, &u)| u)
            .collect();
        if unknown.len() == before {
            return Ok(unknown);
        }
    }
}

/// The largest value of `coeffs . f` over the repulsive polytope (and the maximiser), e.g.
/// the largest possible value of one force.
pub fn maximise(
    net: &ForceNetwork,
    coeffs: &[(usize, f64)],
    settings: &InteriorSettings,
) -> Result<LpResult> {
    settings.validate()?;
    let n = net.n_forces();
    let (eq, eq_rhs) = lp_equalities(net, settings.rank_rtol)?;
    let mut lp = LinearProgram::new(n);
    for (row, r) in eq.into_iter().zip(eq_rhs) {
        lp.add_eq(row, r);
    }
    for i in 0..n {
        lp.add_le(vec![(i, -1.0)], 0.0);
    }
    for g in &net.inequalities {
        lp.add_le(g.coeffs.clone(), g.upper);
    }
    for &(i, c) in coeffs {
        lp.objective[i] -= c;
    }
    let sol = solve_in_units(lp, net.force_unit)?;
    sol.require_optimal("maximise a linear function of the forces")?;
    Ok(sol)
}

/// Dimension of the face of the repulsive polytope on which the linear function
/// `coeffs . f` attains its maximum `value` (from [`maximise`]). The face is the polytope with
/// the extra row `coeffs . f = value (1 - relax)`; forces that are zero on it (up to
/// `1e-5 force_unit`, far above the relaxation `relax = 1e-9`) are pinned, and the dimension
/// is `n - rank`. Near its maximum the density of `coeffs . f` vanishes as
/// `(value - x)^(D - 1 - k)`, with D the polytope's and k the face's dimension.
pub fn face_dimension(
    net: &ForceNetwork,
    coeffs: &[(usize, f64)],
    value: f64,
    settings: &InteriorSettings,
) -> Result<usize> {
    settings.validate()?;
    let relax = 1e-9;
    let mut face = net.clone();
    face.scale.push_row(coeffs.to_vec());
    face.scale_names.push("face".into());
    face.scale_rhs.push(value * (1.0 - relax));
    let s = InteriorSettings {
        positive_rtol: 1e-5,
        ..*settings
    };
    let zeros = implicit_zeros(&face, &s)?;
    face.pins.extend(zeros);
    face.pins.sort_unstable();
    face.pins.dedup();
    let rank = crate::nullspace::dense_rank(&face.rows(), settings.rank_rtol)?;
    Ok(face.n_forces() - rank)
}

/// Solve an LP whose variables are all forces (or force-like margins) in units of `unit`:
/// the right-hand sides are divided by `unit` before the solve and the solution and
/// objective multiplied back. Clarabel's tolerances are absolute, so without this the same
/// scene with its target scaled by 1e12 fails (`InsufficientProgress`) and one scaled by
/// 1e-12 gets a different interior point; in units of the force scale every scaled copy of a
/// scene is the same LP up to the rounding of the right-hand sides (scale covariance).
fn solve_in_units(mut lp: LinearProgram, unit: f64) -> Result<LpResult> {
    if !(unit.is_finite() && unit > 0.0) {
        return lp.solve();
    }
    for r in lp.eq_rhs.iter_mut().chain(lp.le_rhs.iter_mut()) {
        *r /= unit;
    }
    let mut sol = lp.solve()?;
    for x in sol.x.iter_mut() {
        *x *= unit;
    }
    sol.objective *= unit;
    sol.objective_dual *= unit;
    Ok(sol)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_interior_settings_are_refused_with_the_field_named() {
        let d = InteriorSettings::default();
        assert!(d.validate().is_ok());
        for (s, field) in [
            (
                InteriorSettings {
                    margin_rtol: -1e-9,
                    ..d
                },
                "interior.margin_rtol",
            ),
            (
                InteriorSettings {
                    positive_rtol: 0.0,
                    ..d
                },
                "interior.positive_rtol",
            ),
            (
                InteriorSettings {
                    rank_rtol: f64::NAN,
                    ..d
                },
                "interior.rank_rtol",
            ),
        ] {
            match s.validate() {
                Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
