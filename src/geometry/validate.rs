//! Checks of a packing file that need no contact geometry: header, particles, periodic box,
//! tolerances and the target. Every problem is a [`FneError::Geometry`] naming the file and
//! the field path (`particles[3].radius`), in the order the loader meets them.

use super::format::{
    PackingFile, TargetSpec, DEFAULT_CONTACT_TOLERANCE, FORMAT_NAME, FORMAT_VERSION, MAX_PARTICLES,
};
use crate::error::{FneError, Result};
use std::path::Path;

/// Builds the errors of one packing file: `FILE: PLACE: PROBLEM`.
#[derive(Debug, Clone, Copy)]
pub(super) struct FileErrors<'a> {
    path: &'a Path,
}

impl<'a> FileErrors<'a> {
    /// Errors of the file at `path` (used only in messages).
    pub(super) fn new(path: &'a Path) -> Self {
        FileErrors { path }
    }

    /// The error at field path `place`.
    pub(super) fn at(&self, place: impl Into<String>, problem: impl Into<String>) -> FneError {
        FneError::geometry(self.path, place, problem)
    }
}

/// Format name and version, dimension (2 or 3) and particle count (1 to [`MAX_PARTICLES`]).
pub(super) fn header(file: &PackingFile, err: FileErrors) -> Result<()> {
    if file.format != FORMAT_NAME {
        return Err(err.at(
            "format",
            format!("expected \"{FORMAT_NAME}\", found \"{}\"", file.format),
        ));
    }
    if file.version != FORMAT_VERSION {
        return Err(err.at(
            "version",
            format!(
                "this fne reads version {FORMAT_VERSION}, the file says {}",
                file.version
            ),
        ));
    }
    let d = file.dimension;
    if d != 2 && d != 3 {
        return Err(err.at("dimension", format!("must be 2 or 3, found {d}")));
    }
    if file.particles.is_empty() {
        return Err(err.at("particles", "the packing has no particles"));
    }
    if file.particles.len() > MAX_PARTICLES {
        return Err(err.at(
            "particles",
            format!(
                "{} particles exceeds the limit of {MAX_PARTICLES}",
                file.particles.len()
            ),
        ));
    }
    Ok(())
}

/// Contact labels name force classes beside the built-in ones: a label must be non-empty,
/// without commas (`--classes` lists are comma-separated) or control characters, must not be
/// `all` (the pooled class of every force) and must not start with `label:` (the prefix fne
/// gives a label that repeats a built-in class name of the other kind, e.g. `label:wall` for
/// interparticle contacts labelled `wall`), so that no two labels share a class by accident.
pub(super) fn labels(file: &PackingFile, err: FileErrors) -> Result<()> {
    let listed = file
        .contacts
        .iter()
        .enumerate()
        .map(|(k, c)| (format!("contacts[{k}].label"), &c.label))
        .chain(
            file.walls
                .iter()
                .enumerate()
                .map(|(k, w)| (format!("walls[{k}].label"), &w.label)),
        );
    for (place, label) in listed {
        let Some(l) = label else { continue };
        let problem = if l.is_empty() {
            Some("a label must not be empty".to_string())
        } else if l == "all" {
            Some("\"all\" is reserved for the class of every force; choose another label".into())
        } else if l.starts_with(RESERVED_LABEL_PREFIX) {
            Some(format!(
                "labels must not start with \"{RESERVED_LABEL_PREFIX}\": fne names a label that repeats a built-in class this way (\"{l}\" could merge with one)"
            ))
        } else if l.contains(',') || l.chars().any(char::is_control) {
            Some(format!(
                "{l:?}: a label must not contain commas or control characters (class lists are comma-separated)"
            ))
        } else {
            None
        };
        if let Some(p) = problem {
            return Err(err.at(place, p));
        }
    }
    Ok(())
}

/// The prefix of a class named after a label that repeats a built-in class name
/// (`label:wall`); labels in a packing file must not start with it.
pub const RESERVED_LABEL_PREFIX: &str = "label:";

/// Whether a relative tolerance is usable: finite and in [0, 1).
fn is_relative_tolerance(tol: f64) -> bool {
    tol.is_finite() && (0.0..1.0).contains(&tol)
}

/// The relative tolerance of declared contacts (default [`DEFAULT_CONTACT_TOLERANCE`]), in [0, 1).
pub(super) fn contact_tolerance(file: &PackingFile, err: FileErrors) -> Result<f64> {
    let tol = file.contact_tolerance.unwrap_or(DEFAULT_CONTACT_TOLERANCE);
    if !is_relative_tolerance(tol) {
        return Err(err.at(
            "contact_tolerance",
            format!("must be in [0, 1), found {tol}"),
        ));
    }
    Ok(tol)
}

/// The relative gap of `detect_contacts`, in [0, 1).
pub(super) fn detect_tolerance(tolerance: f64, err: FileErrors) -> Result<f64> {
    if !is_relative_tolerance(tolerance) {
        return Err(err.at(
            "detect_contacts.tolerance",
            format!("must be in [0, 1), found {tolerance}"),
        ));
    }
    Ok(tolerance)
}

/// The periodic box: d positive finite side lengths, or `None` for a non-periodic packing.
pub(super) fn periodic_box(file: &PackingFile, err: FileErrors) -> Result<Option<Vec<f64>>> {
    let d = file.dimension;
    let Some(l) = &file.periodic_box else {
        return Ok(None);
    };
    if l.len() != d {
        return Err(err.at(
            "periodic_box",
            format!("needs {d} lengths, found {}", l.len()),
        ));
    }
    for (k, &x) in l.iter().enumerate() {
        if !(x.is_finite() && x > 0.0) {
            return Err(err.at(
                format!("periodic_box[{k}]"),
                format!("must be a positive finite length, found {x}"),
            ));
        }
    }
    Ok(Some(l.clone()))
}

/// Centres (d finite coordinates each) and radii (positive, finite) of the particles.
pub(super) fn particles(file: &PackingFile, err: FileErrors) -> Result<(Vec<Vec<f64>>, Vec<f64>)> {
    let d = file.dimension;
    let mut positions = Vec::with_capacity(file.particles.len());
    let mut radii = Vec::with_capacity(file.particles.len());
    for (p, spec) in file.particles.iter().enumerate() {
        if spec.position.len() != d {
            return Err(err.at(
                format!("particles[{p}].position"),
                format!("needs {d} coordinates, found {}", spec.position.len()),
            ));
        }
        if let Some(k) = spec.position.iter().position(|x| !x.is_finite()) {
            return Err(err.at(format!("particles[{p}].position[{k}]"), "must be finite"));
        }
        if !(spec.radius.is_finite() && spec.radius > 0.0) {
            return Err(err.at(
                format!("particles[{p}].radius"),
                format!("must be a positive finite number, found {}", spec.radius),
            ));
        }
        positions.push(spec.position.clone());
        radii.push(spec.radius);
    }
    Ok((positions, radii))
}

/// The target of a packing of dimension `d`: finite positive loads, a wall-load target on a
/// wall some contact in `walls_in_use` belongs to, a stress target with a volume (explicit,
/// or the periodic box) and the components its dimension allows.
pub(super) fn target(
    t: &TargetSpec,
    d: usize,
    periodic: bool,
    walls_in_use: &[&str],
    err: FileErrors,
) -> Result<()> {
    let finite = |place: &str, x: f64| -> Result<()> {
        if x.is_finite() {
            Ok(())
        } else {
            Err(err.at(place, format!("must be finite, found {x}")))
        }
    };
    match t {
        TargetSpec::WallLoad { wall, total } => {
            finite("target.total", *total)?;
            if *total <= 0.0 {
                return Err(err.at(
                    "target.total",
                    format!("a wall load must be positive, found {total}"),
                ));
            }
            if !walls_in_use.contains(&wall.as_str()) {
                return Err(err.at(
                    "target.wall",
                    format!("no wall contact belongs to wall \"{wall}\""),
                ));
            }
        }
        TargetSpec::TotalForce { total } => {
            finite("target.total", *total)?;
            if *total <= 0.0 {
                return Err(err.at(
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
            stress_volume(*volume, periodic, err)?;
            match (tensor, d) {
                (Some(_), 2) => {
                    return Err(err.at(
                        "target.tensor",
                        "in 2D give pressure, anisotropy and shear instead",
                    ))
                }
                (Some(tv), 3) => stress_tensor(
                    tv,
                    pressure.is_some() || anisotropy.is_some() || shear.is_some(),
                    err,
                )?,
                _ => {
                    let p = pressure.ok_or_else(|| {
                        err.at("target.pressure", "a stress target needs a pressure")
                    })?;
                    if p <= 0.0 {
                        return Err(err.at(
                            "target.pressure",
                            format!("must be positive (compressive), found {p}"),
                        ));
                    }
                    if d == 3 && (anisotropy.is_some() || shear.is_some() || angle_deg.is_some()) {
                        return Err(
                            err.at("target", "in 3D give pressure alone or the full tensor")
                        );
                    }
                    let a = anisotropy.unwrap_or(0.0);
                    if a.abs() >= 1.0 {
                        return Err(err.at(
                            "target.anisotropy",
                            format!("must lie in (-1, 1): a = (sxx - syy)/(sxx + syy) with both principal stresses compressive, found {a}"),
                        ));
                    }
                    let s = shear.unwrap_or(0.0) / p;
                    if a * a + s * s >= 1.0 {
                        return Err(err.at(
                            "target.shear",
                            format!("anisotropy {a} and shear/pressure {s} make a principal stress tensile or zero (need anisotropy^2 + (shear/pressure)^2 < 1), which repulsive forces cannot carry"),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

/// A stress target's volume: positive if given, else the packing must be periodic.
fn stress_volume(volume: Option<f64>, periodic: bool, err: FileErrors) -> Result<()> {
    match volume {
        Some(v) if v <= 0.0 => Err(err.at("target.volume", format!("must be positive, found {v}"))),
        Some(_) => Ok(()),
        None if !periodic => Err(err.at(
            "target.volume",
            "a stress target on a packing without periodic_box needs an explicit volume",
        )),
        None => Ok(()),
    }
}

/// A 3D stress tensor [xx, yy, zz, xy, xz, yz]: six finite components, no pressure,
/// anisotropy or shear beside it (`with_components`), positive (compressive) trace.
fn stress_tensor(tv: &[f64], with_components: bool, err: FileErrors) -> Result<()> {
    if tv.len() != 6 {
        return Err(err.at(
            "target.tensor",
            format!(
                "needs 6 components [xx, yy, zz, xy, xz, yz], found {}",
                tv.len()
            ),
        ));
    }
    for (k, x) in tv.iter().enumerate() {
        if !x.is_finite() {
            return Err(err.at(
                format!("target.tensor[{k}]"),
                format!("must be finite, found {x}"),
            ));
        }
    }
    if with_components {
        return Err(err.at("target", "give either tensor or pressure/anisotropy/shear"));
    }
    if tv[0] + tv[1] + tv[2] <= 0.0 {
        return Err(err.at("target.tensor", "the trace must be positive (compressive)"));
    }
    Ok(())
}
