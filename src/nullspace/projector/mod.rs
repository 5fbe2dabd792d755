//! Projected null-space route, for packings without a local basis and too large for a dense
//! one: hit-and-run directions `d = P g` with `g ~ N(0, I)` on the free forces and
//! `P = I - Aᵀ (A Aᵀ)⁻¹ A` the orthogonal projector onto null(A), applied with a sparse
//! Cholesky factor of `A Aᵀ` (faer, sequential, hence bit-reproducible). No basis is stored:
//! memory is O(nnz A + nnz L + n B) for batches of B directions.
//!
//! - Rows: the balance and scale/stress rows restricted to the free (unpinned) forces, each
//!   scaled to unit Euclidean norm (null(A) and the solution set do not change; `A Aᵀ` then has
//!   unit diagonal). Pinned forces are removed as columns, so `d_i = 0` exactly for them and
//!   a pinned force stays 0.
//! - Ordering: AMD on the balance block, the (dense) scale rows last, so a dependency among
//!   the balance rows shows up among the balance pivots.
//! - Rank: rows may be dependent (a periodic balance block has rank dN − d; floppy clusters
//!   add more). A pivot at or below `pivot_tol` (a row whose Schur complement is round-off,
//!   i.e. that depends on the rows eliminated before it) is replaced by 4 (static pivoting).
//!   For such a row j and the left null vector w of A with `w_j = 1` that involves only
//!   earlier rows, `wᵀ A g = 0` forces `y_j = 0` in `(A Aᵀ + E) y = A g`, so `Aᵀ y` is still
//!   the exact projection. The replaced pivots count the dependent rows; the others are an
//!   independent set, handed to the LPs.
//! - Refinement: `p <- p - Aᵀ (A Aᵀ)⁻¹ A p` is repeated until `|A p| / |p| < refine_tol`
//!   for every direction of the batch (one solve is the rule; near-dependent rows need more).
//!
//! Cost per direction: O(nnz A + nnz L) for the projection, batched (one multi-column solve
//! for B directions), plus O(n) for the chord.

#![warn(missing_docs)]

use crate::constraints::{ForceNetwork, SparseRows};
use crate::error::{FneError, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::cholesky::{LltRef, SymbolicCholesky};
use faer::sparse::linalg::SupernodalThreshold;
use faer::{Conj, MatMut, Par};
use serde::Serialize;
use std::time::Instant;

mod dense_basis;
mod factor;
mod rows;
#[cfg(test)]
mod tests;

use factor::Factor;
use rows::ScaledRows;

/// Default [`ProjectorSettings::pivot_tol`].
pub const DEFAULT_PIVOT_TOL: f64 = 1e-11;
/// Default [`ProjectorSettings::refine_tol`].
pub const DEFAULT_REFINE_TOL: f64 = 1e-13;
/// Default [`ProjectorSettings::max_solves`].
pub const DEFAULT_MAX_SOLVES: usize = 5;
/// Default [`ProjectorSettings::fail_tol`].
pub const DEFAULT_FAIL_TOL: f64 = 1e-10;
/// Default [`ProjectorSettings::batch_doubles`] (2^22, 32 MB of directions).
pub const DEFAULT_BATCH_DOUBLES: usize = 1 << 22;

/// Settings of the projector. Tolerances are dimensionless (rows of unit norm).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct ProjectorSettings {
    /// Pivots of the unit-diagonal `A Aᵀ` at or below this count as dependent rows; in
    /// (0, 1). Default [`DEFAULT_PIVOT_TOL`].
    pub pivot_tol: f64,
    /// Refinement target: `|A p| / |p|` of every projected direction; positive. Default
    /// [`DEFAULT_REFINE_TOL`].
    pub refine_tol: f64,
    /// Most solves per projection (the first included); at least 1. Default
    /// [`DEFAULT_MAX_SOLVES`].
    pub max_solves: usize,
    /// A projection still above this after `max_solves` is a numerical error; positive.
    /// Default [`DEFAULT_FAIL_TOL`].
    pub fail_tol: f64,
    /// Doubles per batch of directions (n B): B = clamp(batch_doubles / n, 8, 64); at least
    /// 1. Default [`DEFAULT_BATCH_DOUBLES`].
    pub batch_doubles: usize,
}

impl Default for ProjectorSettings {
    fn default() -> Self {
        ProjectorSettings {
            pivot_tol: DEFAULT_PIVOT_TOL,
            refine_tol: DEFAULT_REFINE_TOL,
            max_solves: DEFAULT_MAX_SOLVES,
            fail_tol: DEFAULT_FAIL_TOL,
            batch_doubles: DEFAULT_BATCH_DOUBLES,
        }
    }
}

impl ProjectorSettings {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        let p = self.pivot_tol;
        if !(p.is_finite() && p > 0.0 && p < 1.0) {
            return Err(FneError::setting(
                "projector.pivot_tol",
                format!("{p:e} is not in (0, 1)"),
            ));
        }
        for (name, v) in [
            ("projector.refine_tol", self.refine_tol),
            ("projector.fail_tol", self.fail_tol),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(FneError::setting(
                    name,
                    format!("{v:e} is not positive and finite"),
                ));
            }
        }
        if self.max_solves == 0 {
            return Err(FneError::setting(
                "projector.max_solves",
                "must be at least 1 solve",
            ));
        }
        if self.batch_doubles == 0 {
            return Err(FneError::setting(
                "projector.batch_doubles",
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// Facts about the factorisation, for summaries.
#[derive(Debug, Clone, Serialize)]
pub struct FactorReport {
    /// Rows of the factored system (non-empty balance + scale rows on the free forces).
    pub n_rows: usize,
    /// Of which balance rows.
    pub n_balance_rows: usize,
    /// nnz of `A` (free columns).
    pub nnz_a: usize,
    /// nnz of the lower triangle of `A Aᵀ`.
    pub nnz_aat: usize,
    /// Stored entries of the Cholesky factor L.
    pub nnz_l: usize,
    /// Whether faer chose the supernodal factorisation.
    pub supernodal: bool,
    /// Whether a simplicial pass had to find dependent rows first (see [`Projector::new`]).
    pub detection_pass: bool,
    /// Seconds for forming `A Aᵀ`, ordering and factoring.
    pub factor_seconds: f64,
    /// Rows found dependent (dropped as known, detected, or with a replaced pivot).
    pub dependent_rows: usize,
    /// How many of the dependent rows are balance rows.
    pub dependent_balance_rows: usize,
    /// Smallest pivot kept (of the unit-diagonal `A Aᵀ`); the gap to `pivot_tol` says how clear
    /// the rank decision was.
    pub smallest_kept_pivot: f64,
}

/// Outcome of one projection (or correction).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Refinement {
    /// Solves used.
    pub solves: usize,
    /// Largest `|A p| / |p|` over the batch after the last solve (for a correction:
    /// `|A f - b| / |b|` on the scaled rows).
    pub residual: f64,
}

/// Work space of projections (reused between batches).
#[derive(Default)]
pub struct ProjectionWork {
    r: Vec<f64>,
    mem: Option<(usize, MemBuffer)>,
}

impl std::fmt::Debug for ProjectionWork {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ProjectionWork({} doubles)", self.r.len())
    }
}

/// The projector onto null(A) of a force network (see the module docs).
pub struct Projector {
    n_forces: usize,
    /// Unit-norm rows on the free forces (CSR): balance rows first, then scale rows.
    rows: SparseRows,
    /// Right-hand side of `rows` (scaled like the rows).
    rhs: Vec<f64>,
    /// Index in `ForceNetwork::rows()` of each row.
    origin: Vec<usize>,
    /// Whether row r (of `rows`) was found dependent.
    dependent: Vec<bool>,
    pinned: Vec<bool>,
    /// The pins the projector was built for (sorted).
    pins: Vec<usize>,
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    settings: ProjectorSettings,
    /// Facts about the factorisation, for summaries.
    pub report: FactorReport,
}

impl std::fmt::Debug for Projector {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Projector")
            .field("n_forces", &self.n_forces)
            .field("report", &self.report)
            .finish()
    }
}

fn numerical(stage: &str, detail: impl std::fmt::Display) -> FneError {
    FneError::Numerical {
        stage: stage.into(),
        detail: detail.to_string(),
    }
}

impl Projector {
    /// Factor `A Aᵀ` of the equality rows of `net` (pinned forces removed as columns).
    ///
    /// Dependent rows: a periodic packing's known d are dropped first; faer's supernodal
    /// factor (chosen for large systems) mishandles replaced pivots, so when it meets one a
    /// simplicial factorisation (which handles them) detects the dependent rows, they are
    /// dropped and the rest is factored again.
    pub fn new(net: &ForceNetwork, settings: &ProjectorSettings) -> Result<Projector> {
        settings.validate()?;
        let t0 = Instant::now();
        let n = net.n_forces();
        let mut pinned = vec![false; n];
        for &p in &net.pins {
            if p >= n {
                return Err(FneError::setting("pins", format!("pin {p} is not a force")));
            }
            pinned[p] = true;
        }
        let all = ScaledRows::of(net, &pinned)?;
        let n_balance = all.n_balance;
        let drop = all.known_dependent(net);
        let mut dropped = drop.iter().filter(|&&x| x).count();
        let mut kept = all.without(&drop, n_balance);
        // faer's supernodal LLᵀ does not apply the pivot replacement correctly (the factor
        // is wrong when A Aᵀ is singular), the simplicial one does. So: the automatic choice
        // first; if it is supernodal and meets a tiny or replaced pivot, a simplicial
        // factorisation finds the dependent rows, which are dropped before refactoring.
        let pivot_tol = settings.pivot_tol;
        let mut factor = Factor::new(&kept.rows, kept.n_balance, pivot_tol, Default::default())?;
        let detection_pass = factor.supernodal && !factor.clean;
        if detection_pass {
            let simplicial = SupernodalThreshold::FORCE_SIMPLICIAL;
            let detect = Factor::new(&kept.rows, kept.n_balance, pivot_tol, simplicial)?;
            let dependent = detect.dependent.clone();
            let again = if dependent.iter().any(|&x| x) {
                // Balance rows are counted by index below the full set's n_balance.
                let k2 = kept.without(&dependent, n_balance);
                let f2 = Factor::new(&k2.rows, k2.n_balance, pivot_tol, Default::default())?;
                if f2.clean || !f2.supernodal {
                    dropped += dependent.iter().filter(|&&x| x).count();
                    kept = k2;
                    Some(f2)
                } else {
                    None
                }
            } else {
                None
            };
            factor = again.unwrap_or(detect);
        }
        let n_bal = kept.n_balance;
        let regularised = factor.dependent.iter().filter(|&&x| x).count();
        let regularised_balance = factor.dependent[..n_bal].iter().filter(|&&x| x).count();
        let report = FactorReport {
            n_rows: kept.rows.n_rows() + dropped,
            n_balance_rows: n_balance,
            nnz_a: kept.rows.cols.len(),
            nnz_aat: factor.nnz_aat,
            nnz_l: factor.symbolic.len_val(),
            supernodal: factor.supernodal,
            detection_pass,
            factor_seconds: t0.elapsed().as_secs_f64(),
            dependent_rows: dropped + regularised,
            dependent_balance_rows: n_balance - n_bal + regularised_balance,
            smallest_kept_pivot: factor.smallest_kept_pivot,
        };
        let mut pins = net.pins.clone();
        pins.sort_unstable();
        pins.dedup();
        Ok(Projector {
            n_forces: n,
            rows: kept.rows,
            rhs: kept.rhs,
            origin: kept.origin,
            dependent: factor.dependent,
            pinned,
            pins,
            symbolic: factor.symbolic,
            values: factor.values,
            settings: *settings,
            report,
        })
    }

    /// Number of forces n (columns of A, pinned ones included).
    pub fn n_forces(&self) -> usize {
        self.n_forces
    }

    /// The pins (sorted) this projector was built for.
    pub fn pins(&self) -> &[usize] {
        &self.pins
    }

    /// Whether force i is pinned to zero (never moved).
    pub fn is_pinned(&self, i: usize) -> bool {
        self.pinned[i]
    }

    /// Rank of the full system (balance + scale + pins).
    pub fn rank(&self) -> usize {
        self.report.n_rows - self.report.dependent_rows + self.pins.len()
    }

    /// Rank of the balance block on the free forces.
    pub fn balance_rank(&self) -> usize {
        self.report.n_balance_rows - self.report.dependent_balance_rows
    }

    /// Dimension of the polytope, `n - rank`.
    pub fn dimension(&self) -> usize {
        self.n_forces - self.rank()
    }

    /// Directions per batch, B = clamp(batch_doubles / n, 8, 64).
    pub fn batch_size(&self) -> usize {
        (self.settings.batch_doubles / self.n_forces.max(1)).clamp(8, 64)
    }

    /// Independent equality rows equivalent to `A f = b` (unscaled rows of
    /// `ForceNetwork::rows()`: the independent balance/scale rows, then the pins), for LPs.
    pub fn lp_equalities(&self, net: &ForceNetwork) -> (Vec<Vec<(usize, f64)>>, Vec<f64>) {
        let all = net.rows();
        let rhs = net.rhs();
        let mb = net.balance.n_rows() + net.scale.n_rows();
        let mut sel: Vec<usize> = self
            .origin
            .iter()
            .zip(&self.dependent)
            .filter(|(_, &d)| !d)
            .map(|(&o, _)| o)
            .collect();
        sel.extend(mb..all.n_rows());
        (
            crate::constraints::selected_rows(&all, &sel),
            sel.iter().map(|&r| rhs[r]).collect(),
        )
    }

    /// The independent factored rows (unit norm, on the free forces, balance rows first) with
    /// their right-hand sides and the number of balance rows among them: equality rows
    /// equivalent to `A f = b` on the free forces, for [`crate::lp::centre`].
    pub fn independent_rows(&self, net: &ForceNetwork) -> (SparseRows, Vec<f64>, usize) {
        let mb = net.balance.n_rows();
        let mut rows = SparseRows::new(self.n_forces);
        let mut rhs = Vec::new();
        let mut n_balance = 0;
        for k in 0..self.rows.n_rows() {
            if self.dependent[k] {
                continue;
            }
            let (c, v) = self.rows.row(k);
            rows.push_row(c.iter().cloned().zip(v.iter().cloned()).collect());
            rhs.push(self.rhs[k]);
            if self.origin[k] < mb {
                n_balance += 1;
            }
        }
        (rows, rhs, n_balance)
    }

    /// Whether the row-space component of the all-ones vector, `w = Aᵀ y` with
    /// `y = (A Aᵀ)⁻¹ A 1`, is strictly positive on every free force. Then no non-zero `f >= 0`
    /// has `A f = 0` (it would give `0 = yᵀ A f = wᵀ f > 0`), so the repulsive polytope is
    /// bounded (whatever the inequality rows). `false` proves nothing. One solve.
    pub fn ones_certify_bounded(&self, work: &mut ProjectionWork) -> Result<bool> {
        let (n, m) = (self.n_forces, self.rows.n_rows());
        if m == 0 {
            return Ok(false);
        }
        let ones: Vec<f64> = (0..n)
            .map(|i| if self.pinned[i] { 0.0 } else { 1.0 })
            .collect();
        let mut y = vec![0.0; m];
        self.apply(&ones, 1, &mut y);
        self.solve(&mut y, 1, work)?;
        // w = Aᵀ y (sub_transpose subtracts)
        let mut w = vec![0.0; n];
        self.sub_transpose(&y, 1, &mut w);
        let big = w.iter().fold(0.0f64, |a, &x| a.max(x.abs()));
        Ok(big.is_finite() && big > 0.0 && (0..n).all(|i| self.pinned[i] || -w[i] > 1e-6 * big))
    }

    /// out (m x k) = A x (x: n x k), column-major.
    fn apply(&self, x: &[f64], k: usize, out: &mut [f64]) {
        let (n, m) = (self.n_forces, self.rows.n_rows());
        for c in 0..k {
            let xc = &x[c * n..(c + 1) * n];
            for r in 0..m {
                let (cols, vals) = self.rows.row(r);
                out[c * m + r] = cols.iter().zip(vals).map(|(&j, &a)| a * xc[j]).sum();
            }
        }
    }

    /// x (n x k) -= Aᵀ y (y: m x k), column-major.
    fn sub_transpose(&self, y: &[f64], k: usize, x: &mut [f64]) {
        let (n, m) = (self.n_forces, self.rows.n_rows());
        for c in 0..k {
            let xc = &mut x[c * n..(c + 1) * n];
            for r in 0..m {
                let yr = y[c * m + r];
                if yr == 0.0 {
                    continue;
                }
                let (cols, vals) = self.rows.row(r);
                for (&j, &a) in cols.iter().zip(vals) {
                    xc[j] -= a * yr;
                }
            }
        }
    }

    /// y <- (A Aᵀ)⁻¹ y in place (m x k, column-major).
    fn solve(&self, y: &mut [f64], k: usize, work: &mut ProjectionWork) -> Result<()> {
        let m = self.rows.n_rows();
        if m == 0 {
            return Ok(());
        }
        let fresh = !matches!(&work.mem, Some((cols, _)) if *cols == k);
        if fresh {
            let req: StackReq = self.symbolic.solve_in_place_scratch::<f64>(k, Par::Seq);
            let buf = MemBuffer::try_new(req)
                .map_err(|_| numerical("projection", "out of memory for the solve"))?;
            work.mem = Some((k, buf));
        }
        let (_, buf) = work
            .mem
            .as_mut()
            .ok_or_else(|| numerical("projection", "no solve work space"))?;
        let rhs = MatMut::from_column_major_slice_mut(y, m, k);
        LltRef::<'_, usize, f64>::new(&self.symbolic, &self.values).solve_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(buf),
        );
        Ok(())
    }

    /// Project the k columns of `g` (n x k, column-major) onto null(A) in place, with
    /// iterative refinement; pinned entries are set to 0 first.
    pub fn project(
        &self,
        g: &mut [f64],
        k: usize,
        work: &mut ProjectionWork,
    ) -> Result<Refinement> {
        let (n, m) = (self.n_forces, self.rows.n_rows());
        if g.len() != n * k {
            return Err(numerical(
                "projection",
                format!("{} values for {k} directions of {n} forces", g.len()),
            ));
        }
        if self.dimension() == 0 {
            // null(A) = {0}: every projection is the zero vector (refining would only
            // project round-off, whose residual relative to itself is of order 1)
            g.iter_mut().for_each(|x| *x = 0.0);
            return Ok(Refinement::default());
        }
        for c in 0..k {
            for (i, x) in g[c * n..(c + 1) * n].iter_mut().enumerate() {
                if self.pinned[i] {
                    *x = 0.0;
                }
            }
        }
        let mut r = std::mem::take(&mut work.r);
        r.resize(m * k, 0.0);
        let mut out = Refinement::default();
        loop {
            self.apply(g, k, &mut r);
            let mut worst: f64 = 0.0;
            for c in 0..k {
                let rn = r[c * m..(c + 1) * m]
                    .iter()
                    .map(|x| x * x)
                    .sum::<f64>()
                    .sqrt();
                let pn = g[c * n..(c + 1) * n]
                    .iter()
                    .map(|x| x * x)
                    .sum::<f64>()
                    .sqrt();
                if pn > 0.0 {
                    worst = worst.max(rn / pn);
                }
            }
            out.residual = worst;
            if worst < self.settings.refine_tol || out.solves >= self.settings.max_solves {
                break;
            }
            self.solve(&mut r, k, work)?;
            self.sub_transpose(&r, k, g);
            out.solves += 1;
        }
        work.r = r;
        if out.residual.is_nan() || out.residual > self.settings.fail_tol {
            return Err(numerical(
                "projection onto null(A)",
                format!(
                    "|A p|/|p| = {:.3e} after {} solves (rows nearly dependent: pivot tolerance {:.1e})",
                    out.residual, out.solves, self.settings.pivot_tol
                ),
            ));
        }
        Ok(out)
    }

    /// Move `f` onto `A f = b` by the least-norm correction `f -= Aᵀ (A Aᵀ)⁻¹ (A f - b)`:
    /// always one solve (unless the residual is exactly 0), then more while
    /// `|A f - b| / |b|` (scaled rows) is above the refinement target and still halving;
    /// pinned forces are set to 0.
    pub fn correct(&self, f: &mut [f64], work: &mut ProjectionWork) -> Result<Refinement> {
        let (n, m) = (self.n_forces, self.rows.n_rows());
        if f.len() != n {
            return Err(numerical(
                "correction",
                format!("{} forces, expected {n}", f.len()),
            ));
        }
        for (i, x) in f.iter_mut().enumerate() {
            if self.pinned[i] {
                *x = 0.0;
            }
        }
        let bn = self
            .rhs
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let mut r = std::mem::take(&mut work.r);
        r.resize(m, 0.0);
        let mut out = Refinement::default();
        let mut last = f64::INFINITY;
        loop {
            self.apply(f, 1, &mut r);
            for (x, b) in r.iter_mut().zip(&self.rhs) {
                *x -= b;
            }
            let res = r.iter().map(|x| x * x).sum::<f64>().sqrt() / bn;
            out.residual = res;
            if res == 0.0
                || (out.solves > 0 && res < self.settings.refine_tol)
                || res >= 0.5 * last
                || out.solves >= self.settings.max_solves
            {
                break;
            }
            last = res;
            self.solve(&mut r, 1, work)?;
            self.sub_transpose(&r, 1, f);
            out.solves += 1;
        }
        work.r = r;
        Ok(out)
    }

    /// The least-norm solution of `A f = b` (free forces; pinned ones 0).
    pub fn least_norm_solution(&self, work: &mut ProjectionWork) -> Result<(Vec<f64>, Refinement)> {
        let mut f = vec![0.0; self.n_forces];
        let r = self.correct(&mut f, work)?;
        Ok((f, r))
    }
}
