//! Errors of functions of the stitched curve with every correlation kept: the full
//! covariance of the bins, propagated from the windows' independent batch-means errors.
//!
//! ln P of a bin of window w is a sum of independent pieces, one per window k <= w: for
//! k < w the link ln F_k(above_k) - ln F_k(below_k) (ln F: ln of a window's fraction of
//! samples in a stretch), for k = w ln F_w(bin) - ln F_w(below_w). A linear function
//! `sum_i g_i ln P_i` of the bins (the fit's alpha and ln c, to first order) is therefore a sum
//! over windows of one linear combination of ln fractions each, and its variance is the sum of
//! those combinations' variances: batch means over the window's batches (all chains'), at least
//! the multinomial variance of independent samples, as for a single bin
//! ([`combination_variance`](crate::studies::scan::histogram::combination_variance)). Unlike
//! the bins' covariance model of the fit ([`super::TailCurve::bin_covariance`]), this keeps the
//! covariance of bins of one window (their fractions come from the same chains) and of a bin
//! with the stretch that stitches its window (a bin inside it does not move with that
//! window's offset).

use std::ops::Range;

/// A linear combination `sum_j c_j ln F(r_j)` of a window's ln fractions: `(r_j, c_j)`.
pub(super) type Terms = Vec<(Range<usize>, f64)>;

/// One window's part of the stitched curve: its histogram on elementary bins and the ln
/// fraction terms by which it enters the bins.
#[derive(Debug, Clone)]
pub(super) struct WindowTerms {
    /// Samples per elementary bin (all chains).
    pub counts: Vec<u64>,
    /// The same per batch (all chains' batches, `batches_per_chain` per chain in turn).
    pub batch_counts: Vec<Vec<u64>>,
    /// Batches of one chain in `batch_counts`.
    pub batches_per_chain: usize,
    /// Per chain, the chain of window 0 its start descends from (window 0: itself).
    pub roots: Vec<usize>,
    /// Per curve bin the window owns: (index in the curve's bins, terms `(range, coefficient)`).
    pub own: Vec<(usize, Terms)>,
    /// The terms by which it enters every bin of the windows above (ln F(above) - ln F(below)).
    pub link: Terms,
}

/// Variance of `sum_i g[i] ln P_i` over the bins i of a curve whose windows are `windows`
/// (lowest first, each owning bins of increasing index): per window, the variance of its
/// linearised combination, batch means but at least multinomial; windows independent.
pub(super) fn linear_variance(windows: &[WindowTerms], g: &[f64]) -> f64 {
    windows
        .iter()
        .zip(combinations(windows, g))
        .map(|(w, terms)| window_variance(w, &terms))
        .sum()
}

/// Per window, the terms `(range, coefficient)` of its part of `sum_i g[i] ln P_i`: its own
/// bins' terms weighted by their g, and its link weighted by the sum of g over the bins of
/// the windows above.
fn combinations<'a>(windows: &'a [WindowTerms], g: &[f64]) -> Vec<Vec<(&'a Range<usize>, f64)>> {
    let per_window: Vec<f64> = windows
        .iter()
        .map(|w| w.own.iter().map(|(i, _)| g[*i]).sum())
        .collect();
    let mut above = vec![0.0; windows.len()];
    for k in (0..windows.len().saturating_sub(1)).rev() {
        above[k] = above[k + 1] + per_window[k + 1];
    }
    windows
        .iter()
        .zip(&above)
        .map(|(w, &up)| {
            let mut terms: Vec<(&Range<usize>, f64)> = Vec::new();
            for (i, t) in &w.own {
                if g[*i] != 0.0 {
                    terms.extend(t.iter().map(|(r, c)| (r, c * g[*i])));
                }
            }
            if up != 0.0 {
                terms.extend(w.link.iter().map(|(r, c)| (r, c * up)));
            }
            terms
        })
        .collect()
}

/// Variance of `sum_i g[i] ln P_i` from the lineages of chains: every chain of window 0 and
/// the chains started from its states in the windows above, down the ladder, form one unit;
/// each chain's deviation of its own linearised combination from the window's, weighted by its
/// share of the window's samples, is summed per unit, and the variance is G / (G - 1) times
/// the sum of the squared sums (G units). This keeps correlations that a chain's state carries
/// from one window into the next.
pub(super) fn lineage_variance(windows: &[WindowTerms], g: &[f64]) -> f64 {
    let units = windows.first().map_or(0, |w| w.roots.len());
    let mut sum = vec![0.0; units];
    for (w, terms) in windows.iter().zip(combinations(windows, g)) {
        if terms.is_empty() {
            continue;
        }
        let total = w.counts.iter().sum::<u64>() as f64;
        let u = weights_of(w, &terms, total);
        let pooled = w
            .counts
            .iter()
            .zip(&u)
            .map(|(&n, ue)| n as f64 * ue)
            .sum::<f64>()
            / total;
        for (c, chunk) in w
            .batch_counts
            .chunks(w.batches_per_chain.max(1))
            .enumerate()
        {
            let n_c: u64 = chunk.iter().flatten().sum();
            if n_c == 0 {
                continue;
            }
            let y: f64 = (0..w.counts.len())
                .map(|e| chunk.iter().map(|b| b[e]).sum::<u64>() as f64 * u[e])
                .sum::<f64>()
                / n_c as f64;
            sum[w.roots[c]] += n_c as f64 / total * (y - pooled);
        }
    }
    if units < 2 {
        return f64::NAN;
    }
    let gu = units as f64;
    gu / (gu - 1.0) * sum.iter().map(|x| x * x).sum::<f64>()
}

/// u_e = sum over the terms holding elementary bin e of c_j / F(r_j).
fn weights_of(w: &WindowTerms, terms: &[(&Range<usize>, f64)], total: f64) -> Vec<f64> {
    let mut u = vec![0.0; w.counts.len()];
    for (r, c) in terms {
        let p = w.counts[(*r).clone()].iter().sum::<u64>() as f64 / total;
        if p > 0.0 {
            for e in (*r).clone() {
                u[e] += c / p;
            }
        }
    }
    u
}

/// Variance of `sum_j c_j ln F(r_j)` of one window: with u_e = sum over the terms holding
/// elementary bin e of c_j / F(r_j), the combination is sum_e u_e f(e) to first order (f the
/// fractions); batch means of that over the batches, at least the multinomial
/// `(sum_e F(e) u_e^2 - (sum_e F(e) u_e)^2) / N`. Terms over empty stretches are left out (the
/// curve has no bin there).
fn window_variance(w: &WindowTerms, terms: &[(&Range<usize>, f64)]) -> f64 {
    if terms.is_empty() {
        return 0.0;
    }
    let total = w.counts.iter().sum::<u64>() as f64;
    let u = weights_of(w, terms, total);
    let ys: Vec<f64> = w
        .batch_counts
        .iter()
        .filter_map(|bc| {
            let t = bc.iter().sum::<u64>() as f64;
            (t > 0.0).then(|| bc.iter().zip(&u).map(|(&n, ue)| n as f64 * ue).sum::<f64>() / t)
        })
        .collect();
    let m = ys.len() as f64;
    let mu = ys.iter().sum::<f64>() / m;
    let batch = ys.iter().map(|y| (y - mu).powi(2)).sum::<f64>() / (m - 1.0).max(1.0) / m;
    let (mut s1, mut s2) = (0.0, 0.0);
    for (&n, ue) in w.counts.iter().zip(&u) {
        let p = n as f64 / total;
        s1 += p * ue;
        s2 += p * ue * ue;
    }
    batch.max((s2 - s1 * s1) / total)
}
