//! The files of `fne yield --out`: yield.csv (one row per loading angle), polygon.csv (the
//! support LPs and the polygon), extremal-weakest.csv / extremal-strongest.csv (networks at
//! the weakest and strongest loading angle) and summary.json; for an ensemble, ensemble.csv,
//! yield-mean.csv and summary.json.

use super::ensemble::{Spread, YieldEnsemble};
use super::{phi_stats, AngleRow, SectionShear, YieldSurface};
use crate::error::{FneError, Result};
use crate::geometry::{ContactKind, Packing};
use crate::io::write_atomic;
use std::fmt::Write as _;
use std::path::Path;

fn opt(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.15e}")).unwrap_or_default()
}

/// yield.csv: `theta_deg, tau_max, tau_min, phi_plus_deg, phi_minus_deg, status` (empty
/// fields where the load is not carried at that angle).
pub fn yield_csv(rows: &[AngleRow]) -> Vec<u8> {
    let mut s = String::from("theta_deg,tau_max,tau_min,phi_plus_deg,phi_minus_deg,status\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{}",
            r.theta_deg,
            opt(r.tau_max),
            opt(r.tau_min),
            opt(r.phi_plus_deg),
            opt(r.phi_minus_deg),
            r.status
        );
    }
    s.into_bytes()
}

/// polygon.csv: every support LP in order of its normal, `index, normal_deg, x, y, value,
/// bound (the support value certificates use), polished, status, iterations, hull` (`hull` = position in the counter-clockwise polygon, empty for a
/// point inside an edge). x = (σxx − σyy)/(σxx + σyy), y = 2σxy/(σxx + σyy).
pub fn polygon_csv(s: &YieldSurface) -> Vec<u8> {
    let mut out =
        String::from("index,normal_deg,x,y,value,bound,polished,status,iterations,hull\n");
    for (i, p) in s.support.iter().enumerate() {
        let h = s
            .hull
            .iter()
            .position(|&k| k == i)
            .map(|k| k.to_string())
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "{i},{:.12},{:.15e},{:.15e},{:.15e},{:.15e},{},{},{},{h}",
            p.normal_deg, p.x, p.y, p.value, p.bound, p.polished, p.status, p.iterations
        );
    }
    out.into_bytes()
}

/// A force network as CSV: `contact, i, j, ux, uy, force, force_relative` (`j` is
/// `wall:NAME` for a wall contact, `force_relative = force / force_unit`).
pub fn network_csv(p: &Packing, forces: &[f64], force_unit: f64) -> Result<Vec<u8>> {
    if forces.len() != p.contacts.len() {
        return Err(FneError::Numerical {
            stage: "network CSV".into(),
            detail: format!("{} forces for {} contacts", forces.len(), p.contacts.len()),
        });
    }
    let mut s = String::from("contact,i,j,ux,uy,force,force_relative\n");
    for (k, (c, f)) in p.contacts.iter().zip(forces).enumerate() {
        let (i, j) = match &c.kind {
            ContactKind::Interparticle { i, j } => (i.to_string(), j.to_string()),
            ContactKind::Wall { particle, wall } => (particle.to_string(), format!("wall:{wall}")),
        };
        let _ = writeln!(
            s,
            "{k},{i},{j},{:.12e},{:.12e},{:.12e},{:.12e}",
            c.direction[0],
            c.direction.get(1).copied().unwrap_or(0.0),
            f,
            f / force_unit
        );
    }
    Ok(s.into_bytes())
}

fn shear_name(s: SectionShear) -> String {
    match s {
        SectionShear::Zero => "zero".into(),
        SectionShear::Fixed(v) => format!("fixed {v}"),
        SectionShear::Free => "free".into(),
    }
}

/// summary.json (pretty-printed): fne's version, the geometry as given, the shear
/// convention, the number of angles, φ± statistics over them, and the [`YieldSurface`]
/// (polygon, extremes, fabric, settings; the support points are in polygon.csv).
pub fn yield_summary_json(
    geometry: &Path,
    s: &YieldSurface,
    rows: &[AngleRow],
    shear: SectionShear,
) -> serde_json::Result<Vec<u8>> {
    let (pp, pm) = phi_stats(rows);
    let v = serde_json::json!({
        "fne_version": env!("CARGO_PKG_VERSION"),
        "geometry": geometry.display().to_string(),
        "shear": shear_name(shear),
        "n_angles": rows.len(),
        "n_angles_carried": rows.iter().filter(|r| r.tau_max.is_some()).count(),
        "phi_plus_deg": pp,
        "phi_minus_deg": pm,
        "n_lps": s.support.len(),
        "n_vertices": s.hull.len(),
        "vertices": s.vertices(),
        "surface": s,
    });
    serde_json::to_vec_pretty(&v)
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|source| FneError::Write {
        path: dir.to_path_buf(),
        source,
    })
}

fn json_error(path: &Path, e: serde_json::Error) -> FneError {
    FneError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    }
}

/// Write the outputs of one yield surface into `dir` (created if missing), each atomically,
/// everything built before the first write: yield.csv, polygon.csv, extremal-weakest.csv and
/// extremal-strongest.csv (when the isotropic load is inside the surface), then
/// summary.json. Returns the names written, in order.
pub fn write_yield_outputs(
    dir: &Path,
    geometry: &Path,
    packing: &Packing,
    s: &YieldSurface,
    rows: &[AngleRow],
    shear: SectionShear,
) -> Result<Vec<&'static str>> {
    let json_path = dir.join("summary.json");
    let json =
        yield_summary_json(geometry, s, rows, shear).map_err(|e| json_error(&json_path, e))?;
    let mut files: Vec<(&'static str, Vec<u8>)> = vec![
        ("yield.csv", yield_csv(rows)),
        ("polygon.csv", polygon_csv(s)),
    ];
    if let Some(ex) = &s.extremes {
        files.push((
            "extremal-weakest.csv",
            network_csv(packing, &ex.weakest_forces, s.force_unit)?,
        ));
        files.push((
            "extremal-strongest.csv",
            network_csv(packing, &ex.strongest_forces, s.force_unit)?,
        ));
    }
    files.push(("summary.json", json));
    create_dir(dir)?;
    for (name, bytes) in &files {
        write_atomic(&dir.join(name), bytes)?;
    }
    Ok(files.into_iter().map(|(n, _)| n).collect())
}

/// ensemble.csv: one row per packing (`label, n_particles, n_forces, n_lps, n_vertices,
/// phi_plus_mean_deg, phi_plus_min_deg, phi_plus_max_deg, tau_c_min, tau_c_max, anisotropy,
/// harmonic2, harmonic2_deg, fabric_anisotropy, fabric_deg`).
pub fn ensemble_csv(e: &YieldEnsemble) -> Vec<u8> {
    let mut s = String::from("label,n_particles,n_forces,n_lps,n_vertices,phi_plus_mean_deg,phi_plus_min_deg,phi_plus_max_deg,tau_c_min,tau_c_max,anisotropy,harmonic2,harmonic2_deg,fabric_anisotropy,fabric_deg\n");
    for m in &e.members {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{:.12},{:.12},{:.12},{:.15e},{:.15e},{:.12e},{:.12e},{:.9},{:.12e},{:.9}",
            m.label.replace(',', ";"),
            m.n_particles,
            m.n_forces,
            m.n_lps,
            m.n_vertices,
            m.phi_plus.mean,
            m.phi_plus.min,
            m.phi_plus.max,
            m.tau_c_min,
            m.tau_c_max,
            m.anisotropy,
            m.harmonic2,
            m.harmonic2_deg,
            m.fabric.anisotropy,
            m.fabric.angle_deg
        );
    }
    s.into_bytes()
}

/// yield-mean.csv: per angle, the mean and standard error over the packings of τ_max, τ_min,
/// φ+, φ− (`theta_deg, tau_max_mean, tau_max_se, tau_min_mean, tau_min_se, phi_plus_mean_deg,
/// phi_plus_se_deg, phi_minus_mean_deg, phi_minus_se_deg`).
pub fn ensemble_mean_csv(e: &YieldEnsemble) -> Vec<u8> {
    let mut s = String::from("theta_deg,tau_max_mean,tau_max_se,tau_min_mean,tau_min_se,phi_plus_mean_deg,phi_plus_se_deg,phi_minus_mean_deg,phi_minus_se_deg\n");
    for (a, th) in e.angles.iter().enumerate() {
        let col = |f: &dyn Fn(&AngleRow) -> Option<f64>| -> Spread {
            let v: Vec<f64> = e.members.iter().filter_map(|m| f(&m.rows[a])).collect();
            Spread::of(&v)
        };
        let cols = [
            col(&|r| r.tau_max),
            col(&|r| r.tau_min),
            col(&|r| r.phi_plus_deg),
            col(&|r| r.phi_minus_deg),
        ];
        let _ = write!(s, "{th}");
        for c in cols {
            let _ = write!(s, ",{:.12e},{:.6e}", c.mean, c.se);
        }
        s.push('\n');
    }
    s.into_bytes()
}

/// Write ensemble.csv, yield-mean.csv and summary.json (fne's version, the ensemble spec as
/// given, the summary and the members) into `dir`, atomically, everything built first.
pub fn write_ensemble_outputs(
    dir: &Path,
    spec: &str,
    e: &YieldEnsemble,
) -> Result<Vec<&'static str>> {
    let json_path = dir.join("summary.json");
    let v = serde_json::json!({
        "fne_version": env!("CARGO_PKG_VERSION"),
        "ensemble": spec,
        "n_angles": e.angles.len(),
        "summary": e.summary,
        "members": e.members,
    });
    let json = serde_json::to_vec_pretty(&v).map_err(|err| json_error(&json_path, err))?;
    let files: [(&'static str, Vec<u8>); 3] = [
        ("ensemble.csv", ensemble_csv(e)),
        ("yield-mean.csv", ensemble_mean_csv(e)),
        ("summary.json", json),
    ];
    create_dir(dir)?;
    for (name, bytes) in &files {
        write_atomic(&dir.join(name), bytes)?;
    }
    Ok(files.iter().map(|(n, _)| *n).collect())
}
