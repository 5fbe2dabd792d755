//! Biaxial scans (Sec. 6.6.1): the ensemble at fixed pressure as a function of the anisotropy
//! tau = (sxx - syy)/(sxx + syy), and the relative phase-space volume ln Omega(tau) - ln Omega(0).
//!
//! Leaving the anisotropy row out turns tau into a linear function `tau(f) = g.f` on a larger
//! polytope P' whose slices at fixed tau are the fixed-anisotropy ensembles. Uniform sampling
//! of P' gives tau the density Omega(tau) / Z (the slices are parallel, so the Jacobian is a
//! constant). To reach the tails, P' is sampled in overlapping windows lo <= tau(f) <= hi (two
//! extra inequality rows of the polytope) and the windows' histograms are stitched by matching
//! their overlaps (umbrella sampling with hard walls).
//!
//! Modules: [`Anisotropy`] (tau as a linear function of the forces, its exact range), the
//! fixed-tau ensembles ([`fixed_tau_points`]), the umbrella windows and their stitching into
//! ln Omega ([`omega_curve`]), and the output files ([`write_scan_outputs`]).

#![warn(missing_docs)]

mod anisotropy;
pub(crate) mod histogram;
mod omega;
mod output;
mod points;
mod windows;

pub use anisotropy::Anisotropy;
pub use omega::{direct_ln_omega, omega_curve, single_window_ln_omega, OmegaCurve};
pub use output::{omega_csv, scan_csv, scan_json, windows_csv, write_scan_outputs};
pub use points::{fixed_tau_points, ClassMoments, ScanPoint};
pub use windows::ScanWindow;

use crate::error::{FneError, Result};
use crate::run::BurnInRule;
use crate::run::SampleSettings;
use serde::Serialize;

/// Default [`ScanSettings::steps`]: fixed-tau ensembles across the range, end points included.
pub const DEFAULT_STEPS: usize = 9;
/// Default [`ScanSettings::windows`]: nominal umbrella windows spanning the range.
pub const DEFAULT_WINDOWS: usize = 10;
/// Default [`ScanSettings::bins_per_window`]: tau bins per nominal window.
pub const DEFAULT_BINS_PER_WINDOW: usize = 8;
/// Default [`ScanSettings::shared_fraction`]: consecutive windows aim to share 1/8 of a
/// window's samples (see [`omega_curve`] for why).
pub const DEFAULT_SHARED_FRACTION: f64 = 0.125;
/// Default [`ScanSettings::min_shared`].
pub const DEFAULT_MIN_SHARED: u64 = 50;
/// Default [`ScanSettings::max_windows`] as a multiple of the nominal `windows`.
pub const DEFAULT_MAX_WINDOWS_FACTOR: usize = 4;
/// Most fixed-tau ensembles of a scan ([`ScanSettings::steps`]).
pub const MAX_STEPS: usize = 100_000;
/// Most umbrella windows, nominal or placed ([`ScanSettings::windows`],
/// [`ScanSettings::max_windows`]).
pub const MAX_WINDOWS: usize = 100_000;
/// Most tau bins per umbrella window ([`ScanSettings::bins_per_window`]).
pub const MAX_BINS_PER_WINDOW: usize = 100_000;

/// Settings of a scan. Defaults: [`ScanSettings::default`] and the `DEFAULT_*` constants of
/// this module.
#[derive(Debug, Clone, Serialize)]
pub struct ScanSettings {
    /// Lowest anisotropy of the scan (dimensionless, in [-1, 1]); must be below `to`.
    pub from: f64,
    /// Highest anisotropy of the scan (dimensionless, in [-1, 1]).
    pub to: f64,
    /// Fixed-tau ensembles sampled at `steps` anisotropies from `from` to `to` inclusive
    /// (0 or 1: only `from`). Default [`DEFAULT_STEPS`].
    pub steps: usize,
    /// Nominal umbrella windows spanning [from, to] for ln Omega; 0 disables. With
    /// `bins_per_window` it sets the global tau grid (`(windows - 1) * step + bins_per_window`
    /// bins, `step = bins_per_window - bins_per_window / 4`), which is also the layout used
    /// where the density of tau is flat enough; the actual windows are placed adaptively.
    /// Default [`DEFAULT_WINDOWS`].
    pub windows: usize,
    /// tau bins per (nominal) window (neighbouring windows share a quarter of their bins);
    /// fewer than 4 are raised to 4. Default [`DEFAULT_BINS_PER_WINDOW`].
    pub bins_per_window: usize,
    /// Most windows the adaptive placement may use before giving up with
    /// [`FneError::ScanWindows`]; 0: [`DEFAULT_MAX_WINDOWS_FACTOR`] x `windows`.
    pub max_windows: usize,
    /// Counts wanted in the bins shared by consecutive windows, on each side, as a fraction of
    /// a window's recorded samples (at least `min_shared`), in (0, 1). Default
    /// [`DEFAULT_SHARED_FRACTION`].
    pub shared_fraction: f64,
    /// Fewest counts accepted in the shared bins on either side when the fraction cannot be
    /// reached even with one-bin advances or the narrowest window (at least 1). Default
    /// [`DEFAULT_MIN_SHARED`].
    pub min_shared: u64,
    /// Place the windows adaptively (default). `false`: the fixed nominal layout of earlier
    /// versions (exactly `windows` windows, each advancing by the nominal step), which fails
    /// where a window's shared bins are empty.
    pub adaptive: bool,
    /// Sampling of every fixed-tau ensemble and of every umbrella window.
    pub sample: SampleSettings,
}

impl Default for ScanSettings {
    /// A scan over the (empty) range [0, 0]: set `from` and `to`.
    fn default() -> Self {
        ScanSettings {
            from: 0.0,
            to: 0.0,
            steps: DEFAULT_STEPS,
            windows: DEFAULT_WINDOWS,
            bins_per_window: DEFAULT_BINS_PER_WINDOW,
            max_windows: 0,
            shared_fraction: DEFAULT_SHARED_FRACTION,
            min_shared: DEFAULT_MIN_SHARED,
            adaptive: true,
            sample: SampleSettings {
                burn_in_rule: BurnInRule::Fixed,
                ..SampleSettings::default()
            },
        }
    }
}

impl ScanSettings {
    /// The window budget: `max_windows`, or [`DEFAULT_MAX_WINDOWS_FACTOR`] x the nominal
    /// windows (at least 1) when it is 0.
    pub fn window_budget(&self) -> usize {
        if self.max_windows == 0 {
            DEFAULT_MAX_WINDOWS_FACTOR * self.windows.max(1)
        } else {
            self.max_windows
        }
    }

    /// Refuse settings a scan cannot use: a window budget below the nominal windows, a range
    /// that is not finite with `from < to`, `shared_fraction` outside (0, 1), `min_shared` 0,
    /// or invalid sampling settings ([`SampleSettings::validate`]). The error names the field.
    pub fn validate(&self) -> Result<()> {
        // 0 steps is valid for [`omega_curve`] alone; `fne scan` always samples the points
        if self.steps > MAX_STEPS {
            return Err(FneError::setting(
                "steps",
                format!(
                    "at most {MAX_STEPS} fixed-tau ensembles, got {}",
                    self.steps
                ),
            ));
        }
        if self.windows > MAX_WINDOWS || self.max_windows > MAX_WINDOWS {
            return Err(FneError::setting(
                "windows",
                format!(
                    "at most {MAX_WINDOWS} umbrella windows, got {} nominal and a budget of {}",
                    self.windows, self.max_windows
                ),
            ));
        }
        if self.windows > 0
            && (self.bins_per_window == 0 || self.bins_per_window > MAX_BINS_PER_WINDOW)
        {
            return Err(FneError::setting(
                "bins_per_window",
                format!(
                    "needs 1 to {MAX_BINS_PER_WINDOW} tau bins per umbrella window, got {}",
                    self.bins_per_window
                ),
            ));
        }
        let nw = self.windows.max(1);
        let max_windows = self.window_budget();
        if max_windows < nw {
            return Err(FneError::setting(
                "max_windows",
                format!("{max_windows} is fewer than the nominal {nw} windows"),
            ));
        }
        if !(self.from.is_finite() && self.to.is_finite()) || self.from >= self.to {
            return Err(FneError::setting(
                "from/to",
                format!("need finite from < to, got {} and {}", self.from, self.to),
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
        self.sample.validate()
    }
}

#[cfg(test)]
mod tests;
