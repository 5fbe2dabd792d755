//! Crossover: from an interior-point LP solution to a vertex of the optimal face.
//!
//! clarabel is an interior-point solver: when a linear function `c.f` attains its optimum on
//! a whole face of the repulsive polytope `{A f = b, f >= 0, g_k.f <= h_k}`, it returns a
//! point near the analytic centre of that face, not a vertex. [`purify`] walks from such a
//! point to a vertex of the face `{A f = b, c.f = value, f >= 0, g_k.f <= h_k}` (a face of the
//! polytope when `value` is the optimum, so its vertices are vertices of the polytope):
//!
//! 1. forces below a zero threshold (the widest gap in the small start forces, else
//!    `zero_rtol * force_unit`; extra rows within that slack) are active and set to zero;
//! 2. while the directions `d` with `A d = 0, c.d = 0` that keep every active constraint
//!    active are not only `d = 0`, step along one of them until a further force reaches zero
//!    (ratio test) and make it active. Each step removes one dimension, so the walk ends after
//!    at most `dim` steps;
//! 3. purification: with the support `S` (forces not active), solve the reduced system
//!    `A_S f_S = b` (plus the active extra rows) by SVD. The point is a vertex exactly when
//!    this system has full column rank, `rank = |S|` (the rank condition): then its forces are
//!    determined by the equality rows alone, exact to round-off rather than to the LP
//!    tolerance, and `c.f` recomputed from them is the exact optimum.
//!
//! Units: forces in the network's units; `zero_rtol` relative to `force_unit`.

use crate::constraints::{ForceNetwork, Inequality};
use crate::error::{FneError, Result};
use crate::nullspace::{self, NullSpaceSettings, DEFAULT_RANK_RTOL};
use faer::Mat;
use serde::Serialize;

/// Default [`VertexSettings::zero_rtol`].
pub const DEFAULT_ZERO_RTOL: f64 = 1e-7;

/// Settings of [`purify`].
#[derive(Debug, Clone, Copy, Serialize)]
pub struct VertexSettings {
    /// Fallback zero threshold (relative to force_unit) when the start forces show no clear
    /// gap between vanishing and loaded forces (see `zero_threshold`); in (0, 1). The same
    /// tolerance removes forces that the exact reduced solve leaves at round-off. Default
    /// [`DEFAULT_ZERO_RTOL`].
    pub zero_rtol: f64,
    /// Singular values below `rank_rtol * sigma_max` count as zero; in [0, 1). Default
    /// [`DEFAULT_RANK_RTOL`].
    pub rank_rtol: f64,
}

impl Default for VertexSettings {
    fn default() -> Self {
        VertexSettings {
            zero_rtol: DEFAULT_ZERO_RTOL,
            rank_rtol: DEFAULT_RANK_RTOL,
        }
    }
}

impl VertexSettings {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        let z = self.zero_rtol;
        if !(z.is_finite() && z > 0.0 && z < 1.0) {
            return Err(FneError::setting(
                "vertex.zero_rtol",
                format!("{z:e} is not in (0, 1)"),
            ));
        }
        let r = self.rank_rtol;
        if !(r.is_finite() && (0.0..1.0).contains(&r)) {
            return Err(FneError::setting(
                "vertex.rank_rtol",
                format!("{r:e} is not in [0, 1)"),
            ));
        }
        Ok(())
    }
}

/// A vertex of the optimal face, from [`purify`].
#[derive(Debug, Clone, Serialize)]
pub struct Vertex {
    /// `c.f` recomputed from the purified forces (units of `c.f`).
    pub value: f64,
    /// Size of the support (forces not at zero): the number of loaded forces.
    pub n_loaded: usize,
    /// Rank of the reduced system `[A_S; G_KS]` (support columns, equality rows and active
    /// extra rows). The point is a vertex iff `rank_support == n_loaded`.
    pub rank_support: usize,
    /// `rank_support == n_loaded`.
    pub is_vertex: bool,
    /// Extra inequality rows active at the vertex.
    pub active_inequalities: usize,
    /// Forces zero at the start point (including pins).
    pub zeros_at_start: usize,
    /// Walk steps taken after the start (each makes one more constraint active).
    pub steps: usize,
    /// Dimension of the face the start point lies in: the number of independent walk
    /// directions at the start (forces at zero and active rows kept). For an interior-point
    /// optimum, which lies in the relative interior of the optimal face, this is the
    /// dimension k of the optimal face (0: the optimum is unique). Each walk step removes one
    /// direction, so `steps == optimal_face_dimension`.
    pub optimal_face_dimension: usize,
    /// Dimension of the face `{A f = b, c.f = value}` before the nonnegativity constraints.
    pub face_affine_dimension: usize,
    /// `|A f - b|_inf / force_unit` at the purified forces.
    pub equality_residual: f64,
    /// Most negative force / force_unit (0 if none is negative).
    pub min_force_relative: f64,
    /// Largest violation of an extra row, `max_k (g_k.f - h_k)_+ / force_unit`.
    pub inequality_violation: f64,
    /// Smallest singular value of the reduced system over the largest (its inverse condition
    /// number; round-off in the forces is about `1e-16 / rcond`).
    pub rcond: f64,
    /// The purified force vector, in force units (not serialised).
    #[serde(skip)]
    pub forces: Vec<f64>,
}

fn num(stage: &str, detail: impl Into<String>) -> FneError {
    FneError::Numerical {
        stage: stage.into(),
        detail: detail.into(),
    }
}

/// Orthonormal basis (columns) of the null space of `c` (rows x k), by full SVD.
fn null_basis(c: &Mat<f64>, rank_rtol: f64) -> Result<Mat<f64>> {
    let k = c.ncols();
    if c.nrows() == 0 || k == 0 {
        return Ok(Mat::<f64>::identity(k, k));
    }
    let svd = nullspace::svd::svd_seq(c.as_ref(), false, true)
        .map_err(|e| num("vertex walk (SVD)", format!("{e:?}")))?;
    let s = &svd.s;
    let ns = c.nrows().min(k);
    let smax = (0..ns).map(|i| s[i]).fold(0.0, f64::max);
    let rank = (0..ns).filter(|&i| s[i] > rank_rtol * smax).count();
    let v = svd.v.as_ref();
    Ok(Mat::from_fn(k, k - rank, |i, j| v[(i, rank + j)]))
}

/// The force below which a start-point force counts as zero: interior-point solutions leave
/// the forces that vanish on the optimal face at 1e-10 .. 1e-6 force_unit depending on the
/// conditioning, far below the loaded ones. Among the start forces at most `1e-2 force_unit`
/// (and the first one above), the widest gap in log scale, if it spans a factor of at least
/// 100, separates zeros from loaded forces; else `zero_rtol * force_unit`. Counting a force
/// as zero that is positive somewhere on the face only restricts the walk to a smaller face
/// of it; counting a vanishing force as loaded puts the walk off the face.
fn zero_threshold(start: &[f64], unit: f64, zero_rtol: f64) -> f64 {
    let mut small: Vec<f64> = start
        .iter()
        .map(|&x| x.max(1e-300 * unit) / unit)
        .filter(|&x| x <= 1e-2)
        .collect();
    small.sort_by(f64::total_cmp);
    if let Some(above) = start
        .iter()
        .map(|&x| x / unit)
        .filter(|&x| x > 1e-2)
        .min_by(f64::total_cmp)
    {
        small.push(above);
    }
    let mut best = (1.0, zero_rtol);
    for w in small.windows(2) {
        let ratio = w[1] / w[0];
        if ratio > best.0 && ratio >= 100.0 {
            best = (ratio, (w[0] * w[1]).sqrt());
        }
    }
    best.1 * unit
}

/// Walk from `start` (a point of the polytope with `c.f = value`, e.g. an interior-point
/// optimum) to a vertex of the face `{f in polytope : c.f = value}` and purify it.
///
/// Errors: a start point with the wrong length or non-finite entries
/// ([`FneError::Numerical`]), an unbounded direction on the face ([`FneError::Unbounded`]),
/// SVD failures, bad `settings` ([`FneError::Setting`]). A reduced system without full
/// column rank is not an error: it is reported by `is_vertex = false`.
pub fn purify(
    net: &ForceNetwork,
    c: &[(usize, f64)],
    value: f64,
    start: &[f64],
    settings: &VertexSettings,
) -> Result<Vertex> {
    settings.validate()?;
    let n = net.n_forces();
    let unit = net.force_unit;
    if start.len() != n || start.iter().any(|x| !x.is_finite()) {
        return Err(num(
            "vertex walk",
            format!(
                "start point has {} entries (need {n}) or a non-finite one",
                start.len()
            ),
        ));
    }
    // Null space of [A; c] (with pins): directions that stay on the face's affine hull.
    let mut face = net.clone();
    face.scale.push_row(c.to_vec());
    face.scale_names.push("face".into());
    face.scale_rhs.push(value);
    let ns = nullspace::dense(
        &face,
        &NullSpaceSettings {
            rank_rtol: settings.rank_rtol,
            ..Default::default()
        },
    )?;
    let dim = ns.dimension;
    let nmat = Mat::from_fn(n, dim, |i, k| ns.basis[k * n + i]);

    let tol = zero_threshold(start, unit, settings.zero_rtol);
    let trim = settings.zero_rtol * unit;
    let mut walk = Walk::start(net, nmat, start, tol);
    let zeros_at_start = walk.zero.iter().filter(|&&z| z).count();
    let active_rows = walk.active_rows();
    let cmat = Mat::from_fn(active_rows.len(), dim, |r, j| active_rows[r][j]);
    let mut y = null_basis(&cmat, settings.rank_rtol)?;
    let optimal_face_dimension = y.ncols();

    let mut steps = 0;
    while y.ncols() > 0 {
        if steps > dim + n {
            return Err(num("vertex walk", format!("no vertex after {steps} steps")));
        }
        steps += 1;
        y = walk.step(&y)?;
    }
    let Walk {
        mut zero,
        ineq_active,
        ..
    } = walk;

    // Purification: solve the reduced system on the support exactly. Forces that the reduced
    // system forces to zero (a degenerate step brings several to zero at once) leave the
    // support and the system is solved again, so the rank condition is tested on the forces
    // that are actually loaded.
    loop {
        let sol = reduced_solve(net, &zero, &ineq_active, settings.rank_rtol)?;
        let tiny: Vec<usize> = (0..n)
            .filter(|&i| !zero[i] && sol.forces[i].abs() <= trim)
            .collect();
        if tiny.is_empty() {
            return Ok(finish(
                net,
                c,
                sol,
                zeros_at_start,
                steps,
                dim,
                optimal_face_dimension,
            ));
        }
        for i in tiny {
            zero[i] = true;
        }
    }
}

/// The walk on the optimal face: the current point, its active constraints (forces at zero,
/// extra rows at equality) and the basis N (n x dim) of the face's affine hull.
struct Walk<'a> {
    ineq: &'a [Inequality],
    nmat: Mat<f64>,
    f: Vec<f64>,
    zero: Vec<bool>,
    ineq_active: Vec<bool>,
}

impl<'a> Walk<'a> {
    /// The start point with every force at or below `tol` (and every pin) set to zero and
    /// the extra rows within `tol |g|` of their bound active.
    fn start(net: &'a ForceNetwork, nmat: Mat<f64>, start: &[f64], tol: f64) -> Walk<'a> {
        let n = net.n_forces();
        let mut f = start.to_vec();
        let mut zero = vec![false; n];
        for &p in &net.pins {
            zero[p] = true;
        }
        for (z, &fi) in zero.iter_mut().zip(&f) {
            if fi <= tol {
                *z = true;
            }
        }
        let ineq = &net.inequalities;
        let ineq_active: Vec<bool> = ineq
            .iter()
            .map(|g| g.upper - g.eval(&f) <= tol * g.norm().max(f64::MIN_POSITIVE))
            .collect();
        for (fi, &z) in f.iter_mut().zip(&zero) {
            if z {
                *fi = 0.0;
            }
        }
        Walk {
            ineq,
            nmat,
            f,
            zero,
            ineq_active,
        }
    }

    /// Row `k` of the extra rows in null-space coordinates, `g_k N`.
    fn ineq_row(&self, k: usize) -> Vec<f64> {
        let dim = self.nmat.ncols();
        let mut r = vec![0.0; dim];
        for &(i, gi) in &self.ineq[k].coeffs {
            for (j, rj) in r.iter_mut().enumerate() {
                *rj += gi * self.nmat[(i, j)];
            }
        }
        r
    }

    /// Rows of the active constraints in null-space coordinates: forces at zero, then the
    /// active extra rows.
    fn active_rows(&self) -> Vec<Vec<f64>> {
        let (n, dim) = (self.nmat.nrows(), self.nmat.ncols());
        let mut rows: Vec<Vec<f64>> = (0..n)
            .filter(|&i| self.zero[i])
            .map(|i| (0..dim).map(|j| self.nmat[(i, j)]).collect())
            .collect();
        for (k, &a) in self.ineq_active.iter().enumerate() {
            if a {
                rows.push(self.ineq_row(k));
            }
        }
        rows
    }

    /// Ratio test along `d`: the first blocking constraint (index < n a force, n + k an
    /// extra row) and the step to it; None if nothing blocks.
    fn ratio(&self, d: &[f64], tiny: f64) -> Option<(f64, usize)> {
        let n = self.f.len();
        let f = &self.f;
        let mut best: Option<(f64, usize)> = None;
        for i in 0..n {
            if !self.zero[i] && d[i] < -tiny {
                let t = f[i].max(0.0) / -d[i];
                if best.is_none_or(|b| t < b.0) {
                    best = Some((t, i));
                }
            }
        }
        for (k, g) in self.ineq.iter().enumerate() {
            if !self.ineq_active[k] {
                let gd: f64 = g.coeffs.iter().map(|&(i, c)| c * d[i]).sum();
                if gd > tiny * g.norm() {
                    let t = (g.upper - g.eval(f)).max(0.0) / gd;
                    if best.is_none_or(|b| t < b.0) {
                        best = Some((t, n + k));
                    }
                }
            }
        }
        best
    }

    /// One step along the first of the directions `y` (dim x k, in null-space coordinates)
    /// that keep every active constraint active, to the first blocking constraint, which
    /// becomes active; returns the k - 1 directions that keep it active too.
    fn step(&mut self, y: &Mat<f64>) -> Result<Mat<f64>> {
        let (n, dim) = (self.nmat.nrows(), self.nmat.ncols());
        let nmat = &self.nmat;
        // Direction d = N y_0 on the face that keeps every active constraint active.
        let mut d: Vec<f64> = (0..n)
            .map(|i| (0..dim).map(|j| nmat[(i, j)] * y[(j, 0)]).sum())
            .collect();
        for (di, &z) in d.iter_mut().zip(&self.zero) {
            if z {
                *di = 0.0;
            }
        }
        let dmax = d.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let tiny = 1e-12 * dmax.max(f64::MIN_POSITIVE);
        let (t, b) = match self.ratio(&d, tiny) {
            Some(tb) => tb,
            None => {
                for x in d.iter_mut() {
                    *x = -*x;
                }
                self.ratio(&d, tiny).ok_or_else(|| {
                    FneError::Unbounded(
                        "the optimal face contains a line: the scale rows do not bound the forces"
                            .into(),
                    )
                })?
            }
        };
        for ((fi, &z), &di) in self.f.iter_mut().zip(&self.zero).zip(&d) {
            if !z {
                *fi += t * di;
            }
        }
        // New active row in null-space coordinates, projected on the current directions.
        let row: Vec<f64> = if b < n {
            self.zero[b] = true;
            self.f[b] = 0.0;
            (0..dim).map(|j| self.nmat[(b, j)]).collect()
        } else {
            self.ineq_active[b - n] = true;
            self.ineq_row(b - n)
        };
        let k = y.ncols();
        let r: Vec<f64> = (0..k)
            .map(|c| (0..dim).map(|j| row[j] * y[(j, c)]).sum())
            .collect();
        let rn = r.iter().map(|x| x * x).sum::<f64>().sqrt();
        if rn == 0.0 {
            return Err(num(
                "vertex walk",
                "the blocking constraint does not cut the direction set",
            ));
        }
        // Householder H with H r ∥ e_0: columns 1.. of Y H span the directions orthogonal
        // to the new row.
        let mut w: Vec<f64> = r.iter().map(|x| x / rn).collect();
        w[0] += if w[0] >= 0.0 { 1.0 } else { -1.0 };
        let ww: f64 = w.iter().map(|x| x * x).sum();
        let yw: Vec<f64> = (0..dim)
            .map(|j| (0..k).map(|c| y[(j, c)] * w[c]).sum())
            .collect();
        Ok(Mat::from_fn(dim, k - 1, |j, c| {
            y[(j, c + 1)] - 2.0 * yw[j] * w[c + 1] / ww
        }))
    }
}

/// The exact solution of the reduced system on a support.
struct Reduced {
    forces: Vec<f64>,
    n_support: usize,
    rank: usize,
    rcond: f64,
    active_ineq: usize,
}

fn finish(
    net: &ForceNetwork,
    c: &[(usize, f64)],
    r: Reduced,
    zeros_at_start: usize,
    steps: usize,
    dim: usize,
    optimal_face_dimension: usize,
) -> Vertex {
    let unit = net.force_unit;
    let forces = r.forces;
    let rows = net.rows();
    let rhs = net.rhs();
    let af = rows.mul_vec(&forces);
    let equality_residual = af
        .iter()
        .zip(&rhs)
        .map(|(p, q)| (p - q).abs())
        .fold(0.0, f64::max)
        / unit;
    let min_force_relative = forces.iter().cloned().fold(0.0, f64::min) / unit;
    let inequality_violation = net
        .inequalities
        .iter()
        .map(|g| (g.eval(&forces) - g.upper).max(0.0))
        .fold(0.0, f64::max)
        / unit;
    let value_v: f64 = c.iter().map(|&(i, ci)| ci * forces[i]).sum();
    Vertex {
        value: value_v,
        n_loaded: r.n_support,
        rank_support: r.rank,
        is_vertex: r.rank == r.n_support,
        active_inequalities: r.active_ineq,
        zeros_at_start,
        steps,
        optimal_face_dimension,
        face_affine_dimension: dim,
        equality_residual,
        min_force_relative,
        inequality_violation,
        rcond: r.rcond,
        forces,
    }
}

/// Solve `A_S f_S = b` (plus the active extra rows at equality) by SVD, least norm if the
/// system is rank deficient.
fn reduced_solve(
    net: &ForceNetwork,
    zero: &[bool],
    ineq_active: &[bool],
    rank_rtol: f64,
) -> Result<Reduced> {
    let n = net.n_forces();
    let ineq = &net.inequalities;
    let support: Vec<usize> = (0..n).filter(|&i| !zero[i]).collect();
    let mut col_of = vec![usize::MAX; n];
    for (k, &i) in support.iter().enumerate() {
        col_of[i] = k;
    }
    let rows = net.rows();
    let rhs = net.rhs();
    let active_ineq: Vec<usize> = (0..ineq.len()).filter(|&k| ineq_active[k]).collect();
    let m = rows.n_rows() + active_ineq.len();
    let s = support.len();
    let mut a = Mat::<f64>::zeros(m, s);
    let mut bvec = vec![0.0; m];
    for r in 0..rows.n_rows() {
        let (cols, vals) = rows.row(r);
        for (&j, &v) in cols.iter().zip(vals) {
            if col_of[j] != usize::MAX {
                a[(r, col_of[j])] = v;
            }
        }
        bvec[r] = rhs[r];
    }
    for (q, &k) in active_ineq.iter().enumerate() {
        let r = rows.n_rows() + q;
        for &(j, v) in &ineq[k].coeffs {
            if col_of[j] != usize::MAX {
                a[(r, col_of[j])] += v;
            }
        }
        bvec[r] = ineq[k].upper;
    }
    let mut x = vec![0.0; s];
    let (mut rank, mut rcond) = (0, 0.0);
    if s > 0 && m > 0 {
        let svd = nullspace::svd::svd_seq(a.as_ref(), true, true)
            .map_err(|e| num("vertex purification (SVD)", format!("{e:?}")))?;
        let sv = &svd.s;
        let ns_ = m.min(s);
        let smax = (0..ns_).map(|i| sv[i]).fold(0.0, f64::max);
        rank = (0..ns_).filter(|&i| sv[i] > rank_rtol * smax).count();
        let u = svd.u.as_ref();
        let v = svd.v.as_ref();
        for kk in 0..rank {
            let ub: f64 = (0..m).map(|r| u[(r, kk)] * bvec[r]).sum();
            let cf = ub / sv[kk];
            for (i, xi) in x.iter_mut().enumerate() {
                *xi += cf * v[(i, kk)];
            }
        }
        if rank > 0 && smax > 0.0 {
            rcond = sv[rank - 1] / smax;
        }
    }
    let mut forces = vec![0.0; n];
    for (k, &i) in support.iter().enumerate() {
        forces[i] = x[k];
    }
    Ok(Reduced {
        forces,
        n_support: s,
        rank,
        rcond,
        active_ineq: active_ineq.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_vertex_settings_are_refused_with_the_field_named() {
        assert!(VertexSettings::default().validate().is_ok());
        for (s, field) in [
            (
                VertexSettings {
                    zero_rtol: 0.0,
                    ..Default::default()
                },
                "vertex.zero_rtol",
            ),
            (
                VertexSettings {
                    rank_rtol: f64::NAN,
                    ..Default::default()
                },
                "vertex.rank_rtol",
            ),
        ] {
            match s.validate() {
                Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
