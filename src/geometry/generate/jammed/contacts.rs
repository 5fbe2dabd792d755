//! From a minimised state to the packing file: the overlapping pairs (computed as the loader
//! computes them), rattlers removed iteratively, the soft forces, their stress and balance
//! residual, the target and the file's contact tolerance.

use super::radii::BASE_RADIUS;
use super::settings::{JammedSettings, StressChoice};
use super::soft::SoftDisks;
use crate::error::{FneError, Result};
use crate::geometry::{
    min_image_shift, ContactSpec, PackingFile, ParticleSpec, TargetSpec, FORMAT_NAME,
    FORMAT_VERSION,
};

/// Disks with fewer contacts than this are rattlers (2D: d + 1).
pub const MIN_CONTACTS: usize = 3;

/// Statistics of a generated packing (lengths in small diameters, forces in the soft
/// potential's unit `ε/σ` before rescaling to the target).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JammedReport {
    /// Number of disks N (rattlers included).
    pub n: usize,
    /// Final packing fraction.
    pub phi: f64,
    /// Jamming point found by the protocol (None for a fixed φ).
    pub phi_jamming: Option<f64>,
    /// Side of the square box, in small diameters.
    pub box_length: f64,
    /// Disks removed as rattlers (fewer than 3 contacts, iteratively).
    pub rattlers: usize,
    /// Contacts between non-rattlers (the forces of the file).
    pub contacts: usize,
    /// Mean contact number of the non-rattlers, z = 2 N_c / N'.
    pub z: f64,
    /// z − 2d(1 − 1/N'), the excess over the isostatic count of a periodic packing.
    pub excess_z: f64,
    /// Soft-potential energy per disk at the minimum, in units of ε.
    pub energy_per_disk: f64,
    /// Soft-potential pressure p = Σ f d / (2 V) (the file's forces are the soft forces / p).
    pub soft_pressure: f64,
    /// Anisotropy (σxx − σyy)/(σxx + σyy) of the soft forces, dimensionless.
    pub anisotropy: f64,
    /// Shear σxy / p of the soft forces, dimensionless.
    pub shear: f64,
    /// Largest net force on a non-rattler (rattler contacts dropped) / mean contact force.
    pub residual: f64,
    /// Largest overlap 1 − d/σ among the contacts.
    pub max_overlap: f64,
    /// FIRE steps in all minimisations.
    pub fire_steps: usize,
    /// Minimisations run (bisection and final).
    pub minimisations: usize,
}

/// A generated packing with its soft forces.
#[derive(Debug, Clone)]
pub struct JammedPacking {
    /// The packing file (validates with [`crate::geometry::Packing::from_file`]).
    pub file: PackingFile,
    /// Soft-potential force of each contact of `file.contacts`, rescaled to the target
    /// pressure 1 (a repulsive solution of the balance rows and of the stress rows of the
    /// `measured` and `pressure` targets).
    pub forces: Vec<f64>,
    /// Statistics of the generation.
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

/// How a minimised state was reached, for the report.
pub(super) struct Minimised {
    /// Soft energy per disk at the minimum.
    pub(super) energy_per_disk: f64,
    /// Jamming point found (None for a fixed φ).
    pub(super) phi_jamming: Option<f64>,
    /// FIRE steps in all minimisations.
    pub(super) fire_steps: usize,
    /// Minimisations run.
    pub(super) minimisations: usize,
}

/// An overlapping pair, with the loader's geometry (delta = x_j + shift L − x_i).
struct Overlap {
    i: usize,
    j: usize,
    shift: Vec<i64>,
    delta: [f64; 2],
    dist: f64,
    /// Harmonic force (1/σ)(1 − d/σ).
    force: f64,
}

/// Contacts, rattlers, soft forces and the packing file of a minimised state.
pub(super) fn build(
    s: &JammedSettings,
    mut sys: SoftDisks,
    how: Minimised,
) -> Result<JammedPacking> {
    let n = sys.n();
    sys.rebuild(); // wraps the positions into [0, L)
    let l = sys.l;
    let lbox = [l, l];
    let pos: Vec<[f64; 2]> = sys.x.chunks_exact(2).map(|v| [v[0], v[1]]).collect();
    let pairs = overlaps(&sys, &pos);
    let (alive, n_rattlers) = without_rattlers(n, &pairs);
    let kept: Vec<&Overlap> = pairs
        .iter()
        .zip(&alive)
        .filter(|(_, &a)| a)
        .map(|(p, _)| p)
        .collect();
    let n_live = n - n_rattlers;
    let nc = kept.len();
    check_freedom(s, n_live, nc)?;
    let soft = SoftStress::of(&kept, &sys.r, l);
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
    let forces = kept.iter().map(|p| p.force / soft.pressure).collect();
    let particles = pos
        .iter()
        .zip(&sys.r)
        .map(|(x, &radius)| ParticleSpec {
            position: x.to_vec(),
            radius,
        })
        .collect();
    let report = JammedReport {
        n,
        phi: sys.phi(),
        phi_jamming: how.phi_jamming,
        box_length: l,
        rattlers: n_rattlers,
        contacts: nc,
        z: 2.0 * nc as f64 / n_live as f64,
        excess_z: 2.0 * nc as f64 / n_live as f64 - 4.0 * (1.0 - 1.0 / n_live as f64),
        energy_per_disk: how.energy_per_disk,
        soft_pressure: soft.pressure,
        anisotropy: soft.anisotropy,
        shear: soft.shear,
        residual: soft.residual,
        max_overlap: soft.max_overlap,
        fire_steps: how.fire_steps,
        minimisations: how.minimisations,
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
        contact_tolerance: Some(contact_tolerance(soft.max_overlap)),
        particles,
        contacts,
        detect_contacts: None,
        walls: Vec::new(),
        target: target(s.stress, soft.anisotropy, soft.shear),
    };
    Ok(JammedPacking {
        file,
        forces,
        report,
    })
}

/// The overlapping neighbour pairs of `sys` (centres `pos`, wrapped), sorted by `(i, j)`.
fn overlaps(sys: &SoftDisks, pos: &[[f64; 2]]) -> Vec<Overlap> {
    let l = sys.l;
    let lbox = [l, l];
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
    pairs
}

/// Removes rattlers (fewer than [`MIN_CONTACTS`] contacts) until none is left: whether each
/// pair survives, and the number of rattlers.
fn without_rattlers(n: usize, pairs: &[Overlap]) -> (Vec<bool>, usize) {
    let mut alive = vec![true; pairs.len()];
    let mut count = vec![0usize; n];
    for p in pairs {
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
        for (a, p) in alive.iter_mut().zip(pairs) {
            if *a && (rattler[p.i] || rattler[p.j]) {
                *a = false;
                count[p.i] -= 1;
                count[p.j] -= 1;
            }
        }
    }
    (alive, rattler.iter().filter(|&&r| r).count())
}

/// The ensemble must have positive dimension: N_c > 2N' − 2 + stress rows.
fn check_freedom(s: &JammedSettings, n_live: usize, nc: usize) -> Result<()> {
    let stress_rows = s.stress.n_rows();
    if n_live < 3 || nc + 2 <= 2 * n_live + stress_rows {
        return Err(FneError::setting(
            s.density.setting_name(),
            format!(
                "the jammed network has {nc} contacts among {n_live} non-rattlers: no force-network freedom beyond the isostatic count (needs more than {}); raise --phi or --dphi",
                2 * n_live - 2 + stress_rows
            ),
        ));
    }
    Ok(())
}

/// Stress, balance residual and overlaps of the kept soft forces.
struct SoftStress {
    /// p = (σxx + σyy)/2.
    pressure: f64,
    /// (σxx − σyy)/(σxx + σyy).
    anisotropy: f64,
    /// σxy / p.
    shear: f64,
    /// Largest net force on a disk / mean contact force.
    residual: f64,
    /// Largest overlap 1 − d/σ.
    max_overlap: f64,
}

impl SoftStress {
    /// Of the contacts `kept` between disks of radii `r` in a box of side `l`.
    fn of(kept: &[&Overlap], r: &[f64], l: f64) -> SoftStress {
        let n = r.len();
        let mut net = vec![[0.0f64; 2]; n];
        let (mut sxx, mut syy, mut sxy) = (0.0, 0.0, 0.0);
        let mut fsum = 0.0;
        let mut max_overlap: f64 = 0.0;
        for p in kept {
            let u = [p.delta[0] / p.dist, p.delta[1] / p.dist];
            for a in 0..2 {
                net[p.j][a] += p.force * u[a];
                net[p.i][a] -= p.force * u[a];
            }
            sxx += p.force * p.dist * u[0] * u[0];
            syy += p.force * p.dist * u[1] * u[1];
            sxy += p.force * p.dist * u[0] * u[1];
            fsum += p.force;
            max_overlap = max_overlap.max(1.0 - p.dist / (r[p.i] + r[p.j]));
        }
        let v = l * l;
        let (sxx, syy, sxy) = (sxx / v, syy / v, sxy / v);
        let pressure = 0.5 * (sxx + syy);
        let fmean = fsum / kept.len() as f64;
        let residual = net
            .iter()
            .map(|a| (a[0] * a[0] + a[1] * a[1]).sqrt())
            .fold(0.0, f64::max)
            / fmean;
        SoftStress {
            pressure,
            anisotropy: (sxx - syy) / (sxx + syy),
            shear: sxy / pressure,
            residual,
            max_overlap,
        }
    }
}

/// The file's target (pressure 1, see [`StressChoice`]) given the soft forces' anisotropy
/// and shear.
fn target(choice: StressChoice, anisotropy: f64, shear: f64) -> TargetSpec {
    match choice {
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
    }
}

/// The largest overlap, rounded up to 2 significant digits (and at least 1e-6).
fn contact_tolerance(max_overlap: f64) -> f64 {
    let t = max_overlap.max(1e-6);
    // denom = 10^k (exact) with t * denom in [10, 100): tol = (floor(t denom) + 1) / denom.
    let mut denom = 1.0;
    while t * denom < 10.0 {
        denom *= 10.0;
    }
    ((t * denom).floor() + 1.0) / denom
}
