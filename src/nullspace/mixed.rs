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
    let span = check_span_within(v, &ws, &dense, MAX_ORTHOGONALITY.max(min_coverage))?;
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
    let (n, d) = (v.nrows(), v.ncols());
    let dc = comp.len().checked_div(n).unwrap_or(0);
    let k = ws.len();
    let cmat = MatRef::from_column_major_slice(comp, n, dc);
    // P = Vᵀ [W, C], every column scaled to unit length.
    let mut p = Mat::<f64>::zeros(d, k + dc);
    let wc = coordinates(v, ws);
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
    let rank = if d == 0 || k + dc == 0 {
        0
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
