//! Packing geometry: the documented JSON file format (`docs/formats.md`), its loader and
//! validation, and the resolved [`Packing`] with unit contact directions and branch lengths.
//!
//! Conventions (hold for every resolved packing):
//! - an interparticle contact `(i, j)` has unit direction `u` pointing from particle `i` to
//!   particle `j` (through the periodic image `shift` if given); a repulsive force `f >= 0`
//!   acts as `+f u` on `j` and `-f u` on `i`;
//! - a wall contact has unit `normal`, the direction in which the wall pushes the particle;
//! - branch length `r` of an interparticle contact is the centre-to-centre distance, of a wall
//!   contact the particle radius (centre to contact point). Lengths are in the file's units.

use crate::error::{FneError, Result};
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::path::Path;

/// The `format` string every packing file carries.
pub const FORMAT_NAME: &str = "fne-packing";
/// The format version this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;
/// Largest number of particles a file may declare (protects against absurd sizes).
pub const MAX_PARTICLES: usize = 10_000_000;

/// A packing file as written on disk (serde mirror of the JSON).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PackingFile {
    /// Must be `"fne-packing"`.
    pub format: String,
    /// Must be 1.
    pub version: u32,
    /// Free text, used in summaries.
    #[serde(default)]
    pub name: String,
    /// Spatial dimension d: 2 (disks) or 3 (spheres).
    pub dimension: usize,
    /// Periodic box side lengths (length d), if the packing is periodic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub periodic_box: Option<Vec<f64>>,
    /// Relative tolerance for declared contacts: `| |x_j - x_i| - (r_i + r_j) | <= tol (r_i + r_j)`.
    /// Default 1e-6.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_tolerance: Option<f64>,
    /// The particles; contacts refer to them by 0-based index in this list.
    pub particles: Vec<ParticleSpec>,
    /// Interparticle contacts. Either list them or set `detect_contacts`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub contacts: Vec<ContactSpec>,
    /// Detect interparticle contacts from positions instead of listing them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detect_contacts: Option<DetectSpec>,
    /// Particle-wall contacts.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub walls: Vec<WallContactSpec>,
    /// What fixes the force scale: a wall load, the total force, or the stress tensor.
    pub target: TargetSpec,
}

/// One particle.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ParticleSpec {
    /// Centre position, length d.
    pub position: Vec<f64>,
    /// Radius, > 0.
    pub radius: f64,
}

/// A declared interparticle contact.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Index of the first particle.
    pub i: usize,
    /// Index of the second particle.
    pub j: usize,
    /// Periodic image of `j` (integer multiples of the box lengths added to its position).
    /// Default: the minimum image.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shift: Option<Vec<i64>>,
    /// Optional force class label (e.g. "typeI").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
}

/// Contact detection from positions.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DetectSpec {
    /// Two particles touch when `|x_j - x_i| <= (1 + tolerance)(r_i + r_j)`.
    pub tolerance: f64,
}

/// A particle-wall contact.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct WallContactSpec {
    /// Index of the particle.
    pub particle: usize,
    /// Direction in which the wall pushes the particle (normalised on load).
    pub normal: Vec<f64>,
    /// Name of the wall (e.g. "bottom"); wall-load targets refer to it. Default "wall".
    #[serde(default = "default_wall_name")]
    pub wall: String,
    /// Optional force class label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
}

fn default_wall_name() -> String {
    "wall".to_string()
}

/// What fixes the force scale (Sec. 6.2.2).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum TargetSpec {
    /// Boxed scene: the forces on the named wall sum to `total` (one scale row).
    WallLoad { wall: String, total: f64 },
    /// The sum of all contact forces is `total` (one scale row).
    TotalForce { total: f64 },
    /// Stress tensor sigma = (1/V) sum_c f_c r_c u_c u_c^T, V the box volume (or `volume`).
    /// 2D: `pressure` p = (sxx + syy)/2, `anisotropy` (sxx - syy)/(sxx + syy), `shear` sxy,
    /// in axes rotated by `angle_deg` from the packing's x axis; a component that is absent is
    /// free (no row). 3D: `pressure` = trace/3, or the full `tensor` [xx, yy, zz, xy, xz, yz].
    Stress {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        pressure: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        anisotropy: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        shear: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        angle_deg: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        tensor: Option<Vec<f64>>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        volume: Option<f64>,
    },
}

impl TargetSpec {
    /// Isotropic stress at pressure `pressure` (no anisotropy, no shear; the box volume).
    pub fn isotropic(pressure: f64) -> TargetSpec {
        TargetSpec::Stress {
            pressure: Some(pressure),
            anisotropy: Some(0.0),
            shear: Some(0.0),
            angle_deg: Some(0.0),
            tensor: None,
            volume: None,
        }
    }
}

/// Kind of a resolved contact.
#[derive(Debug, Clone, PartialEq)]
pub enum ContactKind {
    /// Between particles `i` and `j`.
    Interparticle { i: usize, j: usize },
    /// Between `particle` and the wall named `wall`.
    Wall { particle: usize, wall: String },
}

/// A resolved contact: one unknown force magnitude f >= 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    pub kind: ContactKind,
    /// Unit direction (from i to j, or the wall normal), length d.
    pub direction: Vec<f64>,
    /// Branch length r (see module docs).
    pub branch_length: f64,
    /// Optional user label.
    pub label: Option<String>,
}

/// A validated packing: particles, resolved contacts and the force-scale target.
#[derive(Debug, Clone)]
pub struct Packing {
    pub name: String,
    pub dimension: usize,
    pub positions: Vec<Vec<f64>>,
    pub radii: Vec<f64>,
    pub periodic_box: Option<Vec<f64>>,
    pub contacts: Vec<Contact>,
    pub target: TargetSpec,
}

impl Packing {
    /// Number of particles N.
    pub fn n_particles(&self) -> usize {
        self.radii.len()
    }

    /// Volume (area in 2D) of the periodic box, if any.
    pub fn box_volume(&self) -> Option<f64> {
        self.periodic_box.as_ref().map(|l| l.iter().product())
    }

    /// Load and validate a packing file.
    pub fn load(path: &Path) -> Result<Packing> {
        let text = std::fs::read_to_string(path).map_err(|source| FneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json_str(&text, path)
    }

    /// Parse and validate packing JSON; `path` is used only in error messages.
    pub fn from_json_str(text: &str, path: &Path) -> Result<Packing> {
        let file: PackingFile = serde_json::from_str(text).map_err(|e| {
            let place = if e.line() > 0 {
                format!("line {}, column {}", e.line(), e.column())
            } else {
                "file".to_string()
            };
            // serde_json appends " at line L column C"; we already name the place.
            let msg = e.to_string();
            let problem = match msg.rfind(" at line ") {
                Some(k) => msg[..k].to_string(),
                None => msg,
            };
            FneError::geometry(path, place, problem)
        })?;
        Self::from_file(file, path)
    }

    /// Validate an in-memory packing file; `path` is used only in error messages.
    pub fn from_file(file: PackingFile, path: &Path) -> Result<Packing> {
        let err = |place: String, problem: String| FneError::geometry(path, place, problem);
        if file.format != FORMAT_NAME {
            return Err(err(
                "format".into(),
                format!("expected \"{FORMAT_NAME}\", found \"{}\"", file.format),
            ));
        }
        if file.version != FORMAT_VERSION {
            return Err(err(
                "version".into(),
                format!(
                    "this fne reads version {FORMAT_VERSION}, the file says {}",
                    file.version
                ),
            ));
        }
        let d = file.dimension;
        if d != 2 && d != 3 {
            return Err(err(
                "dimension".into(),
                format!("must be 2 or 3, found {d}"),
            ));
        }
        if file.particles.is_empty() {
            return Err(err(
                "particles".into(),
                "the packing has no particles".into(),
            ));
        }
        if file.particles.len() > MAX_PARTICLES {
            return Err(err(
                "particles".into(),
                format!(
                    "{} particles exceeds the limit of {MAX_PARTICLES}",
                    file.particles.len()
                ),
            ));
        }
        let tol = file.contact_tolerance.unwrap_or(1e-6);
        if !(tol.is_finite() && tol >= 0.0 && tol < 1.0) {
            return Err(err(
                "contact_tolerance".into(),
                format!("must be in [0, 1), found {tol}"),
            ));
        }
        let lbox = match &file.periodic_box {
            None => None,
            Some(l) => {
                if l.len() != d {
                    return Err(err(
                        "periodic_box".into(),
                        format!("needs {d} lengths, found {}", l.len()),
                    ));
                }
                for (k, &x) in l.iter().enumerate() {
                    if !(x.is_finite() && x > 0.0) {
                        return Err(err(
                            format!("periodic_box[{k}]"),
                            format!("must be a positive finite length, found {x}"),
                        ));
                    }
                }
                Some(l.clone())
            }
        };
        let mut positions = Vec::with_capacity(file.particles.len());
        let mut radii = Vec::with_capacity(file.particles.len());
        for (p, spec) in file.particles.iter().enumerate() {
            if spec.position.len() != d {
                return Err(err(
                    format!("particles[{p}].position"),
                    format!("needs {d} coordinates, found {}", spec.position.len()),
                ));
            }
            if let Some(k) = spec.position.iter().position(|x| !x.is_finite()) {
                return Err(err(
                    format!("particles[{p}].position[{k}]"),
                    "must be finite".into(),
                ));
            }
            if !(spec.radius.is_finite() && spec.radius > 0.0) {
                return Err(err(
                    format!("particles[{p}].radius"),
                    format!("must be a positive finite number, found {}", spec.radius),
                ));
            }
            positions.push(spec.position.clone());
            radii.push(spec.radius);
        }
        let n = radii.len();

        // Interparticle contacts: declared or detected.
        let mut declared: Vec<(usize, usize, Option<Vec<i64>>, Option<String>, String)> =
            Vec::new();
        match (&file.detect_contacts, file.contacts.is_empty()) {
            (Some(_), false) => {
                return Err(err(
                    "detect_contacts".into(),
                    "give either a contact list or detect_contacts, not both".into(),
                ))
            }
            (Some(det), true) => {
                if !(det.tolerance.is_finite() && det.tolerance >= 0.0 && det.tolerance < 1.0) {
                    return Err(err(
                        "detect_contacts.tolerance".into(),
                        format!("must be in [0, 1), found {}", det.tolerance),
                    ));
                }
                for (i, j, shift) in
                    detect_contacts(&positions, &radii, lbox.as_deref(), det.tolerance)
                {
                    declared.push((
                        i,
                        j,
                        Some(shift),
                        None,
                        format!("detected contact ({i}, {j})"),
                    ));
                }
            }
            (None, _) => {
                for (c, spec) in file.contacts.iter().enumerate() {
                    declared.push((
                        spec.i,
                        spec.j,
                        spec.shift.clone(),
                        spec.label.clone(),
                        format!("contacts[{c}]"),
                    ));
                }
            }
        }

        let mut contacts = Vec::with_capacity(declared.len() + file.walls.len());
        let mut seen: HashSet<(usize, usize, Vec<i64>)> = HashSet::new();
        for (i, j, shift, label, place) in declared {
            for (name, idx) in [("i", i), ("j", j)] {
                if idx >= n {
                    return Err(err(
                        format!("{place}.{name}"),
                        format!("particle {idx} does not exist (the file has {n} particles, indices 0..{})", n - 1),
                    ));
                }
            }
            if i == j {
                return Err(err(
                    place,
                    format!("a particle cannot touch itself (i = j = {i})"),
                ));
            }
            let shift = match (shift, &lbox) {
                (Some(s), Some(_)) if s.len() != d => {
                    return Err(err(
                        format!("{place}.shift"),
                        format!("needs {d} integers, found {}", s.len()),
                    ))
                }
                (Some(s), None) if s.iter().any(|&k| k != 0) => {
                    return Err(err(
                        format!("{place}.shift"),
                        "a periodic shift needs a periodic_box".into(),
                    ))
                }
                (Some(s), Some(_)) => s,
                (None, Some(l)) => min_image_shift(&positions[i], &positions[j], l),
                (_, None) => vec![0; d],
            };
            let mut delta: Vec<f64> = (0..d).map(|a| positions[j][a] - positions[i][a]).collect();
            if let Some(l) = &lbox {
                for a in 0..d {
                    delta[a] += shift[a] as f64 * l[a];
                }
            }
            let dist = delta.iter().map(|x| x * x).sum::<f64>().sqrt();
            let contact_distance = radii[i] + radii[j];
            if !(dist.is_finite() && contact_distance.is_finite()) {
                return Err(err(
                    place,
                    format!("particles {i} and {j}: the centre distance ({dist:e}) or the radii sum ({contact_distance:e}) overflows; rescale the packing"),
                ));
            }
            if (dist - contact_distance).abs() > tol * contact_distance {
                let what = if dist < contact_distance {
                    "overlap"
                } else {
                    "do not touch"
                };
                return Err(err(
                    place,
                    format!(
                        "particles {i} and {j} {what}: centre distance {dist:.9} but radii sum {contact_distance:.9} (relative tolerance {tol:e})"
                    ),
                ));
            }
            // Normalise the pair so that (i, j, shift) and (j, i, -shift) are the same contact.
            let key = if i < j {
                (i, j, shift.clone())
            } else {
                (j, i, shift.iter().map(|k| -k).collect())
            };
            if !seen.insert(key) {
                return Err(err(
                    place,
                    format!("duplicate contact between particles {i} and {j}"),
                ));
            }
            contacts.push(Contact {
                kind: ContactKind::Interparticle { i, j },
                direction: delta.iter().map(|x| x / dist).collect(),
                branch_length: dist,
                label,
            });
        }

        let mut seen_walls: HashSet<(usize, String)> = HashSet::new();
        for (w, spec) in file.walls.iter().enumerate() {
            let place = format!("walls[{w}]");
            if spec.particle >= n {
                return Err(err(
                    format!("{place}.particle"),
                    format!(
                        "particle {} does not exist (the file has {n} particles)",
                        spec.particle
                    ),
                ));
            }
            if spec.normal.len() != d {
                return Err(err(
                    format!("{place}.normal"),
                    format!("needs {d} components, found {}", spec.normal.len()),
                ));
            }
            let norm = spec.normal.iter().map(|x| x * x).sum::<f64>().sqrt();
            if !(norm.is_finite() && norm > 0.0) {
                return Err(err(
                    format!("{place}.normal"),
                    "must be a finite non-zero vector".into(),
                ));
            }
            if !seen_walls.insert((spec.particle, spec.wall.clone())) {
                return Err(err(
                    place,
                    format!(
                        "duplicate contact between particle {} and wall \"{}\"",
                        spec.particle, spec.wall
                    ),
                ));
            }
            contacts.push(Contact {
                kind: ContactKind::Wall {
                    particle: spec.particle,
                    wall: spec.wall.clone(),
                },
                direction: spec.normal.iter().map(|x| x / norm).collect(),
                branch_length: radii[spec.particle],
                label: spec.label.clone(),
            });
        }
        if contacts.is_empty() {
            return Err(err("contacts".into(), "the packing has no contacts".into()));
        }

        validate_target(&file.target, d, lbox.is_some(), &contacts, path)?;

        Ok(Packing {
            name: file.name.clone(),
            dimension: d,
            positions,
            radii,
            periodic_box: lbox,
            contacts,
            target: file.target,
        })
    }
}

fn validate_target(
    t: &TargetSpec,
    d: usize,
    periodic: bool,
    contacts: &[Contact],
    path: &Path,
) -> Result<()> {
    let err = |place: &str, problem: String| FneError::geometry(path, place, problem);
    let finite = |place: &str, x: f64| -> Result<()> {
        if x.is_finite() {
            Ok(())
        } else {
            Err(err(place, format!("must be finite, found {x}")))
        }
    };
    match t {
        TargetSpec::WallLoad { wall, total } => {
            finite("target.total", *total)?;
            if *total <= 0.0 {
                return Err(err(
                    "target.total",
                    format!("a wall load must be positive, found {total}"),
                ));
            }
            let any = contacts
                .iter()
                .any(|c| matches!(&c.kind, ContactKind::Wall { wall: w, .. } if w == wall));
            if !any {
                return Err(err(
                    "target.wall",
                    format!("no wall contact belongs to wall \"{wall}\""),
                ));
            }
        }
        TargetSpec::TotalForce { total } => {
            finite("target.total", *total)?;
            if *total <= 0.0 {
                return Err(err(
                    "target.total",
                    format!("the total force must be positive, found {total}"),
                ));
            }
        }
        TargetSpec::Stress {
            pressure,
            anisotropy,
            shear,
            angle_deg,
            tensor,
            volume,
        } => {
            for (name, v) in [
                ("target.pressure", pressure),
                ("target.anisotropy", anisotropy),
                ("target.shear", shear),
                ("target.angle_deg", angle_deg),
                ("target.volume", volume),
            ] {
                if let Some(x) = v {
                    finite(name, *x)?;
                }
            }
            if let Some(v) = volume {
                if *v <= 0.0 {
                    return Err(err("target.volume", format!("must be positive, found {v}")));
                }
            } else if !periodic {
                return Err(err(
                    "target.volume",
                    "a stress target on a packing without periodic_box needs an explicit volume"
                        .into(),
                ));
            }
            match (tensor, d) {
                (Some(_), 2) => {
                    return Err(err(
                        "target.tensor",
                        "in 2D give pressure, anisotropy and shear instead".into(),
                    ))
                }
                (Some(tv), 3) => {
                    if tv.len() != 6 {
                        return Err(err(
                            "target.tensor",
                            format!(
                                "needs 6 components [xx, yy, zz, xy, xz, yz], found {}",
                                tv.len()
                            ),
                        ));
                    }
                    for (k, x) in tv.iter().enumerate() {
                        finite(&format!("target.tensor[{k}]"), *x)?;
                    }
                    if pressure.is_some() || anisotropy.is_some() || shear.is_some() {
                        return Err(err(
                            "target",
                            "give either tensor or pressure/anisotropy/shear".into(),
                        ));
                    }
                    if tv[0] + tv[1] + tv[2] <= 0.0 {
                        return Err(err(
                            "target.tensor",
                            "the trace must be positive (compressive)".into(),
                        ));
                    }
                }
                _ => {
                    let p = pressure.ok_or_else(|| {
                        err("target.pressure", "a stress target needs a pressure".into())
                    })?;
                    if p <= 0.0 {
                        return Err(err(
                            "target.pressure",
                            format!("must be positive (compressive), found {p}"),
                        ));
                    }
                    if d == 3 && (anisotropy.is_some() || shear.is_some() || angle_deg.is_some()) {
                        return Err(err(
                            "target",
                            "in 3D give pressure alone or the full tensor".into(),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// The integer image shift of `xj` that brings it closest to `xi` in a periodic box.
pub fn min_image_shift(xi: &[f64], xj: &[f64], l: &[f64]) -> Vec<i64> {
    xi.iter()
        .zip(xj)
        .zip(l)
        .map(|((a, b), len)| -((b - a) / len).round() as i64)
        .collect()
}

/// All pairs whose centre distance is within `(1 + tol)` of the radii sum, with the image
/// shift of `j` (minimum image in a periodic box). O(N) with a cell list.
pub fn detect_contacts(
    positions: &[Vec<f64>],
    radii: &[f64],
    lbox: Option<&[f64]>,
    tol: f64,
) -> Vec<(usize, usize, Vec<i64>)> {
    let n = radii.len();
    if n == 0 {
        return Vec::new();
    }
    let d = positions[0].len();
    let rmax = radii.iter().cloned().fold(0.0, f64::max);
    let cell = 2.0 * rmax * (1.0 + tol) * 1.000001;
    let (lo, hi): (Vec<f64>, Vec<f64>) = match lbox {
        Some(l) => (vec![0.0; d], l.to_vec()),
        None => (
            (0..d)
                .map(|a| positions.iter().map(|p| p[a]).fold(f64::INFINITY, f64::min))
                .collect(),
            (0..d)
                .map(|a| {
                    positions
                        .iter()
                        .map(|p| p[a])
                        .fold(f64::NEG_INFINITY, f64::max)
                        + 1e-12
                })
                .collect(),
        ),
    };
    let ncell: Vec<usize> = (0..d)
        .map(|a| (((hi[a] - lo[a]) / cell).floor() as usize).clamp(1, 1 << 20))
        .collect();
    // With fewer than 3 cells along a periodic axis the neighbour search would visit cells
    // twice; fall back to brute force on small systems.
    let brute = n <= 64 || ncell.iter().any(|&c| c < 3);
    let mut out = Vec::new();
    let test = |i: usize, j: usize, out: &mut Vec<(usize, usize, Vec<i64>)>| {
        let shift = match lbox {
            Some(l) => min_image_shift(&positions[i], &positions[j], l),
            None => vec![0; d],
        };
        let mut r2 = 0.0;
        for a in 0..d {
            let mut dx = positions[j][a] - positions[i][a];
            if let Some(l) = lbox {
                dx += shift[a] as f64 * l[a];
            }
            r2 += dx * dx;
        }
        let s = (radii[i] + radii[j]) * (1.0 + tol);
        if r2 <= s * s {
            out.push((i, j, shift));
        }
    };
    if brute {
        for i in 0..n {
            for j in (i + 1)..n {
                test(i, j, &mut out);
            }
        }
        return out;
    }
    let cell_of = |p: &[f64]| -> Vec<usize> {
        (0..d)
            .map(|a| {
                let w = (hi[a] - lo[a]) / ncell[a] as f64;
                let mut x = p[a] - lo[a];
                if let Some(l) = lbox {
                    x = x.rem_euclid(l[a]);
                }
                ((x / w).floor() as isize).clamp(0, ncell[a] as isize - 1) as usize
            })
            .collect()
    };
    let flat = |c: &[usize]| -> usize { c.iter().zip(&ncell).fold(0, |acc, (x, m)| acc * m + x) };
    let total: usize = ncell.iter().product();
    let mut bins: Vec<Vec<usize>> = vec![Vec::new(); total];
    let cells: Vec<Vec<usize>> = positions.iter().map(|p| cell_of(p)).collect();
    for (i, c) in cells.iter().enumerate() {
        bins[flat(c)].push(i);
    }
    let offsets: Vec<Vec<isize>> = {
        let mut v = vec![vec![]];
        for _ in 0..d {
            v = v
                .into_iter()
                .flat_map(|o: Vec<isize>| (-1..=1).map(move |k| [o.clone(), vec![k]].concat()))
                .collect();
        }
        v
    };
    for i in 0..n {
        let ci = &cells[i];
        for off in &offsets {
            let mut cj = Vec::with_capacity(d);
            let mut ok = true;
            for a in 0..d {
                let x = ci[a] as isize + off[a];
                let m = ncell[a] as isize;
                if lbox.is_some() {
                    cj.push(x.rem_euclid(m) as usize);
                } else if x < 0 || x >= m {
                    ok = false;
                    break;
                } else {
                    cj.push(x as usize);
                }
            }
            if !ok {
                continue;
            }
            for &j in &bins[flat(&cj)] {
                if j > i {
                    test(i, j, &mut out);
                }
            }
        }
    }
    out.sort_by(|a, b| (a.0, a.1).cmp(&(b.0, b.1)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_disks(extra: &str) -> String {
        format!(
            r#"{{"format":"fne-packing","version":1,"dimension":2,
            "particles":[{{"position":[0,0],"radius":0.5}},{{"position":[1,0],"radius":0.5}}],
            {extra}
            "target":{{"type":"total_force","total":1.0}}}}"#
        )
    }

    #[test]
    fn unknown_particle_in_contact_names_the_field() {
        let e = Packing::from_json_str(
            &two_disks(r#""contacts":[{"i":0,"j":5}],"#),
            Path::new("x.json"),
        )
        .unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("x.json") && m.contains("contacts[0].j") && m.contains("does not exist"),
            "{m}"
        );
    }

    #[test]
    fn missing_field_names_line() {
        let text = r#"{"format":"fne-packing","version":1,"dimension":2,
"particles":[{"position":[0,0]}],"target":{"type":"total_force","total":1}}"#;
        let m = Packing::from_json_str(text, Path::new("y.json"))
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 2") && m.contains("radius"), "{m}");
    }

    #[test]
    fn duplicate_contact_is_rejected_in_either_order() {
        let e = Packing::from_json_str(
            &two_disks(r#""contacts":[{"i":0,"j":1},{"i":1,"j":0}],"#),
            Path::new("z"),
        )
        .unwrap_err();
        assert!(e.to_string().contains("contacts[1]: duplicate"), "{e}");
    }

    #[test]
    fn contact_between_distant_particles_is_rejected() {
        let text = two_disks(r#""contacts":[{"i":0,"j":1}],"#).replace("[1,0]", "[1.5,0]");
        let e = Packing::from_json_str(&text, Path::new("z")).unwrap_err();
        assert!(e.to_string().contains("do not touch"), "{e}");
    }

    #[test]
    fn detected_contacts_match_declared_ones() {
        let p = Packing::from_json_str(
            &two_disks(r#""detect_contacts":{"tolerance":1e-9},"#),
            Path::new("z"),
        )
        .unwrap();
        assert_eq!(p.contacts.len(), 1);
        assert!((p.contacts[0].direction[0] - 1.0).abs() < 1e-15);
    }
}

pub mod generate;
