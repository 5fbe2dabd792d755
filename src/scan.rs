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
use crate::interior::{self, InteriorSettings};
use crate::pipeline::{self, SampleSettings};
use crate::sampler::{chain_rng, Scratch};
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

/// Settings of a scan.
#[derive(Debug, Clone, Serialize)]
pub struct ScanSettings {
    /// Anisotropies sampled at fixed tau: `steps` values from `from` to `to` inclusive.
    pub from: f64,
    pub to: f64,
    pub steps: usize,
    /// Umbrella windows spanning [from, to] for ln Omega; 0 disables.
    pub windows: usize,
    /// tau bins per window (neighbouring windows share a quarter of their bins each side).
    pub bins_per_window: usize,
    pub sample: SampleSettings,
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
    pub ln_omega_se: Vec<f64>,
    pub counts: Vec<u64>,
    /// tau at which ln Omega is set to 0 (the bin containing 0, else the first bin).
    pub tau_ref: f64,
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
        .map(|&tau| match pipeline::sample(an.at(tau), &s.sample) {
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
    let setup = pipeline::prepare(net, &settings)?;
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
    let nb = w.counts.len();
    let totals: Vec<f64> = w
        .batch_counts
        .iter()
        .map(|b| b.iter().sum::<u64>() as f64)
        .collect();
    let total: f64 = w.counts.iter().sum::<u64>() as f64;
    (0..nb)
        .map(|b| {
            if w.counts[b] == 0 {
                return None;
            }
            let p = w.counts[b] as f64 / total;
            let est: Vec<f64> = w
                .batch_counts
                .iter()
                .zip(&totals)
                .filter(|(_, &t)| t > 0.0)
                .map(|(bc, &t)| bc[b] as f64 / t)
                .collect();
            let m = est.len() as f64;
            let mu = est.iter().sum::<f64>() / m;
            let var = est.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (m - 1.0).max(1.0) / m;
            // a bin seen only in one batch gets at least the Poisson error
            let se = (var.sqrt() / p).max(1.0 / (w.counts[b] as f64).sqrt());
            Some((p.ln(), se))
        })
        .collect()
}

/// ln Omega(tau) over [from, to] by overlapping umbrella windows.
pub fn omega_curve(an: &Anisotropy, s: &ScanSettings) -> Result<OmegaCurve> {
    let nw = s.windows.max(1);
    let per = s.bins_per_window.max(4);
    let overlap = (per / 4).max(1);
    let step = per - overlap; // bins by which consecutive windows advance
    let total_bins = step * (nw - 1) + per;
    let width = (s.to - s.from) / total_bins as f64;
    let mut windows = Vec::new();
    for w in 0..nw {
        let first = w * step;
        let lo = s.from + first as f64 * width;
        let hi = lo + per as f64 * width;
        windows.push(sample_window(
            an, lo, hi, first, per, width, s.from, &s.sample, w,
        )?);
    }
    // stitch: offsets from inverse-variance weighted differences over the shared bins
    let dens: Vec<Vec<Option<(f64, f64)>>> = windows.iter().map(ln_density).collect();
    let mut offset = vec![(0.0f64, 0.0f64); nw]; // (value, variance)
    for w in 1..nw {
        let (mut num, mut den) = (0.0, 0.0);
        for g in windows[w].first_bin..windows[w - 1].first_bin + per {
            let a = dens[w - 1][g - windows[w - 1].first_bin];
            let b = dens[w][g - windows[w].first_bin];
            if let (Some((la, sa)), Some((lb, sb))) = (a, b) {
                let v = sa * sa + sb * sb;
                num += (la - lb) / v;
                den += 1.0 / v;
            }
        }
        if den == 0.0 {
            return Err(FneError::Numerical {
                stage: "ln Omega stitching".into(),
                detail: format!(
                    "windows {} and {w} share no populated bin: use more samples or fewer windows",
                    w - 1
                ),
            });
        }
        offset[w] = (offset[w - 1].0 + num / den, offset[w - 1].1 + 1.0 / den);
    }
    let mut ln = vec![f64::NEG_INFINITY; total_bins];
    let mut se = vec![f64::NAN; total_bins];
    let mut counts = vec![0u64; total_bins];
    for g in 0..total_bins {
        let (mut num, mut den, mut var_off) = (0.0, 0.0, 0.0);
        for (w, win) in windows.iter().enumerate() {
            if g >= win.first_bin && g < win.first_bin + per {
                counts[g] += win.counts[g - win.first_bin];
                if let Some((l, e)) = dens[w][g - win.first_bin] {
                    let v = e * e;
                    num += (l + offset[w].0) / v;
                    den += 1.0 / v;
                    var_off += offset[w].1 / v;
                }
            }
        }
        if den > 0.0 {
            ln[g] = num / den;
            se[g] = (1.0 / den + var_off / den).sqrt();
        }
    }
    // reference: the bin containing tau = 0, else the first populated bin
    let gref = if s.from <= 0.0 && 0.0 < s.to {
        ((0.0 - s.from) / width).floor() as usize
    } else {
        ln.iter().position(|x| x.is_finite()).unwrap_or(0)
    };
    let (lref, sref) = (ln[gref], se[gref]);
    let ln_omega: Vec<f64> = ln.iter().map(|x| x - lref).collect();
    let ln_omega_se: Vec<f64> = se.iter().map(|e| (e * e + sref * sref).sqrt()).collect();
    Ok(OmegaCurve {
        tau_lo: (0..total_bins).map(|g| s.from + g as f64 * width).collect(),
        tau_hi: (0..total_bins)
            .map(|g| s.from + (g + 1) as f64 * width)
            .collect(),
        ln_omega,
        ln_omega_se,
        counts,
        tau_ref: s.from + (gref as f64 + 0.5) * width,
    })
}

/// Histogram of tau in the free polytope without windows (for cross-checks), as ln density
/// relative to the bin of `tau_ref`, on the grid `[from, to)` with `nbins` bins.
pub fn direct_ln_omega(
    an: &Anisotropy,
    from: f64,
    to: f64,
    nbins: usize,
    s: &SampleSettings,
) -> Result<(Vec<f64>, Vec<f64>, Vec<u64>)> {
    let width = (to - from) / nbins as f64;
    // |tau| <= 1 for every repulsive network, so the window [-1, 1] does not restrict it
    let w = sample_window(an, -1.0, 1.0, 0, nbins, width, from, s, 1 << 20)?;
    let d = ln_density(&w);
    Ok((
        d.iter()
            .map(|x| x.map_or(f64::NEG_INFINITY, |v| v.0))
            .collect(),
        d.iter().map(|x| x.map_or(f64::NAN, |v| v.1)).collect(),
        w.counts,
    ))
}
