//! Stitching a ladder of windows into ln P(f/<f>) with standard errors.

use super::errors::WindowTerms;
use super::ladder::{Ladder, TailWindow};
use super::{TailFit, TailSettings, MIN_BIN_COUNTS};
use crate::error::{FneError, Result};
use crate::studies::scan::histogram::{
    combination_variance, histogram_of, ln_fraction, WindowHistogram,
};
use serde::Serialize;
use std::ops::Range;

/// One bin of a stitched tail.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TailBin {
    /// The window that owns the bin (its samples give it).
    pub window: usize,
    /// Lower edge, force units.
    pub f_lo: f64,
    /// Upper edge, force units.
    pub f_hi: f64,
    /// Bin centre over the class mean force, f/<f> (dimensionless).
    pub x: f64,
    /// ln of the density of f/<f> averaged over the bin: ln P(f) + ln <f>.
    pub ln_p: f64,
    /// Standard error of `ln_p`: every offset below the bin and its own fraction.
    pub ln_p_se: f64,
    /// Samples of the owning window in the bin.
    pub counts: u64,
}

/// The stitched tail of one force.
#[derive(Debug, Clone, Serialize)]
pub struct TailCurve {
    /// The force index.
    pub force: usize,
    /// Its exact maximum (LP), force units.
    pub f_max: f64,
    /// The class mean force <f> used for x = f/<f> (force units).
    pub mean_force: f64,
    /// The bins, increasing in f.
    pub bins: Vec<TailBin>,
    /// The windows as placed, lowest first.
    pub windows: Vec<TailWindow>,
    /// Whether the density fell below `down_to`.
    pub reached: bool,
    /// Whether the ladder ended at the end point f_max.
    pub end_point: bool,
    /// Lowest ln P(f/<f>) among bins with at least [`MIN_BIN_COUNTS`] counts.
    pub depth_ln_p: f64,
    /// x = f/<f> of that bin.
    pub depth_x: f64,
    /// The fit of ln(-ln P) against ln(f/<f>) (None where too few bins lie in its range).
    pub fit: Option<TailFit>,
    /// Per window k: the variance that a bin of window k shares with every bin of window k
    /// and above (the offsets below window k, and window k's own stitching fraction); the
    /// covariance of two bins is that of the lower one's window.
    #[serde(skip)]
    pub common_variance: Vec<f64>,
    /// Per window, its histogram and the terms by which it enters the bins: the full
    /// covariance of the bins ([`TailCurve::linear_se`]).
    #[serde(skip)]
    pub(super) window_terms: Vec<WindowTerms>,
}

/// A window's histogram on its elementary bins, with the ranges the stitching needs.
struct Elementary {
    hist: WindowHistogram,
    /// The stretch shared with the previous window (None for window 0).
    below: Option<Range<usize>>,
    /// The stretch shared with the next window (None for the last one).
    above: Option<Range<usize>>,
    /// The output bins: (lower edge, upper edge, elementary range).
    own: Vec<(f64, f64, Range<usize>)>,
}

fn position(edges: &[f64], x: f64) -> usize {
    edges.iter().position(|&e| e == x).unwrap_or(edges.len())
}

fn elementary(l: &Ladder, w: usize, s: &TailSettings) -> Elementary {
    let win = &l.windows[w];
    let next = l.windows.get(w + 1);
    let own_lo = win.lo;
    let own_hi = match next {
        Some(nx) => nx.lo,
        None => win.top + win.top.abs() * 1e-12 + f64::MIN_POSITIVE,
    };
    let nb = if w == 0 {
        4 * s.bins_per_window
    } else {
        s.bins_per_window
    };
    let mut own_edges: Vec<f64> = (0..=nb)
        .map(|j| own_lo + (own_hi - own_lo) * j as f64 / nb as f64)
        .collect();
    own_edges[nb] = own_hi;
    let mut edges = own_edges.clone();
    if w > 0 {
        edges.push(win.shared_hi);
    }
    if let Some(nx) = next {
        edges.push(nx.shared_hi);
    }
    edges.sort_by(f64::total_cmp);
    edges.dedup();
    let ne = edges.len();
    let bin_of = |v: f64| Some(edges.partition_point(|&e| e <= v).max(1) - 1);
    let hist = histogram_of(&l.chains[w], 0, 0, ne, &s.sample, bin_of);
    let below = (w > 0).then(|| 0..position(&edges, win.shared_hi));
    let above = next.map(|nx| position(&edges, nx.lo)..position(&edges, nx.shared_hi));
    let own = own_edges
        .windows(2)
        .map(|p| (p[0], p[1], position(&edges, p[0])..position(&edges, p[1])))
        .collect();
    Elementary {
        hist,
        below,
        above,
        own,
    }
}

/// Stitch ladder `l` into ln P(f/<f>) with x = f/`mean_force` (module docs of
/// [`crate::studies::tail`]).
pub(super) fn stitch(l: &Ladder, mean_force: f64, s: &TailSettings) -> Result<TailCurve> {
    let nw = l.windows.len();
    let el: Vec<Elementary> = (0..nw).map(|w| elementary(l, w, s)).collect();
    // offsets and the per-window link combinations: ln P_j(S_{j+1}) - ln P_j(S_j)
    let mut offset = vec![0.0f64; nw];
    let mut link_var = vec![0.0f64; nw];
    for w in 0..nw {
        let e = &el[w];
        let mut terms: Vec<(Range<usize>, f64)> = Vec::new();
        if let Some(a) = &e.above {
            terms.push((a.clone(), 1.0));
        }
        if let Some(b) = &e.below {
            terms.push((b.clone(), -1.0));
        }
        link_var[w] = combination_variance(&e.hist, &terms);
        if w + 1 < nw {
            let up = e.above.clone().unwrap_or(0..0);
            let dn = el[w + 1].below.clone().unwrap_or(0..0);
            let a = ln_fraction(&e.hist, up);
            let b = ln_fraction(&el[w + 1].hist, dn);
            let (Some((la, _)), Some((lb, _))) = (a, b) else {
                return Err(FneError::ScanWindows {
                    tau: l.windows[w + 1].lo,
                    problem: format!(
                        "tail windows {w} and {} of force {} share no sample",
                        w + 1,
                        l.force
                    ),
                });
            };
            offset[w + 1] = offset[w] + la - lb;
        }
    }
    let ln_mean = mean_force.ln();
    let mut bins = Vec::new();
    let mut common_variance = vec![0.0; nw];
    let mut below_var = 0.0; // sum of link variances of windows below
    let mut window_terms = Vec::with_capacity(nw);
    let mut roots: Vec<usize> = (0..s.sample.chains).collect();
    for (w, e) in el.iter().enumerate() {
        let mut own_terms = Vec::new();
        let own_stitch = match &e.below {
            Some(b) => combination_variance(&e.hist, &[(b.clone(), 1.0)]),
            None => 0.0,
        };
        common_variance[w] = below_var + own_stitch;
        for (lo, hi, r) in &e.own {
            let count: u64 = e.hist.counts[r.clone()].iter().sum();
            let Some((lf, _)) = ln_fraction(&e.hist, r.clone()) else {
                continue;
            };
            let mut terms = vec![(r.clone(), 1.0)];
            if let Some(b) = &e.below {
                terms.push((b.clone(), -1.0));
            }
            let var = below_var + combination_variance(&e.hist, &terms);
            own_terms.push((bins.len(), terms));
            bins.push(TailBin {
                window: w,
                f_lo: *lo,
                f_hi: *hi,
                x: 0.5 * (lo + hi) / mean_force,
                ln_p: offset[w] + lf - (hi - lo).ln() + ln_mean,
                ln_p_se: var.sqrt(),
                counts: count,
            });
        }
        below_var += link_var[w];
        let mut link = Vec::new();
        if let Some(a) = &e.above {
            link.push((a.clone(), 1.0));
        }
        if let Some(b) = &e.below {
            link.push((b.clone(), -1.0));
        }
        if w > 0 {
            roots = l.parents[w].iter().map(|&p| roots[p]).collect();
        }
        window_terms.push(WindowTerms {
            roots: roots.clone(),
            counts: e.hist.counts.clone(),
            batch_counts: e.hist.batch_counts.clone(),
            batches_per_chain: s.sample.n_batches,
            own: own_terms,
            link,
        });
    }
    let deepest = bins
        .iter()
        .filter(|b| b.counts >= MIN_BIN_COUNTS)
        .min_by(|a, b| a.ln_p.total_cmp(&b.ln_p));
    let (depth_ln_p, depth_x) = deepest.map_or((0.0, 0.0), |b| (b.ln_p, b.x));
    Ok(TailCurve {
        force: l.force,
        f_max: l.f_max,
        mean_force,
        bins,
        windows: l.windows.clone(),
        reached: l.reached,
        end_point: l.end_point,
        depth_ln_p,
        depth_x,
        fit: None,
        common_variance,
        window_terms,
    })
}

impl TailCurve {
    /// Standard error of the linear function `sum_i g[i] ln P_i` of the bins (g: one weight
    /// per bin of [`TailCurve::bins`]), with the full covariance of the bins propagated from
    /// the windows' independent batch-means errors (module `errors`); None where the curve
    /// carries no window histograms or `g` has the wrong length. For a unit vector it is
    /// the bin's `ln_p_se`.
    pub fn linear_se(&self, g: &[f64]) -> Option<f64> {
        if self.window_terms.is_empty() || g.len() != self.bins.len() {
            return None;
        }
        Some(super::errors::linear_variance(&self.window_terms, g).sqrt())
    }

    /// Standard error of `sum_i g[i] ln P_i` from the spread of the chains' lineages
    /// (module `errors`); None unless every window's chains descend from distinct chains of
    /// window 0 (and there are at least 2), or where `g` has the wrong length.
    pub fn lineage_se(&self, g: &[f64]) -> Option<f64> {
        if self.window_terms.is_empty() || g.len() != self.bins.len() {
            return None;
        }
        let apart = self.window_terms.iter().all(|w| {
            let mut r = w.roots.clone();
            r.sort_unstable();
            r.dedup();
            r.len() == w.roots.len() && r.len() >= 2
        });
        if !apart {
            return None;
        }
        Some(super::errors::lineage_variance(&self.window_terms, g).sqrt())
    }

    /// Covariance of ln P of bins `i` and `j`: the squared error on the diagonal, else the
    /// variance shared by the lower bin's window ([`TailCurve::common_variance`]).
    pub fn bin_covariance(&self, i: usize, j: usize) -> f64 {
        if i == j {
            let s = self.bins[i].ln_p_se;
            return s * s;
        }
        let w = self.bins[i].window.min(self.bins[j].window);
        self.common_variance.get(w).copied().unwrap_or(0.0)
    }

    /// chi^2 of the curve against a law, with the bins' covariance
    /// ([`TailCurve::bin_covariance`]), over the bins with at least `min_counts` counts:
    /// `law(f_lo, f_hi)` is the exact ln of the density of f/<f> averaged over a bin. Returns
    /// (chi^2, bins used). With correlated bins a wrong shape is rejected even where a single
    /// bin's error (which carries every offset below it) is large. Falls back to independent
    /// bins where the covariance is not positive definite.
    pub fn chi2_against(&self, law: impl Fn(f64, f64) -> f64, min_counts: u64) -> (f64, usize) {
        let used: Vec<usize> = (0..self.bins.len())
            .filter(|&i| self.bins[i].counts >= min_counts && self.bins[i].ln_p_se.is_finite())
            .collect();
        let n = used.len();
        let r = nalgebra::DVector::from_fn(n, |k, _| {
            let b = &self.bins[used[k]];
            b.ln_p - law(b.f_lo, b.f_hi)
        });
        let cov = nalgebra::DMatrix::from_fn(n, n, |g, h| self.bin_covariance(used[g], used[h]));
        let chol = cov
            .clone()
            .cholesky()
            .or_else(|| nalgebra::DMatrix::from_diagonal(&cov.diagonal()).cholesky());
        match chol {
            Some(c) => ((r.transpose() * c.solve(&r))[(0, 0)], n),
            None => (f64::NAN, n),
        }
    }
}
