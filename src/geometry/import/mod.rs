//! Packings from files users already have: LAMMPS dumps ([`lammps`]), XYZ ([`xyz`]) and CSV
//! ([`csv`]) particle lists, and arrays (positions, radii, box) given from code.
//!
//! Every reader produces [`RawParticles`] (centres, radii, the boundary and, for messages, the
//! line of each particle); [`build`] turns them into a packing file: contacts detected with
//! the stated relative tolerance `t` (pairs with `| |x_j - x_i| - (r_i + r_j) | <= t (r_i +
//! r_j)`, minimum image in a periodic box; a pair closer than `(1 - t)(r_i + r_j)` is an
//! overlap beyond the tolerance and an error), wall contacts at the fixed bounds of a
//! non-periodic box, rattlers removed iteratively as in `fne generate jammed` (particles with
//! fewer than d + 1 contacts keep their place in `particles` but lose their contacts), and a
//! target that fixes the force scale. The file is validated before it is returned, so an
//! import never writes a file fne rejects. Every problem is `FILE: line L: PROBLEM`
//! ([`FneError::Geometry`] with the place `line L`).

pub mod csv;
pub mod lammps;
mod table;
pub use table::parse_box;
#[cfg(test)]
mod tests;
pub mod xyz;

use super::{
    detect_contacts, ContactSpec, Packing, PackingFile, ParticleSpec, TargetSpec, WallContactSpec,
    FORMAT_NAME, FORMAT_VERSION,
};
use crate::error::{FneError, Result};
use std::path::Path;

/// Default [`ImportSettings::tolerance`]: 1 % of the radii sum, the size of the overlaps of a
/// soft-sphere packing compressed slightly above jamming (`fne generate jammed` writes ~1e-2).
pub const DEFAULT_IMPORT_TOLERANCE: f64 = 1e-2;
/// Default [`ImportSettings::overlapping_only`].
pub const DEFAULT_OVERLAPPING_ONLY: bool = false;
/// Default [`ImportSettings::remove_rattlers`].
pub const DEFAULT_REMOVE_RATTLERS: bool = true;

/// What fixes the force scale of an imported packing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum ImportTarget {
    /// Pressure 1 (one stress row) in a periodic box, the sum of all forces = the number of
    /// contacts (mean force 1) otherwise.
    #[default]
    Auto,
    /// Pressure 1 alone (one stress row; periodic box only).
    Pressure,
    /// Pressure 1, anisotropy 0 and shear 0 (2D) or the isotropic tensor (3D); periodic box
    /// only; may be infeasible for a packing that carries a deviatoric stress.
    Isotropic,
    /// The sum of all contact forces equals the number of contacts (mean force 1).
    TotalForce,
}

/// Settings of an import. Each default is a `DEFAULT_*` constant of this module.
#[derive(Debug, Clone, PartialEq)]
pub struct ImportSettings {
    /// Relative contact tolerance t in [0, 1): pairs within `(1 ± t)` of touching are
    /// contacts, closer pairs are an error. Default [`DEFAULT_IMPORT_TOLERANCE`].
    pub tolerance: f64,
    /// Only overlapping pairs (`|x_j - x_i| < r_i + r_j`) are contacts, as in a soft-sphere
    /// simulation where a gap carries no force (and as `fne generate jammed` decides); the
    /// tolerance then bounds the overlap only. Default [`DEFAULT_OVERLAPPING_ONLY`].
    pub overlapping_only: bool,
    /// Remove rattlers (fewer than d + 1 contacts) iteratively. Default
    /// [`DEFAULT_REMOVE_RATTLERS`].
    pub remove_rattlers: bool,
    /// The target. Default [`ImportTarget::Auto`].
    pub target: ImportTarget,
    /// Name written to the file (free text). Default empty: the file name of the input.
    pub name: String,
}

impl Default for ImportSettings {
    fn default() -> Self {
        ImportSettings {
            tolerance: DEFAULT_IMPORT_TOLERANCE,
            overlapping_only: DEFAULT_OVERLAPPING_ONLY,
            remove_rattlers: DEFAULT_REMOVE_RATTLERS,
            target: ImportTarget::Auto,
            name: String::new(),
        }
    }
}

impl ImportSettings {
    /// Reject a tolerance outside [0, 1).
    pub fn validate(&self) -> Result<()> {
        if !(self.tolerance.is_finite() && (0.0..1.0).contains(&self.tolerance)) {
            return Err(FneError::setting(
                "tolerance",
                format!(
                    "{} is not a relative contact tolerance in [0, 1)",
                    self.tolerance
                ),
            ));
        }
        Ok(())
    }
}

/// The boundary of the particles' region.
#[derive(Debug, Clone, PartialEq)]
pub enum Boundary {
    /// Periodic in every axis, sides `L` (origin 0; centres are wrapped into `[0, L)`).
    Periodic(Vec<f64>),
    /// A closed box `[lo, hi]`: the bounds marked in `walls` are walls (named `xlo`, `xhi`,
    /// `ylo`, ...), and a particle within the tolerance of one touches it; the others are open.
    Box {
        /// Lower bounds, d of them.
        lo: Vec<f64>,
        /// Upper bounds, d of them.
        hi: Vec<f64>,
        /// Whether the (lower, upper) bound of each axis is a wall, d pairs.
        walls: Vec<(bool, bool)>,
    },
    /// No box and no walls (a free cluster).
    Free,
}

/// Particles read from a file or given as arrays, before contacts are found.
#[derive(Debug, Clone, PartialEq)]
pub struct RawParticles {
    /// Spatial dimension d: 2 or 3.
    pub dimension: usize,
    /// Centres, d coordinates each, in the input's length unit.
    pub positions: Vec<Vec<f64>>,
    /// Radii, > 0, same unit.
    pub radii: Vec<f64>,
    /// The boundary.
    pub boundary: Boundary,
    /// For messages: the input line of each particle (1-based; empty when the input has no
    /// lines, e.g. arrays: the place is then `particles[k]`).
    pub lines: Vec<usize>,
    /// For messages: the line of the box in the input (0 when none).
    pub box_line: usize,
    /// Free text, e.g. "LAMMPS dump dump.txt, timestep 2000".
    pub source: String,
}

/// Counts of an import, for the command's report.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ImportReport {
    /// Particles (rattlers included).
    pub particles: usize,
    /// Rattlers removed (fewer than d + 1 contacts, iteratively).
    pub rattlers: usize,
    /// Interparticle contacts kept.
    pub contacts: usize,
    /// Wall contacts kept.
    pub wall_contacts: usize,
    /// Mean contact number of the non-rattlers, 2 N_c / N' plus the wall contacts per N'.
    pub z: f64,
    /// Largest relative overlap `1 - |x_j - x_i| / (r_i + r_j)` among the contacts (negative:
    /// a gap), dimensionless.
    pub max_overlap: f64,
    /// Relative contact tolerance used.
    pub tolerance: f64,
}

/// A packing file built from particles, with its report.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The packing file (it validates with [`Packing::from_file`]).
    pub file: PackingFile,
    /// Counts.
    pub report: ImportReport,
}

/// Where particle `k` is in the input, for messages.
fn place(raw: &RawParticles, k: usize) -> String {
    match raw.lines.get(k) {
        Some(l) => format!("line {l}"),
        None => format!("particles[{k}]"),
    }
}

fn box_place(raw: &RawParticles) -> String {
    if raw.box_line > 0 {
        format!("line {}", raw.box_line)
    } else {
        "box".to_string()
    }
}

/// Check the particles and the box: dimension, finite coordinates, positive radii, box
/// sides large enough for the minimum image, centres inside a closed box.
fn check(raw: &RawParticles, tol: f64, path: &Path) -> Result<()> {
    let d = raw.dimension;
    let err = |place: String, problem: String| FneError::geometry(path, place, problem);
    if d != 2 && d != 3 {
        return Err(err(
            "dimension".into(),
            format!("must be 2 or 3, found {d}"),
        ));
    }
    if raw.radii.is_empty() {
        return Err(err("particles".into(), "no particles".into()));
    }
    if raw.positions.len() != raw.radii.len() {
        return Err(err(
            "particles".into(),
            format!(
                "{} positions but {} radii",
                raw.positions.len(),
                raw.radii.len()
            ),
        ));
    }
    for (k, (x, &r)) in raw.positions.iter().zip(&raw.radii).enumerate() {
        if x.len() != d {
            return Err(err(
                place(raw, k),
                format!("{} coordinates, expected {d}", x.len()),
            ));
        }
        if let Some(v) = x.iter().find(|v| !v.is_finite()) {
            return Err(err(place(raw, k), format!("coordinate {v} is not finite")));
        }
        if !(r.is_finite() && r > 0.0) {
            return Err(err(
                place(raw, k),
                format!("radius {r} is not positive and finite"),
            ));
        }
    }
    let rmax = raw.radii.iter().cloned().fold(0.0, f64::max);
    match &raw.boundary {
        Boundary::Periodic(l) => {
            if l.len() != d {
                return Err(err(
                    box_place(raw),
                    format!("{} box sides for dimension {d}", l.len()),
                ));
            }
            let need = 4.0 * rmax * (1.0 + tol);
            if let Some(&s) = l.iter().find(|&&s| !(s.is_finite() && s > need)) {
                return Err(err(
                    box_place(raw),
                    format!("periodic box side {s} is not larger than twice the largest contact distance ({need:.6}): the minimum image would be ambiguous"),
                ));
            }
        }
        Boundary::Box { lo, hi, walls } => {
            if lo.len() != d || hi.len() != d || walls.len() != d {
                return Err(err(
                    box_place(raw),
                    format!("the box has {} bounds for dimension {d}", lo.len()),
                ));
            }
            for a in 0..d {
                if !(lo[a].is_finite() && hi[a].is_finite() && lo[a] < hi[a]) {
                    return Err(err(
                        box_place(raw),
                        format!("box bounds {} {} of axis {a} are not lo < hi", lo[a], hi[a]),
                    ));
                }
            }
            for (k, (x, &r)) in raw.positions.iter().zip(&raw.radii).enumerate() {
                for a in 0..d {
                    let (wl, wh) = walls[a];
                    if (wl && x[a] - lo[a] < r * (1.0 - tol))
                        || (wh && hi[a] - x[a] < r * (1.0 - tol))
                    {
                        return Err(err(
                            place(raw, k),
                            format!(
                                "the particle at {:?} (radius {r}) crosses the wall of axis {a} at {} or {} beyond the contact tolerance {tol}: wrong box?",
                                x, lo[a], hi[a]
                            ),
                        ));
                    }
                }
            }
        }
        Boundary::Free => {}
    }
    Ok(())
}

/// Removes rattlers (fewer than `min_contacts` contacts, wall contacts included) until none
/// is left: whether each contact survives (`pairs` then `walls`, by particle) and the
/// rattler count.
pub fn without_rattlers(
    n: usize,
    pairs: &[(usize, usize)],
    walls: &[usize],
    min_contacts: usize,
) -> (Vec<bool>, Vec<bool>, usize) {
    let mut alive_p = vec![true; pairs.len()];
    let mut alive_w = vec![true; walls.len()];
    let mut count = vec![0usize; n];
    for &(i, j) in pairs {
        count[i] += 1;
        count[j] += 1;
    }
    for &p in walls {
        count[p] += 1;
    }
    let mut rattler = vec![false; n];
    loop {
        let mut changed = false;
        for k in 0..n {
            if !rattler[k] && count[k] < min_contacts {
                rattler[k] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
        for (a, &(i, j)) in alive_p.iter_mut().zip(pairs) {
            if *a && (rattler[i] || rattler[j]) {
                *a = false;
                count[i] -= 1;
                count[j] -= 1;
            }
        }
        for (a, &p) in alive_w.iter_mut().zip(walls) {
            if *a && rattler[p] {
                *a = false;
                count[p] -= 1;
            }
        }
    }
    (alive_p, alive_w, rattler.iter().filter(|&&r| r).count())
}

/// Axis names of the walls.
const AXES: [&str; 3] = ["x", "y", "z"];

/// The packing file of `raw`: contacts detected with `s.tolerance`, rattlers removed, the
/// target of `s.target`; validated. `path` names the input in messages.
pub fn build(raw: &RawParticles, s: &ImportSettings, path: &Path) -> Result<Imported> {
    s.validate()?;
    let tol = s.tolerance;
    check(raw, tol, path)?;
    let d = raw.dimension;
    let n = raw.radii.len();
    let (positions, lbox) = match &raw.boundary {
        Boundary::Periodic(l) => (
            raw.positions
                .iter()
                .map(|x| {
                    x.iter()
                        .zip(l)
                        .map(|(&v, &len)| {
                            let w = v - (v / len).floor() * len;
                            if w >= len {
                                0.0
                            } else {
                                w
                            }
                        })
                        .collect()
                })
                .collect::<Vec<Vec<f64>>>(),
            Some(l.clone()),
        ),
        _ => (raw.positions.clone(), None),
    };
    let found = detect_contacts(&positions, &raw.radii, lbox.as_deref(), tol);
    let mut max_overlap = f64::NEG_INFINITY;
    let mut pairs = Vec::with_capacity(found.len());
    let mut kept = Vec::with_capacity(found.len());
    for (i, j, shift) in &found {
        let (i, j) = (*i, *j);
        let mut r2 = 0.0;
        for a in 0..d {
            let mut dx = positions[j][a] - positions[i][a];
            if let Some(l) = &lbox {
                dx += shift[a] as f64 * l[a];
            }
            r2 += dx * dx;
        }
        let sigma = raw.radii[i] + raw.radii[j];
        let overlap = 1.0 - r2.sqrt() / sigma;
        if overlap > tol {
            return Err(FneError::geometry(
                path,
                place(raw, j),
                format!(
                    "particles {i} and {j} (0-based, in the order read) overlap by {overlap:.3e} of their radii sum, beyond the contact tolerance {tol:e} (--tolerance)"
                ),
            ));
        }
        if s.overlapping_only && overlap <= 0.0 {
            continue;
        }
        max_overlap = max_overlap.max(overlap);
        pairs.push((i, j));
        kept.push((i, j, shift.clone()));
    }
    // wall contacts: (particle, axis, upper?)
    let mut walls: Vec<(usize, usize, bool)> = Vec::new();
    if let Boundary::Box { lo, hi, walls: on } = &raw.boundary {
        for (k, (x, &r)) in positions.iter().zip(&raw.radii).enumerate() {
            for a in 0..d {
                let (wl, wh) = on[a];
                for (wall, upper, gap) in [(wl, false, x[a] - lo[a]), (wh, true, hi[a] - x[a])] {
                    let touches = if s.overlapping_only {
                        gap < r
                    } else {
                        gap <= r * (1.0 + tol)
                    };
                    if wall && touches {
                        max_overlap = max_overlap.max(1.0 - gap / r);
                        walls.push((k, a, upper));
                    }
                }
            }
        }
    }
    let wall_particles: Vec<usize> = walls.iter().map(|w| w.0).collect();
    let (alive_p, alive_w, rattlers) = if s.remove_rattlers {
        without_rattlers(n, &pairs, &wall_particles, d + 1)
    } else {
        (vec![true; pairs.len()], vec![true; walls.len()], 0)
    };
    let contacts: Vec<ContactSpec> = kept
        .iter()
        .zip(&alive_p)
        .filter(|(_, &a)| a)
        .map(|((i, j, shift), _)| ContactSpec {
            i: *i,
            j: *j,
            shift: lbox.as_ref().map(|_| shift.clone()),
            label: None,
        })
        .collect();
    let wall_specs: Vec<WallContactSpec> = walls
        .iter()
        .zip(&alive_w)
        .filter(|(_, &a)| a)
        .map(|(&(k, a, upper), _)| {
            let mut normal = vec![0.0; d];
            normal[a] = if upper { -1.0 } else { 1.0 };
            WallContactSpec {
                particle: k,
                normal,
                wall: format!("{}{}", AXES[a], if upper { "hi" } else { "lo" }),
                label: Some("wall".into()),
            }
        })
        .collect();
    let nc = contacts.len() + wall_specs.len();
    let live = n - rattlers;
    let target = match (s.target, lbox.is_some()) {
        (ImportTarget::Auto | ImportTarget::Pressure, true) => TargetSpec::Stress {
            pressure: Some(1.0),
            anisotropy: None,
            shear: None,
            angle_deg: None,
            tensor: None,
            volume: None,
        },
        (ImportTarget::Isotropic, true) if d == 2 => TargetSpec::isotropic(1.0),
        (ImportTarget::Isotropic, true) => TargetSpec::Stress {
            pressure: None,
            anisotropy: None,
            shear: None,
            angle_deg: None,
            tensor: Some(vec![1.0, 1.0, 1.0, 0.0, 0.0, 0.0]),
            volume: None,
        },
        (ImportTarget::Auto | ImportTarget::TotalForce, _) => TargetSpec::TotalForce {
            total: nc.max(1) as f64,
        },
        (ImportTarget::Pressure | ImportTarget::Isotropic, false) => {
            return Err(FneError::setting(
                "target",
                "a stress target needs a periodic box; use the total-force target",
            ))
        }
    };
    if nc == 0 {
        return Err(FneError::geometry(
            path,
            "contacts",
            format!(
                "no contacts within the tolerance {tol:e}{}: raise --tolerance, or check the radius column and the box",
                if s.remove_rattlers { " after removing rattlers" } else { "" }
            ),
        ));
    }
    let name = if s.name.is_empty() {
        raw.source.clone()
    } else {
        s.name.clone()
    };
    let file = PackingFile {
        format: FORMAT_NAME.to_string(),
        version: FORMAT_VERSION,
        name,
        dimension: d,
        periodic_box: lbox,
        // The declared contacts must validate: tolerance at least t.
        contact_tolerance: Some(tol),
        particles: positions
            .into_iter()
            .zip(&raw.radii)
            .map(|(position, &radius)| ParticleSpec { position, radius })
            .collect(),
        contacts,
        detect_contacts: None,
        walls: wall_specs,
        target,
    };
    Packing::from_file(file.clone(), path)?;
    let report = ImportReport {
        particles: n,
        rattlers,
        contacts: file.contacts.len(),
        wall_contacts: file.walls.len(),
        z: if live > 0 {
            (2 * file.contacts.len() + file.walls.len()) as f64 / live as f64
        } else {
            0.0
        },
        max_overlap: if max_overlap.is_finite() {
            max_overlap
        } else {
            0.0
        },
        tolerance: tol,
    };
    Ok(Imported { file, report })
}
