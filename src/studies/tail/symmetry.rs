//! The check behind "one force stands for the class": in the free window, the sampled force
//! and a second member of the class must have the same first two moments, and the sampled
//! force the class mean.

use crate::analysis::diagnostics::batch_means_variance_flat;
use crate::studies::scan::histogram::ChainValues;
use serde::Serialize;

/// |z| above which a class taken as symmetric is reported as not symmetric (three z values
/// are tested, so a symmetric class fails with probability ~2e-6).
pub const SYMMETRY_Z_LIMIT: f64 = 5.0;

/// The symmetry check of a class sampled through one force (free window, paired differences
/// per sample, batch-means standard errors over every chain's batches).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SymmetryCheck {
    /// The sampled force and the second member compared with it (indices).
    pub forces: [usize; 2],
    /// z of <f_a - class mean> (0 for a symmetric class).
    pub z_mean_vs_class: f64,
    /// z of <f_a - f_b>.
    pub z_mean: f64,
    /// z of <f_a^2 - f_b^2>, in units of the class mean squared.
    pub z_second_moment: f64,
    /// All three |z| are at most [`SYMMETRY_Z_LIMIT`].
    pub passed: bool,
}

/// z = mean / standard error of the per-sample series `d` of every chain (chains truncated to
/// the shortest), batch means of `n_batches` batches per chain. NaN where the variance is not
/// positive and the mean is not 0; 0 for an identically zero difference.
fn z_of(series: &[Vec<f64>], n_batches: usize) -> f64 {
    let len = series.iter().map(Vec::len).min().unwrap_or(0);
    let b = len / n_batches.max(1);
    if b == 0 {
        return f64::NAN;
    }
    let mut means = Vec::with_capacity(series.len() * n_batches);
    for s in series {
        for k in 0..n_batches {
            means.push(s[k * b..(k + 1) * b].iter().sum::<f64>() / b as f64);
        }
    }
    let mean = means.iter().sum::<f64>() / means.len() as f64;
    let v = batch_means_variance_flat(&means, n_batches).variance_of_mean();
    // v is NaN or not positive: no spread to measure against
    if mean == 0.0 && v.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        0.0
    } else {
        mean / v.sqrt()
    }
}

/// The check from the free window's chains, which record the sampled force (observable 0),
/// the class mean (1) and the second member (2); `scale` is the class mean force.
pub(super) fn check(
    chains: &[ChainValues],
    forces: [usize; 2],
    scale: f64,
    n_batches: usize,
) -> SymmetryCheck {
    let pairs = |g: &dyn Fn(f64, f64, f64) -> f64| -> Vec<Vec<f64>> {
        chains
            .iter()
            .map(|c| {
                c.values[0]
                    .iter()
                    .zip(&c.values[1])
                    .zip(&c.values[2])
                    .map(|((&a, &m), &b)| g(a, m, b))
                    .collect()
            })
            .collect()
    };
    let z_mean_vs_class = z_of(&pairs(&|a, m, _| (a - m) / scale), n_batches);
    let z_mean = z_of(&pairs(&|a, _, b| (a - b) / scale), n_batches);
    let z_second_moment = z_of(
        &pairs(&|a, _, b| (a * a - b * b) / (scale * scale)),
        n_batches,
    );
    let passed = [z_mean_vs_class, z_mean, z_second_moment]
        .iter()
        .all(|z| z.abs() <= SYMMETRY_Z_LIMIT);
    SymmetryCheck {
        forces,
        z_mean_vs_class,
        z_mean,
        z_second_moment,
        passed,
    }
}
