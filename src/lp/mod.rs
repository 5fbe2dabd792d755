//! A thin linear-programming front end over clarabel: `minimise c.x` subject to sparse
//! equality rows `E x = e` and inequality rows `G x <= h`. Used for the interior point, the
//! implicit-equality search, force maxima and the failure threshold.
//!
//! [`LinearProgram::solve`] returns an [`LpResult`] whose [`LpStatus`] is typed; callers
//! classify it with [`LpStatus::outcome`] (or [`LpResult::require_optimal`]). [`LpSolution`]
//! is the LP record of a start point as the summaries report it (status as text).

#![warn(missing_docs)]

pub mod centre;
pub mod interior;
pub mod start;
pub mod vertex;

use crate::error::{FneError, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use serde::Serialize;

/// Most interior-point iterations clarabel makes per LP.
pub const MAX_LP_ITERATIONS: u32 = 500;

/// A linear program in inequality form. Rows are (column, value) lists.
#[derive(Debug, Clone, Default)]
pub struct LinearProgram {
    /// Number of variables (columns).
    pub n_vars: usize,
    /// Objective to minimise, one coefficient per variable.
    pub objective: Vec<f64>,
    /// Equality rows `E x = e`, as (column, value) lists.
    pub eq_rows: Vec<Vec<(usize, f64)>>,
    /// Right-hand sides `e` of the equality rows.
    pub eq_rhs: Vec<f64>,
    /// Inequality rows `G x <= h`, as (column, value) lists.
    pub le_rows: Vec<Vec<(usize, f64)>>,
    /// Right-hand sides `h` of the inequality rows.
    pub le_rhs: Vec<f64>,
    /// Gap and feasibility tolerance of clarabel (`tol_gap_abs`, `tol_gap_rel`, `tol_feas`);
    /// None keeps clarabel's defaults (1e-8).
    pub tolerance: Option<f64>,
}

/// clarabel's status at the end of an LP. `Display` and `Serialize` give the variant's name
/// (e.g. `"Solved"`), the text written to summary.json (`lp_status`) and threshold.json.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum LpStatus {
    /// An optimum to the requested tolerances.
    Solved,
    /// An optimum to clarabel's reduced tolerances.
    AlmostSolved,
    /// A certificate that no feasible point exists.
    PrimalInfeasible,
    /// A certificate of primal infeasibility to reduced tolerances.
    AlmostPrimalInfeasible,
    /// A certificate that the objective is unbounded below (the dual is infeasible).
    DualInfeasible,
    /// A certificate of dual infeasibility to reduced tolerances.
    AlmostDualInfeasible,
    /// The iteration limit ([`MAX_LP_ITERATIONS`]) was reached first.
    MaxIterations,
    /// clarabel's time limit was reached first.
    MaxTime,
    /// clarabel stopped on a numerical error.
    NumericalError,
    /// clarabel stopped for lack of progress.
    InsufficientProgress,
    /// Not solved (clarabel's `Unsolved`, or a status fne does not distinguish).
    Unsolved,
}

/// How an LP ended, in the terms fne acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LpOutcome {
    /// Solved or almost solved: the point is an optimum.
    Optimal,
    /// (Almost) primal infeasible: no feasible point.
    Infeasible,
    /// (Almost) dual infeasible: the objective is unbounded.
    Unbounded,
    /// Any other status: the LP proves nothing.
    Failed,
}

impl LpStatus {
    /// The status of a finished clarabel solve.
    fn from_clarabel(s: SolverStatus) -> LpStatus {
        match s {
            SolverStatus::Solved => LpStatus::Solved,
            SolverStatus::AlmostSolved => LpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible => LpStatus::PrimalInfeasible,
            SolverStatus::AlmostPrimalInfeasible => LpStatus::AlmostPrimalInfeasible,
            SolverStatus::DualInfeasible => LpStatus::DualInfeasible,
            SolverStatus::AlmostDualInfeasible => LpStatus::AlmostDualInfeasible,
            SolverStatus::MaxIterations => LpStatus::MaxIterations,
            SolverStatus::MaxTime => LpStatus::MaxTime,
            SolverStatus::NumericalError => LpStatus::NumericalError,
            SolverStatus::InsufficientProgress => LpStatus::InsufficientProgress,
            _ => LpStatus::Unsolved,
        }
    }

    /// The variant's name, as written to summaries (e.g. `"Solved"`).
    pub fn as_str(self) -> &'static str {
        match self {
            LpStatus::Solved => "Solved",
            LpStatus::AlmostSolved => "AlmostSolved",
            LpStatus::PrimalInfeasible => "PrimalInfeasible",
            LpStatus::AlmostPrimalInfeasible => "AlmostPrimalInfeasible",
            LpStatus::DualInfeasible => "DualInfeasible",
            LpStatus::AlmostDualInfeasible => "AlmostDualInfeasible",
            LpStatus::MaxIterations => "MaxIterations",
            LpStatus::MaxTime => "MaxTime",
            LpStatus::NumericalError => "NumericalError",
            LpStatus::InsufficientProgress => "InsufficientProgress",
            LpStatus::Unsolved => "Unsolved",
        }
    }

    /// Solved or almost solved: the LP's point is an optimum.
    pub fn is_solved(self) -> bool {
        matches!(self, LpStatus::Solved | LpStatus::AlmostSolved)
    }

    /// (Almost) primal infeasible: the LP has no feasible point.
    pub fn is_infeasible(self) -> bool {
        matches!(
            self,
            LpStatus::PrimalInfeasible | LpStatus::AlmostPrimalInfeasible
        )
    }

    /// (Almost) dual infeasible: the LP's objective is unbounded.
    pub fn is_unbounded(self) -> bool {
        matches!(
            self,
            LpStatus::DualInfeasible | LpStatus::AlmostDualInfeasible
        )
    }

    /// Classify the status.
    pub fn outcome(self) -> LpOutcome {
        if self.is_solved() {
            LpOutcome::Optimal
        } else if self.is_infeasible() {
            LpOutcome::Infeasible
        } else if self.is_unbounded() {
            LpOutcome::Unbounded
        } else {
            LpOutcome::Failed
        }
    }
}

impl std::fmt::Display for LpStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Outcome of an LP, from [`LinearProgram::solve`]. Values are in the LP's own units.
#[derive(Debug, Clone, Serialize)]
pub struct LpResult {
    /// clarabel's status.
    pub status: LpStatus,
    /// The primal point, one value per variable.
    pub x: Vec<f64>,
    /// Primal objective `c.x`.
    pub objective: f64,
    /// Dual objective (equal to `objective` at an optimum, up to the gap tolerance).
    pub objective_dual: f64,
    /// clarabel's primal residual (`r_prim`).
    pub primal_residual: f64,
    /// clarabel's dual residual (`r_dual`).
    pub dual_residual: f64,
    /// Interior-point iterations made.
    pub iterations: u32,
    /// clarabel's solve time, in seconds.
    pub solve_time_s: f64,
}

impl LpResult {
    /// Classify the status ([`LpStatus::outcome`]).
    pub fn outcome(&self) -> LpOutcome {
        self.status.outcome()
    }

    /// [`FneError::Solver`] for `problem` unless the LP was solved.
    pub fn require_optimal(&self, problem: &str) -> Result<()> {
        match self.outcome() {
            LpOutcome::Optimal => Ok(()),
            _ => Err(FneError::Solver {
                problem: problem.into(),
                status: self.status.to_string(),
            }),
        }
    }
}

/// The LP record of an interior point as the summaries report it ([`interior::InteriorPoint`]):
/// the fields of an [`LpResult`] with the status as text. For an LP the text is the
/// [`LpStatus`]'s name; where the point was found otherwise (the analytic centre) or with a
/// remark, the caller (src/run) writes its own text. Decisions use [`LpResult::status`],
/// never this text.
#[derive(Debug, Clone, Serialize)]
pub struct LpSolution {
    /// How the point was found: the LP's status (e.g. "Solved"), or a note.
    pub status: String,
    /// The primal point (empty when no LP was solved).
    pub x: Vec<f64>,
    /// Primal objective.
    pub objective: f64,
    /// Dual objective (NaN when no LP was solved).
    pub objective_dual: f64,
    /// Primal residual.
    pub primal_residual: f64,
    /// Dual residual (for the analytic centre: its Newton decrement).
    pub dual_residual: f64,
    /// Iterations (interior-point or Newton).
    pub iterations: u32,
    /// Seconds spent.
    pub solve_time_s: f64,
}

impl From<LpResult> for LpSolution {
    fn from(r: LpResult) -> Self {
        LpSolution {
            status: r.status.to_string(),
            x: r.x,
            objective: r.objective,
            objective_dual: r.objective_dual,
            primal_residual: r.primal_residual,
            dual_residual: r.dual_residual,
            iterations: r.iterations,
            solve_time_s: r.solve_time_s,
        }
    }
}

impl LinearProgram {
    /// An LP in `n_vars` variables with a zero objective and no rows.
    pub fn new(n_vars: usize) -> Self {
        LinearProgram {
            n_vars,
            objective: vec![0.0; n_vars],
            ..Default::default()
        }
    }

    /// Add the equality row `row . x = rhs`.
    pub fn add_eq(&mut self, row: Vec<(usize, f64)>, rhs: f64) {
        self.eq_rows.push(row);
        self.eq_rhs.push(rhs);
    }

    /// Add the inequality row `row . x <= rhs`.
    pub fn add_le(&mut self, row: Vec<(usize, f64)>, rhs: f64) {
        self.le_rows.push(row);
        self.le_rhs.push(rhs);
    }

    /// Solve with clarabel (default settings, quiet, at most [`MAX_LP_ITERATIONS`]
    /// iterations). Errors only for a malformed LP or a clarabel setup failure; how the
    /// solve ended is the result's [`LpStatus`].
    pub fn solve(&self) -> Result<LpResult> {
        let n = self.n_vars;
        let m_eq = self.eq_rows.len();
        let m = m_eq + self.le_rows.len();
        let (mut ii, mut jj, mut vv) = (Vec::new(), Vec::new(), Vec::new());
        for (r, row) in self.eq_rows.iter().chain(self.le_rows.iter()).enumerate() {
            for &(c, v) in row {
                if c >= n || !v.is_finite() {
                    return Err(FneError::Numerical {
                        stage: "LP assembly".into(),
                        detail: format!("row {r} has a bad entry ({c}, {v})"),
                    });
                }
                if v != 0.0 {
                    ii.push(r);
                    jj.push(c);
                    vv.push(v);
                }
            }
        }
        let a = CscMatrix::new_from_triplets(m, n, ii, jj, vv);
        let p = CscMatrix::<f64>::zeros((n, n));
        let mut b = self.eq_rhs.clone();
        b.extend_from_slice(&self.le_rhs);
        let mut cones = Vec::new();
        if m_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(m_eq));
        }
        if m > m_eq {
            cones.push(SupportedConeT::NonnegativeConeT(m - m_eq));
        }
        let mut builder = DefaultSettingsBuilder::default();
        builder.verbose(false).max_iter(MAX_LP_ITERATIONS);
        if let Some(t) = self.tolerance {
            builder.tol_gap_abs(t).tol_gap_rel(t).tol_feas(t);
        }
        let settings = builder.build().map_err(|e| FneError::Numerical {
            stage: "LP settings".into(),
            detail: format!("{e:?}"),
        })?;
        let mut solver = DefaultSolver::new(&p, &self.objective, &a, &b, &cones, settings)
            .map_err(|e| FneError::Numerical {
                stage: "LP setup".into(),
                detail: e.to_string(),
            })?;
        solver.solve();
        let s = &solver.solution;
        Ok(LpResult {
            status: LpStatus::from_clarabel(s.status),
            x: s.x.clone(),
            objective: s.obj_val,
            objective_dual: s.obj_val_dual,
            primal_residual: s.r_prim,
            dual_residual: s.r_dual,
            iterations: s.iterations,
            solve_time_s: s.solve_time,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_text_is_the_variant_name_in_display_and_json() {
        let all = [
            LpStatus::Solved,
            LpStatus::AlmostSolved,
            LpStatus::PrimalInfeasible,
            LpStatus::AlmostPrimalInfeasible,
            LpStatus::DualInfeasible,
            LpStatus::AlmostDualInfeasible,
            LpStatus::MaxIterations,
            LpStatus::MaxTime,
            LpStatus::NumericalError,
            LpStatus::InsufficientProgress,
            LpStatus::Unsolved,
        ];
        for s in all {
            assert_eq!(s.to_string(), format!("{s:?}"));
            assert_eq!(
                serde_json::to_string(&s).unwrap(),
                format!("\"{}\"", s.as_str())
            );
        }
        assert_eq!(LpStatus::Solved.to_string(), "Solved");
        assert_eq!(LpStatus::AlmostSolved.outcome(), LpOutcome::Optimal);
        assert_eq!(
            LpStatus::AlmostPrimalInfeasible.outcome(),
            LpOutcome::Infeasible
        );
        assert_eq!(LpStatus::DualInfeasible.outcome(), LpOutcome::Unbounded);
        assert_eq!(LpStatus::MaxIterations.outcome(), LpOutcome::Failed);
    }

    #[test]
    fn a_small_lp_is_solved_and_an_empty_one_is_infeasible() {
        // min -x0 - x1 s.t. x0 + x1 <= 1, x >= 0
        let mut lp = LinearProgram::new(2);
        lp.objective = vec![-1.0, -1.0];
        lp.add_le(vec![(0, 1.0), (1, 1.0)], 1.0);
        lp.add_le(vec![(0, -1.0)], 0.0);
        lp.add_le(vec![(1, -1.0)], 0.0);
        let s = lp.solve().unwrap();
        assert!(s.status.is_solved(), "{}", s.status);
        assert!((s.objective + 1.0).abs() < 1e-7);
        lp.add_le(vec![(0, -1.0), (1, -1.0)], -2.0);
        let s = lp.solve().unwrap();
        assert_eq!(s.outcome(), LpOutcome::Infeasible, "{}", s.status);
        assert!(s.require_optimal("test").is_err());
    }
}
