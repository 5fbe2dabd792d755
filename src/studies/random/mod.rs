//! Random constraint matrices (Sec. 6.6.2): does P(f) keep its shape when the spatial
//! structure of the balance block is thrown away?
//!
//! A [`Template`] holds a packing's constraint system. Each [`EnsembleSpec`] builds, per
//! realization, a [`ForceNetwork`](crate::constraints::ForceNetwork) with the packing's
//! number of forces whose balance block is replaced ([`random_network`]):
//!
//! - [`RandomKind::Packing`]: the packing's own matrix (the reference; realizations differ
//!   only in the chain seeds, so their spread is pure sampling noise);
//! - [`RandomKind::Directions`]: same contact topology and Newton's third law (+u on particle
//!   j, -u on particle i; +n on the particle of a wall contact), isotropic random unit vectors;
//! - [`RandomKind::Sparse`]: the sparsity pattern of a maximal set of independent balance rows,
//!   i.i.d. entries;
//! - [`RandomKind::Dense`]: `rank(balance)` dense rows of i.i.d. entries;
//! - [`RandomKind::None`]: no balance rows and the single row `sum f = n force_unit`
//!   (the Sec. 6.3 ensemble; the packing's own scale rows need not bound the polytope without
//!   force balance, e.g. a wall load fixes only the wall forces).
//!
//! Scale/stress rows: all kinds except `none` keep the packing's rows as they are
//! ([`StressRowsMode::Keep`], default), so the balance block is the only thing that differs
//! from the packing. For `directions`, [`StressRowsMode::Recompute`] instead rebuilds the
//! stress rows from the random directions (the fictitious packing then carries the target
//! stress in its own axes). docs/random-matrices.md argues the choice.
//!
//! Observables are in x = f/\<f>, with \<f> the realization's ensemble mean over all n forces,
//! on a common binning [0, x_max) ([`XBinning`]). Each realization is sampled with
//! [`run::sample`](crate::run::sample) on `fine_bins` bins in f and re-binned into x by
//! overlap (uniform density inside a fine bin). Forces pinned as implicit zeros are exactly
//! 0 in every sample: they are removed from bin 0 and reported as a delta weight
//! `zero_fraction` (the histogram stays normalised over all n forces, so it integrates to
//! 1 - zero_fraction - overflow).
//!
//! Realizations whose polytope is empty, unbounded, inconsistent, or where a solver failed
//! have no P(x): they are counted by [`Outcome`], never dropped silently.
//!
//! Reproducibility: realization r uses the matrix stream and chain seed
//! [`realization_seed`]`(seed, r)`; realizations are computed in parallel but collected in
//! order, so the same settings give identical results.
//!
//! Modules: the random matrices ([`Template`], [`random_network`]), one realization
//! ([`run_realization`]), an ensemble and its shape ([`run_ensemble`], [`aggregate`]), the
//! comparison with the packing ([`compare`]), a whole study ([`run_study`]) and its files
//! ([`write_random_outputs`]).

#![warn(missing_docs)]

mod comparison;
mod ensemble;
mod matrices;
mod output;
mod realization;

pub use comparison::{compare, ks_distance, l1_distance, Comparison};
pub use ensemble::{
    aggregate, line_at_zero, run_ensemble, run_study, tail_fit, EnsembleResult, Estimate,
    OutcomeCounts, RandomStudy, Shape,
};
pub use matrices::{random_network, realization_seed, Template};
pub use output::{
    comparison_json, histograms_csv, realizations_csv, timing_json, write_random_outputs,
};
pub use realization::{run_realization, Outcome, Realization};

use crate::error::{FneError, Result};
use crate::run::BurnInRule;
use crate::run::SampleSettings;
use rand::RngExt;
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Default [`RandomSettings::realizations`]: realizations per ensemble.
pub const DEFAULT_REALIZATIONS: usize = 10;
/// Default [`RandomSettings::seed`].
pub const DEFAULT_SEED: u64 = 1;
/// Default `samples_per_chain` of [`RandomSettings::sample`]: recorded samples per chain per
/// realization.
pub const DEFAULT_SAMPLES_PER_CHAIN: u64 = 4000;
/// Default `chains` of [`RandomSettings::sample`]: chains per realization.
pub const DEFAULT_CHAINS: usize = 2;
/// Default [`XBinning::x_max`]: upper end of the common binning in x = f/\<f>.
pub const DEFAULT_X_MAX: f64 = 6.0;
/// Default [`XBinning::n_bins`]: bins of the common binning in x.
pub const DEFAULT_X_BINS: usize = 60;
/// Default [`RandomSettings::fine_bins`]: bins in f per realization before re-binning into x.
pub const DEFAULT_FINE_BINS: usize = 1200;
/// Default [`RandomSettings::tail_from`]: tail fits use bins with centre x >= 1.5.
pub const DEFAULT_TAIL_FROM: f64 = 1.5;

/// What replaces the balance block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum RandomKind {
    /// The packing's own matrix (reference).
    Packing,
    /// Same topology and Newton's third law, random isotropic unit directions.
    Directions,
    /// Same sparsity pattern, i.i.d. entries.
    Sparse,
    /// Dense i.i.d. matrix with rank(balance) rows.
    Dense,
    /// No balance rows; sum f fixed (Sec. 6.3).
    None,
}

impl RandomKind {
    /// Whether the kind draws i.i.d. matrix entries (and so takes an [`EntryLaw`]).
    pub fn uses_entries(&self) -> bool {
        matches!(self, RandomKind::Sparse | RandomKind::Dense)
    }
}

/// Law of the i.i.d. entries of `sparse` and `dense` blocks. All three are symmetric about 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum EntryLaw {
    /// Uniform on [-1, 1].
    Uniform,
    /// Standard normal.
    Gaussian,
    /// Standard Cauchy (median 0, half-width 1).
    Cauchy,
}

impl EntryLaw {
    /// One draw.
    pub fn draw(&self, rng: &mut Xoshiro256PlusPlus) -> f64 {
        match self {
            EntryLaw::Uniform => rng.random_range(-1.0..1.0),
            EntryLaw::Gaussian => rng.sample(StandardNormal),
            EntryLaw::Cauchy => loop {
                let u: f64 = rng.random();
                if u > 0.0 {
                    break (std::f64::consts::PI * (u - 0.5)).tan();
                }
            },
        }
    }
}

/// What happens to the stress rows for `directions`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum StressRowsMode {
    /// Keep the packing's rows (computed from its real contact directions).
    #[default]
    Keep,
    /// Recompute the stress rows from the random directions (`directions` only).
    Recompute,
}

/// One ensemble of random matrices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnsembleSpec {
    /// What replaces the balance block.
    pub kind: RandomKind,
    /// Entry law (sparse and dense only).
    pub entries: Option<EntryLaw>,
    /// What happens to the stress rows (`Recompute` for `directions` only).
    pub stress_rows: StressRowsMode,
}

impl EnsembleSpec {
    /// Short label, e.g. `dense/gaussian`, `directions/recompute`.
    pub fn label(&self) -> String {
        let k = kind_name(self.kind);
        match (self.entries, self.kind, self.stress_rows) {
            (Some(e), _, _) => format!("{k}/{}", law_name(e)),
            (None, RandomKind::Directions, StressRowsMode::Recompute) => format!("{k}/recompute"),
            _ => k.to_string(),
        }
    }
}

pub(super) fn kind_name(k: RandomKind) -> &'static str {
    match k {
        RandomKind::Packing => "packing",
        RandomKind::Directions => "directions",
        RandomKind::Sparse => "sparse",
        RandomKind::Dense => "dense",
        RandomKind::None => "none",
    }
}

fn law_name(e: EntryLaw) -> &'static str {
    match e {
        EntryLaw::Uniform => "uniform",
        EntryLaw::Gaussian => "gaussian",
        EntryLaw::Cauchy => "cauchy",
    }
}

/// The ensembles for a list of kinds and entry laws: the packing first, then each kind (sparse
/// and dense once per entry law).
pub fn ensembles(
    kinds: &[RandomKind],
    laws: &[EntryLaw],
    stress_rows: StressRowsMode,
) -> Vec<EnsembleSpec> {
    let mut v = vec![EnsembleSpec {
        kind: RandomKind::Packing,
        entries: None,
        stress_rows: StressRowsMode::Keep,
    }];
    for &k in kinds {
        if k == RandomKind::Packing {
            continue;
        }
        if k.uses_entries() {
            for &e in laws {
                v.push(EnsembleSpec {
                    kind: k,
                    entries: Some(e),
                    stress_rows: StressRowsMode::Keep,
                });
            }
        } else {
            v.push(EnsembleSpec {
                kind: k,
                entries: None,
                stress_rows: if k == RandomKind::Directions {
                    stress_rows
                } else {
                    StressRowsMode::Keep
                },
            });
        }
    }
    v
}

/// Common binning in x = f/\<f>: `n_bins` bins on `[0, x_max)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct XBinning {
    /// Upper end of the binning in x = f/\<f> (> 0, finite). Default [`DEFAULT_X_MAX`].
    pub x_max: f64,
    /// Number of bins (at least 4). Default [`DEFAULT_X_BINS`].
    pub n_bins: usize,
}

impl Default for XBinning {
    fn default() -> Self {
        XBinning {
            x_max: DEFAULT_X_MAX,
            n_bins: DEFAULT_X_BINS,
        }
    }
}

impl XBinning {
    /// Refuse a binning that cannot work: `x_max` not positive and finite, or fewer than 4
    /// bins (the setting is named `x-bins`).
    pub fn validate(&self) -> Result<()> {
        if !(self.x_max.is_finite() && self.x_max > 0.0) || self.n_bins < 4 {
            return Err(FneError::setting(
                "x-bins",
                "needs x_max > 0 and at least 4 bins",
            ));
        }
        Ok(())
    }

    /// Bin width in x.
    pub fn width(&self) -> f64 {
        self.x_max / self.n_bins as f64
    }
    /// Centre of bin b.
    pub fn centre(&self, b: usize) -> f64 {
        (b as f64 + 0.5) * self.width()
    }
}

/// Settings of a random-matrix study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomSettings {
    /// Sampling settings per realization; `seed` is replaced by [`realization_seed`] and
    /// `n_bins` by `fine_bins`.
    pub sample: SampleSettings,
    /// Realizations per ensemble (random matrices; for the packing: independent runs), at
    /// least 1. Default [`DEFAULT_REALIZATIONS`].
    pub realizations: usize,
    /// Seed of the study; realization r uses [`realization_seed`]`(seed, r)`. Default
    /// [`DEFAULT_SEED`].
    pub seed: u64,
    /// The common binning in x = f/\<f>.
    pub binning: XBinning,
    /// Bins in f per realization before re-binning into x (at least `binning.n_bins`).
    /// Default [`DEFAULT_FINE_BINS`].
    pub fine_bins: usize,
    /// Tail fits use bins with centre >= `tail_from` (in x, finite). Default
    /// [`DEFAULT_TAIL_FROM`].
    pub tail_from: f64,
}

impl Default for RandomSettings {
    fn default() -> Self {
        RandomSettings {
            sample: SampleSettings {
                samples_per_chain: DEFAULT_SAMPLES_PER_CHAIN,
                chains: DEFAULT_CHAINS,
                burn_in_rule: BurnInRule::Fixed,
                ..Default::default()
            },
            realizations: DEFAULT_REALIZATIONS,
            seed: DEFAULT_SEED,
            binning: XBinning::default(),
            fine_bins: DEFAULT_FINE_BINS,
            tail_from: DEFAULT_TAIL_FROM,
        }
    }
}

impl RandomSettings {
    /// Refuse settings that cannot work: no realizations, a bad binning
    /// ([`XBinning::validate`]), fewer fine bins than x bins, a non-finite `tail_from`, or
    /// invalid sampling settings ([`SampleSettings::validate`]). The error names the field.
    pub fn validate(&self) -> Result<()> {
        if self.realizations == 0 {
            return Err(FneError::setting(
                "realizations",
                "needs at least one realization",
            ));
        }
        self.binning.validate()?;
        if self.fine_bins < self.binning.n_bins {
            return Err(FneError::setting(
                "fine-bins",
                "must be at least the number of x bins",
            ));
        }
        if !self.tail_from.is_finite() {
            return Err(FneError::setting(
                "tail_from",
                format!("must be finite, found {}", self.tail_from),
            ));
        }
        self.sample.validate()
    }
}

#[cfg(test)]
mod tests;
