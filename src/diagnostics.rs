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
//! ESS estimates from very short chains (≲ 12 draws per chain, where Geyer's sequence cannot be
//! formed) fall back to the cap S·log10(S), as in Stan and ArviZ; they carry no information.

use serde::Serialize;

// ---------------------------------------------------------------------------------------------
// Inverse normal CDF (Wichura 1988, AS241, PPND16)
// ---------------------------------------------------------------------------------------------

/// Evaluates the polynomial with coefficients `c` (lowest degree first) at `x` by Horner's rule.
fn horner(c: &[f64; 8], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
}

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
        if !(var_x > 0.0) || !(var_b > 0.0) {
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

    #[test]
    fn smoke() {
        let c = normal_chains(1, 4, 1000);
        let d = Diagnostics::of(&refs(&c));
        eprintln!("{d:?} split {}", split_rhat(&refs(&c)));
    }
}
