//! R̂: the classic split-R̂ and the rank-normalised bulk and tail R̂ of Vehtari et al. (2021).

use super::chains::{
    fold, is_degenerate, mean, nan_max, sample_var, split_chains, z_scale, Chains,
};

/// within-chain variance and B/n the variance of the chain means.
pub(super) fn rhat_core(chains: &Chains) -> f64 {
    if chains.n < 2 || is_degenerate(&chains.data) {
        return f64::NAN;
    }
    let n = chains.n as f64;
    let means: Vec<f64> = (0..chains.m).map(|j| mean(chains.chain(j))).collect();
    let w = (0..chains.m)
        .map(|j| sample_var(chains.chain(j)))
        .sum::<f64>()
        / chains.m as f64;
    let var_between_over_n = sample_var(&means); // B / n
    ((n - 1.0) / n + var_between_over_n / w).sqrt()
}

/// Classic split-R̂ (Gelman et al., BDA3, eq. 11.4, on chains split in half).
///
/// With m split chains of n draws, W the mean within-chain sample variance and B the between-
/// chain variance (n times the sample variance of the chain means), R̂ = sqrt(var⁺ / W) with
/// var⁺ = (n − 1)/n · W + B/n. Values near 1 indicate the chains agree; > 1.01 is the usual
/// warning threshold. NaN for degenerate input (module docs).
pub fn split_rhat(chains: &[&[f64]]) -> f64 {
    match split_chains(chains) {
        Some(c) => rhat_core(&c),
        None => f64::NAN,
    }
}

/// Bulk R̂: split-R̂ of the rank-normalised split chains (ranks over all pooled draws).
/// Sensitive to differing locations. NaN for degenerate input.
pub fn rhat_bulk(chains: &[&[f64]]) -> f64 {
    match split_chains(chains) {
        Some(c) => rhat_core(&z_scale(&c)),
        None => f64::NAN,
    }
}

/// Tail (folded) R̂: split-R̂ of the rank-normalised |x − median(x)| (median over all pooled split
/// draws). Sensitive to differing scales. NaN for degenerate input, including a constant folded
/// quantity (e.g. draws taking only two values symmetric about the median).
pub fn rhat_tail(chains: &[&[f64]]) -> f64 {
    match split_chains(chains) {
        Some(c) => rhat_core(&z_scale(&fold(&c))),
        None => f64::NAN,
    }
}

/// Rank-normalised split-R̂ of Vehtari et al. (2021): max([`rhat_bulk`], [`rhat_tail`]).
/// Recommended threshold: 1.01. NaN if either part is NaN (degenerate input).
pub fn rank_normalized_split_rhat(chains: &[&[f64]]) -> f64 {
    match split_chains(chains) {
        Some(c) => nan_max(rhat_core(&z_scale(&c)), rhat_core(&z_scale(&fold(&c)))),
        None => f64::NAN,
    }
}
