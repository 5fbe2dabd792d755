//! ln Omega(tau) from the umbrella windows: each bin the inverse-variance weighted mean over
//! the windows covering it, relative to a reference bin, with standard errors that count the
//! stitching offsets and the correlations within each window.

use super::histogram::{combination_variance, ln_density, sample_window, GridBins};
use super::windows::{place_windows, Grid, Placement};
use super::{Anisotropy, ScanSettings, ScanWindow};
use crate::error::{FneError, Result};
use crate::run::SampleSettings;
use serde::Serialize;

/// ln Omega(tau) - ln Omega(tau_ref) on the scan's tau grid.
#[derive(Debug, Clone, Serialize)]
pub struct OmegaCurve {
    /// Lower edge of each grid bin (tau).
    pub tau_lo: Vec<f64>,
    /// Upper edge of each grid bin (tau).
    pub tau_hi: Vec<f64>,
    /// ln Omega(tau) - ln Omega(tau_ref) per bin (-inf where no window has a sample).
    pub ln_omega: Vec<f64>,
    /// Standard error of ln Omega(tau) - ln Omega(tau_ref): the two bins' own errors and the
    /// errors of the stitching offsets between their windows (0 at the reference bin).
    pub ln_omega_se: Vec<f64>,
    /// Samples per bin, summed over the windows covering it.
    pub counts: Vec<u64>,
    /// tau at which ln Omega is set to 0 (the bin containing 0, else the first bin).
    pub tau_ref: f64,
    /// The umbrella windows actually used, in placement order (lowest first).
    pub windows: Vec<ScanWindow>,
}

/// ln Omega(tau) over [from, to] by overlapping umbrella windows, placed adaptively.
///
/// The global grid is the nominal layout's: `windows` windows of `bins_per_window` bins,
/// consecutive ones sharing a quarter of the bins, span [from, to]; its bin width is kept
/// whatever the actual windows are, so curves of different runs are comparable. Windows are
/// then placed one after the other from `from` upwards, window w drawing its chains from
/// stream w (its placement order), so the result is a pure function of the input, the seed
/// and the settings (not of the number of threads):
///
/// - After window w is sampled, window w+1 starts at the highest bin g of w whose counts in
///   `[g, top of w]` are at least K = max(`min_shared`, `shared_fraction` x samples), so that
///   the shared bins are populated on w's side even where the density falls steeply (near
///   tau_max). The advance is at most the nominal step (for a narrowed window of n bins:
///   n - max(1, n/4)) and at least one bin; a one-bin advance is accepted with as few as
///   `min_shared` counts.
/// - If window w+1 has fewer than K of its own counts in the shared bins (the density rises
///   steeply, near tau_min), its number of bins is halved (but it keeps at least one bin
///   above the shared ones, and at least 2) and it is resampled with the same stream; repeat.
///   At the narrowest it is accepted with as few as `min_shared` shared counts. A window starts
///   with at most twice the bins of the previous one (never more than nominal), so a run of
///   narrow windows does not pay for a failed full-width attempt each time.
/// - The offset of window w against w - 1 is ln P_{w-1}(S) - ln P_w(S), P the fraction of a
///   window's samples in the shared bins S (with hard walls both are Z(S) over the window's
///   Z); each bin is the inverse-variance weighted mean of the windows covering it. Its error
///   relative to the reference bin counts the offsets between the two bins' windows once, and
///   within each window the correlation of the fractions involved (batch means of their
///   linear combination).
///
/// Why K = N/8: in a steep tail, a window of N samples advances by about
/// x ln(1/q) / (m + 1) (density ~ x^m, q = K/N), and each offset has a variance ~ 2/(qN); the
/// variance of ln Omega per unit of tau and of total samples is smallest at ln(1/q) = 2
/// (q ~ 0.14) and flat around it. In a flat stretch the top quarter of a window holds 1/4 of its
/// samples, so q = 1/8 keeps the nominal layout unless the density falls (or rises) by about a
/// factor 2 across a window. The floor of 50 counts keeps the Poisson error of a shared bin
/// below ~0.15 in ln and gives the batch-means errors a few counts per batch.
///
/// Errors: invalid settings ([`ScanSettings::validate`]) are a setting error. The windows get
/// stuck ([`FneError::ScanWindows`], naming tau) when fewer than `min_shared` counts leave the
/// lowest bin of a window (the density falls by more than the samples resolve within a bin),
/// a window narrowed to its minimum still has fewer than `min_shared` counts in the shared
/// bins (it rises that steeply), or `max_windows` windows do not reach `to`.
pub fn omega_curve(an: &Anisotropy, s: &ScanSettings) -> Result<OmegaCurve> {
    s.validate()?;
    let grid = Grid::of(s);
    let placed = place_windows(an, s, &grid)?;
    let st = stitch_bins(&grid, &placed);
    let gref = reference_bin(s, &grid, &st.ln);
    let lref = st.ln[gref];
    let ln_omega: Vec<f64> = st.ln.iter().map(|x| x - lref).collect();
    let ln_omega_se = ln_omega_errors(&grid, &placed, &st, gref);
    let (from, width, total_bins) = (s.from, grid.width, grid.total_bins);
    Ok(OmegaCurve {
        tau_lo: (0..total_bins).map(|g| from + g as f64 * width).collect(),
        tau_hi: (0..total_bins)
            .map(|g| from + (g + 1) as f64 * width)
            .collect(),
        ln_omega,
        ln_omega_se,
        counts: st.counts,
        tau_ref: from + (gref as f64 + 0.5) * width,
        windows: placed.reports,
    })
}

/// The windows combined per grid bin.
struct Stitched {
    /// Inverse-variance weighted mean of ln p_w(g) + off_w over the windows covering bin g
    /// (-inf where none has a sample).
    ln: Vec<f64>,
    /// `weight[g][w]`: a_w(g), the normalised weight of window w in bin g.
    weight: Vec<Vec<f64>>,
    /// `later_weight[g][w]`: A_w(g) = sum of a_v(g) over v >= w (one extra 0 at the end).
    later_weight: Vec<Vec<f64>>,
    /// Samples per bin, summed over the windows covering it.
    counts: Vec<u64>,
}

/// Each bin the inverse-variance weighted mean over the windows covering it (weights
/// a_w(g), summing to 1) of ln p_w(g) + off_w.
fn stitch_bins(grid: &Grid, placed: &Placement) -> Stitched {
    let total_bins = grid.total_bins;
    let (windows, dens, offset) = (&placed.windows, &placed.dens, &placed.offset);
    let nwin = windows.len();
    let mut ln = vec![f64::NEG_INFINITY; total_bins];
    let mut weight = vec![vec![0.0f64; nwin]; total_bins]; // a_w(g)
    let mut later_weight = vec![vec![0.0f64; nwin + 1]; total_bins]; // A_w(g)
    let mut counts = vec![0u64; total_bins];
    for g in 0..total_bins {
        let (mut num, mut den) = (0.0, 0.0);
        for (w, win) in windows.iter().enumerate() {
            let nb = win.counts.len();
            if g >= win.first_bin && g < win.first_bin + nb {
                counts[g] += win.counts[g - win.first_bin];
                if let Some((l, e)) = dens[w][g - win.first_bin] {
                    let v = e * e;
                    num += (l + offset[w]) / v;
                    den += 1.0 / v;
                    weight[g][w] = 1.0 / v;
                }
            }
        }
        if den > 0.0 {
            ln[g] = num / den;
            let mut acc = 0.0;
            for w in (0..nwin).rev() {
                weight[g][w] /= den;
                acc += weight[g][w];
                later_weight[g][w] = acc;
            }
        }
    }
    Stitched {
        ln,
        weight,
        later_weight,
        counts,
    }
}

/// The reference bin: the bin containing tau = 0, else the first populated bin (else 0).
fn reference_bin(s: &ScanSettings, grid: &Grid, ln: &[f64]) -> usize {
    if s.from <= 0.0 && 0.0 < s.to {
        ((0.0 - s.from) / grid.width).floor() as usize
    } else {
        ln.iter().position(|x| x.is_finite()).unwrap_or(0)
    }
}

/// Standard error of ln[g] - ln[gref] for every bin g (NaN where either is not finite).
///
/// off_w = d_1 + ... + d_w with d_i = ln P_{i-1}(S_i) - ln P_i(S_i), so ln[g] - ln[ref] is a
/// sum over windows of linear combinations of ln fractions of that window's samples:
/// a_w(g) ln p_w(g) - a_w(ref) ln p_w(ref) + (A_{w+1}(g) - A_{w+1}(ref)) ln P_w(S_{w+1}) -
/// (A_w(g) - A_w(ref)) ln P_w(S_w), where A_i = sum_{w >= i} a_w. Windows are independent;
/// within a window these fractions are correlated (a chain that lingers at one end of the
/// window moves them all), so each combination's variance is taken from batch means of the
/// combination itself (see `combination_variance`).
fn ln_omega_errors(grid: &Grid, placed: &Placement, st: &Stitched, gref: usize) -> Vec<f64> {
    let (windows, reports) = (&placed.windows, &placed.reports);
    let (ln, weight, later_weight) = (&st.ln, &st.weight, &st.later_weight);
    let nwin = windows.len();
    let lref = ln[gref];
    (0..grid.total_bins)
        .map(|g| {
            if !ln[g].is_finite() || !lref.is_finite() {
                return f64::NAN;
            }
            let mut var = 0.0;
            for (w, win) in windows.iter().enumerate() {
                let f = win.first_bin;
                let nb = win.counts.len();
                let mut terms: Vec<(std::ops::Range<usize>, f64)> = Vec::with_capacity(4);
                for (bin, sign) in [(g, 1.0), (gref, -1.0)] {
                    let a = weight[bin][w];
                    if a != 0.0 {
                        terms.push((bin - f..bin - f + 1, sign * a));
                    }
                }
                if w + 1 < nwin {
                    let c = later_weight[g][w + 1] - later_weight[gref][w + 1];
                    if c != 0.0 {
                        terms.push((windows[w + 1].first_bin - f..nb, c));
                    }
                }
                if w > 0 {
                    let c = later_weight[g][w] - later_weight[gref][w];
                    if c != 0.0 {
                        terms.push((0..reports[w].shared_bins, -c));
                    }
                }
                var += combination_variance(win, &terms);
            }
            var.sqrt()
        })
        .collect()
}

/// Histogram of tau in the free polytope without windows (for cross-checks), as ln density
/// (ln of the fraction of the samples in each bin), with its standard error, and the counts,
/// on the grid `[from, to)` with `nbins` bins.
pub fn direct_ln_omega(
    an: &Anisotropy,
    from: f64,
    to: f64,
    nbins: usize,
    s: &SampleSettings,
) -> Result<(Vec<f64>, Vec<f64>, Vec<u64>)> {
    // |tau| <= 1 for every repulsive network, so the window [-1, 1] does not restrict it
    single_window_ln_omega(an, -1.0, 1.0, from, to, nbins, s)
}

/// Like [`direct_ln_omega`], but one window `lo <= tau <= hi` (for cross-checks of a scan
/// over a stretch where the free polytope puts little weight): ln of the fraction of the
/// window's samples in each bin of the grid `[from, to)` with `nbins` bins, its standard
/// error and the counts. Up to a constant this is ln Omega on the bins inside the window.
pub fn single_window_ln_omega(
    an: &Anisotropy,
    lo: f64,
    hi: f64,
    from: f64,
    to: f64,
    nbins: usize,
    s: &SampleSettings,
) -> Result<(Vec<f64>, Vec<f64>, Vec<u64>)> {
    if nbins == 0 || !(from.is_finite() && to.is_finite() && from < to) {
        return Err(FneError::setting(
            "nbins/from/to",
            format!(
                "need at least one bin and finite from < to, got {nbins} bins on [{from}, {to})"
            ),
        ));
    }
    let width = (to - from) / nbins as f64;
    let at = GridBins {
        first_bin: 0,
        bins: nbins,
        width,
        grid_lo: from,
    };
    let w = sample_window(an, lo, hi, at, s, 1 << 20)?;
    let d = ln_density(&w);
    Ok((
        d.iter()
            .map(|x| x.map_or(f64::NEG_INFINITY, |v| v.0))
            .collect(),
        d.iter().map(|x| x.map_or(f64::NAN, |v| v.1)).collect(),
        w.counts,
    ))
}
