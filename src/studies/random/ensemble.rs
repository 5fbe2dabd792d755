//! An ensemble of realizations: the mean P(x) with realization-to-realization errors, its
//! shape (P(0), slope, variance, tail fit by delete-one jackknife), and a whole study.

use super::{
    compare, run_realization, Comparison, EnsembleSpec, Outcome, RandomSettings, Realization,
    Template, XBinning,
};
use crate::error::Result;
use rayon::prelude::*;
use serde::Serialize;

/// A value with its standard error.
#[derive(Debug, Clone, Copy, Serialize, PartialEq)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error (NaN where it cannot be estimated, e.g. from one realization).
    pub se: f64,
}

/// Counts of outcomes over the realizations of an ensemble.
#[derive(Debug, Clone, Default, Serialize)]
pub struct OutcomeCounts {
    /// All realizations of the ensemble.
    pub realizations: usize,
    /// Realizations sampled ([`Outcome::Sampled`]).
    pub sampled: usize,
    /// Sampled realizations that had implicit zeros (sampled on their face, included in P(x)).
    pub sampled_with_implicit_zeros: usize,
    /// Realizations without a repulsive network ([`Outcome::Infeasible`]).
    pub infeasible: usize,
    /// Realizations whose scale rows do not bound the polytope ([`Outcome::Unbounded`]).
    pub unbounded: usize,
    /// Realizations where A f = b has no solution ([`Outcome::Inconsistent`]).
    pub inconsistent: usize,
    /// Realizations where a solver or factorisation failed ([`Outcome::Failed`]).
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
    /// c1 of the tail fit ln P = c0 + c1 x + c2 x^2 over the tail bins ([`tail_fit`]).
    pub tail_c1: Estimate,
    /// c2 of that tail fit.
    pub tail_c2: Estimate,
    /// The x bins of the tail fit.
    pub tail_bins: Vec<usize>,
}

/// The aggregate of an ensemble.
#[derive(Debug, Clone, Serialize)]
pub struct EnsembleResult {
    /// The ensemble's label ([`EnsembleSpec::label`]).
    pub label: String,
    /// The ensemble.
    pub spec: EnsembleSpec,
    /// What became of its realizations.
    pub counts: OutcomeCounts,
    /// Mean density of x per bin over sampled realizations (NaN without any).
    pub density: Vec<f64>,
    /// Standard error of `density` from the realization spread.
    pub density_se: Vec<f64>,
    /// Observations per bin pooled over realizations.
    pub pooled_counts: Vec<f64>,
    /// Shape quantities (None without sampled realizations).
    pub shape: Option<Shape>,
    /// Every realization, in order.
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

/// Run all realizations of an ensemble (in parallel; collected in order). Errors: invalid
/// settings ([`RandomSettings::validate`]) and setting errors of a realization.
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

/// Aggregate realizations (from [`run_realization`] with the same `settings`): mean density
/// and realization-to-realization errors, outcome counts and shape.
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
pub(super) fn mean_density(rs: &[&Realization], nb: usize) -> (Vec<f64>, f64) {
    let m = rs.len() as f64;
    let d = (0..nb)
        .map(|b| rs.iter().map(|r| r.density[b]).sum::<f64>() / m)
        .collect();
    let z = rs.iter().map(|r| r.zero_fraction).sum::<f64>() / m;
    (d, z)
}

/// Delete-one jackknife of a statistic of the mean density (value from all realizations).
pub(super) fn jackknife(
    rs: &[&Realization],
    nb: usize,
    stat: impl Fn(&[f64], f64) -> f64,
) -> Estimate {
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

/// Least-squares line through the first 3 bins of the density `d` on `b`: (intercept, slope);
/// NaN with fewer than 3 bins.
pub fn line_at_zero(d: &[f64], b: &XBinning) -> (f64, f64) {
    if d.len() < 3 {
        return (f64::NAN, f64::NAN);
    }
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

/// Least-squares fit ln d = c0 + c1 x + c2 x^2 over `bins` of the density `d` on `b`:
/// (c0, c1, c2); NaN with fewer than 4 bins, a bin outside `d` or a non-positive density.
pub fn tail_fit(d: &[f64], bins: &[usize], b: &XBinning) -> [f64; 3] {
    if bins.len() < 4
        || bins
            .iter()
            .any(|&k| d.get(k).is_none_or(|&x| x.is_nan() || x <= 0.0))
    {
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
                let pivot = m[col];
                for (x, p) in m[row].iter_mut().zip(pivot) {
                    *x -= f * p;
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

/// A random-matrix study: every ensemble's result and its comparison with the packing.
#[derive(Debug, Clone, Serialize)]
pub struct RandomStudy {
    /// The ensembles' results in the order of their specs (the packing's first).
    pub results: Vec<EnsembleResult>,
    /// Each result compared with the first ([`compare`]).
    pub comparisons: Vec<Comparison>,
    /// Wall-clock seconds each ensemble took, in the same order.
    pub seconds: Vec<f64>,
}

/// Run a study: every ensemble of `specs` in order ([`run_ensemble`]; `specs[0]` should be the
/// packing, as [`ensembles`](super::ensembles) puts it), then compare each with the first.
/// `starting` is called before each ensemble (for progress).
pub fn run_study(
    t: &Template,
    specs: &[EnsembleSpec],
    settings: &RandomSettings,
    mut starting: impl FnMut(&EnsembleSpec),
) -> Result<RandomStudy> {
    settings.validate()?;
    let mut results = Vec::with_capacity(specs.len());
    let mut seconds = Vec::with_capacity(specs.len());
    for spec in specs {
        let started = std::time::Instant::now();
        starting(spec);
        results.push(run_ensemble(t, spec, settings)?);
        seconds.push(started.elapsed().as_secs_f64());
    }
    let comparisons = results
        .iter()
        .map(|r| compare(&results[0], r, settings))
        .collect();
    Ok(RandomStudy {
        results,
        comparisons,
        seconds,
    })
}
