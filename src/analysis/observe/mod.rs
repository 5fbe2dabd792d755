//! Observables of the ensemble: per force class, the histogram of f (P(f) and, by rescaling
//! the axis, P(f/\<f>)) with batch-means standard errors, moments, extremes, traces for R-hat
//! and ESS, and per-force batch means for the slowest force's ESS.
//!
//! Accumulators are plain sums and counts, so chains (and shards) merge exactly.

#![warn(missing_docs)]

use crate::analysis::diagnostics;
use crate::error::{FneError, Result};
use serde::{Deserialize, Serialize};

/// What to histogram: classes, their members and bin ranges `[0, upper)`.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct HistogramSpec {
    /// Name of each force class (e.g. "all", "wall").
    pub class_names: Vec<String>,
    /// Force indices of each class (indices into the network's forces, below `n_forces`).
    pub members: Vec<Vec<usize>>,
    /// Upper edge of the histogram of each class, in force units (positive, finite).
    #[serde(with = "crate::io::bits::vec")]
    pub upper: Vec<f64>,
    /// Bins per class on `[0, upper)` (at least 1).
    pub n_bins: usize,
    /// B: each chain keeps at most 2B batch slots of equal length; errors use its completed
    /// batches (between B and 2B once it has 2B samples). At least 1.
    pub n_batches: usize,
    /// Most trace points kept per chain (even, at least 2); traces hold between half of it
    /// and all of it. Default [`TRACE_CAP`].
    pub trace_cap: usize,
    /// Number of forces of the network (the length of every recorded sample).
    pub n_forces: usize,
}

/// Default [`HistogramSpec::trace_cap`].
pub const TRACE_CAP: usize = 8192;

impl HistogramSpec {
    /// Refuse a spec the accumulators cannot use: per-class lists (`class_names`, `members`,
    /// `upper`) of different lengths, a member index not below `n_forces`, an upper edge that
    /// is not positive and finite, no bins, no batches, or a `trace_cap` that is odd or below
    /// 2. The error names the field.
    pub fn validate(&self) -> Result<()> {
        let nc = self.class_names.len();
        if self.members.len() != nc || self.upper.len() != nc {
            return Err(FneError::setting(
                "members/upper",
                format!(
                    "{nc} classes but {} member lists and {} upper edges",
                    self.members.len(),
                    self.upper.len()
                ),
            ));
        }
        if let Some(&i) = self.members.iter().flatten().find(|&&i| i >= self.n_forces) {
            return Err(FneError::setting(
                "members",
                format!("force {i} is not below n_forces = {}", self.n_forces),
            ));
        }
        if let Some(u) = self.upper.iter().find(|u| !(u.is_finite() && **u > 0.0)) {
            return Err(FneError::setting(
                "upper",
                format!("histogram upper edges must be positive and finite, found {u}"),
            ));
        }
        if self.n_bins == 0 {
            return Err(FneError::setting("n_bins", "needs at least one bin"));
        }
        if self.n_batches == 0 {
            return Err(FneError::setting("n_batches", "needs at least one batch"));
        }
        if self.trace_cap < 2 || !self.trace_cap.is_multiple_of(2) {
            return Err(FneError::setting(
                "trace_cap",
                format!("must be even and at least 2, found {}", self.trace_cap),
            ));
        }
        Ok(())
    }

    /// The unit in which the accumulators hold forces (sums, squares, traces, batch sums):
    /// 1 when the largest histogram edge is within [2^-32, 2^32] force units, otherwise the
    /// power of two at or below that edge (at most 2^±1000). Dividing by a power of two is
    /// exact, so the results (which are multiplied back) do not depend on it, but f^2 and its
    /// sums neither underflow nor overflow for forces of any unit (1e-200 or 1e200 alike).
    pub fn unit(&self) -> f64 {
        let top = self.upper.iter().cloned().fold(0.0, f64::max);
        if !(top.is_finite() && top > 0.0) {
            return 1.0;
        }
        let e = top.log2().floor().clamp(-1000.0, 1000.0);
        if e.abs() <= 32.0 {
            1.0
        } else {
            2f64.powi(e as i32)
        }
    }
}

/// Accumulated observations of one chain.
///
/// Batches grow with the run: sample `t` (0-based) goes to slot `t / batch_len`; when all 2B
/// slots are full, adjacent slots are added pairwise (counts and sums, so nothing is lost)
/// and `batch_len` doubles. Traces keep the samples with `t % trace_stride == 0`; when
/// `trace_cap` points are held, every other point is dropped and the stride doubles. Both
/// depend only on the number of samples, so chains of one run stay aligned and merge exactly.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ChainObservations {
    /// Samples recorded.
    pub samples: u64,
    /// Samples per batch slot (a power of two, starting at 1).
    pub batch_len: u64,
    /// Samples between trace points (a power of two, starting at 1).
    pub trace_stride: u64,
    /// Histogram counts, `class * n_bins + bin`.
    pub counts: Vec<u64>,
    /// Per class: observations at or above the class's upper edge (not binned).
    pub overflow: Vec<u64>,
    /// Slots in use (`ceil(samples / batch_len)`, at most 2B): `(slot * n_classes + class) *
    /// n_bins + bin`.
    pub batch_counts: Vec<u64>,
    /// Per class: sum of f over all samples and members, in units of
    /// [`HistogramSpec::unit`] (force units for forces of order 1).
    #[serde(with = "crate::io::bits::vec")]
    pub sum: Vec<f64>,
    /// Per class: sum of f^2 over all samples and members, in units of
    /// [`HistogramSpec::unit`] squared.
    #[serde(with = "crate::io::bits::vec")]
    pub sum2: Vec<f64>,
    /// `slot * n_classes + class`: sums of the class mean per sample, in units of
    /// [`HistogramSpec::unit`].
    #[serde(with = "crate::io::bits::vec")]
    pub batch_mean_sum: Vec<f64>,
    /// Per class: largest force seen, in force units (-inf before the first sample).
    #[serde(with = "crate::io::bits::vec")]
    pub max_seen: Vec<f64>,
    /// Per class: smallest force seen, in force units (+inf before the first sample).
    #[serde(with = "crate::io::bits::vec")]
    pub min_seen: Vec<f64>,
    /// Per class: class mean of f at the trace points, in units of [`HistogramSpec::unit`].
    pub trace_mean: Vec<Trace>,
    /// Per class: class mean of f^2 at the trace points, in units of
    /// [`HistogramSpec::unit`] squared.
    pub trace_m2: Vec<Trace>,
    /// `slot * n_forces + i`: sum of f_i over the slot, in units of [`HistogramSpec::unit`].
    #[serde(with = "crate::io::bits::vec")]
    pub force_batch_sum: Vec<f64>,
    /// Per force: sum of f_i^2 over all samples, in units of [`HistogramSpec::unit`]
    /// squared.
    #[serde(with = "crate::io::bits::vec")]
    pub force_sum2: Vec<f64>,
}

/// A bit-exact serialisable series.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq, Default)]
pub struct Trace(
    /// The trace points, in sample order.
    #[serde(with = "crate::io::bits::vec")]
    pub Vec<f64>,
);

/// Add slots `2j` and `2j + 1` (each `w` wide) into slot `j`, for `j < pairs`; keep `pairs`.
fn pair_slots<T: Copy + std::ops::Add<Output = T>>(v: &mut Vec<T>, w: usize, pairs: usize) {
    for j in 0..pairs {
        for i in 0..w {
            v[j * w + i] = v[2 * j * w + i] + v[(2 * j + 1) * w + i];
        }
    }
    v.truncate(pairs * w);
}

impl ChainObservations {
    /// Empty accumulators for `spec` (which should pass [`HistogramSpec::validate`]).
    pub fn new(spec: &HistogramSpec) -> Self {
        let nc = spec.class_names.len();
        ChainObservations {
            samples: 0,
            batch_len: 1,
            trace_stride: 1,
            counts: vec![0; nc * spec.n_bins],
            overflow: vec![0; nc],
            batch_counts: Vec::new(),
            sum: vec![0.0; nc],
            sum2: vec![0.0; nc],
            batch_mean_sum: Vec::new(),
            max_seen: vec![f64::NEG_INFINITY; nc],
            min_seen: vec![f64::INFINITY; nc],
            trace_mean: vec![Trace::default(); nc],
            trace_m2: vec![Trace::default(); nc],
            force_batch_sum: Vec::new(),
            force_sum2: vec![0.0; spec.n_forces],
        }
    }

    /// Completed batches of `batch_len` samples (the slot being filled is not one).
    pub fn completed_batches(&self) -> usize {
        (self.samples / self.batch_len) as usize
    }

    /// Slots in use.
    fn slots(&self) -> usize {
        self.samples.div_ceil(self.batch_len) as usize
    }

    /// Sum of f_i over all samples, per force, in units of [`HistogramSpec::unit`].
    pub fn force_totals(&self, n_forces: usize) -> Vec<f64> {
        let mut t = vec![0.0; n_forces];
        for slot in self.force_batch_sum.chunks_exact(n_forces.max(1)) {
            for (a, b) in t.iter_mut().zip(slot) {
                *a += b;
            }
        }
        t
    }

    /// Make room for sample `self.samples`: pair up full slots, open a new slot, thin the
    /// traces. Returns the slot and whether the sample goes into the traces.
    fn prepare_slot(&mut self, spec: &HistogramSpec) -> (usize, bool) {
        let nc = spec.class_names.len();
        let t = self.samples;
        let b2 = 2 * spec.n_batches;
        if t == b2 as u64 * self.batch_len {
            let nb = spec.n_batches;
            pair_slots(&mut self.batch_counts, nc * spec.n_bins, nb);
            pair_slots(&mut self.batch_mean_sum, nc, nb);
            pair_slots(&mut self.force_batch_sum, spec.n_forces, nb);
            self.batch_len *= 2;
        }
        let slot = (t / self.batch_len) as usize;
        if slot == self.slots() {
            self.batch_counts.resize((slot + 1) * nc * spec.n_bins, 0);
            self.batch_mean_sum.resize((slot + 1) * nc, 0.0);
            self.force_batch_sum.resize((slot + 1) * spec.n_forces, 0.0);
        }
        let mut keep = t.is_multiple_of(self.trace_stride);
        if keep
            && self
                .trace_mean
                .first()
                .is_some_and(|tr| tr.0.len() >= spec.trace_cap)
        {
            for tr in self.trace_mean.iter_mut().chain(self.trace_m2.iter_mut()) {
                let kept: Vec<f64> = tr.0.iter().step_by(2).cloned().collect();
                tr.0 = kept;
            }
            self.trace_stride *= 2;
            keep = t.is_multiple_of(self.trace_stride);
        }
        (slot, keep)
    }

    /// Record one sample of the forces (`f` holds `spec.n_forces` forces).
    pub fn record(&mut self, spec: &HistogramSpec, f: &[f64]) {
        let nb = spec.n_bins;
        let nc = spec.class_names.len();
        let (batch, keep_trace) = self.prepare_slot(spec);
        self.samples += 1;
        // exact: a power of two (1 for forces of order 1)
        let inv_unit = 1.0 / spec.unit();
        let nb_f = nb as f64;
        for c in 0..nc {
            let scale = nb_f / spec.upper[c];
            let (mut s, mut s2) = (0.0, 0.0);
            let (mut mx, mut mn) = (self.max_seen[c], self.min_seen[c]);
            let counts = &mut self.counts[c * nb..(c + 1) * nb];
            let bcounts = &mut self.batch_counts[(batch * nc + c) * nb..(batch * nc + c + 1) * nb];
            for &i in &spec.members[c] {
                let x = f[i];
                let xu = x * inv_unit;
                s += xu;
                s2 += xu * xu;
                // max/min as one compare-select each (f64::max adds NaN handling; a NaN
                // force leaves both unchanged either way)
                mx = if x > mx { x } else { mx };
                mn = if x < mn { x } else { mn };
                // The bin is floor(y) for y < nb (NaN: max(NaN, 0) = 0, bin 0), else the force
                // overflows: the same decision as `(y as usize) < nb`, whose saturating
                // conversion was half of the instructions of this loop (callgrind, hex 32x32).
                let y = x.max(0.0) * scale;
                if y < nb_f {
                    // SAFETY: 0 <= y < nb (max(x, 0) >= 0 and scale > 0; not NaN, or the
                    // comparison fails), and nb, a Vec length, is below 2^63, so the
                    // truncation fits an i64.
                    let b = unsafe { y.to_int_unchecked::<i64>() } as usize;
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
            let xu = x * inv_unit;
            fb[i] += xu;
            self.force_sum2[i] += xu * xu;
        }
    }
}

/// Result for one force class, pooled over chains.
#[derive(Debug, Clone, Serialize)]
pub struct ClassResult {
    /// The class's name.
    pub name: String,
    /// Forces in the class.
    pub n_forces: usize,
    /// Mean force \<f> of the class, in force units.
    pub mean: f64,
    /// Batch-means standard error of `mean`, in force units.
    pub mean_se: f64,
    /// <f^2> of the class, in force units squared.
    pub second_moment: f64,
    /// \<f^2> - \<f>^2, in force units squared.
    pub variance: f64,
    /// Largest force seen in any sample, in force units.
    pub f_max_seen: f64,
    /// Smallest force seen in any sample, in force units.
    pub f_min_seen: f64,
    /// Exact largest value of any force in the class (LP), when computed.
    pub f_max_exact: Option<f64>,
    /// Upper edge of the class's histogram, in force units.
    pub histogram_upper: f64,
    /// Observations at or above `histogram_upper` (not binned).
    pub overflow: u64,
    /// R-hat / ESS of the class mean (per-sample class averages).
    pub mean_diag: diagnostics::Diagnostics,
    /// R-hat / ESS of the class second moment (per-sample class averages).
    pub second_moment_diag: diagnostics::Diagnostics,
    /// True if the class mean does not fluctuate (constant up to round-off, e.g. fixed by a
    /// scale row): `mean_diag` is NaN because there is nothing to diagnose, not because the
    /// diagnosis failed. Not in summary.json.
    #[serde(skip)]
    pub mean_fixed: bool,
    /// The same for the class second moment and `second_moment_diag`.
    #[serde(skip)]
    pub second_moment_fixed: bool,
    /// The histogram of f.
    pub bins: Vec<Bin>,
}

/// One histogram bin of a class: density of f with its standard error.
#[derive(Debug, Clone, Serialize)]
pub struct Bin {
    /// Lower edge, in force units.
    pub lo: f64,
    /// Upper edge, in force units.
    pub hi: f64,
    /// Observations in the bin (all chains, samples and class members).
    pub count: u64,
    /// Density of f, per force unit (integrates to the binned fraction).
    pub density: f64,
    /// Batch-means standard error of `density`, per force unit.
    pub density_se: f64,
}

/// The slowest-mixing individual force by batch-means ESS.
#[derive(Debug, Clone, Serialize)]
pub struct SlowestForce {
    /// Index of the force.
    pub force: usize,
    /// Its batch-means ESS (samples of all chains).
    pub ess: f64,
    /// Its mean, in force units.
    pub mean: f64,
    /// Batch-means standard error of `mean`, in force units.
    pub mean_se: f64,
}

/// The batches behind the errors, and whether they are long enough.
#[derive(Debug, Clone, Serialize)]
pub struct BatchReport {
    /// Samples per batch.
    pub batch_len: u64,
    /// Completed batches per chain; they give every standard error and batch-means ESS.
    pub batches_per_chain: usize,
    /// Samples per chain after the last completed batch: in the estimates, not in the errors.
    pub samples_after_last_batch: u64,
    /// Largest integrated autocorrelation time (samples) among the class means and second
    /// moments (total samples / bulk ESS) and the slowest force (total samples / batch ESS);
    /// NaN when nothing fluctuates.
    pub tau_max: f64,
    /// Which observable has `tau_max`.
    pub tau_max_of: String,
    /// Largest τ_b (correlation factor of the batch means, [`diagnostics::batch_means_variance`],
    /// by which the plain batch-means variance was multiplied) over the class means and bins.
    pub batch_tau_max: f64,
}

/// Set `max` to `x` if `x` is finite and larger (or `max` is NaN); whether it was.
fn raise(max: &mut f64, x: f64) -> bool {
    let up = x.is_finite() && (max.is_nan() || x > *max);
    if up {
        *max = x;
    }
    up
}

/// Batch means of one quantity: per chain, the first `m` completed batches, stored one chain
/// after another, and the variance of their pooled mean.
fn batch_variance(
    buf: &mut Vec<f64>,
    chains: &[ChainObservations],
    m: usize,
    value: impl Fn(&ChainObservations, usize) -> f64,
) -> diagnostics::BatchVariance {
    buf.clear();
    for ch in chains {
        buf.extend((0..m).map(|j| value(ch, j)));
    }
    diagnostics::batch_means_variance_flat(buf, m)
}

/// Pool chains into per-class results, the slowest force and the batch report. Every chain
/// must have the same number of samples (chains of one run do) and have been recorded with
/// `spec`; `f_max_exact` holds the exact class maxima where known (by class index).
pub fn summarise(
    spec: &HistogramSpec,
    chains: &[ChainObservations],
    f_max_exact: &[Option<f64>],
) -> (Vec<ClassResult>, Option<SlowestForce>, BatchReport) {
    let nc = spec.class_names.len();
    let nb = spec.n_bins;
    let total_samples: u64 = chains.iter().map(|c| c.samples).sum();
    let nt = total_samples as f64;
    let first = chains.first();
    let blen = first.map_or(1, |c| c.batch_len);
    let m = chains
        .iter()
        .map(|c| c.completed_batches())
        .min()
        .unwrap_or(0);
    let bf = blen as f64;
    // the accumulators hold forces in this unit (exact power of two); results are in force units
    let unit = spec.unit();
    // standard error of an all-sample mean from the batch means of the same quantity:
    // asymptotic variance per sample b s_b^2 tau_b, over all samples
    let se_of =
        |v: &diagnostics::BatchVariance| (bf * v.variance_of_mean() * v.n as f64 / nt).sqrt();
    let mut buf = Vec::new();
    let mut results = Vec::with_capacity(nc);
    let mut batch_tau_max: f64 = f64::NAN;
    for c in 0..nc {
        let k = spec.members[c].len();
        let width = spec.upper[c] / nb as f64;
        let n_obs = nt * k as f64;
        let counts: Vec<u64> = (0..nb)
            .map(|b| chains.iter().map(|ch| ch.counts[c * nb + b]).sum())
            .collect();
        let overflow: u64 = chains.iter().map(|ch| ch.overflow[c]).sum();
        let sum: f64 = chains.iter().map(|ch| ch.sum[c]).sum();
        let sum2: f64 = chains.iter().map(|ch| ch.sum2[c]).sum();
        // in units of `unit`
        let mean_u = sum / n_obs;
        let second_u = sum2 / n_obs;
        let norm = 1.0 / (bf * k as f64 * (width / unit));
        let bins = (0..nb)
            .map(|b| {
                let v = batch_variance(&mut buf, chains, m, |ch, j| {
                    ch.batch_counts[(j * nc + c) * nb + b] as f64 * norm
                });
                raise(&mut batch_tau_max, v.tau);
                Bin {
                    lo: b as f64 * width,
                    hi: (b + 1) as f64 * width,
                    count: counts[b],
                    density: counts[b] as f64 / (n_obs * width),
                    density_se: se_of(&v) / unit,
                }
            })
            .collect();
        let vm = batch_variance(&mut buf, chains, m, |ch, j| {
            ch.batch_mean_sum[j * nc + c] / bf
        });
        raise(&mut batch_tau_max, vm.tau);
        let tm: Vec<&[f64]> = chains
            .iter()
            .map(|ch| ch.trace_mean[c].0.as_slice())
            .collect();
        let t2: Vec<&[f64]> = chains
            .iter()
            .map(|ch| ch.trace_m2[c].0.as_slice())
            .collect();
        let (mean_diag, mean_fixed) = diagnose(&tm);
        let (second_moment_diag, second_moment_fixed) = diagnose(&t2);
        results.push(ClassResult {
            name: spec.class_names[c].clone(),
            n_forces: k,
            mean: mean_u * unit,
            mean_se: se_of(&vm) * unit,
            second_moment: second_u * unit * unit,
            variance: (second_u - mean_u * mean_u) * unit * unit,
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
            mean_diag,
            second_moment_diag,
            mean_fixed,
            second_moment_fixed,
            bins,
        });
    }
    let slowest = slowest_force(spec, chains, m, &mut buf);
    let mut tau_max = f64::NAN;
    let mut tau_max_of = String::new();
    let mut consider = |tau: f64, what: String| {
        if raise(&mut tau_max, tau) {
            tau_max_of = what;
        }
    };
    for r in &results {
        consider(nt / r.mean_diag.ess_bulk, format!("class {} mean", r.name));
        consider(
            nt / r.second_moment_diag.ess_bulk,
            format!("class {} second moment", r.name),
        );
    }
    if let Some(s) = &slowest {
        consider(nt / s.ess, format!("force {}", s.force));
    }
    let report = BatchReport {
        batch_len: blen,
        batches_per_chain: m,
        samples_after_last_batch: first.map_or(0, |c| c.samples - m as u64 * blen),
        tau_max,
        tau_max_of,
        batch_tau_max,
    };
    (results, slowest, report)
}

/// R-hat and ESS of traces, and whether the series is constant up to round-off (e.g. the
/// class mean when a stress row fixes it): such a series has no fluctuation to diagnose and
/// gets NaN diagnostics, which a stopping rule may pass over (see
/// [`ClassResult::mean_fixed`]). Any other NaN (too few draws, non-finite values) means the
/// series could not be diagnosed, and must never satisfy a stopping rule.
///
/// Scale-free: the traces are divided by the power of two at or below their largest
/// magnitude before [`diagnostics::Diagnostics::of`], whose constant-input test is absolute;
/// R-hat and ESS are rank-based, so an exact rescaling changes no bit of them.
fn diagnose(traces: &[&[f64]]) -> (diagnostics::Diagnostics, bool) {
    let all: Vec<f64> = traces.iter().flat_map(|t| t.iter().cloned()).collect();
    let top = all.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let scale = if top.is_finite() && top > 0.0 {
        2f64.powi(top.log2().floor().clamp(-1000.0, 1000.0) as i32)
    } else {
        1.0
    };
    let all: Vec<f64> = all.iter().map(|x| x / scale).collect();
    let m = all.iter().sum::<f64>() / all.len().max(1) as f64;
    let var = all.iter().map(|x| (x - m).powi(2)).sum::<f64>() / all.len().max(1) as f64;
    if all.len() >= 4 && var.sqrt() <= 1e-12 * m.abs() {
        let nan = diagnostics::Diagnostics {
            rhat: f64::NAN,
            ess_bulk: f64::NAN,
            ess_tail: f64::NAN,
        };
        return (nan, true);
    }
    let mut scaled = Vec::with_capacity(traces.len());
    let mut at = 0;
    for t in traces {
        scaled.push(&all[at..at + t.len()]);
        at += t.len();
    }
    (diagnostics::Diagnostics::of(&scaled), false)
}

/// Batch-means ESS of every force (first `m` completed batches per chain, corrected for the
/// correlation between batches); the smallest wins. Forces that do not fluctuate are skipped.
fn slowest_force(
    spec: &HistogramSpec,
    chains: &[ChainObservations],
    m: usize,
    buf: &mut Vec<f64>,
) -> Option<SlowestForce> {
    let n = spec.n_forces;
    let total: f64 = chains.iter().map(|c| c.samples as f64).sum();
    if m == 0 || chains.is_empty() {
        return None;
    }
    let bf = chains[0].batch_len as f64;
    let unit = spec.unit();
    let totals: Vec<Vec<f64>> = chains.iter().map(|c| c.force_totals(n)).collect();
    let mut best: Option<SlowestForce> = None;
    for i in 0..n {
        // in units of the spec's unit
        let s: f64 = totals.iter().map(|t| t[i]).sum();
        let mean = s / total;
        let s2: f64 = chains.iter().map(|c| c.force_sum2[i]).sum();
        let var = (s2 / total - mean * mean).max(0.0);
        if var <= 1e-24 * mean.abs().max(1e-300).powi(2) || m * chains.len() < 2 {
            continue;
        }
        let v = batch_variance(buf, chains, m, |ch, j| ch.force_batch_sum[j * n + i] / bf);
        // asymptotic variance per sample
        let sigma2 = bf * v.variance_of_mean() * v.n as f64;
        let ess = if sigma2 > 0.0 {
            total * var / sigma2
        } else {
            f64::INFINITY
        };
        if best.as_ref().is_none_or(|x| ess < x.ess) {
            best = Some(SlowestForce {
                force: i,
                ess,
                mean: mean * unit,
                mean_se: (sigma2 / total).sqrt() * unit,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests;
