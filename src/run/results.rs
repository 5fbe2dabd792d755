//! Pooled results of a run, and [`sample`]: prepare and run to completion in one call.
use crate::analysis::observe;
use crate::analysis::observe::ClassResult;
use crate::analysis::observe::SlowestForce;
use crate::constraints::ForceNetwork;
use crate::error::Result;
use crate::run::prepare;
use crate::run::BurnInReport;
use crate::run::RunState;
use crate::run::SampleSettings;
use crate::run::Setup;
use crate::run::Stopping;
use serde::Serialize;

/// Per-chain counters.
#[derive(Debug, Clone, Serialize)]
pub struct ChainReport {
    /// Moves made by the chain.
    pub moves: u64,
    /// Moves whose chord had zero length (the point stayed).
    pub zero_chords: u64,
    /// Largest |f_incremental - f_recomputed| / force_unit at a resync.
    pub max_drift: f64,
}

/// Pooled results of a run.
#[derive(Debug, Clone, Serialize)]
pub struct RunResults {
    /// The stopping rule and the ESS reached.
    pub stopping: Stopping,
    /// The burn-in rule, the sweeps it discarded and its window tests.
    pub burn_in: BurnInReport,
    /// The batches behind the standard errors.
    pub batches: observe::BatchReport,
    /// P(f), moments and diagnostics per force class (`all` first).
    pub classes: Vec<ClassResult>,
    /// The force with the smallest batch-means ESS, when there are forces to measure.
    pub slowest_force: Option<SlowestForce>,
    /// Counters per chain, in global chain order.
    pub chains: Vec<ChainReport>,
    /// max over chains of |A f - b| / |b| in the final state.
    pub final_residual: f64,
    /// Smallest force of the final states over all chains / force_unit.
    pub final_min_force_relative: f64,
    /// Smallest recorded force / force_unit.
    pub min_force_seen_relative: f64,
}

/// Prepare and run to completion without checkpoints (library convenience); with
/// `settings.target_ess` this is the target-ESS run.
pub fn sample(
    net: ForceNetwork,
    settings: &SampleSettings,
) -> Result<(Setup, RunState, RunResults)> {
    let setup = prepare(net, settings)?;
    let mut run = RunState::new(&setup, settings);
    run.burn_in(&setup)?;
    while !run.is_complete() {
        run.advance(&setup, u64::MAX)?;
    }
    let res = run.results(&setup)?;
    Ok((setup, run, res))
}
