//! A dense orthonormal basis of null(A) built from the projector: D projected Gaussian
//! directions orthonormalised (Cholesky QR, Householder where it cannot be trusted),
//! projected again and orthonormalised again; no SVD.

use super::{ProjectionWork, Projector};
use crate::constraints::ForceNetwork;
use crate::error::Result;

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
    /// orthonormal to round-off), else a Householder QR, orthonormal by construction. All
    /// sequential: the same input gives the same bits. A residual far above round-off means
    /// the D columns did not span a D-dimensional subspace of null(A) (a rank the projector
    /// misjudged), and the caller must not use Q.
    pub fn dense_null_basis(
        &self,
        net: &ForceNetwork,
        work: &mut ProjectionWork,
    ) -> Result<(Vec<f64>, f64)> {
        use rand::{RngExt, SeedableRng};
        let (n, d) = (net.n_forces(), self.dimension());
        let proj = self;
        let b = proj.batch_size().max(1);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x6a09_e667_f3bc_c908);
        let mut g = faer::Mat::<f64>::from_fn(n, d, |_, _| {
            rng.sample::<f64, _>(rand_distr::StandardNormal)
        });
        let mut batch = Vec::with_capacity(n * b);
        // Project the columns of `m` in place, `b` at a time.
        let mut project_columns = |m: &mut faer::Mat<f64>| -> Result<()> {
            for j0 in (0..d).step_by(b) {
                let k = b.min(d - j0);
                batch.clear();
                for c in 0..k {
                    batch.extend((0..n).map(|i| m[(i, j0 + c)]));
                }
                proj.project(&mut batch, k, work)?;
                for c in 0..k {
                    for i in 0..n {
                        m[(i, j0 + c)] = batch[c * n + i];
                    }
                }
            }
            Ok(())
        };
        project_columns(&mut g)?;
        // Q = (P G) R^-1 amplifies the projections' round-off by cond(P G) (~D for Gaussian
        // G); projecting Q once more and re-orthonormalising brings |A Q| back to round-off.
        use crate::nullspace::basis::{cholesky_q, thin_q, CHOLESKY_QR_MAX_DEVIATION};
        let mut q = match cholesky_q(&g) {
            Some((q, _)) => q,
            None => thin_q(g),
        };
        project_columns(&mut q)?;
        let q = match cholesky_q(&q) {
            Some((q2, deviation)) if deviation <= CHOLESKY_QR_MAX_DEVIATION => q2,
            _ => thin_q(q),
        };
        let rows = net.rows();
        let scale = rows.max_abs().max(f64::MIN_POSITIVE);
        let mut col = vec![0.0; n];
        let mut residual = 0.0f64;
        let mut flat = Vec::with_capacity(n * d);
        for j in 0..d {
            for i in 0..n {
                col[i] = q[(i, j)];
            }
            let r = rows.mul_vec(&col);
            residual = residual.max(r.iter().fold(0.0f64, |m, x| m.max(x.abs())) / scale);
            flat.extend_from_slice(&col);
        }
        Ok((flat, residual))
    }
}
