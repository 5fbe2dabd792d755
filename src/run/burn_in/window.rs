//! The window tests of the automatic burn-in (module docs of [`super`]): per-chain sums over a
//! window, and the between-half F test and the window-to-window trend test on them.
use super::{
    BurnInCheck, BURN_IN_FAMILY_ALPHA, FIXED_QUANTITY_RELATIVE_SD, MIN_AUTO_BURN_IN_SWEEPS,
    WINDOW_BATCHES,
};
use crate::analysis::diagnostics::{f_quantile, inv_normal_cdf};
use serde::{Deserialize, Serialize};

/// The sums one chain accumulates over the current window, per monitored quantity q
/// (2 per class: mean, second moment), shifted by the chain's first value in the window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChainWindow {
    /// First value of each quantity in the window (the shift).
    #[serde(with = "crate::io::bits::vec")]
    pub shift: Vec<f64>,
    /// Σ (x − shift) per quantity and batch, `q * WINDOW_BATCHES + b`.
    #[serde(with = "crate::io::bits::vec")]
    pub batch_sum: Vec<f64>,
    /// Σ (x − shift)² per quantity and window half, `2 q + h`.
    #[serde(with = "crate::io::bits::vec")]
    pub half_sum2: Vec<f64>,
}

impl ChainWindow {
    pub(super) fn new(n_quantities: usize) -> ChainWindow {
        ChainWindow {
            shift: Vec::new(),
            batch_sum: vec![0.0; n_quantities * WINDOW_BATCHES],
            half_sum2: vec![0.0; 2 * n_quantities],
        }
    }

    /// Add sweep `s` (0-based in a window of `len` sweeps) with quantity values `x`.
    pub fn push(&mut self, s: u64, len: u64, x: &[f64]) {
        if self.shift.is_empty() {
            self.shift = x.to_vec();
        }
        let b = batch_of(s, len);
        let h = b / (WINDOW_BATCHES / 2);
        for (q, &v) in x.iter().enumerate() {
            let d = v - self.shift[q];
            self.batch_sum[q * WINDOW_BATCHES + b] += d;
            self.half_sum2[2 * q + h] += d * d;
        }
    }
}

/// Batch of sweep `s` in a window of `len` sweeps (sizes differ by at most one).
fn batch_of(s: u64, len: u64) -> usize {
    ((s as u128 * WINDOW_BATCHES as u128) / len as u128) as usize
}

/// Sweeps in batch `b` of a window of `len` sweeps.
fn batch_size(b: usize, len: u64) -> u64 {
    let start = |b: usize| (b as u128 * len as u128).div_ceil(WINDOW_BATCHES as u128) as u64;
    start(b + 1) - start(b)
}

/// Pooled window mean and the variance of that mean, per quantity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowMoments {
    /// Pooled mean per quantity.
    #[serde(with = "crate::io::bits::vec")]
    pub mean: Vec<f64>,
    /// Batch-means variance of the pooled mean per quantity.
    #[serde(with = "crate::io::bits::vec")]
    pub var_of_mean: Vec<f64>,
}

/// Degrees of freedom (numerator, denominator) of the between-half-window F ratio for
/// `chains` chains: 2C half-window means, each with a batch-means variance from
/// `WINDOW_BATCHES / 2` batches.
pub fn between_half_dof(chains: usize) -> (f64, f64) {
    let k = 2 * chains;
    ((k - 1) as f64, (k * (WINDOW_BATCHES / 2 - 1)) as f64)
}

/// The tests of the module docs on one window of `len` sweeps ending at sweep `end_sweep`:
/// the chains' sums `current`, the previous window's moments; its check and moments.
pub(super) fn test_window(
    current: &[ChainWindow],
    previous: Option<&WindowMoments>,
    len: u64,
    end_sweep: u64,
    names: &[String],
) -> (BurnInCheck, WindowMoments) {
    let nq = names.len();
    let c = current.len();
    let mut mean = vec![0.0; nq];
    let mut var_of_mean = vec![0.0; nq];
    let mut max_rhat = f64::NAN;
    let mut worst_rhat = String::new();
    let mut max_z = f64::NAN;
    let mut worst_z = String::new();
    let mut max_f = f64::NAN;
    let mut worst_f = String::new();
    let mut tested = 0;
    let mut z_of = vec![f64::NAN; nq];
    let mut rhat_of = vec![f64::NAN; nq];
    let mut f_of = vec![f64::NAN; nq];
    let half_len = |h: usize| -> u64 {
        (h * WINDOW_BATCHES / 2..(h + 1) * WINDOW_BATCHES / 2)
            .map(|b| batch_size(b, len))
            .sum()
    };
    for q in 0..nq {
        // batch means, half means and half variances of every chain
        let mut bm = Vec::with_capacity(c * WINDOW_BATCHES);
        let mut hm = Vec::with_capacity(2 * c);
        let mut hv = Vec::with_capacity(2 * c);
        // batch-means variance of each half-window mean
        let mut hvm = Vec::with_capacity(2 * c);
        for w in current {
            let shift = w.shift.get(q).copied().unwrap_or(0.0);
            let first = bm.len();
            for b in 0..WINDOW_BATCHES {
                let n = batch_size(b, len);
                if n > 0 {
                    bm.push(shift + w.batch_sum[q * WINDOW_BATCHES + b] / n as f64);
                }
            }
            if bm.len() - first == WINDOW_BATCHES {
                for h in bm[first..].chunks(WINDOW_BATCHES / 2) {
                    hvm.push(sample_var(h) / h.len() as f64);
                }
            }
            for h in 0..2 {
                let n = half_len(h) as f64;
                let bs = &w.batch_sum[q * WINDOW_BATCHES..(q + 1) * WINDOW_BATCHES];
                let s1: f64 = bs[h * WINDOW_BATCHES / 2..(h + 1) * WINDOW_BATCHES / 2]
                    .iter()
                    .sum();
                let d = s1 / n;
                hm.push(shift + d);
                let var = if n > 1.0 {
                    ((w.half_sum2[2 * q + h] - n * d * d) / (n - 1.0)).max(0.0)
                } else {
                    0.0
                };
                hv.push(var);
            }
        }
        let m = hm.iter().sum::<f64>() / hm.len() as f64;
        mean[q] = m;
        var_of_mean[q] = sample_var(&bm) / bm.len() as f64;
        let w_var = hv.iter().sum::<f64>() / hv.len() as f64;
        let sd = w_var.sqrt();
        if sd.is_nan() || sd <= FIXED_QUANTITY_RELATIVE_SD * m.abs().max(1.0) {
            continue; // fixed by the constraints (or a constant): not tested
        }
        tested += 1;
        let n = len as f64 / 2.0;
        let rhat = ((n - 1.0) / n + sample_var(&hm) / w_var).sqrt();
        rhat_of[q] = rhat;
        if hvm.len() == hm.len() && hm.len() >= 2 {
            // the spread of the half-window means against their batch-means errors
            let v = hvm.iter().sum::<f64>() / hvm.len() as f64;
            f_of[q] = sample_var(&hm) / v;
        }
        if let Some(p) = previous {
            let se = (var_of_mean[q] + p.var_of_mean[q]).sqrt();
            z_of[q] = (m - p.mean[q]) / se;
        }
    }
    let z_crit = if tested > 0 {
        inv_normal_cdf(1.0 - BURN_IN_FAMILY_ALPHA / (2.0 * tested as f64))
    } else {
        f64::NAN
    };
    let (d1, d2) = between_half_dof(c);
    let f_crit = if tested > 0 {
        f_quantile(1.0 - BURN_IN_FAMILY_ALPHA / tested as f64, d1, d2)
    } else {
        f64::NAN
    };
    // A window of fewer than 2 sweeps per batch (the last one, cut at the cap) tests
    // nothing reliably (a 1-sweep half has no variance): it never passes.
    let mut pass = previous.is_some() && len >= MIN_AUTO_BURN_IN_SWEEPS;
    for q in 0..nq {
        if rhat_of[q].is_nan() {
            continue;
        }
        if max_rhat.is_nan() || rhat_of[q] > max_rhat {
            max_rhat = rhat_of[q];
            worst_rhat = names[q].clone();
        }
        if !f_of[q].is_nan() && (max_f.is_nan() || f_of[q] > max_f) {
            max_f = f_of[q];
            worst_f = names[q].clone();
        }
        // NaN (no previous window, or a zero standard error of a varying quantity)
        // never passes
        if !z_of[q].is_nan() && (max_z.is_nan() || z_of[q].abs() > max_z) {
            max_z = z_of[q].abs();
            worst_z = names[q].clone();
        }
        pass &= f_of[q] < f_crit && z_of[q].abs() < z_crit;
    }
    let check = BurnInCheck {
        end_sweep,
        max_rhat,
        worst_rhat,
        max_f,
        worst_f,
        f_crit,
        max_abs_z: max_z,
        worst_z,
        z_crit,
        tested,
        pass,
    };
    (check, WindowMoments { mean, var_of_mean })
}

fn sample_var(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return 0.0;
    }
    let m = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};
    use rand_xoshiro::Xoshiro256PlusPlus;

    /// Two consecutive windows of `len` sweeps of `chains` AR(1) chains (coefficient `rho`,
    /// unit variance) plus `shift(chain, sweep)`, sweeps counted from the first window's
    /// start: whether the second window passes.
    fn second_window_passes(
        chains: usize,
        len: u64,
        rho: f64,
        seed: u64,
        shift: impl Fn(usize, u64) -> f64,
    ) -> bool {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let names = vec!["q".to_string()];
        let mut x: Vec<f64> = (0..chains)
            .map(|_| StandardNormal.sample(&mut rng))
            .collect();
        let scale = (1.0 - rho * rho).sqrt();
        let mut previous = None;
        let mut pass = false;
        for window in 0..2u64 {
            let mut current: Vec<ChainWindow> = (0..chains).map(|_| ChainWindow::new(1)).collect();
            for s in 0..len {
                for (c, w) in current.iter_mut().enumerate() {
                    let e: f64 = StandardNormal.sample(&mut rng);
                    x[c] = rho * x[c] + scale * e;
                    w.push(s, len, &[x[c] + shift(c, window * len + s)]);
                }
            }
            let (check, m) =
                test_window(&current, previous.as_ref(), len, (window + 1) * len, &names);
            previous = Some(m);
            pass = check.pass;
        }
        pass
    }

    /// Stationary chains pass at about the nominal level (two tests at 0.05 each); one chain
    /// offset by 6 standard errors of a half-window mean, a transient that decays within the
    /// window, and chains whose autocorrelation time exceeds the batches all fail.
    #[test]
    fn window_tests_pass_stationary_chains_and_fail_offsets_transients_and_slow_chains() {
        let reps = 200;
        let rate =
            |f: &dyn Fn(u64) -> bool| (0..reps).filter(|&r| f(r)).count() as f64 / reps as f64;
        // AR(1) with rho 0.9: tau = 19 sweeps; windows of 54 tau (batches of 64 sweeps), where
        // the earlier split R-hat < 1.02 passed 60 % of them (R-hat - 1 ~ tau / 512)
        let stationary = rate(&|r| second_window_passes(2, 1024, 0.9, r, |_, _| 0.0));
        assert!(
            stationary > 0.8,
            "stationary chains pass at rate {stationary}"
        );
        // half-window mean sd: sqrt(tau / 1024) = 0.136
        let offset = rate(&|r| {
            second_window_passes(
                2,
                2048,
                0.9,
                1000 + r,
                |c, _| if c == 0 { 0.82 } else { 0.0 },
            )
        });
        assert!(offset < 0.05, "an offset chain passes at rate {offset}");
        let transient = rate(&|r| {
            second_window_passes(2, 2048, 0.9, 2000 + r, |_, s| {
                -3.0 * (-(s as f64) / 1200.0).exp()
            })
        });
        assert!(
            transient < 0.05,
            "a decaying transient passes at rate {transient}"
        );
        // rho 0.9995: tau = 4000 sweeps, twice the window
        let slow = rate(&|r| second_window_passes(2, 2048, 0.9995, 3000 + r, |_, _| 0.0));
        assert!(
            slow < 0.2,
            "chains slower than their batches pass at rate {slow}"
        );
    }

    #[test]
    fn batches_partition_a_window() {
        for len in [16u64, 17, 100, 1000, 12345] {
            let total: u64 = (0..WINDOW_BATCHES).map(|b| batch_size(b, len)).sum();
            assert_eq!(total, len);
            for s in 0..len {
                let b = batch_of(s, len);
                let start = (b as u64 * len).div_ceil(WINDOW_BATCHES as u64);
                assert!(
                    s >= start && s < start + batch_size(b, len),
                    "len {len} s {s}"
                );
            }
        }
    }
}
