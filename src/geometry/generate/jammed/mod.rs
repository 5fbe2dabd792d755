//! Disordered jammed packings of frictionless soft disks in a periodic square box, or of
//! soft spheres in a periodic cubic box ([`JammedSettings::dim`] = 3).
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
//!   one at [`JammedSettings::force_tol`]. Such a coarse minimum can still be relaxing: where
//!   the compressed, fully minimised state has unjammed (seen with polydisperse radii), the
//!   search is repeated from that state, at most three more times.
//!
//! 3D is the same protocol with spheres: sphere volumes for φ, the search starting at
//! φ = 0.60 (bidisperse spheres jam near 0.64), rattlers below d + 1 = 4 contacts, the
//! isostatic count dN' = 3N' contacts; the code is generic over the dimension and the 2D
//! arithmetic is unchanged.
//!
//! Contacts are the overlapping pairs of the final minimum; rattlers (disks with fewer than
//! d + 1 = 3 contacts, spheres with fewer than 4) are removed iteratively and keep their place in the file without contacts. The
//! soft forces of the remaining contacts balance every disk up to the FIRE tolerance, so they
//! are a repulsive member of the force network ensemble ([`JammedPacking::forces`]).
//!
//! Reproducibility: the same settings give the same bits. With the bidisperse and uniform
//! laws only `sqrt` and arithmetic are used (bit-for-bit across platforms, like
//! [`crate::geometry::generate`]; the 3D box side is a cube root by Newton's method, not the
//! platform's `cbrt`); the log-normal law calls `ln`, `cos` and `exp` of the platform.

//!
//! Files: `radii.rs` (the laws), `settings.rs`, `soft.rs` (energy, forces, neighbour list),
//! `fire.rs` (the quench), `contacts.rs` (contacts, rattlers, soft forces, the file).
#![warn(missing_docs)]

mod contacts;
mod fire;
mod radii;
mod settings;
mod soft;

pub use contacts::{bidisperse_label, min_contacts, JammedPacking, JammedReport, MIN_CONTACTS};
pub use radii::{RadiusLaw, BASE_RADIUS, DEFAULT_BIDISPERSE_RATIO};
pub use settings::{
    Density, JammedSettings, StressChoice, DEFAULT_DIM, DEFAULT_DPHI, DEFAULT_FORCE_TOL,
    DEFAULT_MAX_STEPS, DEFAULT_SEED, MAX_DPHI, MAX_FORCE_TOL, MIN_DISKS,
};

use crate::error::{FneError, Result};
use fire::{fire, Stop};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use soft::{box_length, SoftDisks};

/// Energy-per-disk window that defines the jamming point in [`Density::AboveJamming`].
pub const JAMMING_WINDOW: (f64, f64) = (1e-16, 2e-16);
/// A minimum with less energy per disk than this is unjammed.
pub const UNJAMMED_ENERGY: f64 = 1e-16;
/// Packing fraction of the first quench of the jamming search, 2D (disks jam near 0.84).
const SEARCH_START_PHI_2D: f64 = 0.80;
/// Packing fraction of the first quench of the jamming search, 3D (spheres jam near 0.64).
const SEARCH_START_PHI_3D: f64 = 0.60;

/// First packing fraction of the jamming search in dimension `D`.
const fn search_start_phi<const D: usize>() -> f64 {
    if D == 2 {
        SEARCH_START_PHI_2D
    } else {
        SEARCH_START_PHI_3D
    }
}

/// First step in φ of the jamming search (halved at every change of direction).
const SEARCH_FIRST_STEP: f64 = 0.01;
/// The search gives up on the window below this step in φ ...
const SEARCH_MIN_STEP: f64 = 1e-12;
/// ... or after this many minimisations, and keeps the lowest jammed state seen.
const SEARCH_MAX_MINIMISATIONS: usize = 400;
/// No jamming point above this packing fraction is sought.
const SEARCH_MAX_PHI: f64 = 0.95;
/// Searches repeated after the first when the compressed minimum unjams.
const JAMMING_RETRIES: usize = 3;
/// Force tolerance of the search's minimisations (relative to the mean contact force).
const SEARCH_FORCE_TOL: f64 = 1e-3;

/// FIRE steps and minimisations run so far.
#[derive(Default)]
struct Work {
    steps: usize,
    minimisations: usize,
}

impl Work {
    /// One FIRE minimisation of `sys`, counted.
    fn minimise<const D: usize>(
        &mut self,
        sys: &mut SoftDisks<D>,
        stop: &Stop,
    ) -> Result<soft::Eval> {
        let (k, ev) = fire(sys, stop)?;
        self.steps += k;
        self.minimisations += 1;
        Ok(ev)
    }
}

/// Generate a jammed packing (see the module docs).
///
/// File: `periodic_box [L, L]` (3D `[L, L, L]`), `contact_tolerance` just above the largest relative overlap,
/// particles in generation order (rattlers included, without contacts), contacts between
/// non-rattlers sorted by `(i, j)`, `i < j`, with their periodic `shift`; labels
/// `small-small` / `small-large` / `large-large` for the bidisperse law, none otherwise.
/// Target: see [`StressChoice`]. Name `jammed-{N}-{law}-s{seed}` (law without the colon,
/// e.g. `jammed-256-bidisperse1.4-s1`; 3D `jammed3d-{N}-{law}-s{seed}`).
///
/// Errors ([`FneError::Setting`]): settings outside their ranges
/// ([`JammedSettings::validate`]: `dim` not 2 or 3, `n` below [`MIN_DISKS`] or above
/// [`crate::geometry::MAX_PARTICLES`], a bad law, φ or dphi out of range, ...), a box too
/// small for the largest disks, an unjammed minimum (φ below jamming) or a contact network
/// without positive-dimensional ensemble; [`FneError::Numerical`] if FIRE does not converge.
pub fn jammed(s: &JammedSettings) -> Result<JammedPacking> {
    s.validate()?;
    if s.dim == 3 {
        jammed_in::<3>(s)
    } else {
        jammed_in::<2>(s)
    }
}

/// [`jammed`] in dimension `D` (settings validated).
fn jammed_in<const D: usize>(s: &JammedSettings) -> Result<JammedPacking> {
    let n = s.n;
    let mut sys = initial_state::<D>(s)?;
    let mut work = Work::default();
    let mut phi_jamming = None;
    let fine = Stop {
        rel: s.force_tol,
        energy_floor: 0.1 * UNJAMMED_ENERGY,
        max_steps: s.max_steps,
    };
    let mut searches = 0;
    let ev = loop {
        if let Density::AboveJamming(dphi) = s.density {
            // the first search starts at the start packing fraction, a repeated one where
            // the last compressed minimum unjammed
            let start = if searches == 0 {
                search_start_phi::<D>()
            } else {
                sys.phi()
            };
            find_jamming_point(&mut sys, start, s.max_steps, &mut work)?;
            searches += 1;
            phi_jamming = Some(sys.phi());
            sys.set_phi(sys.phi() + dphi);
        }
        let ev = work.minimise(&mut sys, &fine)?;
        // The coarse search can accept a state in the jamming window that is still
        // relaxing (seen with polydisperse radii); compressed by dphi and fully minimised it
        // unjams. The search is then repeated from there, a few times at most.
        let unjammed = ev.energy / (n as f64) < UNJAMMED_ENERGY;
        if !(unjammed && searches > 0 && searches <= JAMMING_RETRIES) {
            break ev;
        }
    };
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
    let how = contacts::Minimised {
        energy_per_disk,
        phi_jamming,
        fire_steps: work.steps,
        minimisations: work.minimisations,
    };
    contacts::build::<D>(s, sys, how)
}

/// Radii from the law and uniform random centres (one stream seeded with `seed`) in the box
/// of the start packing fraction; refuses a box in which, even at φ = 1, a neighbour pair
/// could have two images.
fn initial_state<const D: usize>(s: &JammedSettings) -> Result<SoftDisks<D>> {
    let n = s.n;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(s.seed);
    let r = s.radii.radii(n, &mut rng);
    let phi0 = match s.density {
        Density::Phi(phi) => phi,
        Density::AboveJamming(_) => search_start_phi::<D>(),
    };
    let l0 = box_length::<D>(&r, phi0);
    let x: Vec<f64> = (0..D * n).map(|_| radii::unit(&mut rng) * l0).collect();
    let sys = SoftDisks::new(l0, r, x);
    let rmax = sys.r.iter().cloned().fold(0.0, f64::max);
    // Even at φ = 1 every neighbour pair must have a single image.
    if box_length::<D>(&sys.r, 1.0) <= 2.0 * (2.0 * rmax + sys.skin) {
        let (many, one) = if D == 2 {
            ("disks", "disk")
        } else {
            ("spheres", "sphere")
        };
        return Err(FneError::setting(
            "n",
            format!("{n} {many} make a box too small for the largest {one} (radius {rmax:.3}); use more {many}"),
        ));
    }
    Ok(sys)
}

/// Compress or decompress `sys` (from `start_phi`: [`search_start_phi`] for the first search,
/// the step halved at every change of direction; at most [`SEARCH_MAX_MINIMISATIONS`]
/// minimisations per search) until the energy per disk of the minimum lies in [`JAMMING_WINDOW`]; if the
/// window is stepped over (energy jumps between minima), keep the lowest jammed state seen.
fn find_jamming_point<const D: usize>(
    sys: &mut SoftDisks<D>,
    start_phi: f64,
    max_steps: usize,
    work: &mut Work,
) -> Result<()> {
    let first = work.minimisations;
    let n = sys.n();
    let coarse = Stop {
        rel: SEARCH_FORCE_TOL,
        energy_floor: 0.1 * JAMMING_WINDOW.0,
        max_steps,
    };
    let mut phi = start_phi;
    let mut step = SEARCH_FIRST_STEP;
    let mut last_jammed: Option<bool> = None;
    let mut best_jammed: Option<(f64, Vec<f64>)> = None;
    loop {
        let ev = work.minimise(sys, &coarse)?;
        let e = ev.energy / n as f64;
        if (JAMMING_WINDOW.0..=JAMMING_WINDOW.1).contains(&e) {
            return Ok(());
        }
        let jammed = e > JAMMING_WINDOW.1;
        if jammed {
            best_jammed = Some((phi, sys.x.clone()));
        }
        if last_jammed.is_some_and(|j| j != jammed) {
            step *= 0.5;
        }
        last_jammed = Some(jammed);
        if step < SEARCH_MIN_STEP || work.minimisations - first > SEARCH_MAX_MINIMISATIONS {
            if let Some((p, xj)) = best_jammed.take() {
                sys.restore(p, xj);
            }
            return Ok(());
        }
        if phi > SEARCH_MAX_PHI {
            return Err(FneError::setting(
                "radii",
                format!("no jamming point below φ = {SEARCH_MAX_PHI} was found"),
            ));
        }
        phi = if jammed { phi - step } else { phi + step };
        sys.set_phi(phi);
    }
}

#[cfg(test)]
mod tests;
