//! Chain preparation shared by the R̂ and ESS diagnostics: truncation to a common length,
//! splitting in half, the degenerate-input test, rank normalisation and folding.

use super::normal::inv_normal_cdf;

/// Draws of `m` chains of `n` draws each, stored chain after chain (`data[j * n + i]`).
#[derive(Debug, Clone)]
pub(super) struct Chains {
    /// All draws, chain after chain.
    pub(super) data: Vec<f64>,
    /// Number of chains.
    pub(super) m: usize,
    /// Draws per chain.
    pub(super) n: usize,
}

impl Chains {
    pub(super) fn chain(&self, j: usize) -> &[f64] {
        &self.data[j * self.n..(j + 1) * self.n]
    }

    pub(super) fn with_data(&self, data: Vec<f64>) -> Chains {
        debug_assert_eq!(data.len(), self.data.len());
        Chains {
            data,
            m: self.m,
            n: self.n,
        }
    }

    pub(super) fn map(&self, f: impl Fn(f64) -> f64) -> Chains {
        self.with_data(self.data.iter().map(|&x| f(x)).collect())
    }
}

/// Minimum draws per (unsplit) chain for any diagnostic.
pub(super) const MIN_DRAWS: usize = 4;

/// `posterior`'s `should_return_NA`: any non-finite value, or all values (numerically) equal.
pub(super) fn is_degenerate(x: &[f64]) -> bool {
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
pub(super) fn split_chains(chains: &[&[f64]]) -> Option<Chains> {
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

pub(super) fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// Sample variance with the n − 1 divisor.
pub(super) fn sample_var(x: &[f64]) -> f64 {
    let mu = mean(x);
    x.iter().map(|v| (v - mu) * (v - mu)).sum::<f64>() / (x.len() as f64 - 1.0)
}

/// Max that propagates NaN (R's `max` with `NA`).
pub(super) fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// Min that propagates NaN (R's `min` with `NA`).
pub(super) fn nan_min(a: f64, b: f64) -> f64 {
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
pub(super) fn median(x: &[f64]) -> f64 {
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
pub(super) fn quantile_type7(x: &[f64], p: f64) -> f64 {
    let v = sorted(x);
    let h = (v.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(v.len() - 1);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

/// Rank normalisation over all pooled draws: average ranks r for ties (1-based), then
/// z = Φ⁻¹((r − 3/8)/(S + 1/4)) (Blom's offset, as in `posterior::z_scale`).
pub(super) fn z_scale(chains: &Chains) -> Chains {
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
pub(super) fn fold(chains: &Chains) -> Chains {
    let med = median(&chains.data);
    chains.map(|x| (x - med).abs())
}
