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

use crate::constraints::{ForceNetwork, StressComponent, StressRows};
use crate::error::{FneError, Result};
use crate::geometry::{ContactKind, Packing, TargetSpec};
use crate::lp::interior::{lp_equalities, max_min_force, max_min_force_with, InteriorSettings};
use crate::lp::{LinearProgram, LpOutcome, LpResult};
use crate::lp::vertex::{purify, Vertex, VertexSettings};
use serde::Serialize;

/// Settings of the threshold computation.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ThresholdSettings {
    /// Relative rank tolerance for choosing independent equality rows. Default 1e-10.
    pub rank_rtol: f64,
    /// Bisection: margins `t <= margin_rtol * force_unit` count as infeasible. Default 1e-9.
    pub margin_rtol: f64,
    /// Bisection: stop when the bracket is narrower than this (in τ). Default 1e-9.
    pub bisect_tol: f64,
    /// Gap and feasibility tolerance of the two threshold LPs (clarabel). Default 1e-10.
    pub lp_tolerance: f64,
}

impl Default for ThresholdSettings {
    fn default() -> Self {
        ThresholdSettings {
            rank_rtol: 1e-10,
            margin_rtol: 1e-9,
            bisect_tol: 1e-9,
            lp_tolerance: 1e-10,
        }
    }
}

/// The LP record of one extremum, without the force vector.
#[derive(Debug, Clone, Serialize)]
pub struct LpRecord {
    /// clarabel's status, e.g. "Solved".
    pub status: String,
    pub primal_residual: f64,
    pub dual_residual: f64,
    pub iterations: u32,
    /// Primal and dual objective (in the LP's scaling: ∓τ).
    pub objective: f64,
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
    pub scene: String,
    /// Stress axes, degrees counter-clockwise from the packing's x axis.
    pub angle_deg: f64,
    /// The fixed pressure p = (σ11 + σ22)/2.
    pub pressure: f64,
    /// The fixed shear σ12 in the rotated axes, or None if the shear is free.
    pub shear: Option<f64>,
    pub n_forces: usize,
    pub n_particles: usize,
    /// Equality rows handed to the LP (independent subset) and all rows.
    pub n_equalities_independent: usize,
    pub n_equalities: usize,
    /// Force unit of the network (mean force when all contacts share the load).
    pub force_unit: f64,
    /// The thresholds: τ at the purified vertex of each optimal face (exact to round-off),
    /// or at the LP's face-centre point where the vertex failed its checks.
    pub tau_max: f64,
    pub tau_min: f64,
    pub max: Extremum,
    pub min: Extremum,
}

/// Result of [`bisect`].
#[derive(Debug, Clone, Serialize)]
pub struct Bisection {
    /// Bracket [feasible, infeasible] of the upper threshold, searched in [0, 1).
    pub tau_max_bracket: [f64; 2],
    /// Bracket [infeasible, feasible] of the lower threshold, searched in (−1, 0].
    pub tau_min_bracket: [f64; 2],
    /// Midpoints of the brackets.
    pub tau_max: f64,
    pub tau_min: f64,
    /// Number of max-min-force LPs solved.
    pub lps: usize,
    /// Margin t / force_unit at τ = 0.
    pub margin_at_zero: f64,
}

/// The packing's 2D stress target as (pressure, shear, angle).
fn stress_target(p: &Packing) -> Result<(f64, Option<f64>, f64)> {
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
fn with_target(p: &Packing, anisotropy: Option<f64>, angle_deg: f64) -> Packing {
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

/// The network without the anisotropy row (balance, pressure, shear if fixed) and the
/// coefficients of τ(f) = Σ g_c f_c.
pub fn threshold_network(
    p: &Packing,
    angle_deg: Option<f64>,
) -> Result<(ForceNetwork, Vec<(usize, f64)>, f64, Option<f64>, f64)> {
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
    Ok((net, tau_coeffs, pressure, shear, angle))
}

fn extremum(
    net: &ForceNetwork,
    tolerance: f64,
    eq: &[Vec<(usize, f64)>],
    eq_rhs: &[f64],
    tau_coeffs: &[(usize, f64)],
    sign: f64,
    what: &str,
) -> Result<Extremum> {
    let n = net.n_forces();
    let mut lp = LinearProgram::new(n);
    lp.tolerance = Some(tolerance);
    for (row, r) in eq.iter().zip(eq_rhs) {
        lp.add_eq(row.clone(), *r);
    }
    for i in 0..n {
        lp.add_le(vec![(i, -1.0)], 0.0);
    }
    for g in &net.inequalities {
        lp.add_le(g.coeffs.clone(), g.upper);
    }
    // minimise -sign * tau
    for &(c, g) in tau_coeffs {
        lp.objective[c] -= sign * g;
    }
    let sol = lp.solve()?;
    match sol.outcome() {
        LpOutcome::Optimal => {}
        LpOutcome::Infeasible => {
            return Err(FneError::Infeasible(format!(
                "LP {what}: no repulsive force network carries the pressure (and shear) on this packing at any anisotropy"
            )))
        }
        LpOutcome::Unbounded => {
            return Err(FneError::Unbounded(format!("LP {what} is unbounded: the pressure row does not fix the force scale")))
        }
        LpOutcome::Failed => {
            return Err(FneError::Solver {
                problem: format!("biaxial threshold ({what})"),
                status: sol.status.to_string(),
            })
        }
    }
    let f = sol.x.clone();
    let tau: f64 = tau_coeffs.iter().map(|&(c, g)| g * f[c]).sum();
    let rows = net.rows();
    let rhs = net.rhs();
    let af = rows.mul_vec(&f);
    let unit = net.force_unit;
    let equality_residual = af
        .iter()
        .zip(&rhs)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / unit;
    let min_force_relative = f.iter().cloned().fold(f64::INFINITY, f64::min) / unit;
    let n_loaded = f.iter().filter(|&&x| x > 1e-7 * unit).count();
    let (vertex, vertex_error) = match purify(net, tau_coeffs, tau, &f, &VertexSettings::default())
    {
        Ok(v) => {
            let why = if !v.is_vertex {
                Some(format!(
                    "rank condition violated: {} loaded forces, reduced system of rank {}",
                    v.n_loaded, v.rank_support
                ))
            } else if v.min_force_relative < -1e-9 || v.inequality_violation > 1e-9 {
                Some(format!(
                    "the purified point is infeasible (min force {:.3e} force_unit, extra-row violation {:.3e})",
                    v.min_force_relative, v.inequality_violation
                ))
            } else if v.equality_residual > 1e-9 {
                Some(format!(
                    "the purified point misses A f = b by {:.3e} force_unit",
                    v.equality_residual
                ))
            } else if (v.value - tau).abs() > 1e-6 {
                Some(format!(
                    "the vertex has tau = {} but the LP optimum is {tau}",
                    v.value
                ))
            } else {
                None
            };
            (Some(v), why)
        }
        Err(e) => (None, Some(format!("vertex walk failed: {e}"))),
    };
    let best = match (&vertex, &vertex_error) {
        (Some(v), None) => v.value,
        _ => tau,
    };
    Ok(Extremum {
        tau: best,
        tau_centre: tau,
        vertex,
        vertex_error,
        lp: LpRecord::from(&sol),
        equality_residual,
        min_force_relative,
        n_loaded,
        forces: f,
    })
}

/// The exact biaxial thresholds `τ_min ≤ 0 ≤ τ_max` (if τ = 0 is feasible) of a 2D packing
/// with a stress target: two LPs, max and min of τ(f) over balance + pressure (+ shear if the
/// packing fixes it) rows and `f ≥ 0`. `angle_deg` overrides the target's stress axes.
///
/// Errors: not 2D or no stress target with a pressure ([`FneError::Setting`]), no repulsive
/// network at any anisotropy ([`FneError::Infeasible`]), solver failure.
pub fn threshold(
    p: &Packing,
    angle_deg: Option<f64>,
    settings: &ThresholdSettings,
) -> Result<Threshold> {
    let (net, tau_coeffs, pressure, shear, angle) = threshold_network(p, angle_deg)?;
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

/// Whether a strictly repulsive network exists at anisotropy `tau`, with its margin
/// `t / force_unit` (None when the margin LP is infeasible).
pub fn feasible_at(
    p: &Packing,
    tau: f64,
    angle_deg: Option<f64>,
    settings: &ThresholdSettings,
) -> Result<(bool, Option<f64>)> {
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

/// Cross-check of [`threshold`] by bisection on τ with the max-min-force LP: the upper
/// threshold in [0, 1), the lower in (−1, 0], each to `settings.bisect_tol`.
///
/// Errors: no strictly repulsive network at τ = 0 (then bisection from 0 is meaningless:
/// [`FneError::Infeasible`]), solver failures.
pub fn bisect(
    p: &Packing,
    angle_deg: Option<f64>,
    settings: &ThresholdSettings,
) -> Result<Bisection> {
    if !(settings.bisect_tol > 0.0 && settings.bisect_tol < 0.5) {
        return Err(FneError::setting(
            "bisect_tol",
            format!("must be in (0, 0.5), found {}", settings.bisect_tol),
        ));
    }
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

/// CSV of an extremal network: `contact, i, j, ux, uy, force, force_relative, force_centre,
/// force_centre_relative` where `j` is `wall:NAME` for a wall contact, `force` is the vertex
/// of the optimal face (the crossover result; the face-centre force when the vertex failed
/// its checks, `ext.vertex_error`), `force_centre` the interior-point LP's point of the
/// optimal face, and `*_relative = * / force_unit`.
pub fn extremal_csv(p: &Packing, ext: &Extremum, force_unit: f64) -> Result<Vec<u8>> {
    let e = |e: csv::Error| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    };
    if ext.forces.len() != p.contacts.len() {
        return Err(FneError::Numerical {
            stage: "extremal CSV".into(),
            detail: format!(
                "{} forces for {} contacts",
                ext.forces.len(),
                p.contacts.len()
            ),
        });
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "contact",
        "i",
        "j",
        "ux",
        "uy",
        "force",
        "force_relative",
        "force_centre",
        "force_centre_relative",
    ])
    .map_err(e)?;
    let vertex = match (&ext.vertex, &ext.vertex_error) {
        (Some(v), None) => &v.forces,
        _ => &ext.forces,
    };
    for (k, (c, (f, fc))) in p
        .contacts
        .iter()
        .zip(vertex.iter().zip(&ext.forces))
        .enumerate()
    {
        let (i, j) = match &c.kind {
            ContactKind::Interparticle { i, j } => (i.to_string(), j.to_string()),
            ContactKind::Wall { particle, wall } => (particle.to_string(), format!("wall:{wall}")),
        };
        w.write_record([
            k.to_string(),
            i,
            j,
            format!("{:.12e}", c.direction[0]),
            format!("{:.12e}", c.direction.get(1).copied().unwrap_or(0.0)),
            format!("{f:.17e}"),
            format!("{:.17e}", f / force_unit),
            format!("{fc:.12e}"),
            format!("{:.12e}", fc / force_unit),
        ])
        .map_err(e)?;
    }
    w.into_inner().map_err(|e| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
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
