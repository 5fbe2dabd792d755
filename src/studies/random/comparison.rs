//! An ensemble compared with the packing: KS and L1 distances of P(x) with jackknife errors,
//! outcome fractions and shape.

use super::ensemble::{jackknife, mean_density};
use super::{EnsembleResult, Estimate, OutcomeCounts, RandomKind, RandomSettings, Shape};
use serde::Serialize;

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
    /// The ensemble's label.
    pub label: String,
    /// What became of its realizations.
    pub counts: OutcomeCounts,
    /// Fraction of all realizations without a repulsive network.
    pub infeasible_fraction: f64,
    /// Fraction of all realizations with an unbounded polytope.
    pub unbounded_fraction: f64,
    /// Fraction of all realizations that failed or were inconsistent.
    pub failed_fraction: f64,
    /// Fraction of all realizations sampled with implicit zeros.
    pub implicit_zero_fraction: f64,
    /// KS distance to the packing's P(x); error by delete-one jackknife over both ensembles'
    /// realizations, added in quadrature (None without sampled realizations).
    pub ks: Option<Estimate>,
    /// L1 distance to the packing's P(x), with its error as for `ks`.
    pub l1: Option<Estimate>,
    /// For the packing itself: KS between the first and second half of its realizations, a
    /// rough scale of the noise in the distances.
    pub ks_split_half: Option<f64>,
    /// For the packing itself: L1 between the two halves, as `ks_split_half`.
    pub l1_split_half: Option<f64>,
    /// The ensemble's shape quantities.
    pub shape: Option<Shape>,
}

/// Compare an ensemble with the reference (the packing), both aggregated with `s`.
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
