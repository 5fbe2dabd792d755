//! The files of `fne threshold --out`: threshold.json and the two extremal networks,
//! extremal-max.csv and extremal-min.csv.

use super::{Bisection, Extremum, Threshold};
use crate::error::{FneError, Result};
use crate::geometry::{ContactKind, Packing};
use crate::io::outdir::OutputDir;
use crate::io::write_atomic;
use std::path::Path;

/// CSV of an extremal network: `contact, i, j, ux, uy, force, force_relative, force_centre,
/// force_centre_relative` where `j` is `wall:NAME` for a wall contact, `force` is the vertex
/// of the optimal face (the crossover result; the face-centre force when the vertex failed
/// its checks, `ext.vertex_error`), `force_centre` the interior-point LP's point of the
/// optimal face, and `*_relative = * / force_unit`.
pub fn extremal_csv(p: &Packing, ext: &Extremum, force_unit: f64) -> Result<Vec<u8>> {
    let e = |e: csv::Error| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    };
    if ext.forces.len() != p.contacts.len() {
        return Err(FneError::Numerical {
            stage: "extremal CSV".into(),
            detail: format!(
                "{} forces for {} contacts",
                ext.forces.len(),
                p.contacts.len()
            ),
        });
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "contact",
        "i",
        "j",
        "ux",
        "uy",
        "force",
        "force_relative",
        "force_centre",
        "force_centre_relative",
    ])
    .map_err(e)?;
    let vertex = match (&ext.vertex, &ext.vertex_error) {
        (Some(v), None) => &v.forces,
        _ => &ext.forces,
    };
    for (k, (c, (f, fc))) in p
        .contacts
        .iter()
        .zip(vertex.iter().zip(&ext.forces))
        .enumerate()
    {
        let (i, j) = match &c.kind {
            ContactKind::Interparticle { i, j } => (i.to_string(), j.to_string()),
            ContactKind::Wall { particle, wall } => (particle.to_string(), format!("wall:{wall}")),
        };
        w.write_record([
            k.to_string(),
            i,
            j,
            format!("{:.12e}", c.direction[0]),
            format!("{:.12e}", c.direction.get(1).copied().unwrap_or(0.0)),
            format!("{f:.17e}"),
            format!("{:.17e}", f / force_unit),
            format!("{fc:.12e}"),
            format!("{:.12e}", fc / force_unit),
        ])
        .map_err(e)?;
    }
    w.into_inner().map_err(|e| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    })
}

/// threshold.json (pretty-printed): fne's version, the geometry path as given, the
/// [`Threshold`] and the [`Bisection`] (null without one).
pub fn threshold_json(
    geometry: &Path,
    threshold: &Threshold,
    bisection: Option<&Bisection>,
) -> serde_json::Result<Vec<u8>> {
    let v = serde_json::json!({
        "fne_version": env!("CARGO_PKG_VERSION"),
        "geometry": geometry.display().to_string(),
        "threshold": threshold,
        "bisection": bisection,
    });
    serde_json::to_vec_pretty(&v)
}

/// Write the outputs of a threshold computation into `dir` (opened with [`OutputDir::create`], which refuses a directory holding another output and locks it), each file
/// atomically: extremal-max.csv and extremal-min.csv ([`extremal_csv`] of `threshold.max` and
/// `threshold.min`), then threshold.json ([`threshold_json`]). `packing` is the packing the
/// threshold was computed for, `geometry` its path as given. Returns the names of the files
/// written, in that order.
pub fn write_threshold_outputs(
    out: &OutputDir,
    geometry: &Path,
    packing: &Packing,
    threshold: &Threshold,
    bisection: Option<&Bisection>,
) -> Result<Vec<&'static str>> {
    let dir = out.path();
    let json_path = dir.join("threshold.json");
    let json = threshold_json(geometry, threshold, bisection).map_err(|e| FneError::Write {
        path: json_path.clone(),
        source: std::io::Error::other(e),
    })?;
    let t = threshold;
    write_atomic(
        &dir.join("extremal-max.csv"),
        &extremal_csv(packing, &t.max, t.force_unit)?,
    )?;
    write_atomic(
        &dir.join("extremal-min.csv"),
        &extremal_csv(packing, &t.min, t.force_unit)?,
    )?;
    write_atomic(&json_path, &json)?;
    Ok(vec![
        "extremal-max.csv",
        "extremal-min.csv",
        "threshold.json",
    ])
}
