//! Result files: atomic writes, the histogram CSV and the JSON summary (checkpoints:
//! [`crate::run::checkpoint`]).
//!
//! Every file is written to `NAME.tmp` and renamed into place, so a crash never leaves a
//! half-written result. Summaries contain no wall-clock times (those go to `timing.json`), so
//! the same input, seed and settings give byte-identical `summary.json` and `histograms.csv`.

use crate::error::{FneError, Result};
use crate::run::{RunResults, SampleSettings, Setup};
use serde::Serialize;

/// The histogram CSV: one row per class and bin. Columns:
/// `class, bin, f_lo, f_hi, count, density, density_se, x_lo, x_hi, density_x, density_x_se`
/// where x = f / <f>_class and density_x = <f> P(f) is P(x).
pub fn histograms_csv(res: &RunResults) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let e = |e: csv::Error| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    };
    w.write_record([
        "class",
        "bin",
        "f_lo",
        "f_hi",
        "count",
        "density",
        "density_se",
        "x_lo",
        "x_hi",
        "density_x",
        "density_x_se",
    ])
    .map_err(e)?;
    for c in &res.classes {
        for (k, b) in c.bins.iter().enumerate() {
            let m = c.mean;
            w.write_record([
                c.name.clone(),
                k.to_string(),
                fmt(b.lo),
                fmt(b.hi),
                b.count.to_string(),
                fmt(b.density),
                fmt(b.density_se),
                fmt(b.lo / m),
                fmt(b.hi / m),
                fmt(b.density * m),
                fmt(b.density_se * m),
            ])
            .map_err(e)?;
        }
    }
    w.into_inner().map_err(|e| FneError::Numerical {
        stage: "CSV".into(),
        detail: e.to_string(),
    })
}

fn fmt(x: f64) -> String {
    format!("{x:.10e}")
}

/// The JSON summary of a run.
#[derive(Debug, Serialize)]
pub struct Summary<'a> {
    /// Version of the fne that wrote the summary.
    pub fne_version: &'static str,
    /// Name of the scene (the packing file's `name`).
    pub scene: &'a str,
    /// The packing file as given on the command line.
    pub geometry: &'a str,
    /// The force unit: forces in the outputs are in this unit (the target's scale).
    pub force_unit: f64,
    /// Counts, ranks, dimension and route of the null space.
    pub counts: &'a crate::run::NullSpaceSummary,
    /// Forces that vanish in every solution (pinned to 0).
    pub implicit_zeros: &'a [usize],
    /// The interior start point and how it was found.
    pub interior: &'a crate::run::InteriorSummary,
    /// The settings of the run.
    pub settings: &'a SampleSettings,
    /// Move kind of the chains.
    pub moves: crate::sample::MoveKind,
    /// Probability of an over-relaxed coordinate move the chains use (the setting resolved
    /// for the move kind).
    pub reflect: f64,
    /// Moves per sweep.
    pub moves_per_sweep: usize,
    /// Moves between resyncs of the chain state onto A f = b.
    pub resync_every: u64,
    /// Rounding of the dense route (its seconds are in timing.json).
    pub rounding: &'a crate::sample::rounding::RoundingSummary,
    /// Global chain range [first, last) this result covers (a shard covers part of the run).
    pub chain_range: (usize, usize),
    /// The pooled results.
    pub results: &'a RunResults,
    /// Warnings a user should read (R-hat, overflow, short batches, target not reached).
    pub warnings: Vec<String>,
}

/// Batches shorter than this many integrated autocorrelation times get a warning.
pub const MIN_BATCH_TAUS: f64 = 10.0;

/// Warnings a user should see: R-hat above 1.01, histogram overflow, batches shorter than
/// [`MIN_BATCH_TAUS`] autocorrelation times, a target ESS not reached.
pub fn warnings(res: &RunResults) -> Vec<String> {
    let mut w = Vec::new();
    let bi = &res.burn_in;
    if bi.reached_cap {
        let last = bi.checks.last();
        w.push(format!(
            "the automatic burn-in did not pass its stationarity test within --max-burn-in {} sweeps (last window: between-half F {} of {} against {}, trend |z| {} of {} against {}; split R-hat {}): the start may still bias the results; raise --max-burn-in, or check the mixing of this scene",
            bi.sweeps,
            last.and_then(|c| c.max_f).map_or("-".into(), |x| format!("{x:.2}")),
            last.map_or("-", |c| c.worst_f.as_str()),
            last.and_then(|c| c.f_crit).map_or("-".into(), |x| format!("{x:.2}")),
            last.and_then(|c| c.max_abs_z).map_or("-".into(), |x| format!("{x:.2}")),
            last.map_or("-", |c| c.worst_z.as_str()),
            last.and_then(|c| c.z_crit).map_or("-".into(), |x| format!("{x:.2}")),
            last.and_then(|c| c.max_rhat).map_or("-".into(), |x| format!("{x:.4}")),
        ));
    }
    let st = &res.stopping;
    if st.stopped_because == Some(crate::run::StopReason::MaxSamples) {
        w.push(format!(
            "the target ESS {} was not reached within --max-samples {} per chain (smallest ESS {:.1}): the errors are those of the samples taken",
            st.target_ess.unwrap_or(f64::NAN),
            st.max_samples_per_chain.unwrap_or(0),
            st.ess_min
        ));
    }
    let b = &res.batches;
    if b.tau_max.is_finite() && (b.batch_len as f64) < MIN_BATCH_TAUS * b.tau_max {
        w.push(format!(
            "batches of {} samples are shorter than {MIN_BATCH_TAUS} x the integrated autocorrelation time ({:.1} samples, {}): the batch-means errors are corrected for the correlation between batches but can still be too small; run longer (more samples, or --target-ess)",
            b.batch_len, b.tau_max, b.tau_max_of
        ));
    }
    for c in &res.classes {
        for (what, d) in [
            ("mean", &c.mean_diag),
            ("second moment", &c.second_moment_diag),
        ] {
            if d.rhat.is_finite() && d.rhat > 1.01 {
                w.push(format!(
                    "class {}: R-hat of the {what} is {:.4} > 1.01: the chains have not mixed; run longer or thin more",
                    c.name, d.rhat
                ));
            }
        }
        if c.overflow > 0 {
            w.push(format!(
                "class {}: {} forces fell above the histogram range {:.4e} (counted in the normalisation, not binned)",
                c.name, c.overflow, c.histogram_upper
            ));
        }
    }
    w
}

/// Build the summary.
pub fn summary<'a>(
    setup: &'a Setup,
    settings: &'a SampleSettings,
    res: &'a RunResults,
    geometry: &'a str,
) -> Summary<'a> {
    Summary {
        fne_version: env!("CARGO_PKG_VERSION"),
        scene: &setup.network.name,
        geometry,
        force_unit: setup.network.force_unit,
        counts: &setup.nullspace,
        implicit_zeros: &setup.implicit_zeros,
        interior: &setup.interior,
        settings,
        moves: setup.chain.moves,
        reflect: setup.chain.reflect,
        moves_per_sweep: settings.moves_per_sweep(setup) as usize,
        resync_every: setup.chain.resync_every,
        rounding: &setup.rounding,
        chain_range: (0, settings.chains),
        results: res,
        warnings: warnings(res),
    }
}

/// A class of a summary.json read back: its name and exact maximum force.
#[derive(Debug, Clone, PartialEq, serde::Deserialize)]
pub struct SummaryClass {
    /// The class name ("all", a label, "wall", ...).
    pub name: String,
    /// Exact largest force of the class (LP), in force units; absent above
    /// [`crate::run::DEFAULT_EXACT_FMAX_LIMIT`] forces.
    #[serde(default)]
    pub f_max_exact: Option<f64>,
}

/// The classes of the summary.json at `path` (written by `fne sample` or `fne merge`), in
/// its order.
pub fn read_summary_classes(path: &std::path::Path) -> Result<Vec<SummaryClass>> {
    #[derive(serde::Deserialize)]
    struct Results {
        classes: Vec<SummaryClass>,
    }
    #[derive(serde::Deserialize)]
    struct File {
        results: Results,
    }
    let text = std::fs::read_to_string(path).map_err(|source| FneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let f: File = serde_json::from_str(&text).map_err(|e| {
        FneError::parse(
            path,
            format!("line {}, column {}", e.line(), e.column()),
            format!("not a summary.json of fne sample: {e}"),
        )
    })?;
    Ok(f.results.classes)
}
