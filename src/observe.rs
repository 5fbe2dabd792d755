//! Observables of the ensemble: per force class, the histogram of f (P(f) and, by rescaling
//! the axis, P(f/<f>)) with batch-means standard errors, moments, extremes, traces for R-hat
//! and ESS, and per-force batch means for the slowest force's ESS.
//!
//! Accumulators are plain sums and counts, so chains (and shards) merge exactly.

use crate::diagnostics;
use serde::{Deserialize, Serialize};

/// What to histogram: classes, their members and bin ranges `[0, upper)`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct HistogramSpec {
    pub class_names: Vec<String>,
    pub members: Vec<Vec<usize>>,
    /// Upper edge of the histogram of each class (forces units).
    #[serde(with = "crate::bits::vec")]
    pub upper: Vec<f64>,
    pub n_bins: usize,
    /// Number of batches per chain for batch-means errors.
    pub n_batches: usize,
    /// Recorded samples per batch.
    pub batch_len: u64,
    /// Keep every `trace_stride`-th sample's class moments for R-hat/ESS.
    pub trace_stride: u64,
    pub n_forces: usize,
}

/// Accumulated observations of one chain.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ChainObservations {
    pub samples: u64,
    /// `class * n_bins + bin`.
    pub counts: Vec<u64>,
    pub overflow: Vec<u64>,
    /// `(batch * n_classes + class) * n_bins + bin`.
    pub batch_counts: Vec<u32>,
    #[serde(with = "crate::bits::vec")]
    pub sum: Vec<f64>,
    #[serde(with = "crate::bits::vec")]
    pub sum2: Vec<f64>,
    /// `batch * n_classes + class`: sums of the class mean per sample.
    #[serde(with = "crate::bits::vec")]
    pub batch_mean_sum: Vec<f64>,
    #[serde(with = "crate::bits::vec")]
    pub max_seen: Vec<f64>,
    #[serde(with = "crate::bits::vec")]
    pub min_seen: Vec<f64>,
    /// Per class: class mean of f and of f^2 at every `trace_stride`-th sample.
    pub trace_mean: Vec<Trace>,
    pub trace_m2: Vec<Trace>,
    /// `batch * n_forces + i`: sum of f_i over the batch.
    #[serde(with = "crate::bits::vec")]
    pub force_batch_sum: Vec<f64>,
    #[serde(with = "crate::bits::vec")]
    pub force_sum2: Vec<f64>,
}

/// A bit-exact serialisable series.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct Trace(#[serde(with = "crate::bits::vec")] pub Vec<f64>);

impl ChainObservations {
    pub fn new(spec: &HistogramSpec) -> Self {
        let nc = spec.class_names.len();
        ChainObservations {
            samples: 0,
            counts: vec![0; nc * spec.n_bins],
            overflow: vec![0; nc],
            batch_counts: vec![0; spec.n_batches * nc * spec.n_bins],
            sum: vec![0.0; nc],
            sum2: vec![0.0; nc],
            batch_mean_sum: vec![0.0; spec.n_batches * nc],
            max_seen: vec![f64::NEG_INFINITY; nc],
            min_seen: vec![f64::INFINITY; nc],
            trace_mean: vec![Trace::default(); nc],
            trace_m2: vec![Trace::default(); nc],
            force_batch_sum: vec![0.0; spec.n_batches * spec.n_forces],
            force_sum2: vec![0.0; spec.n_forces],
        }
    }

    /// Record one sample of the forces.
    pub fn record(&mut self, spec: &HistogramSpec, f: &[f64]) {
        let nb = spec.n_bins;
        let nc = spec.class_names.len();
        let batch = ((self.samples / spec.batch_len) as usize).min(spec.n_batches - 1);
        let keep_trace = self.samples % spec.trace_stride == 0;
        self.samples += 1;
        for c in 0..nc {
            let scale = nb as f64 / spec.upper[c];
            let (mut s, mut s2) = (0.0, 0.0);
            let (mut mx, mut mn) = (self.max_seen[c], self.min_seen[c]);
            let counts = &mut self.counts[c * nb..(c + 1) * nb];
            let bcounts = &mut self.batch_counts[(batch * nc + c) * nb..(batch * nc + c + 1) * nb];
            for &i in &spec.members[c] {
                let x = f[i];
                s += x;
                s2 += x * x;
                mx = mx.max(x);
                mn = mn.min(x);
                let b = (x.max(0.0) * scale) as usize;
                if b < nb {
                    counts[b] += 1;
                    bcounts[b] += 1;
                } else {
                    self.overflow[c] += 1;
                }
            }
            self.max_seen[c] = mx;
            self.min_seen[c] = mn;
            self.sum[c] += s;
            self.sum2[c] += s2;
            let k = spec.members[c].len().max(1) as f64;
            self.batch_mean_sum[batch * nc + c] += s / k;
            if keep_trace {
                self.trace_mean[c].0.push(s / k);
                self.trace_m2[c].0.push(s2 / k);
            }
        }
        let fb = &mut self.force_batch_sum[batch * spec.n_forces..(batch + 1) * spec.n_forces];
        for (i, &x) in f.iter().enumerate() {
            fb[i] += x;
            self.force_sum2[i] += x * x;
        }
    }
}

/// Result for one force class, pooled over chains.
#[derive(Debug, Clone, Serialize)]
pub struct ClassResult {
    pub name: String,
    pub n_forces: usize,
    pub mean: f64,
    pub mean_se: f64,
    pub second_moment: f64,
    pub variance: f64,
    pub f_max_seen: f64,
    pub f_min_seen: f64,
    /// Exact largest value of any force in the class (LP), when computed.
    pub f_max_exact: Option<f64>,
    pub histogram_upper: f64,
    pub overflow: u64,
    /// R-hat / ESS of the class mean and class second moment (per-sample class averages).
    pub mean_diag: diagnostics::Diagnostics,
    pub second_moment_diag: diagnostics::Diagnostics,
    pub bins: Vec<Bin>,
}

/// One histogram bin of a class: density of f with its standard error.
#[derive(Debug, Clone, Serialize)]
pub struct Bin {
    pub lo: f64,
    pub hi: f64,
    pub count: u64,
    pub density: f64,
    pub density_se: f64,
}

/// The slowest-mixing individual force by batch-means ESS.
#[derive(Debug, Clone, Serialize)]
pub struct SlowestForce {
    pub force: usize,
    pub ess: f64,
    pub mean: f64,
    pub mean_se: f64,
}

/// Pool chains into per-class results.
pub fn summarise(
    spec: &HistogramSpec,
    chains: &[ChainObservations],
    f_max_exact: &[Option<f64>],
) -> (Vec<ClassResult>, Option<SlowestForce>) {
    let nc = spec.class_names.len();
    let nb = spec.n_bins;
    let total_samples: u64 = chains.iter().map(|c| c.samples).sum();
    // batch estimates: all complete batches of all chains
    let mut results = Vec::with_capacity(nc);
    for c in 0..nc {
        let k = spec.members[c].len();
        let width = spec.upper[c] / nb as f64;
        let n_obs = (total_samples as f64) * k as f64;
        let counts: Vec<u64> = (0..nb)
            .map(|b| chains.iter().map(|ch| ch.counts[c * nb + b]).sum())
            .collect();
        let overflow: u64 = chains.iter().map(|ch| ch.overflow[c]).sum();
        let sum: f64 = chains.iter().map(|ch| ch.sum[c]).sum();
        let sum2: f64 = chains.iter().map(|ch| ch.sum2[c]).sum();
        let mean = sum / n_obs;
        let second = sum2 / n_obs;
        // batch estimates of densities and class means
        let mut batch_density: Vec<Vec<f64>> = vec![Vec::new(); nb];
        let mut batch_means = Vec::new();
        for ch in chains {
            for j in 0..spec.n_batches {
                let len = batch_length(spec, ch.samples, j);
                if len == 0 {
                    continue;
                }
                let norm = 1.0 / (len as f64 * k as f64 * width);
                for b in 0..nb {
                    batch_density[b].push(ch.batch_counts[(j * nc + c) * nb + b] as f64 * norm);
                }
                batch_means.push(ch.batch_mean_sum[j * nc + c] / len as f64);
            }
        }
        let se_of = |v: &[f64]| -> f64 {
            let m = v.len() as f64;
            if m < 2.0 {
                return f64::NAN;
            }
            let mu = v.iter().sum::<f64>() / m;
            (v.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (m - 1.0) / m).sqrt()
        };
        let bins = (0..nb)
            .map(|b| Bin {
                lo: b as f64 * width,
                hi: (b + 1) as f64 * width,
                count: counts[b],
                density: counts[b] as f64 / (n_obs * width),
                density_se: se_of(&batch_density[b]),
            })
            .collect();
        let tm: Vec<&[f64]> = chains
            .iter()
            .map(|ch| ch.trace_mean[c].0.as_slice())
            .collect();
        let t2: Vec<&[f64]> = chains
            .iter()
            .map(|ch| ch.trace_m2[c].0.as_slice())
            .collect();
        results.push(ClassResult {
            name: spec.class_names[c].clone(),
            n_forces: k,
            mean,
            mean_se: se_of(&batch_means),
            second_moment: second,
            variance: second - mean * mean,
            f_max_seen: chains
                .iter()
                .map(|ch| ch.max_seen[c])
                .fold(f64::NEG_INFINITY, f64::max),
            f_min_seen: chains
                .iter()
                .map(|ch| ch.min_seen[c])
                .fold(f64::INFINITY, f64::min),
            f_max_exact: f_max_exact.get(c).cloned().flatten(),
            histogram_upper: spec.upper[c],
            overflow,
            mean_diag: diagnose(&tm),
            second_moment_diag: diagnose(&t2),
            bins,
        });
    }
    (results, slowest_force(spec, chains))
}

/// R-hat and ESS of traces; a series that is constant up to round-off (e.g. the class mean
/// when a stress row fixes it) has no fluctuation to diagnose and gets NaN.
fn diagnose(traces: &[&[f64]]) -> diagnostics::Diagnostics {
    let all: Vec<f64> = traces.iter().flat_map(|t| t.iter().cloned()).collect();
    let m = all.iter().sum::<f64>() / all.len().max(1) as f64;
    let var = all.iter().map(|x| (x - m).powi(2)).sum::<f64>() / all.len().max(1) as f64;
    if var.sqrt() <= 1e-12 * m.abs() {
        return diagnostics::Diagnostics {
            rhat: f64::NAN,
            ess_bulk: f64::NAN,
            ess_tail: f64::NAN,
        };
    }
    diagnostics::Diagnostics::of(traces)
}

fn batch_length(spec: &HistogramSpec, samples: u64, j: usize) -> u64 {
    let start = j as u64 * spec.batch_len;
    if j + 1 == spec.n_batches {
        samples.saturating_sub(start)
    } else {
        samples.saturating_sub(start).min(spec.batch_len)
    }
}

/// Batch-means ESS of every force; the smallest wins. Forces that do not fluctuate are
/// skipped.
fn slowest_force(spec: &HistogramSpec, chains: &[ChainObservations]) -> Option<SlowestForce> {
    let n = spec.n_forces;
    let total: f64 = chains.iter().map(|c| c.samples as f64).sum();
    let mut best: Option<SlowestForce> = None;
    for i in 0..n {
        let mut means = Vec::new();
        let mut lens = Vec::new();
        let mut s = 0.0;
        for ch in chains {
            for j in 0..spec.n_batches {
                let len = batch_length(spec, ch.samples, j);
                if len == 0 {
                    continue;
                }
                let bs = ch.force_batch_sum[j * n + i];
                s += bs;
                means.push(bs / len as f64);
                lens.push(len as f64);
            }
        }
        let mean = s / total;
        let s2: f64 = chains.iter().map(|c| c.force_sum2[i]).sum();
        let var = (s2 / total - mean * mean).max(0.0);
        if var <= 1e-24 * mean.abs().max(1e-300).powi(2) || means.len() < 2 {
            continue;
        }
        // variance of batch means around the grand mean, weighted by batch length
        let b = means.len() as f64;
        let lbar = lens.iter().sum::<f64>() / b;
        let vb = means
            .iter()
            .zip(&lens)
            .map(|(m, l)| l * (m - mean).powi(2))
            .sum::<f64>()
            / (b - 1.0);
        let ess = if vb > 0.0 {
            total * var / vb
        } else {
            f64::INFINITY
        };
        let se = (vb / lbar / b).sqrt();
        if best.as_ref().is_none_or(|x| ess < x.ess) {
            best = Some(SlowestForce {
                force: i,
                ess,
                mean,
                mean_se: se,
            });
        }
    }
    best
}
