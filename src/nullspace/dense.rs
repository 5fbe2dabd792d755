//! Solution space of the extended system `A f = b` (Eq. 6.2.12): `f = f0 + V a` with `V` an
//! orthonormal basis of null(A) and `f0` the least-norm particular solution.
//!
//! The dense route (SVD) is for small scenes: it costs O(m n^2) time and O(n^2) memory.
//! Ranks use a tolerance relative to the largest singular value.

use crate::constraints::{ForceNetwork, SparseRows};
use crate::error::{FneError, Result};
use faer::Mat;

/// Default relative rank tolerance of the dense rank decisions (SVD, pivoted QR): singular
/// values (or pivots) below `DEFAULT_RANK_RTOL * largest` count as zero.
pub const DEFAULT_RANK_RTOL: f64 = 1e-10;
/// Default [`NullSpaceSettings::max_dense_forces`].
pub const DEFAULT_MAX_DENSE_FORCES: usize = 20_000;

/// Settings of the null-space computation.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct NullSpaceSettings {
    /// Singular values below `rank_rtol * sigma_max` count as zero; in [0, 1). Default
    /// [`DEFAULT_RANK_RTOL`].
    pub rank_rtol: f64,
    /// Largest number of forces for which the dense route is allowed (memory O(n^2)); at
    /// least 1. Default [`DEFAULT_MAX_DENSE_FORCES`].
    pub max_dense_forces: usize,
}

impl Default for NullSpaceSettings {
    fn default() -> Self {
        NullSpaceSettings {
            rank_rtol: DEFAULT_RANK_RTOL,
            max_dense_forces: DEFAULT_MAX_DENSE_FORCES,
        }
    }
}

impl NullSpaceSettings {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        if !(self.rank_rtol.is_finite() && (0.0..1.0).contains(&self.rank_rtol)) {
            return Err(FneError::setting(
                "nullspace.rank_rtol",
                format!("{:e} is not in [0, 1)", self.rank_rtol),
            ));
        }
        if self.max_dense_forces == 0 {
            return Err(FneError::setting(
                "nullspace.max_dense_forces",
                "must be at least 1 force",
            ));
        }
        Ok(())
    }
}

/// Orthonormal null-space basis and particular solution of a force network.
#[derive(Debug, Clone)]
pub struct NullSpace {
    /// Number of forces n (columns of A).
    pub n_forces: usize,
    /// Number of equality rows (balance + scale/stress + pins).
    pub n_rows: usize,
    /// Rank of the full system.
    pub rank: usize,
    /// Rank of the balance block alone.
    pub balance_rank: usize,
    /// Dimension of the solution space, `n_forces - rank`.
    pub dimension: usize,
    /// Largest singular value of A (units of A's entries).
    pub sigma_max: f64,
    /// Absolute rank tolerance used, `rank_rtol * sigma_max`.
    pub rank_tol: f64,
    /// Smallest singular value counted as non-zero (0 if none); with `largest_dropped_sigma`
    /// the gap says how clear the rank decision was.
    pub smallest_kept_sigma: f64,
    /// Largest singular value counted as zero (0 if none).
    pub largest_dropped_sigma: f64,
    /// Column-major `n_forces x dimension`, orthonormal columns.
    pub basis: Vec<f64>,
    /// Least-norm solution of A f = b, in force units.
    pub particular: Vec<f64>,
    /// max |A V| / sigma_max (dimensionless).
    pub residual_basis: f64,
    /// |A f0 - b| / |b| (dimensionless).
    pub residual_particular: f64,
}

impl NullSpace {
    /// Column k of the basis.
    pub fn column(&self, k: usize) -> &[f64] {
        &self.basis[k * self.n_forces..(k + 1) * self.n_forces]
    }
}

/// Dense matrix of a sparse one.
pub fn to_dense(m: &SparseRows) -> Mat<f64> {
    let mut a = Mat::<f64>::zeros(m.n_rows(), m.n_cols);
    for r in 0..m.n_rows() {
        let (c, v) = m.row(r);
        for (&j, &x) in c.iter().zip(v) {
            a[(r, j)] = x;
        }
    }
    a
}

fn singular_values(a: &Mat<f64>, stage: &str) -> Result<Vec<f64>> {
    if a.nrows() == 0 || a.ncols() == 0 {
        return Ok(Vec::new());
    }
    super::svd::singular_values_seq(a.as_ref()).map_err(|e| FneError::Numerical {
        stage: stage.into(),
        detail: format!("{e:?}"),
    })
}

/// Rank of a sparse matrix by dense SVD with the given relative tolerance.
pub fn dense_rank(m: &SparseRows, rank_rtol: f64) -> Result<usize> {
    let s = singular_values(&to_dense(m), "rank")?;
    let smax = s.iter().cloned().fold(0.0, f64::max);
    Ok(s.iter().filter(|&&x| x > rank_rtol * smax).count())
}

/// Dense null space by full SVD of A (Eq. 6.2.12).
pub fn dense(net: &ForceNetwork, settings: &NullSpaceSettings) -> Result<NullSpace> {
    settings.validate()?;
    let n = net.n_forces();
    if n > settings.max_dense_forces {
        return Err(FneError::setting(
            "basis",
            format!(
                "the dense basis needs O(n^2) memory and {n} forces exceeds its limit of {}; use the local or projected basis",
                settings.max_dense_forces
            ),
        ));
    }
    let rows = net.rows();
    let b = net.rhs();
    let m = rows.n_rows();
    let a = to_dense(&rows);
    let svd = super::svd::svd_seq(a.as_ref(), true, true).map_err(|e| FneError::Numerical {
        stage: "null space (SVD)".into(),
        detail: format!("{e:?}"),
    })?;
    let s: Vec<f64> = svd.s.clone();
    let sigma_max = s.iter().cloned().fold(0.0, f64::max);
    let rank_tol = settings.rank_rtol * sigma_max;
    let rank = s.iter().filter(|&&x| x > rank_tol).count();
    let smallest_kept_sigma = s
        .iter()
        .cloned()
        .filter(|&x| x > rank_tol)
        .fold(f64::INFINITY, f64::min);
    let largest_dropped_sigma = s
        .iter()
        .cloned()
        .filter(|&x| x <= rank_tol)
        .fold(0.0, f64::max);
    let u = svd.u.as_ref();
    let v = svd.v.as_ref();
    let dim = n - rank;
    let mut basis = vec![0.0; n * dim];
    for k in 0..dim {
        for i in 0..n {
            basis[k * n + i] = v[(i, rank + k)];
        }
    }
    // f0 = V_r S_r^-1 U_r^T b
    let mut particular = vec![0.0; n];
    for k in 0..rank {
        let mut ub = 0.0;
        for r in 0..m {
            ub += u[(r, k)] * b[r];
        }
        let c = ub / s[k];
        for i in 0..n {
            particular[i] += c * v[(i, k)];
        }
    }
    let residual_particular = rows.relative_residual(&particular, &b);
    let mut residual_basis: f64 = 0.0;
    for k in 0..dim {
        let av = rows.mul_vec(&basis[k * n..(k + 1) * n]);
        residual_basis = residual_basis.max(av.iter().fold(0.0, |mm, x| mm.max(x.abs())));
    }
    residual_basis /= sigma_max.max(f64::MIN_POSITIVE);
    if residual_particular > 1e-8 {
        return Err(FneError::Inconsistent(format!(
            "the closest solution of A f = b misses by {residual_particular:.3e} (relative): the stress/scale rows contradict force balance"
        )));
    }
    let balance_rank = if net.balance.n_rows() == 0 {
        0
    } else {
        let sb = singular_values(&to_dense(&net.balance), "balance rank")?;
        let smax = sb.iter().cloned().fold(0.0, f64::max);
        sb.iter()
            .filter(|&&x| x > settings.rank_rtol * smax)
            .count()
    };
    Ok(NullSpace {
        n_forces: n,
        n_rows: m,
        rank,
        balance_rank,
        dimension: dim,
        sigma_max,
        rank_tol,
        smallest_kept_sigma: if smallest_kept_sigma.is_finite() {
            smallest_kept_sigma
        } else {
            0.0
        },
        largest_dropped_sigma,
        basis,
        particular,
        residual_basis,
        residual_particular,
    })
}

/// Indices of a maximal set of linearly independent rows of `rows` (column-pivoted QR of the
/// transpose), in increasing order.
pub fn independent_rows(rows: &SparseRows, rank_rtol: f64) -> Result<Vec<usize>> {
    let m = rows.n_rows();
    if m == 0 {
        return Ok(Vec::new());
    }
    let at = to_dense(rows).transpose().to_owned();
    let qr = at.col_piv_qr();
    let r = qr.R();
    let k = m.min(rows.n_cols);
    let diag: Vec<f64> = (0..k).map(|i| r[(i, i)].abs()).collect();
    let smax = diag.iter().cloned().fold(0.0, f64::max);
    let rank = diag.iter().filter(|&&x| x > rank_rtol * smax).count();
    let (fwd, _) = qr.P().arrays();
    let mut sel: Vec<usize> = fwd[..rank].to_vec();
    sel.sort_unstable();
    Ok(sel)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_null_space_settings_are_refused_with_the_field_named() {
        assert!(NullSpaceSettings::default().validate().is_ok());
        for (s, field) in [
            (
                NullSpaceSettings {
                    rank_rtol: f64::NAN,
                    ..Default::default()
                },
                "nullspace.rank_rtol",
            ),
            (
                NullSpaceSettings {
                    rank_rtol: -1e-3,
                    ..Default::default()
                },
                "nullspace.rank_rtol",
            ),
            (
                NullSpaceSettings {
                    max_dense_forces: 0,
                    ..Default::default()
                },
                "nullspace.max_dense_forces",
            ),
        ] {
            match s.validate() {
                Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
