//! Adaptive placement of the umbrella windows of [`omega_curve`](super::omega_curve): one
//! window after the other from `from` upwards, each sampled, narrowed where the density of tau
//! rises steeply, stitched to the previous one by the ln ratio of their shared fractions, and
//! followed by the next at the highest bin that leaves enough shared counts.

use super::histogram::{
    counts_in, ln_density, ln_fraction, sample_window, GridBins, WindowHistogram,
};
use super::{Anisotropy, ScanSettings};
use crate::error::{FneError, Result};
use serde::Serialize;

/// One umbrella window of [`omega_curve`](super::omega_curve) as placed and sampled.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScanWindow {
    /// Lower wall of the window: lo <= tau (dimensionless).
    pub lo: f64,
    /// Upper wall of the window: tau <= hi (dimensionless).
    pub hi: f64,
    /// Its first bin on the global grid.
    pub first_bin: usize,
    /// Its number of bins.
    pub bins: usize,
    /// Recorded samples in the accepted sampling (chains x samples per chain).
    pub samples: u64,
    /// Fewer bins than the nominal window (other than clipped at the end of the grid).
    pub narrowed: bool,
    /// Samplings of this window: 1, plus one per narrowing and resampling.
    pub attempts: usize,
    /// Bins shared with the previous window (0 for the first window).
    pub shared_bins: usize,
    /// Counts of the previous window in those shared bins (0 for the first window).
    pub shared_counts_previous: u64,
    /// Counts of this window in those shared bins (0 for the first window).
    pub shared_counts: u64,
}

/// What to change when the windows get stuck (part of every [`FneError::ScanWindows`]).
const ADVICE: &str = "use more samples per window (--samples), finer bins (more --windows or \
                      --bins-per-window)";

/// The global tau grid of a scan: the nominal layout's bins over [from, to]. Its bin width is
/// kept whatever the actual windows are, so curves of different runs are comparable.
#[derive(Debug, Clone, Copy)]
pub(super) struct Grid {
    /// tau at the lower edge of bin 0 ([`ScanSettings::from`]).
    pub from: f64,
    /// Bin width in tau.
    pub width: f64,
    /// Bins of the grid.
    pub total_bins: usize,
    /// Bins of a nominal window (`bins_per_window`, at least 4).
    pub per: usize,
    /// Bins by which consecutive nominal windows advance (`per` less a quarter of it).
    pub step: usize,
}

impl Grid {
    /// The grid of `windows` nominal windows of `bins_per_window` bins over [from, to].
    pub fn of(s: &ScanSettings) -> Grid {
        let nw = s.windows.max(1);
        let per = s.bins_per_window.max(4);
        let overlap = (per / 4).max(1);
        let step = per - overlap; // bins by which consecutive nominal windows advance
        let total_bins = step * (nw - 1) + per;
        let width = (s.to - s.from) / total_bins as f64;
        Grid {
            from: s.from,
            width,
            total_bins,
            per,
            step,
        }
    }

    /// tau at the lower edge of grid bin `g`.
    pub fn tau_at(&self, g: usize) -> f64 {
        self.from + g as f64 * self.width
    }
}

/// Shared counts the placement asks for: K = max(`min_shared`, `shared_fraction` x samples)
/// and the floor `min_shared` accepted where K cannot be reached.
#[derive(Debug, Clone, Copy)]
struct SharedCounts {
    /// Recorded samples per window (chains x samples per chain).
    samples: u64,
    /// `min_shared`.
    floor: u64,
    /// K.
    target: u64,
}

impl SharedCounts {
    fn of(s: &ScanSettings) -> SharedCounts {
        let samples = s.sample.chains as u64 * s.sample.samples_per_chain;
        let floor = s.min_shared;
        let target = floor.max((s.shared_fraction * samples as f64).ceil() as u64);
        SharedCounts {
            samples,
            floor,
            target,
        }
    }
}

/// The windows placed so far, in placement order (lowest first).
#[derive(Default)]
pub(super) struct Placement {
    /// Their tau histograms.
    pub windows: Vec<WindowHistogram>,
    /// ln of each window's normalised density per local bin with its standard error (None:
    /// empty bin).
    pub dens: Vec<Vec<Option<(f64, f64)>>>,
    /// ln offset of each window against window 0.
    pub offset: Vec<f64>,
    /// What each window was.
    pub reports: Vec<ScanWindow>,
}

/// The next window to place: its index `w` (placement order, also its chains' stream), its
/// first bin, and the top of the previous window (bins `[first, prev_top)` are shared).
#[derive(Debug, Clone, Copy)]
struct Slot {
    w: usize,
    first: usize,
    prev_top: usize,
}

impl Slot {
    fn shared(&self) -> usize {
        self.prev_top - self.first
    }
}

/// Place and sample the windows over the grid (the rules are those of
/// [`omega_curve`](super::omega_curve)); errors are [`FneError::ScanWindows`] naming tau.
pub(super) fn place_windows(an: &Anisotropy, s: &ScanSettings, grid: &Grid) -> Result<Placement> {
    let max_windows = s.window_budget();
    let k = SharedCounts::of(s);
    let mut placed = Placement::default();
    let mut first = 0usize;
    let mut start_bins = grid.per;
    loop {
        let slot = Slot {
            w: placed.windows.len(),
            first,
            prev_top: placed
                .windows
                .last()
                .map_or(first, |p| p.first_bin + p.counts.len()),
        };
        let room = grid.total_bins - first;
        let n_min = 2.max(slot.shared() + 1).min(room);
        let n_start = start_bins.min(room).max(n_min);
        let (hist, own, attempts) = sample_narrowing(an, s, grid, &k, slot, n_start, n_min)?;
        let n = hist.counts.len();
        if s.adaptive && slot.w > 0 && own < k.floor {
            return Err(rising_error(grid, &k, slot, n, own));
        }
        let d = ln_density(&hist);
        let off = stitch_offset(&placed, &hist, s, grid, slot)?;
        placed.reports.push(ScanWindow {
            lo: s.from + first as f64 * grid.width,
            hi: s.from + first as f64 * grid.width + n as f64 * grid.width,
            first_bin: first,
            bins: n,
            samples: k.samples,
            narrowed: n < grid.per.min(room),
            attempts,
            shared_bins: slot.shared(),
            shared_counts_previous: placed
                .windows
                .last()
                .map_or(0, |p| counts_in(p, first, slot.prev_top)),
            shared_counts: if slot.w > 0 { own } else { 0 },
        });
        placed.windows.push(hist);
        placed.dens.push(d);
        placed.offset.push(off);
        let top = first + n;
        if top >= grid.total_bins {
            break;
        }
        if !s.adaptive {
            first += grid.step;
            continue;
        }
        if placed.windows.len() >= max_windows {
            return Err(FneError::ScanWindows {
                tau: grid.tau_at(top),
                problem: format!(
                    "all {max_windows} windows (max_windows) were used and reached only tau = \
                     {:.6} of [{}, {}]: the density changes steeply there; raise \
                     --max-windows, {ADVICE}, or end the scan lower (--to)",
                    grid.tau_at(top),
                    s.from,
                    s.to
                ),
            });
        }
        first += next_advance(&placed.windows[slot.w], grid, &k, slot.w, n)?;
        start_bins = (2 * n).min(grid.per);
    }
    Ok(placed)
}

/// Sample window `slot` with `n_start` bins; while it has fewer than K of its own counts in
/// the shared bins (and adaptive placement is on), halve its bins (not below `n_min`) and
/// resample with the same stream. Returns the accepted histogram, its own shared counts and
/// the number of samplings.
fn sample_narrowing(
    an: &Anisotropy,
    s: &ScanSettings,
    grid: &Grid,
    k: &SharedCounts,
    slot: Slot,
    n_start: usize,
    n_min: usize,
) -> Result<(WindowHistogram, u64, usize)> {
    let mut n = n_start;
    let mut attempts = 0;
    loop {
        attempts += 1;
        let lo = s.from + slot.first as f64 * grid.width;
        let hi = lo + n as f64 * grid.width;
        let at = GridBins {
            first_bin: slot.first,
            bins: n,
            width: grid.width,
            grid_lo: s.from,
        };
        let h = sample_window(an, lo, hi, at, &s.sample, slot.w)?;
        let own = counts_in(&h, slot.first, slot.prev_top);
        if slot.w == 0 || !s.adaptive || own >= k.target || n <= n_min {
            return Ok((h, own, attempts));
        }
        n = (n / 2).max(n_min);
    }
}

/// The error of a window that, narrowed to its minimum of `n` bins, still has fewer than
/// `min_shared` (`own`) counts in the bins it shares with the previous one.
fn rising_error(grid: &Grid, k: &SharedCounts, slot: Slot, n: usize, own: u64) -> FneError {
    let (w, shared) = (slot.w, slot.shared());
    let (n_samples, k_floor) = (k.samples, k.floor);
    FneError::ScanWindows {
        tau: grid.tau_at(slot.prev_top),
        problem: format!(
            "the density of tau rises faster than the samples resolve: window {w} \
             [{:.6}, {:.6}] ({n} bins) has {own} of its {n_samples} samples in the \
             {shared} bin(s) shared with window {} ({k_floor} needed); {ADVICE}, or \
             start the scan higher (--from)",
            grid.tau_at(slot.first),
            grid.tau_at(slot.first + n),
            w - 1
        ),
    }
}

/// The ln offset of window `slot` (histogram `hist`) against window 0. With hard walls, the
/// fractions of the two windows' samples in the shared bins S are Z(S)/Z(w-1) and Z(S)/Z(w),
/// so their ln ratio is the offset of window w against w - 1. 0 for the first window; an
/// error if either window has no sample in S.
fn stitch_offset(
    placed: &Placement,
    hist: &WindowHistogram,
    s: &ScanSettings,
    grid: &Grid,
    slot: Slot,
) -> Result<f64> {
    let Slot { w, first, prev_top } = slot;
    if w == 0 {
        return Ok(0.0);
    }
    let p = &placed.windows[w - 1];
    let a = ln_fraction(p, first - p.first_bin..prev_top - p.first_bin);
    let b = ln_fraction(hist, 0..prev_top - first);
    match (a, b) {
        (Some((la, _)), Some((lb, _))) => Ok(placed.offset[w - 1] + la - lb),
        _ => {
            let fix = if s.adaptive {
                ADVICE.to_string()
            } else {
                "use more samples or fewer windows, or the adaptive placement (drop \
                 --fixed-windows)"
                    .to_string()
            };
            let shared = slot.shared();
            Err(FneError::ScanWindows {
                tau: grid.tau_at(first),
                problem: format!(
                    "windows {} and {w} share no populated bin (no samples of window \
                     {} in the {shared} shared bins): {fix}",
                    w - 1,
                    if a.is_none() { w - 1 } else { w }
                ),
            })
        }
    }
}

/// Bins by which the next window starts above window `w` (`win`, `n` bins): up to the highest
/// bin g with at least K counts of `win` in `[g, top)`, at most the nominal step of an
/// `n`-bin window, at least 1 (accepted with `min_shared` counts); an error if even one bin
/// leaves fewer than `min_shared`.
fn next_advance(
    win: &WindowHistogram,
    grid: &Grid,
    k: &SharedCounts,
    w: usize,
    n: usize,
) -> Result<usize> {
    let first = win.first_bin;
    let top = first + n;
    let c = &win.counts;
    let max_advance = n - (n / 4).max(1);
    let mut tail = 0u64;
    for g in (first + 1..top).rev() {
        tail += c[g - first];
        if tail >= k.target {
            return Ok((g - first).min(max_advance));
        }
    }
    if tail >= k.floor {
        return Ok(1);
    }
    let (n_samples, k_floor) = (k.samples, k.floor);
    Err(FneError::ScanWindows {
        tau: grid.tau_at(first + 1),
        problem: format!(
            "the density of tau falls faster than the samples resolve: window {w} \
             [{:.6}, {:.6}] has only {tail} of its {n_samples} samples above its \
             lowest bin ({k_floor} needed to place the next window); {ADVICE}, or \
             end the scan lower (--to)",
            grid.tau_at(first),
            grid.tau_at(top)
        ),
    })
}
