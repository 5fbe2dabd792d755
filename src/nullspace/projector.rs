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

use crate::constraints::{ForceNetwork, SparseRows};
use crate::error::{FneError, Result};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::{amd, SupernodalThreshold};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};
use serde::Serialize;
use std::time::Instant;

/// Settings of the projector.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct ProjectorSettings {
    /// Pivots of the unit-diagonal `A Aᵀ` at or below this count as dependent rows. Default 1e-11.
    pub pivot_tol: f64,
    /// Refinement target: `|A p| / |p|` of every projected direction (dimensionless, rows of
    /// unit norm). Default 1e-13.
    pub refine_tol: f64,
    /// Most solves per projection (the first included). Default 5.
    pub max_solves: usize,
    /// A projection still above this after `max_solves` is a numerical error. Default 1e-10.
    pub fail_tol: f64,
    /// Doubles per batch of directions (n B): B = clamp(batch_doubles / n, 8, 64). Default 2^22.
    pub batch_doubles: usize,
}

impl Default for ProjectorSettings {
    fn default() -> Self {
        ProjectorSettings {
            pivot_tol: 1e-11,
            refine_tol: 1e-13,
            max_solves: 5,
            fail_tol: 1e-10,
            batch_doubles: 1 << 22,
        }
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
    /// Rows found dependent (replaced pivots), and how many of them are balance rows.
    pub dependent_rows: usize,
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
    /// An orthonormal basis (column-major n x D, D = [`Self::dimension`]) of null(A): D Gaussian
    /// directions from a fixed stream, projected in batches, then a Householder QR; and
    /// `max |A Q|` relative to the largest entry of A. Q is orthonormal by construction; a
    /// residual far above round-off means the D columns did not span a D-dimensional subspace
    /// of null(A) (a rank the projector misjudged), and the caller must not use Q.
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
        let mut q = crate::nullspace::basis::thin_q(g);
        project_columns(&mut q)?;
        let q = crate::nullspace::basis::thin_q(q);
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

    /// Factor `A Aᵀ` of the equality rows of `net` (pinned forces removed as columns).
    ///
    /// Dependent rows: a periodic packing's known d are dropped first; faer's supernodal
    /// factor (chosen for large systems) mishandles replaced pivots, so when it meets one a
    /// simplicial factorisation (which handles them) detects the dependent rows, they are
    /// dropped and the rest is factored again.
    pub fn new(net: &ForceNetwork, settings: &ProjectorSettings) -> Result<Projector> {
        let t0 = Instant::now();
        let n = net.n_forces();
        let mut pinned = vec![false; n];
        for &p in &net.pins {
            if p >= n {
                return Err(FneError::setting("pins", format!("pin {p} is not a force")));
            }
            pinned[p] = true;
        }
        let mb = net.balance.n_rows();
        let mut rows = SparseRows::new(n);
        let mut rhs = Vec::new();
        let mut origin = Vec::new();
        let mut n_balance = 0;
        for (block, r0, bvals) in [
            (&net.balance, 0, None),
            (&net.scale, mb, Some(&net.scale_rhs)),
        ] {
            for r in 0..block.n_rows() {
                let b = bvals.map_or(0.0, |v| v[r]);
                let (c, v) = block.row(r);
                let entries: Vec<(usize, f64)> = c
                    .iter()
                    .zip(v)
                    .filter(|(&j, _)| !pinned[j])
                    .map(|(&j, &x)| (j, x))
                    .collect();
                let norm = entries.iter().map(|e| e.1 * e.1).sum::<f64>().sqrt();
                if norm.is_nan() || norm <= 0.0 {
                    if b != 0.0 {
                        return Err(FneError::Inconsistent(format!(
                            "equality row {} has right-hand side {b:e} but no free force",
                            r0 + r
                        )));
                    }
                    continue;
                }
                rows.push_row(entries.into_iter().map(|(j, x)| (j, x / norm)).collect());
                rhs.push(b / norm);
                origin.push(r0 + r);
                if r0 == 0 {
                    n_balance += 1;
                }
            }
        }
        // Known dependencies: in a packing without walls (periodic) every contact enters
        // the balance of its two particles with opposite signs, so each component of the
        // balance rows sums to zero and one particle's d rows are redundant.
        let d = net.dimension.max(1);
        let mut drop = vec![false; rows.n_rows()];
        if net.periodic && balance_sums_vanish(net) {
            if let Some(last) = origin[..n_balance].last().map(|&r| r / d) {
                for (k, &o) in origin[..n_balance].iter().enumerate() {
                    if o / d == last {
                        drop[k] = true;
                    }
                }
            }
        }
        let keep = |rows: &SparseRows, rhs: &[f64], origin: &[usize], drop: &[bool]| {
            let mut r2 = SparseRows::new(n);
            let (mut b2, mut o2) = (Vec::new(), Vec::new());
            let mut nb = 0;
            for k in 0..rows.n_rows() {
                if drop[k] {
                    continue;
                }
                let (c, v) = rows.row(k);
                r2.push_row(c.iter().cloned().zip(v.iter().cloned()).collect());
                b2.push(rhs[k]);
                o2.push(origin[k]);
                if k < n_balance {
                    nb += 1;
                }
            }
            (r2, b2, o2, nb)
        };
        let mut dropped = drop.iter().filter(|&&x| x).count();
        let (mut rows, mut rhs, mut origin, mut n_bal) = keep(&rows, &rhs, &origin, &drop);
        // faer's supernodal LLᵀ does not apply the pivot replacement correctly (the factor
        // is wrong when A Aᵀ is singular), the simplicial one does. So: the automatic choice
        // first; if it is supernodal and meets a tiny or replaced pivot, a simplicial
        // factorisation finds the dependent rows, which are dropped before refactoring.
        let mut factor = Factor::new(&rows, n_bal, settings.pivot_tol, Default::default())?;
        let detection_pass = factor.supernodal && !factor.clean;
        if detection_pass {
            let detect = Factor::new(
                &rows,
                n_bal,
                settings.pivot_tol,
                SupernodalThreshold::FORCE_SIMPLICIAL,
            )?;
            let dependent = detect.dependent.clone();
            let again = if dependent.iter().any(|&x| x) {
                let (r2, b2, o2, nb2) = keep(&rows, &rhs, &origin, &dependent);
                let f2 = Factor::new(&r2, nb2, settings.pivot_tol, Default::default())?;
                if f2.clean || !f2.supernodal {
                    dropped += dependent.iter().filter(|&&x| x).count();
                    (rows, rhs, origin, n_bal) = (r2, b2, o2, nb2);
                    Some(f2)
                } else {
                    None
                }
            } else {
                None
            };
            factor = again.unwrap_or(detect);
        }
        let regularised = factor.dependent.iter().filter(|&&x| x).count();
        let regularised_balance = factor.dependent[..n_bal].iter().filter(|&&x| x).count();
        let report = FactorReport {
            n_rows: rows.n_rows() + dropped,
            n_balance_rows: n_balance,
            nnz_a: rows.cols.len(),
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
            rows,
            rhs,
            origin,
            dependent: factor.dependent,
            pinned,
            pins,
            symbolic: factor.symbolic,
            values: factor.values,
            settings: *settings,
            report,
        })
    }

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

/// Whether every component of the balance rows sums to zero over the particles, column by
/// column (up to 1e-14 of the column's largest entry): then the rows of any one particle are
/// minus the sum of the others.
fn balance_sums_vanish(net: &ForceNetwork) -> bool {
    let d = net.dimension;
    if d == 0 {
        return false;
    }
    let n = net.n_forces();
    let mut sum = vec![0.0; n * d];
    let mut big = vec![0.0f64; n];
    for r in 0..net.balance.n_rows() {
        let alpha = r % d;
        let (c, v) = net.balance.row(r);
        for (&j, &x) in c.iter().zip(v) {
            sum[j * d + alpha] += x;
            big[j] = big[j].max(x.abs());
        }
    }
    (0..n).all(|j| (0..d).all(|a| sum[j * d + a].abs() <= 1e-14 * big[j]))
}

/// A Cholesky factor of `M = A Aᵀ` for unit-norm rows, with static pivoting.
struct Factor {
    symbolic: SymbolicCholesky<usize>,
    values: Vec<f64>,
    /// Row k (of the factored rows) had its pivot replaced: dependent.
    dependent: Vec<bool>,
    smallest_kept_pivot: f64,
    supernodal: bool,
    /// No pivot was replaced or tiny (meaningful for the supernodal variant).
    clean: bool,
    nnz_aat: usize,
}

impl Factor {
    fn new(
        rows: &SparseRows,
        n_balance: usize,
        pivot_tol: f64,
        threshold: SupernodalThreshold,
    ) -> Result<Factor> {
        let n = rows.n_cols;
        let m = rows.n_rows();
        // Column access (CSC) of the rows.
        let mut col_ptr = vec![0usize; n + 1];
        for &j in &rows.cols {
            col_ptr[j + 1] += 1;
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let mut fill = col_ptr.clone();
        let mut col_rows = vec![0usize; rows.cols.len()];
        let mut col_vals = vec![0.0; rows.cols.len()];
        for r in 0..m {
            let (c, v) = rows.row(r);
            for (&j, &x) in c.iter().zip(v) {
                col_rows[fill[j]] = r;
                col_vals[fill[j]] = x;
                fill[j] += 1;
            }
        }
        // Lower triangle of M, column by column (column j = row j of A).
        let mut m_ptr = Vec::with_capacity(m + 1);
        m_ptr.push(0usize);
        let mut m_rows: Vec<usize> = Vec::new();
        let mut m_vals: Vec<f64> = Vec::new();
        let mut acc = vec![0.0; m];
        let mut mark = vec![usize::MAX; m];
        let mut list: Vec<usize> = Vec::new();
        for j in 0..m {
            let (c, v) = rows.row(j);
            for (&col, &ajc) in c.iter().zip(v) {
                for k in col_ptr[col]..col_ptr[col + 1] {
                    let i = col_rows[k];
                    if i < j {
                        continue;
                    }
                    if mark[i] != j {
                        mark[i] = j;
                        acc[i] = 0.0;
                        list.push(i);
                    }
                    acc[i] += ajc * col_vals[k];
                }
            }
            list.sort_unstable();
            for &i in &list {
                m_rows.push(i);
                m_vals.push(acc[i]);
            }
            list.clear();
            m_ptr.push(m_rows.len());
        }
        let nnz_aat = m_rows.len();
        // Ordering: AMD on the balance block, scale rows last.
        let mut fwd: Vec<usize> = (0..m).collect();
        if n_balance > 1 {
            let mut b_ptr = vec![0usize];
            let mut b_rows = Vec::new();
            for j in 0..n_balance {
                b_rows.extend(
                    m_rows[m_ptr[j]..m_ptr[j + 1]]
                        .iter()
                        .filter(|&&i| i < n_balance),
                );
                b_ptr.push(b_rows.len());
            }
            let nnz = b_rows.len();
            let pattern =
                SymbolicSparseColMat::new_checked(n_balance, n_balance, b_ptr, None, b_rows);
            let mut perm = vec![0usize; n_balance];
            let mut perm_inv = vec![0usize; n_balance];
            let mut mem =
                MemBuffer::try_new(amd::order_maybe_unsorted_scratch::<usize>(n_balance, nnz))
                    .map_err(|_| numerical("projector (AMD ordering)", "out of memory"))?;
            amd::order_maybe_unsorted(
                &mut perm,
                &mut perm_inv,
                pattern.as_ref(),
                amd::Control::default(),
                MemStack::new(&mut mem),
            )
            .map_err(|e| numerical("projector (AMD ordering)", format!("{e:?}")))?;
            fwd[..n_balance].copy_from_slice(&perm);
        }
        let mut inv = vec![0usize; m];
        for (i, &f) in fwd.iter().enumerate() {
            inv[f] = i;
        }
        let mat = SparseColMat::<usize, f64>::new(
            SymbolicSparseColMat::new_checked(m, m, m_ptr, None, m_rows),
            m_vals,
        );
        let perm = PermRef::new_checked(&fwd, &inv, m);
        let symbolic = factorize_symbolic_cholesky(
            mat.symbolic(),
            Side::Lower,
            SymmetricOrdering::Custom(perm),
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: threshold,
                ..Default::default()
            },
        )
        .map_err(|e| numerical("projector (symbolic Cholesky)", format!("{e:?}")))?;
        let mut values = Vec::new();
        values
            .try_reserve_exact(symbolic.len_val())
            .map_err(|_| numerical("projector (Cholesky)", "out of memory for the factor"))?;
        values.resize(symbolic.len_val(), 0.0);
        let supernodal = matches!(symbolic.raw(), SymbolicCholeskyRaw::Supernodal(_));
        let req = symbolic.factorize_numeric_llt_scratch::<f64>(Par::Seq, Default::default());
        let mut mem = MemBuffer::try_new(req)
            .map_err(|_| numerical("projector (Cholesky)", "out of memory"))?;
        let outcome = symbolic.factorize_numeric_llt(
            &mut values,
            mat.as_ref(),
            Side::Lower,
            LltRegularization {
                dynamic_regularization_delta: 4.0,
                dynamic_regularization_epsilon: pivot_tol,
            },
            Par::Seq,
            MemStack::new(&mut mem),
            Default::default(),
        );
        if let Err(e) = outcome {
            if supernodal {
                // Reported as not clean: the caller retries with the simplicial variant.
                return Ok(Factor {
                    symbolic,
                    values,
                    dependent: vec![false; m],
                    smallest_kept_pivot: 0.0,
                    supernodal,
                    clean: false,
                    nnz_aat,
                });
            }
            return Err(numerical("projector (Cholesky of A Aᵀ)", format!("{e:?}")));
        }
        // Replaced pivots are exactly 4 (> 2); genuine ones are at most the diagonal, 1.
        let diag = factor_diagonal(&symbolic, &values);
        let perm_fwd: Vec<usize> = match symbolic.perm() {
            Some(p) => p.arrays().0.to_vec(),
            None => (0..m).collect(),
        };
        let mut dependent = vec![false; m];
        let mut smallest_kept_pivot = f64::INFINITY;
        let mut clean = true;
        for (k, &l) in diag.iter().enumerate() {
            let pivot = l * l;
            if pivot > 2.0 {
                dependent[perm_fwd[k]] = true;
                clean = false;
            } else {
                if pivot.is_nan() || pivot <= pivot_tol {
                    clean = false;
                }
                smallest_kept_pivot = smallest_kept_pivot.min(pivot);
            }
        }
        Ok(Factor {
            symbolic,
            values,
            dependent,
            smallest_kept_pivot: if smallest_kept_pivot.is_finite() {
                smallest_kept_pivot
            } else {
                0.0
            },
            supernodal,
            clean,
            nnz_aat,
        })
    }
}

/// Diagonal of the Cholesky factor L, in factor (permuted) order.
fn factor_diagonal(symbolic: &SymbolicCholesky<usize>, values: &[f64]) -> Vec<f64> {
    let m = symbolic.nrows();
    let mut d = vec![0.0; m];
    match symbolic.raw() {
        SymbolicCholeskyRaw::Simplicial(s) => {
            // Columns are stored with sorted rows, the diagonal first.
            let cp = s.col_ptr();
            for (k, x) in d.iter_mut().enumerate() {
                *x = values[cp[k]];
            }
        }
        SymbolicCholeskyRaw::Supernodal(s) => {
            let l = supernodal::SupernodalLltRef::<'_, usize, f64>::new(s, values);
            for sn in 0..s.n_supernodes() {
                let node = l.supernode(sn);
                let v = node.val();
                for j in 0..v.ncols() {
                    d[node.start() + j] = v[(j, j)];
                }
            }
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::generate;
    use crate::geometry::Packing;
    use crate::nullspace::{self, NullSpaceSettings};
    use rand::{RngExt, SeedableRng};
    use std::path::Path;

    fn hex(l: usize) -> ForceNetwork {
        let p = Packing::from_file(
            generate::hexagonal(l, l, 17.0, 1.0).unwrap(),
            Path::new("h"),
        )
        .unwrap();
        ForceNetwork::from_packing(&p).unwrap()
    }

    fn gaussians(n: usize, k: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        (0..n * k)
            .map(|_| rng.sample::<f64, _>(rand_distr::StandardNormal))
            .collect()
    }

    #[test]
    fn projection_equals_the_dense_orthogonal_projector() {
        for net in [
            hex(6),
            ForceNetwork::from_packing(
                &Packing::from_file(generate::snooker(6).unwrap(), Path::new("s")).unwrap(),
            )
            .unwrap(),
        ] {
            let n = net.n_forces();
            let ns = nullspace::dense(&net, &NullSpaceSettings::default()).unwrap();
            let pr = Projector::new(&net, &ProjectorSettings::default()).unwrap();
            assert_eq!(pr.dimension(), ns.dimension);
            assert_eq!(pr.rank(), ns.rank);
            assert_eq!(pr.balance_rank(), ns.balance_rank);
            let k = 5;
            let g = gaussians(n, k, 3);
            let mut p = g.clone();
            let mut w = ProjectionWork::default();
            let r = pr.project(&mut p, k, &mut w).unwrap();
            assert!(r.residual < 1e-13 && r.solves >= 1, "{r:?}");
            // V Vᵀ g with the SVD basis
            for c in 0..k {
                let gc = &g[c * n..(c + 1) * n];
                let mut q = vec![0.0; n];
                for j in 0..ns.dimension {
                    let v = ns.column(j);
                    let a: f64 = v.iter().zip(gc).map(|(x, y)| x * y).sum();
                    for i in 0..n {
                        q[i] += a * v[i];
                    }
                }
                let err = q
                    .iter()
                    .zip(&p[c * n..(c + 1) * n])
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(err < 1e-12, "{}: |P g - V Vᵀ g| = {err:e}", net.name);
            }
            // the least-norm solution equals the SVD one
            let (f0, _) = pr.least_norm_solution(&mut w).unwrap();
            let err = f0
                .iter()
                .zip(&ns.particular)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(err < 1e-12 * net.force_unit.max(1.0), "{err:e}");
        }
    }

    #[test]
    fn dependent_rows_are_found_on_the_supernodal_fallback() {
        // 64 x 64: faer picks the supernodal factor. Hiding the periodicity (no known
        // dependency dropped) and duplicating the pressure row forces the simplicial
        // detection pass: 2 balance rows and 1 scale row are dependent.
        let mut net = hex(64);
        let np = 64 * 64;
        let ns_dim = np - 1;
        let clean = Projector::new(&net, &ProjectorSettings::default()).unwrap();
        assert!(clean.report.supernodal);
        assert_eq!(clean.dimension(), ns_dim);
        net.periodic = false;
        let (c, v) = net.scale.row(0);
        let row: Vec<(usize, f64)> = c.iter().cloned().zip(v.iter().cloned()).collect();
        net.scale
            .push_row(row.iter().map(|&(j, x)| (j, 2.0 * x)).collect());
        net.scale_rhs.push(2.0 * net.scale_rhs[0]);
        net.scale_names.push("pressure again".into());
        let pr = Projector::new(&net, &ProjectorSettings::default()).unwrap();
        assert_eq!(pr.report.dependent_rows, 3, "{:?}", pr.report);
        assert!(pr.report.detection_pass && !clean.report.detection_pass);
        assert_eq!(pr.report.dependent_balance_rows, 2);
        assert_eq!(pr.dimension(), ns_dim);
        assert_eq!(pr.balance_rank(), 2 * np - 2);
        let n = net.n_forces();
        let mut p = gaussians(n, 8, 5);
        let r = pr
            .project(&mut p, 8, &mut ProjectionWork::default())
            .unwrap();
        assert!(r.residual < 1e-13, "{r:?}");
        // the same projection as without the extra row
        let mut q = gaussians(n, 8, 5);
        clean
            .project(&mut q, 8, &mut ProjectionWork::default())
            .unwrap();
        let err = p
            .iter()
            .zip(&q)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(err < 1e-11, "{err:e}");
        // LP rows: independent, as many as the rank
        assert_eq!(pr.lp_equalities(&net).0.len(), pr.rank());
    }

    #[test]
    fn pinned_forces_get_no_direction_and_an_inconsistent_row_is_reported() {
        let mut net = hex(6);
        net.pins = vec![0, 7];
        let pr = Projector::new(&net, &ProjectorSettings::default()).unwrap();
        let ns = nullspace::dense(&net, &NullSpaceSettings::default()).unwrap();
        assert_eq!(pr.dimension(), ns.dimension);
        let n = net.n_forces();
        let mut p = gaussians(n, 3, 1);
        pr.project(&mut p, 3, &mut ProjectionWork::default())
            .unwrap();
        for c in 0..3 {
            assert_eq!(p[c * n], 0.0);
            assert_eq!(p[c * n + 7], 0.0);
        }
        // a scale row on pinned forces only, with a non-zero target
        net.scale.push_row(vec![(0, 1.0), (7, 1.0)]);
        net.scale_rhs.push(1.0);
        net.scale_names.push("pinned load".into());
        assert!(matches!(
            Projector::new(&net, &ProjectorSettings::default()),
            Err(FneError::Inconsistent(_))
        ));
    }
}
