//! Run control: the target-ESS stopping rule, its checks and how a run ended.
use crate::analysis::observe;
use crate::analysis::observe::ClassResult;
use crate::analysis::observe::SlowestForce;
use crate::error::{FneError, Result};
use crate::run::RunState;
use crate::run::SampleSettings;
use serde::{Deserialize, Serialize};

/// The ESS values a target-ESS run stops on (the ones summary.json reports): the smallest
/// bulk ESS of a class mean and of a class second moment (a class whose value does not
/// fluctuate counts as infinite), and the slowest force's batch-means ESS. Infinite when
/// there is nothing to measure (e.g. a zero-dimensional polytope). NaN when a value could
/// not be diagnosed (too few draws, non-finite values): NaN propagates through the minimum
/// and never satisfies the stopping rule.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EssReached {
    #[serde(with = "crate::io::bits::scalar")]
    /// Smallest bulk ESS of a class mean.
    pub class_mean: f64,
    #[serde(with = "crate::io::bits::scalar")]
    /// Smallest bulk ESS of a class second moment.
    pub class_second_moment: f64,
    #[serde(with = "crate::io::bits::scalar")]
    /// The slowest force's batch-means ESS.
    pub slowest_force: f64,
}

impl EssReached {
    /// From pooled results.
    pub fn of(classes: &[ClassResult], slowest: Option<&SlowestForce>) -> EssReached {
        let min = |it: &mut dyn Iterator<Item = f64>| it.fold(f64::INFINITY, nan_min);
        EssReached {
            class_mean: min(&mut classes
                .iter()
                .map(|c| fixed_or(c.mean_fixed, c.mean_diag.ess_bulk))),
            class_second_moment: min(&mut classes
                .iter()
                .map(|c| fixed_or(c.second_moment_fixed, c.second_moment_diag.ess_bulk))),
            slowest_force: slowest.map_or(f64::INFINITY, |s| s.ess),
        }
    }

    /// The smallest of the three; NaN if any is NaN.
    pub fn min(&self) -> f64 {
        nan_min(
            nan_min(self.class_mean, self.class_second_moment),
            self.slowest_force,
        )
    }

    /// Whether every value is known and at least `target` (a NaN never satisfies it).
    pub fn reaches(&self, target: f64) -> bool {
        let m = self.min();
        !m.is_nan() && m >= target
    }
}

/// The ESS of a series: infinite if it does not fluctuate (nothing to estimate), else `ess`.
fn fixed_or(fixed: bool, ess: f64) -> f64 {
    if fixed {
        f64::INFINITY
    } else {
        ess
    }
}

/// Minimum that propagates NaN (an unknown value is not a large one).
fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// One target-ESS check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EssCheck {
    /// Samples per chain at the check.
    pub samples_per_chain: u64,
    /// The ESS values at the check.
    pub ess: EssReached,
}

/// Why a run stopped: its fixed length, or the target-ESS rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// A fixed-length run recorded its `samples_per_chain` (no target ESS).
    Fixed,
    /// Every ESS reached the target.
    TargetReached,
    /// `max_samples_per_chain` was reached first.
    MaxSamples,
}

/// State of a target-ESS run (empty for a fixed-length run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct RunControl {
    /// The target-ESS checks made so far, in order.
    pub checks: Vec<EssCheck>,
    /// Why the run stopped; None while it goes on.
    pub stopped: Option<StopReason>,
}

/// How the run ended, for summary.json.
#[derive(Debug, Clone, Serialize)]
pub struct Stopping {
    /// The rule in words.
    pub rule: String,
    /// Samples per chain recorded.
    pub samples_per_chain: u64,
    /// The target ESS, if the run had one.
    pub target_ess: Option<f64>,
    /// With a target: the most samples per chain allowed.
    pub max_samples_per_chain: Option<u64>,
    /// `fixed`, `target_reached` or `max_samples`; `not_stopped` (None) for a target-ESS run
    /// whose rule has not decided yet.
    #[serde(serialize_with = "stop_reason_or_not_stopped")]
    pub stopped_because: Option<StopReason>,
    /// ESS of the final result (see [`EssReached`]) and its smallest value.
    pub ess_class_mean: f64,
    /// Smallest bulk ESS of a class second moment in the final result.
    pub ess_class_second_moment: f64,
    /// The slowest force's batch-means ESS in the final result.
    pub ess_slowest_force: f64,
    /// The smallest of the three ESS values.
    pub ess_min: f64,
    /// With a target: (samples per chain, smallest ESS) at every check.
    pub checks: Vec<(u64, f64)>,
}

impl RunState {
    /// With a target ESS: the samples per chain at which the rule is checked. The first check
    /// is at `samples_per_chain`; each next one a quarter later (rounded up), the last at
    /// `max_samples_per_chain`.
    pub fn check_points(settings: &SampleSettings) -> impl Iterator<Item = u64> {
        let max = settings
            .max_samples_per_chain
            .max(settings.samples_per_chain);
        let mut next = Some(settings.samples_per_chain.max(1));
        std::iter::from_fn(move || {
            let s = next?;
            next = (s < max).then(|| s.saturating_add(s.div_ceil(4)).min(max));
            Some(s)
        })
    }

    /// Samples per chain at which sampling pauses next: the end of a fixed run, or the next
    /// target-ESS check.
    pub(super) fn next_goal(&self) -> u64 {
        if self.settings.target_ess.is_none() {
            return self.settings.samples_per_chain;
        }
        let done = self.samples_done();
        Self::check_points(&self.settings)
            .find(|&s| s >= done && !self.control.checks.iter().any(|c| c.samples_per_chain == s))
            .unwrap_or(done)
    }

    /// The target-ESS check at `goal` samples per chain.
    pub(super) fn check(&mut self, goal: u64) -> Result<()> {
        let spec = self.spec.as_ref().ok_or_else(|| {
            FneError::State("burn in first: call RunState::burn_in before sampling".into())
        })?;
        let (classes, slowest, _) = observe::summarise(spec, &self.observations, &[]);
        let ess = EssReached::of(&classes, slowest.as_ref());
        self.control.checks.push(EssCheck {
            samples_per_chain: goal,
            ess,
        });
        self.control.stopped = decision(&self.settings, goal, &ess);
        Ok(())
    }
}

/// The stopping rule at a check at `goal` samples per chain with ESS values `ess`: stop
/// when every ESS reached the target, else at the most samples; None: go on.
pub(super) fn decision(
    settings: &SampleSettings,
    goal: u64,
    ess: &EssReached,
) -> Option<StopReason> {
    let target = settings.target_ess.unwrap_or(0.0);
    if ess.reaches(target) {
        Some(StopReason::TargetReached)
    } else if goal >= settings.max_samples_per_chain {
        Some(StopReason::MaxSamples)
    } else {
        None
    }
}

impl RunState {
    /// How the run ended (see [`Stopping`]).
    pub(super) fn stopping(
        &self,
        classes: &[ClassResult],
        slowest: Option<&SlowestForce>,
    ) -> Stopping {
        let s = &self.settings;
        let ess = EssReached::of(classes, slowest);
        let (rule, because) = match s.target_ess {
            None => (
                format!("fixed: {} samples per chain", s.samples_per_chain),
                Some(StopReason::Fixed),
            ),
            Some(x) => (
                format!(
                    "target ESS {x}: stop at the first check where the smallest bulk ESS of the class means and second moments and the slowest force's batch-means ESS are all >= {x}; checks at {} samples per chain and then every quarter more, at most {}",
                    s.samples_per_chain, s.max_samples_per_chain
                ),
                self.control.stopped,
            ),
        };
        Stopping {
            rule,
            samples_per_chain: self.samples_done(),
            target_ess: s.target_ess,
            max_samples_per_chain: s.target_ess.map(|_| s.max_samples_per_chain),
            stopped_because: because,
            ess_class_mean: ess.class_mean,
            ess_class_second_moment: ess.class_second_moment,
            ess_slowest_force: ess.slowest_force,
            ess_min: ess.min(),
            checks: self
                .control
                .checks
                .iter()
                .map(|c| (c.samples_per_chain, c.ess.min()))
                .collect(),
        }
    }
}

/// [`Stopping::stopped_because`] as summary.json writes it.
fn stop_reason_or_not_stopped<S: serde::Serializer>(
    r: &Option<StopReason>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    match r {
        Some(r) => r.serialize(s),
        None => s.serialize_str("not_stopped"),
    }
}
