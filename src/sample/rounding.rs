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

use crate::error::{FneError, Result};
use crate::nullspace::basis::{thin_q, Directions};
use crate::sample::{
    chain_rng, ChainSettings, ChainState, MoveKind, Polytope, Scratch,
};
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Whether to round the dense route's directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Rounding {
    /// Never (the default; old checkpoints have no field and mean this).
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
/// Ridge added to a pilot covariance before factorising, relative to its mean eigenvalue
/// `tr S / D`; raised (up to 1e-4) while the Cholesky fails.
pub const RIDGE_RTOL: f64 = 1e-12;

/// What rounding did, for summary.json. Deterministic (no timings; those are in
/// [`RoundingReport::seconds`] and timing.json).
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct RoundingSummary {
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
    /// Pilot runs, sweeps (of D moves) per pilot, and records per pilot (0: no pilot).
    pub pilot_runs: usize,
    pub pilot_sweeps: u64,
    pub pilot_samples: usize,
    /// Condition number of the first pilot's covariance (orthonormal coordinates).
    pub condition_before: Option<f64>,
    /// Condition number of the last pilot's covariance, in the final coordinates.
    pub condition_after: Option<f64>,
    /// Condition numbers of the pilots that estimated a covariance, in order (the mean
    /// scalings' intermediate pilots only record mean forces).
    pub conditions: Vec<f64>,
}

/// A [`RoundingSummary`] and the seconds it took (QR, pilots, factorisations, products).
#[derive(Debug, Clone, Default)]
pub struct RoundingReport {
    pub summary: RoundingSummary,
    pub seconds: f64,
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
    /// Affine scaling at f0. Default true.
    pub affine_scaling: bool,
    /// After it, this many affine scalings at the previous pilot's mean forces (each
    /// force's typical size in the ensemble), each followed by a pilot. Default
    /// [`MEAN_SCALINGS`].
    pub mean_scalings: usize,
    /// Least and most covariance rounds; between them, rounds go on while the pilot's
    /// condition number exceeds [`CONDITION_THRESHOLD`]. Default 0 and 0.
    pub min_rounds: usize,
    pub max_rounds: usize,
    /// Least sweeps per pilot. Default [`PILOT_SWEEPS`].
    pub pilot_sweeps: u64,
    /// Run the diagnostic pilots (condition numbers before and after). Default true.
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

/// [`apply`] with explicit parameters.
pub fn apply_with(
    polytope: Polytope,
    mode: Rounding,
    eligible: bool,
    seed: u64,
    params: &RoundingParams,
) -> Result<(Polytope, RoundingReport)> {
    let t0 = Instant::now();
    let d = polytope.n_directions();
    let mut summary = RoundingSummary {
        mode,
        ..Default::default()
    };
    let done = |mut s: RoundingSummary, note: String, p: Polytope| {
        s.note = note;
        Ok((
            p,
            RoundingReport {
                summary: s,
                seconds: t0.elapsed().as_secs_f64(),
            },
        ))
    };
    if mode == Rounding::Off {
        return done(summary, "off".into(), polytope);
    }
    let on = mode == Rounding::On;
    if !eligible || polytope.columns().is_none() {
        if on {
            return Err(FneError::setting(
                "rounding",
                "rounding needs the dense route (use --basis dense)",
            ));
        }
        return done(summary, "auto: not the dense route".into(), polytope);
    }
    if d < 2 {
        return done(
            summary,
            format!("dimension {d}: nothing to round"),
            polytope,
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
        );
    }
    let (x0, q0, dikin) = scaled_basis(&polytope, &polytope.offset, true)?;
    summary.dikin_condition = Some(dikin);
    if !on && dikin <= AUTO_DIKIN_THRESHOLD {
        return done(
            summary,
            format!("auto: Dikin condition number {dikin:.3e} <= {AUTO_DIKIN_THRESHOLD}"),
            polytope,
        );
    }
    let sweeps = pilot_sweeps(d, params.pilot_sweeps);
    let stride = stride_of(d);
    let want_end = params.pilots || params.max_rounds > 0;
    let mut pilot = polytope.start_chain(rounding_rng(seed));
    let mut cov = None;
    // One pilot run; its covariance (and condition number) only when `want` it.
    let run_pilot = |p: &Polytope, pilot: &mut ChainState, s: &mut RoundingSummary, want: bool| {
        let (c, mean) = pilot_run(p, pilot, sweeps, stride, want)?;
        s.pilot_runs += 1;
        s.pilot_sweeps = sweeps;
        s.pilot_samples = (sweeps * d as u64 / stride) as usize;
        let c = c.map(|(c, kappa)| {
            s.conditions.push(kappa);
            c
        });
        Ok::<_, FneError>((c, mean))
    };
    if params.pilots || (!params.affine_scaling && params.max_rounds > 0) {
        cov = run_pilot(&polytope, &mut pilot, &mut summary, true)?.0;
        summary.condition_before = summary.conditions.first().copied();
    }
    let mut current = polytope.clone();
    let mut w = crate::nullspace::basis::dense_columns(stored(&polytope)?);
    if params.affine_scaling {
        (w, current) = affine(&polytope, &x0, &q0, &mut pilot)?;
        for k in 0..=params.mean_scalings {
            let last = k == params.mean_scalings;
            if last && !want_end {
                break;
            }
            let (c, mean) = run_pilot(&current, &mut pilot, &mut summary, last)?;
            if last {
                cov = c;
                break;
            }
            let (x, q, _) = scaled_basis(&polytope, &mean, false)?;
            (w, current) = affine(&polytope, &x, &q, &mut pilot)?;
        }
    }
    for round in 1..=params.max_rounds {
        let last = summary.conditions.last().copied().unwrap_or(f64::INFINITY);
        let Some(c) = cov.as_ref() else { break };
        if round > params.min_rounds && last <= CONDITION_THRESHOLD {
            break;
        }
        let l = cholesky(c)?;
        let mut next = Mat::<f64>::zeros(w.nrows(), d);
        matmul(
            next.as_mut(),
            Accum::Replace,
            w.as_ref(),
            l.as_ref(),
            1.0,
            Par::Seq,
        );
        w = next;
        current = polytope_with(&polytope, &w);
        // The pilot continues in the new coordinates: a' = L^-1 a.
        let mut a = Mat::from_fn(d, 1, |i, _| pilot.a[i]);
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            l.as_ref(),
            a.as_mut(),
            Par::Seq,
        );
        pilot.a = (0..d).map(|i| a[(i, 0)]).collect();
        pilot.resync(&current, &mut Scratch::default())?;
        cov = run_pilot(&current, &mut pilot, &mut summary, true)?.0;
        summary.rounds = round;
    }
    summary.applied = params.affine_scaling || summary.rounds > 0;
    summary.affine_scaling = params.affine_scaling;
    if summary.applied && summary.condition_before.is_some() && summary.conditions.len() > 1 {
        summary.condition_after = summary.conditions.last().copied();
    }
    let kappa = |k: Option<f64>| k.map_or("-".to_string(), |k| format!("{k:.3e}"));
    let note = format!(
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
    );
    let out = if summary.applied { current } else { polytope };
    done(summary, note, out)
}

/// The forces at which to scale: `x`, with every free force (non-zero row of W) at least
/// the smallest positive free value (a free force at or below 0 would freeze).
fn scale_point(p: &Polytope, x: &[f64]) -> Result<Vec<f64>> {
    let d = stored(p)?;
    let mut free = vec![false; p.n_forces()];
    for &r in &d.rows {
        free[r as usize] = true;
    }
    let floor = x
        .iter()
        .zip(&free)
        .filter(|(&v, &fr)| fr && v > 0.0)
        .map(|(&v, _)| v)
        .fold(f64::INFINITY, f64::min);
    if !floor.is_finite() {
        return Err(FneError::Numerical {
            stage: "rounding".into(),
            detail: "no free force is positive at the scaling point".into(),
        });
    }
    Ok(x.iter()
        .zip(&free)
        .map(|(&v, &fr)| if fr { v.max(floor) } else { 0.0 })
        .collect())
}

/// For the scaling point `x` ([`scale_point`] applied): an orthonormal basis Q (n x D) of
/// `X^-1 range(W)`, `X = diag(x)`, and the Dikin condition number at x: largest / smallest
/// eigenvalue of `(X Q)^T (X Q)`, the squared axis ratio of the Dikin ellipsoid of the log
/// barrier at x in orthonormal coordinates (1 when x is uniform; NaN unless `kappa`).
fn scaled_basis(p: &Polytope, x: &[f64], kappa: bool) -> Result<(Vec<f64>, Mat<f64>, f64)> {
    let (n, d) = (p.n_forces(), p.n_directions());
    let x = scale_point(p, x)?;
    let w = crate::nullspace::basis::dense_columns(stored(p)?);
    let q = thin_q(Mat::from_fn(n, d, |i, j| {
        if x[i] > 0.0 {
            w[(i, j)] / x[i]
        } else {
            0.0
        }
    }));
    if !kappa {
        return Ok((x, q, f64::NAN));
    }
    let xq = Mat::from_fn(n, d, |i, j| x[i] * q[(i, j)]);
    let mut g = Mat::<f64>::zeros(d, d);
    matmul(
        g.as_mut(),
        Accum::Replace,
        xq.transpose(),
        xq.as_ref(),
        1.0,
        Par::Seq,
    );
    let ev = eigenvalues(&g)?;
    let (lo, hi) = ev.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
        (lo.min(e), hi.max(e))
    });
    Ok((x, q, hi / lo.max(hi * 1e-16)))
}

/// The Dikin condition number at the polytope's interior point f0 (see [`scaled_basis`]).
pub fn dikin_condition(p: &Polytope) -> Result<f64> {
    Ok(scaled_basis(p, &p.offset, true)?.2)
}

/// Directions `W M`, `M = W^T X Q` (D x D), for the scaling point `x` and its basis `q`
/// ([`scaled_basis`]): `X Q` projected onto range(W) again, since Q carries round-off
/// relative to the largest row of `X^-1 W` (forces of 1e-6 f_max would leave A f = b by
/// ~1e-10). `W` must be orthonormal (the dense route). The pilot's coordinates follow:
/// `X^-1 (f - f0) = Q a'`, so `a' = Q^T X^-1 (f - f0)`.
fn affine(
    p: &Polytope,
    x: &[f64],
    q: &Mat<f64>,
    pilot: &mut ChainState,
) -> Result<(Mat<f64>, Polytope)> {
    let (n, d) = (p.n_forces(), p.n_directions());
    let w = crate::nullspace::basis::dense_columns(stored(p)?);
    let xq = Mat::from_fn(n, d, |i, j| x[i] * q[(i, j)]);
    let mut m = Mat::<f64>::zeros(d, d);
    matmul(
        m.as_mut(),
        Accum::Replace,
        w.transpose(),
        xq.as_ref(),
        1.0,
        Par::Seq,
    );
    let mut wm = Mat::<f64>::zeros(n, d);
    matmul(
        wm.as_mut(),
        Accum::Replace,
        w.as_ref(),
        m.as_ref(),
        1.0,
        Par::Seq,
    );
    let current = polytope_with(p, &wm);
    let f0 = &p.offset;
    pilot.a = (0..d)
        .map(|j| {
            (0..n)
                .filter(|&i| x[i] > 0.0)
                .map(|i| q[(i, j)] * (pilot.f[i] - f0[i]) / x[i])
                .sum()
        })
        .collect();
    pilot.resync(&current, &mut Scratch::default())?;
    Ok((wm, current))
}

/// A ridged pilot covariance (D x D) and its condition number.
type Covariance = (Mat<f64>, f64);

/// Run the pilot `sweeps` sweeps of coordinate moves, recording every `stride` moves: the
/// mean forces over the records and, if `want_cov`, the ridged sample covariance (D x D)
/// of `a` with its condition number.
fn pilot_run(
    p: &Polytope,
    state: &mut ChainState,
    sweeps: u64,
    stride: u64,
    want_cov: bool,
) -> Result<(Option<Covariance>, Vec<f64>)> {
    let d = p.n_directions();
    let chain = ChainSettings {
        moves: MoveKind::Coordinate,
        resync_every: (64 * d as u64).max(1000),
        reflect: 0.0,
    };
    let m = (sweeps * d as u64 / stride) as usize;
    let mut x = Mat::<f64>::zeros(if want_cov { m } else { 0 }, d);
    let mut s = Scratch::default();
    let mut mean_f = vec![0.0; p.n_forces()];
    for i in 0..m {
        state.advance(p, &chain, stride, &mut s)?;
        if want_cov {
            for (j, &aj) in state.a.iter().enumerate() {
                x[(i, j)] = aj;
            }
        }
        for (mf, &f) in mean_f.iter_mut().zip(&state.f) {
            *mf += f;
        }
    }
    for mf in mean_f.iter_mut() {
        *mf /= m as f64;
    }
    if !want_cov {
        return Ok((None, mean_f));
    }
    for j in 0..d {
        let mean = (0..m).map(|i| x[(i, j)]).sum::<f64>() / m as f64;
        for i in 0..m {
            x[(i, j)] -= mean;
        }
    }
    let mut cov = Mat::<f64>::zeros(d, d);
    matmul(
        cov.as_mut(),
        Accum::Replace,
        x.transpose(),
        x.as_ref(),
        1.0 / (m as f64 - 1.0),
        Par::Seq,
    );
    Ok((Some(ridged(cov)?), mean_f))
}

/// Add the ridge `RIDGE_RTOL * tr S / D` to the diagonal; the condition number
/// (largest / smallest eigenvalue) of the result.
fn ridged(mut cov: Mat<f64>) -> Result<(Mat<f64>, f64)> {
    let d = cov.nrows();
    let trace: f64 = (0..d).map(|i| cov[(i, i)]).sum();
    if !(trace.is_finite() && trace > 0.0) {
        return Err(FneError::Numerical {
            stage: "rounding".into(),
            detail: format!("the pilot covariance has trace {trace:e}: the pilot did not move"),
        });
    }
    let ridge = RIDGE_RTOL * trace / d as f64;
    for i in 0..d {
        cov[(i, i)] += ridge;
    }
    let ev = eigenvalues(&cov)?;
    if std::env::var("FNE_ROUNDING_DEBUG").is_ok() {
        let mut e = ev.clone();
        e.sort_by(|a, b| b.partial_cmp(a).unwrap());
        eprintln!("eig top {:?}", &e[..e.len().min(10)]);
        eprintln!("eig bottom {:?}", &e[e.len().saturating_sub(5)..]);
    }
    let (lo, hi) = ev.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
        (lo.min(e), hi.max(e))
    });
    // Round-off can push the smallest eigenvalue below the ridge; it is at least the ridge.
    Ok((cov, hi / lo.max(ridge)))
}

/// Eigenvalues of a symmetric matrix (sequential).
fn eigenvalues(a: &Mat<f64>) -> Result<Vec<f64>> {
    use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
    let d = a.nrows();
    let mut s = Diag::<f64>::zeros(d);
    let req =
        self_adjoint_evd_scratch::<f64>(d, ComputeEigenvectors::No, Par::Seq, Default::default());
    let mut buf = MemBuffer::new(req);
    self_adjoint_evd(
        a.as_ref(),
        s.as_mut(),
        None,
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| FneError::Numerical {
        stage: "rounding".into(),
        detail: format!("eigenvalues of the pilot covariance: {e:?}"),
    })?;
    Ok((0..d).map(|i| s[i]).collect())
}

/// Lower Cholesky factor (sequential), with a growing ridge if a pivot fails.
fn cholesky(cov: &Mat<f64>) -> Result<Mat<f64>> {
    use faer::linalg::cholesky::llt::factor::{
        cholesky_in_place, cholesky_in_place_scratch, LltRegularization,
    };
    let d = cov.nrows();
    let mean = (0..d).map(|i| cov[(i, i)]).sum::<f64>() / d as f64;
    let mut extra = 0.0;
    loop {
        let mut l = cov.clone();
        for i in 0..d {
            l[(i, i)] += extra * mean;
        }
        let req = cholesky_in_place_scratch::<f64>(d, Par::Seq, Default::default());
        let mut buf = MemBuffer::new(req);
        let ok = cholesky_in_place(
            l.as_mut(),
            LltRegularization::default(),
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .is_ok();
        if ok {
            for j in 1..d {
                for i in 0..j {
                    l[(i, j)] = 0.0;
                }
            }
            return Ok(l);
        }
        extra = if extra == 0.0 { 1e-10 } else { extra * 100.0 };
        if extra > 1e-4 {
            return Err(FneError::Numerical {
                stage: "rounding".into(),
                detail: "the pilot covariance is not positive definite even with a ridge of 1e-4 of its mean eigenvalue".into(),
            });
        }
    }
}

/// `p` with its directions replaced by the dense columns of `w` (n x D).
fn polytope_with(p: &Polytope, w: &Mat<f64>) -> Polytope {
    let (n, d) = (w.nrows(), w.ncols());
    let basis: Vec<f64> = (0..d).flat_map(|j| w.col_as_slice(j).to_vec()).collect();
    Polytope::new(
        p.offset.clone(),
        Directions::from_dense(n, &basis, 0.0, &[], false),
        p.inequalities.clone(),
        p.force_unit,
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

/// The stored columns of `p` (the dense route always stores them).
fn stored(p: &Polytope) -> Result<&Directions> {
    p.columns().ok_or_else(|| {
        FneError::setting(
            "rounding",
            "rounding needs stored directions (the dense route)",
        )
    })
}


#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_reproduces_the_matrix() {
        let a = Mat::from_fn(3, 3, |i, j| if i == j { 4.0 } else { 1.0 });
        let l = cholesky(&a).expect("chol");
        let mut p = Mat::<f64>::zeros(3, 3);
        matmul(
            p.as_mut(),
            Accum::Replace,
            l.as_ref(),
            l.transpose(),
            1.0,
            Par::Seq,
        );
        for i in 0..3 {
            for j in 0..3 {
                assert!((p[(i, j)] - a[(i, j)]).abs() < 1e-12);
            }
            for j in i + 1..3 {
                assert_eq!(l[(i, j)], 0.0);
            }
        }
        let ev = eigenvalues(&a).expect("evd");
        let (lo, hi) = ev
            .iter()
            .fold((9.0f64, 0.0f64), |(l, h), &e| (l.min(e), h.max(e)));
        assert!((lo - 3.0).abs() < 1e-12 && (hi - 6.0).abs() < 1e-12);
    }
}
