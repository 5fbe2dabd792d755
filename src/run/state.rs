//! The run state: a contiguous range of the run's chains and their observations, burn-in,
//! sampling in segments, shards and their merge, pooled results.
//!
//! Reproducibility: chain `c` uses stream `chain_rng(seed, c)`; chains never share state and
//! are pooled in chain order, so the same input, seed and settings give the same bytes
//! whatever the number of threads. Checkpoints store every chain bit-exactly, and segment
//! boundaries do not change the chains, so a resumed run equals an uninterrupted one.
use crate::analysis::observe;
use crate::analysis::observe::ChainObservations;
use crate::analysis::observe::HistogramSpec;
use crate::error::{FneError, Result};
use crate::run::burn_in::{self, BurnInProgress, BurnInRecord, BurnInRule};
use crate::run::ChainReport;
use crate::run::RunControl;
use crate::run::RunResults;
use crate::run::SampleSettings;
use crate::run::Setup;
use crate::sample::chain_rng;
use crate::sample::ChainState;
use crate::sample::Scratch;
use rayon::iter::IndexedParallelIterator;
use rayon::iter::IntoParallelRefMutIterator;
use rayon::iter::ParallelIterator;
use serde::{Deserialize, Serialize};

/// A run in progress: a contiguous range of the run's chains and their observations.
/// Serialisable as a checkpoint. A run split into shards (`first_chain` > 0 or fewer chains
/// than `settings.chains`) merges exactly with [`RunState::merge`].
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct RunState {
    /// Settings of the run.
    pub settings: SampleSettings,
    /// Histogram ranges and batches, fixed at the end of burn-in.
    pub spec: Option<HistogramSpec>,
    /// Global index of `chains[0]` in the run.
    pub first_chain: usize,
    /// The chains of this range, in global order.
    pub chains: Vec<ChainState>,
    /// Observations of each chain (empty before burn-in).
    pub observations: Vec<ChainObservations>,
    /// Whether burn-in is complete.
    pub burned_in: bool,
    /// With a target ESS: the checks so far and the decision.
    #[serde(default)]
    pub control: RunControl,
    /// An automatic burn-in in progress ([`crate::run::burn_in`]); none before it starts and
    /// after it ends.
    #[serde(default)]
    pub burn: Option<BurnInProgress>,
    /// What the burn-in did, once it is complete.
    #[serde(default)]
    pub burn_in_record: Option<BurnInRecord>,
}

/// The random stream of the pilot chain that fixes the histogram ranges: the seeded stream
/// long-jumped 2^192 draws ahead, far beyond any chain's stream.
pub fn pilot_rng(seed: u64) -> rand_xoshiro::Xoshiro256PlusPlus {
    let mut rng = chain_rng(seed, 0);
    rng.long_jump();
    rng
}

/// Shard `i` of `n` of a run with `chains` chains: the global chain range it runs.
pub fn shard_range(chains: usize, i: usize, n: usize) -> Result<std::ops::Range<usize>> {
    if n == 0 || i >= n {
        return Err(FneError::setting(
            "shard",
            format!("shard {i}/{n}: need 0 <= i < n"),
        ));
    }
    if n > chains {
        return Err(FneError::setting(
            "shard",
            format!("{n} shards need at least {n} chains, the run has {chains}"),
        ));
    }
    Ok(i * chains / n..(i + 1) * chains / n)
}

/// Why a stored run (a checkpoint, a shard) does not fit a setup; the caller names the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct RunMismatch(pub String);

impl RunState {
    /// Fresh chains 0..settings.chains at the interior point.
    pub fn new(setup: &Setup, settings: &SampleSettings) -> RunState {
        Self::new_shard(setup, settings, 0..settings.chains)
    }

    /// Fresh chains of the given global range (a shard of the run).
    pub fn new_shard(
        setup: &Setup,
        settings: &SampleSettings,
        range: std::ops::Range<usize>,
    ) -> RunState {
        RunState {
            settings: settings.clone(),
            spec: None,
            first_chain: range.start,
            chains: range
                .map(|c| setup.polytope.start_chain(chain_rng(settings.seed, c)))
                .collect(),
            observations: Vec::new(),
            burned_in: false,
            control: RunControl::default(),
            burn: None,
            burn_in_record: None,
        }
    }

    /// Check that a run read from a file fits `setup` (the same geometry and settings) and is
    /// internally consistent, so that continuing it cannot index out of range. The message
    /// names what does not fit.
    pub fn check_against(&self, setup: &Setup) -> std::result::Result<(), RunMismatch> {
        let s = &self.settings;
        let n = setup.network.n_forces();
        // coefficients: one per stored column (none on the projected route)
        let k = setup.polytope.columns().map_or(0, |d| d.len());
        let m = setup.polytope.inequalities.len();
        if self.first_chain + self.chains.len() > s.chains {
            return Err(RunMismatch(format!(
                "chains {}..{} are outside the run's {} chains",
                self.first_chain,
                self.first_chain + self.chains.len(),
                s.chains
            )));
        }
        let (rows, rhs) = (setup.network.rows(), setup.network.rhs());
        // one chain state (`who` in messages) is a point of this setup's polytope
        let fits_setup = |who: &str, ch: &ChainState| -> std::result::Result<(), RunMismatch> {
            if ch.a.len() != k || ch.f.len() != n || ch.slack.len() != m {
                return Err(RunMismatch(format!(
                    "{who} has {} coordinates, {} forces and {} slacks; the geometry gives {k}, {n} and {m}",
                    ch.a.len(),
                    ch.f.len(),
                    ch.slack.len()
                )));
            }
            let r = rows.relative_residual(&ch.f, &rhs);
            if r.is_nan() || r > 1e-6 {
                return Err(RunMismatch(format!(
                    "{who}: its forces do not satisfy the constraints A f = b of this geometry (relative residual {r:.1e})"
                )));
            }
            // The coordinates must mean the same directions (e.g. the same rounding).
            if k > 0 && crate::sample::rounding::coordinate_mismatch(&setup.polytope, ch) > 1e-6 {
                return Err(RunMismatch(format!(
                    "{who}: its forces are not f0 + W a for this setup's directions (a different rounding?)"
                )));
            }
            Ok(())
        };
        for (c, ch) in self.chains.iter().enumerate() {
            fits_setup(&format!("chain {c}"), ch)?;
        }
        if let Some(b) = &self.burn {
            // the chains stop at burn_in_sweeps under the fixed rule (the pilot runs >= 2)
            let (fits_rule, chain_sweeps) = match s.burn_in_rule {
                BurnInRule::Auto { max_sweeps } => (
                    b.is_consistent(
                        self.chains.len(),
                        setup.classes.len(),
                        s.burn_in_sweeps,
                        max_sweeps,
                    ),
                    b.sweeps_done,
                ),
                BurnInRule::Fixed => (
                    b.is_consistent_fixed(setup.classes.len(), s.burn_in_sweeps),
                    b.sweeps_done.min(s.burn_in_sweeps),
                ),
            };
            if self.burned_in || !fits_rule {
                return Err(RunMismatch(
                    "the burn-in in progress does not fit the geometry and settings".into(),
                ));
            }
            fits_setup("the burn-in's pilot chain", &b.pilot)?;
            // every chain and the pilot have run exactly the burn-in's sweeps
            let per_sweep = s.moves_per_sweep(setup);
            let counters_ok = b
                .sweeps_done
                .checked_mul(per_sweep)
                .is_some_and(|mv| b.pilot.moves == mv)
                && chain_sweeps
                    .checked_mul(per_sweep)
                    .is_some_and(|mv| self.chains.iter().all(|c| c.moves == mv));
            if !counters_ok {
                return Err(RunMismatch(format!(
                    "the chains' move counters do not match the {} burn-in sweeps done",
                    b.sweeps_done
                )));
            }
        }
        if !self.burned_in {
            return if self.observations.is_empty() {
                Ok(())
            } else {
                Err(RunMismatch("observations before burn-in".into()))
            };
        }
        let spec = self
            .spec
            .as_ref()
            .ok_or_else(|| RunMismatch("no histogram specification after burn-in".into()))?;
        spec.validate()
            .map_err(|e| RunMismatch(format!("the histogram specification is invalid: {e}")))?;
        let nc = setup.classes.len();
        if spec.n_forces != n
            || spec.members != setup.classes.members
            || spec.upper.len() != nc
            || spec.class_names.len() != nc
            || spec.n_bins != s.n_bins
            || spec.n_batches != s.n_batches
            || spec.trace_cap < 2
            || spec.trace_cap % 2 != 0
        {
            return Err(RunMismatch(
                "the histogram specification does not fit the geometry and settings".into(),
            ));
        }
        if self.observations.len() != self.chains.len() {
            return Err(RunMismatch(format!(
                "{} observation sets for {} chains",
                self.observations.len(),
                self.chains.len()
            )));
        }
        let nb = spec.n_bins;
        let samples = self.samples_done();
        for (c, o) in self.observations.iter().enumerate() {
            let slots = o.samples.div_ceil(o.batch_len.max(1)) as usize;
            let traces_ok = o.trace_mean.len() == nc
                && o.trace_m2.len() == nc
                && o.trace_mean
                    .iter()
                    .chain(&o.trace_m2)
                    .all(|t| t.0.len() <= spec.trace_cap);
            let ok = o.samples == samples
                && o.batch_len.is_power_of_two()
                && o.trace_stride.is_power_of_two()
                && slots <= 2 * spec.n_batches
                && o.counts.len() == nc * nb
                && o.overflow.len() == nc
                && [&o.sum, &o.sum2, &o.max_seen, &o.min_seen]
                    .iter()
                    .all(|v| v.len() == nc)
                && o.batch_counts.len() == slots * nc * nb
                && o.batch_mean_sum.len() == slots * nc
                && o.force_batch_sum.len() == slots * n
                && o.force_sum2.len() == n
                && traces_ok;
            if !ok {
                return Err(RunMismatch(format!(
                    "the observations of chain {c} are inconsistent (sizes or batch state)"
                )));
            }
        }
        Ok(())
    }

    /// Samples recorded per chain so far.
    pub fn samples_done(&self) -> u64 {
        self.observations.first().map_or(0, |o| o.samples)
    }

    /// Whether sampling is over: the fixed number of samples is recorded, or the target-ESS
    /// rule has stopped the run.
    pub fn is_complete(&self) -> bool {
        self.burned_in
            && match self.settings.target_ess {
                None => self.samples_done() >= self.settings.samples_per_chain,
                Some(_) => self.control.stopped.is_some(),
            }
    }

    /// Burn in all chains and fix the histogram ranges ([`RunState::burn_in_step`] until
    /// the burn-in is complete).
    pub fn burn_in(&mut self, setup: &Setup) -> Result<()> {
        while !self.burned_in {
            self.burn_in_step(setup, u64::MAX)?;
        }
        Ok(())
    }

    /// Sweeps a resumable burn-in step should run: an eighth of the current window of the
    /// automatic rule, or of a fixed burn-in (at least 16), so that the driver can checkpoint
    /// between steps.
    pub fn burn_in_segment(&self) -> u64 {
        match self.settings.burn_in_rule {
            BurnInRule::Auto { max_sweeps } => {
                // window 0 before the burn-in has started
                let window = self.burn.as_ref().map_or(0, |b| b.window);
                let (start, end) =
                    burn_in::window_range(window, self.settings.burn_in_sweeps, max_sweeps);
                ((end - start) / 8).max(16)
            }
            // an eighth of the burn-in, so that a long fixed burn-in is checkpointed too
            BurnInRule::Fixed => (self.settings.burn_in_sweeps / 8).max(16),
        }
    }

    /// Burn in by up to `max_sweeps` sweeps per chain, in steps that may be checkpointed
    /// between (the fixed count, or the windows of the automatic rule,
    /// [`crate::run::burn_in`]), with the same chains however the burn-in is cut. When the burn-in ends, the histogram ranges are fixed from a pilot chain of its
    /// own stream (the same for every shard, so shards merge exactly): the exact class
    /// maximum when known, capped at 1.5 x the largest force the pilot saw over the second
    /// half of a fixed burn-in, or after the first window of the automatic one.
    pub fn burn_in_step(&mut self, setup: &Setup, max_sweeps: u64) -> Result<()> {
        if self.burned_in {
            return Ok(());
        }
        match self.settings.burn_in_rule {
            BurnInRule::Fixed => self.burn_in_fixed(setup, max_sweeps),
            BurnInRule::Auto { max_sweeps: cap } => self.burn_in_auto(setup, max_sweeps, cap),
        }
    }

    /// The fixed rule: every chain runs `burn_in_sweeps` sweeps, the pilot
    /// max(`burn_in_sweeps`, 2), by steps of at most `budget` sweeps (the chains do not depend
    /// on how the burn-in is cut).
    fn burn_in_fixed(&mut self, setup: &Setup, budget: u64) -> Result<()> {
        let k = self.settings.moves_per_sweep(setup);
        let chain_sweeps = self.settings.burn_in_sweeps;
        let sweeps = chain_sweeps.max(2);
        let chain = setup.chain;
        let p = &setup.polytope;
        let classes = &setup.classes;
        let seed = self.settings.seed;
        let prog = self
            .burn
            .get_or_insert_with(|| BurnInProgress::new(p.start_chain(pilot_rng(seed)), 0, classes));
        let done = prog.sweeps_done;
        let todo = (sweeps - done.min(sweeps)).min(budget);
        let chain_todo = chain_sweeps.saturating_sub(done).min(todo);
        let (pilot, pilot_max) = (&mut prog.pilot, &mut prog.pilot_max);
        let (r_pilot, r_chains) = rayon::join(
            || -> Result<()> {
                let mut s = Scratch::default();
                for sweep in done..done + todo {
                    pilot.advance(p, &chain, k, &mut s)?;
                    // the largest forces over the second half of the burn-in
                    if 2 * sweep >= sweeps {
                        for (ci, m) in classes.members.iter().enumerate() {
                            pilot_max[ci] = m.iter().fold(pilot_max[ci], |a, &i| a.max(pilot.f[i]));
                        }
                    }
                }
                Ok(())
            },
            || {
                self.chains.par_iter_mut().try_for_each(|c| -> Result<()> {
                    let mut s = Scratch::default();
                    c.advance(p, &chain, k * chain_todo, &mut s)
                })
            },
        );
        r_pilot?;
        r_chains?;
        prog.sweeps_done += todo;
        if prog.sweeps_done < sweeps {
            return Ok(());
        }
        let seen = prog.pilot_max.clone();
        self.burn = None;
        let record = BurnInRecord::fixed(chain_sweeps);
        self.finish_burn_in(setup, &seen, record)
    }

    fn burn_in_auto(&mut self, setup: &Setup, budget: u64, cap: u64) -> Result<()> {
        let min = self.settings.burn_in_sweeps;
        let k = self.settings.moves_per_sweep(setup);
        let chain = setup.chain;
        let p = &setup.polytope;
        let classes = &setup.classes;
        let unit = setup.network.force_unit;
        let seed = self.settings.seed;
        let n_chains = self.chains.len();
        if self.first_chain > 0 || self.chains.len() != self.settings.chains {
            return Err(FneError::setting(
                "burn-in",
                "a shard cannot run the automatic burn-in (it decides on all chains together): give the shards a fixed burn-in",
            ));
        }
        let prog = self.burn.get_or_insert_with(|| {
            BurnInProgress::new(p.start_chain(pilot_rng(seed)), n_chains, classes)
        });
        let names = burn_in::quantity_names(classes);
        let mut budget = budget;
        while budget > 0 {
            let (start, end) = burn_in::window_range(prog.window, min, cap);
            let len = end - start;
            let done = prog.sweeps_done;
            let todo = (end - done).min(budget);
            let (pilot, pilot_max) = (&mut prog.pilot, &mut prog.pilot_max);
            let (r_pilot, r_chains) = rayon::join(
                || -> Result<()> {
                    let mut s = Scratch::default();
                    for _ in 0..todo {
                        pilot.advance(p, &chain, k, &mut s)?;
                        for (ci, m) in classes.members.iter().enumerate() {
                            pilot_max[ci] = m.iter().fold(pilot_max[ci], |a, &i| a.max(pilot.f[i]));
                        }
                    }
                    Ok(())
                },
                || {
                    self.chains
                        .par_iter_mut()
                        .zip(prog.current.par_iter_mut())
                        .try_for_each(|(c, w)| -> Result<()> {
                            let mut s = Scratch::default();
                            let mut x = Vec::new();
                            for i in 0..todo {
                                c.advance(p, &chain, k, &mut s)?;
                                burn_in::quantities(classes, &c.f, unit, &mut x);
                                w.push(done - start + i, len, &x);
                            }
                            Ok(())
                        })
                },
            );
            r_pilot?;
            r_chains?;
            prog.sweeps_done += todo;
            budget -= todo;
            if prog.sweeps_done < end {
                break;
            }
            let pass = prog.close_window(len, &names);
            if pass || end >= cap {
                let seen = prog.pilot_max.clone();
                let record = BurnInRecord {
                    rule: self.settings.burn_in_rule,
                    sweeps: end,
                    checks: prog.checks.clone(),
                    reached_cap: !pass,
                };
                self.burn = None;
                return self.finish_burn_in(setup, &seen, record);
            }
            // the pilot's largest forces over every window but the first (the start's
            // transient): the histogram range does not hang on a short last window
            if prog.window == 1 {
                prog.pilot_max.iter_mut().for_each(|x| *x = 0.0);
            }
        }
        Ok(())
    }

    /// Fix the histogram ranges from the pilot's largest forces `seen` and open the
    /// observations.
    fn finish_burn_in(&mut self, setup: &Setup, seen: &[f64], record: BurnInRecord) -> Result<()> {
        let classes = &setup.classes;
        let upper: Vec<f64> = (0..classes.len())
            .map(|ci| {
                let exact = setup.force_max.as_ref().map(|fm| {
                    classes.members[ci]
                        .iter()
                        .map(|&i| fm[i])
                        .fold(0.0, f64::max)
                });
                let seen = 1.5 * seen.get(ci).cloned().unwrap_or(0.0);
                let u = match exact {
                    Some(x) if x > 0.0 => {
                        (x * (1.0 + 1e-9)).min(if seen > 0.0 { seen } else { f64::INFINITY })
                    }
                    _ => seen,
                };
                if let Some(h) = self.settings.histogram_upper {
                    h
                } else if u > 0.0 {
                    u
                } else {
                    setup.network.force_unit
                }
            })
            .collect();
        let s = &self.settings;
        let spec = HistogramSpec {
            class_names: classes.names.clone(),
            members: classes.members.clone(),
            upper,
            n_bins: s.n_bins,
            n_batches: s.n_batches,
            trace_cap: observe::TRACE_CAP,
            n_forces: setup.network.n_forces(),
        };
        spec.validate()?;
        self.observations = (0..self.chains.len())
            .map(|_| ChainObservations::new(&spec))
            .collect();
        self.spec = Some(spec);
        self.burned_in = true;
        self.burn_in_record = Some(record);
        Ok(())
    }

    /// Combine complete shards of one run (any order) into the run they are parts of. The
    /// result is exactly the state an unsharded run would have: chains in global order.
    pub fn merge(mut parts: Vec<RunState>) -> Result<RunState> {
        let bad = |p: &str| FneError::setting("merge", p.to_string());
        if parts.is_empty() {
            return Err(bad("nothing to merge"));
        }
        parts.sort_by_key(|p| p.first_chain);
        let first = &parts[0];
        if first.settings.target_ess.is_some() && parts.len() > 1 {
            return Err(bad(
                "target-ESS runs stop on all chains together and cannot be sharded; run the shards with a fixed --samples",
            ));
        }
        if matches!(first.settings.burn_in_rule, BurnInRule::Auto { .. }) && parts.len() > 1 {
            return Err(bad(
                "the automatic burn-in decides on all chains together and cannot be sharded; run the shards with a fixed --burn-in N",
            ));
        }
        for p in &parts {
            if p.burn_in_record != first.burn_in_record {
                return Err(bad("the runs have different burn-in records"));
            }
            if p.settings != first.settings {
                return Err(bad(
                    "the runs have different settings (samples, chains, seed, ...)",
                ));
            }
            if p.spec != first.spec {
                return Err(bad("the runs have different histogram specifications"));
            }
            if !p.is_complete() {
                return Err(bad(&format!(
                    "the shard with chains from {} is not complete ({} of {} samples): finish it with --resume",
                    p.first_chain,
                    p.samples_done(),
                    p.settings.samples_per_chain
                )));
            }
        }
        let mut next = 0;
        for p in &parts {
            if p.first_chain != next {
                return Err(bad(&format!(
                    "chains {next}..{} are missing (or duplicated): every shard of the run is needed once",
                    p.first_chain
                )));
            }
            next += p.chains.len();
        }
        if next != first.settings.chains {
            return Err(bad(&format!(
                "chains {next}..{} are missing",
                first.settings.chains
            )));
        }
        let mut merged = parts.remove(0);
        for p in parts {
            merged.chains.extend(p.chains);
            merged.observations.extend(p.observations);
        }
        Ok(merged)
    }

    /// Record up to `max_samples` more samples per chain, never past the end of a fixed run
    /// or the next target-ESS check; at a check, apply the stopping rule. A complete run does
    /// nothing. The chains and the decision depend only on the samples, not on how the run is
    /// cut into calls.
    pub fn advance(&mut self, setup: &Setup, max_samples: u64) -> Result<()> {
        self.advance_traced(setup, max_samples, None)
    }

    /// [`RunState::advance`], appending every recorded draw of chain `c` to `trace`'s buffer
    /// `c` when a trace is given ([`crate::run::trace`]); the chains are the same either way.
    pub fn advance_traced(
        &mut self,
        setup: &Setup,
        max_samples: u64,
        trace: Option<&crate::run::trace::TraceRecorder>,
    ) -> Result<()> {
        if self.is_complete() {
            return Ok(());
        }
        let goal = self.next_goal();
        self.record(
            setup,
            max_samples.min(goal.saturating_sub(self.samples_done())),
            trace,
        )?;
        if self.settings.target_ess.is_some() && self.samples_done() == goal {
            self.check(goal)?;
        }
        Ok(())
    }

    /// Record `todo` more samples per chain.
    fn record(
        &mut self,
        setup: &Setup,
        todo: u64,
        trace: Option<&crate::run::trace::TraceRecorder>,
    ) -> Result<()> {
        let spec = self.spec.as_ref().ok_or_else(|| {
            FneError::State("burn in first: call RunState::burn_in before sampling".into())
        })?;
        let k = self.settings.moves_per_sweep(setup);
        let moves = self.settings.thin_sweeps * k;
        let chain = setup.chain;
        let p = &setup.polytope;
        self.chains
            .par_iter_mut()
            .zip(self.observations.par_iter_mut())
            .enumerate()
            .try_for_each(|(ci, (c, o))| -> Result<()> {
                let mut s = Scratch::default();
                let mut tr = trace.and_then(|t| t.chain(ci).map(|b| (t, b)));
                for _ in 0..todo {
                    c.advance(p, &chain, moves, &mut s)?;
                    o.record(spec, &c.f);
                    if let Some((t, b)) = tr.as_mut() {
                        t.push(b, &c.f);
                    }
                }
                Ok(())
            })
    }

    /// Pool the observations.
    pub fn results(&self, setup: &Setup) -> Result<RunResults> {
        let spec = self.spec.as_ref().ok_or_else(|| {
            FneError::State("no samples yet: burn in and advance the run first".into())
        })?;
        let exact: Vec<Option<f64>> = (0..setup.classes.len())
            .map(|ci| {
                setup.force_max.as_ref().map(|fm| {
                    setup.classes.members[ci]
                        .iter()
                        .map(|&i| fm[i])
                        .fold(0.0, f64::max)
                })
            })
            .collect();
        let (classes, slowest, batches) = observe::summarise(spec, &self.observations, &exact);
        let stopping = self.stopping(&classes, slowest.as_ref());
        // invariants on the final states
        let rows = setup.network.rows();
        let b = setup.network.rhs();
        let mut max_residual: f64 = 0.0;
        let mut min_force: f64 = f64::INFINITY;
        for c in &self.chains {
            let r = rows.relative_residual(&c.f, &b);
            max_residual = max_residual.max(r);
            min_force = min_force.min(c.f.iter().cloned().fold(f64::INFINITY, f64::min));
        }
        let min_seen = classes.first().map_or(f64::NAN, |c| c.f_min_seen);
        let burn_in = self
            .burn_in_record
            .clone()
            .unwrap_or_else(|| BurnInRecord::fixed(self.settings.burn_in_sweeps))
            .report(self.settings.burn_in_sweeps);
        Ok(RunResults {
            stopping,
            burn_in,
            batches,
            classes,
            slowest_force: slowest,
            chains: self
                .chains
                .iter()
                .map(|c| ChainReport {
                    moves: c.moves,
                    zero_chords: c.zero_chords,
                    max_drift: c.max_drift,
                })
                .collect(),
            final_residual: max_residual,
            final_min_force_relative: min_force / setup.network.force_unit,
            min_force_seen_relative: min_seen / setup.network.force_unit,
        })
    }
}
