//! The sampling pipeline end to end: constraint system → boundedness and interior point
//! (implicit equalities pinned) → null-space basis (or projector) → polytope → chains in parallel, in
//! segments that can be checkpointed → pooled observables.
//!
//! Reproducibility: chain `c` uses stream `chain_rng(seed, c)`; chains never share state and
//! are pooled in chain order, so the same input, seed and settings give the same bytes
//! whatever the number of threads. Checkpoints store every chain bit-exactly, and segment
//! boundaries do not change the chains, so a resumed run equals an uninterrupted one.

use crate::lp::centre::{self, CentreSettings};
use crate::constraints::{ForceClasses, ForceNetwork};
use crate::error::{FneError, Result};
use crate::lp::interior::{self, InteriorSettings};
use crate::nullspace::wheels::{self, LocalBasis, LocalSettings};
use crate::nullspace::multiscale::{self, LevelSummary};
use crate::nullspace::{self, NullSpaceSettings};
use crate::analysis::observe::{self, ChainObservations, ClassResult, HistogramSpec, SlowestForce};
use crate::nullspace::projector::{ProjectionWork, Projector, ProjectorSettings};
use crate::sample::rounding::{self, Rounding, RoundingSummary};
use crate::nullspace::basis::Directions;
use crate::sample::{
    chain_rng, ChainSettings, ChainState, DirectionSource, MoveKind, Polytope, Scratch,
};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;

/// Which null-space route to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum BasisKind {
    /// Dense orthonormal basis from an SVD (small scenes).
    Dense,
    /// Sparse wheel basis of a triangulated packing ([`crate::nullspace::wheels`]), 12 non-zeros per
    /// direction; coordinate moves.
    Local,
    /// No stored basis: isotropic directions projected onto null(A) with a sparse Cholesky
    /// factor of A Aᵀ ([`crate::nullspace::projector`]); any packing, O(n + nnz L) per move.
    Projected,
    /// Dense up to [`AUTO_DENSE_MAX_FORCES`] forces, else local where the wheels are
    /// verified, else projected above [`AUTO_PROJECTED_MIN_FORCES`] forces, else dense.
    Auto,
}

/// Largest polytope dimension for which moves default to isotropic directions.
pub const ISOTROPIC_MAX_DIMENSION: usize = 16;
/// `BasisKind::Auto` uses the dense basis up to this many forces.
pub const AUTO_DENSE_MAX_FORCES: usize = 500;
/// `BasisKind::Auto` uses the projected route, where the local basis does not exist, above
/// this many forces: the dense setup (full SVD, O(m n^2) time, O(n^2) memory) took 26 s and
/// 0.4 GB at 3072 forces and 134 s and 1 GB at 4560 (docs/benchmarks.md), the projected one
/// about a second. Dense moves stay cheaper (O(n) against O(n + nnz L)), so long runs below
/// the dense limit may still prefer `--basis dense`.
pub const AUTO_PROJECTED_MIN_FORCES: usize = 4000;

/// `--basis auto` on the projected route stores a dense orthonormal basis of null(A) built
/// from the projector (D projected Gaussian directions + Householder QR, no SVD) when
/// forces x dimension is at most this many entries (8 bytes each: 400 MB). Coordinate moves
/// along it cost O(n) instead of O(nnz A + nnz L), and the dense route's rounding applies.
pub const AUTO_DENSE_FROM_PROJECTOR_MAX_ENTRIES: usize = 50_000_000;

/// The projector's basis is used only when `max |A Q|` (relative to the largest entry of A)
/// is at most this; else the projected route is kept.
const DENSE_FROM_PROJECTOR_MAX_RESIDUAL: f64 = 1e-10;
/// Moves between resyncs on the projected route (each resync is one solve).
pub const PROJECTED_RESYNC_EVERY: u64 = 1000;

/// Settings of a sampling run. Defaults are documented on each field.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SampleSettings {
    /// Recorded samples per chain; with `target_ess` the minimum (the first check). Default
    /// 10000.
    pub samples_per_chain: u64,
    /// Independent chains. Default 4.
    pub chains: usize,
    /// Seed of the run. Default 1.
    pub seed: u64,
    /// Sweeps discarded at the start of each chain (a sweep is K moves, K the number of
    /// directions). Default 200.
    pub burn_in_sweeps: u64,
    /// Sweeps between recorded samples. Default 1.
    pub thin_sweeps: u64,
    /// Move kind; default isotropic for orthonormal bases of dimension at most
    /// [`ISOTROPIC_MAX_DIMENSION`], coordinate otherwise.
    pub moves: Option<MoveKind>,
    /// Histogram bins per class. Default 40.
    pub n_bins: usize,
    /// Batches per chain for standard errors. Default 20.
    pub n_batches: usize,
    /// Null-space route. Default auto.
    pub basis: BasisKind,
    /// Compute each force's exact maximum by LP when the scene has at most this many forces
    /// (histograms then span [0, f_max]). Default 400.
    pub exact_fmax_limit: usize,
    /// Histogram upper edge for every class, overriding the automatic choice (so that runs
    /// can be compared bin by bin). Default None.
    #[serde(default)]
    pub histogram_upper: Option<f64>,
    /// Local route: levels of coarse hat directions added to the wheels (radii 2, 4, 8, ...;
    /// [`crate::nullspace::multiscale`]); 0 gives wheels only. Default 8 (as many as the packing fits).
    #[serde(default = "default_coarse_levels")]
    pub coarse_levels: usize,
    /// Probability of an over-relaxed (reflected) coordinate move, in [0, 1)
    /// ([`ChainSettings::reflect`]). Default 0.
    #[serde(default)]
    pub reflect: f64,
    /// Dense route: rounding of the directions for thin polytopes ([`crate::sample::rounding`]).
    /// Default off (also for checkpoints written before the field existed).
    #[serde(default)]
    pub rounding: Rounding,
    /// Run control: stop when every ESS of [`EssReached`] is at least this, checked at
    /// [`RunState::check_points`]; `samples_per_chain` is then the minimum. Default None
    /// (exactly `samples_per_chain`).
    #[serde(default)]
    pub target_ess: Option<f64>,
    /// With `target_ess`: the most samples per chain. Default [`DEFAULT_MAX_SAMPLES`].
    #[serde(default = "default_max_samples")]
    pub max_samples_per_chain: u64,
    /// Moves per sweep, overriding K (the number of directions; for the projected route the
    /// dimension D). A sweep of D isotropic moves costs O(n D); this makes short runs of
    /// very large scenes possible. Default None.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep_moves: Option<u64>,
}

fn default_coarse_levels() -> usize {
    8
}

/// Default [`SampleSettings::max_samples_per_chain`].
pub const DEFAULT_MAX_SAMPLES: u64 = 1_000_000;

fn default_max_samples() -> u64 {
    DEFAULT_MAX_SAMPLES
}

impl Default for SampleSettings {
    fn default() -> Self {
        SampleSettings {
            samples_per_chain: 10_000,
            chains: 4,
            seed: 1,
            burn_in_sweeps: 200,
            thin_sweeps: 1,
            moves: None,
            n_bins: 40,
            n_batches: 20,
            basis: BasisKind::Auto,
            exact_fmax_limit: 400,
            histogram_upper: None,
            coarse_levels: default_coarse_levels(),
            rounding: Rounding::Off,
            reflect: 0.0,
            target_ess: None,
            max_samples_per_chain: DEFAULT_MAX_SAMPLES,
            sweep_moves: None,
        }
    }
}

impl SampleSettings {
    /// Reject settings that cannot work.
    pub fn validate(&self) -> Result<()> {
        if self.chains == 0 {
            return Err(FneError::setting("chains", "needs at least one chain"));
        }
        if self.n_bins == 0 {
            return Err(FneError::setting("bins", "needs at least one bin"));
        }
        if self.n_batches < 2 {
            return Err(FneError::setting(
                "batches",
                "needs at least 2 batches for error bars",
            ));
        }
        if self.samples_per_chain < self.n_batches as u64 {
            return Err(FneError::setting(
                "samples",
                format!(
                    "{} samples per chain is fewer than the {} batches",
                    self.samples_per_chain, self.n_batches
                ),
            ));
        }
        if let Some(h) = self.histogram_upper {
            if !(h.is_finite() && h > 0.0) {
                return Err(FneError::setting(
                    "fmax",
                    "the histogram upper edge must be positive and finite",
                ));
            }
        }
        if self.thin_sweeps == 0 {
            return Err(FneError::setting("thin", "must be at least 1 sweep"));
        }
        if !(0.0..1.0).contains(&self.reflect) {
            return Err(FneError::setting(
                "reflect",
                format!("{} is not a probability in [0, 1)", self.reflect),
            ));
        }
        if self.sweep_moves == Some(0) {
            return Err(FneError::setting("sweep-moves", "must be at least 1 move"));
        }
        if let Some(x) = self.target_ess {
            let most = self.chains as f64 * (observe::TRACE_CAP / 4) as f64;
            if !(x.is_finite() && x > 0.0) {
                return Err(FneError::setting(
                    "target-ess",
                    "must be positive and finite",
                ));
            }
            if x > most {
                return Err(FneError::setting(
                    "target-ess",
                    format!(
                        "{x} is more than {most} ({} chains x {}), the most the rule can be sure to reach: the bulk ESS is measured on traces of at most {} points per chain; use more --chains",
                        self.chains,
                        observe::TRACE_CAP / 4,
                        observe::TRACE_CAP
                    ),
                ));
            }
            if self.max_samples_per_chain < self.samples_per_chain {
                return Err(FneError::setting(
                    "max-samples",
                    format!(
                        "{} is below the minimum of {} samples per chain (--samples)",
                        self.max_samples_per_chain, self.samples_per_chain
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Moves per sweep on `setup`: `sweep_moves`, else the number of directions K.
    pub fn moves_per_sweep(&self, setup: &Setup) -> u64 {
        self.sweep_moves
            .unwrap_or(setup.polytope.n_directions() as u64)
    }
}

/// Everything computed before the chains start.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The constraint system with implicit zeros pinned.
    pub network: ForceNetwork,
    pub classes: ForceClasses,
    pub nullspace: NullSpaceSummary,
    pub interior: InteriorSummary,
    pub implicit_zeros: Vec<usize>,
    pub polytope: Polytope,
    pub chain: ChainSettings,
    /// Exact maximum of each force (LP), when computed.
    pub force_max: Option<Vec<f64>>,
    /// What rounding did ([`crate::sample::rounding`]).
    pub rounding: RoundingSummary,
    /// Seconds of rounding (QR, pilots, products), included in `setup_seconds`.
    pub rounding_seconds: f64,
    pub setup_seconds: f64,
}

/// Null-space facts reported in summaries.
#[derive(Debug, Clone, Serialize)]
pub struct NullSpaceSummary {
    /// The route used (dense, local or projected, never auto).
    pub basis: BasisKind,
    /// Why this route was chosen, and how the local basis was checked (projected: the
    /// factorisation, its time, nnz(L), refinement solves and achieved |A p|/|p|).
    pub basis_note: String,
    pub n_forces: usize,
    pub n_equations: usize,
    pub balance_rows: usize,
    pub scale_rows: usize,
    pub pinned_rows: usize,
    pub rank: usize,
    pub balance_rank: usize,
    pub dimension: usize,
    pub sigma_max: f64,
    pub rank_tol: f64,
    pub smallest_kept_sigma: f64,
    pub largest_dropped_sigma: f64,
    pub residual_basis: f64,
    pub residual_particular: f64,
    /// Local route: the wheels and the coarse hat levels appended to them
    /// ([`crate::nullspace::multiscale`]); empty for the dense route.
    pub levels: Vec<LevelSummary>,
}

/// Interior-point facts reported in summaries.
#[derive(Debug, Clone, Serialize)]
pub struct InteriorSummary {
    /// Smallest force (and distance `(h − g.f)/|g|` to an inequality row) at the start on the
    /// sampled face: the LP's max-min force t, or the start's own where no LP was needed
    /// (class-uniform solution, analytic centre).
    pub margin: f64,
    /// margin / force_unit.
    pub margin_relative: f64,
    /// Margin before implicit zeros were pinned (0 when there are any).
    pub margin_full: f64,
    pub lp_status: String,
    pub primal_residual: f64,
    pub dual_residual: f64,
    pub iterations: u32,
}

/// Prepare a network for sampling: choose the null-space route ([`BasisKind`]), find an
/// interior point, build the polytope.
pub fn prepare(net: ForceNetwork, settings: &SampleSettings) -> Result<Setup> {
    settings.validate()?;
    let t0 = Instant::now();
    let isettings = InteriorSettings::default();
    let n = net.n_forces();
    let lsettings = LocalSettings::default();
    let route = match settings.basis {
        BasisKind::Dense => Route::Dense("dense: requested".to_string()),
        BasisKind::Projected => Route::Projected("projected: requested".to_string()),
        BasisKind::Local => match wheels::wheel_basis(&net, &lsettings) {
            Ok(b) => Route::Local(b, "local: requested".to_string()),
            Err(reason) => {
                return Err(FneError::setting(
                    "basis",
                    format!("the local (wheel) basis is not available: {reason}"),
                ))
            }
        },
        BasisKind::Auto if n <= AUTO_DENSE_MAX_FORCES => {
            Route::Dense(format!("dense: auto, {n} <= {AUTO_DENSE_MAX_FORCES} forces"))
        }
        BasisKind::Auto => match wheels::wheel_basis(&net, &lsettings) {
            Ok(b) => Route::Local(
                b,
                format!(
                    "local: auto, {n} > {AUTO_DENSE_MAX_FORCES} forces and the wheels span null(A)"
                ),
            ),
            Err(reason) if n > AUTO_PROJECTED_MIN_FORCES => Route::Projected(format!(
                "projected: auto, the local basis is not available ({reason}) and {n} > {AUTO_PROJECTED_MIN_FORCES} forces"
            )),
            Err(reason) => Route::Dense(format!(
                "dense: auto, the local basis is not available ({reason})"
            )),
        },
    };
    let parts = match route {
        Route::Local(b, note) => {
            interior::check_bounded(&net, &isettings)?;
            prepare_local(net, b, note, &isettings, settings.coarse_levels)?
        }
        Route::Dense(note) => {
            // The null space first: it reports an inconsistent A f = b (e.g. a load on a
            // cluster that no wall holds) as such. The LPs see only independent rows and
            // would misreport it.
            let ns = nullspace::dense(&net, &NullSpaceSettings::default())?;
            interior::check_bounded(&net, &isettings)?;
            prepare_dense(net, note, &isettings, ns)?
        }
        Route::Projected(note) => {
            let budget = (settings.basis == BasisKind::Auto)
                .then_some(AUTO_DENSE_FROM_PROJECTOR_MAX_ENTRIES);
            prepare_projected(net, note, &isettings, budget)?
        }
    };
    finish(parts, settings, &isettings, t0)
}

/// The null-space route chosen, with the reason.
enum Route {
    Dense(String),
    Local(LocalBasis, String),
    Projected(String),
}

/// What the routes hand to [`finish`].
struct Parts {
    net: ForceNetwork,
    nullspace: NullSpaceSummary,
    interior: InteriorSummary,
    implicit_zeros: Vec<usize>,
    polytope: Polytope,
}

/// Local route: wheel basis, interior point without dense linear algebra (a class-uniform
/// solution when it is strictly positive, else the LP on the sparse reduced rows).
fn prepare_local(
    net: ForceNetwork,
    basis: LocalBasis,
    note: String,
    isettings: &InteriorSettings,
    coarse_levels: usize,
) -> Result<Parts> {
    let n = net.n_forces();
    let rows = net.rows();
    let b = net.rhs();
    let (offset, interior) = match class_uniform_interior(&net) {
        Some(x) => x,
        None => {
            let (eq, rhs) = crate::lp::start::reduced_equalities(&net);
            let ip = interior::max_min_force_with(&net, eq, rhs)?;
            if ip.margin <= isettings.margin_rtol * net.force_unit {
                return Err(FneError::setting(
                    "basis",
                    "the polytope has implicit zeros (max-min force 0), which the local route does not handle; use --basis dense",
                ));
            }
            let interior = interior_summary(&ip, ip.margin, net.force_unit);
            (ip.forces, interior)
        }
    };
    let residual_particular = rows.relative_residual(&offset, &b);
    let note = format!("{note}; span check {:?}", basis.span_check);
    let ends = wheels::endpoints(&net).map_err(|e| FneError::setting("basis", e))?;
    let (directions, levels) =
        multiscale::add_coarse_levels(basis.directions, &ends, coarse_levels);

    let nullspace = NullSpaceSummary {
        basis: BasisKind::Local,
        basis_note: note,
        n_forces: n,
        n_equations: rows.n_rows(),
        balance_rows: net.balance.n_rows(),
        scale_rows: net.scale.n_rows(),
        pinned_rows: net.pins.len(),
        rank: n - basis.dimension,
        balance_rank: basis.balance_rank,
        dimension: basis.dimension,
        sigma_max: 0.0,
        rank_tol: 0.0,
        smallest_kept_sigma: 0.0,
        largest_dropped_sigma: 0.0,
        residual_basis: basis.residual_balance.max(basis.residual_scale),
        residual_particular,
        levels,
    };
    let polytope = Polytope::new(offset, directions, net.inequalities.clone(), net.force_unit);
    Ok(Parts {
        net,
        nullspace,
        interior,
        implicit_zeros: Vec::new(),
        polytope,
    })
}

/// A class-uniform solution of `A f = b` ([`crate::lp::start::class_uniform_point`]) as an interior
/// point, when there is one and it satisfies every inequality row strictly: no LP needed.
/// The margin is the smallest force or distance `(h − g.f)/|g|` to an inequality row.
fn class_uniform_interior(net: &ForceNetwork) -> Option<(Vec<f64>, InteriorSummary)> {
    let (f, res) = crate::lp::start::class_uniform_point(net, 1e-10)?;
    let mut margin = f.iter().cloned().fold(f64::INFINITY, f64::min);
    for g in &net.inequalities {
        margin = margin.min((g.upper - g.eval(&f)) / g.norm());
    }
    if margin.is_nan() || margin <= 0.0 {
        return None;
    }
    let interior = InteriorSummary {
        margin,
        margin_relative: margin / net.force_unit,
        margin_full: margin,
        lp_status: "not needed: class-uniform solution".into(),
        primal_residual: res,
        dual_residual: 0.0,
        iterations: 0,
    };
    Some((f, interior))
}

/// Summary of an LP interior point; `margin_full` is the margin before pinning.
fn interior_summary(
    ip: &interior::InteriorPoint,
    margin_full: f64,
    force_unit: f64,
) -> InteriorSummary {
    InteriorSummary {
        margin: ip.margin,
        margin_relative: ip.margin / force_unit,
        margin_full,
        lp_status: ip.lp.status.clone(),
        primal_residual: ip.lp.primal_residual,
        dual_residual: ip.lp.dual_residual,
        iterations: ip.lp.iterations,
    }
}

/// What [`pinned_interior_point`] needs of a network with its current pins: independent
/// equality rows for the LPs and, where the route has one, an interior point found without
/// an LP (or why the attempt gave up).
struct Face {
    eq: Vec<Vec<(usize, f64)>>,
    rhs: Vec<f64>,
    start: Option<std::result::Result<interior::InteriorPoint, String>>,
}

/// An interior point with implicit zeros pinned into `net` (dense and projected routes).
/// `face` gives the [`Face`] of a network with its current pins. A point from `face` with
/// margin above `margin_rtol * force_unit` is taken as it is: a strictly positive solution
/// proves that no force vanishes identically. Otherwise the max-min-force LP decides
/// (infeasible, implicit zeros, or its point). Returns the point, the margin before pinning
/// and the implicit zeros.
fn pinned_interior_point(
    net: &mut ForceNetwork,
    isettings: &InteriorSettings,
    mut face: impl FnMut(&ForceNetwork) -> Result<Face>,
) -> Result<(interior::InteriorPoint, f64, Vec<usize>)> {
    let thin = isettings.margin_rtol * net.force_unit;
    // The given point if it is clearly interior, else the LP (with the reason appended).
    let point = |net: &ForceNetwork, f: Face| -> Result<interior::InteriorPoint> {
        let note = match f.start {
            Some(Ok(ip)) if ip.margin > thin => return Ok(ip),
            Some(Ok(ip)) => Some(format!(
                "analytic centre margin {:.1e} not above {:.0e} of the force unit",
                ip.margin / net.force_unit,
                isettings.margin_rtol
            )),
            Some(Err(reason)) => Some(reason),
            None => None,
        };
        let mut ip = interior::max_min_force_with(net, f.eq, f.rhs)?;
        if let Some(note) = note {
            ip.lp.status = format!("{} (analytic centre not used: {note})", ip.lp.status);
        }
        Ok(ip)
    };
    let f = face(net)?;
    let (eq, rhs) = (f.eq.clone(), f.rhs.clone());
    let mut ip = point(net, f)?;
    let margin_full = ip.margin;
    let mut implicit_zeros = Vec::new();
    if ip.margin <= thin {
        implicit_zeros = interior::implicit_zeros_with(net, eq, rhs, isettings)?;
        net.pins.extend(implicit_zeros.iter().cloned());
        net.pins.sort_unstable();
        net.pins.dedup();
        let f = face(net)?;
        ip = point(net, f)?;
        if ip.margin <= thin && net.pins.len() < net.n_forces() {
            return Err(FneError::Numerical {
                stage: "interior point".into(),
                detail: format!(
                    "after pinning {} implicit zeros the smallest free force is still {:.3e} (relative {:.3e}); the polytope is too thin to sample",
                    implicit_zeros.len(),
                    ip.margin,
                    ip.margin / net.force_unit
                ),
            });
        }
    }
    Ok((ip, margin_full, implicit_zeros))
}

/// The analytic centre ([`centre::analytic_centre`]) on the projector's independent rows,
/// corrected onto `A f = b`, as an interior point (the LP record says how it was found).
fn centre_point(
    net: &ForceNetwork,
    proj: &Projector,
    work: &mut ProjectionWork,
) -> std::result::Result<interior::InteriorPoint, String> {
    let t0 = Instant::now();
    let (rows, rhs, n_balance) = proj.independent_rows(net);
    let c = centre::analytic_centre(net, &rows, &rhs, n_balance, &CentreSettings::default())?;
    let mut f = c.forces;
    proj.correct(&mut f, work).map_err(|e| e.to_string())?;
    let mut margin = f64::INFINITY;
    for (i, &x) in f.iter().enumerate() {
        if !proj.is_pinned(i) {
            margin = margin.min(x);
        }
    }
    for g in &net.inequalities {
        margin = margin.min((g.upper - g.eval(&f)) / g.norm());
    }
    let residual = net.rows().relative_residual(&f, &net.rhs());
    Ok(interior::InteriorPoint {
        forces: f,
        margin,
        lp: crate::lp::LpSolution {
            status: format!(
                "not needed: analytic centre (Newton, {} iterations, decrement {:.2})",
                c.iterations, c.decrement
            ),
            x: Vec::new(),
            objective: -margin,
            objective_dual: f64::NAN,
            primal_residual: residual,
            dual_residual: c.decrement,
            iterations: c.iterations as u32,
            solve_time_s: t0.elapsed().as_secs_f64(),
        },
    })
}

/// Dense route: LP interior point (implicit zeros pinned), SVD basis.
fn prepare_dense(
    mut net: ForceNetwork,
    note: String,
    isettings: &InteriorSettings,
    ns_before_pins: nullspace::NullSpace,
) -> Result<Parts> {
    let isettings = *isettings;
    let (ip, margin_full, implicit_zeros) = pinned_interior_point(&mut net, &isettings, |n| {
        let (eq, rhs) = interior::lp_equalities(n, isettings.rank_rtol)?;
        Ok(Face {
            eq,
            rhs,
            start: None,
        })
    })?;
    let ns = if implicit_zeros.is_empty() {
        ns_before_pins
    } else {
        nullspace::dense(&net, &NullSpaceSettings::default())?
    };
    let n = net.n_forces();
    // Project the LP point onto A f = b exactly: f = f0 + V V^T (f_lp - f0).
    let mut offset = ns.particular.clone();
    let diff: Vec<f64> = ip
        .forces
        .iter()
        .zip(&ns.particular)
        .map(|(a, b)| a - b)
        .collect();
    for k in 0..ns.dimension {
        let col = ns.column(k);
        let c: f64 = col.iter().zip(&diff).map(|(a, b)| a * b).sum();
        for i in 0..n {
            offset[i] += c * col[i];
        }
    }
    for &p in &net.pins {
        offset[p] = 0.0;
    }
    let directions = Directions::from_dense(n, &ns.basis, 1e-14, &net.pins, true);
    let polytope = Polytope::new(offset, directions, net.inequalities.clone(), net.force_unit);
    let nullspace = NullSpaceSummary {
        basis: BasisKind::Dense,
        basis_note: note,
        n_forces: n,
        n_equations: ns.n_rows,
        balance_rows: net.balance.n_rows(),
        scale_rows: net.scale.n_rows(),
        pinned_rows: net.pins.len(),
        rank: ns.rank,
        balance_rank: ns.balance_rank,
        dimension: ns.dimension,
        sigma_max: ns.sigma_max,
        rank_tol: ns.rank_tol,
        smallest_kept_sigma: ns.smallest_kept_sigma,
        largest_dropped_sigma: ns.largest_dropped_sigma,
        residual_basis: ns.residual_basis,
        residual_particular: ns.residual_particular,
        levels: Vec::new(),
    };
    let interior = interior_summary(&ip, margin_full, net.force_unit);
    Ok(Parts {
        net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
    })
}

/// Projected route: sparse Cholesky projector, interior point from a class-uniform solution
/// or the LP on the projector's independent rows (implicit zeros pinned, the projector then
/// rebuilt without the pinned columns), projected onto `A f = b`.
fn prepare_projected(
    mut net: ForceNetwork,
    note: String,
    isettings: &InteriorSettings,
    dense_budget: Option<usize>,
) -> Result<Parts> {
    let psettings = ProjectorSettings::default();
    let mut proj = Projector::new(&net, &psettings)?;
    // The balance rank is reported for the network as given (as on the dense route), before
    // implicit zeros are removed as columns.
    let balance_rank = proj.balance_rank();
    let mut work = ProjectionWork::default();
    // Consistency first, as on the dense route: the LPs see only independent rows.
    let (least_norm, _) = proj.least_norm_solution(&mut work)?;
    let miss = net.rows().relative_residual(&least_norm, &net.rhs());
    if miss.is_nan() || miss > 1e-8 {
        return Err(FneError::Inconsistent(format!(
            "the closest solution of A f = b misses by {miss:.3e} (relative): the stress/scale rows contradict force balance"
        )));
    }
    // Boundedness: a positive row, or a positive combination of the rows from one solve,
    // proves it; else the LP.
    if !proj.ones_certify_bounded(&mut work)? {
        interior::check_bounded_with(&net, proj.lp_equalities(&net).0)?;
    }
    let (start, interior, implicit_zeros) = match class_uniform_interior(&net) {
        Some((f, s)) => (f, s, Vec::new()),
        None => {
            let (ip, margin_full, zeros) = pinned_interior_point(&mut net, isettings, |nw| {
                if proj.pins() != nw.pins.as_slice() {
                    proj = Projector::new(nw, &psettings)?;
                }
                let (eq, rhs) = proj.lp_equalities(nw);
                let start = Some(centre_point(nw, &proj, &mut work));
                Ok(Face { eq, rhs, start })
            })?;
            let s = interior_summary(&ip, margin_full, net.force_unit);
            (ip.forces, s, zeros)
        }
    };
    let mut offset = start;
    proj.correct(&mut offset, &mut work)?;
    // One batch of directions from a fixed stream, to report the projector's accuracy.
    let n = net.n_forces();
    let b = proj.batch_size();
    let mut test_rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x9e37_79b9_7f4a_7c15);
    let mut dirs: Vec<f64> = (0..n * b)
        .map(|_| test_rng.sample::<f64, _>(rand_distr::StandardNormal))
        .collect();
    let test = proj.project(&mut dirs, b, &mut work)?;
    let rows = net.rows();
    let r = &proj.report;
    let basis_note = format!(
        "{note}; sparse Cholesky of A Aᵀ ({} rows, AMD on the balance block, scale rows last, {}{}): nnz(A Aᵀ) {}, nnz(L) {}, {} dependent rows ({} balance), smallest kept pivot {:.2e} (tolerance {:.0e}); batches of {b}: {} solve(s) per projection, max |A p|/|p| {:.1e}",
        r.n_rows,
        if r.supernodal { "supernodal" } else { "simplicial" },
        if r.detection_pass { ", after a simplicial pass found the dependent rows" } else { "" },
        r.nnz_aat,
        r.nnz_l,
        r.dependent_rows,
        r.dependent_balance_rows,
        r.smallest_kept_pivot,
        psettings.pivot_tol,
        test.solves,
        test.residual,
    );
    let nullspace = NullSpaceSummary {
        basis: BasisKind::Projected,
        basis_note,
        n_forces: n,
        n_equations: rows.n_rows(),
        balance_rows: net.balance.n_rows(),
        scale_rows: net.scale.n_rows(),
        pinned_rows: net.pins.len(),
        rank: proj.rank(),
        balance_rank,
        dimension: proj.dimension(),
        sigma_max: 0.0,
        rank_tol: 0.0,
        smallest_kept_sigma: 0.0,
        largest_dropped_sigma: 0.0,
        residual_basis: test.residual,
        residual_particular: rows.relative_residual(&offset, &net.rhs()),
        levels: Vec::new(),
    };
    let d = proj.dimension();
    if let Some(budget) = dense_budget.filter(|&b| d > 0 && n.saturating_mul(d) <= b) {
        let (q, residual) = proj.dense_null_basis(&net, &mut work)?;
        if residual <= DENSE_FROM_PROJECTOR_MAX_RESIDUAL {
            let directions = Directions::from_dense(n, &q, 1e-14, &net.pins, true);
            let polytope =
                Polytope::new(offset, directions, net.inequalities.clone(), net.force_unit);
            let mut nullspace = nullspace;
            nullspace.basis = BasisKind::Dense;
            nullspace.basis_note = format!(
                "dense: auto, an orthonormal basis of null(A) from the sparse projector ({n} x {d} = {} MB <= {} MB: {d} projected Gaussian directions, Householder QR, |A Q| {residual:.1e}; no SVD), instead of {}",
                n * d * 8 / 1_000_000,
                budget * 8 / 1_000_000,
                nullspace.basis_note
            );
            nullspace.residual_basis = residual;
            return Ok(Parts {
                net,
                nullspace,
                interior,
                implicit_zeros,
                polytope,
            });
        }
    }
    let polytope = Polytope::projected(
        offset,
        Arc::new(proj),
        net.inequalities.clone(),
        net.force_unit,
    );
    Ok(Parts {
        net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
    })
}

/// Common tail: move kind, chain settings, exact force maxima.
fn finish(
    parts: Parts,
    settings: &SampleSettings,
    isettings: &InteriorSettings,
    t0: Instant,
) -> Result<Setup> {
    let Parts {
        net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
    } = parts;
    let n = net.n_forces();
    let dimension = nullspace.dimension;
    let isettings = *isettings;
    // Isotropic moves cost O(n D) each, coordinate moves O(nnz of one column): isotropic for
    // low-dimensional polytopes (as in the thesis's construction), coordinate above.
    // The projected route has only isotropic moves.
    let default_moves = match &polytope.source {
        DirectionSource::Projected(_) => MoveKind::Isotropic,
        DirectionSource::Columns(d) if d.orthonormal && dimension <= ISOTROPIC_MAX_DIMENSION => {
            MoveKind::Isotropic
        }
        DirectionSource::Columns(_) => MoveKind::Coordinate,
    };
    let moves = settings.moves.unwrap_or(default_moves);
    if moves == MoveKind::Isotropic && !polytope.isotropic_available() {
        return Err(FneError::setting(
            "moves",
            "isotropic moves need an orthonormal basis",
        ));
    }
    if moves == MoveKind::Coordinate && polytope.columns().is_none() {
        return Err(FneError::setting(
            "moves",
            "the projected route stores no directions: use isotropic moves",
        ));
    }
    let k = polytope.n_directions().max(1) as u64;
    let resync_every = match &polytope.source {
        DirectionSource::Projected(_) => PROJECTED_RESYNC_EVERY,
        DirectionSource::Columns(_) => (64 * k).max(1000),
    };
    let chain = ChainSettings {
        moves,
        resync_every,
        reflect: settings.reflect,
    };
    // Moves were chosen for the orthonormal basis; rounding keeps them (isotropic: W' g).
    let dense = nullspace.basis == BasisKind::Dense;
    let (polytope, rounded) = rounding::apply(polytope, settings.rounding, dense, settings.seed)?;
    let force_max = if n <= settings.exact_fmax_limit && dimension > 0 {
        let mut fm = vec![0.0; n];
        let mut pinned = vec![false; n];
        for &p in &net.pins {
            pinned[p] = true;
        }
        for i in 0..n {
            if !pinned[i] {
                let sol = interior::maximise(&net, &[(i, 1.0)], &isettings)?;
                fm[i] = sol.x[i].max(0.0);
            }
        }
        Some(fm)
    } else {
        None
    };
    Ok(Setup {
        classes: net.classes(),
        network: net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
        chain,
        force_max,
        rounding: rounded.summary,
        rounding_seconds: rounded.seconds,
        setup_seconds: t0.elapsed().as_secs_f64(),
    })
}

/// A run in progress: a contiguous range of the run's chains and their observations.
/// Serialisable as a checkpoint. A run split into shards (`first_chain` > 0 or fewer chains
/// than `settings.chains`) merges exactly with [`RunState::merge`].
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunState {
    pub settings: SampleSettings,
    pub spec: Option<HistogramSpec>,
    /// Global index of `chains[0]` in the run.
    pub first_chain: usize,
    pub chains: Vec<ChainState>,
    pub observations: Vec<ChainObservations>,
    /// Whether burn-in is complete.
    pub burned_in: bool,
    /// With a target ESS: the checks so far and the decision.
    #[serde(default)]
    pub control: RunControl,
}

/// The ESS values a target-ESS run stops on (the ones summary.json reports): the smallest
/// bulk ESS of a class mean and of a class second moment (classes whose value does not
/// fluctuate are skipped), and the slowest force's batch-means ESS. Infinite when there is
/// nothing to measure (e.g. a zero-dimensional polytope).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EssReached {
    #[serde(with = "crate::io::bits::scalar")]
    pub class_mean: f64,
    #[serde(with = "crate::io::bits::scalar")]
    pub class_second_moment: f64,
    #[serde(with = "crate::io::bits::scalar")]
    pub slowest_force: f64,
}

impl EssReached {
    /// From pooled results.
    pub fn of(classes: &[ClassResult], slowest: Option<&SlowestForce>) -> EssReached {
        let min = |it: &mut dyn Iterator<Item = f64>| {
            it.filter(|x| !x.is_nan()).fold(f64::INFINITY, f64::min)
        };
        EssReached {
            class_mean: min(&mut classes.iter().map(|c| c.mean_diag.ess_bulk)),
            class_second_moment: min(&mut classes.iter().map(|c| c.second_moment_diag.ess_bulk)),
            slowest_force: slowest.map_or(f64::INFINITY, |s| {
                if s.ess.is_nan() {
                    f64::INFINITY
                } else {
                    s.ess
                }
            }),
        }
    }

    /// The smallest of the three.
    pub fn min(&self) -> f64 {
        self.class_mean
            .min(self.class_second_moment)
            .min(self.slowest_force)
    }
}

/// One target-ESS check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EssCheck {
    pub samples_per_chain: u64,
    pub ess: EssReached,
}

/// Why a target-ESS run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// Every ESS reached the target.
    TargetReached,
    /// `max_samples_per_chain` was reached first.
    MaxSamples,
}

/// State of a target-ESS run (empty for a fixed-length run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RunControl {
    pub checks: Vec<EssCheck>,
    pub stopped: Option<StopReason>,
}

/// How the run ended, for summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct Stopping {
    /// The rule in words.
    pub rule: String,
    pub samples_per_chain: u64,
    pub target_ess: Option<f64>,
    pub max_samples_per_chain: Option<u64>,
    /// `fixed`, `target_reached` or `max_samples`.
    pub stopped_because: String,
    /// ESS of the final result (see [`EssReached`]) and its smallest value.
    pub ess_class_mean: f64,
    pub ess_class_second_moment: f64,
    pub ess_slowest_force: f64,
    pub ess_min: f64,
    /// With a target: (samples per chain, smallest ESS) at every check.
    pub checks: Vec<(u64, f64)>,
}

/// The random stream of the pilot chain that fixes the histogram ranges: the seeded stream
/// long-jumped 2^192 draws ahead, far beyond any chain's stream.
pub fn pilot_rng(seed: u64) -> rand_xoshiro::Xoshiro256PlusPlus {
    let mut rng = chain_rng(seed, 0);
    rng.long_jump();
    rng
}

/// Shard `i` of `n` of a run with `chains` chains: the global chain range it runs.
pub fn shard_range(chains: usize, i: usize, n: usize) -> Result<std::ops::Range<usize>> {
    if n == 0 || i >= n {
        return Err(FneError::setting(
            "shard",
            format!("shard {i}/{n}: need 0 <= i < n"),
        ));
    }
    if n > chains {
        return Err(FneError::setting(
            "shard",
            format!("{n} shards need at least {n} chains, the run has {chains}"),
        ));
    }
    Ok(i * chains / n..(i + 1) * chains / n)
}

impl RunState {
    /// Fresh chains 0..settings.chains at the interior point.
    pub fn new(setup: &Setup, settings: &SampleSettings) -> RunState {
        Self::new_shard(setup, settings, 0..settings.chains)
    }

    /// Fresh chains of the given global range (a shard of the run).
    pub fn new_shard(
        setup: &Setup,
        settings: &SampleSettings,
        range: std::ops::Range<usize>,
    ) -> RunState {
        RunState {
            settings: settings.clone(),
            spec: None,
            first_chain: range.start,
            chains: range
                .map(|c| setup.polytope.start_chain(chain_rng(settings.seed, c)))
                .collect(),
            observations: Vec::new(),
            burned_in: false,
            control: RunControl::default(),
        }
    }

    /// Check that a run read from a file fits `setup` (the same geometry and settings) and is
    /// internally consistent, so that continuing it cannot index out of range. The message
    /// names what does not fit.
    pub fn check_against(&self, setup: &Setup) -> std::result::Result<(), String> {
        let s = &self.settings;
        let n = setup.network.n_forces();
        // coefficients: one per stored column (none on the projected route)
        let k = setup.polytope.columns().map_or(0, |d| d.len());
        let m = setup.polytope.inequalities.len();
        if self.first_chain + self.chains.len() > s.chains {
            return Err(format!(
                "chains {}..{} are outside the run's {} chains",
                self.first_chain,
                self.first_chain + self.chains.len(),
                s.chains
            ));
        }
        for (c, ch) in self.chains.iter().enumerate() {
            if ch.a.len() != k || ch.f.len() != n || ch.slack.len() != m {
                return Err(format!(
                    "chain {c} has {} coordinates, {} forces and {} slacks; the geometry gives {k}, {n} and {m}",
                    ch.a.len(),
                    ch.f.len(),
                    ch.slack.len()
                ));
            }
            // The coordinates must mean the same directions (e.g. the same rounding).
            if k > 0 && crate::sample::rounding::coordinate_mismatch(&setup.polytope, ch) > 1e-6 {
                return Err(format!(
                    "chain {c}: its forces are not f0 + W a for this setup's directions (a different rounding?)"
                ));
            }
        }
        if !self.burned_in {
            return if self.observations.is_empty() {
                Ok(())
            } else {
                Err("observations before burn-in".into())
            };
        }
        let spec = self
            .spec
            .as_ref()
            .ok_or("no histogram specification after burn-in")?;
        let nc = setup.classes.len();
        if spec.n_forces != n
            || spec.members != setup.classes.members
            || spec.upper.len() != nc
            || spec.class_names.len() != nc
            || spec.n_bins != s.n_bins
            || spec.n_batches != s.n_batches
            || spec.trace_cap < 2
            || spec.trace_cap % 2 != 0
        {
            return Err(
                "the histogram specification does not fit the geometry and settings".into(),
            );
        }
        if self.observations.len() != self.chains.len() {
            return Err(format!(
                "{} observation sets for {} chains",
                self.observations.len(),
                self.chains.len()
            ));
        }
        let nb = spec.n_bins;
        let samples = self.samples_done();
        for (c, o) in self.observations.iter().enumerate() {
            let slots = o.samples.div_ceil(o.batch_len.max(1)) as usize;
            let traces_ok = o.trace_mean.len() == nc
                && o.trace_m2.len() == nc
                && o.trace_mean
                    .iter()
                    .chain(&o.trace_m2)
                    .all(|t| t.0.len() <= spec.trace_cap);
            let ok = o.samples == samples
                && o.batch_len.is_power_of_two()
                && o.trace_stride.is_power_of_two()
                && slots <= 2 * spec.n_batches
                && o.counts.len() == nc * nb
                && o.overflow.len() == nc
                && [&o.sum, &o.sum2, &o.max_seen, &o.min_seen]
                    .iter()
                    .all(|v| v.len() == nc)
                && o.batch_counts.len() == slots * nc * nb
                && o.batch_mean_sum.len() == slots * nc
                && o.force_batch_sum.len() == slots * n
                && o.force_sum2.len() == n
                && traces_ok;
            if !ok {
                return Err(format!(
                    "the observations of chain {c} are inconsistent (sizes or batch state)"
                ));
            }
        }
        Ok(())
    }

    /// Samples recorded per chain so far.
    pub fn samples_done(&self) -> u64 {
        self.observations.first().map_or(0, |o| o.samples)
    }

    /// Whether sampling is over: the fixed number of samples is recorded, or the target-ESS
    /// rule has stopped the run.
    pub fn is_complete(&self) -> bool {
        self.burned_in
            && match self.settings.target_ess {
                None => self.samples_done() >= self.settings.samples_per_chain,
                Some(_) => self.control.stopped.is_some(),
            }
    }

    /// With a target ESS: the samples per chain at which the rule is checked. The first check
    /// is at `samples_per_chain`; each next one a quarter later (rounded up), the last at
    /// `max_samples_per_chain`.
    pub fn check_points(settings: &SampleSettings) -> impl Iterator<Item = u64> {
        let max = settings
            .max_samples_per_chain
            .max(settings.samples_per_chain);
        let mut next = Some(settings.samples_per_chain.max(1));
        std::iter::from_fn(move || {
            let s = next?;
            next = (s < max).then(|| (s + s.div_ceil(4)).min(max));
            Some(s)
        })
    }

    /// Samples per chain at which sampling pauses next: the end of a fixed run, or the next
    /// target-ESS check.
    fn next_goal(&self) -> u64 {
        if self.settings.target_ess.is_none() {
            return self.settings.samples_per_chain;
        }
        let done = self.samples_done();
        Self::check_points(&self.settings)
            .find(|&s| s >= done && !self.control.checks.iter().any(|c| c.samples_per_chain == s))
            .unwrap_or(done)
    }

    /// Burn in all chains and fix the histogram ranges. The ranges come from a pilot chain of
    /// its own stream (the same for every shard, so shards merge exactly): the exact class
    /// maximum when known, capped at 1.5 x the largest force the pilot saw over the second
    /// half of its burn-in.
    pub fn burn_in(&mut self, setup: &Setup) -> Result<()> {
        if self.burned_in {
            return Ok(());
        }
        let k = self.settings.moves_per_sweep(setup);
        let sweeps = self.settings.burn_in_sweeps.max(2);
        let chain = setup.chain;
        let p = &setup.polytope;
        let classes = &setup.classes;
        let mut pilot = p.start_chain(pilot_rng(self.settings.seed));
        let mut states: Vec<(&mut ChainState, bool)> =
            self.chains.iter_mut().map(|c| (c, false)).collect();
        states.push((&mut pilot, true));
        let seen: Vec<Option<Vec<f64>>> = states
            .par_iter_mut()
            .map(|(c, is_pilot)| -> Result<Option<Vec<f64>>> {
                let mut s = Scratch::default();
                if !*is_pilot {
                    c.advance(p, &chain, k * self.settings.burn_in_sweeps, &mut s)?;
                    return Ok(None);
                }
                let mut mx = vec![0.0f64; classes.len()];
                for sweep in 0..sweeps {
                    c.advance(p, &chain, k, &mut s)?;
                    if 2 * sweep >= sweeps {
                        for (ci, m) in classes.members.iter().enumerate() {
                            mx[ci] = m.iter().fold(mx[ci], |a, &i| a.max(c.f[i]));
                        }
                    }
                }
                Ok(Some(mx))
            })
            .collect::<Result<Vec<_>>>()?;
        let seen = seen.into_iter().flatten().next().unwrap_or_default();
        let upper: Vec<f64> = (0..classes.len())
            .map(|ci| {
                let exact = setup.force_max.as_ref().map(|fm| {
                    classes.members[ci]
                        .iter()
                        .map(|&i| fm[i])
                        .fold(0.0, f64::max)
                });
                let seen = 1.5 * seen.get(ci).cloned().unwrap_or(0.0);
                let u = match exact {
                    Some(x) if x > 0.0 => {
                        (x * (1.0 + 1e-9)).min(if seen > 0.0 { seen } else { f64::INFINITY })
                    }
                    _ => seen,
                };
                if let Some(h) = self.settings.histogram_upper {
                    h
                } else if u > 0.0 {
                    u
                } else {
                    setup.network.force_unit
                }
            })
            .collect();
        let s = &self.settings;
        let spec = HistogramSpec {
            class_names: classes.names.clone(),
            members: classes.members.clone(),
            upper,
            n_bins: s.n_bins,
            n_batches: s.n_batches,
            trace_cap: observe::TRACE_CAP,
            n_forces: setup.network.n_forces(),
        };
        self.observations = (0..self.chains.len())
            .map(|_| ChainObservations::new(&spec))
            .collect();
        self.spec = Some(spec);
        self.burned_in = true;
        Ok(())
    }

    /// Combine complete shards of one run (any order) into the run they are parts of. The
    /// result is exactly the state an unsharded run would have: chains in global order.
    pub fn merge(mut parts: Vec<RunState>) -> Result<RunState> {
        let bad = |p: &str| FneError::setting("merge", p.to_string());
        if parts.is_empty() {
            return Err(bad("nothing to merge"));
        }
        parts.sort_by_key(|p| p.first_chain);
        let first = &parts[0];
        if first.settings.target_ess.is_some() && parts.len() > 1 {
            return Err(bad(
                "target-ESS runs stop on all chains together and cannot be sharded; run the shards with a fixed --samples",
            ));
        }
        for p in &parts {
            if p.settings != first.settings {
                return Err(bad(
                    "the runs have different settings (samples, chains, seed, ...)",
                ));
            }
            if p.spec != first.spec {
                return Err(bad("the runs have different histogram specifications"));
            }
            if !p.is_complete() {
                return Err(bad(&format!(
                    "the shard with chains from {} is not complete ({} of {} samples): finish it with --resume",
                    p.first_chain,
                    p.samples_done(),
                    p.settings.samples_per_chain
                )));
            }
        }
        let mut next = 0;
        for p in &parts {
            if p.first_chain != next {
                return Err(bad(&format!(
                    "chains {next}..{} are missing (or duplicated): every shard of the run is needed once",
                    p.first_chain
                )));
            }
            next += p.chains.len();
        }
        if next != first.settings.chains {
            return Err(bad(&format!(
                "chains {next}..{} are missing",
                first.settings.chains
            )));
        }
        let mut merged = parts.remove(0);
        for p in parts {
            merged.chains.extend(p.chains);
            merged.observations.extend(p.observations);
        }
        Ok(merged)
    }

    /// Record up to `max_samples` more samples per chain, never past the end of a fixed run
    /// or the next target-ESS check; at a check, apply the stopping rule. A complete run does
    /// nothing. The chains and the decision depend only on the samples, not on how the run is
    /// cut into calls.
    pub fn advance(&mut self, setup: &Setup, max_samples: u64) -> Result<()> {
        if self.is_complete() {
            return Ok(());
        }
        let goal = self.next_goal();
        self.record(
            setup,
            max_samples.min(goal.saturating_sub(self.samples_done())),
        )?;
        if self.settings.target_ess.is_some() && self.samples_done() == goal {
            self.check(goal)?;
        }
        Ok(())
    }

    /// The target-ESS check at `goal` samples per chain.
    fn check(&mut self, goal: u64) -> Result<()> {
        let spec = self
            .spec
            .as_ref()
            .ok_or_else(|| FneError::setting("run", "burn in first"))?;
        let (classes, slowest, _) = observe::summarise(spec, &self.observations, &[]);
        let ess = EssReached::of(&classes, slowest.as_ref());
        self.control.checks.push(EssCheck {
            samples_per_chain: goal,
            ess,
        });
        let target = self.settings.target_ess.unwrap_or(0.0);
        if ess.min() >= target {
            self.control.stopped = Some(StopReason::TargetReached);
        } else if goal >= self.settings.max_samples_per_chain {
            self.control.stopped = Some(StopReason::MaxSamples);
        }
        Ok(())
    }

    /// Record `todo` more samples per chain.
    fn record(&mut self, setup: &Setup, todo: u64) -> Result<()> {
        let spec = self
            .spec
            .as_ref()
            .ok_or_else(|| FneError::setting("run", "burn in first"))?;
        let k = self.settings.moves_per_sweep(setup);
        let moves = self.settings.thin_sweeps * k;
        let chain = setup.chain;
        let p = &setup.polytope;
        self.chains
            .par_iter_mut()
            .zip(self.observations.par_iter_mut())
            .try_for_each(|(c, o)| -> Result<()> {
                let mut s = Scratch::default();
                for _ in 0..todo {
                    c.advance(p, &chain, moves, &mut s)?;
                    o.record(spec, &c.f);
                }
                Ok(())
            })
    }

    /// Pool the observations.
    pub fn results(&self, setup: &Setup) -> Result<RunResults> {
        let spec = self
            .spec
            .as_ref()
            .ok_or_else(|| FneError::setting("run", "no samples yet"))?;
        let exact: Vec<Option<f64>> = (0..setup.classes.len())
            .map(|ci| {
                setup.force_max.as_ref().map(|fm| {
                    setup.classes.members[ci]
                        .iter()
                        .map(|&i| fm[i])
                        .fold(0.0, f64::max)
                })
            })
            .collect();
        let (classes, slowest, batches) = observe::summarise(spec, &self.observations, &exact);
        let stopping = self.stopping(&classes, slowest.as_ref());
        // invariants on the final states
        let rows = setup.network.rows();
        let b = setup.network.rhs();
        let mut max_residual: f64 = 0.0;
        let mut min_force: f64 = f64::INFINITY;
        for c in &self.chains {
            let r = rows.relative_residual(&c.f, &b);
            max_residual = max_residual.max(r);
            min_force = min_force.min(c.f.iter().cloned().fold(f64::INFINITY, f64::min));
        }
        let min_seen = classes.first().map_or(f64::NAN, |c| c.f_min_seen);
        Ok(RunResults {
            stopping,
            batches,
            classes,
            slowest_force: slowest,
            chains: self
                .chains
                .iter()
                .map(|c| ChainReport {
                    moves: c.moves,
                    zero_chords: c.zero_chords,
                    max_drift: c.max_drift,
                })
                .collect(),
            final_residual: max_residual,
            final_min_force_relative: min_force / setup.network.force_unit,
            min_force_seen_relative: min_seen / setup.network.force_unit,
        })
    }
}

impl RunState {
    /// How the run ended (see [`Stopping`]).
    fn stopping(&self, classes: &[ClassResult], slowest: Option<&SlowestForce>) -> Stopping {
        let s = &self.settings;
        let ess = EssReached::of(classes, slowest);
        let (rule, because) = match s.target_ess {
            None => (
                format!("fixed: {} samples per chain", s.samples_per_chain),
                "fixed".to_string(),
            ),
            Some(x) => (
                format!(
                    "target ESS {x}: stop at the first check where the smallest bulk ESS of the class means and second moments and the slowest force's batch-means ESS are all >= {x}; checks at {} samples per chain and then every quarter more, at most {}",
                    s.samples_per_chain, s.max_samples_per_chain
                ),
                match self.control.stopped {
                    Some(StopReason::TargetReached) => "target_reached".into(),
                    Some(StopReason::MaxSamples) => "max_samples".into(),
                    None => "not_stopped".into(),
                },
            ),
        };
        Stopping {
            rule,
            samples_per_chain: self.samples_done(),
            target_ess: s.target_ess,
            max_samples_per_chain: s.target_ess.map(|_| s.max_samples_per_chain),
            stopped_because: because,
            ess_class_mean: ess.class_mean,
            ess_class_second_moment: ess.class_second_moment,
            ess_slowest_force: ess.slowest_force,
            ess_min: ess.min(),
            checks: self
                .control
                .checks
                .iter()
                .map(|c| (c.samples_per_chain, c.ess.min()))
                .collect(),
        }
    }
}

/// Per-chain counters.
#[derive(Debug, Clone, Serialize)]
pub struct ChainReport {
    pub moves: u64,
    pub zero_chords: u64,
    /// Largest |f_incremental - f_recomputed| / force_unit at a resync.
    pub max_drift: f64,
}

/// Pooled results of a run.
#[derive(Debug, Clone, Serialize)]
pub struct RunResults {
    /// The stopping rule and the ESS reached.
    pub stopping: Stopping,
    /// The batches behind the standard errors.
    pub batches: observe::BatchReport,
    pub classes: Vec<ClassResult>,
    pub slowest_force: Option<SlowestForce>,
    pub chains: Vec<ChainReport>,
    /// max over chains of |A f - b| / |b| in the final state.
    pub final_residual: f64,
    pub final_min_force_relative: f64,
    /// Smallest recorded force / force_unit.
    pub min_force_seen_relative: f64,
}

/// Prepare and run to completion without checkpoints (library convenience); with
/// `settings.target_ess` this is the target-ESS run.
pub fn sample(
    net: ForceNetwork,
    settings: &SampleSettings,
) -> Result<(Setup, RunState, RunResults)> {
    let setup = prepare(net, settings)?;
    let mut run = RunState::new(&setup, settings);
    run.burn_in(&setup)?;
    while !run.is_complete() {
        run.advance(&setup, u64::MAX)?;
    }
    let res = run.results(&setup)?;
    Ok((setup, run, res))
}
