//! Mixed basis of null(A) for packings where wheels exist but do not span: the verified
//! local wheels ([`crate::nullspace::wheels::verified_wheels`]: every particle whose spokes
//! and ring are all present, 12 non-zeros on a diluted triangular lattice) plus a global
//! complement, an orthonormal basis of `null(A) ∩ span(wheels)^⊥`.
//!
//! Construction from an orthonormal basis `V` (n x D) of null(A) (the SVD's, or the one the
//! projector builds): the wheels' coordinates `C = Vᵀ W` (D x K, exact since every wheel lies
//! in null(A)), the SVD `C = U S Zᵀ`, the rank r of the wheels (singular values above
//! [`DEFAULT_RANK_RTOL`] times the largest), and the complement `V U_⊥` with `U_⊥` the last
//! `D - r` columns of U. The columns are stored wheels first (sparse), then the complement
//! (dense): [`Directions::sparse_then_dense`].
//!
//! The span is checked as on the local route, independently of how the complement was made
//! ([`check_span`]): every column lies in range(V) (its projection keeps its norm), the
//! complement is orthogonal to every wheel to round-off, and the rank of `Vᵀ [W, C]` (columns
//! scaled to unit length) is D. Coordinate hit-and-run along the columns, chosen uniformly,
//! is then a mixture of uniform-chord kernels along directions spanning null(A): it leaves
//! the uniform measure invariant and is irreducible, as on the other column routes.
use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::nullspace::basis::Directions;
use crate::nullspace::wheels::{self, LocalSettings};
use crate::nullspace::DEFAULT_RANK_RTOL;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use serde::Serialize;

/// Largest `|wᵀ c| / |w|` (c a unit complement column) accepted as orthogonal.
pub const MAX_ORTHOGONALITY: f64 = 1e-9;
/// Largest `sqrt(1 - |Vᵀ x|² / |x|²)` of a column x accepted as inside range(V) (the square
/// root of the round-off of a difference of squares: ~1e-8 for an exact member).
pub const MAX_OUTSIDE: f64 = 1e-6;

/// How the span of a mixed basis was established ([`check_span`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MixedSpanCheck {
    /// Rank of `Vᵀ [W, C]` (unit columns).
    pub rank: usize,
    /// Dimension D of null(A).
    pub null_dimension: usize,
    /// Largest `|wᵀ c| / |w|` over wheels w and complement columns c.
    pub orthogonality: f64,
    /// Largest distance of a unit column from range(V), `sqrt(1 - |Vᵀ x|²)`.
    pub outside: f64,
}

/// A verified mixed basis.
#[derive(Debug, Clone)]
pub struct MixedBasis {
    /// The K wheels (sparse), then the D - r complement columns (dense).
    pub directions: Directions,
    /// The particle of each wheel column.
    pub wheel_particles: Vec<usize>,
    /// Rank r of the wheels.
    pub wheel_rank: usize,
    /// Columns of the complement, D - r.
    pub complement: usize,
    /// Largest relative residual of a wheel on the balance rows and on the scale rows.
    pub residual_wheels: f64,
    /// The span check.
    pub span: MixedSpanCheck,
}

fn unavailable(reason: impl Into<String>) -> FneError {
    FneError::Unavailable {
        method: "mixed basis (wheels + complement)".into(),
        reason: reason.into(),
    }
}

/// Build and check the mixed basis from `v`, an orthonormal basis of null(A) (n x D, the
/// pinned forces' rows zero). [`FneError::Unavailable`] when no wheel is verified or the
/// span check fails.
pub fn mixed_basis(
    net: &ForceNetwork,
    v: MatRef<'_, f64>,
    settings: &LocalSettings,
) -> Result<MixedBasis> {
    let verified = wheels::verified_wheels(net, settings)?;
    if verified.wheels.is_empty() {
        return Err(unavailable(
            "no particle has a complete wheel (all spokes and ring contacts present)",
        ));
    }
    mixed_basis_from(
        net,
        v,
        verified.particles,
        verified.wheels,
        verified.residual_balance.max(verified.residual_scale),
        0.0,
    )
}

/// The mixed basis from verified local columns `ws` (each in null(A), e.g. wheels or patch
/// self-stresses, [`crate::nullspace::patches`]) with the particle of each in `particles`
/// and their largest relative residual `residual`, plus the orthonormal complement of their
/// span in range(`v`); checked by [`check_span`].
///
/// `min_coverage` (0 for the wheels): a direction of span(ws) whose singular value in
/// `Vᵀ W` (unit columns) is below it is covered only by near-cancelling combinations of the
/// columns, which coordinate moves relax at a rate ~ its square (a frozen mode: measured on
/// jammed-256, singular values 1.5e-3 and 1.6e-5 among 12 patch columns pinned var(f/<f>)
/// at its start value for 20000 sweeps); such directions join the complement, which is then
/// orthogonal to the columns up to `min_coverage` instead of round-off.
pub fn mixed_basis_from(
    net: &ForceNetwork,
    v: MatRef<'_, f64>,
    wheel_particles: Vec<usize>,
    ws: Vec<Vec<(usize, f64)>>,
    residual: f64,
    min_coverage: f64,
) -> Result<MixedBasis> {
    let (n, d) = (v.nrows(), v.ncols());
    if n != net.n_forces() {
        return Err(FneError::State(format!(
            "mixed basis: the basis has {n} rows for {} forces",
            net.n_forces()
        )));
    }
    let c = coordinates(v, &ws);
    let (u_perp, wheel_rank) = if d == 0 {
        (Mat::<f64>::zeros(0, 0), 0)
    } else if let Some(split) = gram_split(c.as_ref(), min_coverage)? {
        split
    } else {
        let (s, u) = svd_seq(c.as_ref(), true, "the wheels' coordinates")?;
        let smax = s.iter().cloned().fold(0.0, f64::max);
        let r = s
            .iter()
            .filter(|&&x| x > DEFAULT_RANK_RTOL * smax && x >= min_coverage)
            .count();
        (Mat::from_fn(d, d - r, |i, j| u[(i, r + j)]), r)
    };
    let dc = d - wheel_rank;
    let mut comp = Mat::<f64>::zeros(n, dc);
    if dc > 0 {
        matmul(
            comp.as_mut(),
            Accum::Replace,
            v,
            u_perp.as_ref(),
            1.0,
            Par::Seq,
        );
    }
    let mut pinned = vec![false; n];
    for &p in &net.pins {
        pinned[p] = true;
    }
    let mut dense = vec![0.0; n * dc];
    for j in 0..dc {
        for i in 0..n {
            let x = comp[(i, j)];
            if !pinned[i] && x.abs() > 1e-14 {
                dense[j * n + i] = x;
            }
        }
    }
    let span = check_span_with(v, &ws, c, &dense, MAX_ORTHOGONALITY.max(min_coverage))?;
    let sparse = wheels::wheel_directions(n, &ws);
    Ok(MixedBasis {
        directions: Directions::sparse_then_dense(&sparse, &dense),
        wheel_particles,
        wheel_rank,
        complement: dc,
        residual_wheels: residual,
        span,
    })
}

/// Smallest ratio of a threshold's square to the largest eigenvalue of a Gram matrix `G = C Cᵀ`
/// at which the eigenvalues of G decide `σ >= threshold` as the singular values of C would:
/// the eigenvalues of G carry errors of ~1e-16 · |G| · (columns of C), far below it.
pub const GRAM_RESOLVED: f64 = 1e-8;
// The span check's Gram route (singular values above sqrt(GRAM_RESOLVED) = 1e-4 of the
// largest) must be stricter than the rank tolerance it stands in for.
const _: () = assert!(DEFAULT_RANK_RTOL * DEFAULT_RANK_RTOL < GRAM_RESOLVED);

/// `C Cᵀ` (d x d) and its eigenvalues (ascending) and, with `vectors`, its eigenvectors;
/// sequential.
fn gram_eigen(c: MatRef<'_, f64>, vectors: bool, what: &str) -> Result<(Vec<f64>, Mat<f64>)> {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
    let d = c.nrows();
    let mut g = Mat::<f64>::zeros(d, d);
    matmul(g.as_mut(), Accum::Replace, c, c.transpose(), 1.0, Par::Seq);
    let kind = if vectors {
        ComputeEigenvectors::Yes
    } else {
        ComputeEigenvectors::No
    };
    let mut s = faer::diag::Diag::<f64>::zeros(d);
    let mut u = Mat::<f64>::zeros(if vectors { d } else { 0 }, if vectors { d } else { 0 });
    let req = self_adjoint_evd_scratch::<f64>(d, kind, Par::Seq, Default::default());
    self_adjoint_evd(
        g.as_ref(),
        s.as_mut(),
        vectors.then_some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut MemBuffer::new(req)),
        Default::default(),
    )
    .map_err(|e| {
        unavailable(format!(
            "eigenvalues of the Gram matrix of {what} failed: {e:?}"
        ))
    })?;
    let mut order: Vec<usize> = (0..d).collect();
    order.sort_by(|&i, &j| s[i].total_cmp(&s[j]));
    let lambda = order.iter().map(|&i| s[i]).collect();
    let u = if vectors {
        Mat::from_fn(d, d, |i, j| u[(i, order[j])])
    } else {
        u
    };
    Ok((lambda, u))
}

/// The split of [`mixed_basis_from`] from the Gram matrix `C Cᵀ` (D x D) instead of the SVD
/// of C (D x K, K ≈ 2 D on the patch route): the singular values of C are the square roots
/// of its eigenvalues and the left singular vectors its eigenvectors, and a coverage
/// threshold far above round-off (`min_coverage² >= GRAM_RESOLVED · λ_max`, 0.3 on the patch
/// route) is decided by them as by the SVD. `None` (use the SVD) when the threshold is the
/// rank tolerance of round-off size (the wheels' `min_coverage` 0).
fn gram_split(c: MatRef<'_, f64>, min_coverage: f64) -> Result<Option<(Mat<f64>, usize)>> {
    let d = c.nrows();
    if min_coverage <= 0.0 || c.ncols() == 0 {
        return Ok(None);
    }
    let (lambda, u) = gram_eigen(c, true, "the columns' coordinates")?;
    let lmax = lambda.last().copied().unwrap_or(0.0).max(0.0);
    let threshold = min_coverage.max(DEFAULT_RANK_RTOL * lmax.sqrt());
    let resolved = threshold * threshold >= GRAM_RESOLVED * lmax;
    if !resolved {
        return Ok(None);
    }
    // kept: σ >= threshold, i.e. λ >= threshold²; the rest (ascending, so first) is U_⊥
    let perp = lambda
        .iter()
        .filter(|&&l| l < threshold * threshold)
        .count();
    Ok(Some((Mat::from_fn(d, perp, |i, j| u[(i, j)]), d - perp)))
}

/// Singular values of `a` (non-increasing) and, with `with_u`, its full m x m left singular
/// vectors; sequential ([`crate::nullspace::svd`]), so the same bits on any number of threads.
fn svd_seq(a: MatRef<'_, f64>, with_u: bool, what: &str) -> Result<(Vec<f64>, Mat<f64>)> {
    let d = crate::nullspace::svd::svd_seq(a, with_u, false)
        .map_err(|e| unavailable(format!("SVD of {what} failed: {e:?}")))?;
    Ok((d.s, d.u))
}

/// `Vᵀ W` (D x K) of sparse columns `ws`. V is read [`COORD_BLOCK`] columns at a time, packed
/// row by row, so that each stored entry of W costs one contiguous load of that many values;
/// each result sums its column's terms in their stored order (the same bits as the plain
/// loop).
fn coordinates(v: MatRef<'_, f64>, ws: &[Vec<(usize, f64)>]) -> Mat<f64> {
    let (n, d) = (v.nrows(), v.ncols());
    let mut c = Mat::<f64>::zeros(d, ws.len());
    let mut pack = vec![0.0; n * COORD_BLOCK];
    for j0 in (0..d).step_by(COORD_BLOCK) {
        let b = COORD_BLOCK.min(d - j0);
        for jj in 0..b {
            let col = v.col(j0 + jj);
            for i in 0..n {
                pack[i * COORD_BLOCK + jj] = col[i];
            }
        }
        for (k, w) in ws.iter().enumerate() {
            let mut acc = [0.0f64; COORD_BLOCK];
            for &(i, x) in w {
                let row = &pack[i * COORD_BLOCK..(i + 1) * COORD_BLOCK];
                for (a, &r) in acc.iter_mut().zip(row) {
                    *a += x * r;
                }
            }
            for jj in 0..b {
                c[(j0 + jj, k)] = acc[jj];
            }
        }
    }
    c
}

/// Columns of V per block in [`coordinates`].
const COORD_BLOCK: usize = 8;

/// Check that the wheels `ws` and the complement `comp` (n x Dc column-major) span range(V)
/// = null(A) (V orthonormal n x D): every column inside range(V) ([`MAX_OUTSIDE`]), the
/// complement orthogonal to every wheel ([`MAX_ORTHOGONALITY`]), and rank `Vᵀ [W, C]` = D
/// (unit columns, relative tolerance [`DEFAULT_RANK_RTOL`]). [`FneError::Unavailable`]
/// naming the failed condition.
pub fn check_span(
    v: MatRef<'_, f64>,
    ws: &[Vec<(usize, f64)>],
    comp: &[f64],
) -> Result<MixedSpanCheck> {
    check_span_within(v, ws, comp, MAX_ORTHOGONALITY)
}

/// [`check_span`] with `max_orthogonality` in place of [`MAX_ORTHOGONALITY`] (a complement
/// that also holds the weakly covered directions, [`mixed_basis_from`]).
pub fn check_span_within(
    v: MatRef<'_, f64>,
    ws: &[Vec<(usize, f64)>],
    comp: &[f64],
    max_orthogonality: f64,
) -> Result<MixedSpanCheck> {
    check_span_with(v, ws, coordinates(v, ws), comp, max_orthogonality)
}

/// [`check_span_within`] given the columns' coordinates `wc = Vᵀ W` (as [`coordinates`]
/// computes them). The rank of P is the count of its singular values above
/// [`DEFAULT_RANK_RTOL`] times the largest; when the eigenvalues of `P Pᵀ` show every
/// singular value above `sqrt(GRAM_RESOLVED)` times the largest (far above that tolerance
/// and above round-off), the rank is D without the SVD.
fn check_span_with(
    v: MatRef<'_, f64>,
    ws: &[Vec<(usize, f64)>],
    wc: Mat<f64>,
    comp: &[f64],
    max_orthogonality: f64,
) -> Result<MixedSpanCheck> {
    let (n, d) = (v.nrows(), v.ncols());
    let dc = comp.len().checked_div(n).unwrap_or(0);
    let k = ws.len();
    let cmat = MatRef::from_column_major_slice(comp, n, dc);
    // P = Vᵀ [W, C], every column scaled to unit length.
    let mut p = Mat::<f64>::zeros(d, k + dc);
    let mut outside = 0.0f64;
    let mut orthogonality = 0.0f64;
    for (j, w) in ws.iter().enumerate() {
        let norm = w.iter().map(|e| e.1 * e.1).sum::<f64>().sqrt();
        let mut kept = 0.0;
        for i in 0..d {
            p[(i, j)] = wc[(i, j)] / norm;
            kept += p[(i, j)] * p[(i, j)];
        }
        outside = outside.max((1.0 - kept).max(0.0).sqrt());
        for c in 0..dc {
            let dot: f64 = w.iter().map(|&(i, x)| x * cmat[(i, c)]).sum();
            orthogonality = orthogonality.max(dot.abs() / norm);
        }
    }
    if dc > 0 {
        let mut vc = Mat::<f64>::zeros(d, dc);
        matmul(
            vc.as_mut(),
            Accum::Replace,
            v.transpose(),
            cmat,
            1.0,
            Par::Seq,
        );
        for c in 0..dc {
            let norm = cmat.col(c).iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm == 0.0 {
                return Err(unavailable(format!("complement column {c} is zero")));
            }
            let mut kept = 0.0;
            for i in 0..d {
                p[(i, k + c)] = vc[(i, c)] / norm;
                kept += p[(i, k + c)] * p[(i, k + c)];
            }
            outside = outside.max((1.0 - kept).max(0.0).sqrt());
        }
    }
    let full_by_gram = || -> Result<bool> {
        let (lambda, _) = gram_eigen(p.as_ref(), false, "the span check")?;
        let (lmin, lmax) = (lambda[0], lambda[d - 1]);
        Ok(lmax > 0.0 && lmin >= GRAM_RESOLVED * lmax)
    };
    let rank = if d == 0 || k + dc == 0 {
        0
    } else if full_by_gram()? {
        d
    } else {
        let (sv, _) = svd_seq(p.as_ref(), false, "the span check")?;
        let smax = sv.iter().cloned().fold(0.0, f64::max);
        sv.iter().filter(|&&x| x > DEFAULT_RANK_RTOL * smax).count()
    };
    let check = MixedSpanCheck {
        rank,
        null_dimension: d,
        orthogonality,
        outside,
    };
    if outside.is_nan() || outside > MAX_OUTSIDE {
        return Err(unavailable(format!(
            "a column lies outside null(A) (distance {outside:.2e} > {MAX_OUTSIDE:e})"
        )));
    }
    if orthogonality.is_nan() || orthogonality > max_orthogonality {
        return Err(unavailable(format!(
            "the complement is not orthogonal to the wheels (|wᵀc|/|w| {orthogonality:.2e} > {max_orthogonality:e})"
        )));
    }
    if rank != d {
        return Err(unavailable(format!(
            "the {k} wheels and {dc} complement columns span {rank} dimensions but null(A) has {d}"
        )));
    }
    Ok(check)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// C = H_1 [diag(σ) 0] H_2 (d x k), H_i Householder reflections, so the singular values
    /// are σ and the left singular vectors the columns of H_1.
    fn with_singular_values(sigma: &[f64], k: usize) -> Mat<f64> {
        let d = sigma.len();
        let reflect = |n: usize, seed: f64| {
            let v: Vec<f64> = (0..n).map(|i| (seed * (i as f64 + 1.0)).sin()).collect();
            let vv: f64 = v.iter().map(|x| x * x).sum();
            Mat::from_fn(n, n, |i, j| {
                f64::from(u8::from(i == j)) - 2.0 * v[i] * v[j] / vv
            })
        };
        let (h1, h2) = (reflect(d, 0.7), reflect(k, 1.3));
        let s = Mat::from_fn(d, k, |i, j| if i == j { sigma[i] } else { 0.0 });
        &h1 * &s * &h2
    }

    /// The projector onto the span of the columns of `u`.
    fn projector(u: &Mat<f64>) -> Mat<f64> {
        u * u.transpose()
    }

    #[test]
    fn the_gram_split_keeps_what_the_svd_keeps_and_leaves_round_off_thresholds_to_it() {
        let sigma = [
            3.0, 2.0, 1.5, 0.9, 0.5, 0.31, 0.29, 0.2, 0.05, 1e-3, 0.0, 0.0,
        ];
        let c = with_singular_values(&sigma, 20);
        let (perp, rank) = gram_split(c.as_ref(), 0.3).unwrap().expect("resolved");
        assert_eq!(rank, 6, "singular values >= 0.3");
        // the SVD's split of the same matrix
        let (s, u) = svd_seq(c.as_ref(), true, "test").unwrap();
        let r = s.iter().filter(|&&x| x >= 0.3).count();
        assert_eq!(r, rank);
        let svd_perp = Mat::from_fn(12, 12 - r, |i, j| u[(i, r + j)]);
        let diff = projector(&perp) - projector(&svd_perp);
        assert!(
            diff.norm_max() < 1e-10,
            "the complements differ by {}",
            diff.norm_max()
        );
        // a threshold of round-off size (the wheels' 0) is the SVD's to decide
        assert!(gram_split(c.as_ref(), 0.0).unwrap().is_none());
        assert!(gram_split(c.as_ref(), 1e-9).unwrap().is_none());
    }
}
