//! Batch means: the batch-means ESS of one series, the variance of a pooled mean of batch
//! means corrected for correlated batches, and the streaming [`BatchMeans`] accumulator.

use super::chains::{is_degenerate, mean, sample_var};
use serde::Serialize;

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
