//! The yield surface of a fixed 2D packing: every deviatoric stress a repulsive force
//! network can carry at the packing's pressure, the failure threshold τ_c(θ) over all loading
//! angles, and the Mohr–Coulomb friction angle φ(θ) = arcsin τ_c(θ).
//!
//! Convention. With `σ` the packing's stress (its x, y axes) and `p = (σxx + σyy)/2` fixed,
//! the deviatoric stress is the point
//!
//! ```text
//! X = (σxx − σyy)/(σxx + σyy),   Y = 2σxy/(σxx + σyy)
//! ```
//!
//! of the (σxx − σyy, 2σxy) plane scaled by `1/(2p)`. In axes rotated by θ (counter-clockwise
//! from x) the anisotropy of `fne threshold` is `τ = X cos 2θ + Y sin 2θ` and the shear is
//! `σ12/p = −X sin 2θ + Y cos 2θ`. A load with principal axes at θ (σ1 along θ, σ12 = 0) is
//! the point at polar angle 2θ and radius `τ = (σ1 − σ2)/(σ1 + σ2)`, which Mohr–Coulomb calls
//! `sin φ`. The set `S` of points (X, Y) carried by some balanced network `f ≥ 0` at pressure
//! `p` is the shadow of the (anisotropy- and shear-free) force polytope under the linear map
//! `f ↦ (X, Y)`: a convex polygon. Then, with the shear zero in the loading axes,
//!
//! ```text
//! τ_max(θ) = largest t with t (cos 2θ, sin 2θ) ∈ S,   τ_min(θ) = smallest such t,
//! φ+(θ) = arcsin τ_max(θ),   φ−(θ) = arcsin(−τ_min(θ)),   τ_min(θ) = −τ_max(θ + 90°).
//! ```
//!
//! These are `fne threshold --angle θ` of the packing with its target's shear set to 0;
//! [`YieldSurface::section`] also gives the threshold with the shear fixed at another value
//! (a line of `S` off the origin) or free (the support function of `S`).
//!
//! Method. `S` is found from support LPs, `max n·(X, Y)(f)` over balance, pressure, `f ≥ 0`
//! for unit normals `n`: starting from [`YieldSettings::initial_directions`] normals, every
//! pair of neighbouring support points `P_a, P_b` gets one LP along the outward normal `m` of
//! the segment `P_a P_b`; if no point of `S` lies more than [`YieldSettings::edge_tol`]
//! beyond the segment it is an edge of `S`, else the new support point splits it. The
//! recursion ends with every segment certified (or its points within `edge_tol`), so the
//! polygon is `S` to `edge_tol` plus the LP accuracy, with about two LPs per vertex of `S`;
//! every θ then follows from the polygon without further LPs. The LPs of one round are
//! independent and run in parallel (results in a fixed order: thread-count independent).
//! clarabel is an interior-point solver without warm starts, so each LP is a cold solve
//! sharing only the independent equality rows, selected once.
//!
//! Units: X, Y, τ dimensionless; forces in the packing's units (pressure fixed by the file).

#![warn(missing_docs)]

mod ensemble;
mod output;
mod polish;
mod polygon;
mod refine;
mod section;
mod settings;

pub use section::{distinct_angles, lattice_closed_form, phi_stats};
pub use settings::*;

pub use ensemble::{ensemble_yield, EnsembleMember, EnsembleSpec, EnsembleSummary, YieldEnsemble};
pub use output::{
    ensemble_csv, ensemble_mean_csv, network_csv, polygon_csv, write_ensemble_outputs,
    write_yield_outputs, yield_csv, yield_summary_json,
};

use crate::constraints::{ForceNetwork, StressComponent, StressRows};
use crate::error::{FneError, Result};
use crate::geometry::{ContactKind, Packing, TargetSpec};
use crate::lp::interior::lp_equalities;
use crate::lp::{LinearProgram, LpOutcome, LpStatus};
use serde::Serialize;

/// The shear in the loading axes under which a threshold is taken (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum SectionShear {
    /// σ12 = 0 in the loading axes: principal axes at θ (the yield surface, Mohr–Coulomb).
    Zero,
    /// σ12 / p fixed to this value in the loading axes (what `fne threshold` does with a
    /// target that fixes the shear).
    Fixed(f64),
    /// The shear free: the support function of the polygon.
    Free,
}

/// What [`yield_surface`] must resolve exactly.
#[derive(Debug, Clone, PartialEq)]
pub enum Need {
    /// The whole polygon: every vertex of `S` to `edge_tol`.
    Full,
    /// The thresholds at these loading angles (degrees) with this shear convention, and
    /// the extremes of τ_c; elsewhere the polygon may stay a chord inside `S` (a free shear
    /// resolves everything).
    Angles {
        /// Loading angles θ, degrees.
        angles: Vec<f64>,
        /// The shear convention of the thresholds.
        shear: SectionShear,
    },
}

/// One support LP: the point of `S` farthest along its normal.
#[derive(Debug, Clone, Serialize)]
pub struct SupportPoint {
    /// Polar angle of the normal n in the (X, Y) plane, degrees in [0, 360).
    pub normal_deg: f64,
    /// X = (σxx − σyy)/(σxx + σyy) of the LP's network.
    pub x: f64,
    /// Y = 2σxy/(σxx + σyy) of the LP's network.
    pub y: f64,
    /// n · (X, Y): the support value of `S` along n (to the LP tolerance).
    pub value: f64,
    /// The support value the polygon's certificates use: `value` for a polished point
    /// (exact), else the LP's dual bound.
    pub bound: f64,
    /// Whether the point was polished onto its optimal face (module `polish`: exact to
    /// round-off); else it is the LP's point, accurate to the LP tolerance.
    pub polished: bool,
    /// clarabel's status (Solved or AlmostSolved; anything else is an error).
    pub status: LpStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// The LP's force network (a point of the optimal face), in force units.
    #[serde(skip)]
    pub forces: Vec<f64>,
}

/// The failure threshold at one loading angle, from the polygon.
#[derive(Debug, Clone, Serialize)]
pub struct AngleRow {
    /// Loading angle θ, degrees from the packing's x axis.
    pub theta_deg: f64,
    /// Upper threshold τ_max(θ), or None if no network carries the load at this angle.
    pub tau_max: Option<f64>,
    /// Lower threshold τ_min(θ), or None.
    pub tau_min: Option<f64>,
    /// arcsin τ_max, degrees (Mohr–Coulomb for [`SectionShear::Zero`]).
    pub phi_plus_deg: Option<f64>,
    /// arcsin(−τ_min), degrees.
    pub phi_minus_deg: Option<f64>,
    /// The worst status of the support LPs that define the two ends ("Solved",
    /// "AlmostSolved"), or "Infeasible" when the line misses the polygon.
    pub status: String,
}

/// Min, max and mean of a quantity over the sampled angles.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Stats {
    /// Smallest value (over angles distinct modulo 180°).
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Arithmetic mean over the angles.
    pub mean: f64,
}

impl Stats {
    fn of(v: impl IntoIterator<Item = f64>) -> Option<Stats> {
        let (mut n, mut s, mut lo, mut hi) = (0usize, 0.0, f64::INFINITY, f64::NEG_INFINITY);
        for x in v {
            n += 1;
            s += x;
            lo = lo.min(x);
            hi = hi.max(x);
        }
        (n > 0).then(|| Stats {
            min: lo,
            max: hi,
            mean: s / n as f64,
        })
    }
}

/// The extremes of τ_c(θ) over all θ (zero shear, exact from the polygon), when the
/// isotropic load is strictly inside `S`.
#[derive(Debug, Clone, Serialize)]
pub struct Extremes {
    /// The weakest loading angle θ_w in [0, 180) degrees: the nearest edge of `S`.
    pub weakest_deg: f64,
    /// τ_c(θ_w) = min over θ of τ_max(θ): the distance from the origin to that edge.
    pub tau_c_min: f64,
    /// arcsin τ_c_min, degrees.
    pub phi_min_deg: f64,
    /// The strongest loading angle θ_s in [0, 180): the farthest vertex of `S`.
    pub strongest_deg: f64,
    /// τ_c(θ_s) = max over θ of τ_max(θ).
    pub tau_c_max: f64,
    /// arcsin τ_c_max, degrees.
    pub phi_max_deg: f64,
    /// (τ_c_max − τ_c_min)/(τ_c_max + τ_c_min): 0 for a circle.
    pub anisotropy: f64,
    /// 2 |⟨τ_c(θ) e^{2iθ}⟩| / ⟨τ_c(θ)⟩ over θ (the needed angles, distinct modulo 180°, or
    /// 3600 angles in
    /// [0, 180) for a full surface): the surface's two-fold (fabric-like) harmonic; 0 for
    /// the lattice's six-fold surface.
    pub harmonic2: f64,
    /// The direction of that harmonic's maximum, degrees in [0, 180).
    pub harmonic2_deg: f64,
    /// A network carrying τ_c_min at θ_w with zero shear (a convex combination of the two
    /// support networks of the edge), force units.
    #[serde(skip)]
    pub weakest_forces: Vec<f64>,
    /// A network carrying τ_c_max at θ_s (the vertex's support network), force units.
    #[serde(skip)]
    pub strongest_forces: Vec<f64>,
}

/// Contact-orientation anisotropy of the packing (interparticle contacts only).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Fabric {
    /// 2 |⟨e^{2iα}⟩| over contact directions α: the deviator of the fabric tensor, 0 for an
    /// isotropic (or six-fold) network.
    pub anisotropy: f64,
    /// The fabric's major direction, degrees in [0, 180).
    pub angle_deg: f64,
}

/// Result of [`yield_surface`].
#[derive(Debug, Clone, Serialize)]
pub struct YieldSurface {
    /// Name of the packing.
    pub scene: String,
    /// Number of contact forces.
    pub n_forces: usize,
    /// Number of particles.
    pub n_particles: usize,
    /// The fixed pressure p = (σxx + σyy)/2, stress units.
    pub pressure: f64,
    /// The target's fixed shear σ12 (in its axes), if any; the surface itself keeps only p.
    pub target_shear: Option<f64>,
    /// Force unit of the network, force units.
    pub force_unit: f64,
    /// Equality rows handed to the LPs (independent subset).
    pub n_equalities_independent: usize,
    /// Every support LP solved, in order of its normal's angle (in polygon.csv, not in
    /// summary.json).
    #[serde(skip)]
    pub support: Vec<SupportPoint>,
    /// The polygon `S`: indices into `support`, counter-clockwise, repeats removed.
    pub hull: Vec<usize>,
    /// Largest amount by which a support LP along a certified edge's normal went beyond the
    /// edge (≤ `edge_tol`), units of X, Y.
    pub max_edge_excess: f64,
    /// Number of recursion rounds.
    pub rounds: usize,
    /// Whether the whole boundary is resolved ([`Need::Full`], or a free shear); else only
    /// what the needed angles and the extremes use.
    pub full: bool,
    /// Largest depth (units of X, Y) of a stretch of boundary left as a chord because no
    /// needed angle or extreme lies there; 0 when `full`.
    pub max_unresolved_depth: f64,
    /// Segments settled by the depth bound of their uncertainty triangle, without an LP.
    pub settled_by_depth: usize,
    /// The exact extremes (None if the isotropic load is not strictly inside `S`).
    pub extremes: Option<Extremes>,
    /// Contact-orientation anisotropy.
    pub fabric: Fabric,
    /// The settings used.
    pub settings: YieldSettings,
}

/// The support-LP problem: the network without anisotropy and shear rows and the two linear
/// functionals X(f), Y(f).
struct Problem {
    net: ForceNetwork,
    base: LinearProgram,
    gx: Vec<(usize, f64)>,
    gy: Vec<(usize, f64)>,
}

impl Problem {
    fn solve(&self, normal_rad: f64) -> Result<SupportPoint> {
        let (s, c) = normal_rad.sin_cos();
        let mut lp = self.base.clone();
        for &(k, g) in &self.gx {
            lp.objective[k] -= c * g;
        }
        for &(k, g) in &self.gy {
            lp.objective[k] -= s * g;
        }
        // clarabel's `AlmostSolved` (its reduced tolerances, 5e-5) was measured off by up to
        // 3e-7 in the support value, with a dual bound no better: such a solve is repeated
        // at looser tolerances (10x each, down to RETRY_LP_TOLERANCE) until one is Solved.
        let mut sol = lp.solve()?;
        let mut tol = self.base.tolerance.unwrap_or(RETRY_LP_TOLERANCE);
        while sol.status != LpStatus::Solved && tol < RETRY_LP_TOLERANCE {
            tol = (tol * 10.0).min(RETRY_LP_TOLERANCE);
            lp.tolerance = Some(tol);
            let again = lp.solve()?;
            if again.status == LpStatus::Solved || sol.outcome() != LpOutcome::Optimal {
                sol = again;
            }
        }
        match sol.outcome() {
            LpOutcome::Optimal => {}
            LpOutcome::Infeasible => {
                return Err(FneError::Infeasible(
                    "no repulsive force network carries the pressure on this packing".into(),
                ))
            }
            LpOutcome::Unbounded => {
                return Err(FneError::Unbounded(
                    "a support LP of the yield surface is unbounded: the pressure row does not fix the force scale".into(),
                ))
            }
            LpOutcome::Failed => {
                return Err(FneError::Solver {
                    problem: format!(
                        "yield surface (support LP at {:.6} deg)",
                        normal_rad.to_degrees()
                    ),
                    status: sol.status.to_string(),
                })
            }
        }
        let xy = |f: &[f64]| -> (f64, f64) {
            (
                self.gx.iter().map(|&(k, g)| g * f[k]).sum(),
                self.gy.iter().map(|&(k, g)| g * f[k]).sum(),
            )
        };
        let polished = polish::polish(&self.net, &sol.x, |f| {
            let (x, y) = xy(f);
            c * x + s * y
        });
        let is_polished = polished.is_some();
        let f = polished.unwrap_or(sol.x);
        let (x, y) = xy(&f);
        let value = c * x + s * y;
        Ok(SupportPoint {
            normal_deg: normal_rad.to_degrees().rem_euclid(360.0),
            x,
            y,
            value,
            bound: if is_polished {
                value
            } else {
                -sol.objective_dual
            },
            polished: is_polished,
            status: sol.status,
            iterations: sol.iterations,
            forces: f,
        })
    }
}

/// The packing's pressure, its fixed shear and its stress volume; errors for anything but a
/// 2D stress target with a pressure.
fn pressure_target(p: &Packing) -> Result<(f64, Option<f64>)> {
    if p.dimension != 2 {
        return Err(FneError::setting(
            "geometry",
            format!(
                "the yield surface needs a 2D packing with a stress target (pressure), this one has d = {}",
                p.dimension
            ),
        ));
    }
    match &p.target {
        TargetSpec::Stress {
            pressure: Some(pr),
            shear,
            ..
        } => Ok((*pr, *shear)),
        _ => Err(FneError::setting(
            "target",
            "the yield surface needs a stress target with a pressure (type \"stress\")",
        )),
    }
}

/// The target's fixed shear over its pressure, σ12/p (the shear `fne threshold` keeps in the
/// loading axes), or None if the target leaves the shear free. Errors as [`yield_surface`].
pub fn target_shear(p: &Packing) -> Result<Option<f64>> {
    let (pr, s) = pressure_target(p)?;
    Ok(s.map(|s| s / pr))
}

/// A copy of the packing whose stress target keeps only the pressure (and volume), axes at 0.
fn pressure_only(p: &Packing) -> Packing {
    let mut q = p.clone();
    if let TargetSpec::Stress {
        anisotropy,
        shear,
        angle_deg,
        ..
    } = &mut q.target
    {
        *anisotropy = None;
        *shear = None;
        *angle_deg = Some(0.0);
    }
    q
}

fn fabric(p: &Packing) -> Fabric {
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    for k in &p.contacts {
        if matches!(k.kind, ContactKind::Interparticle { .. }) && k.direction.len() == 2 {
            let a = 2.0 * k.direction[1].atan2(k.direction[0]);
            c += a.cos();
            s += a.sin();
            n += 1;
        }
    }
    if n == 0 {
        return Fabric {
            anisotropy: 0.0,
            angle_deg: 0.0,
        };
    }
    let (c, s) = (c / n as f64, s / n as f64);
    Fabric {
        anisotropy: 2.0 * c.hypot(s),
        angle_deg: (0.5 * s.atan2(c).to_degrees()).rem_euclid(180.0),
    }
}

/// The yield surface of a 2D packing with a stress target (only its pressure is kept): the
/// polygon `S` of carried deviatoric stresses by recursive support LPs (module docs),
/// resolved everywhere ([`Need::Full`]) or where the thresholds at the given angles and
/// shear, and the extremes of τ_c, need it ([`Need::Angles`]).
///
/// Errors: invalid settings, not 2D or no pressure ([`FneError::Setting`]), no repulsive
/// network at this pressure ([`FneError::Infeasible`]), a failed LP or more than
/// `max_lps` LPs.
pub fn yield_surface(p: &Packing, need: &Need, settings: &YieldSettings) -> Result<YieldSurface> {
    settings.validate()?;
    let (pressure, target_shear) = pressure_target(p)?;
    let q = pressure_only(p);
    let net = ForceNetwork::from_packing(&q)?;
    let volume = match &q.target {
        TargetSpec::Stress { volume, .. } => volume.or(q.box_volume()),
        _ => None,
    }
    .ok_or_else(|| {
        FneError::setting(
            "target.volume",
            "a stress target needs a volume or a periodic box",
        )
    })?;
    let rows = StressRows::new(2, volume, 0.0);
    let scaled = |comp| -> Vec<(usize, f64)> {
        rows.coefficients(comp, &q)
            .into_iter()
            .map(|(k, g)| (k, g / pressure))
            .collect()
    };
    let (eq, eq_rhs) = lp_equalities(&net, settings.rank_rtol)?;
    let n = net.n_forces();
    let mut base = LinearProgram::new(n);
    base.tolerance = Some(settings.lp_tolerance);
    for (row, r) in eq.iter().zip(&eq_rhs) {
        base.add_eq(row.clone(), *r);
    }
    for i in 0..n {
        base.add_le(vec![(i, -1.0)], 0.0);
    }
    for g in &net.inequalities {
        base.add_le(g.coeffs.clone(), g.upper);
    }
    let problem = Problem {
        net: net.clone(),
        base,
        gx: scaled(StressComponent::Anisotropy),
        gy: scaled(StressComponent::Shear),
    };
    let (lines, harmonic_angles) = match need {
        Need::Full => (refine::Need::Full, None),
        Need::Angles { angles, shear } => match shear {
            SectionShear::Free => (refine::Need::Full, None),
            _ => {
                let mut l = Vec::with_capacity(2 * angles.len());
                for &th in angles {
                    let t = (2.0 * th).to_radians();
                    let d = [t.cos(), t.sin()];
                    l.push(([0.0, 0.0], d));
                    if let SectionShear::Fixed(c) = shear {
                        l.push(([-d[1] * c, d[0] * c], d));
                    }
                }
                (refine::Need::Lines(l), Some(angles.as_slice()))
            }
        },
    };
    let r = refine::refine(&problem, settings, &lines)?;
    let full = matches!(lines, refine::Need::Full);
    let (support, hull) = (r.support, r.hull);
    let vertices: Vec<[f64; 2]> = hull.iter().map(|&i| [support[i].x, support[i].y]).collect();
    let extremes = extremes(&support, &hull, &vertices, harmonic_angles);
    Ok(YieldSurface {
        scene: p.name.clone(),
        n_forces: n,
        n_particles: net.n_particles,
        pressure,
        target_shear,
        force_unit: net.force_unit,
        n_equalities_independent: eq.len(),
        support,
        hull,
        max_edge_excess: r.max_edge_excess,
        rounds: r.rounds,
        full,
        max_unresolved_depth: r.max_unresolved_depth,
        settled_by_depth: r.settled_by_depth,
        extremes,
        fabric: fabric(p),
        settings: *settings,
    })
}

fn extremes(
    support: &[SupportPoint],
    hull: &[usize],
    v: &[[f64; 2]],
    angles: Option<&[f64]>,
) -> Option<Extremes> {
    let ((h, edge), (r, far)) = polygon::radial_extremes(v)?;
    let n = v.len();
    let (a, b) = (v[edge], v[(edge + 1) % n]);
    let m = polygon::outward_normal(a, b)?;
    let foot = [h * m[0], h * m[1]];
    let w = polygon::segment_weight(a, b, foot);
    let (fa, fb) = (
        &support[hull[edge]].forces,
        &support[hull[(edge + 1) % n]].forces,
    );
    let weakest_forces: Vec<f64> = fa
        .iter()
        .zip(fb)
        .map(|(x, y)| w * x + (1.0 - w) * y)
        .collect();
    let half_deg = |x: f64, y: f64| (0.5 * y.atan2(x).to_degrees()).rem_euclid(180.0);
    // Two-fold harmonic of tau_c over theta.
    let grid: Vec<f64> = match angles {
        Some(a) => distinct_angles(a),
        None => (0..3600).map(|i| i as f64 / 20.0).collect(),
    };
    let (mut c0, mut c2, mut s2) = (0.0, 0.0, 0.0);
    for th in grid {
        let th = th.to_radians();
        let d = [(2.0 * th).cos(), (2.0 * th).sin()];
        let t = polygon::chord(v, [0.0, 0.0], d)
            .map(|c| c.hi)
            .unwrap_or(0.0);
        c0 += t;
        c2 += t * d[0];
        s2 += t * d[1];
    }
    Some(Extremes {
        weakest_deg: half_deg(m[0], m[1]),
        tau_c_min: h,
        phi_min_deg: h.clamp(-1.0, 1.0).asin().to_degrees(),
        strongest_deg: half_deg(v[far][0], v[far][1]),
        tau_c_max: r,
        phi_max_deg: r.clamp(-1.0, 1.0).asin().to_degrees(),
        anisotropy: (r - h) / (r + h),
        harmonic2: 2.0 * c2.hypot(s2) / c0,
        harmonic2_deg: half_deg(c2, s2),
        weakest_forces,
        strongest_forces: support[hull[far]].forces.clone(),
    })
}

#[cfg(test)]
mod tests;
