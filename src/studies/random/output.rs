//! The files of `fne random`: histograms.csv (the ensembles' P(x)), realizations.csv (every
//! realization's outcome), comparison.json (the comparisons with the packing) and timing.json.

use super::{EnsembleResult, RandomSettings, RandomStudy, Template, XBinning};
use crate::error::{FneError, Result};
use crate::io::outdir::OutputDir;
use crate::io::write_atomic;
use std::path::Path;

/// CSV of the aggregated histograms: `ensemble, bin, x_lo, x_hi, density, density_se,
/// pooled_count, realizations_sampled, realizations`. Every result must be aggregated on `b`.
pub fn histograms_csv(results: &[EnsembleResult], b: &XBinning) -> Result<Vec<u8>> {
    let e = |e: csv::Error| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "ensemble",
        "bin",
        "x_lo",
        "x_hi",
        "density",
        "density_se",
        "pooled_count",
        "realizations_sampled",
        "realizations",
    ])
    .map_err(e)?;
    for r in results {
        if r.density.len() != b.n_bins
            || r.density_se.len() != b.n_bins
            || r.pooled_counts.len() != b.n_bins
        {
            return Err(FneError::State(format!(
                "ensemble {} was aggregated on {} bins, not the {} of this binning",
                r.label,
                r.density.len(),
                b.n_bins
            )));
        }
        for k in 0..b.n_bins {
            w.write_record([
                r.label.clone(),
                k.to_string(),
                format!("{:.6}", k as f64 * b.width()),
                format!("{:.6}", (k + 1) as f64 * b.width()),
                format!("{:.10e}", r.density[k]),
                format!("{:.10e}", r.density_se[k]),
                format!("{:.3}", r.pooled_counts[k]),
                r.counts.sampled.to_string(),
                r.counts.realizations.to_string(),
            ])
            .map_err(e)?;
        }
    }
    w.into_inner().map_err(|e| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    })
}

/// CSV of every realization's outcome: `ensemble, index, seed, outcome, balance_rows,
/// balance_rank, dimension, implicit_zeros, mean_force, variance_x, message`.
pub fn realizations_csv(results: &[EnsembleResult]) -> Result<Vec<u8>> {
    let e = |e: csv::Error| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "ensemble",
        "index",
        "seed",
        "outcome",
        "balance_rows",
        "balance_rank",
        "dimension",
        "implicit_zeros",
        "mean_force",
        "variance_x",
        "message",
    ])
    .map_err(e)?;
    for r in results {
        for x in &r.realizations {
            let outcome = serde_json::to_value(x.outcome)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default();
            w.write_record([
                r.label.clone(),
                x.index.to_string(),
                x.seed.to_string(),
                outcome,
                x.balance_rows.to_string(),
                x.balance_rank.to_string(),
                x.dimension.to_string(),
                x.implicit_zeros.to_string(),
                format!("{:.10e}", x.mean_force),
                format!("{:.10e}", x.variance_x),
                x.message.clone().unwrap_or_default(),
            ])
            .map_err(e)?;
        }
    }
    w.into_inner().map_err(|e| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    })
}

/// comparison.json (pretty-printed): fne's version, the packing's path as given (`like`),
/// facts of the template (scene, forces, balance rows and rank, scale rows), the settings and
/// the comparisons.
pub fn comparison_json(
    like: &Path,
    template: &Template,
    settings: &RandomSettings,
    comparisons: &[super::Comparison],
) -> serde_json::Result<Vec<u8>> {
    let table = serde_json::json!({
        "fne_version": env!("CARGO_PKG_VERSION"),
        "like": like.display().to_string(),
        "scene": template.network.name,
        "n_forces": template.n_forces(),
        "balance_rows": template.network.balance.n_rows(),
        "balance_rank": template.balance_rank,
        "scale_rows": template.network.scale_names,
        "settings": settings,
        "comparisons": comparisons,
    });
    serde_json::to_vec_pretty(&table)
}

/// timing.json (one line): seconds per ensemble (labelled) and the study's `wall_seconds`.
pub fn timing_json(study: &RandomStudy, wall_seconds: f64) -> String {
    let ensembles: Vec<serde_json::Value> = study
        .results
        .iter()
        .zip(&study.seconds)
        .map(|(r, s)| serde_json::json!({"ensemble": r.label, "seconds": s}))
        .collect();
    serde_json::json!({"ensembles": ensembles, "wall_seconds": wall_seconds}).to_string()
}

/// Write the outputs of a random-matrix study into `dir` (opened with [`OutputDir::create`], which refuses a directory holding another output and locks it), each file
/// atomically: histograms.csv, realizations.csv, comparison.json, then timing.json. `like`
/// is the packing's path as given, `wall_seconds` the study's wall-clock time (for
/// timing.json). Returns the names of the files written, in that order.
pub fn write_random_outputs(
    out: &OutputDir,
    like: &Path,
    template: &Template,
    settings: &RandomSettings,
    study: &RandomStudy,
    wall_seconds: f64,
) -> Result<Vec<&'static str>> {
    let dir = out.path();
    let json_path = dir.join("comparison.json");
    let json = comparison_json(like, template, settings, &study.comparisons).map_err(|e| {
        FneError::Write {
            path: json_path.clone(),
            source: std::io::Error::other(e),
        }
    })?;
    write_atomic(
        &dir.join("histograms.csv"),
        &histograms_csv(&study.results, &settings.binning)?,
    )?;
    write_atomic(
        &dir.join("realizations.csv"),
        &realizations_csv(&study.results)?,
    )?;
    write_atomic(&json_path, &json)?;
    write_atomic(
        &dir.join("timing.json"),
        timing_json(study, wall_seconds).as_bytes(),
    )?;
    Ok(vec![
        "histograms.csv",
        "realizations.csv",
        "comparison.json",
        "timing.json",
    ])
}
