//! The files of `fne scan`: scan.csv (the fixed-tau ensembles), omega.csv (ln Omega per tau
//! bin), windows.csv (the umbrella windows) and scan.json (everything, with the settings).

use super::{OmegaCurve, ScanPoint, ScanSettings};
use crate::error::{FneError, Result};
use crate::io::outdir::OutputDir;
use crate::io::write_atomic;
use std::path::Path;

/// scan.csv: one row per class and tau (`tau, class, mean, mean_se, variance,
/// ess_second_moment, dimension, implicit_zeros, fabric_xx, fabric_yy, fabric_xy,
/// f_cos2_over_f, error`), and one row with only tau and the quoted error for a tau without
/// an ensemble.
pub fn scan_csv(points: &[ScanPoint]) -> String {
    let mut csv = String::from(
        "tau,class,mean,mean_se,variance,ess_second_moment,dimension,implicit_zeros,\
         fabric_xx,fabric_yy,fabric_xy,f_cos2_over_f,error\n",
    );
    for p in points {
        if p.classes.is_empty() {
            csv.push_str(&format!(
                "{},,,,,,,,,,,,\"{}\"\n",
                p.tau,
                p.error.clone().unwrap_or_default().replace('"', "'")
            ));
        }
        for c in &p.classes {
            csv.push_str(&format!(
                "{},{},{:.10e},{:.3e},{:.10e},{:.1},{},{},{:.10e},{:.10e},{:.10e},{:.10e},\n",
                p.tau,
                c.name,
                c.mean,
                c.mean_se,
                c.variance,
                c.ess_second_moment,
                p.dimension,
                p.implicit_zeros,
                p.fabric[0],
                p.fabric[1],
                p.fabric[2],
                p.f_cos2_over_f
            ));
        }
    }
    csv
}

/// omega.csv: one row per tau bin, `tau_lo, tau_hi, ln_omega, ln_omega_se, count`.
pub fn omega_csv(c: &OmegaCurve) -> String {
    let mut o = String::from("tau_lo,tau_hi,ln_omega,ln_omega_se,count\n");
    for g in 0..c.ln_omega.len() {
        o.push_str(&format!(
            "{:.8},{:.8},{:.6e},{:.3e},{}\n",
            c.tau_lo[g], c.tau_hi[g], c.ln_omega[g], c.ln_omega_se[g], c.counts[g]
        ));
    }
    o
}

/// windows.csv: one row per umbrella window in placement order, the fields of
/// [`ScanWindow`](super::ScanWindow) after its index.
pub fn windows_csv(c: &OmegaCurve) -> String {
    let mut o = String::from(
        "window,lo,hi,first_bin,bins,samples,narrowed,attempts,shared_bins,\
         shared_counts_previous,shared_counts\n",
    );
    for (w, x) in c.windows.iter().enumerate() {
        o.push_str(&format!(
            "{w},{:.8},{:.8},{},{},{},{},{},{},{},{}\n",
            x.lo,
            x.hi,
            x.first_bin,
            x.bins,
            x.samples,
            x.narrowed,
            x.attempts,
            x.shared_bins,
            x.shared_counts_previous,
            x.shared_counts
        ));
    }
    o
}

/// scan.json (pretty-printed): the geometry path as given, the exact range `tau_min`,
/// `tau_max` ([`Anisotropy::range`](super::Anisotropy::range)), the settings, the points and
/// the ln Omega curve (null without one).
pub fn scan_json(
    geometry: &Path,
    tau_range: (f64, f64),
    settings: &ScanSettings,
    points: &[ScanPoint],
    curve: Option<&OmegaCurve>,
) -> serde_json::Result<String> {
    let (tmin, tmax) = tau_range;
    let json = serde_json::json!({
        "geometry": geometry.display().to_string(),
        "tau_min": tmin, "tau_max": tmax,
        "settings": settings,
        "points": points,
        "omega": curve,
    });
    serde_json::to_string_pretty(&json)
}

/// Write the outputs of a scan into `dir` (opened with [`OutputDir::create`], which refuses a directory holding another output and locks it), each file atomically:
/// scan.csv, then with a curve omega.csv and windows.csv, then scan.json. `geometry` is the
/// packing's path as given (recorded in scan.json), `tau_range` the exact anisotropy range.
/// Returns the names of the files written, in that order.
pub fn write_scan_outputs(
    out: &OutputDir,
    geometry: &Path,
    tau_range: (f64, f64),
    settings: &ScanSettings,
    points: &[ScanPoint],
    curve: Option<&OmegaCurve>,
) -> Result<Vec<&'static str>> {
    let dir = out.path();
    let mut written = Vec::new();
    write_atomic(&dir.join("scan.csv"), scan_csv(points).as_bytes())?;
    written.push("scan.csv");
    if let Some(c) = curve {
        write_atomic(&dir.join("omega.csv"), omega_csv(c).as_bytes())?;
        written.push("omega.csv");
        write_atomic(&dir.join("windows.csv"), windows_csv(c).as_bytes())?;
        written.push("windows.csv");
    }
    let path = dir.join("scan.json");
    let json =
        scan_json(geometry, tau_range, settings, points, curve).map_err(|e| FneError::Write {
            path: path.clone(),
            source: std::io::Error::other(e),
        })?;
    write_atomic(&path, json.as_bytes())?;
    written.push("scan.json");
    Ok(written)
}
