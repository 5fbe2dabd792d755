//! Pilot runs of the rounding: coordinate hit-and-run from the pilot's own stream, the
//! ridged sample covariance of the coefficients, its eigenvalues and Cholesky factor.

use crate::error::{FneError, Result};
use crate::sample::{resync_every_for, ChainSettings, ChainState, MoveKind, Polytope, Scratch};
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};

use super::RIDGE_RTOL;

/// A ridged pilot covariance (D x D), its condition number and its eigenvalues.
pub(super) struct Covariance {
    /// The ridged covariance S + ridge.
    pub(super) matrix: Mat<f64>,
    /// Largest / smallest eigenvalue (the smallest at least the ridge).
    pub(super) condition: f64,
    /// Eigenvalues, largest first.
    pub(super) spectrum: Vec<f64>,
}

/// Run the pilot `sweeps` sweeps of coordinate moves, recording every `stride` moves: the
/// mean forces over the records and, if `want_cov`, the ridged sample covariance (D x D)
/// of `a` with its condition number, in units of a power of two near the largest deviation
/// of `a` (only its shape is used).
pub(super) fn pilot_run(
    p: &Polytope,
    state: &mut ChainState,
    sweeps: u64,
    stride: u64,
    want_cov: bool,
) -> Result<(Option<Covariance>, Vec<f64>)> {
    let d = p.n_directions();
    let chain = ChainSettings {
        moves: MoveKind::Coordinate,
        resync_every: resync_every_for(d as u64),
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
    // In units of a power of two near the largest deviation (exact, so the rounded basis
    // W L / 2^k and the coordinates 2^k L^-1 a give the same forces bit for bit): the
    // covariance of forces in any unit neither underflows nor overflows (issue 14, item 5).
    let largest = (0..d)
        .flat_map(|j| (0..m).map(move |i| (i, j)))
        .fold(0.0f64, |acc, (i, j)| acc.max(x[(i, j)].abs()));
    if largest > 0.0 && largest.is_finite() {
        let scale = 2f64.powi(-(largest.log2().round() as i32));
        for j in 0..d {
            for i in 0..m {
                x[(i, j)] *= scale;
            }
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
/// (largest / smallest eigenvalue) and the eigenvalues of the result.
fn ridged(mut cov: Mat<f64>) -> Result<Covariance> {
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
    let (lo, hi) = ev.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
        (lo.min(e), hi.max(e))
    });
    let mut spectrum = ev;
    spectrum.sort_by(|a, b| b.total_cmp(a));
    // Round-off can push the smallest eigenvalue below the ridge; it is at least the ridge.
    Ok(Covariance {
        matrix: cov,
        condition: hi / lo.max(ridge),
        spectrum,
    })
}

/// Eigenvalues of a symmetric matrix (sequential).
pub(super) fn eigenvalues(a: &Mat<f64>) -> Result<Vec<f64>> {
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
pub(super) fn cholesky(cov: &Mat<f64>) -> Result<Mat<f64>> {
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
