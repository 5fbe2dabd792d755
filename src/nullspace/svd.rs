//! Sequential dense SVD (`Par::Seq`): the same bits on any number of threads.
//!
//! faer's `Mat::svd()` and `Mat::singular_values()` use its global parallelism, whose blocking
//! depends on the thread count, so their round-off (and every output built on it: the dense
//! basis, its particular solution, the threshold's vertex walk) changed with
//! `RAYON_NUM_THREADS`. Every dense SVD of fne goes through this module instead. The matrices
//! are small (the dense route is for scenes up to a few thousand forces), so the sequential
//! factorisation costs little.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::svd::{svd, svd_scratch, ComputeSvdVectors, SvdError};
use faer::{Mat, MatRef, Par};

/// Singular values (non-increasing, `min(m, n)` of them) and, when asked for, the full left
/// (`m x m`) and right (`n x n`) singular vectors of an `m x n` matrix; the vectors not asked
/// for are `0 x 0`.
#[derive(Debug, Clone)]
pub struct SeqSvd {
    /// Singular values, largest first.
    pub s: Vec<f64>,
    /// Left singular vectors (columns), `m x m`, or `0 x 0`.
    pub u: Mat<f64>,
    /// Right singular vectors (columns), `n x n`, or `0 x 0`.
    pub v: Mat<f64>,
}

/// The SVD of `a`, sequentially; `with_u` / `with_v` ask for the full singular vectors.
pub fn svd_seq(a: MatRef<'_, f64>, with_u: bool, with_v: bool) -> Result<SeqSvd, SvdError> {
    let (m, n) = a.shape();
    let k = m.min(n);
    let mut s = faer::diag::Diag::<f64>::zeros(k);
    let um = if with_u { m } else { 0 };
    let vn = if with_v { n } else { 0 };
    let mut u = Mat::<f64>::zeros(um, um);
    let mut v = Mat::<f64>::zeros(vn, vn);
    let kind = |on: bool| {
        if on {
            ComputeSvdVectors::Full
        } else {
            ComputeSvdVectors::No
        }
    };
    if k > 0 {
        let req = svd_scratch::<f64>(
            m,
            n,
            kind(with_u),
            kind(with_v),
            Par::Seq,
            Default::default(),
        );
        svd(
            a,
            s.as_mut(),
            with_u.then_some(u.as_mut()),
            with_v.then_some(v.as_mut()),
            Par::Seq,
            MemStack::new(&mut MemBuffer::new(req)),
            Default::default(),
        )?;
    } else {
        // An empty matrix: identity singular vectors, no values.
        u = Mat::identity(um, um);
        v = Mat::identity(vn, vn);
    }
    let sv = s.column_vector();
    Ok(SeqSvd {
        s: (0..k).map(|i| sv[i]).collect(),
        u,
        v,
    })
}

/// The singular values of `a`, largest first, sequentially.
pub fn singular_values_seq(a: MatRef<'_, f64>) -> Result<Vec<f64>, SvdError> {
    Ok(svd_seq(a, false, false)?.s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sequential_svd_reconstructs_the_matrix_and_agrees_with_faers() {
        let (m, n) = (37, 53);
        let a = Mat::<f64>::from_fn(m, n, |i, j| {
            ((i * 7 + j * 13) % 17) as f64 - 8.0 + 0.1 * j as f64
        });
        let d = svd_seq(a.as_ref(), true, true).unwrap();
        let mut r = Mat::<f64>::zeros(m, n);
        for k in 0..m.min(n) {
            for i in 0..m {
                for j in 0..n {
                    r[(i, j)] += d.u[(i, k)] * d.s[k] * d.v[(j, k)];
                }
            }
        }
        let err = (0..m)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .map(|(i, j)| (r[(i, j)] - a[(i, j)]).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-11, "reconstruction error {err}");
        let faer_s = a.singular_values().unwrap();
        for (x, y) in d.s.iter().zip(&faer_s) {
            assert!((x - y).abs() < 1e-11 * faer_s[0], "{x} vs {y}");
        }
        assert!(d.s.windows(2).all(|w| w[0] >= w[1]));
        assert_eq!(singular_values_seq(a.as_ref()).unwrap(), d.s);
    }
}
