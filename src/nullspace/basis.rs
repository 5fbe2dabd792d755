//! The basis type shared by the null-space routes and the sampler: columns W spanning
//! null(A) in force space (sparse storage), and the thin QR that orthonormalises them.

use faer::{Mat, Par};
use faer::dyn_stack::{MemBuffer, MemStack};

/// Sparse columns spanning null(A) in force space (CSC: column k holds the entries
/// `col_ptr[k]..col_ptr[k + 1]` of `rows` and `vals`).
#[derive(Debug, Clone, Default)]
pub struct Directions {
    /// Number of forces n (length of a column).
    pub n_forces: usize,
    /// Start of each column in `rows`/`vals`, K + 1 entries (the last is the nnz).
    pub col_ptr: Vec<usize>,
    /// Force index of each stored entry.
    pub rows: Vec<u32>,
    /// Value of each stored entry, in force units per unit coefficient.
    pub vals: Vec<f64>,
    /// Whether the columns are orthonormal (isotropic moves are then uniform on the sphere of
    /// null(A)).
    pub orthonormal: bool,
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

    /// Column k as (rows, values).
    pub fn column(&self, k: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.col_ptr[k], self.col_ptr[k + 1]);
        (&self.rows[a..b], &self.vals[a..b])
    }

    /// From a dense column-major basis (n x k), dropping entries below `drop_tol` in absolute
    /// value and zeroing the rows in `zero_rows` (pinned forces).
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
        let mut d = Directions {
            n_forces: n,
            col_ptr: vec![0],
            rows: Vec::new(),
            vals: Vec::new(),
            orthonormal,
        };
        for c in 0..k {
            for i in 0..n {
                let v = basis[c * n + i];
                if !zero[i] && v.abs() > drop_tol {
                    d.rows.push(i as u32);
                    d.vals.push(v);
                }
            }
            d.col_ptr.push(d.rows.len());
        }
        d
    }

    /// y += s W a
    pub fn add_mul(&self, a: &[f64], s: f64, y: &mut [f64]) {
        for (k, &ak) in a.iter().enumerate() {
            if ak == 0.0 {
                continue;
            }
            let (r, v) = self.column(k);
            for (&i, &x) in r.iter().zip(v) {
                y[i as usize] += s * ak * x;
            }
        }
    }

    /// Total number of stored entries.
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
        let (r, v) = dirs.column(k);
        for (&i, &x) in r.iter().zip(v) {
            w[(i as usize, k)] = x;
        }
    }
    w
}
