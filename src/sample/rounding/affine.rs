//! Affine scaling of the directions: `W' = X Q` with `Q` an orthonormal basis of
//! `X^-1 range(W)` at a scaling point `x`, and the Dikin condition number there.

use crate::error::{FneError, Result};
use crate::nullspace::basis::{thin_q, Directions};
use crate::sample::{ChainState, Polytope, Scratch};
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};

use super::pilot::eigenvalues;

/// The forces at which to scale: `x`, with every free force (non-zero row of W) at least
/// the smallest positive free value (a free force at or below 0 would freeze).
fn scale_point(p: &Polytope, x: &[f64]) -> Result<Vec<f64>> {
    let free = stored(p)?.free_rows();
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
pub(super) fn scaled_basis(
    p: &Polytope,
    x: &[f64],
    kappa: bool,
) -> Result<(Vec<f64>, Mat<f64>, f64)> {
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
pub(super) fn affine(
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

/// `p` with its directions replaced by the dense columns of `w` (n x D).
pub(super) fn polytope_with(p: &Polytope, w: &Mat<f64>) -> Polytope {
    let (n, d) = (w.nrows(), w.ncols());
    let basis: Vec<f64> = (0..d).flat_map(|j| w.col_as_slice(j).to_vec()).collect();
    Polytope::new(
        p.offset.clone(),
        Directions::from_dense(n, &basis, 0.0, &[], false),
        p.inequalities.clone(),
        p.force_unit,
    )
}

/// The stored columns of `p` (the dense route always stores them).
pub(super) fn stored(p: &Polytope) -> Result<&Directions> {
    p.columns().ok_or_else(|| {
        FneError::setting(
            "rounding",
            "rounding needs stored directions (the dense route)",
        )
    })
}
