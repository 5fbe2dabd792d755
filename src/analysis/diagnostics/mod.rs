//! Convergence diagnostics for Markov chains: R̂ and effective sample size.
//!
//! The multi-chain diagnostics follow Vehtari, Gelman, Simpson, Carpenter and Bürkner (2021),
//! "Rank-normalization, folding, and localization: an improved R̂ for assessing convergence of
//! MCMC", *Bayesian Analysis* 16(2), as implemented in Stan, the `posterior` R package and ArviZ:
//!
//! * [`split_rhat`]: the classic potential scale reduction factor on split chains;
//! * [`rank_normalized_split_rhat`]: max of the bulk R̂ ([`rhat_bulk`], on rank-normalised
//!   split chains) and the tail R̂ ([`rhat_tail`], the same on the folded draws |x − median|);
//! * [`ess_basic`], [`ess_bulk`], [`ess_tail`], [`ess_quantile`]: effective sample sizes from
//!   the multi-chain autocorrelation estimate with Geyer's initial monotone sequence truncation;
//! * [`batch_means_ess`] and the streaming [`BatchMeans`]: batch-means ESS and standard error
//!   for one long series, in O(1) memory for the streaming version;
//! * [`inv_normal_cdf`]: Φ⁻¹ by Wichura's algorithm AS241 (PPND16), ~1e-16 relative accuracy;
//! * [`f_quantile`]: quantiles of Fisher's F distribution (the burn-in's between-chain test).
//!
//! # Input conventions
//!
//! A set of chains is a slice of slices, one per chain, in draw order. All chains should have the
//! same length; if they do not, every chain is truncated to the length of the shortest one (its
//! first draws are used), so that each chain contributes the same number of iterations.
//!
//! Each chain is split into two halves (the first ⌊n/2⌋ and the last ⌊n/2⌋ draws; for odd n the
//! middle draw is dropped, as in `posterior`), so a single chain is a valid input: its two halves
//! are compared with each other.
//!
//! # Degenerate input
//!
//! No function here panics on data. They return `f64::NAN` (as `posterior` returns `NA`) when:
//! there are no chains; fewer than 4 draws per chain (after splitting, fewer than 2 draws per
//! half); any draw is non-finite; or all draws are equal (|max − min| < `f64::EPSILON`, the test
//! `posterior` uses) — R̂ and ESS are undefined for a constant quantity. The ESS functions also
//! return NaN when a split half has fewer than 3 draws (chains of 4 or 5 draws), and
//! [`ess_tail`]/[`ess_quantile`] return NaN if the quantile indicator is constant. NaN
//! propagates through the max in [`rank_normalized_split_rhat`] and the min in [`ess_tail`].
//! Serialising a NaN field of [`Diagnostics`] with `serde_json` gives `null`.
//!
//! ESS estimates from very short chains (≤ 11 draws per chain, so that no lag pair of Geyer's
//! sequence can be formed) fall back to the cap S·log10(S), as in Stan and ArviZ; they carry no
//! information. (`posterior`'s R code gives S/2 there, an artefact of R's `1:0` indexing.)

#![warn(missing_docs)]

mod batch;
mod chains;
mod ess;
mod fdist;
mod normal;
mod rhat;

pub use batch::{
    batch_means_ess, batch_means_variance, batch_means_variance_flat, BatchMeans, BatchVariance,
};
pub use ess::{ess_basic, ess_bulk, ess_quantile, ess_tail};
pub use fdist::f_quantile;
pub use normal::inv_normal_cdf;
pub use rhat::{rank_normalized_split_rhat, rhat_bulk, rhat_tail, split_rhat};

use chains::{fold, nan_max, nan_min, split_chains, z_scale};
use ess::{ess_core, ess_quantile_split};
use rhat::rhat_core;
use serde::Serialize;

/// The standard convergence summary of one scalar quantity over several chains.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Diagnostics {
    /// [`rank_normalized_split_rhat`].
    pub rhat: f64,
    /// [`ess_bulk`].
    pub ess_bulk: f64,
    /// [`ess_tail`].
    pub ess_tail: f64,
}

impl Diagnostics {
    /// Computes all three diagnostics (fields are NaN for degenerate input; see module docs).
    pub fn of(chains: &[&[f64]]) -> Diagnostics {
        let Some(c) = split_chains(chains) else {
            return Diagnostics {
                rhat: f64::NAN,
                ess_bulk: f64::NAN,
                ess_tail: f64::NAN,
            };
        };
        let z = z_scale(&c);
        Diagnostics {
            rhat: nan_max(rhat_core(&z), rhat_core(&z_scale(&fold(&c)))),
            ess_bulk: ess_core(&z),
            ess_tail: nan_min(ess_quantile_split(&c, 0.05), ess_quantile_split(&c, 0.95)),
        }
    }

    /// True if R̂ < 1.01 and both ESS ≥ `min_ess` (Vehtari et al. recommend ≥ 100 per chain).
    /// False if any field is NaN.
    pub fn converged(&self, min_ess: f64) -> bool {
        self.rhat < 1.01 && self.ess_bulk >= min_ess && self.ess_tail >= min_ess
    }
}

#[cfg(test)]
mod tests;
