//! The basis type shared by the null-space routes and the sampler: columns W spanning
//! null(A) in force space (sparse or dense storage), and the thin QR that orthonormalises
//! them.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::{Mat, MatRef, Par};

/// A dense basis is stored dense (contiguous columns, zeros included, no row indices) when at
/// least this fraction of its entries is kept: the moves then run over contiguous memory
/// without gathers (~4-9x faster per entry), at 8 bytes per slot instead of 12 per entry.
pub const DENSE_LAYOUT_MIN_FILL: f64 = 0.5;

/// Columns spanning null(A) in force space, in one of two layouts:
/// - sparse (CSC, `dense == false`): column k holds the entries `col_ptr[k]..col_ptr[k + 1]`
///   of `rows` and `vals`, every stored value non-zero;
/// - dense (`dense == true`): column k is `vals[k n..(k + 1) n]` with its zeros, `col_ptr[k]
///   = k n`, `rows` empty.
///
/// A dense column holds the same non-zero values at the same places as the sparse one, so
/// every computation that skips its zeros gives the same bits in both layouts.
///
/// A dense layout may lead with `n_sparse` sparse columns (the mixed basis: local wheels,
/// then a dense complement): columns `k < n_sparse` are sparse (`rows` holds their
/// `col_ptr[n_sparse]` indices), the rest dense.
#[derive(Debug, Clone, Default)]
pub struct Directions {
    /// Number of forces n (length of a column).
    pub n_forces: usize,
    /// Start of each column in `vals` (and `rows`), K + 1 entries (the last is the number of
    /// stored values).
    pub col_ptr: Vec<usize>,
    /// Force index of each stored entry (sparse layout; empty in the dense layout).
    pub rows: Vec<u32>,
    /// Value of each stored entry, in force units per unit coefficient.
    pub vals: Vec<f64>,
    /// Whether the columns are orthonormal (isotropic moves are then uniform on the sphere of
    /// null(A)).
    pub orthonormal: bool,
    /// Whether the columns are stored dense (see the type's doc).
    pub dense: bool,
    /// Dense layout only: the leading columns stored sparse (0: every column dense).
    pub n_sparse: usize,
}

/// One stored column in its layout.
#[derive(Debug, Clone, Copy)]
pub enum Column<'a> {
    /// Force indices and non-zero values.
    Sparse(&'a [u32], &'a [f64]),
    /// All n values, zeros included.
    Dense(&'a [f64]),
}

impl<'a> Column<'a> {
    /// The non-zero entries `(force, value)` in increasing force order.
    pub fn entries(self) -> impl Iterator<Item = (usize, f64)> + 'a {
        let (rows, vals) = match self {
            Column::Sparse(r, v) => (Some(r), v),
            Column::Dense(v) => (None, v),
        };
        vals.iter()
            .enumerate()
            .filter_map(move |(j, &v)| match rows {
                Some(r) => Some((r[j] as usize, v)),
                None => (v != 0.0).then_some((j, v)),
            })
    }
}

impl Directions {
    /// Append one column in the sparse layout from its (force index, value) entries.
    pub fn push_sparse_column(&mut self, entries: &[(usize, f64)]) {
        debug_assert!(!self.dense, "push_sparse_column on the dense layout");
        for &(c, x) in entries {
            self.rows.push(c as u32);
            self.vals.push(x);
        }
        self.col_ptr.push(self.rows.len());
    }

    /// Number of columns K.
    pub fn len(&self) -> usize {
        self.col_ptr.len() - 1
    }

    /// Whether there are no columns.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Column k in its layout.
    #[inline]
    pub fn col(&self, k: usize) -> Column<'_> {
        let (a, b) = (self.col_ptr[k], self.col_ptr[k + 1]);
        if self.dense && k >= self.n_sparse {
            Column::Dense(&self.vals[a..b])
        } else {
            Column::Sparse(&self.rows[a..b], &self.vals[a..b])
        }
    }

    /// Column k of the sparse layout as (rows, values); panics on a dense column (use
    /// [`Self::col`]).
    pub fn column(&self, k: usize) -> (&[u32], &[f64]) {
        assert!(
            !self.dense || k < self.n_sparse,
            "Directions::column on dense columns"
        );
        let (a, b) = (self.col_ptr[k], self.col_ptr[k + 1]);
        (&self.rows[a..b], &self.vals[a..b])
    }

    /// From a dense column-major basis (n x k), dropping entries below `drop_tol` in absolute
    /// value and zeroing the rows in `zero_rows` (pinned forces). The dense layout is used
    /// when at least [`DENSE_LAYOUT_MIN_FILL`] of the entries are kept.
    pub fn from_dense(
        n: usize,
        basis: &[f64],
        drop_tol: f64,
        zero_rows: &[usize],
        orthonormal: bool,
    ) -> Directions {
        let k = basis.len().checked_div(n).unwrap_or(0);
        let mut zero = vec![false; n];
        for &r in zero_rows {
            zero[r] = true;
        }
        let keep = |i: usize, v: f64| !zero[i] && v.abs() > drop_tol;
        let kept = (0..k * n).filter(|&j| keep(j % n, basis[j])).count();
        if kept as f64 >= DENSE_LAYOUT_MIN_FILL * (k * n) as f64 && kept > 0 {
            let vals = (0..k * n)
                .map(|j| if keep(j % n, basis[j]) { basis[j] } else { 0.0 })
                .collect();
            return Directions {
                n_forces: n,
                col_ptr: (0..=k).map(|c| c * n).collect(),
                rows: Vec::new(),
                vals,
                orthonormal,
                dense: true,
                n_sparse: 0,
            };
        }
        let mut d = Directions {
            n_forces: n,
            col_ptr: vec![0],
            rows: Vec::with_capacity(kept),
            vals: Vec::with_capacity(kept),
            orthonormal,
            dense: false,
            n_sparse: 0,
        };
        for c in 0..k {
            for i in 0..n {
                let v = basis[c * n + i];
                if keep(i, v) {
                    d.rows.push(i as u32);
                    d.vals.push(v);
                }
            }
            d.col_ptr.push(d.rows.len());
        }
        d
    }

    /// The same columns in the other layout (dense: zeros stored; sparse: only non-zeros).
    pub fn with_layout(&self, dense: bool) -> Directions {
        if dense == self.dense && self.n_sparse == 0 {
            return self.clone();
        }
        let (n, k) = (self.n_forces, self.len());
        let mut d = Directions {
            n_forces: n,
            col_ptr: vec![0],
            rows: Vec::new(),
            vals: Vec::new(),
            orthonormal: self.orthonormal,
            dense,
            n_sparse: 0,
        };
        for c in 0..k {
            if dense {
                let start = d.vals.len();
                d.vals.resize(start + n, 0.0);
                for (i, v) in self.col(c).entries() {
                    d.vals[start + i] = v;
                }
            } else {
                for (i, v) in self.col(c).entries() {
                    d.rows.push(i as u32);
                    d.vals.push(v);
                }
            }
            d.col_ptr.push(d.vals.len());
        }
        d
    }

    /// The sparse columns of `sparse` (sparse layout), then the `k` dense columns of
    /// `dense_cols` (n x k column-major, stored with their zeros): the mixed layout of the
    /// type's doc. Not orthonormal (isotropic moves need an orthonormal basis).
    pub fn sparse_then_dense(sparse: &Directions, dense_cols: &[f64]) -> Directions {
        assert!(
            !sparse.dense,
            "sparse_then_dense: the leading columns must be sparse"
        );
        let n = sparse.n_forces;
        let k = dense_cols.len().checked_div(n).unwrap_or(0);
        let mut d = Directions {
            n_forces: n,
            col_ptr: sparse.col_ptr.clone(),
            rows: sparse.rows.clone(),
            vals: sparse.vals.clone(),
            orthonormal: false,
            dense: true,
            n_sparse: sparse.len(),
        };
        for c in 0..k {
            d.vals.extend_from_slice(&dense_cols[c * n..(c + 1) * n]);
            d.col_ptr.push(d.vals.len());
        }
        d
    }

    /// Whether force `i` has a non-zero entry in some column, for every force.
    pub fn free_rows(&self) -> Vec<bool> {
        let mut free = vec![false; self.n_forces];
        for c in 0..self.len() {
            for (i, _) in self.col(c).entries() {
                free[i] = true;
            }
        }
        free
    }

    /// y += s W a. Zeros of a dense column are skipped like absent entries (bit for bit the
    /// sparse layout's result).
    pub fn add_mul(&self, a: &[f64], s: f64, y: &mut [f64]) {
        for (k, &ak) in a.iter().enumerate() {
            if ak == 0.0 {
                continue;
            }
            match self.col(k) {
                Column::Sparse(r, v) => {
                    for (&i, &x) in r.iter().zip(v) {
                        y[i as usize] += s * ak * x;
                    }
                }
                Column::Dense(v) => {
                    let c = s * ak;
                    for (yi, &x) in y.iter_mut().zip(v) {
                        *yi = if x != 0.0 { *yi + c * x } else { *yi };
                    }
                }
            }
        }
    }

    /// Total number of stored values (zeros included in the dense layout).
    pub fn nnz(&self) -> usize {
        self.vals.len()
    }
}

/// Orthonormal basis (n x D, sequential Householder QR) of the columns of `a` (n >= D, full
/// column rank).
pub fn thin_q(mut a: Mat<f64>) -> Mat<f64> {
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

/// Largest `D max|Xᵀ X - I|` for which [`cholesky_q`]'s output counts as orthonormal to
/// round-off: then `‖Xᵀ X - I‖₂ <= 0.1`, cond(X)² <= 1.23, and Cholesky QR's loss of
/// orthogonality (~ eps cond(X)²) is at round-off.
pub const CHOLESKY_QR_MAX_DEVIATION: f64 = 0.1;

/// Cholesky QR (sequential): `Q = X R⁻¹` with `Rᵀ R = Xᵀ X` (n x D, n >= D), and
/// `D max|Xᵀ X - I|`, how far X itself was from orthonormal. About 2 n D² flops at matrix
/// product speed (the Gram matrix's lower half, then a triangular product), 2-3x faster than
/// the Householder QR of [`thin_q`] for large D. Q is orthonormal to round-off only when X is
/// well conditioned (see [`CHOLESKY_QR_MAX_DEVIATION`]); None when the Gram matrix is not
/// numerically positive definite (cond(X) beyond ~1e8).
pub fn cholesky_q(x: MatRef<'_, f64>) -> Option<(Mat<f64>, f64)> {
    cholesky_q_with(x, Par::Seq)
}

/// [`cholesky_q`] with the two n x D matrix products run with `par`; the same bits for every
/// `par` (faer's products split the output, not the sums: the unit tests check it).
pub fn cholesky_q_with(x: MatRef<'_, f64>, par: Par) -> Option<(Mat<f64>, f64)> {
    use faer::linalg::cholesky::llt::factor::{
        cholesky_in_place, cholesky_in_place_scratch, LltRegularization,
    };
    use faer::linalg::matmul::triangular::{matmul, BlockStructure};
    use faer::linalg::triangular_inverse::invert_lower_triangular;
    use faer::Accum;
    let (n, d) = (x.nrows(), x.ncols());
    let mut g = Mat::<f64>::zeros(d, d);
    matmul(
        g.as_mut(),
        BlockStructure::TriangularLower,
        Accum::Replace,
        x.transpose(),
        BlockStructure::Rectangular,
        x,
        BlockStructure::Rectangular,
        1.0,
        par,
    );
    let mut deviation = 0.0f64;
    for j in 0..d {
        for i in j..d {
            let want = if i == j { 1.0 } else { 0.0 };
            deviation = deviation.max((g[(i, j)] - want).abs());
        }
    }
    if !deviation.is_finite() {
        return None;
    }
    let req = cholesky_in_place_scratch::<f64>(d, Par::Seq, Default::default());
    cholesky_in_place(
        g.as_mut(),
        LltRegularization::default(),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(req)),
        Default::default(),
    )
    .ok()?;
    for j in 0..d {
        let pivot = g[(j, j)];
        if pivot.is_nan() || pivot <= 0.0 {
            return None;
        }
        for i in 0..j {
            g[(i, j)] = 0.0;
        }
    }
    // Q = X L⁻ᵀ (G = L Lᵀ, R = Lᵀ).
    let mut linv = Mat::<f64>::zeros(d, d);
    invert_lower_triangular(linv.as_mut(), g.as_ref(), Par::Seq);
    let mut q = Mat::<f64>::zeros(n, d);
    matmul(
        q.as_mut(),
        BlockStructure::Rectangular,
        Accum::Replace,
        x,
        BlockStructure::Rectangular,
        linv.transpose(),
        BlockStructure::TriangularUpper,
        1.0,
        par,
    );
    if q.col_iter().any(|c| c.iter().any(|v| !v.is_finite())) {
        return None;
    }
    Some((q, deviation * d as f64))
}

/// The columns of `dirs` as a dense n x K matrix.
pub fn dense_columns(dirs: &Directions) -> Mat<f64> {
    let mut w = Mat::<f64>::zeros(dirs.n_forces, dirs.len());
    for k in 0..dirs.len() {
        for (i, x) in dirs.col(k).entries() {
            w[(i, k)] = x;
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random(n: usize, d: usize, seed: u64) -> Mat<f64> {
        let mut x = seed;
        Mat::from_fn(n, d, |_, _| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        })
    }

    fn orthogonality(q: &Mat<f64>) -> f64 {
        let (n, d) = (q.nrows(), q.ncols());
        let mut worst = 0.0f64;
        for a in 0..d {
            for b in 0..=a {
                let x: f64 = (0..n).map(|i| q[(i, a)] * q[(i, b)]).sum();
                worst = worst.max((x - if a == b { 1.0 } else { 0.0 }).abs());
            }
        }
        worst
    }

    #[test]
    fn cholesky_qr_twice_is_orthonormal_and_spans_the_input() {
        let x = random(300, 40, 7);
        let (q1, dev1) = cholesky_q(x.as_ref()).expect("well conditioned");
        assert!(
            dev1 > 1.0,
            "a random matrix is far from orthonormal: {dev1}"
        );
        let (q2, dev2) = cholesky_q(q1.as_ref()).expect("orthonormal to round-off");
        assert!(dev2 <= CHOLESKY_QR_MAX_DEVIATION, "{dev2}");
        assert!(orthogonality(&q2) < 1e-14, "{:e}", orthogonality(&q2));
        // the span: x - Q Qᵀ x = 0
        for j in 0..x.ncols() {
            let c: Vec<f64> = (0..q2.ncols())
                .map(|k| (0..x.nrows()).map(|i| q2[(i, k)] * x[(i, j)]).sum())
                .collect();
            for i in 0..x.nrows() {
                let r: f64 = (0..q2.ncols()).map(|k| q2[(i, k)] * c[k]).sum();
                assert!((r - x[(i, j)]).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn cholesky_qr_refuses_a_rank_deficient_matrix() {
        let mut x = random(200, 20, 9);
        for i in 0..200 {
            x[(i, 7)] = 2.0 * x[(i, 3)] - x[(i, 11)];
        }
        match cholesky_q(x.as_ref()) {
            None => {}
            // a pivot may survive round-off: then Q is not orthonormal and a second pass
            // sees it
            Some((q, _)) => {
                let second = cholesky_q(q.as_ref());
                assert!(
                    second.is_none_or(|(_, dev)| dev > CHOLESKY_QR_MAX_DEVIATION),
                    "a rank-deficient matrix passed"
                );
            }
        }
    }

    #[test]
    fn cholesky_qr_gives_the_same_bits_on_any_number_of_threads() {
        // Large enough for faer to split the products between threads.
        let x = random(3000, 400, 11);
        let bits = |q: &Mat<f64>| {
            (0..q.ncols())
                .flat_map(|j| q.col(j).iter().map(|v| v.to_bits()).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        let (seq, dev) = cholesky_q_with(x.as_ref(), Par::Seq).unwrap();
        for threads in [2, 3, 4] {
            let (par, dev_par) = cholesky_q_with(x.as_ref(), Par::rayon(threads)).unwrap();
            assert_eq!(dev.to_bits(), dev_par.to_bits(), "{threads} threads");
            assert!(bits(&seq) == bits(&par), "{threads} threads: Q differs");
        }
    }
}
