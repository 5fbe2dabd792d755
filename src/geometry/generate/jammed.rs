//! Disordered jammed packings of frictionless soft disks in a periodic square box.
//!
//! Method (the standard "point J" protocol, O'Hern et al., PRE 68, 011306, 2003):
//! - `N` disks with radii from a [`RadiusLaw`] (mean or small radius 0.5, so the small
//!   diameter is the unit of length), uniform random centres from Xoshiro256++ seeded with
//!   `seed`;
//! - harmonic repulsion `U = Σ_{pairs} (1/2)(1 − d/σ)²` for `d < σ = r_i + r_j`, so the contact
//!   force is `f = (1/σ)(1 − d/σ)` (energy unit 1, mass 1 per disk);
//! - energy minimisation by FIRE (Bitzek et al., PRL 97, 170201, 2006, with the semi-implicit
//!   Euler integrator and half-step correction of FIRE 2.0, Guénolé et al. 2020), neighbours
//!   from a Verlet list built with a cell list;
//! - [`Density::Phi`]: one quench at the given packing fraction; [`Density::AboveJamming`]:
//!   compress/decompress (step halved at every change of direction) until the energy per disk
//!   of the minimum lies in `[1e-16, 2e-16]` (the jamming point φ_J of this configuration),
//!   then compress affinely by `dphi` and minimise again. The bisection's minimisations stop
//!   at net forces ≤ 1e-3 × the mean contact force (enough to classify the energy), the final
//!   one at [`JammedSettings::force_tol`].
//!
//! Contacts are the overlapping pairs of the final minimum; rattlers (disks with fewer than 3
//! contacts) are removed iteratively and keep their place in the file without contacts. The
//! soft forces of the remaining contacts balance every disk up to the FIRE tolerance, so they
//! are a repulsive member of the force network ensemble ([`JammedPacking::forces`]).
//!
//! Reproducibility: the same settings give the same bits. With the bidisperse and uniform
//! laws only `sqrt` and arithmetic are used (bit-for-bit across platforms, like
//! [`crate::geometry::generate`]); the log-normal law calls `ln`, `cos` and `exp` of the platform.

use crate::error::{FneError, Result};
use crate::geometry::{
    min_image_shift, ContactSpec, PackingFile, ParticleSpec, TargetSpec, FORMAT_NAME,
    FORMAT_VERSION, MAX_PARTICLES,
};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::fmt;

/// Radius of the small disks (bidisperse) or mean radius (continuous laws).
pub const BASE_RADIUS: f64 = 0.5;
/// Energy-per-disk window that defines the jamming point in [`Density::AboveJamming`].
pub const JAMMING_WINDOW: (f64, f64) = (1e-16, 2e-16);
/// A minimum with less energy per disk than this is unjammed.
pub const UNJAMMED_ENERGY: f64 = 1e-16;
/// Disks with fewer contacts than this are rattlers (2D: d + 1).
pub const MIN_CONTACTS: usize = 3;

/// Distribution of the disk radii.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RadiusLaw {
    /// 50:50 mixture: the first `N/2` disks radius 0.5, the others `0.5 · ratio` (`ratio >= 1`).
    Bidisperse { ratio: f64 },
    /// Uniform with mean 0.5 and standard deviation `0.5 · polydispersity`
    /// (`0 < polydispersity < 1/√3`).
    Uniform { polydispersity: f64 },
    /// Log-normal with mean 0.5 and standard deviation `0.5 · polydispersity`
    /// (`0 < polydispersity <= 1`).
    LogNormal { polydispersity: f64 },
}

impl RadiusLaw {
    /// The glass-former default: bidisperse 50:50 with size ratio 1.4.
    pub const DEFAULT: RadiusLaw = RadiusLaw::Bidisperse { ratio: 1.4 };

    /// Parse `bidisperse`, `bidisperse:RATIO`, `uniform:POLYDISPERSITY` or
    /// `lognormal:POLYDISPERSITY` (polydispersity = standard deviation / mean of the radii).
    pub fn parse(s: &str) -> Result<RadiusLaw> {
        let bad = |problem: String| FneError::setting("radii", problem);
        let (kind, value) = match s.split_once(':') {
            Some((k, v)) => (k.trim(), Some(v.trim())),
            None => (s.trim(), None),
        };
        let number = |v: Option<&str>| -> Result<f64> {
            let v = v.ok_or_else(|| {
                bad(format!(
                    "'{kind}' needs a polydispersity, e.g. '{kind}:0.2' (std/mean of the radii)"
                ))
            })?;
            v.parse::<f64>()
                .map_err(|_| bad(format!("'{v}' in '{s}' is not a number")))
        };
        let law = match kind {
            "bidisperse" => RadiusLaw::Bidisperse {
                ratio: match value {
                    None => 1.4,
                    Some(_) => number(value)?,
                },
            },
            "uniform" => RadiusLaw::Uniform {
                polydispersity: number(value)?,
            },
            "lognormal" => RadiusLaw::LogNormal {
                polydispersity: number(value)?,
            },
            _ => {
                return Err(bad(format!(
                    "unknown law '{s}': use bidisperse, bidisperse:RATIO, uniform:P or lognormal:P"
                )))
            }
        };
        law.validate()?;
        Ok(law)
    }

    /// Reject parameters outside the documented ranges.
    pub fn validate(&self) -> Result<()> {
        let bad = |problem: String| Err(FneError::setting("radii", problem));
        match *self {
            RadiusLaw::Bidisperse { ratio } if !(ratio.is_finite() && (1.0..=10.0).contains(&ratio)) => {
                bad(format!("the bidisperse size ratio must be in [1, 10], found {ratio}"))
            }
            RadiusLaw::Uniform { polydispersity: p }
                if !(p.is_finite() && p > 0.0 && p < 1.0 / 3f64.sqrt()) =>
            {
                bad(format!(
                    "the uniform polydispersity must be in (0, 1/√3 ≈ 0.577) so that radii stay positive, found {p}"
                ))
            }
            RadiusLaw::LogNormal { polydispersity: p } if !(p.is_finite() && p > 0.0 && p <= 1.0) => {
                bad(format!("the log-normal polydispersity must be in (0, 1], found {p}"))
            }
            _ => Ok(()),
        }
    }

    /// Whether the law has two species (contacts are then labelled by species pair).
    pub fn is_bidisperse(&self) -> bool {
        matches!(self, RadiusLaw::Bidisperse { .. })
    }

    /// The `N` radii; the continuous laws draw from `rng` (one or two `next_u64` per disk).
    fn radii(&self, n: usize, rng: &mut Xoshiro256PlusPlus) -> Vec<f64> {
        match *self {
            RadiusLaw::Bidisperse { ratio } => (0..n)
                .map(|k| {
                    if k < n / 2 {
                        BASE_RADIUS
                    } else {
                        BASE_RADIUS * ratio
                    }
                })
                .collect(),
            RadiusLaw::Uniform { polydispersity } => {
                let w = 3f64.sqrt() * polydispersity;
                (0..n)
                    .map(|_| BASE_RADIUS * (1.0 + w * (2.0 * unit(rng) - 1.0)))
                    .collect()
            }
            RadiusLaw::LogNormal { polydispersity } => {
                let s2 = (1.0 + polydispersity * polydispersity).ln();
                let s = s2.sqrt();
                (0..n)
                    .map(|_| {
                        // Box–Muller; u1 in (0, 1].
                        let u1 = 1.0 - unit(rng);
                        let u2 = unit(rng);
                        let g = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                        BASE_RADIUS * (s * g - 0.5 * s2).exp()
                    })
                    .collect()
            }
        }
    }
}

impl fmt::Display for RadiusLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RadiusLaw::Bidisperse { ratio } => write!(f, "bidisperse:{ratio}"),
            RadiusLaw::Uniform { polydispersity } => write!(f, "uniform:{polydispersity}"),
            RadiusLaw::LogNormal { polydispersity } => write!(f, "lognormal:{polydispersity}"),
        }
    }
}

/// Uniform in [0, 1) from the top 53 bits of one `next_u64` (exact, platform independent).
fn unit(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// How the packing fraction is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Density {
    /// Quench once at this packing fraction (area of the disks / box area), in (0, 1).
    Phi(f64),
    /// Find this configuration's jamming point φ_J, then compress to φ_J + dphi (dphi > 0).
    AboveJamming(f64),
}

/// Which stress target the file gets (all with pressure 1, stress axes = box axes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum StressChoice {
    /// Pressure 1 with the anisotropy and shear of the soft forces: the soft forces (rescaled)
    /// satisfy every row, so the ensemble is never empty.
    Measured,
    /// Pressure 1 only (one row, anisotropy and shear free).
    Pressure,
    /// Pressure 1, anisotropy 0, shear 0 (the hexagonal generator's target); the soft forces
    /// miss it by their O(N^-1/2) anisotropy, so the ensemble may be empty for small N.
    Isotropic,
}

/// Settings of [`jammed`].
#[derive(Debug, Clone, PartialEq)]
pub struct JammedSettings {
    /// Number of disks N (at least 16).
    pub n: usize,
    pub radii: RadiusLaw,
    pub density: Density,
    pub seed: u64,
    pub stress: StressChoice,
    /// Final FIRE tolerance: largest net force on a disk ≤ `force_tol` × mean contact force
    /// (or a floor of a few rounding units of the positions, whichever is larger). Default 1e-12.
    pub force_tol: f64,
    /// FIRE steps allowed per minimisation. Default 2·10⁶.
    pub max_steps: usize,
}

impl JammedSettings {
    /// Defaults: bidisperse 1.4, φ_J + 0.01, measured stress, seed 1.
    pub fn new(n: usize) -> Self {
        JammedSettings {
            n,
            radii: RadiusLaw::DEFAULT,
            density: Density::AboveJamming(0.01),
            seed: 1,
            stress: StressChoice::Measured,
            force_tol: 1e-12,
            max_steps: 2_000_000,
        }
    }
}

/// Statistics of a generated packing (lengths in small diameters, forces in the soft
/// potential's unit `ε/σ` before rescaling to the target).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JammedReport {
    pub n: usize,
    /// Final packing fraction.
    pub phi: f64,
    /// Jamming point found by the protocol (None for a fixed φ).
    pub phi_jamming: Option<f64>,
    /// Side of the square box.
    pub box_length: f64,
    /// Disks removed as rattlers (fewer than 3 contacts, iteratively).
    pub rattlers: usize,
    /// Contacts between non-rattlers (the forces of the file).
    pub contacts: usize,
    /// Mean contact number of the non-rattlers, z = 2 N_c / N'.
    pub z: f64,
    /// z − 2d(1 − 1/N'), the excess over the isostatic count of a periodic packing.
    pub excess_z: f64,
    /// Soft-potential energy per disk at the minimum.
    pub energy_per_disk: f64,
    /// Soft-potential pressure p = Σ f d / (2 V) (the file's forces are the soft forces / p).
    pub soft_pressure: f64,
    /// Anisotropy (σxx − σyy)/(σxx + σyy) and shear σxy / p of the soft forces.
    pub anisotropy: f64,
    pub shear: f64,
    /// Largest net force on a non-rattler (rattler contacts dropped) / mean contact force.
    pub residual: f64,
    /// Largest overlap 1 − d/σ among the contacts.
    pub max_overlap: f64,
    /// FIRE steps in all minimisations, and minimisations run.
    pub fire_steps: usize,
    pub minimisations: usize,
}

/// A generated packing with its soft forces.
#[derive(Debug, Clone)]
pub struct JammedPacking {
    pub file: PackingFile,
    /// Soft-potential force of each contact of `file.contacts`, rescaled to the target
    /// pressure 1 (a repulsive solution of the balance rows and of the stress rows of the
    /// `measured` and `pressure` targets).
    pub forces: Vec<f64>,
    pub report: JammedReport,
}

/// Contact label of a bidisperse pair (`small` = radius 0.5).
pub fn bidisperse_label(ri: f64, rj: f64) -> &'static str {
    match (ri == BASE_RADIUS, rj == BASE_RADIUS) {
        (true, true) => "small-small",
        (false, false) => "large-large",
        _ => "small-large",
    }
}

/// Soft disks in a periodic square box with a Verlet neighbour list.
struct SoftDisks {
    l: f64,
    r: Vec<f64>,
    /// Centres, `[x0, y0, x1, y1, ...]`, wrapped into [0, l) at every list rebuild.
    x: Vec<f64>,
    skin: f64,
    /// Pairs closer than σ + skin at the last rebuild.
    pairs: Vec<Pair>,
    x_ref: Vec<f64>,
    needs_rebuild: bool,
}

/// A neighbour pair: `x_j − x_i + shift` is the minimum-image vector from i to j until the
/// next rebuild (the shift is a multiple of the box length, fixed at the rebuild).
#[derive(Debug, Clone, Copy)]
struct Pair {
    i: u32,
    j: u32,
    sigma: f64,
    inv_sigma: f64,
    shift: [f64; 2],
}

/// Energy and forces at one configuration.
struct Eval {
    energy: f64,
    max_force: f64,
    mean_contact_force: f64,
}

fn wrap(v: f64, l: f64) -> f64 {
    let w = v.rem_euclid(l);
    if w >= l {
        w - l
    } else {
        w
    }
}

impl SoftDisks {
    fn new(l: f64, r: Vec<f64>, x: Vec<f64>) -> Self {
        let rmin = r.iter().cloned().fold(f64::INFINITY, f64::min);
        let n = r.len();
        SoftDisks {
            l,
            r,
            x,
            skin: 0.3 * rmin,
            pairs: Vec::new(),
            x_ref: vec![0.0; 2 * n],
            needs_rebuild: true,
        }
    }

    fn n(&self) -> usize {
        self.r.len()
    }

    /// Affine rescale of box and positions to the packing fraction `phi`.
    fn set_phi(&mut self, phi: f64) {
        let l_new = box_length(&self.r, phi);
        let s = l_new / self.l;
        for v in &mut self.x {
            *v *= s;
        }
        self.l = l_new;
        self.needs_rebuild = true;
    }

    fn phi(&self) -> f64 {
        disk_area(&self.r) / (self.l * self.l)
    }

    fn rebuild(&mut self) {
        let l = self.l;
        for v in &mut self.x {
            *v = wrap(*v, l);
        }
        self.x_ref.copy_from_slice(&self.x);
        self.pairs.clear();
        let n = self.n();
        let rmax = self.r.iter().cloned().fold(0.0, f64::max);
        let cut = 2.0 * rmax + self.skin;
        let nc = (l / cut).floor() as usize;
        let x = &self.x;
        let r = &self.r;
        let skin = self.skin;
        let test = |i: usize, j: usize, pairs: &mut Vec<Pair>| {
            let (dx, dy) = (x[2 * j] - x[2 * i], x[2 * j + 1] - x[2 * i + 1]);
            let shift = [-l * (dx / l).round(), -l * (dy / l).round()];
            let (dx, dy) = (dx + shift[0], dy + shift[1]);
            let s = r[i] + r[j];
            let c = s + skin;
            if dx * dx + dy * dy < c * c {
                pairs.push(Pair {
                    i: i as u32,
                    j: j as u32,
                    sigma: s,
                    inv_sigma: 1.0 / s,
                    shift,
                });
            }
        };
        if nc < 3 {
            for i in 0..n {
                for j in (i + 1)..n {
                    test(i, j, &mut self.pairs);
                }
            }
        } else {
            let w = l / nc as f64;
            let cell_of = |v: f64| ((v / w).floor() as usize).min(nc - 1);
            let cells: Vec<usize> = (0..n)
                .map(|i| cell_of(x[2 * i]) * nc + cell_of(x[2 * i + 1]))
                .collect();
            // CSR bins in particle order.
            let mut start = vec![0usize; nc * nc + 1];
            for &c in &cells {
                start[c + 1] += 1;
            }
            for c in 0..nc * nc {
                start[c + 1] += start[c];
            }
            let mut fill = start.clone();
            let mut members = vec![0usize; n];
            for (i, &c) in cells.iter().enumerate() {
                members[fill[c]] = i;
                fill[c] += 1;
            }
            for (i, &ci) in cells.iter().enumerate() {
                let (cx, cy) = (ci / nc, ci % nc);
                for ox in [nc - 1, 0, 1] {
                    for oy in [nc - 1, 0, 1] {
                        let c = ((cx + ox) % nc) * nc + (cy + oy) % nc;
                        for &j in &members[start[c]..start[c + 1]] {
                            if j > i {
                                test(i, j, &mut self.pairs);
                            }
                        }
                    }
                }
            }
        }
        self.needs_rebuild = false;
    }

    /// Rebuild the list if some disk moved more than skin/2 since the last rebuild.
    fn maybe_rebuild(&mut self) {
        if !self.needs_rebuild {
            let lim = 0.25 * self.skin * self.skin;
            self.needs_rebuild =
                self.x
                    .chunks_exact(2)
                    .zip(self.x_ref.chunks_exact(2))
                    .any(|(a, b)| {
                        let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
                        dx * dx + dy * dy > lim
                    });
        }
        if self.needs_rebuild {
            self.rebuild();
        }
    }

    /// Forces into `f` (length 2N) and energy.
    fn eval(&mut self, f: &mut [f64]) -> Eval {
        self.maybe_rebuild();
        f.iter_mut().for_each(|v| *v = 0.0);
        let x = &self.x;
        let mut energy = 0.0;
        let mut fsum = 0.0;
        let mut count = 0usize;
        for p in &self.pairs {
            let (i, j, s) = (p.i as usize, p.j as usize, p.sigma);
            let dx = x[2 * j] - x[2 * i] + p.shift[0];
            let dy = x[2 * j + 1] - x[2 * i + 1] + p.shift[1];
            let d2 = dx * dx + dy * dy;
            if d2 < s * s {
                let d = d2.sqrt();
                let h = 1.0 - d * p.inv_sigma;
                energy += 0.5 * h * h;
                let fm = h * p.inv_sigma;
                fsum += fm;
                count += 1;
                let (ux, uy) = (dx / d, dy / d);
                f[2 * j] += fm * ux;
                f[2 * j + 1] += fm * uy;
                f[2 * i] -= fm * ux;
                f[2 * i + 1] -= fm * uy;
            }
        }
        let max2 = f
            .chunks_exact(2)
            .map(|v| v[0] * v[0] + v[1] * v[1])
            .fold(0.0, f64::max);
        Eval {
            energy,
            max_force: max2.sqrt(),
            mean_contact_force: if count > 0 { fsum / count as f64 } else { 0.0 },
        }
    }
}

fn disk_area(r: &[f64]) -> f64 {
    std::f64::consts::PI * r.iter().map(|x| x * x).sum::<f64>()
}

fn box_length(r: &[f64], phi: f64) -> f64 {
    (disk_area(r) / phi).sqrt()
}

/// When a minimisation stops.
struct Stop {
    /// Converged when max net force ≤ rel × mean contact force (or ≤ the rounding floor).
    rel: f64,
    /// Stop early (unjammed) when the energy per disk falls below this.
    energy_floor: f64,
    max_steps: usize,
}

/// FIRE 2.0 (semi-implicit Euler, half-step back on uphill motion); returns (steps, Eval).
fn fire(sys: &mut SoftDisks, stop: &Stop) -> Result<(usize, Eval)> {
    let n = sys.n();
    let rmin = sys.r.iter().cloned().fold(f64::INFINITY, f64::min);
    let dt0 = 0.1 * rmin;
    let (dt_max, dt_min) = (10.0 * dt0, 0.02 * dt0);
    let (n_delay, f_inc, f_dec, alpha0, f_alpha) = (20usize, 1.1, 0.5, 0.25, 0.99);
    // Rounding floor of the net force: dx has an error of a few ulp(L), the stiffness is 1/σ².
    let floor = 16.0 * f64::EPSILON * sys.l / (4.0 * rmin * rmin);
    let mut v = vec![0.0; 2 * n];
    let mut f = vec![0.0; 2 * n];
    let (mut dt, mut alpha, mut n_pos) = (dt0, alpha0, 0usize);
    let mut ev = sys.eval(&mut f);
    for step in 0..stop.max_steps {
        if ev.energy < stop.energy_floor * n as f64
            || ev.max_force <= (stop.rel * ev.mean_contact_force).max(floor)
        {
            return Ok((step, ev));
        }
        let p: f64 = f.iter().zip(&v).map(|(a, b)| a * b).sum();
        if p > 0.0 {
            n_pos += 1;
            if n_pos > n_delay {
                dt = (dt * f_inc).min(dt_max);
                alpha *= f_alpha;
            }
        } else {
            n_pos = 0;
            if step > n_delay {
                dt = (dt * f_dec).max(dt_min);
                alpha = alpha0;
            }
            for (x, w) in sys.x.iter_mut().zip(v.iter_mut()) {
                *x -= 0.5 * dt * *w;
                *w = 0.0;
            }
        }
        for (w, a) in v.iter_mut().zip(&f) {
            *w += dt * a;
        }
        let vn = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let fnorm = f.iter().map(|a| a * a).sum::<f64>().sqrt();
        if fnorm > 0.0 {
            let c = alpha * vn / fnorm;
            for (w, a) in v.iter_mut().zip(&f) {
                *w = (1.0 - alpha) * *w + c * a;
            }
        }
        for (x, w) in sys.x.iter_mut().zip(&v) {
            *x += dt * w;
        }
        ev = sys.eval(&mut f);
        if !ev.energy.is_finite() {
            return Err(FneError::Numerical {
                stage: "FIRE minimisation".into(),
                detail: "the energy is not finite".into(),
            });
        }
    }
    Err(FneError::Numerical {
        stage: "FIRE minimisation".into(),
        detail: format!(
            "not converged in {} steps: largest net force {:.3e}, mean contact force {:.3e}, energy per disk {:.3e}",
            stop.max_steps,
            ev.max_force,
            ev.mean_contact_force,
            ev.energy / n as f64
        ),
    })
}

/// Generate a jammed packing (see the module docs).
///
/// File: `periodic_box [L, L]`, `contact_tolerance` just above the largest relative overlap,
/// particles in generation order (rattlers included, without contacts), contacts between
/// non-rattlers sorted by `(i, j)`, `i < j`, with their periodic `shift`; labels
/// `small-small` / `small-large` / `large-large` for the bidisperse law, none otherwise.
/// Target: see [`StressChoice`]. Name `jammed-{N}-{law}-s{seed}` (law without the colon,
/// e.g. `jammed-256-bidisperse1.4-s1`).
///
/// Errors ([`FneError::Setting`]): `n < 16` or above [`MAX_PARTICLES`], bad law, φ or dphi
/// outside (0, 1), a box too small for the largest disks, an unjammed minimum (φ below
/// jamming) or a contact network without positive-dimensional ensemble;
/// [`FneError::Numerical`] if FIRE does not converge.
pub fn jammed(s: &JammedSettings) -> Result<JammedPacking> {
    if s.n < 16 || s.n > MAX_PARTICLES {
        return Err(FneError::setting(
            "n",
            format!("needs 16 to {MAX_PARTICLES} disks, found {}", s.n),
        ));
    }
    s.radii.validate()?;
    match s.density {
        Density::Phi(phi) if !(phi.is_finite() && phi > 0.0 && phi < 1.0) => {
            return Err(FneError::setting(
                "phi",
                format!("must be in (0, 1), found {phi}"),
            ))
        }
        Density::AboveJamming(d) if !(d.is_finite() && d > 0.0 && d < 0.15) => {
            return Err(FneError::setting(
                "dphi",
                format!("must be in (0, 0.15), found {d}"),
            ))
        }
        _ => {}
    }
    if !(s.force_tol.is_finite() && s.force_tol > 0.0 && s.force_tol < 1e-3) {
        return Err(FneError::setting(
            "force_tol",
            format!("must be in (0, 1e-3), found {}", s.force_tol),
        ));
    }
    let n = s.n;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(s.seed);
    let r = s.radii.radii(n, &mut rng);
    let phi0 = match s.density {
        Density::Phi(phi) => phi,
        Density::AboveJamming(_) => 0.80,
    };
    let l0 = box_length(&r, phi0);
    let x: Vec<f64> = (0..2 * n).map(|_| unit(&mut rng) * l0).collect();
    let mut sys = SoftDisks::new(l0, r, x);
    let rmax = sys.r.iter().cloned().fold(0.0, f64::max);
    // Even at φ = 1 every neighbour pair must have a single image.
    if box_length(&sys.r, 1.0) <= 2.0 * (2.0 * rmax + sys.skin) {
        return Err(FneError::setting(
            "n",
            format!("{n} disks make a box too small for the largest disk (radius {rmax:.3}); use more disks"),
        ));
    }
    let fine = Stop {
        rel: s.force_tol,
        energy_floor: 0.1 * UNJAMMED_ENERGY,
        max_steps: s.max_steps,
    };
    let mut steps = 0;
    let mut minimisations = 0;
    let mut phi_jamming = None;
    if let Density::AboveJamming(dphi) = s.density {
        let coarse = Stop {
            rel: 1e-3,
            energy_floor: 0.1 * JAMMING_WINDOW.0,
            max_steps: s.max_steps,
        };
        let mut phi = phi0;
        let mut step = 0.01;
        let mut last_jammed: Option<bool> = None;
        let mut best_jammed: Option<(f64, Vec<f64>)> = None;
        loop {
            let (k, ev) = fire(&mut sys, &coarse)?;
            steps += k;
            minimisations += 1;
            let e = ev.energy / n as f64;
            if (JAMMING_WINDOW.0..=JAMMING_WINDOW.1).contains(&e) {
                break;
            }
            let jammed = e > JAMMING_WINDOW.1;
            if jammed {
                best_jammed = Some((phi, sys.x.clone()));
            }
            if last_jammed.is_some_and(|j| j != jammed) {
                step *= 0.5;
            }
            last_jammed = Some(jammed);
            if step < 1e-12 || minimisations > 400 {
                // The window was stepped over (energy jumps between minima): keep the lowest
                // jammed state seen.
                if let Some((p, xj)) = best_jammed.take() {
                    let l = box_length(&sys.r, p);
                    sys.x = xj;
                    sys.l = l;
                    sys.needs_rebuild = true;
                }
                break;
            }
            if phi > 0.95 {
                return Err(FneError::setting(
                    "radii",
                    "no jamming point below φ = 0.95 was found",
                ));
            }
            phi = if jammed { phi - step } else { phi + step };
            sys.set_phi(phi);
        }
        phi_jamming = Some(sys.phi());
        sys.set_phi(sys.phi() + dphi);
    }
    let (k, ev) = fire(&mut sys, &fine)?;
    steps += k;
    minimisations += 1;
    let energy_per_disk = ev.energy / n as f64;
    if energy_per_disk < UNJAMMED_ENERGY {
        return Err(FneError::setting(
            "phi",
            format!(
                "the packing at φ = {:.5} is not jammed (energy per disk {energy_per_disk:.2e} after minimisation); raise --phi or use --dphi",
                sys.phi()
            ),
        ));
    }
    build(s, sys, energy_per_disk, phi_jamming, steps, minimisations)
}

/// Contacts, rattlers, soft forces and the packing file of a minimised state.
fn build(
    s: &JammedSettings,
    mut sys: SoftDisks,
    energy_per_disk: f64,
    phi_jamming: Option<f64>,
    fire_steps: usize,
    minimisations: usize,
) -> Result<JammedPacking> {
    let n = sys.n();
    sys.rebuild(); // wraps the positions into [0, L)
    let l = sys.l;
    let lbox = [l, l];
    let pos: Vec<[f64; 2]> = sys.x.chunks_exact(2).map(|v| [v[0], v[1]]).collect();
    // Overlapping pairs, computed exactly as the loader does (delta = x_j + shift L − x_i).
    struct Overlap {
        i: usize,
        j: usize,
        shift: Vec<i64>,
        delta: [f64; 2],
        dist: f64,
        force: f64,
    }
    let mut pairs: Vec<Overlap> = Vec::new();
    for p in &sys.pairs {
        let (i, j, sigma) = (p.i as usize, p.j as usize, p.sigma);
        let shift = min_image_shift(&pos[i], &pos[j], &lbox);
        let delta = [
            pos[j][0] - pos[i][0] + shift[0] as f64 * l,
            pos[j][1] - pos[i][1] + shift[1] as f64 * l,
        ];
        let dist = (delta[0] * delta[0] + delta[1] * delta[1]).sqrt();
        if dist < sigma {
            pairs.push(Overlap {
                i,
                j,
                shift,
                delta,
                dist,
                force: (1.0 - dist / sigma) / sigma,
            });
        }
    }
    pairs.sort_by_key(|p| (p.i, p.j));
    // Rattlers, iteratively.
    let mut alive = vec![true; pairs.len()];
    let mut count = vec![0usize; n];
    for p in &pairs {
        count[p.i] += 1;
        count[p.j] += 1;
    }
    let mut rattler = vec![false; n];
    loop {
        let mut changed = false;
        for k in 0..n {
            if !rattler[k] && count[k] < MIN_CONTACTS {
                rattler[k] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        for (a, p) in alive.iter_mut().zip(&pairs) {
            if *a && (rattler[p.i] || rattler[p.j]) {
                *a = false;
                count[p.i] -= 1;
                count[p.j] -= 1;
            }
        }
    }
    let kept: Vec<&Overlap> = pairs
        .iter()
        .zip(&alive)
        .filter(|(_, &a)| a)
        .map(|(p, _)| p)
        .collect();
    let n_rattlers = rattler.iter().filter(|&&r| r).count();
    let n_live = n - n_rattlers;
    let nc = kept.len();
    // The ensemble must have positive dimension: N_c > 2N' − 2 + stress rows.
    let stress_rows = match s.stress {
        StressChoice::Pressure => 1,
        _ => 3,
    };
    if n_live < 3 || nc + 2 <= 2 * n_live + stress_rows {
        return Err(FneError::setting(
            match s.density {
                Density::Phi(_) => "phi",
                Density::AboveJamming(_) => "dphi",
            },
            format!(
                "the jammed network has {nc} contacts among {n_live} non-rattlers: no force-network freedom beyond the isostatic count (needs more than {}); raise --phi or --dphi",
                2 * n_live - 2 + stress_rows
            ),
        ));
    }
    // Balance residual, stress and overlaps of the kept soft forces.
    let mut net = vec![[0.0f64; 2]; n];
    let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
    let mut fsum = 0.0;
    let mut max_overlap: f64 = 0.0;
    for p in &kept {
        let u = [p.delta[0] / p.dist, p.delta[1] / p.dist];
        for a in 0..2 {
            net[p.j][a] += p.force * u[a];
            net[p.i][a] -= p.force * u[a];
        }
        sxx += p.force * p.dist * u[0] * u[0];
        syy += p.force * p.dist * u[1] * u[1];
        sxy += p.force * p.dist * u[0] * u[1];
        fsum += p.force;
        max_overlap = max_overlap.max(1.0 - p.dist / (sys.r[p.i] + sys.r[p.j]));
    }
    let v = l * l;
    let (sxx, syy, sxy) = (sxx / v, syy / v, sxy / v);
    let pressure = 0.5 * (sxx + syy);
    let fmean = fsum / nc as f64;
    let residual = net
        .iter()
        .map(|a| (a[0] * a[0] + a[1] * a[1]).sqrt())
        .fold(0.0, f64::max)
        / fmean;
    let anisotropy = (sxx - syy) / (sxx + syy);
    let shear = sxy / pressure;
    let target = match s.stress {
        StressChoice::Measured => TargetSpec::Stress {
            pressure: Some(1.0),
            anisotropy: Some(anisotropy),
            shear: Some(shear),
            angle_deg: Some(0.0),
            tensor: None,
            volume: None,
        },
        StressChoice::Pressure => TargetSpec::Stress {
            pressure: Some(1.0),
            anisotropy: None,
            shear: None,
            angle_deg: None,
            tensor: None,
            volume: None,
        },
        StressChoice::Isotropic => TargetSpec::isotropic(1.0),
    };
    let bidisperse = s.radii.is_bidisperse();
    let contacts = kept
        .iter()
        .map(|p| ContactSpec {
            i: p.i,
            j: p.j,
            shift: Some(p.shift.clone()),
            label: bidisperse.then(|| bidisperse_label(sys.r[p.i], sys.r[p.j]).to_string()),
        })
        .collect();
    let forces = kept.iter().map(|p| p.force / pressure).collect();
    let particles = pos
        .iter()
        .zip(&sys.r)
        .map(|(x, &radius)| ParticleSpec {
            position: x.to_vec(),
            radius,
        })
        .collect();
    // Tolerance: the largest overlap, rounded up to 2 significant digits (and at least 1e-6).
    let tol = {
        let t = max_overlap.max(1e-6);
        // denom = 10^k (exact) with t * denom in [10, 100): tol = (floor(t denom) + 1) / denom.
        let mut denom = 1.0;
        while t * denom < 10.0 {
            denom *= 10.0;
        }
        ((t * denom).floor() + 1.0) / denom
    };
    let report = JammedReport {
        n,
        phi: sys.phi(),
        phi_jamming,
        box_length: l,
        rattlers: n_rattlers,
        contacts: nc,
        z: 2.0 * nc as f64 / n_live as f64,
        excess_z: 2.0 * nc as f64 / n_live as f64 - 4.0 * (1.0 - 1.0 / n_live as f64),
        energy_per_disk,
        soft_pressure: pressure,
        anisotropy,
        shear,
        residual,
        max_overlap,
        fire_steps,
        minimisations,
    };
    let file = PackingFile {
        format: FORMAT_NAME.to_string(),
        version: FORMAT_VERSION,
        name: format!(
            "jammed-{n}-{}-s{}",
            s.radii.to_string().replace(':', ""),
            s.seed
        ),
        dimension: 2,
        periodic_box: Some(lbox.to_vec()),
        contact_tolerance: Some(tol),
        particles,
        contacts,
        detect_contacts: None,
        walls: Vec::new(),
        target,
    };
    Ok(JammedPacking {
        file,
        forces,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn radius_laws_parse_and_print_back() {
        for (text, law) in [
            ("bidisperse", RadiusLaw::Bidisperse { ratio: 1.4 }),
            ("bidisperse:1.2", RadiusLaw::Bidisperse { ratio: 1.2 }),
            (
                "uniform:0.2",
                RadiusLaw::Uniform {
                    polydispersity: 0.2,
                },
            ),
            (
                "lognormal:0.3",
                RadiusLaw::LogNormal {
                    polydispersity: 0.3,
                },
            ),
        ] {
            let parsed = RadiusLaw::parse(text).unwrap();
            assert_eq!(parsed, law);
            assert_eq!(RadiusLaw::parse(&parsed.to_string()).unwrap(), law);
        }
    }

    #[test]
    fn bidisperse_radii_are_half_and_half() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        let r = RadiusLaw::DEFAULT.radii(10, &mut rng);
        assert_eq!(r.iter().filter(|&&x| x == BASE_RADIUS).count(), 5);
        assert_eq!(r.iter().filter(|&&x| x == 0.7).count(), 5);
        assert_eq!(bidisperse_label(0.5, 0.7), "small-large");
        assert_eq!(bidisperse_label(0.7, 0.5), "small-large");
        assert_eq!(bidisperse_label(0.7, 0.7), "large-large");
    }

    /// Two overlapping disks: the FIRE minimum separates them to contact (zero energy), and
    /// the force of the harmonic potential is (1/σ)(1 − d/σ) along the centre line.
    #[test]
    fn fire_relaxes_an_overlapping_pair_and_forces_are_harmonic() {
        let mut sys = SoftDisks::new(10.0, vec![0.5, 0.7], vec![4.0, 5.0, 5.0, 5.0]);
        let mut f = vec![0.0; 4];
        let ev = sys.eval(&mut f);
        let (s, d) = (1.2, 1.0);
        let fm = (1.0 - d / s) / s;
        assert!((f[2] - fm).abs() < 1e-15 && (f[0] + fm).abs() < 1e-15);
        assert!((ev.energy - 0.5 * (1.0 - d / s) * (1.0 - d / s)).abs() < 1e-15);
        let stop = Stop {
            rel: 1e-12,
            energy_floor: 1e-30,
            max_steps: 100_000,
        };
        let (_, ev) = fire(&mut sys, &stop).unwrap();
        assert!(ev.energy < 1e-28);
        let gap = sys.x[2] - sys.x[0];
        assert!((1.2 - 1e-12..1.5).contains(&gap), "{gap}");
    }

    /// The pair through the periodic boundary is found with its image.
    #[test]
    fn neighbour_list_wraps_around_the_box() {
        let mut sys = SoftDisks::new(10.0, vec![0.5; 3], vec![0.2, 5.0, 9.5, 5.0, 5.0, 5.0]);
        let mut f = vec![0.0; 6];
        let ev = sys.eval(&mut f);
        // disks 0 and 1 overlap through x = 0 (distance 0.7), disk 2 is alone.
        assert!(ev.energy > 0.0);
        assert!(f[0] > 0.0 && f[2] < 0.0 && f[4] == 0.0);
    }

    #[test]
    fn tolerance_is_just_above_the_largest_overlap() {
        let j = jammed(&JammedSettings::new(32)).unwrap();
        let tol = j.file.contact_tolerance.unwrap();
        assert!(tol > j.report.max_overlap && tol < 1.2 * j.report.max_overlap);
    }
}
