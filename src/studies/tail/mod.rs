//! The deep tail of P(f) (van Eerd et al., PRE 75, 060302(R), 2007): umbrella sampling on the
//! value of a single force, down to P ~ 1e-45 and below.
//!
//! The observable is one force f_i of a class, the linear function `g.f` with `g = e_i`; the
//! windows are the machinery of [`crate::studies::scan`] (hard walls: two extra inequality rows
//! `a_k <= f_i <= b_k` of the polytope, chains recording the observable, batch-means errors of
//! ln fractions). Window 0 is the free polytope (no walls): its histogram is P(f_i) itself,
//! normalised. Window k + 1 starts at the value a_{k+1} above which window k has K samples
//! (K = max(`min_shared`, `shared_fraction` x samples)), and its upper wall is placed where the
//! density, extrapolated with the slope of ln P measured in window k's top K samples, has
//! fallen by `drop` (at least a quarter of the shared stretch above b_k, at most 4 times the
//! width of window k; none once it would pass the exact maximum f_max of the force). The
//! shared stretch S = [a_{k+1}, b_k] gives the offset ln P_k(S) - ln P_{k+1}(S) of window
//! k + 1 (with hard walls both fractions are Z(S) over the window's Z), so ln P(f) is absolute
//! (window 0 is normalised). Windows are placed until the density falls below `down_to` (in
//! units of f / <f>), the force reaches its end point f_max (to 1e-12 relative), or the window
//! budget is used.
//!
//! Each window owns the stretch [a_k, a_{k+1}) (the last one everything above a_K) and
//! reports P there in `bins_per_window` bins (window 0: 4 x as many). The standard error of a
//! bin counts every offset below it and the bin's own fraction, each window's terms as one
//! linear combination with batch-means variance (windows are independent).
//!
//! For a class whose forces are equivalent by symmetry (lattices), P of one force is the class
//! density. That is checked, not assumed: in the free window the sampled force and a second
//! member must agree in their first two moments, and the sampled force with the class mean
//! ([`SymmetryCheck`], |z| <= [`SYMMETRY_Z_LIMIT`]); the summary records the check. For other classes (disordered packings), `forces` > 1 samples several forces of
//! the class (spread evenly over its members), each with its own ladder of windows; the
//! summary says which, and reports the fit for each force.
//!
//! The fit ([`fit_tail`]): ln(-ln P) = ln c + alpha ln(f/<f>) by generalised least squares over
//! the bins with `fit_p_min` <= P <= `fit_p_max`, with the covariance of the stitched bins
//! (bins above a common offset share its variance), so P ~ exp(-c (f/<f>)^alpha). Its errors
//! come three ways: from that covariance model (`alpha_se_model`), from the full covariance of
//! the bins propagated from every window's batch-means errors through the fit's weights
//! (`alpha_se_full_cov`, module `errors`), and, with [`TailSettings::lineages`] (the
//! default), from the spread of the chains' independent lineages through the ladder
//! (`alpha_se_lineages`), which also keeps the correlation a chain's state carries from one
//! window into the next. The reported `alpha_se` / `c_se` are the lineage errors where the
//! lineages stayed apart, else the model's (`TailFit::errors` says which).

#![warn(missing_docs)]

mod curve;
mod errors;
mod fit;
mod ladder;
mod output;
mod symmetry;

pub use curve::{TailBin, TailCurve};
pub use fit::{fit_tail, TailErrors, TailFit};
pub use ladder::{direct_ln_p, tail, TailResult, TailWindow};
pub use output::{
    read_tail_csv, read_tail_fits, summary, tail_csv, write_tail_outputs, TailFitLine, TailSummary,
};
pub use symmetry::{SymmetryCheck, SYMMETRY_Z_LIMIT};

use crate::error::{FneError, Result};
use crate::run::BurnInRule;
use crate::run::SampleSettings;
use serde::Serialize;

/// Default [`TailSettings::down_to`]: the density P(f/<f>) to reach.
pub const DEFAULT_DOWN_TO: f64 = 1e-45;
/// Default [`TailSettings::drop`]: ln P falls by about this much across a window.
pub const DEFAULT_DROP: f64 = 4.0;
/// Default [`TailSettings::shared_fraction`].
pub const DEFAULT_SHARED_FRACTION: f64 = 0.15;
/// Default [`TailSettings::min_shared`].
pub const DEFAULT_MIN_SHARED: u64 = 50;
/// Default [`TailSettings::bins_per_window`].
pub const DEFAULT_BINS_PER_WINDOW: usize = 6;
/// Default [`TailSettings::max_windows`].
pub const DEFAULT_MAX_WINDOWS: usize = 200;
/// Default [`TailSettings::forces`].
pub const DEFAULT_FORCES: usize = 1;
/// Default [`TailSettings::fit_p_max`].
pub const DEFAULT_FIT_P_MAX: f64 = 1e-10;
/// Default samples per chain of a window (the CLI's `--samples`).
pub const DEFAULT_SAMPLES: u64 = 2000;
/// Default burn-in sweeps of a window (the CLI's `--burn-in`).
pub const DEFAULT_BURN_IN: u64 = 50;
/// Fewest counts a bin needs to count for the depth reached and the fit.
pub const MIN_BIN_COUNTS: u64 = 20;
/// A ladder ends when the next lower wall is within this fraction of f_max of the end point (a few hundred ulps of f_max).
pub const END_POINT_TOLERANCE: f64 = 1e-12;

/// Settings of a tail run. Defaults: [`TailSettings::default`] and the `DEFAULT_*` constants
/// of this module.
#[derive(Debug, Clone, Serialize)]
pub struct TailSettings {
    /// The force class whose tail is sampled (a class name of the network, e.g. "all").
    pub class: String,
    /// Forces of the class sampled, each with its own windows (1: the class is taken as
    /// symmetric, P of one force is the class density). Default [`DEFAULT_FORCES`].
    pub forces: usize,
    /// Place windows until the density P(f/<f>) falls below this, in (0, 1). Default
    /// [`DEFAULT_DOWN_TO`].
    pub down_to: f64,
    /// Target fall of ln P across one window (natural log units), > 0. Default
    /// [`DEFAULT_DROP`].
    pub drop: f64,
    /// Samples of a window above the next window's lower wall, as a fraction of its samples,
    /// in (0, 1). Default [`DEFAULT_SHARED_FRACTION`].
    pub shared_fraction: f64,
    /// Fewest samples above the next lower wall (at least 1). Default [`DEFAULT_MIN_SHARED`].
    pub min_shared: u64,
    /// Output bins per window over the stretch it owns (window 0: 4 x as many), at least 1.
    /// Default [`DEFAULT_BINS_PER_WINDOW`].
    pub bins_per_window: usize,
    /// Most windows per force (at least 1); the ladder stops there, short of `down_to`.
    /// Default [`DEFAULT_MAX_WINDOWS`].
    pub max_windows: usize,
    /// The fit uses bins with P(f/<f>) at most this, in (0, 1). Default [`DEFAULT_FIT_P_MAX`].
    pub fit_p_max: f64,
    /// The fit uses bins with P(f/<f>) at least this (None: every deeper bin), below
    /// `fit_p_max`.
    pub fit_p_min: Option<f64>,
    /// Chain c of every window starts from a state of chain c of the window below (where it
    /// has one in the shared stretch), so that the chains of window 0 and their descendants
    /// form independent lineages through the ladder and the fit's errors from the spread of
    /// the lineages ([`TailFit::alpha_se_lineages`], then the reported `alpha_se`) hold.
    /// Default true (since session 9); false: the starts are spread over all chains' states
    /// (the default before), lineages merge and the fit model's errors are reported.
    pub lineages: bool,
    /// Chains, samples, burn-in, seed, basis route of every window (`exact_fmax_limit` is
    /// ignored: f_max of the sampled forces is always found by LP).
    pub sample: SampleSettings,
}

impl Default for TailSettings {
    /// The tail of class "all" down to [`DEFAULT_DOWN_TO`], [`DEFAULT_SAMPLES`] samples per
    /// chain and [`DEFAULT_BURN_IN`] sweeps of burn-in per window.
    fn default() -> Self {
        TailSettings {
            class: "all".into(),
            forces: DEFAULT_FORCES,
            down_to: DEFAULT_DOWN_TO,
            drop: DEFAULT_DROP,
            shared_fraction: DEFAULT_SHARED_FRACTION,
            min_shared: DEFAULT_MIN_SHARED,
            bins_per_window: DEFAULT_BINS_PER_WINDOW,
            max_windows: DEFAULT_MAX_WINDOWS,
            fit_p_max: DEFAULT_FIT_P_MAX,
            fit_p_min: None,
            lineages: true,
            sample: SampleSettings {
                samples_per_chain: DEFAULT_SAMPLES,
                burn_in_sweeps: DEFAULT_BURN_IN,
                burn_in_rule: BurnInRule::Fixed,
                ..Default::default()
            },
        }
    }
}

fn probability(name: &str, x: f64) -> Result<()> {
    if x.is_nan() || x <= 0.0 || x >= 1.0 {
        return Err(FneError::setting(
            name,
            format!("must lie in (0, 1) (a density P(f/<f>) to reach), got {x}"),
        ));
    }
    Ok(())
}

impl TailSettings {
    /// Refuse settings a tail run cannot use; the error names the field.
    pub fn validate(&self) -> Result<()> {
        if self.class.is_empty() {
            return Err(FneError::setting("class", "empty class name"));
        }
        if self.forces == 0 {
            return Err(FneError::setting("forces", "must be at least 1"));
        }
        probability("down_to", self.down_to)?;
        probability("fit_p_max", self.fit_p_max)?;
        if let Some(m) = self.fit_p_min {
            probability("fit_p_min", m)?;
            if m >= self.fit_p_max {
                return Err(FneError::setting(
                    "fit_p_min",
                    format!("{m} is not below fit_p_max = {}", self.fit_p_max),
                ));
            }
        }
        if !(self.drop.is_finite() && self.drop > 0.0) {
            return Err(FneError::setting(
                "drop",
                format!("must be a positive number, got {}", self.drop),
            ));
        }
        if self.shared_fraction.is_nan()
            || self.shared_fraction <= 0.0
            || self.shared_fraction >= 1.0
        {
            return Err(FneError::setting(
                "shared_fraction",
                format!("must lie in (0, 1), got {}", self.shared_fraction),
            ));
        }
        if self.min_shared == 0 {
            return Err(FneError::setting("min_shared", "must be at least 1"));
        }
        if self.bins_per_window == 0 {
            return Err(FneError::setting("bins_per_window", "must be at least 1"));
        }
        if self.max_windows == 0 {
            return Err(FneError::setting("max_windows", "must be at least 1"));
        }
        self.sample.validate()?;
        let n = self.sample.chains as u64 * self.sample.samples_per_chain;
        let k = self.shared_samples();
        if k >= n {
            return Err(FneError::setting(
                "min_shared",
                format!(
                    "{k} shared samples need more than the {n} samples of a window (chains x \
                     samples)"
                ),
            ));
        }
        Ok(())
    }

    /// K: samples of a window above the next lower wall.
    pub fn shared_samples(&self) -> u64 {
        let n = self.sample.chains as u64 * self.sample.samples_per_chain;
        self.min_shared
            .max((self.shared_fraction * n as f64).ceil() as u64)
    }
}

#[cfg(test)]
mod tests;
