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
//! * [`inv_normal_cdf`]: Φ⁻¹ by Wichura's algorithm AS241 (PPND16), ~1e-16 relative accuracy.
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

use serde::Serialize;

// ---------------------------------------------------------------------------------------------
// Inverse normal CDF (Wichura 1988, AS241, PPND16)
// ---------------------------------------------------------------------------------------------

/// Evaluates the polynomial with coefficients `c` (lowest degree first) at `x` by Horner's rule.
fn horner(c: &[f64; 8], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
}

// Coefficients as published (more digits than f64 holds; kept verbatim).
#[allow(clippy::excessive_precision)]
const AS241_A: [f64; 8] = [
    3.387_132_872_796_366_608_0,
    1.331_416_678_917_843_774_5e2,
    1.971_590_950_306_551_442_7e3,
    1.373_169_376_550_946_112_5e4,
    4.592_195_393_154_987_145_7e4,
    6.726_577_092_700_870_085_3e4,
    3.343_057_558_358_812_810_5e4,
    2.509_080_928_730_122_672_7e3,
];
// Coefficients as published (more digits than f64 holds; kept verbatim).
#[allow(clippy::excessive_precision)]
const AS241_B: [f64; 8] = [
    1.0,
    4.231_333_070_160_091_125_2e1,
    6.871_870_074_920_579_083_0e2,
    5.394_196_021_424_751_107_7e3,
    2.121_379_430_158_659_586_7e4,
    3.930_789_580_009_271_061_0e4,
    2.872_908_573_572_194_267_4e4,
    5.226_495_278_852_854_561_0e3,
];
// Coefficients as published (more digits than f64 holds; kept verbatim).
#[allow(clippy::excessive_precision)]
const AS241_C: [f64; 8] = [
    1.423_437_110_749_683_577_34,
    4.630_337_846_156_545_295_90,
    5.769_497_221_460_691_405_50,
    3.647_848_324_763_204_605_04,
    1.270_458_252_452_368_382_58,
    2.417_807_251_774_506_117_70e-1,
    2.272_384_498_926_918_458_33e-2,
    7.745_450_142_783_414_076_40e-4,
];
// Coefficients as published (more digits than f64 holds; kept verbatim).
#[allow(clippy::excessive_precision)]
const AS241_D: [f64; 8] = [
    1.0,
    2.053_191_626_637_758_821_87,
    1.676_384_830_183_803_849_40,
    6.897_673_349_851_000_045_50e-1,
    1.481_039_764_274_800_745_90e-1,
    1.519_866_656_361_645_719_66e-2,
    5.475_938_084_995_344_946_00e-4,
    1.050_750_071_644_416_843_24e-9,
];
// Coefficients as published (more digits than f64 holds; kept verbatim).
#[allow(clippy::excessive_precision)]
const AS241_E: [f64; 8] = [
    6.657_904_643_501_103_777_20,
    5.463_784_911_164_114_369_90,
    1.784_826_539_917_291_335_80,
    2.965_605_718_285_048_912_30e-1,
    2.653_218_952_657_612_309_30e-2,
    1.242_660_947_388_078_438_60e-3,
    2.711_555_568_743_487_578_15e-5,
    2.010_334_399_292_288_132_65e-7,
];
// Coefficients as published (more digits than f64 holds; kept verbatim).
#[allow(clippy::excessive_precision)]
const AS241_F: [f64; 8] = [
    1.0,
    5.998_322_065_558_879_376_90e-1,
    1.369_298_809_227_358_053_10e-1,
    1.487_536_129_085_061_485_25e-2,
    7.868_691_311_456_132_591_00e-4,
    1.846_318_317_510_054_681_80e-5,
    1.421_511_758_316_445_888_70e-7,
    2.044_263_103_389_939_785_64e-15,
];

/// Inverse of the standard normal CDF, Φ⁻¹(p), by Wichura's algorithm AS241 (PPND16).
///
/// Relative accuracy about 1e-16 over (0, 1). Returns −∞ for p = 0, +∞ for p = 1 and NaN for
/// p outside [0, 1] or NaN.
pub fn inv_normal_cdf(p: f64) -> f64 {
    if p.is_nan() || !(0.0..=1.0).contains(&p) {
        return f64::NAN;
    }
    if p == 0.0 {
        return f64::NEG_INFINITY;
    }
    if p == 1.0 {
        return f64::INFINITY;
    }
    let q = p - 0.5;
    if q.abs() <= 0.425 {
        let r = 0.180625 - q * q;
        return q * horner(&AS241_A, r) / horner(&AS241_B, r);
    }
    let tail = if q < 0.0 { p } else { 1.0 - p };
    let mut r = (-tail.ln()).sqrt();
    let value = if r <= 5.0 {
        r -= 1.6;
        horner(&AS241_C, r) / horner(&AS241_D, r)
    } else {
        r -= 5.0;
        horner(&AS241_E, r) / horner(&AS241_F, r)
    };
    if q < 0.0 {
        -value
    } else {
        value
    }
}

// ---------------------------------------------------------------------------------------------
// Chain preparation
// ---------------------------------------------------------------------------------------------

/// Draws of `m` chains of `n` draws each, stored chain after chain (`data[j * n + i]`).
#[derive(Debug, Clone)]
struct Chains {
    data: Vec<f64>,
    m: usize,
    n: usize,
}

impl Chains {
    fn chain(&self, j: usize) -> &[f64] {
        &self.data[j * self.n..(j + 1) * self.n]
    }

    fn with_data(&self, data: Vec<f64>) -> Chains {
        debug_assert_eq!(data.len(), self.data.len());
        Chains {
            data,
            m: self.m,
            n: self.n,
        }
    }

    fn map(&self, f: impl Fn(f64) -> f64) -> Chains {
        self.with_data(self.data.iter().map(|&x| f(x)).collect())
    }
}

/// Minimum draws per (unsplit) chain for any diagnostic.
const MIN_DRAWS: usize = 4;

/// `posterior`'s `should_return_NA`: any non-finite value, or all values (numerically) equal.
fn is_degenerate(x: &[f64]) -> bool {
    if x.is_empty() || x.iter().any(|v| !v.is_finite()) {
        return true;
    }
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    (hi - lo).abs() < f64::EPSILON
}

/// Splits every chain in half after truncating all chains to the shortest length.
///
/// Returns `None` for degenerate input (see the module docs): no chains, fewer than
/// [`MIN_DRAWS`] draws per chain, non-finite draws, or constant draws.
fn split_chains(chains: &[&[f64]]) -> Option<Chains> {
    let n = chains.iter().map(|c| c.len()).min()?;
    if n < MIN_DRAWS {
        return None;
    }
    let half = n / 2;
    let mut data = Vec::with_capacity(2 * half * chains.len());
    for c in chains {
        data.extend_from_slice(&c[..half]);
        // For odd n this drops the middle draw, as `posterior::split_chains` does.
        data.extend_from_slice(&c[n - half..n]);
    }
    if is_degenerate(&data) {
        return None;
    }
    Some(Chains {
        data,
        m: 2 * chains.len(),
        n: half,
    })
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample variance with the n − 1 divisor.
fn sample_var(x: &[f64]) -> f64 {
    let mu = mean(x);
    x.iter().map(|v| (v - mu) * (v - mu)).sum::<f64>() / (x.len() as f64 - 1.0)
}

/// Max that propagates NaN (R's `max` with `NA`).
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Min that propagates NaN (R's `min` with `NA`).
fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// Sorted copy of finite data.
fn sorted(x: &[f64]) -> Vec<f64> {
    let mut v = x.to_vec();
    v.sort_by(f64::total_cmp);
    v
}

/// Median (average of the two middle values for an even count). `x` must be non-empty.
fn median(x: &[f64]) -> f64 {
    let v = sorted(x);
    let k = v.len();
    if k % 2 == 1 {
        v[k / 2]
    } else {
        0.5 * (v[k / 2 - 1] + v[k / 2])
    }
}

/// Sample quantile, R's default type 7 (linear interpolation between order statistics at
/// h = (N − 1)p). `x` must be non-empty.
fn quantile_type7(x: &[f64], p: f64) -> f64 {
    let v = sorted(x);
    let h = (v.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

/// Rank normalisation over all pooled draws: average ranks r for ties (1-based), then
/// z = Φ⁻¹((r − 3/8)/(S + 1/4)) (Blom's offset, as in `posterior::z_scale`).
fn z_scale(chains: &Chains) -> Chains {
    let x = &chains.data;
    let s = x.len();
    let mut idx: Vec<usize> = (0..s).collect();
    idx.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
    let mut z = vec![0.0; s];
    let denom = s as f64 + 0.25;
    let mut start = 0;
    while start < s {
        let mut end = start + 1;
        while end < s && x[idx[end]] == x[idx[start]] {
            end += 1;
        }
        // 1-based ranks start+1 ..= end, average (start + 1 + end) / 2.
        let rank = 0.5 * (start + 1 + end) as f64;
        let zi = inv_normal_cdf((rank - 0.375) / denom);
        for &k in &idx[start..end] {
            z[k] = zi;
        }
        start = end;
    }
    chains.with_data(z)
}

/// Folds draws around their pooled median: |x − median(x)|.
fn fold(chains: &Chains) -> Chains {
    let med = median(&chains.data);
    chains.map(|x| (x - med).abs())
}

// ---------------------------------------------------------------------------------------------
// R-hat
// ---------------------------------------------------------------------------------------------

/// `posterior:::.rhat` on already split chains: sqrt(((n−1)/n · W + B/n) / W) with W the mean
/// within-chain variance and B/n the variance of the chain means.
fn rhat_core(chains: &Chains) -> f64 {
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

// ---------------------------------------------------------------------------------------------
// ESS
// ---------------------------------------------------------------------------------------------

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
fn ess_core(chains: &Chains) -> f64 {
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

fn ess_quantile_split(c: &Chains, prob: f64) -> f64 {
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

// ---------------------------------------------------------------------------------------------
// Batch means
// ---------------------------------------------------------------------------------------------

/// Batch-means ESS of one series: split it into `n_batches` consecutive batches of
/// b = ⌊len / n_batches⌋ draws (the trailing len − n_batches·b draws are ignored), then
/// ESS = N · s² / (b · s_b²) with N = n_batches · b, s² the sample variance of the N draws and s_b²
/// the sample variance of the batch means.
///
/// Consistent when b ≫ τ (the integrated autocorrelation time); for b comparable to τ it
/// overestimates ESS by a relative O(τ/b). The relative standard error of the estimate is about
/// sqrt(2 / (n_batches − 1)). Equals [`BatchMeans::ess`] with `batch_len = b` fed the first N
/// draws. NaN if `n_batches < 2`, the series is shorter than `n_batches`, or the used draws are
/// non-finite or constant.
pub fn batch_means_ess(series: &[f64], n_batches: usize) -> f64 {
    if n_batches < 2 || series.len() < n_batches {
        return f64::NAN;
    }
    let b = series.len() / n_batches;
    let used = &series[..b * n_batches];
    if b < 1 || is_degenerate(used) {
        return f64::NAN;
    }
    let batch_means: Vec<f64> = used.chunks_exact(b).map(mean).collect();
    let var_x = sample_var(used);
    let var_b = sample_var(&batch_means);
    used.len() as f64 * var_x / (b as f64 * var_b)
}

/// Batch means of independent chains (equal batch length), with the correlation between
/// adjacent batches taken into account: see [`batch_means_variance`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct BatchVariance {
    /// Number of batch means M (all chains).
    pub n: usize,
    /// Sample variance of the M batch means (n − 1 divisor).
    pub var_batch: f64,
    /// τ_b = 1 + 2 Σ_k ρ_k of the batch-mean series (1 for uncorrelated batches, ≥ 1).
    pub tau: f64,
}

impl BatchVariance {
    /// Variance of the mean of the batch means: s_b² τ_b / M.
    pub fn variance_of_mean(&self) -> f64 {
        self.var_batch * self.tau / self.n as f64
    }

    /// The classical estimate s_b² / M, which assumes uncorrelated batches.
    pub fn uncorrected_variance_of_mean(&self) -> f64 {
        self.var_batch / self.n as f64
    }
}

/// Variance of the pooled mean of batch means, `chains[c][j]` the mean of batch j of chain c
/// (all batches of one length b; chains truncated to the shortest).
///
/// When b is not much longer than the integrated autocorrelation time of the draws, adjacent
/// batch means are correlated and s_b²/M under-estimates the variance (by ~1 + τ/b). Here the
/// batch means are treated as a series: autocovariances within each chain, centred on the
/// pooled mean (so chains that disagree show up as correlation), 1/M normalised, summed with
/// Geyer's initial positive and initial monotone sequences over lag pairs; τ_b is clamped at
/// ≥ 1 (hit-and-run kernels are positive operators: true correlations are ≥ 0). For
/// uncorrelated batches τ_b ≈ 1 and the classical estimate is recovered.
///
/// Fields are NaN with fewer than 2 batch means or non-finite input; τ_b is 1 for input that
/// is constant up to round-off (standard deviation ≤ 1e-12 |mean|).
pub fn batch_means_variance(chains: &[&[f64]]) -> BatchVariance {
    let m = chains.iter().map(|c| c.len()).min().unwrap_or(0);
    let mut data = Vec::with_capacity(m * chains.len());
    for c in chains {
        data.extend_from_slice(&c[..m]);
    }
    batch_means_variance_flat(&data, m)
}

/// [`batch_means_variance`] of chains stored one after another, `m` batches each.
pub fn batch_means_variance_flat(data: &[f64], m: usize) -> BatchVariance {
    let total = data.len();
    let nan = BatchVariance {
        n: total,
        var_batch: f64::NAN,
        tau: f64::NAN,
    };
    if total < 2 || m == 0 || data.iter().any(|x| !x.is_finite()) {
        return nan;
    }
    let mu = mean(data);
    let gamma = |k: usize| -> f64 {
        let mut s = 0.0;
        for c in data.chunks_exact(m) {
            s += c[..m - k]
                .iter()
                .zip(&c[k..])
                .map(|(a, b)| (a - mu) * (b - mu))
                .sum::<f64>();
        }
        s / total as f64
    };
    let g0 = gamma(0);
    let var_batch = g0 * total as f64 / (total - 1) as f64;
    let fluctuates = g0.sqrt() > 1e-12 * mu.abs();
    if !fluctuates {
        // constant up to round-off: no correlation to estimate
        return BatchVariance {
            n: total,
            var_batch,
            tau: 1.0,
        };
    }
    let mut tau = -1.0;
    let mut prev = f64::INFINITY;
    let mut k = 0;
    while 2 * k + 1 < m {
        let pair = (gamma(2 * k) + gamma(2 * k + 1)) / g0;
        if pair.is_nan() || pair <= 0.0 {
            break;
        }
        let pair = pair.min(prev);
        prev = pair;
        tau += 2.0 * pair;
        k += 1;
    }
    BatchVariance {
        n: total,
        var_batch,
        tau: tau.max(1.0),
    }
}

/// Streaming batch means: accumulates draws into consecutive batches of fixed length without
/// storing them (O(1) memory), for per-quantity ESS and standard errors over many quantities.
///
/// Keeps Welford running moments of all draws and of the completed batch means. The draws of an
/// incomplete last batch count in [`n`](Self::n), [`mean`](Self::mean) and
/// [`variance`](Self::variance) but not in the batch-mean variance.
///
/// The batch length is fixed: the estimate is only trustworthy if `batch_len` is much larger than
/// the integrated autocorrelation time τ (relative bias O(τ / batch_len), towards too large an
/// ESS) and there are many batches (relative standard error ≈ sqrt(2 / (batches − 1))). A
/// sensible choice is a batch length of ~ sqrt(expected number of draws), and at least 20 τ.
#[derive(Debug, Clone, Serialize)]
pub struct BatchMeans {
    batch_len: usize,
    /// Shift (the first draw) subtracted from every draw before summing, against cancellation.
    shift: f64,
    n: u64,
    mean: f64,
    m2: f64,
    batch_sum: f64,
    batch_fill: usize,
    n_batches: u64,
    bm_mean: f64,
    bm_m2: f64,
}

impl BatchMeans {
    /// A new accumulator with batches of `batch_len` draws.
    ///
    /// # Panics
    /// If `batch_len` is zero.
    pub fn new(batch_len: usize) -> BatchMeans {
        assert!(batch_len > 0, "BatchMeans: batch_len must be positive");
        BatchMeans {
            batch_len,
            shift: 0.0,
            n: 0,
            mean: 0.0,
            m2: 0.0,
            batch_sum: 0.0,
            batch_fill: 0,
            n_batches: 0,
            bm_mean: 0.0,
            bm_m2: 0.0,
        }
    }

    /// Adds one draw. A non-finite draw makes all statistics NaN (or infinite) from then on.
    pub fn push(&mut self, x: f64) {
        if self.n == 0 {
            self.shift = x;
        }
        let y = x - self.shift;
        self.n += 1;
        let d = y - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (y - self.mean);

        self.batch_sum += y;
        self.batch_fill += 1;
        if self.batch_fill == self.batch_len {
            let bm = self.batch_sum / self.batch_len as f64;
            self.n_batches += 1;
            let d = bm - self.bm_mean;
            self.bm_mean += d / self.n_batches as f64;
            self.bm_m2 += d * (bm - self.bm_mean);
            self.batch_sum = 0.0;
            self.batch_fill = 0;
        }
    }

    /// The batch length.
    pub fn batch_len(&self) -> usize {
        self.batch_len
    }

    /// Number of draws pushed.
    pub fn n(&self) -> u64 {
        self.n
    }

    /// Number of completed batches.
    pub fn n_batches(&self) -> u64 {
        self.n_batches
    }

    /// Mean of all draws (NaN if none).
    pub fn mean(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            self.shift + self.mean
        }
    }

    /// Sample variance (n − 1 divisor) of all draws (NaN if fewer than 2).
    pub fn variance(&self) -> f64 {
        if self.n < 2 {
            f64::NAN
        } else {
            self.m2 / (self.n - 1) as f64
        }
    }

    /// Sample variance of the completed batch means (NaN if fewer than 2 batches).
    fn batch_mean_variance(&self) -> f64 {
        if self.n_batches < 2 {
            f64::NAN
        } else {
            self.bm_m2 / (self.n_batches - 1) as f64
        }
    }

    /// Batch-means ESS: n · s² / (b · s_b²). NaN with fewer than 2 completed batches or zero
    /// variance.
    pub fn ess(&self) -> f64 {
        let var_x = self.variance();
        let var_b = self.batch_mean_variance();
        if var_x.is_nan() || var_b.is_nan() || var_x <= 0.0 || var_b <= 0.0 {
            return f64::NAN;
        }
        self.n as f64 * var_x / (self.batch_len as f64 * var_b)
    }

    /// Batch-means standard error of [`mean`](Self::mean): sqrt(b · s_b² / n) = sqrt(s² / ESS).
    /// NaN with fewer than 2 completed batches. Zero for a constant series.
    pub fn standard_error(&self) -> f64 {
        let var_b = self.batch_mean_variance();
        if var_b.is_nan() {
            return f64::NAN;
        }
        (self.batch_len as f64 * var_b / self.n as f64).sqrt()
    }
}

// ---------------------------------------------------------------------------------------------
// Summary
// ---------------------------------------------------------------------------------------------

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
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_distr::StandardNormal;
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn rng(seed: u64) -> Xoshiro256PlusPlus {
        Xoshiro256PlusPlus::seed_from_u64(seed)
    }

    fn normal_chains(seed: u64, m: usize, n: usize) -> Vec<Vec<f64>> {
        let mut r = rng(seed);
        (0..m)
            .map(|_| (0..n).map(|_| r.sample::<f64, _>(StandardNormal)).collect())
            .collect()
    }

    fn ar1_chain(r: &mut Xoshiro256PlusPlus, n: usize, rho: f64) -> Vec<f64> {
        let s = (1.0 - rho * rho).sqrt();
        let mut x: f64 = r.sample(StandardNormal); // stationary start
        (0..n)
            .map(|_| {
                let e: f64 = r.sample(StandardNormal);
                x = rho * x + s * e;
                x
            })
            .collect()
    }

    fn refs(v: &[Vec<f64>]) -> Vec<&[f64]> {
        v.iter().map(|c| c.as_slice()).collect()
    }

    /// Replicate study behind the test tolerances (run with `--ignored --nocapture`): mean and
    /// relative standard deviation of the estimators over independent seeds.
    #[test]
    #[ignore]
    fn replicate_study() {
        fn stats(v: &[f64]) -> (f64, f64) {
            let mu = mean(v);
            (mu, sample_var(v).sqrt() / mu)
        }
        let reps = 200;
        for &(m, n) in &[(4usize, 1000usize)] {
            let mut bulk = vec![];
            let mut basic = vec![];
            let mut tail = vec![];
            let mut rh = vec![];
            for seed in 0..reps {
                let c = normal_chains(1000 + seed, m, n);
                let c = refs(&c);
                bulk.push(ess_bulk(&c));
                basic.push(ess_basic(&c));
                tail.push(ess_tail(&c));
                rh.push(rank_normalized_split_rhat(&c));
            }
            let mx = rh.iter().cloned().fold(0.0, f64::max);
            eprintln!(
                "iid {m}x{n}: bulk {:?} basic {:?} tail {:?} min/max bulk {} {} max rhat {mx}",
                stats(&bulk),
                stats(&basic),
                stats(&tail),
                bulk.iter().cloned().fold(f64::INFINITY, f64::min),
                bulk.iter().cloned().fold(0.0, f64::max)
            );
        }
        let rho = 0.9;
        for &(m, n) in &[(4usize, 10000usize)] {
            let theory = (m * n) as f64 * (1.0 - rho) / (1.0 + rho);
            let mut bulk = vec![];
            let mut basic = vec![];
            let mut bm = vec![];
            for seed in 0..reps {
                let mut r = rng(5000 + seed);
                let c: Vec<Vec<f64>> = (0..m).map(|_| ar1_chain(&mut r, n, rho)).collect();
                let cr = refs(&c);
                bulk.push(ess_bulk(&cr) / theory);
                basic.push(ess_basic(&cr) / theory);
                let k = ((n as f64).sqrt() as usize).max(2);
                bm.push(c.iter().map(|x| batch_means_ess(x, k)).sum::<f64>() / theory);
            }
            eprintln!(
                "ar1 {m}x{n}: bulk {:?} basic {:?} bm(sqrt n) {:?}",
                stats(&bulk),
                stats(&basic),
                stats(&bm)
            );
        }
        for &(n, b) in &[(400_000usize, 500usize)] {
            let theory = n as f64 * (1.0 - rho) / (1.0 + rho);
            let mut bm = vec![];
            for seed in 0..reps {
                let mut r = rng(9000 + seed);
                let x = ar1_chain(&mut r, n, rho);
                let mut acc = BatchMeans::new(b);
                x.iter().for_each(|&v| acc.push(v));
                bm.push(acc.ess() / theory);
            }
            eprintln!("ar1 single {n} batch {b}: {:?}", stats(&bm));
        }
        // Location shift of one chain by 1 sd, and one chain with 3x the sd.
        let (mut shift, mut wide_tail, mut wide_bulk, mut wide_split) =
            (vec![], vec![], vec![], vec![]);
        for seed in 0..reps {
            let mut c = normal_chains(20_000 + seed, 4, 1000);
            c[3].iter_mut().for_each(|x| *x += 1.0);
            shift.push(rank_normalized_split_rhat(&refs(&c)));
            let mut c = normal_chains(30_000 + seed, 4, 1000);
            c[3].iter_mut().for_each(|x| *x *= 3.0);
            wide_tail.push(rhat_tail(&refs(&c)));
            wide_bulk.push(rhat_bulk(&refs(&c)));
            wide_split.push(split_rhat(&refs(&c)));
        }
        let lo = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
        eprintln!("shift rhat {:?} min {}", stats(&shift), lo(&shift));
        eprintln!("wide tail {:?} min {}", stats(&wide_tail), lo(&wide_tail));
        eprintln!("wide bulk {:?} max {}", stats(&wide_bulk), hi(&wide_bulk));
        eprintln!(
            "wide split {:?} max {}",
            stats(&wide_split),
            hi(&wide_split)
        );
    }

    fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
        assert!(
            ((got - want) / want).abs() <= tol,
            "{what}: got {got}, want {want} (rel tol {tol})"
        );
    }

    // ---- inverse normal CDF ----------------------------------------------------------------

    #[test]
    fn inv_normal_cdf_known_quantiles() {
        // Φ⁻¹(0.975) as given in the brief / standard tables.
        assert!((inv_normal_cdf(0.975) - 1.959963984540054).abs() < 1e-9);
        assert!((inv_normal_cdf(0.025) + 1.959963984540054).abs() < 1e-9);
        // Lower-tail references obtained by bisecting Φ(x) = erfc(−x/√2)/2 (libm erfc) to
        // machine precision; AS241 claims ~1e-16 relative accuracy, we ask for 1e-13.
        let refs = [
            (0.001, -3.090232306167814),
            (1e-10, -6.3613409024040575),
            (1e-300, -37.0470962993612),
            (0.3, -0.5244005127080409),
            (0.08, -1.4050715603096329),
            (0.42, -0.20189347914185096),
            (0.8413447460685429, 1.0), // Φ(1)
            (0.9, 1.2815515655446004),
        ];
        for (p, z) in refs {
            assert_rel(inv_normal_cdf(p), z, 1e-13, &format!("inv_normal_cdf({p})"));
        }
        assert_eq!(inv_normal_cdf(0.5), 0.0);
        assert_eq!(inv_normal_cdf(0.0), f64::NEG_INFINITY);
        assert_eq!(inv_normal_cdf(1.0), f64::INFINITY);
        assert!(inv_normal_cdf(-0.1).is_nan());
        assert!(inv_normal_cdf(1.1).is_nan());
        assert!(inv_normal_cdf(f64::NAN).is_nan());
        // Antisymmetry where 1 − p is exact, and continuity across the three regions of AS241
        // (|p − 1/2| = 0.425 and sqrt(−ln p) = 5).
        for k in 1..1024 {
            let p = k as f64 / 1024.0;
            assert!((inv_normal_cdf(p) + inv_normal_cdf(1.0 - p)).abs() < 1e-14);
        }
        for edge in [0.075, (-25.0f64).exp()] {
            let (a, b) = (inv_normal_cdf(edge * (1.0 - 1e-12)), inv_normal_cdf(edge));
            assert!(a < b && b - a < 1e-9, "discontinuity at {edge}: {a} {b}");
        }
    }

    // ---- small inputs computed by hand -----------------------------------------------------

    #[test]
    fn split_rhat_by_hand() {
        // Chains A = [1, 2, 3, 4], B = [2, 4, 6, 8], split into [1, 2], [3, 4], [2, 4], [6, 8]
        // (m = 4 chains of n = 2 draws).
        //   chain means 1.5, 3.5, 3, 7; grand mean 3.75
        //   chain variances (n − 1 = 1): 0.5, 0.5, 2, 2  →  W = 1.25
        //   var of the means = (2.25² + 0.25² + 0.75² + 3.25²)/3 = 16.25/3  (= B/n)
        //   R̂ = sqrt((n − 1)/n + (B/n)/W) = sqrt(1/2 + (16.25/3)/1.25) = sqrt(29/6)
        let want = (29.0f64 / 6.0).sqrt(); // 2.198484326378820
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [2.0, 4.0, 6.0, 8.0];
        assert_rel(split_rhat(&[&a, &b]), want, 1e-14, "even length");
        // Odd length: the middle draw is dropped (posterior's split_chains), so the huge value
        // in the middle changes nothing.
        let a5 = [1.0, 2.0, 1e6, 3.0, 4.0];
        let b5 = [2.0, 4.0, -1e6, 6.0, 8.0];
        assert_rel(split_rhat(&[&a5, &b5]), want, 1e-14, "odd length");
        // Unequal lengths: truncated to the shortest (first 4 draws of the longer chain).
        let b6 = [2.0, 4.0, 6.0, 8.0, 100.0, -100.0];
        assert_rel(split_rhat(&[&a, &b6]), want, 1e-14, "unequal lengths");
    }

    #[test]
    fn ess_basic_by_hand() {
        // Two chains of 12 integers, split into m = 4 chains of n = 6:
        //   [3 1 4 1 5 9] [2 6 5 3 5 8] [9 7 9 3 2 3] [8 4 6 2 6 4]
        // Autocovariances (1/n normalisation, averaged over chains):
        //   acov(0) = 847/144, acov(1) = 331/864, acov(2) = −11/108, acov(3) = −335/288
        // W = acov(0)·n/(n−1) = 847/120; chain means 23/6, 29/6, 11/2, 5 have variance 211/432, so
        //   var⁺ = W·(n−1)/n + 211/432 = 847/144 + 211/432 = 172/27.
        // ρ̂_t = 1 − (W − acov(t))/var⁺: ρ̂_1 = −1317/27520 ≈ −0.0479
        // Geyer: ρ̂_0 + ρ̂_1 > 0, so one more pair (t < n − 5): ρ̂_2 + ρ̂_3 = −853/6880 − 7997/27520
        //   < 0 → stop with max_t = 2, pair not kept, ρ̂_2 < 0 so not kept either.
        // τ̂ = −1 + 2(ρ̂_0 + ρ̂_1) + 0 = 1 − 1317/13760 = 12443/13760;  ESS = 24/τ̂ = 330240/12443.
        let c1 = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0, 5.0, 3.0, 5.0, 8.0];
        let c2 = [9.0, 7.0, 9.0, 3.0, 2.0, 3.0, 8.0, 4.0, 6.0, 2.0, 6.0, 4.0];
        assert_rel(
            ess_basic(&[&c1, &c2]),
            330240.0 / 12443.0,
            1e-13,
            "ess_basic",
        );
        // The 95% quantile is the maximum 9, so that indicator is constant: tail ESS is NaN.
        assert!(ess_tail(&[&c1, &c2]).is_nan());
        assert!(ess_quantile(&[&c1, &c2], 0.05).is_finite());
    }

    #[test]
    fn ess_cap_for_antithetic_chain() {
        // Perfectly alternating chains ±1, two chains of 24 → four halves of 12 starting at +1.
        // acov(0) = 1, acov(1) = −11/12; W = 12/11, var⁺ = 1 (equal chain means), so
        // ρ̂_1 = 1 − (12/11 + 11/12) < −1: the first pair sum is negative, max_t = 0,
        // τ̂ = −1 + ρ̂_0 = 0 and the cap τ̂ ≥ 1/log10(S) applies: ESS = S·log10(S), S = 48.
        let c: Vec<f64> = (0..24)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        assert_rel(
            ess_basic(&[&c, &c]),
            48.0 * 48f64.log10(),
            1e-14,
            "capped ESS",
        );
    }

    /// Deterministic AR(1) driven by a 64-bit LCG, reproducible bit for bit in any language.
    fn lcg_ar(seed: u64, n: usize, rho: f64) -> Vec<f64> {
        let mut s = seed;
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (s >> 11) as f64 * 2f64.powi(-53);
                x = rho * x + (u - 0.5);
                x
            })
            .collect()
    }

    #[test]
    fn matches_independent_reference_implementation() {
        // Reference values from a separate straight transcription of posterior's R code
        // (rhat_basic, rhat, ess_basic, ess_bulk, ess_tail; Stan's τ̂ sum) in Python, on the
        // same bit-identical inputs. Differences can only come from summation order.
        fn check(c: &[Vec<f64>], want: [f64; 6]) {
            let c = refs(c);
            let got = [
                split_rhat(&c),
                rhat_bulk(&c),
                rhat_tail(&c),
                ess_basic(&c),
                ess_bulk(&c),
                ess_tail(&c),
            ];
            let names = [
                "split_rhat",
                "bulk",
                "tail",
                "ess_basic",
                "ess_bulk",
                "ess_tail",
            ];
            for k in 0..6 {
                assert_rel(got[k], want[k], 1e-10, names[k]);
            }
            let d = Diagnostics::of(&c);
            assert_eq!(d.rhat, rank_normalized_split_rhat(&c));
            assert_eq!(d.rhat, want[1].max(want[2]));
            assert_eq!(d.ess_bulk, got[4]);
            assert_eq!(d.ess_tail, got[5]);
        }
        // Three chains of odd length 61 (middle draw dropped), ρ = 0.6.
        let c: Vec<Vec<f64>> = [1, 2, 3].iter().map(|&s| lcg_ar(s, 61, 0.6)).collect();
        check(
            &c,
            [
                1.0398277850527318,
                1.0373818778687587,
                1.0452754846554553,
                37.576821774121996,
                37.39812063570498,
                60.89836294723264,
            ],
        );
        // Two chains of 300, ρ = 0.9.
        let c: Vec<Vec<f64>> = [7, 8].iter().map(|&s| lcg_ar(s, 300, 0.9)).collect();
        check(
            &c,
            [
                1.058035522328612,
                1.0590917156843818,
                1.0007277202195224,
                33.147586058513056,
                31.318145644821243,
                137.9825866787792,
            ],
        );
        // Four chains of 101 integer values in −6..=4: many ties (average ranks).
        let c: Vec<Vec<f64>> = [11, 12, 13, 14]
            .iter()
            .map(|&s| {
                lcg_ar(s, 101, 0.8)
                    .iter()
                    .map(|v| (v * 4.0).trunc())
                    .collect()
            })
            .collect();
        check(
            &c,
            [
                1.0279037100040522,
                1.0225572126808946,
                1.0486166298373405,
                53.02659554605646,
                56.06200168683518,
                73.04132707649336,
            ],
        );
    }

    // ---- statistical behaviour -------------------------------------------------------------
    // Tolerances come from `replicate_study` (200 seeds each): they are ~4 standard deviations
    // of the estimator at the given length, so a fixed seed is not tuned to pass.

    #[test]
    fn iid_normal_chains() {
        // S = 4000 iid draws: ESS ≈ S. Over 200 seeds, bulk ESS had mean 3930 and relative sd
        // 4.8% (≈ 190); [3200, 4800] is ±4 sd around S (the tail ESS, mean 3830, sd 4.5%, sits
        // ≥ 3.5 sd inside). R̂: B/W ~ F(7, ∞) for 8 split chains of 500, so R̂² − 1 ≈ (B/W − 1)/500
        // and even the 99.9% point of χ²₇/7 (3.5) gives R̂ < 1.003 (max over 200 seeds: 1.0025).
        let c = normal_chains(42, 4, 1000);
        let c = refs(&c);
        let d = Diagnostics::of(&c);
        for (what, v) in [
            ("bulk", d.ess_bulk),
            ("basic", ess_basic(&c)),
            ("tail", d.ess_tail),
        ] {
            assert!((3200.0..=4800.0).contains(&v), "{what} ESS {v}");
        }
        assert!(d.rhat < 1.01, "rank-normalised R̂ {}", d.rhat);
        assert!(split_rhat(&c) < 1.01);
        assert!(d.converged(400.0));
    }

    #[test]
    fn ar1_chains_ess_and_batch_means() {
        // x_t = ρ x_{t−1} + sqrt(1 − ρ²) ε_t, ρ = 0.9: τ = (1 + ρ)/(1 − ρ) = 19.
        let rho = 0.9;
        let tau = (1.0 + rho) / (1.0 - rho);
        // Geyer ESS on 4 chains × 10⁴: over 200 seeds the ratio to S/τ had mean 0.99 and
        // relative sd 6.3% (4 × 2000: 12%, 4 × 5000: 8.4%), so ±25% is ≈ 4 sd at this length.
        let (m, n) = (4, 10_000);
        let mut r = rng(7);
        let c: Vec<Vec<f64>> = (0..m).map(|_| ar1_chain(&mut r, n, rho)).collect();
        let c = refs(&c);
        let theory = (m * n) as f64 / tau;
        assert_rel(ess_bulk(&c), theory, 0.25, "bulk ESS");
        assert_rel(ess_basic(&c), theory, 0.25, "basic ESS");
        assert!(rank_normalized_split_rhat(&c) < 1.01);

        // Batch means needs batches ≫ τ: with b = 500 the bias of τ̂ is −2ρ/(b(1 − ρ)²)/τ ≈ −1.9%
        // and the relative sd is sqrt(2/(K − 1)) = 5% for K = 800 batches; over 200 seeds the
        // ratio had mean 1.025, sd 5.2%, so ±25% is again ≳ 4 sd. (With the 4 × 10⁴ chains above
        // and b = sqrt(n) = 100 it is biased by +12%, as the formula predicts.)
        let x = ar1_chain(&mut r, 400_000, rho);
        let mut acc = BatchMeans::new(500);
        x.iter().for_each(|&v| acc.push(v));
        assert_eq!(acc.n(), 400_000);
        assert_eq!(acc.n_batches(), 800);
        let theory = x.len() as f64 / tau;
        assert_rel(acc.ess(), theory, 0.25, "streaming batch-means ESS");
        assert_rel(batch_means_ess(&x, 800), acc.ess(), 1e-9, "batch_means_ess");
        // SE of the mean: sqrt(σ² τ / N); relative error of an SE is half that of the ESS.
        let se = (tau / x.len() as f64).sqrt();
        assert_rel(acc.standard_error(), se, 0.125, "batch-means SE");
        assert_rel(acc.mean(), mean(&x), 1e-9, "running mean");
        assert_rel(acc.variance(), sample_var(&x), 1e-9, "running variance");
    }

    #[test]
    fn shifted_chain_is_flagged() {
        // One of 4 chains shifted by 1 sd. Split chain means ≈ (0 ×6, 1 ×2): their variance is
        // 1.5/7 ≈ 0.21 against W ≈ 1, so R̂ ≈ sqrt(1 + 0.21) ≈ 1.10 (200 seeds: 1.102 ± 0.008).
        let mut c = normal_chains(3, 4, 1000);
        c[3].iter_mut().for_each(|x| *x += 1.0);
        let c = refs(&c);
        let d = Diagnostics::of(&c);
        assert!(d.rhat > 1.05, "R̂ {}", d.rhat);
        assert!(split_rhat(&c) > 1.05);
        assert!(rhat_bulk(&c) > 1.05);
        assert!(!d.converged(400.0));
    }

    #[test]
    fn inflated_variance_is_flagged_by_tail_rhat() {
        // One of 4 chains with 3× the sd and the same mean. The chain means agree, so the classic
        // and bulk R̂ stay at 1 (200 seeds: 1.0000 ± 0.0007, max 1.0034); the folded draws
        // |x − median| of the wide chain are larger, so the tail R̂ sees it (1.146 ± 0.011).
        let mut c = normal_chains(4, 4, 1000);
        c[3].iter_mut().for_each(|x| *x *= 3.0);
        let c = refs(&c);
        assert!(rhat_tail(&c) > 1.05, "tail R̂ {}", rhat_tail(&c));
        assert!(rank_normalized_split_rhat(&c) > 1.05);
        assert!(rhat_bulk(&c) < 1.01, "bulk R̂ {}", rhat_bulk(&c));
        assert!(split_rhat(&c) < 1.01, "split R̂ {}", split_rhat(&c));
    }

    // ---- degenerate input ------------------------------------------------------------------

    fn all_nan(c: &[&[f64]]) -> bool {
        let d = Diagnostics::of(c);
        [
            split_rhat(c),
            rhat_bulk(c),
            rhat_tail(c),
            rank_normalized_split_rhat(c),
            ess_basic(c),
            ess_bulk(c),
            ess_tail(c),
            ess_quantile(c, 0.5),
            d.rhat,
            d.ess_bulk,
            d.ess_tail,
        ]
        .iter()
        .all(|v| v.is_nan())
    }

    #[test]
    fn degenerate_input_gives_nan() {
        let empty: [&[f64]; 0] = [];
        assert!(all_nan(&empty));
        assert!(all_nan(&[&[]]));
        assert!(all_nan(&[&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]])); // < 4 draws
        assert!(all_nan(&[&[1.0, 2.0, 3.0, 4.0], &[4.0, 5.0]])); // shortest < 4
        assert!(all_nan(&[&[2.5; 100], &[2.5; 100]])); // constant
        let mut nan = vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        nan[2] = f64::NAN;
        assert!(all_nan(&[&nan]));
        nan[2] = f64::INFINITY;
        assert!(all_nan(&[&nan]));

        // 4 or 5 draws: R̂ is defined (halves of 2), ESS is not (halves < 3 draws).
        let a = [1.0, 3.0, 2.0, 5.0];
        assert!(split_rhat(&[&a]).is_finite());
        assert!(ess_basic(&[&a]).is_nan());
        // A constant chain next to a varying one: defined (W > 0).
        let k = [1.0; 8];
        let v = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
        assert!(split_rhat(&[&k, &v]).is_finite());
        assert!(ess_basic(&[&k, &v]).is_finite());
        assert!(ess_quantile(&[&v], 1.5).is_nan());

        // Serialises with NaN as null.
        let json = serde_json::to_string(&Diagnostics::of(&empty)).unwrap();
        assert_eq!(json, r#"{"rhat":null,"ess_bulk":null,"ess_tail":null}"#);
    }

    #[test]
    fn single_chain_is_compared_with_itself() {
        let c = normal_chains(5, 1, 2000);
        let c = refs(&c);
        let d = Diagnostics::of(&c);
        assert!(d.rhat < 1.01, "{d:?}");
        // Same ±4 sd band as for 4 × 1000 (the ESS's relative sd depends on S, not on m).
        assert!((1600.0..=2400.0).contains(&d.ess_bulk), "{d:?}");
        // A trend within the single chain: the halves disagree.
        let trend: Vec<f64> = c[0]
            .iter()
            .enumerate()
            .map(|(i, x)| x + i as f64 / 500.0)
            .collect();
        assert!(rank_normalized_split_rhat(&[&trend]) > 1.05);
    }

    #[test]
    fn batch_means_degenerate() {
        let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
        assert!(batch_means_ess(&x, 1).is_nan());
        assert!(batch_means_ess(&x, 11).is_nan());
        assert!(batch_means_ess(&[3.0; 50], 5).is_nan());
        assert!(batch_means_ess(&[], 5).is_nan());
        let mut acc = BatchMeans::new(4);
        assert!(acc.mean().is_nan() && acc.variance().is_nan() && acc.ess().is_nan());
        for v in [1.0, 2.0, 3.0, 4.0, 5.0] {
            acc.push(v);
        }
        assert_eq!(acc.n_batches(), 1);
        assert!(acc.ess().is_nan() && acc.standard_error().is_nan());
        assert_eq!(acc.mean(), 3.0);
        assert_eq!(acc.variance(), 2.5);
        let mut k = BatchMeans::new(2);
        (0..10).for_each(|_| k.push(1e9));
        assert!(k.ess().is_nan());
        assert_eq!(k.standard_error(), 0.0);
        assert_eq!(k.mean(), 1e9);
    }

    #[test]
    fn batch_means_is_shift_invariant() {
        // Large offset, small spread: the shifted accumulation keeps full precision.
        let mut r = rng(11);
        let x = ar1_chain(&mut r, 20_000, 0.5);
        let mut a = BatchMeans::new(100);
        let mut b = BatchMeans::new(100);
        for &v in &x {
            a.push(v);
            b.push(1e8 + v);
        }
        assert_rel(b.ess(), a.ess(), 1e-6, "ess");
        assert_rel(b.variance(), a.variance(), 1e-6, "variance");
        assert_rel(b.mean() - 1e8, a.mean(), 1e-6, "mean");
    }

    /// Batch means of AR(1) chains (φ = 0.9, τ = 19) in batches of b = 19: adjacent batch
    /// means are correlated, and the exact factor is
    /// τ_b = σ²τ / (b Var(batch mean)) = 19 / (19 − 2φ(1 − φ^b)/(1 − φ)²/b) ≈ 1.76.
    #[test]
    fn batch_means_variance_corrects_for_correlated_batches() {
        let (phi, b, m, chains) = (0.9f64, 19usize, 40usize, 200usize);
        let tau = (1.0 + phi) / (1.0 - phi);
        let exact =
            tau / (tau - 2.0 * phi * (1.0 - phi.powi(b as i32)) / (1.0 - phi).powi(2) / b as f64);
        let mut r = rng(17);
        let mut means = Vec::new();
        for _ in 0..chains {
            let x = ar1_chain(&mut r, b * m, phi);
            means.extend(x.chunks_exact(b).map(mean));
        }
        let v = batch_means_variance_flat(&means, m);
        assert_eq!(v.n, chains * m);
        assert!(
            (v.tau - exact).abs() < 0.15 * exact,
            "tau_b {} vs exact {exact}",
            v.tau
        );
        // long batches (b = 50 tau) are nearly uncorrelated: tau_b ~ 1 + 2 rho_1 ~ 1.02
        let mut means = Vec::new();
        for _ in 0..chains {
            let x = ar1_chain(&mut r, 950 * m, phi);
            means.extend(x.chunks_exact(950).map(mean));
        }
        let v = batch_means_variance_flat(&means, m);
        assert!(v.tau < 1.15, "long batches: tau_b {}", v.tau);
        assert_rel(
            v.variance_of_mean() / v.tau,
            v.uncorrected_variance_of_mean(),
            1e-12,
            "uncorrected",
        );
        // degenerate input
        assert!(batch_means_variance(&[&[1.0]]).tau.is_nan());
        assert_eq!(
            batch_means_variance(&[&[2.0, 2.0, 2.0], &[2.0, 2.0]]).tau,
            1.0
        );
        assert!(batch_means_variance(&[&[1.0, f64::NAN, 2.0]])
            .var_batch
            .is_nan());
    }
}
