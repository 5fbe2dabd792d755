//! The sparse Cholesky factor of `A Aᵀ` (unit-norm rows) with static pivoting: dependent
//! rows get their pivot replaced by 4 and are reported (see the module docs of
//! [`crate::nullspace::projector`]).

use super::numerical;
use crate::constraints::SparseRows;
use crate::error::Result;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal, CholeskySymbolicParams, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::{amd, SupernodalThreshold};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Par, Side};

/// A Cholesky factor of `M = A Aᵀ` for unit-norm rows, with static pivoting.
pub(super) struct Factor {
    /// Symbolic analysis (ordering, pattern of L).
    pub(super) symbolic: SymbolicCholesky<usize>,
    /// Numeric values of L.
    pub(super) values: Vec<f64>,
    /// Row k (of the factored rows) had its pivot replaced: dependent.
    pub(super) dependent: Vec<bool>,
    /// Smallest pivot kept (of the unit-diagonal `A Aᵀ`), 0 if none.
    pub(super) smallest_kept_pivot: f64,
    /// Whether faer chose the supernodal factorisation.
    pub(super) supernodal: bool,
    /// No pivot was replaced or tiny (meaningful for the supernodal variant).
    pub(super) clean: bool,
    /// Entries of the lower triangle of `A Aᵀ`.
    pub(super) nnz_aat: usize,
}

/// The lower triangle of `M = A Aᵀ` as CSC arrays (column pointers, row indices, values):
/// column j holds the rows i >= j that share a column of A with row j, in order.
fn gram_lower(rows: &SparseRows) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
    let n = rows.n_cols;
    let m = rows.n_rows();
    // Column access (CSC) of the rows.
    let mut col_ptr = vec![0usize; n + 1];
    for &j in &rows.cols {
        col_ptr[j + 1] += 1;
    }
    for j in 0..n {
        col_ptr[j + 1] += col_ptr[j];
    }
    let mut fill = col_ptr.clone();
    let mut col_rows = vec![0usize; rows.cols.len()];
    let mut col_vals = vec![0.0; rows.cols.len()];
    for r in 0..m {
        let (c, v) = rows.row(r);
        for (&j, &x) in c.iter().zip(v) {
            col_rows[fill[j]] = r;
            col_vals[fill[j]] = x;
            fill[j] += 1;
        }
    }
    // Lower triangle of M, column by column (column j = row j of A).
    let mut m_ptr = Vec::with_capacity(m + 1);
    m_ptr.push(0usize);
    let mut m_rows: Vec<usize> = Vec::new();
    let mut m_vals: Vec<f64> = Vec::new();
    let mut acc = vec![0.0; m];
    let mut mark = vec![usize::MAX; m];
    let mut list: Vec<usize> = Vec::new();
    for j in 0..m {
        let (c, v) = rows.row(j);
        for (&col, &ajc) in c.iter().zip(v) {
            for k in col_ptr[col]..col_ptr[col + 1] {
                let i = col_rows[k];
                if i < j {
                    continue;
                }
                if mark[i] != j {
                    mark[i] = j;
                    acc[i] = 0.0;
                    list.push(i);
                }
                acc[i] += ajc * col_vals[k];
            }
        }
        list.sort_unstable();
        for &i in &list {
            m_rows.push(i);
            m_vals.push(acc[i]);
        }
        list.clear();
        m_ptr.push(m_rows.len());
    }
    (m_ptr, m_rows, m_vals)
}

/// Elimination order of the m rows: AMD on the first `n_balance` (the balance block, from
/// the pattern `m_ptr`, `m_rows` of the lower triangle), the scale rows last in their order.
fn balance_first_order(
    m: usize,
    m_ptr: &[usize],
    m_rows: &[usize],
    n_balance: usize,
) -> Result<Vec<usize>> {
    let mut fwd: Vec<usize> = (0..m).collect();
    if n_balance > 1 {
        let mut b_ptr = vec![0usize];
        let mut b_rows = Vec::new();
        for j in 0..n_balance {
            b_rows.extend(
                m_rows[m_ptr[j]..m_ptr[j + 1]]
                    .iter()
                    .filter(|&&i| i < n_balance),
            );
            b_ptr.push(b_rows.len());
        }
        let nnz = b_rows.len();
        let pattern = SymbolicSparseColMat::new_checked(n_balance, n_balance, b_ptr, None, b_rows);
        let mut perm = vec![0usize; n_balance];
        let mut perm_inv = vec![0usize; n_balance];
        let mut mem =
            MemBuffer::try_new(amd::order_maybe_unsorted_scratch::<usize>(n_balance, nnz))
                .map_err(|_| numerical("projector (AMD ordering)", "out of memory"))?;
        amd::order_maybe_unsorted(
            &mut perm,
            &mut perm_inv,
            pattern.as_ref(),
            amd::Control::default(),
            MemStack::new(&mut mem),
        )
        .map_err(|e| numerical("projector (AMD ordering)", format!("{e:?}")))?;
        fwd[..n_balance].copy_from_slice(&perm);
    }
    Ok(fwd)
}

impl Factor {
    /// Factor `A Aᵀ` of `rows` (unit norm, the first `n_balance` of them balance rows):
    /// pivots at or below `pivot_tol` are replaced by 4 and their rows marked dependent.
    /// `threshold` chooses between the simplicial and the supernodal factorisation. A
    /// supernodal factorisation that fails is returned as not `clean` (the caller retries
    /// with the simplicial one).
    pub(super) fn new(
        rows: &SparseRows,
        n_balance: usize,
        pivot_tol: f64,
        threshold: SupernodalThreshold,
    ) -> Result<Factor> {
        let m = rows.n_rows();
        let (m_ptr, m_rows, m_vals) = gram_lower(rows);
        let nnz_aat = m_rows.len();
        // Ordering: AMD on the balance block, scale rows last.
        let fwd = balance_first_order(m, &m_ptr, &m_rows, n_balance)?;
        let mut inv = vec![0usize; m];
        for (i, &f) in fwd.iter().enumerate() {
            inv[f] = i;
        }
        let mat = SparseColMat::<usize, f64>::new(
            SymbolicSparseColMat::new_checked(m, m, m_ptr, None, m_rows),
            m_vals,
        );
        let perm = PermRef::new_checked(&fwd, &inv, m);
        let symbolic = factorize_symbolic_cholesky(
            mat.symbolic(),
            Side::Lower,
            SymmetricOrdering::Custom(perm),
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: threshold,
                ..Default::default()
            },
        )
        .map_err(|e| numerical("projector (symbolic Cholesky)", format!("{e:?}")))?;
        let mut values = Vec::new();
        values
            .try_reserve_exact(symbolic.len_val())
            .map_err(|_| numerical("projector (Cholesky)", "out of memory for the factor"))?;
        values.resize(symbolic.len_val(), 0.0);
        let supernodal = matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_));
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        let mut mem = MemBuffer::try_new(req)
            .map_err(|_| numerical("projector (Cholesky)", "out of memory"))?;
        let outcome = symbolic.factorize_numeric_llt(
            &mut values,
            mat.as_ref(),
            Side::Lower,
            LltRegularization {
                dynamic_regularization_delta: 4.0,
                dynamic_regularization_epsilon: pivot_tol,
            },
            Par::Seq,
            MemStack::new(&mut mem),
            Default::default(),
        );
        if let Err(e) = outcome {
            if supernodal {
                // Reported as not clean: the caller retries with the simplicial variant.
                return Ok(Factor {
                    symbolic,
                    values,
                    dependent: vec![false; m],
                    smallest_kept_pivot: 0.0,
                    supernodal,
                    clean: false,
                    nnz_aat,
                });
            }
            return Err(numerical("projector (Cholesky of A Aᵀ)", format!("{e:?}")));
        }
        let (dependent, smallest_kept_pivot, clean) =
            classify_pivots(&symbolic, &values, pivot_tol);
        Ok(Factor {
            symbolic,
            values,
            dependent,
            smallest_kept_pivot,
            supernodal,
            clean,
            nnz_aat,
        })
    }
}

/// From the factor's diagonal: which rows had their pivot replaced (dependent), the
/// smallest pivot kept (0 if none), and whether no pivot was replaced or tiny.
fn classify_pivots(
    symbolic: &SymbolicCholesky<usize>,
    values: &[f64],
    pivot_tol: f64,
) -> (Vec<bool>, f64, bool) {
    let m = symbolic.nrows();
    // Replaced pivots are exactly 4 (> 2); genuine ones are at most the diagonal, 1.
    let diag = factor_diagonal(symbolic, values);
    let perm_fwd: Vec<usize> = match symbolic.perm() {
        Some(p) => p.arrays().0.to_vec(),
        None => (0..m).collect(),
    };
    let mut dependent = vec![false; m];
    let mut smallest_kept_pivot = f64::INFINITY;
    let mut clean = true;
    for (k, &l) in diag.iter().enumerate() {
        let pivot = l * l;
        if pivot > 2.0 {
            dependent[perm_fwd[k]] = true;
            clean = false;
        } else {
            if pivot.is_nan() || pivot <= pivot_tol {
                clean = false;
            }
            smallest_kept_pivot = smallest_kept_pivot.min(pivot);
        }
    }
    let smallest = if smallest_kept_pivot.is_finite() {
        smallest_kept_pivot
    } else {
        0.0
    };
    (dependent, smallest, clean)
}

/// Diagonal of the Cholesky factor L, in factor (permuted) order.
fn factor_diagonal(symbolic: &SymbolicCholesky<usize>, values: &[f64]) -> Vec<f64> {
    let m = symbolic.nrows();
    let mut d = vec![0.0; m];
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            // Columns are stored with sorted rows, the diagonal first.
            let cp = s.col_ptr();
            for (k, x) in d.iter_mut().enumerate() {
                *x = values[cp[k]];
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let l = supernodal::SupernodalLltRef::<'_, usize, f64>::new(s, values);
            for sn in 0..s.n_supernodes() {
                let node = l.supernode(sn);
                let v = node.val();
                for j in 0..v.ncols() {
                    d[node.start() + j] = v[(j, j)];
                }
            }
        }
    }
    d
}
