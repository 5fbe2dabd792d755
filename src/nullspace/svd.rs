//! Sequential dense SVD (`Par::Seq`) and column-pivoted QR: the same bits on any number of
//! threads.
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

/// The column order of a column-pivoted QR of `a` (`order[j]` is the column of `a` chosen
/// j-th: the first `min(m, n)` are the pivots), sequentially like [`svd_seq`]: faer's
/// `Mat::col_piv_qr()` uses its global parallelism, and a pivot chosen among near ties could
/// change with the thread count.
pub fn col_pivots_seq(a: MatRef<'_, f64>) -> Vec<usize> {
    use faer::linalg::qr::{col_pivoting, no_pivoting};
    let (m, n) = a.shape();
    let size = m.min(n);
    let mut qr = a.to_owned();
    let block = no_pivoting::factor::recommended_block_size::<f64>(m, n);
    let mut coeff = Mat::<f64>::zeros(block, size);
    let mut fwd = vec![0usize; n];
    let mut bwd = vec![0usize; n];
    let mut mem = MemBuffer::new(col_pivoting::factor::qr_in_place_scratch::<usize, f64>(
        m,
        n,
        block,
        Par::Seq,
        Default::default(),
    ));
    col_pivoting::factor::qr_in_place(
        qr.as_mut(),
        coeff.as_mut(),
        &mut fwd,
        &mut bwd,
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    fwd
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_pivoted_qr_picks_the_largest_column_first_and_permutes_all() {
        // columns of norms 1, 5, 3, 4, 2 in three rows: the pivots are the three largest
        // (5, 4, 3: columns 1, 3, 2, each independent of the earlier ones) and the order is
        // a permutation of all five columns
        let a = Mat::<f64>::from_fn(3, 5, |i, j| match (i, j) {
            (0, 0) => 1.0,
            (1, 1) => 5.0,
            (2, 2) => 3.0,
            (0, 3) => 4.0,
            (1, 4) => 2.0,
            _ => 0.0,
        });
        let order = col_pivots_seq(a.as_ref());
        assert_eq!(&order[..3], &[1, 3, 2]);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..5).collect::<Vec<_>>());
    }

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
