//! Interior point without an LP: the analytic centre of the repulsive polytope,
//! `argmax Σ_j log x_j  s.t.  M x = c`, where x holds the free (unpinned) forces and one slack
//! per inequality row (`g.f + s = h`), by infeasible-start Newton (Boyd & Vandenberghe,
//! *Convex Optimization*, Alg. 10.2: backtracking on the norm of the primal-dual residual).
//!
//! Each iteration solves `(M X² Mᵀ) ν = 2 M x − c` with a sparse Cholesky factor (faer,
//! sequential): the pattern of `M Mᵀ` is that of the projector's `A Aᵀ` (plus the inequality
//! rows), ordered once (AMD on the balance block, the dense stress/scale and inequality rows
//! last) and factored symbolically once; only the numeric factorisation is repeated. The step
//! is `Δx = x − X² Mᵀ ν`. A full step makes `M x = c` hold, after which the iteration is plain
//! Newton on the feasible set.
//!
//! Any strictly positive solution is a valid start for the sampler; the centre is a deep one:
//! there `1/x` is a combination of the rows, so `Σ_j y_j / x_j` is the same (the number of
//! variables, n_v) for every feasible y, and each `x_j` is at least `1/n_v` of its largest
//! value over the polytope. The iteration stops near the centre (Newton decrement below
//! `decrement_tol`, then one full step). It is only attempted: where the analytic centre
//! does not exist (empty polytope, implicit zeros, a polytope thinner than round-off) it
//! stalls or hits its iteration cap, and the caller falls back to the max-min-force LP
//! ([`crate::lp::interior`]), which classifies the failure. Rows must be linearly independent
//! (the projector's independent rows are).

use crate::constraints::{ForceNetwork, SparseRows};
use crate::error::{FneError, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::amd;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};

/// Default [`CentreSettings::max_iterations`].
pub const DEFAULT_MAX_ITERATIONS: usize = 60;
/// Default [`CentreSettings::stall_window`].
pub const DEFAULT_STALL_WINDOW: usize = 10;
/// Default [`CentreSettings::decrement_tol`]: then every `x_j` is within a factor 2 of its
/// value at the centre's Newton step.
pub const DEFAULT_DECREMENT_TOL: f64 = 0.5;
/// Default [`CentreSettings::feasibility_tol`].
pub const DEFAULT_FEASIBILITY_TOL: f64 = 1e-11;

/// Settings of the Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct CentreSettings {
    /// Most Newton iterations (each one numeric Cholesky factorisation); at least 1. Default
    /// [`DEFAULT_MAX_ITERATIONS`].
    pub max_iterations: usize,
    /// Give up when the primal residual has not halved over this many iterations (an empty
    /// polytope or implicit zeros: some `x_j` are driven to 0 and the steps shrink). 0 never.
    /// Default [`DEFAULT_STALL_WINDOW`].
    pub stall_window: usize,
    /// Stop once `|M x − c| / max(|c|, 1)` is below `feasibility_tol` and the Newton
    /// decrement `λ = |X⁻¹ Δx|` is below this (dimensionless); in (0, 1), so that the final
    /// full step keeps every `x_j > 0`. Default [`DEFAULT_DECREMENT_TOL`].
    pub decrement_tol: f64,
    /// Relative primal residual (rows of unit norm, x in force units) counted as feasible;
    /// positive and finite. Default [`DEFAULT_FEASIBILITY_TOL`].
    pub feasibility_tol: f64,
}

impl Default for CentreSettings {
    fn default() -> Self {
        CentreSettings {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            stall_window: DEFAULT_STALL_WINDOW,
            decrement_tol: DEFAULT_DECREMENT_TOL,
            feasibility_tol: DEFAULT_FEASIBILITY_TOL,
        }
    }
}

impl CentreSettings {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        if self.max_iterations == 0 {
            return Err(FneError::setting(
                "centre.max_iterations",
                "must be at least 1 Newton iteration",
            ));
        }
        let d = self.decrement_tol;
        if !(d.is_finite() && d > 0.0 && d < 1.0) {
            return Err(FneError::setting(
                "centre.decrement_tol",
                format!("{d:e} is not in (0, 1)"),
            ));
        }
        let t = self.feasibility_tol;
        if !(t.is_finite() && t > 0.0) {
            return Err(FneError::setting(
                "centre.feasibility_tol",
                format!("{t:e} is not positive and finite"),
            ));
        }
        Ok(())
    }
}

/// The point found.
#[derive(Debug, Clone)]
pub struct Centre {
    /// Forces, in force units (all of them; pinned ones 0).
    pub forces: Vec<f64>,
    /// Smallest free force and smallest distance `(h − g.f)/|g|` to an inequality row, in
    /// force units.
    pub margin: f64,
    /// Newton iterations (= numeric factorisations).
    pub iterations: usize,
    /// `|M x − c| / max(|c|, 1)` at the end (scaled rows, force units; dimensionless).
    pub residual: f64,
    /// Newton decrement `|X⁻¹ Δx|` at the last step (dimensionless).
    pub decrement: f64,
}

/// Why the Newton iteration gave up ([`FneError::Unavailable`]).
fn gave_up(reason: impl Into<String>) -> FneError {
    FneError::Unavailable {
        method: "analytic centre".into(),
        reason: reason.into(),
    }
}

/// The centre's equality system `M x = c`: unit-norm rows on the variables (the free forces,
/// then one slack per inequality row that constrains them), right-hand sides in force units.
struct CentreSystem {
    m_rows: SparseRows,
    c: Vec<f64>,
    /// The free forces, in variable order.
    free: Vec<usize>,
    /// Balance rows among the first rows of `m_rows`.
    n_bal: usize,
    /// The force unit the variables are measured in.
    unit: f64,
}

/// The analytic centre of `{f >= 0 on the free forces, rows f = rhs, g.f <= h}` of `net`,
/// with `rows` linearly independent equality rows on the free forces (unit norm or not;
/// balance rows first, `n_balance` of them) equivalent to `A f = b`.
///
/// Errors: [`FneError::Unavailable`] says why the iteration gave up (it proves nothing about
/// the polytope); [`FneError::State`] for rows and right-hand sides that do not match;
/// [`FneError::Setting`] for bad `settings`.
pub fn analytic_centre(
    net: &ForceNetwork,
    rows: &SparseRows,
    rhs: &[f64],
    n_balance: usize,
    settings: &CentreSettings,
) -> Result<Centre> {
    settings.validate()?;
    let system = centre_system(net, rows, rhs, n_balance)?;
    newton(net.n_forces(), &system, settings)
}

/// Build `M x = c` from the equality rows and the inequality rows of `net`.
fn centre_system(
    net: &ForceNetwork,
    rows: &SparseRows,
    rhs: &[f64],
    n_balance: usize,
) -> Result<CentreSystem> {
    let n = net.n_forces();
    if rhs.len() != rows.n_rows() {
        return Err(FneError::State(format!(
            "{} right-hand sides for {} rows",
            rhs.len(),
            rows.n_rows()
        )));
    }
    let unit = if net.force_unit.is_finite() && net.force_unit > 0.0 {
        net.force_unit
    } else {
        1.0
    };
    let mut pinned = vec![false; n];
    for &p in &net.pins {
        if p < n {
            pinned[p] = true;
        }
    }
    let free: Vec<usize> = (0..n).filter(|&i| !pinned[i]).collect();
    let mut var = vec![usize::MAX; n];
    for (j, &i) in free.iter().enumerate() {
        var[i] = j;
    }
    let nf = free.len();
    let nv = nf + net.inequalities.len();
    // M (unit-norm rows, variables in force units) and c.
    let mut m_rows = SparseRows::new(nv);
    let mut c = Vec::new();
    let push = |m_rows: &mut SparseRows,
                c: &mut Vec<f64>,
                entries: Vec<(usize, f64)>,
                b: f64|
     -> Result<()> {
        let norm = entries.iter().map(|e| e.1 * e.1).sum::<f64>().sqrt();
        if !(norm.is_finite() && b.is_finite()) {
            return Err(gave_up("a row or right-hand side is not finite"));
        }
        if norm == 0.0 {
            return if b == 0.0 {
                Ok(())
            } else {
                Err(gave_up(
                    "a row without free forces has a non-zero right-hand side",
                ))
            };
        }
        m_rows.push_row(entries.into_iter().map(|(j, v)| (j, v / norm)).collect());
        c.push(b / norm / unit);
        Ok(())
    };
    let mut n_bal = 0;
    for (r, &b) in rhs.iter().enumerate() {
        let (cols, vals) = rows.row(r);
        let mut e = Vec::with_capacity(cols.len());
        for (&i, &v) in cols.iter().zip(vals) {
            if i >= n {
                return Err(FneError::State(format!("row {r} has column {i} of {n}")));
            }
            if !pinned[i] {
                e.push((var[i], v));
            }
        }
        push(&mut m_rows, &mut c, e, b)?;
        if r + 1 == n_balance {
            n_bal = c.len();
        }
    }
    for (k, g) in net.inequalities.iter().enumerate() {
        let mut e: Vec<(usize, f64)> = g
            .coeffs
            .iter()
            .filter(|&&(i, _)| i < n && !pinned[i])
            .map(|&(i, v)| (var[i], v))
            .collect();
        let gn = e.iter().map(|x| x.1 * x.1).sum::<f64>().sqrt();
        if gn == 0.0 {
            if g.upper > 0.0 {
                continue; // 0 <= h: no constraint on the free forces
            }
            return Err(gave_up(format!(
                "inequality '{}' cannot hold strictly",
                g.name
            )));
        }
        // slack s = (h − g.f)/|g| after normalisation: coefficient |g| before it
        e.push((nf + k, gn));
        push(&mut m_rows, &mut c, e, g.upper)?;
    }
    Ok(CentreSystem {
        m_rows,
        c,
        free,
        n_bal,
        unit,
    })
}

/// Infeasible-start Newton on `max Σ log x_j s.t. M x = c` from `x = 1` (module docs); `n`
/// forces in all.
fn newton(n: usize, system: &CentreSystem, settings: &CentreSettings) -> Result<Centre> {
    let CentreSystem {
        m_rows,
        c,
        free,
        n_bal,
        unit,
    } = system;
    let (n_bal, unit) = (*n_bal, *unit);
    let nv = m_rows.n_cols;
    let m = m_rows.n_rows();
    let cn = c.iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0);
    let mut x = vec![1.0; nv];
    let mut mt_nu = vec![0.0; nv];
    let mut gram = Gram::new(m_rows, n_bal)?;
    let mut d = vec![0.0; nv];
    let mut mx = vec![0.0; m];
    let mut rp = vec![0.0; m];
    let mut dx = vec![0.0; nv];
    let mut mdx = vec![0.0; m];
    let mut mt_new = vec![0.0; nv];
    let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
    let mut history = Vec::with_capacity(settings.max_iterations);
    for it in 0..settings.max_iterations {
        mul(m_rows, &x, &mut mx);
        for r in 0..m {
            rp[r] = mx[r] - c[r];
        }
        let res = norm(&rp) / cn;
        history.push(res);
        let w = settings.stall_window;
        if w > 0 && it >= w && res > settings.feasibility_tol && res > 0.5 * history[it - w] {
            return Err(gave_up(format!(
                "the Newton iteration stalled: the primal residual fell from {:.1e} to only {res:.1e} in {w} iterations (iteration {}; smallest x {:.1e} of the force unit)",
                history[it - w],
                it + 1,
                x.iter().cloned().fold(f64::INFINITY, f64::min)
            )));
        }
        for j in 0..nv {
            d[j] = x[j] * x[j];
        }
        gram.factor(m_rows, &d)?;
        let mut nu_new: Vec<f64> = (0..m).map(|r| mx[r] + rp[r]).collect();
        gram.solve(&mut nu_new);
        mul_t(m_rows, &nu_new, &mut mt_new);
        let mut lambda2 = 0.0;
        for j in 0..nv {
            dx[j] = x[j] - d[j] * mt_new[j];
            let q = dx[j] / x[j];
            lambda2 += q * q;
        }
        let lambda = lambda2.sqrt();
        if !lambda.is_finite() {
            return Err(gave_up(format!(
                "non-finite Newton step at iteration {}",
                it + 1
            )));
        }
        if res <= settings.feasibility_tol && lambda <= settings.decrement_tol {
            // λ < 1: the full step keeps every x_j > 0 (|Δx_j| <= λ x_j).
            for j in 0..nv {
                x[j] += dx[j];
            }
            mul(m_rows, &x, &mut mx);
            for r in 0..m {
                rp[r] = mx[r] - c[r];
            }
            let mut f = vec![0.0; n];
            for (j, &i) in free.iter().enumerate() {
                f[i] = x[j] * unit;
            }
            let margin = x.iter().cloned().fold(f64::INFINITY, f64::min) * unit;
            return Ok(Centre {
                forces: f,
                margin,
                iterations: it + 1,
                residual: norm(&rp) / cn,
                decrement: lambda,
            });
        }
        mul(m_rows, &dx, &mut mdx);
        // Norm of the primal-dual residual (−1/x + Mᵀν, M x − c) along the step, its dual
        // part scaled by the current x (a fixed norm: the Newton step is still a descent
        // direction, and the scaling keeps forces near 0 from dominating it).
        let r_norm = |t: f64| -> f64 {
            let mut s = 0.0;
            for j in 0..nv {
                let xt = x[j] + t * dx[j];
                let rd = x[j] * (-1.0 / xt + (1.0 - t) * mt_nu[j] + t * mt_new[j]);
                s += rd * rd;
            }
            for r in 0..m {
                let v = rp[r] + t * mdx[r];
                s += v * v;
            }
            s.sqrt()
        };
        let r0 = r_norm(0.0);
        let mut t: f64 = 1.0;
        for j in 0..nv {
            if dx[j] < 0.0 {
                t = t.min(-0.99 * x[j] / dx[j]);
            }
        }
        while t > 1e-12 && r_norm(t) > (1.0 - 0.01 * t) * r0 {
            t *= 0.5;
        }
        if t <= 1e-12 {
            return Err(gave_up(format!(
                "the Newton iteration stalled at iteration {} (primal residual {res:.1e}, smallest x {:.1e})",
                it + 1,
                x.iter().cloned().fold(f64::INFINITY, f64::min)
            )));
        }
        for j in 0..nv {
            x[j] += t * dx[j];
            mt_nu[j] = (1.0 - t) * mt_nu[j] + t * mt_new[j];
        }
    }
    Err(gave_up(format!(
        "no convergence in {} Newton iterations",
        settings.max_iterations
    )))
}

/// out = M x.
fn mul(m: &SparseRows, x: &[f64], out: &mut [f64]) {
    for (r, o) in out.iter_mut().enumerate() {
        let (c, v) = m.row(r);
        *o = c.iter().zip(v).map(|(&j, &a)| a * x[j]).sum();
    }
}

/// out = Mᵀ y.
fn mul_t(m: &SparseRows, y: &[f64], out: &mut [f64]) {
    out.iter_mut().for_each(|o| *o = 0.0);
    for (r, &yr) in y.iter().enumerate() {
        let (c, v) = m.row(r);
        for (&j, &a) in c.iter().zip(v) {
            out[j] += a * yr;
        }
    }
}

/// Cholesky factors of `M D Mᵀ` for changing diagonal weights D, on one symbolic analysis.
struct Gram {
    /// CSC of M: column pointers, row indices and values.
    col_ptr: Vec<usize>,
    col_rows: Vec<usize>,
    col_vals: Vec<f64>,
    /// Lower triangle of `M Mᵀ` (pattern).
    pattern: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
    acc: Vec<f64>,
}

impl Gram {
    fn new(m: &SparseRows, n_balance: usize) -> Result<Gram> {
        let nv = m.n_cols;
        let mr = m.n_rows();
        let mut col_ptr = vec![0usize; nv + 1];
        for &j in &m.cols {
            col_ptr[j + 1] += 1;
        }
        for j in 0..nv {
            col_ptr[j + 1] += col_ptr[j];
        }
        let mut fill = col_ptr.clone();
        let mut col_rows = vec![0usize; m.cols.len()];
        let mut col_vals = vec![0.0; m.cols.len()];
        for r in 0..mr {
            let (c, v) = m.row(r);
            for (&j, &x) in c.iter().zip(v) {
                col_rows[fill[j]] = r;
                col_vals[fill[j]] = x;
                fill[j] += 1;
            }
        }
        // Pattern of the lower triangle, column j = rows i >= j sharing a column with row j.
        let mut p_ptr = vec![0usize];
        let mut p_rows: Vec<usize> = Vec::new();
        let mut mark = vec![usize::MAX; mr];
        let mut list = Vec::new();
        for j in 0..mr {
            let (c, _) = m.row(j);
            for &col in c {
                for &i in &col_rows[col_ptr[col]..col_ptr[col + 1]] {
                    if i >= j && mark[i] != j {
                        mark[i] = j;
                        list.push(i);
                    }
                }
            }
            list.sort_unstable();
            p_rows.extend_from_slice(&list);
            list.clear();
            p_ptr.push(p_rows.len());
        }
        // Ordering: AMD on the balance block, the other (dense) rows last.
        let mut fwd: Vec<usize> = (0..mr).collect();
        if n_balance > 1 {
            let mut b_ptr = vec![0usize];
            let mut b_rows = Vec::new();
            for j in 0..n_balance {
                b_rows.extend(
                    p_rows[p_ptr[j]..p_ptr[j + 1]]
                        .iter()
                        .filter(|&&i| i < n_balance),
                );
                b_ptr.push(b_rows.len());
            }
            let nnz = b_rows.len();
            let bp = SymbolicSparseColMat::new_checked(n_balance, n_balance, b_ptr, None, b_rows);
            let mut perm = vec![0usize; n_balance];
            let mut perm_inv = vec![0usize; n_balance];
            let mut mem =
                MemBuffer::try_new(amd::order_maybe_unsorted_scratch::<usize>(n_balance, nnz))
                    .map_err(|_| gave_up("out of memory for the AMD ordering"))?;
            amd::order_maybe_unsorted(
                &mut perm,
                &mut perm_inv,
                bp.as_ref(),
                amd::Control::default(),
                MemStack::new(&mut mem),
            )
            .map_err(|e| gave_up(format!("AMD ordering: {e:?}")))?;
            fwd[..n_balance].copy_from_slice(&perm);
        }
        let mut inv = vec![0usize; mr];
        for (i, &f) in fwd.iter().enumerate() {
            inv[f] = i;
        }
        let nnz = p_rows.len();
        let pattern = SymbolicSparseColMat::new_checked(mr, mr, p_ptr, None, p_rows);
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            Side::Lower,
            SymmetricOrdering::Custom(PermRef::new_checked(&fwd, &inv, mr)),
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| gave_up(format!("symbolic Cholesky: {e:?}")))?;
        let mut l_values = Vec::new();
        l_values
            .try_reserve_exact(symbolic.len_val())
            .map_err(|_| gave_up("out of memory for the Cholesky factor"))?;
        l_values.resize(symbolic.len_val(), 0.0);
        let factor_req =
            symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        let solve_req: StackReq = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
        let oom = |_| gave_up("out of memory for the Cholesky work space");
        Ok(Gram {
            col_ptr,
            col_rows,
            col_vals,
            pattern,
            values: vec![0.0; nnz],
            symbolic,
            l_values,
            factor_mem: MemBuffer::try_new(factor_req).map_err(oom)?,
            solve_mem: MemBuffer::try_new(solve_req).map_err(oom)?,
            acc: vec![0.0; mr],
        })
    }

    /// Factor `M diag(d) Mᵀ`.
    fn factor(&mut self, m: &SparseRows, d: &[f64]) -> Result<()> {
        let mr = m.n_rows();
        if mr == 0 {
            return Ok(());
        }
        let p_ptr = self.pattern.col_ptr();
        let p_rows = self.pattern.row_idx();
        for j in 0..mr {
            let (c, v) = m.row(j);
            for (&col, &ajc) in c.iter().zip(v) {
                let w = ajc * d[col];
                for k in self.col_ptr[col]..self.col_ptr[col + 1] {
                    let i = self.col_rows[k];
                    if i >= j {
                        self.acc[i] += w * self.col_vals[k];
                    }
                }
            }
            let (lo, hi) = (p_ptr[j], p_ptr[j + 1]);
            for (v, &i) in self.values[lo..hi].iter_mut().zip(&p_rows[lo..hi]) {
                *v = self.acc[i];
                self.acc[i] = 0.0;
            }
        }
        let mat = SparseColMatRef::<'_, usize, f64>::new(self.pattern.as_ref(), &self.values);
        self.symbolic
            .factorize_numeric_llt(
                &mut self.l_values,
                mat,
                Side::Lower,
                LltRegularization::default(),
                Par::Seq,
                MemStack::new(&mut self.factor_mem),
                Default::default(),
            )
            .map_err(|e| gave_up(format!("Cholesky of M X² Mᵀ: {e:?}")))?;
        Ok(())
    }

    /// y <- (M D Mᵀ)⁻¹ y with the last factor.
    fn solve(&mut self, y: &mut [f64]) {
        let mr = y.len();
        if mr == 0 {
            return;
        }
        let rhs = MatMut::from_column_major_slice_mut(y, mr, 1);
        LltRef::<'_, usize, f64>::new(&self.symbolic, &self.l_values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(&mut self.solve_mem),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_centre_settings_are_refused_with_the_field_named() {
        let d = CentreSettings::default();
        assert!(d.validate().is_ok());
        for (s, field) in [
            (
                CentreSettings {
                    max_iterations: 0,
                    ..d
                },
                "centre.max_iterations",
            ),
            (
                CentreSettings {
                    decrement_tol: 1.0,
                    ..d
                },
                "centre.decrement_tol",
            ),
            (
                CentreSettings {
                    feasibility_tol: f64::INFINITY,
                    ..d
                },
                "centre.feasibility_tol",
            ),
        ] {
            match s.validate() {
                Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
