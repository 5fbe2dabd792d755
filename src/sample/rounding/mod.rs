//! Rounding (preconditioning) of the dense route's directions for badly conditioned
//! polytopes, e.g. thin slivers near a failure threshold.
//!
//! Near tau_c most forces are O(eps) and a few O(1): in the orthonormal SVD basis `W` every
//! direction crosses the thin extent, so hit-and-run takes O(eps) steps along the long
//! directions too and mixes in ~1/eps^2 moves. Two transformations of the directions
//! (both dense n x D, same span, so the ensemble is unchanged):
//!
//! 1. Affine scaling (default): `W' = X Q`, `X = diag(x)`, `Q` an orthonormal basis of
//!    `X^-1 range(W)`, first at the interior point `x = f0`, then [`MEAN_SCALINGS`] times at
//!    the mean forces of a pilot run in the previous coordinates. The Dikin ellipsoid of the
//!    log barrier `-sum log f_i` at x, `{f : |X^-1 (f - x)| <= 1, A f = b}`, becomes the unit
//!    ball: each force moves in proportion to its typical size. The first step needs no
//!    pilot; the mean scalings correct f0 where the max-min LP point misjudges a force's
//!    size (a threshold vertex, polydisperse packings).
//! 2. Covariance rounds (off by default: [`RoundingParams::max_rounds`]): a pilot estimates
//!    the covariance `S` of the coefficients, `S + ridge = L L^T`, `W <- W L`; repeated in
//!    the new coordinates (the pilot continues from where it stood, `a' = L^-1 a`).
//!
//! Every transformation is written as `W' = W M` with the orthonormal SVD basis `W` and a
//! D x D matrix `M`, so the directions stay in null(A) to round-off.
//!
//! Measured (docs/benchmarks.md, "Rounding"): affine scaling raises the ESS of the class
//! second moment 100-1000x on lattices within 1e-3 and 1e-6 of tau_c; covariance rounds from
//! 200-sweep pilots do not help there (the pilot never sees the long directions) and lose
//! up to 4x on well-conditioned scenes (the estimate's noise feeds back: directions it
//! underestimates get shorter moves and are explored less by the next pilot).
//!
//! The pilots also report a condition number (largest / smallest eigenvalue of the ridged
//! pilot covariance): `condition_before` in the orthonormal basis, `condition_after` in the
//! final coordinates. It grows with the pilot's length on slivers and is dominated by
//! estimation noise at larger D (fcc-2, D = 93, measures ~600 with nothing to round), so
//! `auto` decides by the Dikin ellipsoid instead ([`AUTO_DIKIN_THRESHOLD`]).
//!
//! Why the rounded chain is still exact. A move draws a line through the current point `x`
//! from a law that does not depend on `x` (a column of `W'` chosen uniformly, or `W' g` with
//! `g ~ N(0, I)`, i.e. N(0, W' W'^T) in null(A)), and jumps to a uniform point of the chord
//! `line ∩ P`. For a fixed direction `d`, the chord through `y = x + t d` is the same set as
//! the chord through `x`, so the kernel along `d` has density `1 / |chord|` both from `x` to
//! `y` and from `y` to `x`: it is symmetric, hence reversible for the uniform measure on
//! `P`, and so is any fixed mixture over `d` (antipodal symmetry of the law is not even
//! needed, since a line and its reverse are the same chord). Uniform in `a'` is uniform in
//! `f`, because `a' -> f = f0 + W' a'` is affine and injective (constant Jacobian).
//! Irreducibility holds because the directions span null(A). Rounding is decided before any
//! chain starts, by a pilot on its own random stream ([`rounding_rng`]): the chains' kernel
//! is fixed (not adapted during the run), so they are ordinary Markov chains with the
//! uniform invariant measure.
//!
//! Reproducibility: the pilot's stream comes from the run's seed, and every product,
//! factorisation and eigenvalue computation is sequential (`Par::Seq`), so the same input
//! and seed give the same `W'` bit for bit; checkpointed `a` (in rounded coordinates) stay
//! valid on `--resume`, which recomputes the setup.
//!
//! Cost (seconds in [`RoundingReport::seconds`], timing.json `rounding_seconds`, included in
//! the setup time): per affine scaling a QR of `X^-1 W`, two products O(n D^2) and
//! eigenvalues O(D^3); per pilot `sweeps * D` coordinate moves of O(n) and the covariance
//! O(m D^2) with `m` pilot samples; per covariance round a Cholesky O(D^3 / 3) and `W L`.

#![warn(missing_docs)]

use crate::error::{FneError, Result};
use crate::sample::{chain_rng, ChainState, Polytope, Scratch};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::time::Instant;

mod affine;
mod pilot;
#[cfg(test)]
mod tests;

pub use affine::dikin_condition;
use affine::{affine, polytope_with, scaled_basis, stored};
use pilot::{cholesky, pilot_run};

/// Whether to round the dense route's directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Rounding {
    /// Never (the serde default: old checkpoints have no field and mean this; new runs default
    /// to [`Rounding::Auto`], see `SampleSettings::default`).
    #[default]
    Off,
    /// Round the dense route when the Dikin ellipsoid at f0 is worse conditioned than
    /// [`AUTO_DIKIN_THRESHOLD`].
    Auto,
    /// Always round the dense route (an error on the local route).
    On,
}

/// Least number of pilot sweeps (a sweep is D moves). A pilot makes
/// `max(PILOT_SWEEPS, 2 * stride)` sweeps, recording `a` every `stride = max(1, D / 8)` moves,
/// so it has at least `2 D` samples (a full-rank covariance) and about `8 * sweeps`.
pub const PILOT_SWEEPS: u64 = 200;
/// `auto` rounds when the Dikin condition number ([`dikin_condition`]) exceeds this.
/// Measured (docs/benchmarks.md, "Rounding"): 1 on uniform interior points (lattices, fcc)
/// and <= 2 on snooker scenes, where rounding is about a rotation and changes nothing; 25-36
/// on the diluted and jammed packings at their own stress (2-5x ESS per CPU-second of the
/// class second moment); 7e2-9e12 within 1e-3..1e-6 of tau_c (50-1900x).
pub const AUTO_DIKIN_THRESHOLD: f64 = 10.0;
/// Affine scalings at the pilot's mean forces after the one at f0 (each with its own
/// pilot). Measured: on the jammed 256-disk packing near tau_max, where f0 (the max-min LP
/// point) misjudges the sizes of the forces that vanish at the threshold vertex, the gain in
/// ESS per CPU-second of the class <f^2> goes from 1-3x (f0 only) to 50-180x with 4; lattice
/// slivers, already well scaled at f0, stay within the run-to-run scatter.
pub const MEAN_SCALINGS: usize = 4;
/// Covariance rounds repeat while the pilot's condition number exceeds this.
pub const CONDITION_THRESHOLD: f64 = 100.0;
/// Largest dimension D rounded (memory D^2 and n D, time O(n D^2)); `on` refuses above.
pub const MAX_DIMENSION: usize = 4000;
/// Largest dimension D that `auto` rounds (the default of `fne sample`): the rounding's setup
/// is O(n D²) plus pilot runs, measured worth it on jammed packings up to D = 134
/// (docs/benchmarks.md, "Mixing options on jammed packings"); above this, `--rounding on`.
pub const AUTO_MAX_DIMENSION: usize = 1024;
/// Ridge added to a pilot covariance before factorising, relative to its mean eigenvalue
/// `tr S / D`; raised (up to 1e-4) while the Cholesky fails.
pub const RIDGE_RTOL: f64 = 1e-12;

/// What rounding did, for summary.json. Deterministic (no timings; those are in
/// [`RoundingReport::seconds`] and timing.json).
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct RoundingSummary {
    /// The mode asked for.
    pub mode: Rounding,
    /// Whether the directions were replaced.
    pub applied: bool,
    /// Why (or why not).
    pub note: String,
    /// Squared axis ratio of the Dikin ellipsoid at f0 (None when not computed).
    pub dikin_condition: Option<f64>,
    /// Whether the affine scaling at f0 was done.
    pub affine_scaling: bool,
    /// Covariance rounds done.
    pub rounds: usize,
    /// Pilot runs made (0: no pilot).
    pub pilot_runs: usize,
    /// Sweeps (of D moves) per pilot.
    pub pilot_sweeps: u64,
    /// Records per pilot.
    pub pilot_samples: usize,
    /// Condition number of the first pilot's covariance (orthonormal coordinates).
    pub condition_before: Option<f64>,
    /// Condition number of the last pilot's covariance, in the final coordinates.
    pub condition_after: Option<f64>,
    /// Condition numbers of the pilots that estimated a covariance, in order (the mean
    /// scalings' intermediate pilots only record mean forces).
    pub conditions: Vec<f64>,
}

/// A [`RoundingSummary`] and what summary.json does not carry: the seconds it took and the
/// pilots' spectra.
#[derive(Debug, Clone, Default)]
pub struct RoundingReport {
    /// What rounding did (written to summary.json).
    pub summary: RoundingSummary,
    /// Seconds for the QRs, pilots, factorisations and products (timing.json).
    pub seconds: f64,
    /// Eigenvalues of the ridged covariance of each pilot that estimated one, largest first,
    /// in the order of [`RoundingSummary::conditions`] (units of the squared coefficients over
    /// a power of two near the largest):
    /// diagnostics, e.g. for examples/rounding_bench.rs.
    pub pilot_spectra: Vec<Vec<f64>>,
}

/// The pilot's random stream: the seeded stream long-jumped twice (2 x 2^192 draws), apart
/// from every chain and from the histogram pilot ([`crate::run::pilot_rng`], one jump).
pub fn rounding_rng(seed: u64) -> Xoshiro256PlusPlus {
    let mut rng = chain_rng(seed, 0);
    rng.long_jump();
    rng.long_jump();
    rng
}

/// Moves between recorded pilot samples for dimension `d`.
fn stride_of(d: usize) -> u64 {
    (d as u64 / 8).max(1)
}

/// Sweeps per pilot for dimension `d`, at least `least`.
pub fn pilot_sweeps(d: usize, least: u64) -> u64 {
    least.max(2 * stride_of(d))
}

/// How rounding proceeds. [`RoundingParams::default`] is what `--rounding` uses; the other
/// values are for measurements (examples/rounding_bench.rs) and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoundingParams {
    /// Whether to scale affinely at f0 (default: [`RoundingParams::default`]).
    pub affine_scaling: bool,
    /// After it, this many affine scalings at the previous pilot's mean forces (each
    /// force's typical size in the ensemble), each followed by a pilot. Default
    /// [`MEAN_SCALINGS`].
    pub mean_scalings: usize,
    /// Least covariance rounds; between `min_rounds` and `max_rounds`, rounds go on while
    /// the pilot's condition number exceeds [`CONDITION_THRESHOLD`] (default:
    /// [`RoundingParams::default`]).
    pub min_rounds: usize,
    /// Most covariance rounds, at least `min_rounds`; 0 turns them off (default:
    /// [`RoundingParams::default`]).
    pub max_rounds: usize,
    /// Least sweeps per pilot; at least 1. Default [`PILOT_SWEEPS`].
    pub pilot_sweeps: u64,
    /// Whether to run the diagnostic pilots (condition numbers before and after; default:
    /// [`RoundingParams::default`]).
    pub pilots: bool,
}

impl Default for RoundingParams {
    fn default() -> Self {
        RoundingParams {
            affine_scaling: true,
            mean_scalings: MEAN_SCALINGS,
            min_rounds: 0,
            max_rounds: 0,
            pilot_sweeps: PILOT_SWEEPS,
            pilots: true,
        }
    }
}

impl RoundingParams {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        if self.min_rounds > self.max_rounds {
            return Err(FneError::setting(
                "rounding.min_rounds",
                format!(
                    "{} is more than max_rounds = {}",
                    self.min_rounds, self.max_rounds
                ),
            ));
        }
        if self.pilot_sweeps == 0 {
            return Err(FneError::setting(
                "rounding.pilot_sweeps",
                "must be at least 1 sweep",
            ));
        }
        Ok(())
    }
}

/// Round `polytope` (dense route) as `mode` says, with the default [`RoundingParams`].
/// `eligible` is false on routes that are not rounded (local); `seed` is the run's seed.
/// Returns the polytope to sample (the input when not applied) and the report.
pub fn apply(
    polytope: Polytope,
    mode: Rounding,
    eligible: bool,
    seed: u64,
) -> Result<(Polytope, RoundingReport)> {
    apply_with(polytope, mode, eligible, seed, &RoundingParams::default())
}

/// [`apply`] with explicit parameters ([`FneError::Setting`] for bad `params`).
pub fn apply_with(
    polytope: Polytope,
    mode: Rounding,
    eligible: bool,
    seed: u64,
    params: &RoundingParams,
) -> Result<(Polytope, RoundingReport)> {
    params.validate()?;
    let t0 = Instant::now();
    let d = polytope.n_directions();
    let mut summary = RoundingSummary {
        mode,
        ..Default::default()
    };
    let spectra: Vec<Vec<f64>> = Vec::new();
    let done = |mut s: RoundingSummary, note: String, p: Polytope, spectra: Vec<Vec<f64>>| {
        s.note = note;
        Ok((
            p,
            RoundingReport {
                summary: s,
                seconds: t0.elapsed().as_secs_f64(),
                pilot_spectra: spectra,
            },
        ))
    };
    if mode == Rounding::Off {
        return done(summary, "off".into(), polytope, spectra);
    }
    let on = mode == Rounding::On;
    if !eligible || polytope.columns().is_none() {
        if on {
            return Err(FneError::setting(
                "rounding",
                "rounding needs the dense route (use --basis dense)",
            ));
        }
        return done(
            summary,
            "auto: not the dense route".into(),
            polytope,
            spectra,
        );
    }
    if d < 2 {
        return done(
            summary,
            format!("dimension {d}: nothing to round"),
            polytope,
            spectra,
        );
    }
    if d > MAX_DIMENSION {
        if on {
            return Err(FneError::setting(
                "rounding",
                format!("dimension {d} is above the rounding limit {MAX_DIMENSION}"),
            ));
        }
        return done(
            summary,
            format!("auto: dimension {d} > {MAX_DIMENSION}"),
            polytope,
            spectra,
        );
    }
    if !on && d > AUTO_MAX_DIMENSION {
        return done(
            summary,
            format!("auto: dimension {d} > {AUTO_MAX_DIMENSION} (use --rounding on)"),
            polytope,
            spectra,
        );
    }
    let (x0, q0, dikin) = scaled_basis(&polytope, &polytope.offset, true)?;
    summary.dikin_condition = Some(dikin);
    if !on && dikin <= AUTO_DIKIN_THRESHOLD {
        return done(
            summary,
            format!("auto: Dikin condition number {dikin:.3e} <= {AUTO_DIKIN_THRESHOLD}"),
            polytope,
            spectra,
        );
    }
    let want_end = params.pilots || params.max_rounds > 0;
    let mut pilots = Pilots {
        chain: polytope.start_chain(rounding_rng(seed)),
        sweeps: pilot_sweeps(d, params.pilot_sweeps),
        stride: stride_of(d),
        d,
        summary,
        spectra,
    };
    let mut cov = None;
    if params.pilots || (!params.affine_scaling && params.max_rounds > 0) {
        cov = pilots.run(&polytope, true)?.0;
        pilots.summary.condition_before = pilots.summary.conditions.first().copied();
    }
    let mut current = polytope.clone();
    let mut w = crate::nullspace::basis::dense_columns(stored(&polytope)?);
    if params.affine_scaling {
        (w, current) = affine(&polytope, &x0, &q0, &mut pilots.chain)?;
        for k in 0..=params.mean_scalings {
            let last = k == params.mean_scalings;
            if last && !want_end {
                break;
            }
            let (c, mean) = pilots.run(&current, last)?;
            if last {
                cov = c;
                break;
            }
            let (x, q, _) = scaled_basis(&polytope, &mean, false)?;
            (w, current) = affine(&polytope, &x, &q, &mut pilots.chain)?;
        }
    }
    for round in 1..=params.max_rounds {
        let last = pilots
            .summary
            .conditions
            .last()
            .copied()
            .unwrap_or(f64::INFINITY);
        let Some(c) = cov.as_ref() else { break };
        if round > params.min_rounds && last <= CONDITION_THRESHOLD {
            break;
        }
        (w, current) = covariance_round(&polytope, &w, c, &mut pilots.chain)?;
        cov = pilots.run(&current, true)?.0;
        pilots.summary.rounds = round;
    }
    let Pilots {
        mut summary,
        spectra,
        ..
    } = pilots;
    summary.applied = params.affine_scaling || summary.rounds > 0;
    summary.affine_scaling = params.affine_scaling;
    if summary.applied && summary.condition_before.is_some() && summary.conditions.len() > 1 {
        summary.condition_after = summary.conditions.last().copied();
    }
    let note = applied_note(on, dikin, params, &summary);
    let out = if summary.applied { current } else { polytope };
    done(summary, note, out, spectra)
}

/// The pilot chain of the rounding and what its runs record.
struct Pilots {
    /// The pilot's state (it continues from run to run, in the current coordinates).
    chain: ChainState,
    /// Sweeps per run and moves between records.
    sweeps: u64,
    stride: u64,
    /// Dimension D of the polytope.
    d: usize,
    /// Pilot counts and condition numbers are recorded here.
    summary: RoundingSummary,
    /// Eigenvalues of each covariance estimated ([`RoundingReport::pilot_spectra`]).
    spectra: Vec<Vec<f64>>,
}

impl Pilots {
    /// One pilot run on `p`: its covariance (and condition number) only when `want` it,
    /// and the mean forces.
    fn run(&mut self, p: &Polytope, want: bool) -> Result<(Option<Mat<f64>>, Vec<f64>)> {
        let (sweeps, stride) = (self.sweeps, self.stride);
        let (c, mean) = pilot_run(p, &mut self.chain, sweeps, stride, want)?;
        let s = &mut self.summary;
        s.pilot_runs += 1;
        s.pilot_sweeps = sweeps;
        s.pilot_samples = (sweeps * self.d as u64 / stride) as usize;
        let c = c.map(|c| {
            s.conditions.push(c.condition);
            self.spectra.push(c.spectrum);
            c.matrix
        });
        Ok((c, mean))
    }
}

/// One covariance round: directions `W L` with `S = L L^T` the pilot covariance `cov`, and
/// the pilot carried into the new coordinates (`a' = L^-1 a`). Returns `W L` and the
/// polytope with these directions.
fn covariance_round(
    polytope: &Polytope,
    w: &Mat<f64>,
    cov: &Mat<f64>,
    pilot: &mut ChainState,
) -> Result<(Mat<f64>, Polytope)> {
    let d = polytope.n_directions();
    let l = cholesky(cov)?;
    let mut next = Mat::<f64>::zeros(w.nrows(), d);
    matmul(
        next.as_mut(),
        Accum::Replace,
        w.as_ref(),
        l.as_ref(),
        1.0,
        Par::Seq,
    );
    let current = polytope_with(polytope, &next);
    // The pilot continues in the new coordinates: a' = L^-1 a.
    let mut a = Mat::from_fn(d, 1, |i, _| pilot.a[i]);
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        a.as_mut(),
        Par::Seq,
    );
    pilot.a = (0..d).map(|i| a[(i, 0)]).collect();
    pilot.resync(&current, &mut Scratch::default())?;
    Ok((next, current))
}

/// The summary note of a rounding that got past the checks (`on`: mode on, else auto).
fn applied_note(
    on: bool,
    dikin: f64,
    params: &RoundingParams,
    summary: &RoundingSummary,
) -> String {
    let kappa = |k: Option<f64>| k.map_or("-".to_string(), |k| format!("{k:.3e}"));
    format!(
        "{}: Dikin condition number {dikin:.3e}; {}{} covariance round(s); pilot condition number {} -> {}",
        if on { "on" } else { "auto" },
        if params.affine_scaling {
            format!("affine scaling at f0 and {} pilot means, ", params.mean_scalings)
        } else {
            String::new()
        },
        summary.rounds,
        kappa(summary.condition_before),
        kappa(summary.condition_after),
    )
}

/// `max_i |f0 + W a - f|_i / force_unit` of a chain state against the polytope's stored
/// directions (0 on the projected route): round-off for a chain of this polytope, O(1) when
/// its coordinates belong to other directions (a checkpoint of a differently rounded setup).
pub fn coordinate_mismatch(p: &Polytope, c: &ChainState) -> f64 {
    if p.columns().is_none() || c.a.len() != p.n_directions() || c.f.len() != p.n_forces() {
        return 0.0;
    }
    p.forces_of(&c.a)
        .iter()
        .zip(&c.f)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
        / p.force_unit
}
