//! Biaxial scans (Sec. 6.6.1): the ensemble at fixed pressure as a function of the anisotropy
//! tau = (sxx - syy)/(sxx + syy), and the relative phase-space volume ln Omega(tau) - ln Omega(0).
//!
//! Leaving the anisotropy row out turns tau into a linear function `tau(f) = g.f` on a larger
//! polytope P' whose slices at fixed tau are the fixed-anisotropy ensembles. Uniform sampling
//! of P' gives tau the density Omega(tau) / Z (the slices are parallel, so the Jacobian is a
//! constant). To reach the tails, P' is sampled in overlapping windows lo <= tau(f) <= hi (two
//! extra inequality rows of the polytope) and the windows' histograms are stitched by matching
//! their overlaps (umbrella sampling with hard walls).

use crate::constraints::{ForceNetwork, Inequality, StressComponent, StressRows};
use crate::error::{FneError, Result};
use crate::geometry::{Packing, TargetSpec};
use crate::lp::interior::{self, InteriorSettings};
use crate::run::{self, SampleSettings};
use crate::sample::{chain_rng, Scratch};
use rayon::prelude::*;
use serde::Serialize;

/// The anisotropy as a linear function of the forces at fixed pressure.
#[derive(Debug, Clone)]
pub struct Anisotropy {
    /// The constraint system with every stress row but the anisotropy row.
    pub free: ForceNetwork,
    /// `tau(f) = sum coeffs_i f_i`.
    pub coeffs: Vec<(usize, f64)>,
    pub pressure: f64,
}

impl Anisotropy {
    /// Build from a 2D packing with a stress target (its pressure, shear and angle are kept;
    /// its anisotropy, if any, is dropped).
    pub fn of(packing: &Packing) -> Result<Anisotropy> {
        let TargetSpec::Stress {
            pressure,
            angle_deg,
            volume,
            ..
        } = &packing.target
        else {
            return Err(FneError::setting(
                "target",
                "a biaxial scan needs a stress target (pressure, anisotropy, shear)",
            ));
        };
        if packing.dimension != 2 {
            return Err(FneError::setting(
                "dimension",
                "biaxial scans are implemented for 2D packings",
            ));
        }
        let p = pressure.ok_or_else(|| {
            FneError::setting("target.pressure", "a scan needs the pressure fixed")
        })?;
        let mut net = ForceNetwork::from_packing(packing)?;
        let name = StressComponent::Anisotropy.name();
        if let Some(r) = net.scale_names.iter().position(|n| *n == name) {
            let mut scale = crate::constraints::SparseRows::new(net.n_forces());
            for k in 0..net.scale.n_rows() {
                if k != r {
                    let (c, v) = net.scale.row(k);
                    scale.push_row(c.iter().cloned().zip(v.iter().cloned()).collect());
                }
            }
            net.scale = scale;
            net.scale_names.remove(r);
            net.scale_rhs.remove(r);
        }
        let v = volume
            .or(packing.box_volume())
            .ok_or_else(|| FneError::setting("target.volume", "missing"))?;
        let rows = StressRows::new(2, v, angle_deg.unwrap_or(0.0));
        let coeffs = rows
            .coefficients(StressComponent::Anisotropy, packing)
            .into_iter()
            .map(|(i, c)| (i, c / p))
            .collect();
        Ok(Anisotropy {
            free: net,
            coeffs,
            pressure: p,
        })
    }

    /// tau(f).
    pub fn eval(&self, f: &[f64]) -> f64 {
        self.coeffs.iter().map(|&(i, c)| c * f[i]).sum()
    }

    /// The ensemble at fixed tau.
    pub fn at(&self, tau: f64) -> ForceNetwork {
        let mut net = self.free.clone();
        net.scale.push_row(self.coeffs.clone());
        net.scale_names.push("anisotropy".into());
        net.scale_rhs.push(tau);
        net.name = format!("{} at tau = {tau}", self.free.name);
        net
    }

    /// The free polytope restricted to lo <= tau <= hi.
    pub fn window(&self, lo: f64, hi: f64) -> ForceNetwork {
        let mut net = self.free.clone();
        net.inequalities.push(Inequality {
            name: "tau <= hi".into(),
            coeffs: self.coeffs.clone(),
            upper: hi,
        });
        net.inequalities.push(Inequality {
            name: "tau >= lo".into(),
            coeffs: self.coeffs.iter().map(|&(i, c)| (i, -c)).collect(),
            upper: -lo,
        });
        net
    }

    /// The exact range [tau_min, tau_max] over which repulsive networks exist (two LPs).
    pub fn range(&self) -> Result<(f64, f64)> {
        let s = InteriorSettings::default();
        let hi = interior::maximise(&self.free, &self.coeffs, &s)?;
        let neg: Vec<(usize, f64)> = self.coeffs.iter().map(|&(i, c)| (i, -c)).collect();
        let lo = interior::maximise(&self.free, &neg, &s)?;
        Ok((self.eval(&lo.x), self.eval(&hi.x)))
    }
}

/// Default [`ScanSettings::shared_fraction`]: consecutive windows aim to share 1/8 of a
/// window's samples (see [`omega_curve`] for why).
pub const DEFAULT_SHARED_FRACTION: f64 = 0.125;
/// Default [`ScanSettings::min_shared`].
pub const DEFAULT_MIN_SHARED: u64 = 50;
/// Default [`ScanSettings::max_windows`] as a multiple of the nominal `windows`.
pub const DEFAULT_MAX_WINDOWS_FACTOR: usize = 4;

/// Settings of a scan.
#[derive(Debug, Clone, Serialize)]
pub struct ScanSettings {
    /// Anisotropies sampled at fixed tau: `steps` values from `from` to `to` inclusive.
    pub from: f64,
    pub to: f64,
    pub steps: usize,
    /// Nominal umbrella windows spanning [from, to] for ln Omega; 0 disables. With
    /// `bins_per_window` it sets the global tau grid (`(windows - 1) * step + bins_per_window`
    /// bins, `step = bins_per_window - bins_per_window / 4`), which is also the layout used
    /// where the density of tau is flat enough; the actual windows are placed adaptively.
    pub windows: usize,
    /// tau bins per (nominal) window (neighbouring windows share a quarter of their bins).
    pub bins_per_window: usize,
    /// Most windows the adaptive placement may use before giving up with
    /// [`FneError::ScanWindows`]; 0: [`DEFAULT_MAX_WINDOWS_FACTOR`] x `windows`.
    pub max_windows: usize,
    /// Counts wanted in the bins shared by consecutive windows, on each side, as a fraction of
    /// a window's recorded samples (at least `min_shared`).
    pub shared_fraction: f64,
    /// Fewest counts accepted in the shared bins on either side when the fraction cannot be
    /// reached even with one-bin advances or the narrowest window.
    pub min_shared: u64,
    /// Place the windows adaptively (default). `false`: the fixed nominal layout of earlier
    /// versions (exactly `windows` windows, each advancing by the nominal step), which fails
    /// where a window's shared bins are empty.
    pub adaptive: bool,
    pub sample: SampleSettings,
}

impl Default for ScanSettings {
    /// A scan over the (empty) range [0, 0]: set `from` and `to`.
    fn default() -> Self {
        ScanSettings {
            from: 0.0,
            to: 0.0,
            steps: 9,
            windows: 10,
            bins_per_window: 8,
            max_windows: 0,
            shared_fraction: DEFAULT_SHARED_FRACTION,
            min_shared: DEFAULT_MIN_SHARED,
            adaptive: true,
            sample: SampleSettings::default(),
        }
    }
}

/// Moments at one fixed anisotropy.
#[derive(Debug, Clone, Serialize)]
pub struct ScanPoint {
    pub tau: f64,
    pub dimension: usize,
    pub implicit_zeros: usize,
    pub classes: Vec<ClassMoments>,
    /// Force-weighted fabric (1/N_c) sum_c <f_c> u_c u_c^T: [xx, yy, xy].
    pub fabric: [f64; 3],
    /// <f cos^2 phi> / <f> over all contacts, phi the angle to the (rotated) x axis.
    pub f_cos2_over_f: f64,
    pub error: Option<String>,
}

/// Mean and variance of one class at one tau.
#[derive(Debug, Clone, Serialize)]
pub struct ClassMoments {
    pub name: String,
    pub mean: f64,
    pub mean_se: f64,
    pub variance: f64,
    pub ess_second_moment: f64,
}

/// ln Omega(tau) - ln Omega(tau_ref) on a grid.
#[derive(Debug, Clone, Serialize)]
pub struct OmegaCurve {
    pub tau_lo: Vec<f64>,
    pub tau_hi: Vec<f64>,
    pub ln_omega: Vec<f64>,
    /// Standard error of ln Omega(tau) - ln Omega(tau_ref): the two bins' own errors and the
    /// errors of the stitching offsets between their windows (0 at the reference bin).
    pub ln_omega_se: Vec<f64>,
    pub counts: Vec<u64>,
    /// tau at which ln Omega is set to 0 (the bin containing 0, else the first bin).
    pub tau_ref: f64,
    /// The umbrella windows actually used, in placement order (lowest first).
    pub windows: Vec<ScanWindow>,
}

/// One umbrella window of [`omega_curve`] as placed and sampled.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ScanWindow {
    /// The window's walls: lo <= tau <= hi.
    pub lo: f64,
    pub hi: f64,
    /// Its first bin on the global grid and its number of bins.
    pub first_bin: usize,
    pub bins: usize,
    /// Recorded samples in the accepted sampling (chains x samples per chain).
    pub samples: u64,
    /// Fewer bins than the nominal window (other than clipped at the end of the grid).
    pub narrowed: bool,
    /// Samplings of this window: 1, plus one per narrowing and resampling.
    pub attempts: usize,
    /// Bins shared with the previous window (0 for the first window).
    pub shared_bins: usize,
    /// Counts of the previous window and of this window in those shared bins.
    pub shared_counts_previous: u64,
    pub shared_counts: u64,
}

/// Sample the fixed-anisotropy ensembles of a scan.
pub fn fixed_tau_points(an: &Anisotropy, packing: &Packing, s: &ScanSettings) -> Vec<ScanPoint> {
    let taus: Vec<f64> = if s.steps <= 1 {
        vec![s.from]
    } else {
        (0..s.steps)
            .map(|j| s.from + (s.to - s.from) * j as f64 / (s.steps - 1) as f64)
            .collect()
    };
    let angle = match &packing.target {
        TargetSpec::Stress { angle_deg, .. } => angle_deg.unwrap_or(0.0).to_radians(),
        _ => 0.0,
    };
    taus.iter()
        .map(|&tau| match run::sample(an.at(tau), &s.sample) {
            Ok((setup, run, res)) => {
                let n = setup.network.n_forces();
                let mut mean_f = vec![0.0; n];
                let total: f64 = run.observations.iter().map(|o| o.samples as f64).sum();
                for o in &run.observations {
                    for (m, t) in mean_f.iter_mut().zip(o.force_totals(n)) {
                        *m += t / total;
                    }
                }
                let (c, sn) = (angle.cos(), angle.sin());
                let mut fab = [0.0; 3];
                let mut fsum = 0.0;
                for (i, ct) in packing.contacts.iter().enumerate() {
                    let u = &ct.direction;
                    let (x, y) = (c * u[0] + sn * u[1], -sn * u[0] + c * u[1]);
                    fab[0] += mean_f[i] * x * x / n as f64;
                    fab[1] += mean_f[i] * y * y / n as f64;
                    fab[2] += mean_f[i] * x * y / n as f64;
                    fsum += mean_f[i] / n as f64;
                }
                ScanPoint {
                    tau,
                    dimension: setup.nullspace.dimension,
                    implicit_zeros: setup.implicit_zeros.len(),
                    classes: res
                        .classes
                        .iter()
                        .map(|c| ClassMoments {
                            name: c.name.clone(),
                            mean: c.mean,
                            mean_se: c.mean_se,
                            variance: c.variance,
                            ess_second_moment: c.second_moment_diag.ess_bulk,
                        })
                        .collect(),
                    fabric: fab,
                    f_cos2_over_f: fab[0] / fsum,
                    error: None,
                }
            }
            Err(e) => ScanPoint {
                tau,
                dimension: 0,
                implicit_zeros: 0,
                classes: Vec::new(),
                fabric: [f64::NAN; 3],
                f_cos2_over_f: f64::NAN,
                error: Some(e.to_string()),
            },
        })
        .collect()
}

/// Per-window tau histograms: counts per global bin and per batch.
struct WindowHistogram {
    first_bin: usize,
    counts: Vec<u64>,
    batch_counts: Vec<Vec<u64>>,
}

/// Sample one window of the free polytope and histogram tau on the global grid.
#[allow(clippy::too_many_arguments)]
fn sample_window(
    an: &Anisotropy,
    lo: f64,
    hi: f64,
    first_bin: usize,
    nbins: usize,
    width: f64,
    grid_lo: f64,
    s: &SampleSettings,
    stream: usize,
) -> Result<WindowHistogram> {
    let net = an.window(lo, hi);
    let settings = SampleSettings {
        exact_fmax_limit: 0,
        ..s.clone()
    };
    let setup = run::prepare(net, &settings)?;
    let p = &setup.polytope;
    let k = settings.moves_per_sweep(&setup);
    let chains: Vec<(Vec<u64>, Vec<Vec<u64>>)> = (0..s.chains)
        .into_par_iter()
        .map(|c| -> Result<(Vec<u64>, Vec<Vec<u64>>)> {
            // window streams: a seed of their own, chain index stream * chains + c
            let mut st = p.start_chain(chain_rng(
                s.seed ^ 0x5ca7_0000_0000_0000,
                stream * s.chains + c,
            ));
            let mut scratch = Scratch::default();
            st.advance(p, &setup.chain, s.burn_in_sweeps * k, &mut scratch)?;
            let mut counts = vec![0u64; nbins];
            let mut batches = vec![vec![0u64; nbins]; s.n_batches];
            let per_batch = (s.samples_per_chain / s.n_batches as u64).max(1);
            for t in 0..s.samples_per_chain {
                st.advance(p, &setup.chain, s.thin_sweeps * k, &mut scratch)?;
                let tau = an.eval(&st.f);
                let g = ((tau - grid_lo) / width).floor();
                if g >= first_bin as f64 && g < (first_bin + nbins) as f64 {
                    let b = g as usize - first_bin;
                    counts[b] += 1;
                    batches[((t / per_batch) as usize).min(s.n_batches - 1)][b] += 1;
                }
            }
            Ok((counts, batches))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut counts = vec![0u64; nbins];
    let mut batch_counts = Vec::new();
    for (c, b) in chains {
        for i in 0..nbins {
            counts[i] += c[i];
        }
        batch_counts.extend(b);
    }
    Ok(WindowHistogram {
        first_bin,
        counts,
        batch_counts,
    })
}

/// ln of the window-normalised density in each bin, with its standard error (batch means),
/// or None for an empty bin.
fn ln_density(w: &WindowHistogram) -> Vec<Option<(f64, f64)>> {
    (0..w.counts.len())
        .map(|b| ln_fraction(w, b..b + 1))
        .collect()
}

/// ln of the fraction of a window's samples in its (local) bins `r`, with its standard error:
/// batch means over all chains' batches of the fraction (so correlated neighbouring bins are
/// counted once), but at least the error of independent samples, the multinomial
/// sqrt((1 - p) / c) (not the Poisson 1/sqrt(c), which overstates it for bins holding most of
/// a narrow window), and never 0. None if no sample fell there.
fn ln_fraction(w: &WindowHistogram, r: std::ops::Range<usize>) -> Option<(f64, f64)> {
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
fn combination_variance(w: &WindowHistogram, terms: &[(std::ops::Range<usize>, f64)]) -> f64 {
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
fn counts_in(w: &WindowHistogram, a: usize, b: usize) -> u64 {
    let top = w.first_bin + w.counts.len();
    (a.max(w.first_bin)..b.min(top))
        .map(|g| w.counts[g - w.first_bin])
        .sum()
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
///   Z); each bin is the inverse-variance weighted mean of the windows covering it. Its error relative to the reference bin counts
///   the offsets between the two bins' windows once, and within each window the correlation
///   of the fractions involved (batch means of their linear combination).
///
/// Why K = N/8: in a steep tail, a window of N samples advances by about
/// x ln(1/q) / (m + 1) (density ~ x^m, q = K/N), and each offset has a variance ~ 2/(qN); the
/// variance of ln Omega per unit of tau and of total samples is smallest at ln(1/q) = 2
/// (q ~ 0.14) and flat around it. In a flat stretch the top quarter of a window holds 1/4 of its
/// samples, so q = 1/8 keeps the nominal layout unless the density falls (or rises) by about a
/// factor 2 across a window. The floor of 50 counts keeps the Poisson error of a shared bin
/// below ~0.15 in ln and gives the batch-means errors a few counts per batch.
///
/// Errors ([`FneError::ScanWindows`], naming tau): fewer than `min_shared` counts leave the
/// lowest bin of a window (the density falls by more than the samples resolve within a bin),
/// a window narrowed to its minimum still has fewer than `min_shared` counts in the shared
/// bins (it rises that steeply), or `max_windows` windows do not reach `to`.
pub fn omega_curve(an: &Anisotropy, s: &ScanSettings) -> Result<OmegaCurve> {
    let nw = s.windows.max(1);
    let per = s.bins_per_window.max(4);
    let overlap = (per / 4).max(1);
    let step = per - overlap; // bins by which consecutive nominal windows advance
    let total_bins = step * (nw - 1) + per;
    let width = (s.to - s.from) / total_bins as f64;
    let max_windows = if s.max_windows == 0 {
        DEFAULT_MAX_WINDOWS_FACTOR * nw
    } else {
        s.max_windows
    };
    if max_windows < nw {
        return Err(FneError::setting(
            "max_windows",
            format!("{max_windows} is fewer than the nominal {nw} windows"),
        ));
    }
    if !(s.from.is_finite() && s.to.is_finite()) || s.from >= s.to {
        return Err(FneError::setting(
            "from/to",
            format!("need finite from < to, got {} and {}", s.from, s.to),
        ));
    }
    if s.shared_fraction.is_nan() || s.shared_fraction <= 0.0 || s.shared_fraction >= 1.0 {
        return Err(FneError::setting(
            "shared_fraction",
            format!("must lie in (0, 1), got {}", s.shared_fraction),
        ));
    }
    if s.min_shared == 0 {
        return Err(FneError::setting("min_shared", "must be at least 1"));
    }
    let n_samples = s.sample.chains as u64 * s.sample.samples_per_chain;
    let k_floor = s.min_shared;
    let k_target = k_floor.max((s.shared_fraction * n_samples as f64).ceil() as u64);
    let tau_at = |g: usize| s.from + g as f64 * width;
    let advice = "use more samples per window (--samples), finer bins (more --windows or \
                  --bins-per-window)";

    let mut windows: Vec<WindowHistogram> = Vec::new();
    let mut dens: Vec<Vec<Option<(f64, f64)>>> = Vec::new();
    let mut offset: Vec<f64> = Vec::new(); // ln offset of each window against window 0
    let mut reports: Vec<ScanWindow> = Vec::new();
    let mut first = 0usize;
    let mut start_bins = per;
    loop {
        let w = windows.len();
        // bins [first, prev_top) are shared with the previous window
        let prev_top = windows
            .last()
            .map_or(first, |p| p.first_bin + p.counts.len());
        let shared = prev_top - first;
        let room = total_bins - first;
        let n_min = 2.max(shared + 1).min(room);
        let mut n = start_bins.min(room).max(n_min);
        let mut attempts = 0;
        let (hist, own) = loop {
            attempts += 1;
            let lo = s.from + first as f64 * width;
            let hi = lo + n as f64 * width;
            let h = sample_window(an, lo, hi, first, n, width, s.from, &s.sample, w)?;
            let own = counts_in(&h, first, prev_top);
            if w == 0 || !s.adaptive || own >= k_target || n <= n_min {
                break (h, own);
            }
            n = (n / 2).max(n_min);
        };
        if s.adaptive && w > 0 && own < k_floor {
            return Err(FneError::ScanWindows {
                tau: tau_at(prev_top),
                problem: format!(
                    "the density of tau rises faster than the samples resolve: window {w} \
                     [{:.6}, {:.6}] ({n} bins) has {own} of its {n_samples} samples in the \
                     {shared} bin(s) shared with window {} ({k_floor} needed); {advice}, or \
                     start the scan higher (--from)",
                    tau_at(first),
                    tau_at(first + n),
                    w - 1
                ),
            });
        }
        let d = ln_density(&hist);
        // stitch: with hard walls, the fractions of the two windows' samples in the shared
        // bins S are Z(S)/Z(w-1) and Z(S)/Z(w), so their ln ratio is the offset of window w
        let mut off = 0.0;
        if w > 0 {
            let p = &windows[w - 1];
            let a = ln_fraction(p, first - p.first_bin..prev_top - p.first_bin);
            let b = ln_fraction(&hist, 0..prev_top - first);
            match (a, b) {
                (Some((la, _)), Some((lb, _))) => off = offset[w - 1] + la - lb,
                _ => {
                    let fix = if s.adaptive {
                        advice.to_string()
                    } else {
                        "use more samples or fewer windows, or the adaptive placement (drop \
                         --fixed-windows)"
                            .to_string()
                    };
                    return Err(FneError::ScanWindows {
                        tau: tau_at(first),
                        problem: format!(
                            "windows {} and {w} share no populated bin (no samples of window \
                             {} in the {shared} shared bins): {fix}",
                            w - 1,
                            if a.is_none() { w - 1 } else { w }
                        ),
                    });
                }
            }
        }
        reports.push(ScanWindow {
            lo: s.from + first as f64 * width,
            hi: s.from + first as f64 * width + n as f64 * width,
            first_bin: first,
            bins: n,
            samples: n_samples,
            narrowed: n < per.min(room),
            attempts,
            shared_bins: shared,
            shared_counts_previous: windows.last().map_or(0, |p| counts_in(p, first, prev_top)),
            shared_counts: if w > 0 { own } else { 0 },
        });
        windows.push(hist);
        dens.push(d);
        offset.push(off);
        let top = first + n;
        if top >= total_bins {
            break;
        }
        if !s.adaptive {
            first += step;
            continue;
        }
        if windows.len() >= max_windows {
            return Err(FneError::ScanWindows {
                tau: tau_at(top),
                problem: format!(
                    "all {max_windows} windows (max_windows) were used and reached only tau = \
                     {:.6} of [{}, {}]: the density changes steeply there; raise \
                     --max-windows, {advice}, or end the scan lower (--to)",
                    tau_at(top),
                    s.from,
                    s.to
                ),
            });
        }
        // next start: the highest bin g with >= K counts of this window in [g, top)
        let c = &windows[w].counts;
        let max_advance = n - (n / 4).max(1);
        let mut tail = 0u64;
        let mut advance = None;
        for g in (first + 1..top).rev() {
            tail += c[g - first];
            if tail >= k_target {
                advance = Some((g - first).min(max_advance));
                break;
            }
        }
        let advance = match advance {
            Some(a) => a,
            None if tail >= k_floor => 1,
            None => {
                return Err(FneError::ScanWindows {
                    tau: tau_at(first + 1),
                    problem: format!(
                        "the density of tau falls faster than the samples resolve: window {w} \
                         [{:.6}, {:.6}] has only {tail} of its {n_samples} samples above its \
                         lowest bin ({k_floor} needed to place the next window); {advice}, or \
                         end the scan lower (--to)",
                        tau_at(first),
                        tau_at(top)
                    ),
                });
            }
        };
        first += advance;
        start_bins = (2 * n).min(per);
    }
    // Each bin is the inverse-variance weighted mean over the windows covering it (weights
    // a_w(g), summing to 1) of ln p_w(g) + off_w, with off_w = d_1 + ... + d_w and
    // d_i = ln P_{i-1}(S_i) - ln P_i(S_i). So ln[g] - ln[ref] is a sum over windows of
    // linear combinations of ln fractions of that window's samples: a_w(g) ln p_w(g)
    // - a_w(ref) ln p_w(ref) + (A_{w+1}(g) - A_{w+1}(ref)) ln P_w(S_{w+1})
    // - (A_w(g) - A_w(ref)) ln P_w(S_w), where A_i = sum_{w >= i} a_w. Windows are
    // independent; within a window these fractions are correlated (a chain that lingers at
    // one end of the window moves them all), so each combination's variance is taken from
    // batch means of the combination itself (see `combination_variance`).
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
    // reference: the bin containing tau = 0, else the first populated bin
    let gref = if s.from <= 0.0 && 0.0 < s.to {
        ((0.0 - s.from) / width).floor() as usize
    } else {
        ln.iter().position(|x| x.is_finite()).unwrap_or(0)
    };
    let lref = ln[gref];
    let ln_omega: Vec<f64> = ln.iter().map(|x| x - lref).collect();
    let ln_omega_se: Vec<f64> = (0..total_bins)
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
        .collect();
    Ok(OmegaCurve {
        tau_lo: (0..total_bins).map(|g| s.from + g as f64 * width).collect(),
        tau_hi: (0..total_bins)
            .map(|g| s.from + (g + 1) as f64 * width)
            .collect(),
        ln_omega,
        ln_omega_se,
        counts,
        tau_ref: s.from + (gref as f64 + 0.5) * width,
        windows: reports,
    })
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
    let width = (to - from) / nbins as f64;
    let w = sample_window(an, lo, hi, 0, nbins, width, from, s, 1 << 20)?;
    let d = ln_density(&w);
    Ok((
        d.iter()
            .map(|x| x.map_or(f64::NEG_INFINITY, |v| v.0))
            .collect(),
        d.iter().map(|x| x.map_or(f64::NAN, |v| v.1)).collect(),
        w.counts,
    ))
}
