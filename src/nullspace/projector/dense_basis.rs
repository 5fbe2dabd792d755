//! A dense orthonormal basis of null(A) built from the projector: D projected Gaussian
//! directions orthonormalised (Cholesky QR, Householder where it cannot be trusted),
//! projected again and orthonormalised again; no SVD.

use super::{ProjectionWork, Projector};
use crate::constraints::ForceNetwork;
use crate::error::Result;
use crate::nullspace::basis::{cholesky_q_with, thin_q, CHOLESKY_QR_MAX_DEVIATION};
use faer::{Mat, MatRef, Par};
use rayon::prelude::*;

impl Projector {
    /// An orthonormal basis (column-major n x D, D = [`Self::dimension`]) of null(A): D Gaussian
    /// directions from a fixed stream, projected in batches and orthonormalised, projected
    /// again and orthonormalised again; and `max |A Q|` relative to the largest entry of A.
    ///
    /// The orthonormalisations are Cholesky QR ([`crate::nullspace::basis::cholesky_q`],
    /// ~2 n D² flops at matrix-product speed): the first one where the Gram matrix of the
    /// projected Gaussians (condition number ~D) factors, else a Householder QR; the second
    /// one on columns orthonormal to ~eps cond², accepted only when their Gram matrix is
    /// within [`crate::nullspace::basis::CHOLESKY_QR_MAX_DEVIATION`] of the identity (then Q is
    /// orthonormal to round-off), else a Householder QR, orthonormal by construction.
    ///
    /// Threads (rayon's pool) share the work without changing a bit: the batches are
    /// projected independently (each by one thread, as sequentially), and faer's matrix
    /// products give the same bits for any number of threads (checked by the unit tests of
    /// [`cholesky_q_with`]); the rest is sequential. A residual far above round-off means the D
    /// columns did not span a D-dimensional subspace of null(A) (a rank the projector
    /// misjudged), and the caller must not use Q.
    pub fn dense_null_basis(
        &self,
        net: &ForceNetwork,
        work: &mut ProjectionWork,
    ) -> Result<(Vec<f64>, f64)> {
        use rand::{RngExt, SeedableRng};
        let (n, d) = (net.n_forces(), self.dimension());
        if n == 0 || d == 0 {
            return Ok((Vec::new(), 0.0));
        }
        let b = self.batch_size().max(1);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x6a09_e667_f3bc_c908);
        // Column-major n x D, drawn column by column.
        let mut g: Vec<f64> = (0..n * d)
            .map(|_| rng.sample::<f64, _>(rand_distr::StandardNormal))
            .collect();
        // Project the columns of a column-major n x D buffer in place, b at a time.
        let mut project_columns = |m: &mut [f64]| -> Result<()> {
            if d <= b {
                return self.project(m, d, work).map(|_| ());
            }
            m.par_chunks_mut(n * b)
                .try_for_each_init(ProjectionWork::default, |w, chunk| {
                    self.project(chunk, chunk.len() / n, w).map(|_| ())
                })
        };
        project_columns(&mut g)?;
        // Q = (P G) R^-1 amplifies the projections' round-off by cond(P G) (~D for Gaussian
        // G); projecting Q once more and re-orthonormalising brings |A Q| back to round-off.
        let par = Par::rayon(0);
        let view = MatRef::from_column_major_slice(&g, n, d);
        let q1 = match cholesky_q_with(view, par) {
            Some((q, _)) => q,
            None => thin_q(view.to_owned()),
        };
        drop(g);
        let mut flat = column_major(&q1);
        drop(q1);
        project_columns(&mut flat)?;
        let view = MatRef::from_column_major_slice(&flat, n, d);
        let q = match cholesky_q_with(view, par) {
            Some((q2, deviation)) if deviation <= CHOLESKY_QR_MAX_DEVIATION => q2,
            _ => thin_q(view.to_owned()),
        };
        drop(flat);
        let flat = column_major(&q);
        drop(q);
        let rows = net.rows();
        let scale = rows.max_abs().max(f64::MIN_POSITIVE);
        // A maximum does not depend on the order it is taken in.
        let residual = flat
            .par_chunks(n)
            .map(|col| rows.mul_vec(col).iter().fold(0.0f64, |m, x| m.max(x.abs())) / scale)
            .reduce(|| 0.0, f64::max);
        Ok((flat, residual))
    }
}

/// The entries of `m` column by column.
fn column_major(m: &Mat<f64>) -> Vec<f64> {
    let mut out = Vec::with_capacity(m.nrows() * m.ncols());
    for j in 0..m.ncols() {
        out.extend(m.col(j).iter().copied());
    }
    out
}
