//! From a minimised state to the packing file: the overlapping pairs (computed as the loader
//! computes them), rattlers removed iteratively, the soft forces, their stress and balance
//! residual, the target and the file's contact tolerance.

use super::radii::BASE_RADIUS;
use super::settings::{JammedSettings, StressChoice};
use super::soft::{box_volume, norm2, SoftDisks};
use crate::error::{FneError, Result};
use crate::geometry::{
    min_image_shift, ContactSpec, PackingFile, ParticleSpec, TargetSpec, FORMAT_NAME,
    FORMAT_VERSION,
};

/// Disks with fewer contacts than this are rattlers (2D: d + 1; see [`min_contacts`]).
pub const MIN_CONTACTS: usize = 3;

/// Particles with fewer contacts than this are rattlers in dimension `dim`: d + 1 (3 for
/// disks, 4 for spheres).
pub const fn min_contacts(dim: usize) -> usize {
    dim + 1
}

/// Statistics of a generated packing (lengths in small diameters, forces in the soft
/// potential's unit `ε/σ` before rescaling to the target).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct JammedReport {
    /// Dimension (2: disks, 3: spheres).
    pub dim: usize,
    /// Number of disks (spheres) N (rattlers included).
    pub n: usize,
    /// Final packing fraction.
    pub phi: f64,
    /// Jamming point found by the protocol (None for a fixed φ).
    pub phi_jamming: Option<f64>,
    /// Side of the square (cubic) box, in small diameters.
    pub box_length: f64,
    /// Particles removed as rattlers (fewer than d + 1 contacts, iteratively).
    pub rattlers: usize,
    /// Contacts between non-rattlers (the forces of the file).
    pub contacts: usize,
    /// Mean contact number of the non-rattlers, z = 2 N_c / N'.
    pub z: f64,
    /// z − 2d(1 − 1/N'), the excess over the isostatic count of a periodic packing.
    pub excess_z: f64,
    /// Soft-potential energy per disk at the minimum, in units of ε.
    pub energy_per_disk: f64,
    /// Soft-potential pressure p = Σ f d / (dim V) (the file's forces are the soft forces / p).
    pub soft_pressure: f64,
    /// Anisotropy (σxx − σyy)/(σxx + σyy) of the soft forces, dimensionless.
    pub anisotropy: f64,
    /// Shear σxy / p of the soft forces, dimensionless.
    pub shear: f64,
    /// Stress tensor of the soft forces / p: 2D `[xx, yy, xy]`, 3D `[xx, yy, zz, xy, xz, yz]`
    /// (trace d; the 3D `measured` target).
    pub stress_tensor: Vec<f64>,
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
struct Overlap<const D: usize> {
    i: usize,
    j: usize,
    shift: Vec<i64>,
    delta: [f64; D],
    dist: f64,
    /// Harmonic force (1/σ)(1 − d/σ).
    force: f64,
}

/// Contacts, rattlers, soft forces and the packing file of a minimised state.
pub(super) fn build<const D: usize>(
    s: &JammedSettings,
    mut sys: SoftDisks<D>,
    how: Minimised,
) -> Result<JammedPacking> {
    let n = sys.n();
    sys.rebuild(); // wraps the positions into [0, L)
    let l = sys.l;
    let lbox = [l; D];
    let pos: Vec<[f64; D]> = sys
        .x
        .chunks_exact(D)
        .map(|v| std::array::from_fn(|a| v[a]))
        .collect();
    let pairs = overlaps(&sys, &pos);
    let ends: Vec<(usize, usize)> = pairs.iter().map(|p| (p.i, p.j)).collect();
    let (alive, n_rattlers) = without_rattlers(n, &ends, min_contacts(D));
    let kept: Vec<&Overlap<D>> = pairs
        .iter()
        .zip(&alive)
        .filter(|(_, &a)| a)
        .map(|(p, _)| p)
        .collect();
    let n_live = n - n_rattlers;
    let nc = kept.len();
    check_freedom::<D>(s, n_live, nc)?;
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
        dim: D,
        n,
        phi: sys.phi(),
        phi_jamming: how.phi_jamming,
        box_length: l,
        rattlers: n_rattlers,
        contacts: nc,
        z: 2.0 * nc as f64 / n_live as f64,
        excess_z: 2.0 * nc as f64 / n_live as f64 - (2 * D) as f64 * (1.0 - 1.0 / n_live as f64),
        energy_per_disk: how.energy_per_disk,
        soft_pressure: soft.pressure,
        anisotropy: soft.anisotropy,
        shear: soft.shear,
        stress_tensor: soft.tensor.clone(),
        residual: soft.residual,
        max_overlap: soft.max_overlap,
        fire_steps: how.fire_steps,
        minimisations: how.minimisations,
    };
    let file = PackingFile {
        format: FORMAT_NAME.to_string(),
        version: FORMAT_VERSION,
        name: format!(
            "jammed{}-{n}-{}-s{}",
            if D == 2 { "" } else { "3d" },
            s.radii.to_string().replace(':', ""),
            s.seed
        ),
        dimension: D,
        periodic_box: Some(lbox.to_vec()),
        contact_tolerance: Some(contact_tolerance(soft.max_overlap)),
        particles,
        contacts,
        detect_contacts: None,
        walls: Vec::new(),
        target: target(s.stress, &soft),
    };
    Ok(JammedPacking {
        file,
        forces,
        report,
    })
}

/// The overlapping neighbour pairs of `sys` (centres `pos`, wrapped), sorted by `(i, j)`.
fn overlaps<const D: usize>(sys: &SoftDisks<D>, pos: &[[f64; D]]) -> Vec<Overlap<D>> {
    let l = sys.l;
    let lbox = [l; D];
    let mut pairs: Vec<Overlap<D>> = Vec::new();
    for p in &sys.pairs {
        let (i, j, sigma) = (p.i as usize, p.j as usize, p.sigma);
        let shift = min_image_shift(&pos[i], &pos[j], &lbox);
        let delta: [f64; D] = std::array::from_fn(|a| pos[j][a] - pos[i][a] + shift[a] as f64 * l);
        let dist = norm2::<D>(&delta).sqrt();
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

/// Removes rattlers (fewer than `min` contacts, [`min_contacts`]) among `n` particles with
/// contacts `pairs` (i, j) until none is left: whether each pair survives, and the number of
/// rattlers.
pub(super) fn without_rattlers(
    n: usize,
    pairs: &[(usize, usize)],
    min: usize,
) -> (Vec<bool>, usize) {
    let mut alive = vec![true; pairs.len()];
    let mut count = vec![0usize; n];
    for &(i, j) in pairs {
        count[i] += 1;
        count[j] += 1;
    }
    let mut rattler = vec![false; n];
    loop {
        let mut changed = false;
        for k in 0..n {
            if !rattler[k] && count[k] < min {
                rattler[k] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        for (a, &(i, j)) in alive.iter_mut().zip(pairs) {
            if *a && (rattler[i] || rattler[j]) {
                *a = false;
                count[i] -= 1;
                count[j] -= 1;
            }
        }
    }
    (alive, rattler.iter().filter(|&&r| r).count())
}

/// The ensemble must have positive dimension: N_c > d N' − d + stress rows.
fn check_freedom<const D: usize>(s: &JammedSettings, n_live: usize, nc: usize) -> Result<()> {
    let stress_rows = s.stress.n_rows(D);
    if n_live < D + 1 || nc + D <= D * n_live + stress_rows {
        return Err(FneError::setting(
            s.density.setting_name(),
            format!(
                "the jammed network has {nc} contacts among {n_live} non-rattlers: no force-network freedom beyond the isostatic count (needs more than {}); raise --phi or --dphi",
                (D * n_live).saturating_sub(D) + stress_rows
            ),
        ));
    }
    Ok(())
}

/// Stress, balance residual and overlaps of the kept soft forces.
struct SoftStress {
    /// p = trace(σ)/d.
    pressure: f64,
    /// (σxx − σyy)/(σxx + σyy).
    anisotropy: f64,
    /// σxy / p.
    shear: f64,
    /// σ / p: 2D `[xx, yy, xy]`, 3D `[xx, yy, zz, xy, xz, yz]`.
    tensor: Vec<f64>,
    /// Largest net force on a particle / mean contact force.
    residual: f64,
    /// Largest overlap 1 − d/σ.
    max_overlap: f64,
}

/// The independent stress components (a, b) in the file's order: 2D xx, yy, xy; 3D xx, yy,
/// zz, xy, xz, yz.
fn components(dim: usize) -> &'static [(usize, usize)] {
    if dim == 2 {
        &[(0, 0), (1, 1), (0, 1)]
    } else {
        &[(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]
    }
}

impl SoftStress {
    /// Of the contacts `kept` between particles of radii `r` in a box of side `l`.
    fn of<const D: usize>(kept: &[&Overlap<D>], r: &[f64], l: f64) -> SoftStress {
        let n = r.len();
        let comps = components(D);
        let mut net = vec![[0.0f64; D]; n];
        let mut sigma = vec![0.0f64; comps.len()];
        let mut fsum = 0.0;
        let mut max_overlap: f64 = 0.0;
        for p in kept {
            let u: [f64; D] = std::array::from_fn(|a| p.delta[a] / p.dist);
            for a in 0..D {
                net[p.j][a] += p.force * u[a];
                net[p.i][a] -= p.force * u[a];
            }
            for (s, &(a, b)) in sigma.iter_mut().zip(comps) {
                *s += p.force * p.dist * u[a] * u[b];
            }
            fsum += p.force;
            max_overlap = max_overlap.max(1.0 - p.dist / (r[p.i] + r[p.j]));
        }
        let v = box_volume::<D>(l);
        for s in &mut sigma {
            *s /= v;
        }
        let (sxx, syy) = (sigma[0], sigma[1]);
        let sxy = sigma[D];
        let pressure = if D == 2 {
            0.5 * (sxx + syy)
        } else {
            (sxx + syy + sigma[2]) / 3.0
        };
        let fmean = fsum / kept.len() as f64;
        let residual = net.iter().map(|a| norm2::<D>(a).sqrt()).fold(0.0, f64::max) / fmean;
        SoftStress {
            pressure,
            anisotropy: (sxx - syy) / (sxx + syy),
            shear: sxy / pressure,
            tensor: sigma.iter().map(|s| s / pressure).collect(),
            residual,
            max_overlap,
        }
    }
}

/// The file's target (pressure 1, see [`StressChoice`]) given the soft forces' stress; 2D
/// with pressure, anisotropy and shear, 3D with the tensor.
fn target(choice: StressChoice, soft: &SoftStress) -> TargetSpec {
    let three_d = soft.tensor.len() == 6;
    match choice {
        StressChoice::Measured if three_d => tensor_target(soft.tensor.clone()),
        StressChoice::Measured => TargetSpec::Stress {
            pressure: Some(1.0),
            anisotropy: Some(soft.anisotropy),
            shear: Some(soft.shear),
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
        StressChoice::Isotropic if three_d => tensor_target(vec![1.0, 1.0, 1.0, 0.0, 0.0, 0.0]),
        StressChoice::Isotropic => TargetSpec::isotropic(1.0),
    }
}

/// A 3D six-row target `[xx, yy, zz, xy, xz, yz]` (as `fne generate fcc --six-rows` writes).
fn tensor_target(t: Vec<f64>) -> TargetSpec {
    TargetSpec::Stress {
        pressure: None,
        anisotropy: None,
        shear: None,
        angle_deg: None,
        tensor: Some(t),
        volume: None,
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
