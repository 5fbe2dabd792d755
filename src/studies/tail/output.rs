//! The files of `fne tail`: tail.csv (the stitched bins) and summary.json (depth, fits,
//! windows, settings, seeds), and tail.csv read back (for `fne plot tail`).

use super::{fit_tail, TailBin, TailErrors, TailFit, TailResult, TailSettings};
use crate::error::{FneError, Result};
use crate::io::write_atomic;
use serde::Serialize;
use std::path::Path;

/// The header of tail.csv.
const HEADER: &str = "force,window,f_lo,f_hi,f_over_mean,ln_p,ln_p_se,log10_p,counts";

/// tail.csv: one row per bin of every sampled force, increasing in f: `force, window, f_lo,
/// f_hi` (force units), `f_over_mean` (bin centre / <f>), `ln_p` (ln of the density of
/// f/<f>), `ln_p_se`, `log10_p`, `counts` (samples of the owning window in the bin).
pub fn tail_csv(r: &TailResult) -> String {
    let mut o = String::from(HEADER);
    o.push('\n');
    for c in &r.curves {
        for b in &c.bins {
            o.push_str(&format!(
                "{},{},{:.12e},{:.12e},{:.8e},{:.8e},{:.4e},{:.6},{}\n",
                c.force,
                b.window,
                b.f_lo,
                b.f_hi,
                b.x,
                b.ln_p,
                b.ln_p_se,
                b.ln_p / std::f64::consts::LN_10,
                b.counts
            ));
        }
    }
    o
}

/// The fits of a curve over successive stretches of ten decades of P: [1e-15, 1e-5],
/// [1e-25, 1e-15], ... down to its depth, each with at least 5 bins (how alpha moves with the
/// range).
fn local_fits(c: &super::TailCurve) -> Vec<TailFit> {
    let mut out = Vec::new();
    let mut hi = 1e-5f64;
    while hi.ln() > c.depth_ln_p {
        let lo = hi * 1e-10;
        if let Ok(f) = fit_tail(c, hi, Some(lo)) {
            if f.bins >= 5 {
                out.push(f);
            }
        }
        hi = lo;
    }
    out
}

/// One sampled force in summary.json.
#[derive(Debug, Serialize)]
struct ForceSummary<'a> {
    force: usize,
    f_max: f64,
    f_max_over_mean: f64,
    windows: usize,
    reached: bool,
    end_point: bool,
    depth_ln_p: f64,
    depth_log10_p: f64,
    depth_f_over_mean: f64,
    fit: &'a Option<TailFit>,
    fits_by_decade: Vec<TailFit>,
    window_list: &'a [super::TailWindow],
}

/// summary.json of `fne tail` (pretty-printed).
#[derive(Debug, Serialize)]
pub struct TailSummary<'a> {
    /// The packing's path as given.
    pub geometry: String,
    /// What the caller adds about the scene (e.g. the anisotropy), or null.
    pub scene: serde_json::Value,
    /// The class, its size, whether one force stands for it, <f>, seconds.
    pub class: &'a str,
    /// Forces in the class.
    pub class_size: usize,
    /// One force sampled for a class taken as symmetric (else several, each its own curve).
    pub from_symmetry: bool,
    /// The check that the class is symmetric where one force stands for it (null otherwise).
    pub symmetry_check: Option<&'a super::SymmetryCheck>,
    /// How the class density follows from the sampled forces, in words.
    pub note: String,
    /// The class mean force <f> (force units).
    pub mean_force: f64,
    /// Mean alpha over the sampled forces' fits (null without a fit).
    pub alpha: Option<f64>,
    /// Standard error of that mean (the fits' reported errors [`TailFit::alpha_se`], or their
    /// spread over forces if larger).
    pub alpha_se: Option<f64>,
    /// Where the fits' reported errors come from: "lineages" (the default), "fit_model"
    /// (without lineages, or where a lineage broke), or "mixed" over the forces (null without a
    /// fit).
    pub errors: Option<&'static str>,
    /// The same as `alpha_se` from the fit model's errors ([`TailFit::alpha_se_model`]).
    pub alpha_se_model: Option<f64>,
    /// The same from the fit model's scaled errors ([`TailFit::alpha_se_scaled`]).
    pub alpha_se_scaled: Option<f64>,
    /// The same from the fits' errors with the full covariance of the bins
    /// ([`TailFit::alpha_se_full_cov`]; null where a fit has none).
    pub alpha_se_full_cov: Option<f64>,
    /// The same from the lineages ([`TailFit::alpha_se_lineages`]; null where a fit has none).
    pub alpha_se_lineages: Option<f64>,
    /// Mean c over the forces' fits.
    pub c: Option<f64>,
    /// Standard error of that mean (the fits' reported errors [`TailFit::c_se`], or their
    /// spread over forces if larger).
    pub c_se: Option<f64>,
    /// The settings, seeds included.
    pub settings: &'a TailSettings,
    forces: Vec<ForceSummary<'a>>,
}

/// alpha and c of a summary: means over the forces' fits and their errors.
#[derive(Default)]
struct Combined {
    alpha: Option<f64>,
    alpha_se: Option<f64>,
    alpha_se_model: Option<f64>,
    alpha_se_scaled: Option<f64>,
    alpha_se_full_cov: Option<f64>,
    alpha_se_lineages: Option<f64>,
    c: Option<f64>,
    c_se: Option<f64>,
}

/// The mean alpha and c over `fits` and the standard errors of the means: each error kind
/// combined over the fits (sqrt of the sum of squares / m; None where a fit has none), or the
/// spread over the fits if larger.
fn errors_over(fits: &[&TailFit]) -> Combined {
    if fits.is_empty() {
        return Combined::default();
    }
    let m = fits.len() as f64;
    let mean = |v: &dyn Fn(&TailFit) -> f64| fits.iter().map(|f| v(f)).sum::<f64>() / m;
    let spread = |v: &dyn Fn(&TailFit) -> f64, mu: f64| {
        if fits.len() > 1 {
            (fits.iter().map(|f| (v(f) - mu).powi(2)).sum::<f64>() / (m - 1.0) / m).sqrt()
        } else {
            0.0
        }
    };
    let combined = |e: &dyn Fn(&TailFit) -> Option<f64>, floor: f64| {
        fits.iter()
            .map(|f| e(f).map(|e| e * e))
            .sum::<Option<f64>>()
            .map(|v| (v.sqrt() / m).max(floor))
    };
    let (a, c) = (mean(&|f| f.alpha), mean(&|f| f.c));
    let (sa, sc) = (spread(&|f| f.alpha, a), spread(&|f| f.c, c));
    Combined {
        alpha: Some(a),
        alpha_se: combined(&|f| Some(f.alpha_se), sa),
        alpha_se_model: combined(&|f| Some(f.alpha_se_model), sa),
        alpha_se_scaled: combined(&|f| Some(f.alpha_se_scaled), sa),
        alpha_se_full_cov: combined(&|f| f.alpha_se_full_cov, sa),
        alpha_se_lineages: combined(&|f| f.alpha_se_lineages, sa),
        c: Some(c),
        c_se: combined(&|f| Some(f.c_se), sc),
    }
}

/// The summary of `r` run on the packing at `geometry` with settings `s`.
pub fn summary<'a>(
    geometry: &Path,
    scene: serde_json::Value,
    s: &'a TailSettings,
    r: &'a TailResult,
) -> TailSummary<'a> {
    let fits: Vec<&TailFit> = r.curves.iter().filter_map(|c| c.fit.as_ref()).collect();
    let e = errors_over(&fits);
    let errors = if fits.is_empty() {
        None
    } else if fits.iter().all(|f| f.errors == TailErrors::Lineages) {
        Some("lineages")
    } else if fits.iter().all(|f| f.errors == TailErrors::FitModel) {
        Some("fit_model")
    } else {
        Some("mixed")
    };
    let note = if r.from_symmetry {
        let check = match &r.symmetry {
            Some(k) if k.passed => format!(
                "; checked in the free window against force {} (|z| <= {})",
                k.forces[1],
                super::SYMMETRY_Z_LIMIT
            ),
            Some(k) => format!(
                "; BUT the check in the free window failed (force {} against {}: z = {:.1}, \
                 {:.1}, {:.1} for <f - class mean>, <f_a - f_b>, <f_a^2 - f_b^2>): the class \
                 is not symmetric, sample several forces (--forces)",
                k.forces[0], k.forces[1], k.z_mean_vs_class, k.z_mean, k.z_second_moment
            ),
            None => String::new(),
        };
        format!(
            "one force (index {}) of the {} forces of class '{}': the class is taken as \
             symmetric, so its density is that force's{check}",
            r.curves[0].force, r.class_size, r.class
        )
    } else {
        format!(
            "{} forces of the {} of class '{}' sampled, each with its own windows and curve \
             (the class is not taken as symmetric); alpha is their mean",
            r.curves.len(),
            r.class_size,
            r.class
        )
    };
    TailSummary {
        geometry: geometry.display().to_string(),
        scene,
        class: &r.class,
        class_size: r.class_size,
        from_symmetry: r.from_symmetry,
        symmetry_check: r.symmetry.as_ref(),
        note,
        mean_force: r.mean_force,
        alpha: e.alpha,
        alpha_se: e.alpha_se,
        errors,
        alpha_se_model: e.alpha_se_model,
        alpha_se_scaled: e.alpha_se_scaled,
        alpha_se_full_cov: e.alpha_se_full_cov,
        alpha_se_lineages: e.alpha_se_lineages,
        c: e.c,
        c_se: e.c_se,
        settings: s,
        forces: r
            .curves
            .iter()
            .map(|c| ForceSummary {
                force: c.force,
                f_max: c.f_max,
                f_max_over_mean: c.f_max / c.mean_force,
                windows: c.windows.len(),
                reached: c.reached,
                end_point: c.end_point,
                depth_ln_p: c.depth_ln_p,
                depth_log10_p: c.depth_ln_p / std::f64::consts::LN_10,
                depth_f_over_mean: c.depth_x,
                fit: &c.fit,
                fits_by_decade: local_fits(c),
                window_list: &c.windows,
            })
            .collect(),
    }
}

/// Write tail.csv, summary.json and timing.json (the wall-clock seconds, kept apart so that
/// the other two are a pure function of input, seed and settings) into `dir` (created if
/// missing), each atomically. Returns the names of the files written.
pub fn write_tail_outputs(
    dir: &Path,
    geometry: &Path,
    scene: serde_json::Value,
    s: &TailSettings,
    r: &TailResult,
) -> Result<Vec<&'static str>> {
    std::fs::create_dir_all(dir).map_err(|source| FneError::Write {
        path: dir.to_path_buf(),
        source,
    })?;
    write_atomic(&dir.join("tail.csv"), tail_csv(r).as_bytes())?;
    let path = dir.join("summary.json");
    let json = serde_json::to_string_pretty(&summary(geometry, scene, s, r)).map_err(|e| {
        FneError::Write {
            path: path.clone(),
            source: std::io::Error::other(e),
        }
    })?;
    write_atomic(&path, json.as_bytes())?;
    let timing = serde_json::json!({ "seconds": r.seconds }).to_string();
    write_atomic(&dir.join("timing.json"), timing.as_bytes())?;
    Ok(vec!["tail.csv", "summary.json", "timing.json"])
}

/// Read tail.csv back: (force, bin) per row. Errors name the file and the line.
pub fn read_tail_csv(path: &Path) -> Result<Vec<(usize, TailBin)>> {
    let text = std::fs::read_to_string(path).map_err(|source| FneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut lines = text.lines();
    if lines.next() != Some(HEADER) {
        return Err(FneError::parse(
            path,
            "line 1",
            format!("not a tail.csv of fne tail (header should be '{HEADER}')"),
        ));
    }
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let place = format!("line {}", k + 2);
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 9 {
            return Err(FneError::parse(path, place, "expected 9 fields"));
        }
        let num = |j: usize| -> Result<f64> {
            f[j].parse::<f64>()
                .map_err(|_| FneError::parse(path, place.clone(), format!("bad number '{}'", f[j])))
        };
        let int = |j: usize| -> Result<u64> {
            f[j].parse::<u64>().map_err(|_| {
                FneError::parse(path, place.clone(), format!("bad integer '{}'", f[j]))
            })
        };
        out.push((
            int(0)? as usize,
            TailBin {
                window: int(1)? as usize,
                f_lo: num(2)?,
                f_hi: num(3)?,
                x: num(4)?,
                ln_p: num(5)?,
                ln_p_se: num(6)?,
                counts: int(8)?,
            },
        ));
    }
    Ok(out)
}

/// A fitted tail as read back from summary.json: P(x) ~ exp(-c x^alpha) on [x_min, x_max].
#[derive(Debug, Clone, PartialEq)]
pub struct TailFitLine {
    /// The force the fit belongs to.
    pub force: usize,
    /// The exponent alpha.
    pub alpha: f64,
    /// Its reported standard error (None where the file has none).
    pub alpha_se: Option<f64>,
    /// Where that error comes from ("lineages", "fit_model"; None in files written before
    /// session 9, whose `alpha_se` is the fit model's).
    pub errors: Option<String>,
    /// The prefactor c.
    pub c: f64,
    /// Smallest x = f/<f> of the fit range.
    pub x_min: f64,
    /// Largest x of the fit range.
    pub x_max: f64,
}

/// The fits of summary.json of `fne tail` (forces without a fit are left out). Errors name the
/// file and the field.
pub fn read_tail_fits(path: &Path) -> Result<Vec<TailFitLine>> {
    let text = std::fs::read_to_string(path).map_err(|source| FneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| FneError::parse(path, "file", format!("not JSON: {e}")))?;
    let forces = v
        .get("forces")
        .and_then(|f| f.as_array())
        .ok_or_else(|| FneError::parse(path, "forces", "missing (not a summary of fne tail)"))?;
    let mut out = Vec::new();
    for (k, f) in forces.iter().enumerate() {
        let Some(fit) = f.get("fit").filter(|x| !x.is_null()) else {
            continue;
        };
        let num = |o: &serde_json::Value, name: &str| -> Result<f64> {
            o.get(name).and_then(|x| x.as_f64()).ok_or_else(|| {
                FneError::parse(
                    path,
                    format!("forces[{k}].{name}"),
                    "missing or not a number",
                )
            })
        };
        out.push(TailFitLine {
            force: num(f, "force")? as usize,
            alpha: num(fit, "alpha")?,
            alpha_se: fit.get("alpha_se").and_then(|x| x.as_f64()),
            errors: fit.get("errors").and_then(|x| x.as_str()).map(String::from),
            c: num(fit, "c")?,
            x_min: num(fit, "x_min")?,
            x_max: num(fit, "x_max")?,
        });
    }
    Ok(out)
}
