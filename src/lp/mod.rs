//! A thin linear-programming front end over clarabel: `minimise c.x` subject to sparse
//! equality rows `E x = e` and inequality rows `G x <= h`. Used for the interior point, the
//! implicit-equality search, force maxima and the failure threshold.

pub mod centre;
pub mod interior;
pub mod start;
pub mod vertex;

use crate::error::{FneError, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// A linear program in inequality form. Rows are (column, value) lists.
#[derive(Debug, Clone, Default)]
pub struct LinearProgram {
    pub n_vars: usize,
    /// Objective to minimise.
    pub objective: Vec<f64>,
    pub eq_rows: Vec<Vec<(usize, f64)>>,
    pub eq_rhs: Vec<f64>,
    pub le_rows: Vec<Vec<(usize, f64)>>,
    pub le_rhs: Vec<f64>,
    /// Gap and feasibility tolerance of clarabel (`tol_gap_abs`, `tol_gap_rel`, `tol_feas`);
    /// None keeps clarabel's defaults (1e-8).
    pub tolerance: Option<f64>,
}

/// Outcome of an LP.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LpSolution {
    /// clarabel's status, e.g. "Solved".
    pub status: String,
    pub x: Vec<f64>,
    pub objective: f64,
    pub objective_dual: f64,
    pub primal_residual: f64,
    pub dual_residual: f64,
    pub iterations: u32,
    pub solve_time_s: f64,
}

/// How an LP ended, in the terms fne acts on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LpOutcome {
    Optimal,
    Infeasible,
    Unbounded,
    Failed,
}

impl LpSolution {
    /// Classify the clarabel status.
    pub fn outcome(&self) -> LpOutcome {
        match self.status.as_str() {
            "Solved" | "AlmostSolved" => LpOutcome::Optimal,
            "PrimalInfeasible" | "AlmostPrimalInfeasible" => LpOutcome::Infeasible,
            "DualInfeasible" | "AlmostDualInfeasible" => LpOutcome::Unbounded,
            _ => LpOutcome::Failed,
        }
    }

    /// Error unless optimal.
    pub fn require_optimal(&self, problem: &str) -> Result<()> {
        match self.outcome() {
            LpOutcome::Optimal => Ok(()),
            _ => Err(FneError::Solver {
                problem: problem.into(),
                status: self.status.clone(),
            }),
        }
    }
}

impl LinearProgram {
    pub fn new(n_vars: usize) -> Self {
        LinearProgram {
            n_vars,
            objective: vec![0.0; n_vars],
            ..Default::default()
        }
    }

    pub fn add_eq(&mut self, row: Vec<(usize, f64)>, rhs: f64) {
        self.eq_rows.push(row);
        self.eq_rhs.push(rhs);
    }

    pub fn add_le(&mut self, row: Vec<(usize, f64)>, rhs: f64) {
        self.le_rows.push(row);
        self.le_rhs.push(rhs);
    }

    /// Solve with clarabel (default settings, quiet, at most 500 iterations).
    pub fn solve(&self) -> Result<LpSolution> {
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
        builder.verbose(false).max_iter(500);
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
        let status = match s.status {
            SolverStatus::Solved => "Solved",
            SolverStatus::AlmostSolved => "AlmostSolved",
            SolverStatus::PrimalInfeasible => "PrimalInfeasible",
            SolverStatus::AlmostPrimalInfeasible => "AlmostPrimalInfeasible",
            SolverStatus::DualInfeasible => "DualInfeasible",
            SolverStatus::AlmostDualInfeasible => "AlmostDualInfeasible",
            SolverStatus::MaxIterations => "MaxIterations",
            SolverStatus::MaxTime => "MaxTime",
            SolverStatus::NumericalError => "NumericalError",
            SolverStatus::InsufficientProgress => "InsufficientProgress",
            _ => "Unsolved",
        };
        Ok(LpSolution {
            status: status.to_string(),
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
