//! Yield surfaces of an ensemble of packings: K generated packings (`"jammed --n 256 --seed
//! 1..20"`, `"diluted --n 16 --dilution 0.1 --seed 1..20"`) or a list of files, each reduced
//! to its friction-angle summary, and the mean and spread over the ensemble.

use super::{phi_stats, yield_surface, AngleRow, Fabric, Need, SectionShear, Stats, YieldSettings};
use crate::error::{FneError, Result};
use crate::geometry::generate::jammed::{jammed, Density, JammedSettings, RadiusLaw};
use crate::geometry::{generate, Packing};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The packings of an ensemble.
#[derive(Debug, Clone, PartialEq)]
pub enum EnsembleSpec {
    /// Jammed packings from the generator, one per seed (the other settings shared).
    Jammed {
        /// Generator settings; `seed` is replaced by each of `seeds`.
        settings: JammedSettings,
        /// Seeds, in order.
        seeds: Vec<u64>,
    },
    /// Bond-diluted triangular lattices, one per seed.
    Diluted {
        /// n x n disks.
        n: usize,
        /// Fraction of bonds removed, [0, 1/3).
        dilution: f64,
        /// Seeds, in order.
        seeds: Vec<u64>,
    },
    /// Packing files, in order.
    Files(Vec<PathBuf>),
}

fn spec_error(spec: &str, why: impl Into<String>) -> FneError {
    FneError::setting("--ensemble", format!("{spec:?}: {}", why.into()))
}

fn parse_seeds(spec: &str, s: &str) -> Result<Vec<u64>> {
    let one = |t: &str| {
        t.parse::<u64>()
            .map_err(|_| spec_error(spec, format!("seed {t:?} is not a non-negative integer")))
    };
    let seeds: Vec<u64> = match s.split_once("..") {
        Some((a, b)) => {
            let (a, b) = (one(a)?, one(b.trim_start_matches('='))?);
            if b < a {
                return Err(spec_error(spec, format!("seed range {s} is empty")));
            }
            if b - a >= 100_000 {
                return Err(spec_error(spec, format!("seed range {s} is too long")));
            }
            (a..=b).collect()
        }
        None => s.split(',').map(one).collect::<Result<_>>()?,
    };
    Ok(seeds)
}

impl EnsembleSpec {
    /// Parse a generator spec: `jammed --n N --seed A..B [--radii LAW] [--dphi D | --phi P]`
    /// or `diluted --n N --dilution D --seed A..B` (`--seed` also takes `A` or `A,B,C`).
    /// Errors name `--ensemble`, the option and what is wrong.
    pub fn parse(spec: &str) -> Result<EnsembleSpec> {
        let tokens: Vec<&str> = spec.split_whitespace().collect();
        let Some((&kind, rest)) = tokens.split_first() else {
            return Err(spec_error(spec, "empty generator spec"));
        };
        if rest.len() % 2 != 0 {
            return Err(spec_error(
                spec,
                "expected --option VALUE pairs after the generator",
            ));
        }
        let mut opts: Vec<(&str, &str)> = Vec::new();
        for pair in rest.chunks(2) {
            if !pair[0].starts_with("--") {
                return Err(spec_error(spec, format!("{:?} is not an option", pair[0])));
            }
            if opts.iter().any(|(k, _)| *k == pair[0]) {
                return Err(spec_error(spec, format!("{} given twice", pair[0])));
            }
            opts.push((pair[0], pair[1]));
        }
        let get = |k: &str| opts.iter().find(|(o, _)| *o == k).map(|(_, v)| *v);
        let allowed: &[&str] = match kind {
            "jammed" => &["--n", "--seed", "--radii", "--dphi", "--phi"],
            "diluted" => &["--n", "--seed", "--dilution"],
            _ => {
                return Err(spec_error(
                    spec,
                    format!("unknown generator {kind:?} (jammed or diluted)"),
                ))
            }
        };
        if let Some((k, _)) = opts.iter().find(|(k, _)| !allowed.contains(k)) {
            return Err(spec_error(spec, format!("{kind} does not take {k}")));
        }
        let n: usize = get("--n")
            .ok_or_else(|| spec_error(spec, "--n is missing"))?
            .parse()
            .map_err(|_| spec_error(spec, "--n is not a positive integer"))?;
        let seeds = parse_seeds(spec, get("--seed").unwrap_or("1"))?;
        let float = |k: &str, v: &str| {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| spec_error(spec, format!("{k} {v:?} is not a finite number")))
        };
        match kind {
            "jammed" => {
                let mut s = JammedSettings::new(n);
                if let Some(r) = get("--radii") {
                    s.radii = RadiusLaw::parse(r).map_err(|e| spec_error(spec, e.to_string()))?;
                }
                match (get("--phi"), get("--dphi")) {
                    (Some(_), Some(_)) => {
                        return Err(spec_error(spec, "--phi and --dphi exclude each other"))
                    }
                    (Some(v), None) => s.density = Density::Phi(float("--phi", v)?),
                    (None, Some(v)) => s.density = Density::AboveJamming(float("--dphi", v)?),
                    (None, None) => {}
                }
                s.validate().map_err(|e| spec_error(spec, e.to_string()))?;
                Ok(EnsembleSpec::Jammed { settings: s, seeds })
            }
            _ => {
                let d =
                    get("--dilution").ok_or_else(|| spec_error(spec, "--dilution is missing"))?;
                let dilution = float("--dilution", d)?;
                if !(0.0..1.0 / 3.0).contains(&dilution) {
                    return Err(spec_error(spec, "--dilution must be in [0, 1/3)"));
                }
                if n < 2 {
                    return Err(spec_error(spec, "--n must be at least 2"));
                }
                Ok(EnsembleSpec::Diluted { n, dilution, seeds })
            }
        }
    }

    /// Number of packings.
    pub fn len(&self) -> usize {
        match self {
            EnsembleSpec::Jammed { seeds, .. } | EnsembleSpec::Diluted { seeds, .. } => seeds.len(),
            EnsembleSpec::Files(f) => f.len(),
        }
    }

    /// True if there are no packings.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The label of packing `k` (the seed or the file name), without generating it.
    pub fn label(&self, k: usize) -> String {
        match self {
            EnsembleSpec::Jammed { seeds, .. } | EnsembleSpec::Diluted { seeds, .. } => {
                format!("seed {}", seeds[k])
            }
            EnsembleSpec::Files(f) => f[k].display().to_string(),
        }
    }

    /// Packing `k` and its label (the seed or the file name).
    pub fn packing(&self, k: usize) -> Result<(String, Packing)> {
        match self {
            EnsembleSpec::Jammed { settings, seeds } => {
                let mut s = settings.clone();
                s.seed = seeds[k];
                let j = jammed(&s)?;
                let label = format!("seed {}", seeds[k]);
                Ok((
                    label.clone(),
                    Packing::from_file(j.file, Path::new(&label))?,
                ))
            }
            EnsembleSpec::Diluted { n, dilution, seeds } => {
                let f = generate::diluted::disordered(*n, seeds[k], *dilution)?;
                let label = format!("seed {}", seeds[k]);
                Ok((label.clone(), Packing::from_file(f, Path::new(&label))?))
            }
            EnsembleSpec::Files(f) => Ok((f[k].display().to_string(), Packing::load(&f[k])?)),
        }
    }
}

/// One packing of an ensemble, reduced to its yield summary.
#[derive(Debug, Clone, Serialize)]
pub struct EnsembleMember {
    /// The seed or file.
    pub label: String,
    /// Number of particles.
    pub n_particles: usize,
    /// Number of contact forces.
    pub n_forces: usize,
    /// Support LPs solved.
    pub n_lps: usize,
    /// Vertices of the polygon.
    pub n_vertices: usize,
    /// φ+ over the sampled angles (degrees).
    pub phi_plus: Stats,
    /// φ− over the sampled angles (degrees).
    pub phi_minus: Stats,
    /// Exact min of τ_c over θ.
    pub tau_c_min: f64,
    /// Exact max of τ_c over θ.
    pub tau_c_max: f64,
    /// (τ_c_max − τ_c_min)/(τ_c_max + τ_c_min).
    pub anisotropy: f64,
    /// Two-fold harmonic of τ_c(θ) (see [`super::Extremes::harmonic2`]).
    pub harmonic2: f64,
    /// Its direction, degrees in [0, 180).
    pub harmonic2_deg: f64,
    /// Contact-orientation anisotropy.
    pub fabric: Fabric,
    /// The per-angle rows (zero shear).
    #[serde(skip)]
    pub rows: Vec<AngleRow>,
}

/// Mean, standard deviation and standard error of the mean over the members.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Spread {
    /// Mean over the K packings.
    pub mean: f64,
    /// Sample standard deviation (K − 1 in the denominator; 0 for K = 1).
    pub std: f64,
    /// std / sqrt(K).
    pub se: f64,
}

impl Spread {
    /// The spread of `v` (NaN mean for an empty slice).
    pub fn of(v: &[f64]) -> Spread {
        let k = v.len() as f64;
        let mean = v.iter().sum::<f64>() / k;
        let var = if v.len() > 1 {
            v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (k - 1.0)
        } else {
            0.0
        };
        Spread {
            mean,
            std: var.sqrt(),
            se: (var / k).sqrt(),
        }
    }
}

/// The ensemble's summary.
#[derive(Debug, Clone, Serialize)]
pub struct EnsembleSummary {
    /// Number of packings K in the statistics.
    pub k: usize,
    /// Packings left out, by label: the isotropic load not strictly inside their yield
    /// surface (no repulsive network at isotropic stress: no friction angle), or a generated
    /// packing that failed for its seed (with the generator's message).
    pub excluded: Vec<String>,
    /// Mean number of particles.
    pub n_particles_mean: f64,
    /// Mean over θ of φ+ (degrees), over packings.
    pub phi_mean_deg: Spread,
    /// Exact min over θ of φ (degrees): arcsin τ_c_min.
    pub phi_min_deg: Spread,
    /// Exact max over θ of φ (degrees).
    pub phi_max_deg: Spread,
    /// Anisotropy of the yield surface.
    pub anisotropy: Spread,
    /// Two-fold harmonic of τ_c(θ).
    pub harmonic2: Spread,
    /// Contact-orientation anisotropy.
    pub fabric_anisotropy: Spread,
    /// Pearson correlation over packings of `harmonic2` with the fabric anisotropy (NaN for
    /// K < 3 or no spread).
    pub harmonic2_fabric_correlation: f64,
    /// Mean |angle difference| (degrees, in [0, 90]) between the harmonic's direction and the
    /// fabric's major direction; 45 means unrelated.
    pub harmonic2_fabric_angle_deg: f64,
}

/// Result of [`ensemble_yield`].
#[derive(Debug, Clone, Serialize)]
pub struct YieldEnsemble {
    /// One entry per packing, in order.
    pub members: Vec<EnsembleMember>,
    /// Mean and spread.
    pub summary: EnsembleSummary,
    /// The sampled loading angles, degrees.
    pub angles: Vec<f64>,
}

fn correlation(a: &[f64], b: &[f64]) -> f64 {
    let (sa, sb) = (Spread::of(a), Spread::of(b));
    if a.len() < 3 || sa.std == 0.0 || sb.std == 0.0 {
        return f64::NAN;
    }
    let c: f64 = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - sa.mean) * (y - sb.mean))
        .sum::<f64>()
        / (a.len() as f64 - 1.0);
    c / (sa.std * sb.std)
}

/// The yield surface (zero shear in the loading axes) of each packing of `spec` at the
/// angles `angles` (degrees), and their mean and spread. `progress(k, member)` is called
/// after each packing that enters the statistics; a packing whose isotropic load is not
/// strictly inside its surface has no friction angle, and one that carries no pressure at
/// all ([`FneError::Infeasible`]) has no surface: both are listed in
/// [`EnsembleSummary::excluded`] (with the reason for the latter). Errors: an empty ensemble (or all excluded), and every
/// error of [`yield_surface`] naming the packing.
pub fn ensemble_yield(
    spec: &EnsembleSpec,
    angles: &[f64],
    settings: &YieldSettings,
    mut progress: impl FnMut(usize, &EnsembleMember),
) -> Result<YieldEnsemble> {
    settings.validate()?;
    if spec.is_empty() {
        return Err(FneError::setting("--ensemble", "no packings"));
    }
    let mut members = Vec::with_capacity(spec.len());
    let mut excluded = Vec::new();
    for k in 0..spec.len() {
        let (label, p) = match spec.packing(k) {
            Ok(x) => x,
            // A generated packing can fail for its seed (e.g. no contacts beyond the
            // isostatic count): that packing has no ensemble, the others do.
            Err(e) if !matches!(spec, EnsembleSpec::Files(_)) => {
                excluded.push(format!("{}: {e}", spec.label(k)));
                continue;
            }
            Err(e) => return Err(e),
        };
        let ctx = |e: FneError| FneError::setting("--ensemble", format!("packing {label}: {e}"));
        let need = Need::Angles {
            angles: angles.to_vec(),
            shear: SectionShear::Zero,
        };
        let s = match yield_surface(&p, &need, settings) {
            Ok(s) => s,
            // No repulsive network carries even the pressure (e.g. a diluted lattice past
            // the repulsive rigidity threshold): the packing has no yield surface at all.
            Err(e @ FneError::Infeasible(_)) => {
                excluded.push(format!("{label}: {e}"));
                continue;
            }
            Err(e) => return Err(ctx(e)),
        };
        let rows = s.rows(angles, SectionShear::Zero);
        let (pp, pm) = phi_stats(&rows);
        let (Some(pp), Some(pm), Some(ex)) = (pp, pm, s.extremes.as_ref()) else {
            // No repulsive network at isotropic stress (small packings): no friction angle.
            excluded.push(label);
            continue;
        };
        let m = EnsembleMember {
            label,
            n_particles: s.n_particles,
            n_forces: s.n_forces,
            n_lps: s.support.len(),
            n_vertices: s.hull.len(),
            phi_plus: pp,
            phi_minus: pm,
            tau_c_min: ex.tau_c_min,
            tau_c_max: ex.tau_c_max,
            anisotropy: ex.anisotropy,
            harmonic2: ex.harmonic2,
            harmonic2_deg: ex.harmonic2_deg,
            fabric: s.fabric,
            rows,
        };
        progress(k, &m);
        members.push(m);
    }
    if members.is_empty() {
        return Err(FneError::setting(
            "--ensemble",
            "no packing of the ensemble carries the isotropic load strictly inside its yield surface",
        ));
    }
    let col = |f: &dyn Fn(&EnsembleMember) -> f64| members.iter().map(f).collect::<Vec<f64>>();
    let asin = |t: f64| t.clamp(-1.0, 1.0).asin().to_degrees();
    let h2 = col(&|m| m.harmonic2);
    let fab = col(&|m| m.fabric.anisotropy);
    let dang: Vec<f64> = col(&|m| {
        let d = (m.harmonic2_deg - m.fabric.angle_deg).rem_euclid(180.0);
        d.min(180.0 - d)
    });
    let summary = EnsembleSummary {
        k: members.len(),
        excluded,
        n_particles_mean: Spread::of(&col(&|m| m.n_particles as f64)).mean,
        phi_mean_deg: Spread::of(&col(&|m| m.phi_plus.mean)),
        phi_min_deg: Spread::of(&col(&|m| asin(m.tau_c_min))),
        phi_max_deg: Spread::of(&col(&|m| asin(m.tau_c_max))),
        anisotropy: Spread::of(&col(&|m| m.anisotropy)),
        harmonic2: Spread::of(&h2),
        fabric_anisotropy: Spread::of(&fab),
        harmonic2_fabric_correlation: correlation(&h2, &fab),
        harmonic2_fabric_angle_deg: Spread::of(&dang).mean,
    };
    Ok(YieldEnsemble {
        members,
        summary,
        angles: angles.to_vec(),
    })
}
