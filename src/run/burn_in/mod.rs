//! Automatic burn-in: how long the chains run before samples are recorded.
//!
//! The fixed rule burns in exactly `burn_in_sweeps` sweeps. The automatic rule
//! ([`BurnInRule::Auto`], the default of `fne sample`) runs in doubling windows and stops
//! when the chains look stationary:
//!
//! * Windows end at sweeps E_j = 2^j · ⌈m/2⌉ (j = 0, 1, …; m = `burn_in_sweeps`, the
//!   minimum), so window j ≥ 1 is the second half (E_{j−1}, E_j] of the burn-in so far; the
//!   last window is cut at the cap `max_sweeps`.
//! * Monitored: for every force class c, the class mean ⟨f⟩_c and second moment ⟨f²⟩_c of
//!   each sweep's state, in units of the force unit. A quantity whose within-window standard
//!   deviation is below 1e-9 of its mean (fixed by the constraints, e.g. the class means of a
//!   lattice under stress) is not tested.
//! * A window passes when, for every tested quantity, (a) its 2C half-window means (C chains)
//!   agree within their batch-means errors: the F ratio of their sample variance over the
//!   pooled batch-means variance of a half-window mean (8 batches per half) is below the
//!   F(2C − 1, 14C) quantile at the family-wise level [`BURN_IN_FAMILY_ALPHA`] over the tested
//!   quantities (Bonferroni); and (b) its pooled window mean agrees with the previous window's:
//!   |z| < z_crit, z the difference over the batch-means standard error of both
//!   ([`WINDOW_BATCHES`] batches per chain and window), z_crit the two-sided normal quantile
//!   at the same level. Window 0 has no predecessor and never passes, so the earliest stop is
//!   at m sweeps.
//! * Burn-in ends at the end of the first passing window; every burn-in sweep is discarded.
//!   At the cap the run goes on with a warning in summary.json.
//!
//! Both tests compare a spread with the noise of the window itself, so they detect a
//! transient (the chains, or the halves of a chain, disagree more than their noise allows;
//! the window mean still moves), not a lack of precision: a scene that relaxes in a few
//! autocorrelation times stops early. Batches shorter than τ make the batch-means errors too
//! small and the tests fail, so a passing window is ≳ 16 τ long. The split-R̂ of the
//! half-windows is reported, not tested: its earlier threshold 1.02 needed half-windows of
//! ≳ 50 τ, a precision requirement (jammed 4096: 12800 sweeps for a transient of 100–200).
//! On the wheels-only 32x32 lattice, whose long wavelengths relax slowly from the uniform
//! start (tests/burn_in.rs), the F test with 8 chains runs to the cap. The decision uses
//! every chain of the run, so a sharded run needs the fixed rule. The record of the checks
//! is written to summary.json (`burn_in`).
use crate::constraints::ForceClasses;
use crate::error::{FneError, Result};
use crate::sample::ChainState;
use serde::{Deserialize, Serialize};

mod window;
use window::test_window;
pub use window::{between_half_dof, ChainWindow, WindowMoments};

/// Default [`BurnInRule::Auto`] cap, sweeps.
pub const DEFAULT_MAX_BURN_IN_SWEEPS: u64 = 51_200;
/// Smallest minimum (`burn_in_sweeps`) of the automatic rule: window 1 has at least
/// [`WINDOW_BATCHES`] sweeps.
pub const MIN_AUTO_BURN_IN_SWEEPS: u64 = 2 * WINDOW_BATCHES as u64;
/// Family-wise false-alarm level of the window-to-window trend test.
pub const BURN_IN_FAMILY_ALPHA: f64 = 0.05;
/// Batches per chain and window for the standard error of a window mean.
pub const WINDOW_BATCHES: usize = 16;
/// A quantity with within-window sd below this fraction of max(|mean|, 1) (force units) is
/// not tested.
pub const FIXED_QUANTITY_RELATIVE_SD: f64 = 1e-9;

/// How long the chains burn in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BurnInRule {
    /// Exactly `burn_in_sweeps` sweeps.
    #[default]
    Fixed,
    /// Doubling windows from `burn_in_sweeps` (the minimum) until the stationarity tests of
    /// the module docs pass, at most `max_sweeps` sweeps.
    Auto {
        /// The cap, sweeps (at least the minimum).
        max_sweeps: u64,
    },
}

impl BurnInRule {
    /// The automatic rule with the default cap.
    pub fn auto() -> BurnInRule {
        BurnInRule::Auto {
            max_sweeps: DEFAULT_MAX_BURN_IN_SWEEPS,
        }
    }

    /// Reject a rule that cannot work with the minimum `min_sweeps`.
    pub fn validate(&self, min_sweeps: u64) -> Result<()> {
        if let BurnInRule::Auto { max_sweeps } = *self {
            if min_sweeps < MIN_AUTO_BURN_IN_SWEEPS {
                return Err(FneError::setting(
                    "burn-in",
                    format!("the automatic rule starts from at least {MIN_AUTO_BURN_IN_SWEEPS} sweeps, not {min_sweeps}: give a fixed --burn-in N for shorter burn-ins"),
                ));
            }
            if max_sweeps < min_sweeps {
                return Err(FneError::setting(
                    "max-burn-in",
                    format!("{max_sweeps} sweeps is below the minimum burn-in of {min_sweeps}"),
                ));
            }
        }
        Ok(())
    }
}

/// One window's test, as written to summary.json. Equality is bitwise (a NaN equals the same
/// NaN), so that run states compare equal after a checkpoint round trip.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BurnInCheck {
    /// Sweep at which the window ends.
    pub end_sweep: u64,
    /// Largest split-R̂ over the tested quantities (NaN: none tested).
    #[serde(with = "crate::io::bits::scalar")]
    pub max_rhat: f64,
    /// The quantity with the largest split-R̂, e.g. `all: <f^2>`.
    pub worst_rhat: String,
    /// Largest between-half-window F ratio over the tested quantities (NaN: none tested).
    #[serde(with = "crate::io::bits::scalar", default = "nan")]
    pub max_f: f64,
    /// The quantity with the largest F ratio.
    #[serde(default)]
    pub worst_f: String,
    /// The critical F ratio for the number of tested quantities and chains.
    #[serde(with = "crate::io::bits::scalar", default = "nan")]
    pub f_crit: f64,
    /// Largest |z| of the trend test against the previous window (NaN for window 0).
    #[serde(with = "crate::io::bits::scalar")]
    pub max_abs_z: f64,
    /// The quantity with the largest |z|.
    pub worst_z: String,
    /// The critical |z| for the number of tested quantities.
    #[serde(with = "crate::io::bits::scalar")]
    pub z_crit: f64,
    /// Quantities tested (the others are fixed by the constraints).
    pub tested: usize,
    /// Whether the window passed.
    pub pass: bool,
}

impl PartialEq for BurnInCheck {
    fn eq(&self, o: &BurnInCheck) -> bool {
        self.end_sweep == o.end_sweep
            && self.max_rhat.to_bits() == o.max_rhat.to_bits()
            && self.worst_rhat == o.worst_rhat
            && self.max_f.to_bits() == o.max_f.to_bits()
            && self.worst_f == o.worst_f
            && self.f_crit.to_bits() == o.f_crit.to_bits()
            && self.max_abs_z.to_bits() == o.max_abs_z.to_bits()
            && self.worst_z == o.worst_z
            && self.z_crit.to_bits() == o.z_crit.to_bits()
            && self.tested == o.tested
            && self.pass == o.pass
    }
}

/// What the burn-in did (summary.json `burn_in`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurnInRecord {
    /// The rule.
    pub rule: BurnInRule,
    /// Sweeps burnt in (discarded) per chain.
    pub sweeps: u64,
    /// The automatic rule's window tests, in order (empty for the fixed rule).
    pub checks: Vec<BurnInCheck>,
    /// Whether the automatic rule stopped at its cap without a passing window.
    pub reached_cap: bool,
}

/// One window's test in summary.json (undefined values are null).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BurnInCheckReport {
    /// Sweep at which the window ends.
    pub end_sweep: u64,
    /// Largest split-R̂ over the tested quantities.
    pub max_rhat: Option<f64>,
    /// The quantity with the largest split-R̂.
    pub worst_rhat: String,
    /// Largest between-half-window F ratio.
    pub max_f: Option<f64>,
    /// The quantity with the largest F ratio.
    pub worst_f: String,
    /// The critical F ratio.
    pub f_crit: Option<f64>,
    /// Largest |z| against the previous window (null for the first window).
    pub max_abs_z: Option<f64>,
    /// The quantity with the largest |z|.
    pub worst_z: String,
    /// The critical |z|.
    pub z_crit: Option<f64>,
    /// Quantities tested.
    pub tested: usize,
    /// Whether the window passed.
    pub pass: bool,
}

/// The burn-in as summary.json states it: the rule, its parameters, the sweeps it used and
/// its window tests.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BurnInReport {
    /// `fixed` or `auto`.
    pub rule: &'static str,
    /// The fixed count, or the automatic rule's minimum, sweeps.
    pub min_sweeps: u64,
    /// The automatic rule's cap, sweeps (null for the fixed rule).
    pub max_sweeps: Option<u64>,
    /// Sweeps burnt in (discarded) per chain.
    pub sweeps: u64,
    /// Whether the automatic rule stopped at its cap without a passing window.
    pub reached_cap: bool,
    /// The window tests (module docs of `fne::run::burn_in`).
    pub checks: Vec<BurnInCheckReport>,
}

impl BurnInRecord {
    /// The summary.json view, for the minimum (or fixed count) `min_sweeps`.
    pub fn report(&self, min_sweeps: u64) -> BurnInReport {
        let finite = |x: f64| x.is_finite().then_some(x);
        BurnInReport {
            rule: match self.rule {
                BurnInRule::Fixed => "fixed",
                BurnInRule::Auto { .. } => "auto",
            },
            min_sweeps,
            max_sweeps: match self.rule {
                BurnInRule::Fixed => None,
                BurnInRule::Auto { max_sweeps } => Some(max_sweeps),
            },
            sweeps: self.sweeps,
            reached_cap: self.reached_cap,
            checks: self
                .checks
                .iter()
                .map(|c| BurnInCheckReport {
                    end_sweep: c.end_sweep,
                    max_rhat: finite(c.max_rhat),
                    worst_rhat: c.worst_rhat.clone(),
                    max_f: finite(c.max_f),
                    worst_f: c.worst_f.clone(),
                    f_crit: finite(c.f_crit),
                    max_abs_z: finite(c.max_abs_z),
                    worst_z: c.worst_z.clone(),
                    z_crit: finite(c.z_crit),
                    tested: c.tested,
                    pass: c.pass,
                })
                .collect(),
        }
    }

    /// The record of a fixed burn-in of `sweeps` sweeps.
    pub fn fixed(sweeps: u64) -> BurnInRecord {
        BurnInRecord {
            rule: BurnInRule::Fixed,
            sweeps,
            checks: Vec::new(),
            reached_cap: false,
        }
    }
}

/// A burn-in in progress (stored in checkpoints, so that it resumes exactly). Under the fixed
/// rule only the counter, the pilot and its maxima are used (no windows).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BurnInProgress {
    /// Sweeps done per chain.
    pub sweeps_done: u64,
    /// Index j of the current window.
    pub window: u32,
    /// The pilot chain that fixes the histogram ranges ([`crate::run::pilot_rng`]).
    pub pilot: ChainState,
    /// Largest force per class the pilot saw after window 0 (the start's transient).
    #[serde(with = "crate::io::bits::vec")]
    pub pilot_max: Vec<f64>,
    /// The current window's sums, one per chain of the run state.
    pub current: Vec<ChainWindow>,
    /// The previous window's moments (none in window 0).
    pub previous: Option<WindowMoments>,
    /// The tests of the finished windows.
    pub checks: Vec<BurnInCheck>,
}

/// Window `j`'s range of sweeps (start, end] for minimum `min` and cap `max`.
pub fn window_range(j: u32, min: u64, max: u64) -> (u64, u64) {
    let e0 = min.div_ceil(2).max(1);
    let end = |j: u32| -> u64 {
        if j >= 63 {
            u64::MAX
        } else {
            e0.saturating_mul(1u64 << j)
        }
    };
    let start = if j == 0 { 0 } else { end(j - 1).min(max) };
    (start, end(j).min(max))
}

/// Names of the monitored quantities of `classes`.
pub fn quantity_names(classes: &ForceClasses) -> Vec<String> {
    classes
        .names
        .iter()
        .flat_map(|c| [format!("{c}: <f>"), format!("{c}: <f^2>")])
        .collect()
}

/// The monitored quantities of one state `f` into `out` (class means and second moments in
/// units of `unit`).
pub fn quantities(classes: &ForceClasses, f: &[f64], unit: f64, out: &mut Vec<f64>) {
    out.clear();
    for m in &classes.members {
        let (mut s1, mut s2) = (0.0, 0.0);
        for &i in m {
            let x = f[i] / unit;
            s1 += x;
            s2 += x * x;
        }
        let n = m.len().max(1) as f64;
        out.push(s1 / n);
        out.push(s2 / n);
    }
}

impl BurnInProgress {
    /// A burn-in at sweep 0 for `n_chains` chains and the given pilot.
    pub fn new(pilot: ChainState, n_chains: usize, classes: &ForceClasses) -> BurnInProgress {
        let nq = 2 * classes.len();
        BurnInProgress {
            sweeps_done: 0,
            window: 0,
            pilot,
            pilot_max: vec![0.0; classes.len()],
            current: (0..n_chains).map(|_| ChainWindow::new(nq)).collect(),
            previous: None,
            checks: Vec::new(),
        }
    }

    /// Whether the sums have the sizes of `n_chains` chains and `n_quantities` quantities
    /// and the counters fit the window (for a checkpoint read back).
    pub fn is_consistent(&self, n_chains: usize, n_classes: usize, min: u64, max: u64) -> bool {
        let nq = 2 * n_classes;
        let (start, end) = window_range(self.window, min, max);
        self.current.len() == n_chains
            && self.pilot_max.len() == n_classes
            && (start..end).contains(&self.sweeps_done)
            && self.checks.len() == self.window as usize
            && self.current.iter().all(|w| {
                w.batch_sum.len() == nq * WINDOW_BATCHES
                    && w.half_sum2.len() == 2 * nq
                    && (w.shift.is_empty() == (self.sweeps_done == start))
                    && (w.shift.is_empty() || w.shift.len() == nq)
            })
            && self
                .previous
                .as_ref()
                .is_none_or(|p| p.mean.len() == nq && p.var_of_mean.len() == nq && self.window > 0)
            && (self.window == 0 || self.previous.is_some())
    }

    /// Whether a fixed burn-in of `sweeps` sweeps in progress is consistent: no windows,
    /// `n_classes` pilot maxima, fewer sweeps done than the pilot runs (max(`sweeps`, 2)).
    pub fn is_consistent_fixed(&self, n_classes: usize, sweeps: u64) -> bool {
        self.window == 0
            && self.current.is_empty()
            && self.previous.is_none()
            && self.checks.is_empty()
            && self.pilot_max.len() == n_classes
            && self.sweeps_done < sweeps.max(2)
    }

    /// Test the window that just ended (`len` sweeps), record the check and return whether
    /// it passed; then start the next window.
    pub fn close_window(&mut self, len: u64, names: &[String]) -> bool {
        let (check, moments) = test_window(
            &self.current,
            self.previous.as_ref(),
            len,
            self.sweeps_done,
            names,
        );
        let pass = check.pass;
        self.checks.push(check);
        self.previous = Some(moments);
        self.window += 1;
        self.current = (0..self.current.len())
            .map(|_| ChainWindow::new(names.len()))
            .collect();
        pass
    }
}

fn nan() -> f64 {
    f64::NAN
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_double_from_half_the_minimum_and_stop_at_the_cap() {
        assert_eq!(window_range(0, 200, 51200), (0, 100));
        assert_eq!(window_range(1, 200, 51200), (100, 200));
        assert_eq!(window_range(2, 200, 51200), (200, 400));
        assert_eq!(window_range(9, 200, 51200), (25600, 51200));
        assert_eq!(window_range(3, 200, 700), (400, 700));
    }
}
