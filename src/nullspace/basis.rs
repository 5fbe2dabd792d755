//! The basis type shared by the null-space routes and the sampler: columns W spanning
//! null(A) in force space (sparse or dense storage), and the thin QR that orthonormalises
//! them.

use faer::{Mat, Par};
use faer::dyn_stack::{MemBuffer, MemStack};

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
        vals.iter().enumerate().filter_map(move |(j, &v)| match rows {
            Some(r) => Some((r[j] as usize, v)),
            None => (v != 0.0).then_some((j, v)),
        })
    }
}

impl Directions {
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
        if self.dense {
            Column::Dense(&self.vals[a..b])
        } else {
            Column::Sparse(&self.rows[a..b], &self.vals[a..b])
        }
    }

    /// Column k of the sparse layout as (rows, values); panics in the dense layout (use
    /// [`Self::col`]).
    pub fn column(&self, k: usize) -> (&[u32], &[f64]) {
        assert!(!self.dense, "Directions::column on dense columns");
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
            };
        }
        let mut d = Directions {
            n_forces: n,
            col_ptr: vec![0],
            rows: Vec::with_capacity(kept),
            vals: Vec::with_capacity(kept),
            orthonormal,
            dense: false,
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
        if dense == self.dense {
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
