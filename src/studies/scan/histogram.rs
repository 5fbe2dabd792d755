//! Umbrella windows as sampled: the histogram of tau of one window on the global grid, and
//! the ln fractions of its samples (with batch-means errors) that stitch windows together.

use super::Anisotropy;
use crate::error::Result;
use crate::run::{self, SampleSettings};
use crate::sample::{chain_rng, ChainSettings, Polytope, Scratch};
use rayon::prelude::*;

/// Per-window tau histograms: counts per global bin and per batch.
pub(crate) struct WindowHistogram {
    /// The window's first bin on the global grid.
    pub first_bin: usize,
    /// Samples of all chains per bin of the window (`counts[b]` is global bin `first_bin + b`).
    pub counts: Vec<u64>,
    /// The same per batch, all chains' batches one after another.
    pub batch_counts: Vec<Vec<u64>>,
}

/// Where a window's histogram sits on a tau grid: `bins` bins of `width` (in tau) from bin
/// `first_bin` of the grid that starts at `grid_lo`.
#[derive(Debug, Clone, Copy)]
pub(super) struct GridBins {
    /// First bin of the window on the grid.
    pub first_bin: usize,
    /// Bins of the window.
    pub bins: usize,
    /// Bin width in tau.
    pub width: f64,
    /// tau at the lower edge of grid bin 0.
    pub grid_lo: f64,
}

/// Sample one window `lo <= tau <= hi` of the free polytope (chains from stream `stream`) and
/// histogram tau on its bins of the grid; samples outside them are not counted.
pub(super) fn sample_window(
    an: &Anisotropy,
    lo: f64,
    hi: f64,
    at: GridBins,
    s: &SampleSettings,
    stream: usize,
) -> Result<WindowHistogram> {
    let GridBins {
        first_bin,
        bins: nbins,
        width,
        grid_lo,
    } = at;
    let net = an.window(lo, hi);
    let settings = SampleSettings {
        exact_fmax_limit: 0,
        ..s.clone()
    };
    let setup = run::prepare(net, &settings)?;
    let k = settings.moves_per_sweep(&setup);
    let chains = sample_values(
        &setup.polytope,
        &setup.chain,
        k,
        &[&an.coeffs],
        s,
        (s.seed ^ SCAN_STREAM_SALT, stream),
        None,
        0,
    )?;
    let bin_of = |tau: f64| {
        let g = ((tau - grid_lo) / width).floor();
        (g >= first_bin as f64 && g < (first_bin + nbins) as f64).then(|| g as usize - first_bin)
    };
    Ok(histogram_of(&chains, 0, first_bin, nbins, s, bin_of))
}

/// Salt of the window streams of a scan: window w's chain c draws from stream
/// `w * chains + c` of the seed `seed ^ SCAN_STREAM_SALT`.
pub(crate) const SCAN_STREAM_SALT: u64 = 0x5ca7_0000_0000_0000;

/// What one chain of a window recorded: the values of each observable after every thinning
/// interval, the state where observable 0 was largest, and states kept along the way.
pub(crate) struct ChainValues {
    /// `values[o][t]`: observable `o` (a linear function g.f, in its own units) at sample t.
    pub values: Vec<Vec<f64>>,
    /// The largest value of observable 0 seen and the state there (None without samples).
    pub top: Option<(f64, ChainStart)>,
    /// States kept every `samples_per_chain / keep_states` samples, with observable 0 there.
    pub states: Vec<(f64, ChainStart)>,
}

/// A point of the polytope to start a chain at: coefficients `a` of the stored directions
/// (empty on the projected route) and the forces `f = f0 + W a`.
#[derive(Clone)]
pub(crate) struct ChainStart {
    /// Coefficients of the directions (as in [`crate::sample::ChainState::a`]).
    pub a: Vec<f64>,
    /// Forces, force units.
    pub f: Vec<f64>,
}

/// Run the chains of one umbrella window on the polytope `p` (its inequality rows are the
/// window's walls): chain c draws from stream `stream * chains + c` of `seed`, starts at
/// `starts[c]` (default: the polytope's offset), burns in `burn_in_sweeps` sweeps of
/// `moves_per_sweep` moves, then records every observable (`coeffs . f`, sparse (force,
/// coefficient) pairs) after each of `samples_per_chain` thinning intervals, keeping about
/// `keep_states` states per chain. The chains run in parallel; the result does not depend on
/// the number of threads.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sample_values(
    p: &Polytope,
    chain: &ChainSettings,
    moves_per_sweep: u64,
    observables: &[&[(usize, f64)]],
    s: &SampleSettings,
    (seed, stream): (u64, usize),
    starts: Option<&[ChainStart]>,
    keep_states: usize,
) -> Result<Vec<ChainValues>> {
    let k = moves_per_sweep;
    let stride = if keep_states > 0 {
        (s.samples_per_chain / keep_states as u64).max(1)
    } else {
        u64::MAX
    };
    (0..s.chains)
        .into_par_iter()
        .map(|c| -> Result<ChainValues> {
            let mut st = p.start_chain(chain_rng(seed, stream * s.chains + c));
            if let Some(x) = starts.and_then(|v| v.get(c)) {
                st.a = x.a.clone();
                st.f = x.f.clone();
                st.slack = p.slacks_of(&st.f);
            }
            let mut scratch = Scratch::default();
            st.advance(p, chain, s.burn_in_sweeps * k, &mut scratch)?;
            let n = s.samples_per_chain as usize;
            let mut values = vec![Vec::with_capacity(n); observables.len()];
            let mut top: Option<(f64, ChainStart)> = None;
            let mut states = Vec::new();
            for t in 0..s.samples_per_chain {
                st.advance(p, chain, s.thin_sweeps * k, &mut scratch)?;
                for (o, coeffs) in observables.iter().enumerate() {
                    let v: f64 = coeffs.iter().map(|&(i, c)| c * st.f[i]).sum();
                    if o == 0 {
                        let here = || ChainStart {
                            a: st.a.clone(),
                            f: st.f.clone(),
                        };
                        if keep_states > 0 && top.as_ref().is_none_or(|t| v > t.0) {
                            top = Some((v, here()));
                        }
                        if (t + 1) % stride == 0 {
                            states.push((v, here()));
                        }
                    }
                    values[o].push(v);
                }
            }
            Ok(ChainValues {
                values,
                top,
                states,
            })
        })
        .collect()
}

/// Histogram observable `o` of a window's chains: `bin_of` maps a value to a local bin (None:
/// not counted), per chain and per batch (`n_batches` batches of
/// `samples_per_chain / n_batches` samples, the last one taking the rest), all chains'
/// batches one after another.
pub(crate) fn histogram_of(
    chains: &[ChainValues],
    o: usize,
    first_bin: usize,
    nbins: usize,
    s: &SampleSettings,
    bin_of: impl Fn(f64) -> Option<usize>,
) -> WindowHistogram {
    let per_batch = (s.samples_per_chain / s.n_batches as u64).max(1);
    let mut counts = vec![0u64; nbins];
    let mut batch_counts = Vec::new();
    for ch in chains {
        let mut batches = vec![vec![0u64; nbins]; s.n_batches];
        for (t, &v) in ch.values[o].iter().enumerate() {
            if let Some(b) = bin_of(v) {
                counts[b] += 1;
                batches[((t as u64 / per_batch) as usize).min(s.n_batches - 1)][b] += 1;
            }
        }
        batch_counts.extend(batches);
    }
    WindowHistogram {
        first_bin,
        counts,
        batch_counts,
    }
}

/// ln of the window-normalised density in each bin, with its standard error (batch means),
/// or None for an empty bin.
pub(crate) fn ln_density(w: &WindowHistogram) -> Vec<Option<(f64, f64)>> {
    (0..w.counts.len())
        .map(|b| ln_fraction(w, b..b + 1))
        .collect()
}

/// ln of the fraction of a window's samples in its (local) bins `r`, with its standard error:
/// batch means over all chains' batches of the fraction (so correlated neighbouring bins are
/// counted once), but at least the error of independent samples, the multinomial
/// sqrt((1 - p) / c) (not the Poisson 1/sqrt(c), which overstates it for bins holding most of
/// a narrow window), and never 0. None if no sample fell there.
pub(crate) fn ln_fraction(w: &WindowHistogram, r: std::ops::Range<usize>) -> Option<(f64, f64)> {
    let count: u64 = w.counts[r.clone()].iter().sum();
    if count == 0 {
        return None;
    }
    let total: f64 = w.counts.iter().sum::<u64>() as f64;
    let p = count as f64 / total;
    let est: Vec<f64> = w
        .batch_counts
        .iter()
        .filter_map(|bc| {
            let t = bc.iter().sum::<u64>() as f64;
            (t > 0.0).then(|| bc[r.clone()].iter().sum::<u64>() as f64 / t)
        })
        .collect();
    let m = est.len() as f64;
    let mu = est.iter().sum::<f64>() / m;
    let var = est.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (m - 1.0).max(1.0) / m;
    let c = count as f64;
    let se = (var.sqrt() / p).max(((1.0 - p) / c).sqrt()).max(1.0 / c);
    Some((p.ln(), se))
}

/// Variance of `sum_j c_j ln P(r_j)` for one window, P(r) the fraction of its samples in its
/// (local) bins r (each term's bins populated): batch means over all chains' batches of the
/// linearised combination `sum_j c_j (f_b(r_j) / P(r_j) - 1)`, f_b the batch's fraction,
/// but at least the multinomial variance of independent samples,
/// `sum_jk c_j c_k (P(r_j & r_k) / (P(r_j) P(r_k)) - 1) / N`.
pub(crate) fn combination_variance(
    w: &WindowHistogram,
    terms: &[(std::ops::Range<usize>, f64)],
) -> f64 {
    if terms.is_empty() {
        return 0.0;
    }
    let total: f64 = w.counts.iter().sum::<u64>() as f64;
    let frac = |r: &std::ops::Range<usize>| w.counts[r.clone()].iter().sum::<u64>() as f64 / total;
    let p: Vec<f64> = terms.iter().map(|(r, _)| frac(r)).collect();
    let ys: Vec<f64> = w
        .batch_counts
        .iter()
        .filter_map(|bc| {
            let t = bc.iter().sum::<u64>() as f64;
            (t > 0.0).then(|| {
                terms
                    .iter()
                    .zip(&p)
                    .map(|((r, c), &pj)| {
                        c * (bc[r.clone()].iter().sum::<u64>() as f64 / t / pj - 1.0)
                    })
                    .sum::<f64>()
            })
        })
        .collect();
    let m = ys.len() as f64;
    let mu = ys.iter().sum::<f64>() / m;
    let batch = ys.iter().map(|y| (y - mu).powi(2)).sum::<f64>() / (m - 1.0).max(1.0) / m;
    let mut multinomial = 0.0;
    for (j, (rj, cj)) in terms.iter().enumerate() {
        for (k, (rk, ck)) in terms.iter().enumerate() {
            let both = rj.start.max(rk.start)..rj.end.min(rk.end);
            let pjk = if both.start < both.end {
                frac(&both)
            } else {
                0.0
            };
            multinomial += cj * ck * (pjk / (p[j] * p[k]) - 1.0);
        }
    }
    batch.max(multinomial / total)
}

/// Counts of a window in the global bins `[a, b)` (clipped to the window).
pub(crate) fn counts_in(w: &WindowHistogram, a: usize, b: usize) -> u64 {
    let top = w.first_bin + w.counts.len();
    (a.max(w.first_bin)..b.min(top))
        .map(|g| w.counts[g - w.first_bin])
        .sum()
}
