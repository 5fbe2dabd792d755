//! Effective sample sizes from the multi-chain autocorrelation estimate with Geyer's initial
//! monotone sequence truncation: basic, bulk, tail and quantile ESS.

use super::chains::{
    is_degenerate, mean, nan_min, quantile_type7, sample_var, split_chains, z_scale, Chains,
};

/// Lazily evaluated autocovariances, averaged over chains, with the biased (1/n) normalisation
/// recommended by Geyer (1992) and used by Stan: acov(k) = mean_j (1/n) Σ_t y_jt y_j(t+k) with
/// y the chain-centred draws. Each lag costs O(m·n); lags are computed only when asked for.
struct LazyAcov {
    centered: Chains,
}

impl LazyAcov {
    fn new(chains: &Chains) -> LazyAcov {
        let mut data = Vec::with_capacity(chains.data.len());
        for j in 0..chains.m {
            let c = chains.chain(j);
            let mu = mean(c);
            data.extend(c.iter().map(|v| v - mu));
        }
        LazyAcov {
            centered: chains.with_data(data),
        }
    }

    fn at(&self, lag: usize) -> f64 {
        let n = self.centered.n;
        let mut total = 0.0;
        for j in 0..self.centered.m {
            let y = self.centered.chain(j);
            let s: f64 = y[..n - lag].iter().zip(&y[lag..]).map(|(a, b)| a * b).sum();
            total += s / n as f64;
        }
        total / self.centered.m as f64
    }
}

/// Stan's `compute_effective_sample_size` / `posterior:::.ess` on already split chains.
///
/// ρ̂_t = 1 − (W − acov(t)) / var⁺ (W the mean within-chain variance, var⁺ as in R̂);
/// Geyer's initial positive sequence (stop when a pair sum ρ̂_{2k} + ρ̂_{2k+1} turns
/// non-positive), then his initial monotone sequence (pair sums made non-increasing);
/// τ̂ = −1 + 2 Σ_{t<T} ρ̂_t + ρ̂_T (the last even term only if positive), τ̂ ≥ 1/log10(S);
/// ESS = S / τ̂. Lags are computed lazily, so the cost is O(S · T) for truncation lag T.
pub(super) fn ess_core(chains: &Chains) -> f64 {
    let (m, n) = (chains.m, chains.n);
    if n < 3 || is_degenerate(&chains.data) {
        return f64::NAN;
    }
    let acov = LazyAcov::new(chains);
    let nf = n as f64;
    let acov0 = acov.at(0);
    let mean_var = acov0 * nf / (nf - 1.0);
    let mut var_plus = mean_var * (nf - 1.0) / nf;
    if m > 1 {
        let means: Vec<f64> = (0..m).map(|j| mean(chains.chain(j))).collect();
        var_plus += sample_var(&means);
    }
    let rho_at = |lag: usize| 1.0 - (mean_var - acov.at(lag)) / var_plus;

    // Geyer's initial positive sequence. rho[t] is filled only for t ≤ max_t + 1.
    let mut rho: Vec<f64> = vec![0.0; 2];
    let mut rho_even = 1.0;
    let mut rho_odd = rho_at(1);
    rho[0] = rho_even;
    rho[1] = rho_odd;
    let mut t = 0usize;
    while t + 5 < n && !(rho_even + rho_odd).is_nan() && rho_even + rho_odd > 0.0 {
        t += 2;
        rho_even = rho_at(t);
        rho_odd = rho_at(t + 1);
        if rho_even + rho_odd >= 0.0 {
            rho.push(rho_even);
            rho.push(rho_odd);
        } else {
            rho.push(0.0);
            rho.push(0.0);
        }
    }
    let max_t = t;
    // Improved estimate: keep the last even autocorrelation if it is positive.
    if rho_even > 0.0 {
        rho[max_t] = rho_even;
    }

    // Geyer's initial monotone sequence.
    let mut t = 0usize;
    while t + 4 <= max_t {
        t += 2;
        if rho[t] + rho[t + 1] > rho[t - 2] + rho[t - 1] {
            rho[t] = 0.5 * (rho[t - 2] + rho[t - 1]);
            rho[t + 1] = rho[t];
        }
    }

    let s = (m * n) as f64;
    let tau = -1.0 + 2.0 * rho[..max_t].iter().sum::<f64>() + rho[max_t];
    // The antithetic improvement can make tau tiny; Stan caps ESS at S·log10(S).
    let tau = tau.max(1.0 / s.log10());
    s / tau
}

/// ESS of the raw (not rank-normalised) split chains: Stan's ESS for the mean of a quantity with
/// finite variance. NaN for degenerate input (module docs).
pub fn ess_basic(chains: &[&[f64]]) -> f64 {
    match split_chains(chains) {
        Some(c) => ess_core(&c),
        None => f64::NAN,
    }
}

/// Bulk ESS: ESS of the rank-normalised split chains (Vehtari et al. 2021). Robust to heavy
/// tails; measures the efficiency of location summaries (mean, median). NaN for degenerate input.
pub fn ess_bulk(chains: &[&[f64]]) -> f64 {
    match split_chains(chains) {
        Some(c) => ess_core(&z_scale(&c)),
        None => f64::NAN,
    }
}

/// ESS of the quantile estimate at probability `prob`: ESS of the indicator I(x ≤ q̂_prob) on
/// split chains, q̂ the type-7 sample quantile of the pooled split draws. NaN for degenerate
/// input or a constant indicator.
pub fn ess_quantile(chains: &[&[f64]], prob: f64) -> f64 {
    if !(0.0..=1.0).contains(&prob) {
        return f64::NAN;
    }
    match split_chains(chains) {
        Some(c) => ess_quantile_split(&c, prob),
        None => f64::NAN,
    }
}

pub(super) fn ess_quantile_split(c: &Chains, prob: f64) -> f64 {
    let q = quantile_type7(&c.data, prob);
    ess_core(&c.map(|x| if x <= q { 1.0 } else { 0.0 }))
}

/// Tail ESS: min of the ESS of the 5% and 95% quantiles ([`ess_quantile`]) (Vehtari et al.
/// 2021). Measures the efficiency of interval summaries. NaN if either is NaN.
pub fn ess_tail(chains: &[&[f64]]) -> f64 {
    match split_chains(chains) {
        Some(c) => nan_min(ess_quantile_split(&c, 0.05), ess_quantile_split(&c, 0.95)),
        None => f64::NAN,
    }
}
