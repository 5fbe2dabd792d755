//! The sampling pipeline end to end: constraint system → boundedness and interior point
//! (implicit equalities pinned) → null-space basis → polytope → chains in parallel, in
//! segments that can be checkpointed → pooled observables.
//!
//! Reproducibility: chain `c` uses stream `chain_rng(seed, c)`; chains never share state and
//! are pooled in chain order, so the same input, seed and settings give the same bytes
//! whatever the number of threads. Checkpoints store every chain bit-exactly, and segment
//! boundaries do not change the chains, so a resumed run equals an uninterrupted one.

use crate::constraints::{ForceClasses, ForceNetwork};
use crate::error::{FneError, Result};
use crate::interior::{self, InteriorSettings};
use crate::multiscale::{self, LevelSummary};
use crate::local::{self, LocalBasis, LocalSettings};
use crate::nullspace::{self, NullSpaceSettings};
use crate::observe::{self, ChainObservations, ClassResult, HistogramSpec, SlowestForce};
use crate::rounding::{self, Rounding, RoundingSummary};
use crate::sampler::{
    chain_rng, ChainSettings, ChainState, Directions, MoveKind, Polytope, Scratch,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Which null-space route to use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum BasisKind {
    /// Dense orthonormal basis from an SVD (small scenes).
    Dense,
    /// Sparse wheel basis of a triangulated packing ([`crate::local`]), 12 non-zeros per
    /// direction; coordinate moves.
    Local,
    /// Dense up to [`AUTO_DENSE_MAX_FORCES`] forces, else local where the wheels are
    /// verified, else dense (within its memory limit).
    Auto,
}

/// Largest polytope dimension for which moves default to isotropic directions.
pub const ISOTROPIC_MAX_DIMENSION: usize = 16;
/// `BasisKind::Auto` uses the dense basis up to this many forces.
pub const AUTO_DENSE_MAX_FORCES: usize = 500;

/// Settings of a sampling run. Defaults are documented on each field.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct SampleSettings {
    /// Recorded samples per chain. Default 10000.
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
    /// [`crate::multiscale`]); 0 gives wheels only. Default 8 (as many as the packing fits).
    #[serde(default = "default_coarse_levels")]
    pub coarse_levels: usize,
    /// Dense route: rounding of the directions for thin polytopes ([`crate::rounding`]).
    /// Default off (also for checkpoints written before the field existed).
    #[serde(default)]
    pub rounding: Rounding,
}

fn default_coarse_levels() -> usize {
    8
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
        Ok(())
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
    /// What rounding did ([`crate::rounding`]).
    pub rounding: RoundingSummary,
    /// Seconds of rounding (QR, pilots, products), included in `setup_seconds`.
    pub rounding_seconds: f64,
    pub setup_seconds: f64,
}

/// Null-space facts reported in summaries.
#[derive(Debug, Clone, Serialize)]
pub struct NullSpaceSummary {
    /// The route used (dense or local, never auto).
    pub basis: BasisKind,
    /// Why this route was chosen, and how the local basis was checked.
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
    /// ([`crate::multiscale`]); empty for the dense route.
    pub levels: Vec<LevelSummary>,
}

/// Interior-point facts reported in summaries.
#[derive(Debug, Clone, Serialize)]
pub struct InteriorSummary {
    /// max-min force t of the LP on the sampled face.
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
    let (local, note) = match settings.basis {
        BasisKind::Dense => (None, "dense: requested".to_string()),
        BasisKind::Local => match local::wheel_basis(&net, &lsettings) {
            Ok(b) => (Some(b), "local: requested".to_string()),
            Err(reason) => {
                return Err(FneError::setting(
                    "basis",
                    format!("the local (wheel) basis is not available: {reason}"),
                ))
            }
        },
        BasisKind::Auto if n <= AUTO_DENSE_MAX_FORCES => (
            None,
            format!("dense: auto, {n} <= {AUTO_DENSE_MAX_FORCES} forces"),
        ),
        BasisKind::Auto => match local::wheel_basis(&net, &lsettings) {
            Ok(b) => (
                Some(b),
                format!(
                    "local: auto, {n} > {AUTO_DENSE_MAX_FORCES} forces and the wheels span null(A)"
                ),
            ),
            Err(reason) => (
                None,
                format!("dense: auto, the local basis is not available ({reason})"),
            ),
        },
    };
    let parts = match local {
        Some(b) => {
            interior::check_bounded(&net, &isettings)?;
            prepare_local(net, b, note, &isettings, settings.coarse_levels)?
        }
        None => {
            // The null space first: it reports an inconsistent A f = b (e.g. a load on a
            // cluster that no wall holds) as such. The LPs see only independent rows and
            // would misreport it.
            let ns = nullspace::dense(&net, &NullSpaceSettings::default())?;
            interior::check_bounded(&net, &isettings)?;
            prepare_dense(net, note, &isettings, ns)?
        }
    };
    finish(parts, settings, &isettings, t0)
}

/// What the two routes hand to [`finish`].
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
    let (offset, interior) = match local::class_uniform_point(&net, 1e-10) {
        Some((f, res)) => {
            let margin = f.iter().cloned().fold(f64::INFINITY, f64::min);
            let interior = InteriorSummary {
                margin,
                margin_relative: margin / net.force_unit,
                margin_full: margin,
                lp_status: "not needed: class-uniform solution".into(),
                primal_residual: res,
                dual_residual: 0.0,
                iterations: 0,
            };
            (f, interior)
        }
        None => {
            let (eq, rhs) = local::reduced_equalities(&net);
            let ip = interior::max_min_force_with(&net, eq, rhs)?;
            if ip.margin <= isettings.margin_rtol * net.force_unit {
                return Err(FneError::setting(
                    "basis",
                    "the polytope has implicit zeros (max-min force 0), which the local route does not handle; use --basis dense",
                ));
            }
            let interior = InteriorSummary {
                margin: ip.margin,
                margin_relative: ip.margin / net.force_unit,
                margin_full: ip.margin,
                lp_status: ip.lp.status.clone(),
                primal_residual: ip.lp.primal_residual,
                dual_residual: ip.lp.dual_residual,
                iterations: ip.lp.iterations,
            };
            (ip.forces, interior)
        }
    };
    let residual_particular = rows.relative_residual(&offset, &b);
    let note = format!("{note}; span check {:?}", basis.span_check);
    let ends = local::endpoints(&net).map_err(|e| FneError::setting("basis", e))?;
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
    let polytope = Polytope::new(
        offset,
        directions,
        net.inequalities.clone(),
        net.force_unit,
    );
    Ok(Parts {
        net,
        nullspace,
        interior,
        implicit_zeros: Vec::new(),
        polytope,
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
    let mut ip = interior::max_min_force(&net, &isettings)?;
    let margin_full = ip.margin;
    let mut implicit_zeros = Vec::new();
    if ip.margin <= isettings.margin_rtol * net.force_unit {
        implicit_zeros = interior::implicit_zeros(&net, &isettings)?;
        net.pins.extend(implicit_zeros.iter().cloned());
        net.pins.sort_unstable();
        net.pins.dedup();
        ip = interior::max_min_force(&net, &isettings)?;
        if ip.margin <= isettings.margin_rtol * net.force_unit && net.pins.len() < net.n_forces() {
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
    let interior = InteriorSummary {
        margin: ip.margin,
        margin_relative: ip.margin / net.force_unit,
        margin_full,
        lp_status: ip.lp.status.clone(),
        primal_residual: ip.lp.primal_residual,
        dual_residual: ip.lp.dual_residual,
        iterations: ip.lp.iterations,
    };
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
    let default_moves = if polytope.directions.orthonormal && dimension <= ISOTROPIC_MAX_DIMENSION {
        MoveKind::Isotropic
    } else {
        MoveKind::Coordinate
    };
    let moves = settings.moves.unwrap_or(default_moves);
    if moves == MoveKind::Isotropic && !polytope.directions.orthonormal {
        return Err(FneError::setting(
            "moves",
            "isotropic moves need an orthonormal basis",
        ));
    }
    let k = polytope.n_directions().max(1) as u64;
    let chain = ChainSettings {
        moves,
        resync_every: (64 * k).max(1000),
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
        }
    }

    /// Samples recorded per chain so far.
    pub fn samples_done(&self) -> u64 {
        self.observations.first().map_or(0, |o| o.samples)
    }

    /// Whether every chain has all its samples.
    pub fn is_complete(&self) -> bool {
        self.burned_in && self.samples_done() >= self.settings.samples_per_chain
    }

    /// Burn in all chains and fix the histogram ranges. The ranges come from a pilot chain of
    /// its own stream (the same for every shard, so shards merge exactly): the exact class
    /// maximum when known, capped at 1.5 x the largest force the pilot saw over the second
    /// half of its burn-in.
    pub fn burn_in(&mut self, setup: &Setup) -> Result<()> {
        if self.burned_in {
            return Ok(());
        }
        let k = setup.polytope.n_directions() as u64;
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
        let batch_len = s.samples_per_chain / s.n_batches as u64;
        let spec = HistogramSpec {
            class_names: classes.names.clone(),
            members: classes.members.clone(),
            upper,
            n_bins: s.n_bins,
            n_batches: s.n_batches,
            batch_len,
            trace_stride: s.samples_per_chain.div_ceil(4000).max(1),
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

    /// Record up to `max_samples` more samples per chain.
    pub fn advance(&mut self, setup: &Setup, max_samples: u64) -> Result<()> {
        let spec = self
            .spec
            .as_ref()
            .ok_or_else(|| FneError::setting("run", "burn in first"))?;
        let todo = max_samples.min(self.settings.samples_per_chain - self.samples_done());
        let k = setup.polytope.n_directions() as u64;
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
        let (classes, slowest) = observe::summarise(spec, &self.observations, &exact);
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
    pub classes: Vec<ClassResult>,
    pub slowest_force: Option<SlowestForce>,
    pub chains: Vec<ChainReport>,
    /// max over chains of |A f - b| / |b| in the final state.
    pub final_residual: f64,
    pub final_min_force_relative: f64,
    /// Smallest recorded force / force_unit.
    pub min_force_seen_relative: f64,
}

/// Prepare and run to completion without checkpoints (library convenience).
pub fn sample(
    net: ForceNetwork,
    settings: &SampleSettings,
) -> Result<(Setup, RunState, RunResults)> {
    let setup = prepare(net, settings)?;
    let mut run = RunState::new(&setup, settings);
    run.burn_in(&setup)?;
    run.advance(&setup, settings.samples_per_chain)?;
    let res = run.results(&setup)?;
    Ok((setup, run, res))
}
