//! One realization: its random network sampled and its P(f) re-binned into x = f/\<f>, or the
//! reason it has no ensemble.

use super::{random_network, realization_seed, EnsembleSpec, RandomSettings, Template, XBinning};
use crate::analysis::observe::Bin;
use crate::error::{FneError, Result};
use crate::run::{self, SampleSettings};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::Serialize;

/// What became of one realization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Sampled (possibly on a face, see `implicit_zeros`).
    Sampled,
    /// No repulsive force network exists (empty polytope).
    Infeasible,
    /// The scale rows do not bound the polytope.
    Unbounded,
    /// A f = b has no solution at all.
    Inconsistent,
    /// A solver or factorisation failed (reported with its message).
    Failed,
}

/// One realization's result.
#[derive(Debug, Clone, Serialize)]
pub struct Realization {
    /// Index r of the realization in its ensemble.
    pub index: usize,
    /// Its matrix stream and chain seed, [`realization_seed`]`(seed, r)`.
    pub seed: u64,
    /// Balance rows of its network.
    pub balance_rows: usize,
    /// What became of it.
    pub outcome: Outcome,
    /// The error message when not sampled.
    pub message: Option<String>,
    /// Number of forces pinned to zero (implicit equalities).
    pub implicit_zeros: usize,
    /// Dimension of the sampled polytope.
    pub dimension: usize,
    /// Rank of the balance block of this realization (from the null-space summary).
    pub balance_rank: usize,
    /// \<f> over all forces (force units).
    pub mean_force: f64,
    /// Variance of x = f/\<f> over all forces and samples.
    pub variance_x: f64,
    /// Fraction of forces pinned to zero (delta weight at x = 0).
    pub zero_fraction: f64,
    /// Fraction of force observations at x >= x_max (not binned).
    pub overflow_fraction: f64,
    /// Density of x per bin (continuous part).
    pub density: Vec<f64>,
    /// Observations per x bin (fractional after re-binning).
    pub counts: Vec<f64>,
}

impl Realization {
    /// A realization without an ensemble: its outcome from the error `e`, which it carries.
    fn failed(index: usize, seed: u64, balance_rows: usize, e: &FneError) -> Realization {
        let outcome = match e {
            FneError::Infeasible(_) => Outcome::Infeasible,
            FneError::Unbounded(_) => Outcome::Unbounded,
            FneError::Inconsistent(_) => Outcome::Inconsistent,
            _ => Outcome::Failed,
        };
        Realization {
            index,
            seed,
            balance_rows,
            outcome,
            message: Some(e.to_string()),
            implicit_zeros: 0,
            dimension: 0,
            balance_rank: 0,
            mean_force: f64::NAN,
            variance_x: f64::NAN,
            zero_fraction: f64::NAN,
            overflow_fraction: f64::NAN,
            density: Vec::new(),
            counts: Vec::new(),
        }
    }
}

/// Sample one realization. Errors that mean "this matrix has no ensemble" (infeasible,
/// unbounded, inconsistent, solver failures) are returned inside the [`Realization`]; only
/// setting errors (including invalid `settings`, [`RandomSettings::validate`]) are returned as
/// `Err`.
pub fn run_realization(
    t: &Template,
    spec: &EnsembleSpec,
    settings: &RandomSettings,
    index: usize,
) -> Result<Realization> {
    settings.validate()?;
    let seed = realization_seed(settings.seed, index);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let net = random_network(t, spec, &mut rng)?;
    let balance_rows = net.balance.n_rows();
    let s = SampleSettings {
        seed,
        n_bins: settings.fine_bins,
        ..settings.sample.clone()
    };
    let (setup, run, res) = match run::sample(net, &s) {
        Ok(x) => x,
        Err(e @ FneError::Setting { .. }) => return Err(e),
        Err(e) => return Ok(Realization::failed(index, seed, balance_rows, &e)),
    };
    let all = res
        .classes
        .iter()
        .find(|c| c.name == "all")
        .ok_or_else(|| FneError::State("the run's results have no class 'all'".into()))?;
    let n = setup.network.n_forces();
    let samples: u64 = run.observations.iter().map(|o| o.samples).sum();
    let n_obs = samples as f64 * n as f64;
    let pinned = setup.network.pins.len();
    let mean = all.mean;
    let w = settings.binning.width();
    let Some((counts, binned)) =
        rebin_into_x(&all.bins, mean, pinned as u64 * samples, &settings.binning)
    else {
        return Ok(Realization::failed(
            index,
            seed,
            balance_rows,
            &FneError::Numerical {
                stage: "re-binning".into(),
                detail: "fewer observations in the first bin than pinned forces".into(),
            },
        ));
    };
    let zero_fraction = pinned as f64 / n as f64;
    let overflow_fraction = 1.0 - zero_fraction - binned / n_obs;
    let density = counts.iter().map(|c| c / (n_obs * w)).collect();
    Ok(Realization {
        index,
        seed,
        balance_rows,
        outcome: Outcome::Sampled,
        message: None,
        implicit_zeros: setup.implicit_zeros.len(),
        dimension: setup.nullspace.dimension,
        balance_rank: setup.nullspace.balance_rank,
        mean_force: mean,
        variance_x: all.variance / (mean * mean),
        zero_fraction,
        overflow_fraction: overflow_fraction.max(0.0),
        density,
        counts,
    })
}

/// Re-bin a histogram of f into x = f/<f> on `binning` by overlap (uniform density inside a
/// bin of f), the `pinned_observations` (pinned forces x samples, exactly 0) taken out of the
/// first bin. Returns the observations per x bin and their total (observations at
/// x >= x_max are dropped), or None if the first bin holds fewer observations than the pinned.
fn rebin_into_x(
    bins: &[Bin],
    mean: f64,
    pinned_observations: u64,
    binning: &XBinning,
) -> Option<(Vec<f64>, f64)> {
    let nb = binning.n_bins;
    let w = binning.width();
    let mut counts = vec![0.0; nb];
    let mut binned = 0.0;
    for (k, b) in bins.iter().enumerate() {
        let mut c = b.count as f64;
        if k == 0 {
            // pinned forces are exactly zero in every sample: a delta at x = 0
            c -= pinned_observations as f64;
            if c < -0.5 {
                return None;
            }
            c = c.max(0.0);
        }
        if c == 0.0 {
            continue;
        }
        let (lo, hi) = (b.lo / mean, b.hi / mean);
        let span = hi - lo;
        let first = (lo / w).floor() as usize;
        let mut j = first;
        while j < nb {
            let (blo, bhi) = (j as f64 * w, (j + 1) as f64 * w);
            if blo >= hi {
                break;
            }
            let overlap = (bhi.min(hi) - blo.max(lo)).max(0.0);
            let add = c * overlap / span;
            counts[j] += add;
            binned += add;
            j += 1;
        }
    }
    Some((counts, binned))
}
