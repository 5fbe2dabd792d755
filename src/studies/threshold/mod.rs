//! The exact biaxial failure threshold of a fixed 2D packing (Sec. 6.6.1).
//!
//! Under biaxial load at fixed pressure `p = (σ11 + σ22)/2` the set of repulsive force
//! networks shrinks as the anisotropy `τ = (σ11 − σ22)/(σ11 + σ22)` (axes rotated by `angle`
//! from the packing's x axis) grows, and vanishes at a threshold. Dropping the anisotropy row
//! from the constraints makes `τ` a linear function of the forces on a larger polytope,
//!
//! ```text
//! τ(f) = [Σ_c f_c r_c (u'x² − u'y²) / (2V)] / p,
//! ```
//!
//! so the two thresholds are linear programs over `A f = 0` (balance), the pressure row
//! (and the shear row if the packing fixes the shear), `f ≥ 0` and any extra inequality rows:
//! `τ_max = max τ(f)` and `τ_min = min τ(f)`. The packing is feasible (has a repulsive force
//! network) exactly for `τ ∈ [τ_min, τ_max]`.
//!
//! [`bisect`] cross-checks the LPs with an independent decision procedure: at fixed `τ` (the
//! anisotropy row present, value `τ p`) the max-min-force LP
//! ([`crate::lp::interior::max_min_force`]) gives the margin `t`; `t > margin_rtol · force_unit`
//! counts as feasible, an infeasible LP or a smaller margin as infeasible.
//!
//! Units: `τ` is dimensionless; forces are in the units fixed by the packing's pressure
//! (stress = force / length in 2D, lengths in the file's units).
//!
//! Modules: the two threshold LPs and the crossover to a vertex of each optimal face
//! ([`threshold`]), the bisection cross-check ([`bisect`]), and the output files
//! ([`write_threshold_outputs`]).

#![warn(missing_docs)]

mod bisection;
mod extremum;
mod output;

pub use bisection::{bisect, feasible_at};
pub use output::{extremal_csv, threshold_json, write_threshold_outputs};

use crate::constraints::{ForceNetwork, StressComponent, StressRows};
use crate::error::{FneError, Result};
use crate::geometry::{Packing, TargetSpec};
use crate::lp::interior::lp_equalities;
use crate::lp::vertex::Vertex;
use crate::lp::LpResult;
use extremum::extremum;
use serde::Serialize;

/// Default [`ThresholdSettings::rank_rtol`].
pub const DEFAULT_RANK_RTOL: f64 = 1e-10;
/// Default [`ThresholdSettings::margin_rtol`].
pub const DEFAULT_MARGIN_RTOL: f64 = 1e-9;
/// Default [`ThresholdSettings::bisect_tol`].
pub const DEFAULT_BISECT_TOL: f64 = 1e-9;
/// Default [`ThresholdSettings::lp_tolerance`].
pub const DEFAULT_LP_TOLERANCE: f64 = 1e-10;

/// Settings of the threshold computation.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ThresholdSettings {
    /// Relative rank tolerance for choosing independent equality rows, in (0, 1). Default
    /// [`DEFAULT_RANK_RTOL`].
    pub rank_rtol: f64,
    /// Bisection: margins `t <= margin_rtol * force_unit` count as infeasible (>= 0). Default
    /// [`DEFAULT_MARGIN_RTOL`].
    pub margin_rtol: f64,
    /// Bisection: stop when the bracket is narrower than this (in τ), in (0, 0.5). Default
    /// [`DEFAULT_BISECT_TOL`].
    pub bisect_tol: f64,
    /// Gap and feasibility tolerance of the two threshold LPs (clarabel), > 0. Default
    /// [`DEFAULT_LP_TOLERANCE`].
    pub lp_tolerance: f64,
}

impl Default for ThresholdSettings {
    fn default() -> Self {
        ThresholdSettings {
            rank_rtol: DEFAULT_RANK_RTOL,
            margin_rtol: DEFAULT_MARGIN_RTOL,
            bisect_tol: DEFAULT_BISECT_TOL,
            lp_tolerance: DEFAULT_LP_TOLERANCE,
        }
    }
}

impl ThresholdSettings {
    /// Refuse tolerances that cannot work: `rank_rtol` outside (0, 1), a negative or
    /// non-finite `margin_rtol`, `bisect_tol` outside (0, 0.5), `lp_tolerance` not positive
    /// and finite. The error names the field.
    pub fn validate(&self) -> Result<()> {
        if !(self.rank_rtol > 0.0 && self.rank_rtol < 1.0) {
            return Err(FneError::setting(
                "rank_rtol",
                format!("must be in (0, 1), found {}", self.rank_rtol),
            ));
        }
        if !(self.margin_rtol.is_finite() && self.margin_rtol >= 0.0) {
            return Err(FneError::setting(
                "margin_rtol",
                format!("must be finite and >= 0, found {}", self.margin_rtol),
            ));
        }
        if !(self.bisect_tol > 0.0 && self.bisect_tol < 0.5) {
            return Err(FneError::setting(
                "bisect_tol",
                format!("must be in (0, 0.5), found {}", self.bisect_tol),
            ));
        }
        if !(self.lp_tolerance.is_finite() && self.lp_tolerance > 0.0) {
            return Err(FneError::setting(
                "lp_tolerance",
                format!("must be finite and > 0, found {}", self.lp_tolerance),
            ));
        }
        Ok(())
    }
}

/// The LP record of one extremum, without the force vector.
#[derive(Debug, Clone, Serialize)]
pub struct LpRecord {
    /// clarabel's status, e.g. "Solved".
    pub status: String,
    /// Primal residual of the solution (clarabel's, in the LP's scaling).
    pub primal_residual: f64,
    /// Dual residual of the solution (clarabel's, in the LP's scaling).
    pub dual_residual: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Primal objective (in the LP's scaling: ∓τ).
    pub objective: f64,
    /// Dual objective (in the LP's scaling: ∓τ).
    pub objective_dual: f64,
}

impl From<&LpResult> for LpRecord {
    fn from(s: &LpResult) -> Self {
        LpRecord {
            status: s.status.to_string(),
            primal_residual: s.primal_residual,
            dual_residual: s.dual_residual,
            iterations: s.iterations,
            objective: s.objective,
            objective_dual: s.objective_dual,
        }
    }
}

/// One extremal anisotropy and the force networks that reach it: the interior-point LP's
/// point of the optimal face (near its analytic centre) and a vertex of that face found from
/// it by crossover ([`crate::lp::vertex::purify`]).
#[derive(Debug, Clone, Serialize)]
pub struct Extremum {
    /// The extremal anisotropy: τ recomputed from the purified vertex forces when the vertex
    /// passed its checks (`vertex_error` is None; exact to round-off), else `tau_centre`.
    pub tau: f64,
    /// τ(f) evaluated on the LP's face-centre forces (accurate to the LP tolerance).
    pub tau_centre: f64,
    /// The vertex of the optimal face (crossover from the LP point), if the walk succeeded.
    pub vertex: Option<Vertex>,
    /// Why the vertex is not used for `tau` (walk error, rank condition violated, negative
    /// force, residual, or τ not equal to the LP's within 1e-6), or None.
    pub vertex_error: Option<String>,
    /// The LP record.
    pub lp: LpRecord,
    /// Largest violation of the equality rows by the returned forces, relative to the
    /// pressure row's right-hand side scale (|A f − b|_∞ / force_unit).
    pub equality_residual: f64,
    /// Most negative force (≤ 0 up to solver accuracy), in units of force_unit.
    pub min_force_relative: f64,
    /// Number of forces above 1e-7 force_unit in the face-centre network (the support of the
    /// optimal face, not of a vertex; see `vertex.n_loaded`).
    pub n_loaded: usize,
    /// The extremal force network: a point of the optimal face found by the interior-point
    /// solver (the analytic centre of that face, a vertex only if the optimum is unique).
    #[serde(skip)]
    pub forces: Vec<f64>,
}

/// Result of [`threshold`].
#[derive(Debug, Clone, Serialize)]
pub struct Threshold {
    /// Name of the packing.
    pub scene: String,
    /// Stress axes, degrees counter-clockwise from the packing's x axis.
    pub angle_deg: f64,
    /// The fixed pressure p = (σ11 + σ22)/2, in stress units (force / length in 2D).
    pub pressure: f64,
    /// The fixed shear σ12 in the rotated axes, or None if the shear is free.
    pub shear: Option<f64>,
    /// Number of contact forces.
    pub n_forces: usize,
    /// Number of particles.
    pub n_particles: usize,
    /// Equality rows handed to the LP (an independent subset of all rows).
    pub n_equalities_independent: usize,
    /// All equality rows (balance, pressure, shear if fixed).
    pub n_equalities: usize,
    /// Force unit of the network (mean force when all contacts share the load), in force
    /// units.
    pub force_unit: f64,
    /// The upper threshold: τ at the purified vertex of the optimal face (exact to
    /// round-off), or at the LP's face-centre point where the vertex failed its checks.
    pub tau_max: f64,
    /// The lower threshold, as `tau_max`.
    pub tau_min: f64,
    /// The maximum of τ and the networks that reach it.
    pub max: Extremum,
    /// The minimum of τ and the networks that reach it.
    pub min: Extremum,
}

/// Result of [`bisect`].
#[derive(Debug, Clone, Serialize)]
pub struct Bisection {
    /// Bracket [feasible, infeasible] of the upper threshold, searched in [0, 1).
    pub tau_max_bracket: [f64; 2],
    /// Bracket [infeasible, feasible] of the lower threshold, searched in (−1, 0].
    pub tau_min_bracket: [f64; 2],
    /// Midpoint of `tau_max_bracket`.
    pub tau_max: f64,
    /// Midpoint of `tau_min_bracket`.
    pub tau_min: f64,
    /// Number of max-min-force LPs solved.
    pub lps: usize,
    /// Margin t / force_unit at τ = 0.
    pub margin_at_zero: f64,
}

/// The packing's 2D stress target as (pressure, shear, angle).
pub(super) fn stress_target(p: &Packing) -> Result<(f64, Option<f64>, f64)> {
    if p.dimension != 2 {
        return Err(FneError::setting(
            "geometry",
            format!(
                "the biaxial threshold needs a 2D packing, this one has d = {}",
                p.dimension
            ),
        ));
    }
    match &p.target {
        TargetSpec::Stress {
            pressure: Some(pr),
            shear,
            angle_deg,
            ..
        } => Ok((*pr, *shear, angle_deg.unwrap_or(0.0))),
        _ => Err(FneError::setting(
            "target",
            "the biaxial threshold needs a stress target with a pressure (type \"stress\")",
        )),
    }
}

/// A copy of the packing with the stress target's anisotropy replaced by `anisotropy` and the
/// axes by `angle_deg`.
pub(super) fn with_target(p: &Packing, anisotropy: Option<f64>, angle_deg: f64) -> Packing {
    let mut q = p.clone();
    if let TargetSpec::Stress {
        anisotropy: a,
        angle_deg: ang,
        ..
    } = &mut q.target
    {
        *a = anisotropy;
        *ang = Some(angle_deg);
    }
    q
}

/// The volume the packing's stress rows use.
fn stress_volume(p: &Packing) -> Result<f64> {
    match &p.target {
        TargetSpec::Stress { volume, .. } => volume.or(p.box_volume()).ok_or_else(|| {
            FneError::setting(
                "target.volume",
                "a stress target needs a volume or a periodic box",
            )
        }),
        _ => Err(FneError::setting("target", "not a stress target")),
    }
}

/// The network of the threshold LPs and τ as a linear function of its forces.
#[derive(Debug, Clone)]
pub struct ThresholdNetwork {
    /// Balance, pressure and (if the packing fixes it) shear rows: the anisotropy row left
    /// out.
    pub network: ForceNetwork,
    /// τ(f) = Σ g_c f_c: (force index, g_c in 1 / force units) pairs.
    pub tau_coeffs: Vec<(usize, f64)>,
    /// The fixed pressure p = (σ11 + σ22)/2, in stress units.
    pub pressure: f64,
    /// The fixed shear σ12 in the rotated axes, or None if the shear is free.
    pub shear: Option<f64>,
    /// Stress axes, degrees counter-clockwise from the packing's x axis.
    pub angle_deg: f64,
}

/// The network without the anisotropy row (balance, pressure, shear if fixed) and the
/// coefficients of τ(f) = Σ g_c f_c, with the stress axes at `angle_deg` (default: the
/// target's angle).
pub fn threshold_network(p: &Packing, angle_deg: Option<f64>) -> Result<ThresholdNetwork> {
    let (pressure, shear, file_angle) = stress_target(p)?;
    let angle = angle_deg.unwrap_or(file_angle);
    if !angle.is_finite() {
        return Err(FneError::setting(
            "angle",
            format!("must be finite, found {angle}"),
        ));
    }
    let q = with_target(p, None, angle);
    let net = ForceNetwork::from_packing(&q)?;
    let v = stress_volume(&q)?;
    let rows = StressRows::new(2, v, angle);
    let tau_coeffs: Vec<(usize, f64)> = rows
        .coefficients(StressComponent::Anisotropy, &q)
        .into_iter()
        .map(|(c, g)| (c, g / pressure))
        .collect();
    Ok(ThresholdNetwork {
        network: net,
        tau_coeffs,
        pressure,
        shear,
        angle_deg: angle,
    })
}

/// The exact biaxial thresholds `τ_min ≤ 0 ≤ τ_max` (if τ = 0 is feasible) of a 2D packing
/// with a stress target: two LPs, max and min of τ(f) over balance + pressure (+ shear if the
/// packing fixes it) rows and `f ≥ 0`. `angle_deg` overrides the target's stress axes.
///
/// Errors: invalid settings ([`ThresholdSettings::validate`]), not 2D or no stress target
/// with a pressure ([`FneError::Setting`]), no repulsive
/// network at any anisotropy ([`FneError::Infeasible`]), solver failure.
pub fn threshold(
    p: &Packing,
    angle_deg: Option<f64>,
    settings: &ThresholdSettings,
) -> Result<Threshold> {
    settings.validate()?;
    let ThresholdNetwork {
        network: net,
        tau_coeffs,
        pressure,
        shear,
        angle_deg: angle,
    } = threshold_network(p, angle_deg)?;
    let (eq, eq_rhs) = lp_equalities(&net, settings.rank_rtol)?;
    let max = extremum(
        &net,
        settings.lp_tolerance,
        &eq,
        &eq_rhs,
        &tau_coeffs,
        1.0,
        "max tau",
    )?;
    let min = extremum(
        &net,
        settings.lp_tolerance,
        &eq,
        &eq_rhs,
        &tau_coeffs,
        -1.0,
        "min tau",
    )?;
    Ok(Threshold {
        scene: p.name.clone(),
        angle_deg: angle,
        pressure,
        shear,
        n_forces: net.n_forces(),
        n_particles: net.n_particles,
        n_equalities_independent: eq.len(),
        n_equalities: net.rows().n_rows(),
        force_unit: net.force_unit,
        tau_max: max.tau,
        tau_min: min.tau,
        max,
        min,
    })
}

/// The analytic thresholds of a perfect periodic triangular lattice (bonds at 0°, 60°, 120°)
/// with stress axes at `angle_deg` and the shear fixed to 0: with family totals `F_k ≥ 0`
/// (uniform forces per family balance every disk, and only the totals enter the stress),
/// `τ = Σ F_k cos 2α_k / Σ F_k` subject to `Σ F_k sin 2α_k = 0`, `α_k = 60° k − θ`. The points
/// `(cos 2α_k, sin 2α_k)` form an equilateral triangle inscribed in the unit circle, whose
/// edges lie at distance 1/2 from the origin with outward normals at `60° − 2θ + 120° k`;
/// its intersection with the axis `sin = 0` is
///
/// ```text
/// τ_max(θ) =  1 / (2 max_k cos(60° − 2θ + 120° k)),
/// τ_min(θ) = −1 / (2 max_k cos(2θ + 120° k)).
/// ```
///
/// Returns `(τ_min, τ_max)`.
pub fn triangular_lattice_thresholds(angle_deg: f64) -> (f64, f64) {
    let max_cos = |phase: f64| {
        (0..3)
            .map(|k| (phase + 120.0 * k as f64).to_radians().cos())
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let tmax = 1.0 / (2.0 * max_cos(60.0 - 2.0 * angle_deg));
    let tmin = -1.0 / (2.0 * max_cos(2.0 * angle_deg));
    (tmin, tmax)
}

#[cfg(test)]
mod tests;
