//! Covariance rounding (preconditioning) of the dense route's directions.
//!
//! Near a failure threshold the repulsive polytope is a thin sliver: in an orthonormal basis
//! `W` every direction crosses the thin extent, so hit-and-run takes tiny steps and the long
//! directions mix slowly. A pilot chain estimates the covariance `S` (D x D) of the
//! coefficients `a`; with `S = L L^T` the directions become `W' = W L` (dense n x D), in
//! which the polytope's covariance is about the identity. This is repeated in the rounded
//! coordinates (the pilot continues from where it stood, `a' = L^-1 a`) while the new
//! pilot's covariance is still worse conditioned than [`CONDITION_THRESHOLD`], at most
//! [`MAX_ROUNDS`] times; `W' = W L_1 L_2 ...`.
//!
//! Why the rounded chain is still exact. A move draws a line through the current point `x`
//! from a law that does not depend on `x` (a column of `W'` chosen uniformly, or `W' g` with
//! `g ~ N(0, I)`, i.e. N(0, W' W'^T) in null(A)), and jumps to a uniform point of the chord
//! `line ∩ P`. For a fixed direction `d`, the chord through `y = x + t d` is the same set as
//! the chord through `x`, so the kernel along `d` has density `1 / |chord|` both from `x` to
//! `y` and from `y` to `x`: it is symmetric, hence reversible for the uniform measure on
//! `P`, and so is any fixed mixture over `d` (antipodal symmetry of the law is not even
//! needed, since a line and its reverse are the same chord). Uniform in `a'` is uniform in
//! `f`, because `a' -> f = f0 + W' a'` is affine with constant Jacobian (`L` is
//! non-singular). Irreducibility holds because the directions span null(A). Rounding is
//! decided before any chain starts, by a pilot on its own random stream ([`rounding_rng`]):
//! the chains' kernel is fixed (not adapted during the run), so they are ordinary Markov
//! chains with the uniform invariant measure.
//!
//! Reproducibility: the pilot's stream comes from the run's seed, and every product,
//! factorisation and eigenvalue computation is sequential (`Par::Seq`), so the same input
//! and seed give the same `W'` bit for bit; checkpointed `a` (in rounded coordinates) stay
//! valid on `--resume`, which recomputes the setup.
//!
//! Cost (reported as [`RoundingReport::seconds`], part of the setup time): per pilot
//! `sweeps * D` coordinate moves of O(n) each plus the covariance O(m D^2) with `m` pilot
//! samples, then per round a Cholesky O(D^3 / 3), eigenvalues O(D^3) and `W L` O(n D^2).

use crate::error::{FneError, Result};
use crate::sampler::{chain_rng, ChainSettings, ChainState, Directions, MoveKind, Polytope, Scratch};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::diag::Diag;
use faer::{Accum, Mat, Par};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Whether to round the dense route's directions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum Rounding {
    /// Never (the default; old checkpoints have no field and mean this).
    #[default]
    Off,
    /// Round the dense route when the first pilot's covariance condition number exceeds
    /// [`CONDITION_THRESHOLD`].
    Auto,
    /// Always round the dense route (an error on the local route).
    On,
}

/// Least number of pilot sweeps (a sweep is D moves). The pilot makes
/// `max(PILOT_SWEEPS, 2 * stride)` sweeps, recording `a` every `stride = max(1, D / 8)` moves,
/// so it has at least `2 D` samples (a full-rank covariance) and about `8 * sweeps`.
pub const PILOT_SWEEPS: u64 = 200;
/// Condition number (largest / smallest eigenvalue of the pilot covariance) above which
/// `auto` rounds, and above which a rounded basis is rounded once more. Chosen from the
/// measurements in docs/benchmarks.md ("Rounding"): well-posed scenes measure below ~30,
/// near-threshold slivers above 10^4.
pub const CONDITION_THRESHOLD: f64 = 100.0;
/// Most rounding steps (each followed by a pilot in the new coordinates).
pub const MAX_ROUNDS: usize = 4;
/// Largest dimension D rounded (memory D^2 and n D, time O(n D^2)); `on` refuses above.
pub const MAX_DIMENSION: usize = 4000;
/// Ridge added to the covariance before factorising, relative to its mean eigenvalue
/// `tr S / D`; multiplied by 100 (up to 1e-4) while the Cholesky fails.
pub const RIDGE_RTOL: f64 = 1e-12;

/// What rounding did, for summary.json. Deterministic (no timings; those are in
/// [`RoundingReport::seconds`] and timing.json).
#[derive(Debug, Clone, Default, Serialize, PartialEq)]
pub struct RoundingSummary {
    pub mode: Rounding,
    /// Whether the directions were replaced by `W L`.
    pub applied: bool,
    /// Why (or why not).
    pub note: String,
    /// Whether the affine scaling at f0 came first.
    pub affine_scaling: bool,
    /// Covariance rounds done after it (0 when not applied).
    pub rounds: usize,
    /// Sweeps (of D moves) per pilot, and samples of `a` recorded per pilot.
    pub pilot_sweeps: u64,
    pub pilot_samples: usize,
    /// Condition number of the first pilot's covariance (orthonormal coordinates).
    pub condition_before: Option<f64>,
    /// Condition number of the last pilot's covariance, measured in the final rounded
    /// coordinates (None when not applied).
    pub condition_after: Option<f64>,
    /// Condition number of every pilot, in order.
    pub conditions: Vec<f64>,
}

/// A [`RoundingSummary`] and the seconds it took (pilots, factorisations, `W L`).
#[derive(Debug, Clone, Default)]
pub struct RoundingReport {
    pub summary: RoundingSummary,
    pub seconds: f64,
}

/// The pilot's random stream: the seeded stream long-jumped twice (2 x 2^192 draws), apart
/// from every chain and from the histogram pilot ([`crate::pipeline::pilot_rng`], one jump).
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

/// Sweeps per pilot for dimension `d`.
pub fn pilot_sweeps(d: usize) -> u64 {
    PILOT_SWEEPS.max(2 * stride_of(d))
}

/// How rounding proceeds; [`RoundingParams::default`] is what `--rounding` uses, the other
/// values are for measurements and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoundingParams {
    /// Start with the affine scaling at f0. Default true.
    pub affine_scaling: bool,
    /// `auto` rounds above it; covariance rounds repeat while the pilot is above it.
    /// Default [`CONDITION_THRESHOLD`].
    pub threshold: f64,
    /// Most covariance rounds. Default [`MAX_ROUNDS`].
    pub max_rounds: usize,
    /// Least covariance rounds once rounding is applied. Default 0.
    pub min_rounds: usize,
}

impl Default for RoundingParams {
    fn default() -> Self {
        RoundingParams {
            affine_scaling: true,
            threshold: CONDITION_THRESHOLD,
            max_rounds: MAX_ROUNDS,
            min_rounds: 0,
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
    let not_applied = |mut s: RoundingSummary, note: String, p: Polytope| {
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
        return not_applied(summary, "off".into(), polytope);
    }
    let refuse = |why: String| -> Result<(Polytope, RoundingReport)> {
        Err(FneError::setting("rounding", why))
    };
    if !eligible {
        if mode == Rounding::On {
            return refuse("rounding needs the dense route (use --basis dense)".into());
        }
        return not_applied(summary, "auto: not the dense route".into(), polytope);
    }
    if d < 2 {
        return not_applied(summary, format!("dimension {d}: nothing to round"), polytope);
    }
    if d > MAX_DIMENSION {
        if mode == Rounding::On {
            return refuse(format!(
                "dimension {d} is above the rounding limit {MAX_DIMENSION}"
            ));
        }
        return not_applied(
            summary,
            format!("auto: dimension {d} > {MAX_DIMENSION}"),
            polytope,
        );
    }
    let sweeps = pilot_sweeps(d);
    let stride = stride_of(d);
    summary.pilot_sweeps = sweeps;
    summary.pilot_samples = (sweeps * d as u64 / stride) as usize;

    let mut pilot = polytope.start_chain(rounding_rng(seed));
    let cov = pilot_covariance(&polytope, &mut pilot, sweeps, stride)?;
    let (mut cov, kappa) = ridged(cov)?;
    summary.condition_before = Some(kappa);
    summary.conditions.push(kappa);
    if mode == Rounding::Auto && kappa <= params.threshold {
        return not_applied(
            summary,
            format!("auto: condition number {kappa:.3e} <= {}", params.threshold),
            polytope,
        );
    }
    let n = polytope.n_forces();
    let mut wcur = dense_columns(&polytope.directions);
    let mut current = polytope.clone();
    if params.affine_scaling {
        // Affine scaling at the interior point f0 (the log barrier's Dikin ellipsoid there
        // becomes the unit ball): W_0 = F0 Q, Q an orthonormal basis of F0^-1 range(W).
        let f0 = &polytope.offset;
        let scaled = Mat::from_fn(n, d, |i, j| {
            if f0[i] > 0.0 && wcur[(i, j)] != 0.0 {
                wcur[(i, j)] / f0[i]
            } else {
                0.0
            }
        });
        let q = thin_q(scaled);
        wcur = Mat::from_fn(n, d, |i, j| f0[i] * q[(i, j)]);
        current = polytope_with(&polytope, &wcur);
        // The pilot continues in the new coordinates: F0^-1 (f - f0) = Q a'.
        pilot.a = (0..d)
            .map(|j| {
                (0..n)
                    .filter(|&i| f0[i] > 0.0)
                    .map(|i| q[(i, j)] * (pilot.f[i] - f0[i]) / f0[i])
                    .sum()
            })
            .collect();
        pilot.resync(&current);
        let (c, kappa) = ridged(pilot_covariance(&current, &mut pilot, sweeps, stride)?)?;
        summary.conditions.push(kappa);
        cov = c;
    }
    // Covariance rounds: W <- W L with S = L L^T the pilot covariance in the current
    // coordinates, while it is worse conditioned than the threshold.
    for round in 1..=params.max_rounds {
        if round > params.min_rounds && kappa_of(&summary) <= params.threshold {
            break;
        }
        let l = cholesky(&cov)?;
        let mut next = Mat::<f64>::zeros(n, d);
        matmul(next.as_mut(), Accum::Replace, wcur.as_ref(), l.as_ref(), 1.0, Par::Seq);
        wcur = next;
        current = polytope_with(&polytope, &wcur);
        // The pilot continues in the new coordinates: a' = L^-1 a.
        let mut a = Mat::from_fn(d, 1, |i, _| pilot.a[i]);
        faer::linalg::triangular_solve::solve_lower_triangular_in_place(
            l.as_ref(),
            a.as_mut(),
            Par::Seq,
        );
        pilot.a = (0..d).map(|i| a[(i, 0)]).collect();
        pilot.resync(&current);
        let (c, kappa) = ridged(pilot_covariance(&current, &mut pilot, sweeps, stride)?)?;
        summary.rounds = round;
        summary.conditions.push(kappa);
        cov = c;
    }
    summary.applied = params.affine_scaling || summary.rounds > 0;
    summary.affine_scaling = params.affine_scaling;
    summary.condition_after = summary.conditions.last().copied();
    let before = summary.condition_before.unwrap_or(f64::NAN);
    let after = summary.condition_after.unwrap_or(f64::NAN);
    summary.note = format!(
        "{}: condition number {before:.3e} -> {after:.3e} ({}{} covariance round(s))",
        if mode == Rounding::On { "on" } else { "auto" },
        if params.affine_scaling { "affine scaling and " } else { "" },
        summary.rounds
    );
    Ok((
        current,
        RoundingReport {
            summary,
            seconds: t0.elapsed().as_secs_f64(),
        },
    ))
}

/// Run the pilot `sweeps` sweeps of coordinate moves, recording `a` every `stride` moves;
/// the sample covariance (D x D) of the records.
fn pilot_covariance(
    p: &Polytope,
    state: &mut ChainState,
    sweeps: u64,
    stride: u64,
) -> Result<Mat<f64>> {
    let d = p.n_directions();
    let chain = ChainSettings {
        moves: MoveKind::Coordinate,
        resync_every: (64 * d as u64).max(1000),
    };
    let m = (sweeps * d as u64 / stride) as usize;
    let mut x = Mat::<f64>::zeros(m, d);
    let mut s = Scratch::default();
    for i in 0..m {
        state.advance(p, &chain, stride, &mut s)?;
        for (j, &aj) in state.a.iter().enumerate() {
            x[(i, j)] = aj;
        }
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
    Ok(cov)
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
    let (lo, hi) = ev
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| (lo.min(e), hi.max(e)));
    // Round-off can push the smallest eigenvalue below the ridge; it is at least the ridge.
    Ok((cov, hi / lo.max(ridge)))
}

/// Eigenvalues of a symmetric matrix (sequential).
fn eigenvalues(a: &Mat<f64>) -> Result<Vec<f64>> {
    use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
    let d = a.nrows();
    let mut s = Diag::<f64>::zeros(d);
    let req = self_adjoint_evd_scratch::<f64>(d, ComputeEigenvectors::No, Par::Seq, Default::default());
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

/// Condition number of the last pilot.
fn kappa_of(s: &RoundingSummary) -> f64 {
    s.conditions.last().copied().unwrap_or(f64::INFINITY)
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

/// Orthonormal basis (n x D, sequential Householder QR) of the columns of `a` (n >= D, full
/// column rank).
fn thin_q(mut a: Mat<f64>) -> Mat<f64> {
    use faer::linalg::householder::{
        apply_block_householder_sequence_on_the_left_in_place_scratch,
        apply_block_householder_sequence_on_the_left_in_place_with_conj,
    };
    use faer::linalg::qr::no_pivoting::factor::{
        qr_in_place, qr_in_place_scratch, recommended_block_size,
    };
    let (n, d) = (a.nrows(), a.ncols());
    let bs = recommended_block_size::<f64>(n, d);
    let mut hf = Mat::<f64>::zeros(bs, d.min(n));
    let req = qr_in_place_scratch::<f64>(n, d, bs, Par::Seq, Default::default());
    qr_in_place(
        a.as_mut(),
        hf.as_mut(),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(req)),
        Default::default(),
    );
    let mut q = Mat::<f64>::zeros(n, d);
    for i in 0..d.min(n) {
        q[(i, i)] = 1.0;
    }
    let req = apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(n, bs, d);
    apply_block_householder_sequence_on_the_left_in_place_with_conj(
        a.as_ref(),
        hf.as_ref(),
        faer::Conj::No,
        q.as_mut(),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(req)),
    );
    q
}

/// The columns of `dirs` as a dense n x K matrix.
fn dense_columns(dirs: &Directions) -> Mat<f64> {
    let mut w = Mat::<f64>::zeros(dirs.n_forces, dirs.len());
    for k in 0..dirs.len() {
        let (r, v) = dirs.column(k);
        for (&i, &x) in r.iter().zip(v) {
            w[(i as usize, k)] = x;
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_reproduces_the_matrix() {
        let a = Mat::from_fn(3, 3, |i, j| if i == j { 4.0 } else { 1.0 });
        let l = cholesky(&a).expect("chol");
        let mut p = Mat::<f64>::zeros(3, 3);
        matmul(p.as_mut(), Accum::Replace, l.as_ref(), l.transpose(), 1.0, Par::Seq);
        for i in 0..3 {
            for j in 0..3 {
                assert!((p[(i, j)] - a[(i, j)]).abs() < 1e-12);
            }
            for j in i + 1..3 {
                assert_eq!(l[(i, j)], 0.0);
            }
        }
        let ev = eigenvalues(&a).expect("evd");
        let (lo, hi) = ev.iter().fold((9.0f64, 0.0f64), |(l, h), &e| (l.min(e), h.max(e)));
        assert!((lo - 3.0).abs() < 1e-12 && (hi - 6.0).abs() < 1e-12);
    }
}
