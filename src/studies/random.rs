//! Random constraint matrices (Sec. 6.6.2): does P(f) keep its shape when the spatial
//! structure of the balance block is thrown away?
//!
//! A [`Template`] holds a packing's constraint system. Each [`EnsembleSpec`] builds, per
//! realization, a [`ForceNetwork`] with the packing's number of forces whose balance block is
//! replaced ([`random_network`]):
//!
//! - [`RandomKind::Packing`]: the packing's own matrix (the reference; realizations differ
//!   only in the chain seeds, so their spread is pure sampling noise);
//! - [`RandomKind::Directions`]: same contact topology and Newton's third law (+u on particle
//!   j, -u on particle i; +n on the particle of a wall contact), isotropic random unit vectors;
//! - [`RandomKind::Sparse`]: the sparsity pattern of a maximal set of independent balance rows,
//!   i.i.d. entries;
//! - [`RandomKind::Dense`]: `rank(balance)` dense rows of i.i.d. entries;
//! - [`RandomKind::None`]: no balance rows and the single row `sum f = n force_unit`
//!   (the Sec. 6.3 ensemble; the packing's own scale rows need not bound the polytope without
//!   force balance, e.g. a wall load fixes only the wall forces).
//!
//! Scale/stress rows: all kinds except `none` keep the packing's rows as they are
//! ([`StressRowsMode::Keep`], default), so the balance block is the only thing that differs
//! from the packing. For `directions`, [`StressRowsMode::Recompute`] instead rebuilds the
//! stress rows from the random directions (the fictitious packing then carries the target
//! stress in its own axes). docs/random-matrices.md argues the choice.
//!
//! Observables are in x = f/<f>, with <f> the realization's ensemble mean over all n forces,
//! on a common binning [0, x_max) ([`XBinning`]). Each realization is sampled with
//! [`run::sample`] on `fine_bins` bins in f and re-binned into x by overlap (uniform
//! density inside a fine bin). Forces pinned as implicit zeros are exactly 0 in every sample:
//! they are removed from bin 0 and reported as a delta weight `zero_fraction` (the histogram
//! stays normalised over all n forces, so it integrates to 1 - zero_fraction - overflow).
//!
//! Realizations whose polytope is empty, unbounded, inconsistent, or where a solver failed
//! have no P(x): they are counted by [`Outcome`], never dropped silently.
//!
//! Reproducibility: realization r uses the matrix stream and chain seed
//! [`realization_seed`]`(seed, r)`; realizations are computed in parallel but collected in
//! order, so the same settings give identical results.

use crate::constraints::{ForceNetwork, SparseRows};
use crate::error::{FneError, Result};
use crate::geometry::Packing;
use crate::nullspace::{self, NullSpaceSettings};
use crate::run::{self, SampleSettings};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// What replaces the balance block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum RandomKind {
    /// The packing's own matrix (reference).
    Packing,
    /// Same topology and Newton's third law, random isotropic unit directions.
    Directions,
    /// Same sparsity pattern, i.i.d. entries.
    Sparse,
    /// Dense i.i.d. matrix with rank(balance) rows.
    Dense,
    /// No balance rows; sum f fixed (Sec. 6.3).
    None,
}

impl RandomKind {
    /// Whether the kind draws i.i.d. matrix entries (and so takes an [`EntryLaw`]).
    pub fn uses_entries(&self) -> bool {
        matches!(self, RandomKind::Sparse | RandomKind::Dense)
    }
}

/// Law of the i.i.d. entries of `sparse` and `dense` blocks. All three are symmetric about 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum EntryLaw {
    /// Uniform on [-1, 1].
    Uniform,
    /// Standard normal.
    Gaussian,
    /// Standard Cauchy (median 0, half-width 1).
    Cauchy,
}

impl EntryLaw {
    /// One draw.
    pub fn draw(&self, rng: &mut Xoshiro256PlusPlus) -> f64 {
        match self {
            EntryLaw::Uniform => rng.random_range(-1.0..1.0),
            EntryLaw::Gaussian => rng.sample(StandardNormal),
            EntryLaw::Cauchy => loop {
                let u: f64 = rng.random();
                if u > 0.0 {
                    break (std::f64::consts::PI * (u - 0.5)).tan();
                }
            },
        }
    }
}

/// What happens to the stress rows for `directions`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum StressRowsMode {
    /// Keep the packing's rows (computed from its real contact directions).
    #[default]
    Keep,
    /// Recompute the stress rows from the random directions (`directions` only).
    Recompute,
}

/// One ensemble of random matrices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnsembleSpec {
    pub kind: RandomKind,
    /// Entry law (sparse and dense only).
    pub entries: Option<EntryLaw>,
    pub stress_rows: StressRowsMode,
}

impl EnsembleSpec {
    /// Short label, e.g. `dense/gaussian`, `directions/recompute`.
    pub fn label(&self) -> String {
        let k = kind_name(self.kind);
        match (self.entries, self.kind, self.stress_rows) {
            (Some(e), _, _) => format!("{k}/{}", law_name(e)),
            (None, RandomKind::Directions, StressRowsMode::Recompute) => format!("{k}/recompute"),
            _ => k.to_string(),
        }
    }
}

fn kind_name(k: RandomKind) -> &'static str {
    match k {
        RandomKind::Packing => "packing",
        RandomKind::Directions => "directions",
        RandomKind::Sparse => "sparse",
        RandomKind::Dense => "dense",
        RandomKind::None => "none",
    }
}

fn law_name(e: EntryLaw) -> &'static str {
    match e {
        EntryLaw::Uniform => "uniform",
        EntryLaw::Gaussian => "gaussian",
        EntryLaw::Cauchy => "cauchy",
    }
}

/// A packing's constraint system with the facts the random ensembles keep.
#[derive(Debug, Clone)]
pub struct Template {
    pub packing: Packing,
    /// The packing's own network.
    pub network: ForceNetwork,
    /// Rank of the packing's balance block.
    pub balance_rank: usize,
    /// A maximal set of independent balance rows (their count is `balance_rank`).
    pub independent_rows: Vec<usize>,
}

impl Template {
    /// Build from a validated packing.
    pub fn new(packing: Packing) -> Result<Template> {
        let network = ForceNetwork::from_packing(&packing)?;
        let rtol = NullSpaceSettings::default().rank_rtol;
        let independent_rows = nullspace::independent_rows(&network.balance, rtol)?;
        let balance_rank = if network.balance.n_rows() == 0 {
            0
        } else {
            nullspace::dense_rank(&network.balance, rtol)?
        };
        if balance_rank != independent_rows.len() {
            return Err(FneError::Numerical {
                stage: "balance rank".into(),
                detail: format!(
                    "SVD rank {balance_rank} but {} independent rows by pivoted QR",
                    independent_rows.len()
                ),
            });
        }
        Ok(Template {
            packing,
            network,
            balance_rank,
            independent_rows,
        })
    }

    /// Number of forces.
    pub fn n_forces(&self) -> usize {
        self.network.n_forces()
    }
}

/// Seed of realization `r` (matrix stream and chain seed): splitmix64 of `seed` and `r`.
pub fn realization_seed(seed: u64, r: usize) -> u64 {
    let mut z = seed ^ (r as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// An isotropic random unit vector in `d` dimensions.
fn unit_vector(d: usize, rng: &mut Xoshiro256PlusPlus) -> Vec<f64> {
    loop {
        let v: Vec<f64> = (0..d)
            .map(|_| rng.sample::<f64, _>(StandardNormal))
            .collect();
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 1e-12 {
            return v.into_iter().map(|x| x / n).collect();
        }
    }
}

/// One realization of the ensemble: the packing's network with its balance block replaced.
/// Scale rows, kinds, labels and `force_unit` are the packing's (for `none`: see the module
/// doc).
pub fn random_network(
    t: &Template,
    spec: &EnsembleSpec,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<ForceNetwork> {
    let mut net = t.network.clone();
    let n = net.n_forces();
    let law = || {
        spec.entries.ok_or_else(|| {
            FneError::setting(
                "entries",
                format!("kind {} needs an entry law", kind_name(spec.kind)),
            )
        })
    };
    if spec.stress_rows == StressRowsMode::Recompute && spec.kind != RandomKind::Directions {
        return Err(FneError::setting(
            "stress-rows",
            "recompute applies to kind directions only",
        ));
    }
    match spec.kind {
        RandomKind::Packing => {}
        RandomKind::Directions => {
            let mut p = t.packing.clone();
            for c in p.contacts.iter_mut() {
                c.direction = unit_vector(p.dimension, rng);
            }
            // from_packing puts +u on j, -u on i and +n on a wall contact's particle.
            let rebuilt = ForceNetwork::from_packing(&p)?;
            net.balance = rebuilt.balance;
            if spec.stress_rows == StressRowsMode::Recompute {
                net.scale = rebuilt.scale;
                net.scale_names = rebuilt.scale_names;
                net.scale_rhs = rebuilt.scale_rhs;
                net.force_unit = rebuilt.force_unit;
            }
        }
        RandomKind::Sparse => {
            let e = law()?;
            let mut b = SparseRows::new(n);
            for &r in &t.independent_rows {
                let (cols, _) = t.network.balance.row(r);
                b.push_row(cols.iter().map(|&c| (c, e.draw(rng))).collect());
            }
            net.balance = b;
            net.periodic = false;
        }
        RandomKind::Dense => {
            let e = law()?;
            let mut b = SparseRows::new(n);
            for _ in 0..t.balance_rank {
                b.push_row((0..n).map(|c| (c, e.draw(rng))).collect());
            }
            net.balance = b;
            net.periodic = false;
        }
        RandomKind::None => {
            let total = n as f64 * t.network.force_unit;
            let mut s = ForceNetwork::stress_only(n, total)?;
            s.name = format!("{} (none)", t.network.name);
            s.kinds = net.kinds.clone();
            s.labels = net.labels.clone();
            net = s;
        }
    }
    if spec.kind != RandomKind::Packing {
        net.name = format!("{} [{}]", t.network.name, spec.label());
    }
    Ok(net)
}

/// Common binning in x = f/<f>: `n_bins` bins on `[0, x_max)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct XBinning {
    pub x_max: f64,
    pub n_bins: usize,
}

impl Default for XBinning {
    fn default() -> Self {
        XBinning {
            x_max: 6.0,
            n_bins: 60,
        }
    }
}

impl XBinning {
    /// Bin width in x.
    pub fn width(&self) -> f64 {
        self.x_max / self.n_bins as f64
    }
    /// Centre of bin b.
    pub fn centre(&self, b: usize) -> f64 {
        (b as f64 + 0.5) * self.width()
    }
}

/// Settings of a random-matrix study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomSettings {
    /// Sampling settings per realization; `seed` is replaced by [`realization_seed`] and
    /// `n_bins` by `fine_bins`.
    pub sample: SampleSettings,
    pub realizations: usize,
    pub seed: u64,
    pub binning: XBinning,
    /// Bins in f per realization before re-binning into x. Default 1200.
    pub fine_bins: usize,
    /// Tail fits use bins with centre >= `tail_from` (in x). Default 1.5.
    pub tail_from: f64,
}

impl Default for RandomSettings {
    fn default() -> Self {
        RandomSettings {
            sample: SampleSettings {
                samples_per_chain: 4000,
                chains: 2,
                ..Default::default()
            },
            realizations: 10,
            seed: 1,
            binning: XBinning::default(),
            fine_bins: 1200,
            tail_from: 1.5,
        }
    }
}

impl RandomSettings {
    /// Reject settings that cannot work.
    pub fn validate(&self) -> Result<()> {
        if self.realizations == 0 {
            return Err(FneError::setting(
                "realizations",
                "needs at least one realization",
            ));
        }
        if !(self.binning.x_max.is_finite() && self.binning.x_max > 0.0) || self.binning.n_bins < 4
        {
            return Err(FneError::setting(
                "x-bins",
                "needs x_max > 0 and at least 4 bins",
            ));
        }
        if self.fine_bins < self.binning.n_bins {
            return Err(FneError::setting(
                "fine-bins",
                "must be at least the number of x bins",
            ));
        }
        self.sample.validate()
    }
}

/// What became of one realization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Sampled (possibly on a face, see `implicit_zeros`).
    Sampled,
    /// No repulsive force network exists (empty polytope).
    Infeasible,
    /// The scale rows do not bound the polytope.
    Unbounded,
    /// A f = b has no solution at all.
    Inconsistent,
    /// A solver or factorisation failed (reported with its message).
    Failed,
}

/// One realization's result.
#[derive(Debug, Clone, Serialize)]
pub struct Realization {
    pub index: usize,
    pub seed: u64,
    pub balance_rows: usize,
    pub outcome: Outcome,
    /// The error message when not sampled.
    pub message: Option<String>,
    /// Number of forces pinned to zero (implicit equalities).
    pub implicit_zeros: usize,
    /// Dimension of the sampled polytope.
    pub dimension: usize,
    /// Rank of the balance block of this realization (from the null-space summary).
    pub balance_rank: usize,
    /// <f> over all forces (force units).
    pub mean_force: f64,
    /// Variance of x = f/<f> over all forces and samples.
    pub variance_x: f64,
    /// Fraction of forces pinned to zero (delta weight at x = 0).
    pub zero_fraction: f64,
    /// Fraction of force observations at x >= x_max (not binned).
    pub overflow_fraction: f64,
    /// Density of x per bin (continuous part).
    pub density: Vec<f64>,
    /// Observations per x bin (fractional after re-binning).
    pub counts: Vec<f64>,
}

impl Realization {
    fn failed(index: usize, seed: u64, balance_rows: usize, e: &FneError) -> Realization {
        let outcome = match e {
            FneError::Infeasible(_) => Outcome::Infeasible,
            FneError::Unbounded(_) => Outcome::Unbounded,
            FneError::Inconsistent(_) => Outcome::Inconsistent,
            _ => Outcome::Failed,
        };
        Realization {
            index,
            seed,
            balance_rows,
            outcome,
            message: Some(e.to_string()),
            implicit_zeros: 0,
            dimension: 0,
            balance_rank: 0,
            mean_force: f64::NAN,
            variance_x: f64::NAN,
            zero_fraction: f64::NAN,
            overflow_fraction: f64::NAN,
            density: Vec::new(),
            counts: Vec::new(),
        }
    }
}

/// Sample one realization. Errors that mean "this matrix has no ensemble" (infeasible,
/// unbounded, inconsistent, solver failures) are returned inside the [`Realization`]; only
/// setting errors are returned as `Err`.
pub fn run_realization(
    t: &Template,
    spec: &EnsembleSpec,
    settings: &RandomSettings,
    index: usize,
) -> Result<Realization> {
    let seed = realization_seed(settings.seed, index);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let net = random_network(t, spec, &mut rng)?;
    let balance_rows = net.balance.n_rows();
    let s = SampleSettings {
        seed,
        n_bins: settings.fine_bins,
        ..settings.sample.clone()
    };
    let (setup, run, res) = match run::sample(net, &s) {
        Ok(x) => x,
        Err(e @ FneError::Setting { .. }) => return Err(e),
        Err(e) => return Ok(Realization::failed(index, seed, balance_rows, &e)),
    };
    let all = res
        .classes
        .iter()
        .find(|c| c.name == "all")
        .ok_or_else(|| FneError::setting("classes", "no class 'all'"))?;
    let n = setup.network.n_forces();
    let samples: u64 = run.observations.iter().map(|o| o.samples).sum();
    let n_obs = samples as f64 * n as f64;
    let pinned = setup.network.pins.len();
    let mean = all.mean;
    let nb = settings.binning.n_bins;
    let w = settings.binning.width();
    let mut counts = vec![0.0; nb];
    let mut binned = 0.0;
    for (k, b) in all.bins.iter().enumerate() {
        let mut c = b.count as f64;
        if k == 0 {
            // pinned forces are exactly zero in every sample: a delta at x = 0
            c -= (pinned as u64 * samples) as f64;
            if c < -0.5 {
                return Ok(Realization::failed(
                    index,
                    seed,
                    balance_rows,
                    &FneError::Numerical {
                        stage: "re-binning".into(),
                        detail: "fewer observations in the first bin than pinned forces".into(),
                    },
                ));
            }
            c = c.max(0.0);
        }
        if c == 0.0 {
            continue;
        }
        let (lo, hi) = (b.lo / mean, b.hi / mean);
        let span = hi - lo;
        let first = (lo / w).floor() as usize;
        let mut j = first;
        while j < nb {
            let (blo, bhi) = (j as f64 * w, (j + 1) as f64 * w);
            if blo >= hi {
                break;
            }
            let overlap = (bhi.min(hi) - blo.max(lo)).max(0.0);
            let add = c * overlap / span;
            counts[j] += add;
            binned += add;
            j += 1;
        }
    }
    let zero_fraction = pinned as f64 / n as f64;
    let overflow_fraction = 1.0 - zero_fraction - binned / n_obs;
    let density = counts.iter().map(|c| c / (n_obs * w)).collect();
    Ok(Realization {
        index,
        seed,
        balance_rows,
        outcome: Outcome::Sampled,
        message: None,
        implicit_zeros: setup.implicit_zeros.len(),
        dimension: setup.nullspace.dimension,
        balance_rank: setup.nullspace.balance_rank,
        mean_force: mean,
        variance_x: all.variance / (mean * mean),
        zero_fraction,
        overflow_fraction: overflow_fraction.max(0.0),
        density,
        counts,
    })
}

/// A value with its standard error.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Estimate {
    pub value: f64,
    pub se: f64,
}

/// Counts of outcomes over the realizations of an ensemble.
#[derive(Debug, Clone, Default, Serialize)]
pub struct OutcomeCounts {
    pub realizations: usize,
    pub sampled: usize,
    /// Sampled realizations that had implicit zeros (sampled on their face, included in P(x)).
    pub sampled_with_implicit_zeros: usize,
    pub infeasible: usize,
    pub unbounded: usize,
    pub inconsistent: usize,
    pub failed: usize,
}

/// Shape quantities of an ensemble's P(x), each with a realization-to-realization error.
#[derive(Debug, Clone, Serialize)]
pub struct Shape {
    /// P(0): intercept of the least-squares line through the first 3 bins.
    pub p0: Estimate,
    /// dP/dx at 0: slope of that line.
    pub slope0: Estimate,
    /// Var(x), mean over realizations.
    pub variance: Estimate,
    /// Delta weight at x = 0 (pinned forces), mean over realizations.
    pub zero_fraction: Estimate,
    /// Tail fit ln P = c0 + c1 x + c2 x^2 over the tail bins: (c1, c2), and the bins used.
    pub tail_c1: Estimate,
    pub tail_c2: Estimate,
    pub tail_bins: Vec<usize>,
}

/// The aggregate of an ensemble.
#[derive(Debug, Clone, Serialize)]
pub struct EnsembleResult {
    pub label: String,
    pub spec: EnsembleSpec,
    pub counts: OutcomeCounts,
    /// Mean density over sampled realizations and its standard error (realization spread).
    pub density: Vec<f64>,
    pub density_se: Vec<f64>,
    /// Observations per bin pooled over realizations.
    pub pooled_counts: Vec<f64>,
    /// Shape quantities (None without sampled realizations).
    pub shape: Option<Shape>,
    pub realizations: Vec<Realization>,
}

impl EnsembleResult {
    /// Sampled realizations.
    pub fn sampled(&self) -> Vec<&Realization> {
        self.realizations
            .iter()
            .filter(|r| r.outcome == Outcome::Sampled)
            .collect()
    }
}

/// Run all realizations of an ensemble (in parallel; collected in order).
pub fn run_ensemble(
    t: &Template,
    spec: &EnsembleSpec,
    settings: &RandomSettings,
) -> Result<EnsembleResult> {
    settings.validate()?;
    let realizations = (0..settings.realizations)
        .into_par_iter()
        .map(|r| run_realization(t, spec, settings, r))
        .collect::<Result<Vec<_>>>()?;
    Ok(aggregate(spec, realizations, settings))
}

fn mean_se(v: &[f64]) -> Estimate {
    let m = v.len() as f64;
    let mu = v.iter().sum::<f64>() / m;
    let se = if v.len() < 2 {
        f64::NAN
    } else {
        (v.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (m - 1.0) / m).sqrt()
    };
    Estimate { value: mu, se }
}

/// Aggregate realizations: mean density and realization-to-realization errors.
pub fn aggregate(
    spec: &EnsembleSpec,
    realizations: Vec<Realization>,
    settings: &RandomSettings,
) -> EnsembleResult {
    let nb = settings.binning.n_bins;
    let mut counts = OutcomeCounts {
        realizations: realizations.len(),
        ..Default::default()
    };
    for r in &realizations {
        match r.outcome {
            Outcome::Sampled => {
                counts.sampled += 1;
                if r.implicit_zeros > 0 {
                    counts.sampled_with_implicit_zeros += 1;
                }
            }
            Outcome::Infeasible => counts.infeasible += 1,
            Outcome::Unbounded => counts.unbounded += 1,
            Outcome::Inconsistent => counts.inconsistent += 1,
            Outcome::Failed => counts.failed += 1,
        }
    }
    let used: Vec<&Realization> = realizations
        .iter()
        .filter(|r| r.outcome == Outcome::Sampled)
        .collect();
    let mut density = vec![f64::NAN; nb];
    let mut density_se = vec![f64::NAN; nb];
    let mut pooled = vec![0.0; nb];
    let mut shape = None;
    if !used.is_empty() {
        for b in 0..nb {
            let e = mean_se(&used.iter().map(|r| r.density[b]).collect::<Vec<_>>());
            density[b] = e.value;
            density_se[b] = e.se;
            pooled[b] = used.iter().map(|r| r.counts[b]).sum();
        }
        shape = Some(shape_of(&used, &pooled, settings));
    }
    EnsembleResult {
        label: spec.label(),
        spec: *spec,
        counts,
        density,
        density_se,
        pooled_counts: pooled,
        shape,
        realizations,
    }
}

/// Mean density over a set of realizations.
fn mean_density(rs: &[&Realization], nb: usize) -> (Vec<f64>, f64) {
    let m = rs.len() as f64;
    let d = (0..nb)
        .map(|b| rs.iter().map(|r| r.density[b]).sum::<f64>() / m)
        .collect();
    let z = rs.iter().map(|r| r.zero_fraction).sum::<f64>() / m;
    (d, z)
}

/// Delete-one jackknife of a statistic of the mean density (value from all realizations).
fn jackknife(rs: &[&Realization], nb: usize, stat: impl Fn(&[f64], f64) -> f64) -> Estimate {
    let (d, z) = mean_density(rs, nb);
    let value = stat(&d, z);
    let r = rs.len();
    if r < 2 {
        return Estimate {
            value,
            se: f64::NAN,
        };
    }
    let loo: Vec<f64> = (0..r)
        .map(|i| {
            let others: Vec<&Realization> = rs
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(_, x)| *x)
                .collect();
            let (d, z) = mean_density(&others, nb);
            stat(&d, z)
        })
        .collect();
    let m = loo.iter().sum::<f64>() / r as f64;
    let se =
        ((r as f64 - 1.0) / r as f64 * loo.iter().map(|x| (x - m).powi(2)).sum::<f64>()).sqrt();
    Estimate { value, se }
}

/// Least-squares line through the first 3 bins: (intercept, slope).
pub fn line_at_zero(d: &[f64], b: &XBinning) -> (f64, f64) {
    let xs: Vec<f64> = (0..3).map(|k| b.centre(k)).collect();
    let xm = xs.iter().sum::<f64>() / 3.0;
    let ym = d[..3].iter().sum::<f64>() / 3.0;
    let sxy: f64 = xs
        .iter()
        .zip(&d[..3])
        .map(|(x, y)| (x - xm) * (y - ym))
        .sum();
    let sxx: f64 = xs.iter().map(|x| (x - xm).powi(2)).sum();
    let slope = sxy / sxx;
    (ym - slope * xm, slope)
}

/// Least-squares fit ln d = c0 + c1 x + c2 x^2 over `bins`: (c0, c1, c2); NaN with fewer than 4
/// bins or a non-positive density.
pub fn tail_fit(d: &[f64], bins: &[usize], b: &XBinning) -> [f64; 3] {
    if bins.len() < 4 || bins.iter().any(|&k| !(d[k] > 0.0)) {
        return [f64::NAN; 3];
    }
    // normal equations in the centred variable for conditioning
    let xs: Vec<f64> = bins.iter().map(|&k| b.centre(k)).collect();
    let ys: Vec<f64> = bins.iter().map(|&k| d[k].ln()).collect();
    let x0 = xs.iter().sum::<f64>() / xs.len() as f64;
    let mut m = [[0.0f64; 3]; 3];
    let mut r = [0.0f64; 3];
    for (x, y) in xs.iter().zip(&ys) {
        let t = x - x0;
        let phi = [1.0, t, t * t];
        for i in 0..3 {
            r[i] += phi[i] * y;
            for j in 0..3 {
                m[i][j] += phi[i] * phi[j];
            }
        }
    }
    let Some(c) = solve3(m, r) else {
        return [f64::NAN; 3];
    };
    // back to powers of x: c0 + c1 (x - x0) + c2 (x - x0)^2
    [
        c[0] - c[1] * x0 + c[2] * x0 * x0,
        c[1] - 2.0 * c[2] * x0,
        c[2],
    ]
}

fn solve3(mut m: [[f64; 3]; 3], mut r: [f64; 3]) -> Option<[f64; 3]> {
    for col in 0..3 {
        let piv = (col..3).max_by(|&a, &b| m[a][col].abs().total_cmp(&m[b][col].abs()))?;
        if m[piv][col].abs() < 1e-300 {
            return None;
        }
        m.swap(col, piv);
        r.swap(col, piv);
        for row in 0..3 {
            if row != col {
                let f = m[row][col] / m[col][col];
                for k in 0..3 {
                    m[row][k] -= f * m[col][k];
                }
                r[row] -= f * r[col];
            }
        }
    }
    Some([r[0] / m[0][0], r[1] / m[1][1], r[2] / m[2][2]])
}

/// Tail bins: centre >= tail_from, at least 25 pooled observations and a non-zero count in at
/// least 2 realizations (so every delete-one mean is positive).
fn tail_bins(rs: &[&Realization], pooled: &[f64], s: &RandomSettings) -> Vec<usize> {
    (0..s.binning.n_bins)
        .filter(|&k| {
            s.binning.centre(k) >= s.tail_from
                && pooled[k] >= 25.0
                && rs.iter().filter(|r| r.counts[k] > 0.0).count() >= 2.min(rs.len())
        })
        .collect()
}

fn shape_of(rs: &[&Realization], pooled: &[f64], s: &RandomSettings) -> Shape {
    let nb = s.binning.n_bins;
    let b = s.binning;
    let tb = tail_bins(rs, pooled, s);
    Shape {
        p0: jackknife(rs, nb, |d, _| line_at_zero(d, &b).0),
        slope0: jackknife(rs, nb, |d, _| line_at_zero(d, &b).1),
        variance: mean_se(&rs.iter().map(|r| r.variance_x).collect::<Vec<_>>()),
        zero_fraction: mean_se(&rs.iter().map(|r| r.zero_fraction).collect::<Vec<_>>()),
        tail_c1: jackknife(rs, nb, |d, _| tail_fit(d, &tb, &b)[1]),
        tail_c2: jackknife(rs, nb, |d, _| tail_fit(d, &tb, &b)[2]),
        tail_bins: tb,
    }
}

/// CDF at the bin edges 0..=n_bins (the delta at 0 included from edge 0 on).
fn cdf(d: &[f64], z: f64, w: f64) -> Vec<f64> {
    let mut c = Vec::with_capacity(d.len() + 1);
    let mut acc = z;
    c.push(acc);
    for x in d {
        acc += x * w;
        c.push(acc);
    }
    c
}

/// KS distance between two binned laws (largest CDF difference at the bin edges).
pub fn ks_distance(a: &[f64], za: f64, b: &[f64], zb: f64, w: f64) -> f64 {
    cdf(a, za, w)
        .iter()
        .zip(cdf(b, zb, w))
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// L1 distance: sum |a - b| w + |za - zb|.
pub fn l1_distance(a: &[f64], za: f64, b: &[f64], zb: f64, w: f64) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs() * w).sum::<f64>() + (za - zb).abs()
}

/// An ensemble compared with the packing.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub label: String,
    pub counts: OutcomeCounts,
    pub infeasible_fraction: f64,
    pub unbounded_fraction: f64,
    pub failed_fraction: f64,
    /// Fraction of all realizations sampled with implicit zeros.
    pub implicit_zero_fraction: f64,
    /// KS and L1 distance to the packing's P(x); errors by delete-one jackknife over both
    /// ensembles' realizations, added in quadrature.
    pub ks: Option<Estimate>,
    pub l1: Option<Estimate>,
    /// For the packing itself: KS and L1 between the first and second half of its
    /// realizations, a rough scale of the noise in the distances.
    pub ks_split_half: Option<f64>,
    pub l1_split_half: Option<f64>,
    pub shape: Option<Shape>,
}

/// Compare an ensemble with the reference (the packing).
pub fn compare(
    reference: &EnsembleResult,
    other: &EnsembleResult,
    s: &RandomSettings,
) -> Comparison {
    let nb = s.binning.n_bins;
    let w = s.binning.width();
    let rr = reference.sampled();
    let ro = other.sampled();
    let tot = other.counts.realizations.max(1) as f64;
    let (mut ks, mut l1, mut ks_h, mut l1_h) = (None, None, None, None);
    if !rr.is_empty() && !ro.is_empty() {
        let (dr, zr) = mean_density(&rr, nb);
        let (d_o, zo) = mean_density(&ro, nb);
        let dist = |f: fn(&[f64], f64, &[f64], f64, f64) -> f64| -> Estimate {
            let a = jackknife(&ro, nb, |d, z| f(d, z, &dr, zr, w));
            let b = jackknife(&rr, nb, |d, z| f(&d_o, zo, d, z, w));
            let se = if ro.len() < 2 {
                b.se
            } else if rr.len() < 2 {
                a.se
            } else {
                (a.se * a.se + b.se * b.se).sqrt()
            };
            Estimate { value: a.value, se }
        };
        ks = Some(dist(ks_distance));
        l1 = Some(dist(l1_distance));
        if other.spec.kind == RandomKind::Packing && ro.len() >= 2 {
            let h = ro.len() / 2;
            let (d1, z1) = mean_density(&ro[..h], nb);
            let (d2, z2) = mean_density(&ro[h..], nb);
            ks_h = Some(ks_distance(&d1, z1, &d2, z2, w));
            l1_h = Some(l1_distance(&d1, z1, &d2, z2, w));
        }
    }
    Comparison {
        label: other.label.clone(),
        counts: other.counts.clone(),
        infeasible_fraction: other.counts.infeasible as f64 / tot,
        unbounded_fraction: other.counts.unbounded as f64 / tot,
        failed_fraction: (other.counts.failed + other.counts.inconsistent) as f64 / tot,
        implicit_zero_fraction: other.counts.sampled_with_implicit_zeros as f64 / tot,
        ks,
        l1,
        ks_split_half: ks_h,
        l1_split_half: l1_h,
        shape: other.shape.clone(),
    }
}

/// The ensembles for a list of kinds and entry laws: the packing first, then each kind (sparse
/// and dense once per entry law).
pub fn ensembles(
    kinds: &[RandomKind],
    laws: &[EntryLaw],
    stress_rows: StressRowsMode,
) -> Vec<EnsembleSpec> {
    let mut v = vec![EnsembleSpec {
        kind: RandomKind::Packing,
        entries: None,
        stress_rows: StressRowsMode::Keep,
    }];
    for &k in kinds {
        if k == RandomKind::Packing {
            continue;
        }
        if k.uses_entries() {
            for &e in laws {
                v.push(EnsembleSpec {
                    kind: k,
                    entries: Some(e),
                    stress_rows: StressRowsMode::Keep,
                });
            }
        } else {
            v.push(EnsembleSpec {
                kind: k,
                entries: None,
                stress_rows: if k == RandomKind::Directions {
                    stress_rows
                } else {
                    StressRowsMode::Keep
                },
            });
        }
    }
    v
}

/// CSV of the aggregated histograms: `ensemble, bin, x_lo, x_hi, density, density_se,
/// pooled_count, realizations_sampled, realizations`.
pub fn histograms_csv(results: &[EnsembleResult], b: &XBinning) -> Result<Vec<u8>> {
    let e = |e: csv::Error| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "ensemble",
        "bin",
        "x_lo",
        "x_hi",
        "density",
        "density_se",
        "pooled_count",
        "realizations_sampled",
        "realizations",
    ])
    .map_err(e)?;
    for r in results {
        for k in 0..b.n_bins {
            w.write_record([
                r.label.clone(),
                k.to_string(),
                format!("{:.6}", k as f64 * b.width()),
                format!("{:.6}", (k + 1) as f64 * b.width()),
                format!("{:.10e}", r.density[k]),
                format!("{:.10e}", r.density_se[k]),
                format!("{:.3}", r.pooled_counts[k]),
                r.counts.sampled.to_string(),
                r.counts.realizations.to_string(),
            ])
            .map_err(e)?;
        }
    }
    w.into_inner().map_err(|e| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    })
}

/// CSV of every realization's outcome: `ensemble, index, seed, outcome, balance_rows,
/// balance_rank, dimension, implicit_zeros, mean_force, variance_x, message`.
pub fn realizations_csv(results: &[EnsembleResult]) -> Result<Vec<u8>> {
    let e = |e: csv::Error| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "ensemble",
        "index",
        "seed",
        "outcome",
        "balance_rows",
        "balance_rank",
        "dimension",
        "implicit_zeros",
        "mean_force",
        "variance_x",
        "message",
    ])
    .map_err(e)?;
    for r in results {
        for x in &r.realizations {
            let outcome = serde_json::to_value(x.outcome)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default();
            w.write_record([
                r.label.clone(),
                x.index.to_string(),
                x.seed.to_string(),
                outcome,
                x.balance_rows.to_string(),
                x.balance_rank.to_string(),
                x.dimension.to_string(),
                x.implicit_zeros.to_string(),
                format!("{:.10e}", x.mean_force),
                format!("{:.10e}", x.variance_x),
                x.message.clone().unwrap_or_default(),
            ])
            .map_err(e)?;
        }
    }
    w.into_inner().map_err(|e| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tail_fit_recovers_a_gaussian_times_exponential() {
        let b = XBinning::default();
        let d: Vec<f64> = (0..b.n_bins)
            .map(|k| (0.3 - 1.7 * b.centre(k) - 0.2 * b.centre(k).powi(2)).exp())
            .collect();
        let bins: Vec<usize> = (15..60).collect();
        let c = tail_fit(&d, &bins, &b);
        assert!(
            (c[0] - 0.3).abs() < 1e-9 && (c[1] + 1.7).abs() < 1e-9 && (c[2] + 0.2).abs() < 1e-9,
            "{c:?}"
        );
    }

    #[test]
    fn line_and_distances() {
        let b = XBinning::default();
        let d: Vec<f64> = (0..b.n_bins).map(|k| 2.0 - 3.0 * b.centre(k)).collect();
        let (p0, s) = line_at_zero(&d, &b);
        assert!((p0 - 2.0).abs() < 1e-12 && (s + 3.0).abs() < 1e-12);
        let a = vec![1.0 / 6.0; 60];
        let mut c = a.clone();
        c[0] += 0.5;
        c[59] -= 0.5;
        // CDFs differ by 0.05 from edge 1 to edge 59; L1 = 2 * 0.5 * 0.1
        assert!((ks_distance(&a, 0.0, &c, 0.0, 0.1) - 0.05).abs() < 1e-12);
        assert!((l1_distance(&a, 0.0, &c, 0.0, 0.1) - 0.1).abs() < 1e-12);
        // a delta at 0 counts in both
        assert!((ks_distance(&a, 0.2, &a, 0.0, 0.1) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn seeds_differ_per_realization() {
        let s: Vec<u64> = (0..100).map(|r| realization_seed(1, r)).collect();
        let mut t = s.clone();
        t.sort_unstable();
        t.dedup();
        assert_eq!(t.len(), 100);
        assert_ne!(realization_seed(1, 0), realization_seed(2, 0));
    }
}
