//! Resuming a run: what a resumed run may change ([`Extension`], [`RunState::extend`]) and
//! the checks of a run state decoded from a checkpoint ([`RunState::validate_decoded`]).
//!
//! A resumed run continues with its stored settings. Only the length may change: a larger
//! `--samples` (fixed-length runs), another `--target-ess` or `--max-samples` (target-ESS
//! runs), and only as long as an uninterrupted run with the new values would have reached
//! the stored state: then the result is byte-identical to that run's. Every other setting is
//! compared by the caller (the CLI names the flag).
use crate::error::{FneError, Result};
use crate::run::control::decision;
use crate::run::{RunControl, RunState};

/// New values of the settings that may change when a run is resumed; None keeps the
/// stored value.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Extension {
    /// New `samples_per_chain` (`--samples`): for a fixed-length run at least the samples
    /// recorded so far; for a target-ESS run the first check.
    pub samples_per_chain: Option<u64>,
    /// New `target_ess` (`--target-ess`; a fixed-length run becomes a target-ESS run if it
    /// has not passed the first check yet).
    pub target_ess: Option<f64>,
    /// New `max_samples_per_chain` (`--max-samples`, target-ESS runs only).
    pub max_samples_per_chain: Option<u64>,
}

impl RunState {
    /// Apply `ext` to a stored run so that it continues as an uninterrupted run with the new
    /// values would: the settings change, and the target-ESS checks made so far are replayed
    /// under the new rule (their ESS values depend only on the samples). Refused, naming the
    /// flag, when that run would not have reached this state: fewer samples than recorded,
    /// a check the new schedule makes that this run has passed without making it, or a stop
    /// the new rule makes before the samples recorded.
    pub fn extend(&mut self, ext: &Extension) -> Result<()> {
        let mut s = self.settings.clone();
        if let Some(x) = ext.samples_per_chain {
            s.samples_per_chain = x;
        }
        if let Some(x) = ext.target_ess {
            s.target_ess = Some(x);
        }
        if let Some(x) = ext.max_samples_per_chain {
            if s.target_ess.is_none() {
                return Err(FneError::setting(
                    "max-samples",
                    "this run has no target ESS (it records a fixed --samples); --max-samples needs --target-ess",
                ));
            }
            s.max_samples_per_chain = x;
        }
        if s == self.settings {
            return Ok(());
        }
        s.validate()?;
        let flag = if ext.target_ess.is_some() {
            "target-ess"
        } else if ext.max_samples_per_chain.is_some() {
            "max-samples"
        } else {
            "samples"
        };
        let done = self.samples_done();
        if s.target_ess.is_some() && (self.first_chain > 0 || self.chains.len() != s.chains) {
            return Err(FneError::setting(
                "target-ess",
                "this run is a shard (--shard); target-ESS runs stop on all chains together and cannot be sharded",
            ));
        }
        if s.target_ess.is_none() {
            if done > s.samples_per_chain {
                return Err(FneError::setting(
                    "samples",
                    format!(
                        "the run already has {done} samples per chain; --samples can extend a run, not shorten it (give at least {done})"
                    ),
                ));
            }
            self.settings = s;
            return Ok(());
        }
        let points: Vec<u64> = RunState::check_points(&s).collect();
        let mut kept: Vec<crate::run::EssCheck> = Vec::new();
        let mut stopped = None;
        for c in &self.control.checks {
            if !points.contains(&c.samples_per_chain) {
                continue; // a check of the old schedule that the new one does not make
            }
            if let (Some(_), Some(at)) = (stopped, kept.last()) {
                return Err(FneError::setting(
                    flag,
                    format!("with the new values the run would have stopped at {} samples per chain; it already has {done}: start a new run with --out instead", at.samples_per_chain),
                ));
            }
            stopped = decision(&s, c.samples_per_chain, &c.ess);
            kept.push(*c);
        }
        if let Some(p) = points
            .iter()
            .find(|&&p| p < done && !kept.iter().any(|c| c.samples_per_chain == p))
        {
            return Err(FneError::setting(
                flag,
                format!("with the new values the rule checks at {p} samples per chain, which this run has passed ({done} samples per chain) without that check: start a new run with --out instead"),
            ));
        }
        if let (Some(_), Some(last)) = (stopped, kept.last()) {
            if last.samples_per_chain < done {
                return Err(FneError::setting(
                    flag,
                    format!("with the new values the run would have stopped at {} samples per chain; it already has {done}: start a new run with --out instead", last.samples_per_chain),
                ));
            }
        }
        self.control = RunControl {
            checks: kept,
            stopped,
        };
        self.settings = s;
        Ok(())
    }
}

/// Relative tolerance of a decoded force or slack below zero (chains keep them >= 0 up to
/// round-off of ~1e-12 of the largest force).
pub const DECODED_NEGATIVE_RTOL: f64 = 1e-6;

fn all_zero_rng(rng: &rand_xoshiro::Xoshiro256PlusPlus) -> bool {
    // the state words, through serde (the generator does not expose them otherwise)
    serde_json::to_value(rng).is_ok_and(|v| {
        let mut words = Vec::new();
        collect_numbers(&v, &mut words);
        !words.is_empty() && words.iter().all(|&w| w == 0)
    })
}

fn collect_numbers(v: &serde_json::Value, out: &mut Vec<u64>) {
    match v {
        serde_json::Value::Number(n) => out.push(n.as_u64().unwrap_or(1)),
        serde_json::Value::Array(a) => a.iter().for_each(|x| collect_numbers(x, out)),
        serde_json::Value::Object(o) => o.values().for_each(|x| collect_numbers(x, out)),
        _ => out.push(1),
    }
}

fn finite(name: &str, v: &[f64]) -> std::result::Result<(), String> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(format!("{name}[{i}] is {}, not a finite number", v[i])),
        None => Ok(()),
    }
}

/// The checks of one decoded chain state `ch` (named `label` in messages, e.g. `chain2` or
/// `pilot`) against the first chain `c0`: array sizes, finite values, forces and slacks not
/// below zero beyond [`DECODED_NEGATIVE_RTOL`], non-zero random streams, consistent counters.
fn validate_chain(
    label: &str,
    ch: &crate::sample::ChainState,
    c0: &crate::sample::ChainState,
) -> std::result::Result<(), String> {
    for (name, v, v0) in [
        ("a", &ch.a, &c0.a),
        ("f", &ch.f, &c0.f),
        ("slack", &ch.slack, &c0.slack),
    ] {
        if v.len() != v0.len() {
            return Err(format!(
                "{label}.{name} has {} values, chain0.{name} has {}",
                v.len(),
                v0.len()
            ));
        }
        finite(&format!("{label}.{name}"), v)?;
    }
    let scale = ch.f.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let tol = DECODED_NEGATIVE_RTOL * scale;
    for (name, v) in [("f", &ch.f), ("slack", &ch.slack)] {
        if let Some(i) = v.iter().position(|&x| x < -tol) {
            return Err(format!(
                "{label}.{name}[{i}] is {}: below zero (the largest force is {scale:e}), not a state of a chain in the polytope",
                v[i]
            ));
        }
    }
    if all_zero_rng(&ch.rng) {
        return Err(format!(
            "{label}.rng is all zero, which is not a state of the random generator"
        ));
    }
    if ch.direction_rng.as_ref().is_some_and(all_zero_rng) {
        return Err(format!(
            "{label}.direction_rng is all zero, which is not a state of the random generator"
        ));
    }
    if ch.zero_chords > ch.moves {
        return Err(format!(
            "{label}.zero_chords = {} exceeds {label}.moves = {}",
            ch.zero_chords, ch.moves
        ));
    }
    if !(ch.max_drift.is_finite() && ch.max_drift >= 0.0) {
        return Err(format!(
            "{label}.max_drift is {}, not a finite number >= 0",
            ch.max_drift
        ));
    }
    Ok(())
}

impl RunState {
    /// Check a run state decoded from a checkpoint beyond its checksum (a hand-edited or
    /// foreign file can have a valid checksum): the stored settings are valid; chain states
    /// are finite and feasible (forces and slacks not below zero by more than
    /// [`DECODED_NEGATIVE_RTOL`] of the largest force), with non-zero random streams and
    /// consistent counters; the chain count fits the settings; after burn-in the histogram
    /// specification is valid, there is one observation set per chain with the sizes the
    /// specification gives, counts that add up to the samples, finite sums; the target-ESS
    /// checks are in order and agree with the rule. The message names the field, in the
    /// names of the checkpoint's array table (`chain2.f[17]`, `obs0.counts`).
    pub fn validate_decoded(&self) -> std::result::Result<(), String> {
        let s = &self.settings;
        s.validate().map_err(|e| format!("settings: {e}"))?;
        if self.chains.is_empty() {
            return Err("chains: the checkpoint holds no chain".into());
        }
        let end = self.first_chain.checked_add(self.chains.len());
        if end.is_none_or(|e| e > s.chains) {
            return Err(format!(
                "chains: {} chains from chain {} do not fit the run's settings.chains = {}",
                self.chains.len(),
                self.first_chain,
                s.chains
            ));
        }
        let c0 = &self.chains[0];
        for (c, ch) in self.chains.iter().enumerate() {
            validate_chain(&format!("chain{c}"), ch, c0)?;
        }
        self.validate_burn_in()?;
        self.validate_observations()?;
        self.validate_control()
    }

    fn validate_burn_in(&self) -> std::result::Result<(), String> {
        self.validate_burn_in_record()?;
        let Some(b) = &self.burn else {
            return Ok(());
        };
        if self.burned_in {
            return Err("burn: a burn-in in progress after burn-in".into());
        }
        validate_chain("pilot", &b.pilot, &self.chains[0])?;
        let nc = b.pilot_max.len();
        finite("burn.pilot_max", &b.pilot_max)?;
        let crate::run::BurnInRule::Auto { max_sweeps } = self.settings.burn_in_rule else {
            return if nc > 0 && b.is_consistent_fixed(nc, self.settings.burn_in_sweeps) {
                Ok(())
            } else {
                Err(format!(
                    "burn: the fixed burn-in at sweep {} of {} is inconsistent (windows, sizes or counter)",
                    b.sweeps_done, self.settings.burn_in_sweeps
                ))
            };
        };
        if nc == 0
            || !b.is_consistent(
                self.chains.len(),
                nc,
                self.settings.burn_in_sweeps,
                max_sweeps,
            )
        {
            return Err(format!(
                "burn: the automatic burn-in's window {} at sweep {} is inconsistent (sizes, counters or window)",
                b.window, b.sweeps_done
            ));
        }
        if let Some(p) = &b.previous {
            finite("burn.previous.mean", &p.mean)?;
            finite("burn.previous.var_of_mean", &p.var_of_mean)?;
            if p.var_of_mean.iter().any(|&v| v < 0.0) {
                return Err("burn.previous.var_of_mean has a value below zero".into());
            }
        }
        if b.checks.len() != b.window as usize || b.checks.iter().any(|c| c.pass) {
            return Err(format!(
                "burn.checks: {} checks in window {}, or a passed window before the last",
                b.checks.len(),
                b.window
            ));
        }
        for (j, c) in b.checks.iter().enumerate() {
            let (_, end) = crate::run::burn_in::window_range(
                j as u32,
                self.settings.burn_in_sweeps,
                max_sweeps,
            );
            if c.end_sweep != end {
                return Err(format!(
                    "burn.checks[{j}].end_sweep is {}, but window {j} ends at sweep {end}",
                    c.end_sweep
                ));
            }
        }
        for (c, w) in b.current.iter().enumerate() {
            finite(&format!("burn.window{c}.shift"), &w.shift)?;
            finite(&format!("burn.window{c}.batch_sum"), &w.batch_sum)?;
            finite(&format!("burn.window{c}.half_sum2"), &w.half_sum2)?;
        }
        Ok(())
    }

    /// The record of a finished burn-in agrees with the settings: the same rule; for the
    /// automatic rule, sweeps between the minimum and the cap, checks at the window ends,
    /// only the last may pass, and the cap reached exactly when none did.
    fn validate_burn_in_record(&self) -> std::result::Result<(), String> {
        let s = &self.settings;
        let Some(r) = &self.burn_in_record else {
            return match (self.burned_in, s.burn_in_rule) {
                (true, crate::run::BurnInRule::Auto { .. }) => {
                    Err("burn_in_record: an automatic burn-in has ended without its record".into())
                }
                _ => Ok(()),
            };
        };
        if !self.burned_in {
            return Err("burn_in_record: a record before the burn-in has ended".into());
        }
        if r.rule != s.burn_in_rule {
            return Err(format!(
                "burn_in_record: rule {:?}, but the settings have {:?}",
                r.rule, s.burn_in_rule
            ));
        }
        match s.burn_in_rule {
            crate::run::BurnInRule::Fixed => {
                if r.sweeps != s.burn_in_sweeps || !r.checks.is_empty() || r.reached_cap {
                    return Err(format!(
                        "burn_in_record: {} sweeps with {} checks for a fixed burn-in of {}",
                        r.sweeps,
                        r.checks.len(),
                        s.burn_in_sweeps
                    ));
                }
            }
            crate::run::BurnInRule::Auto { max_sweeps } => {
                let ends_ok = r.checks.iter().enumerate().all(|(j, c)| {
                    crate::run::burn_in::window_range(j as u32, s.burn_in_sweeps, max_sweeps).1
                        == c.end_sweep
                });
                let n = r.checks.len();
                let passes = r.checks.iter().filter(|c| c.pass).count();
                let last_pass = r.checks.last().is_some_and(|c| c.pass);
                if !ends_ok
                    || n == 0
                    || r.checks.last().map(|c| c.end_sweep) != Some(r.sweeps)
                    || r.sweeps < s.burn_in_sweeps.min(max_sweeps)
                    || r.sweeps > max_sweeps
                    || passes > 1
                    || (passes == 1 && !last_pass)
                    || r.reached_cap == last_pass
                    || (r.reached_cap && r.sweeps != max_sweeps)
                {
                    return Err(format!(
                        "burn_in_record: {} sweeps with {n} checks do not follow the automatic rule (minimum {}, cap {max_sweeps})",
                        r.sweeps, s.burn_in_sweeps
                    ));
                }
            }
        }
        Ok(())
    }

    fn validate_observations(&self) -> std::result::Result<(), String> {
        let s = &self.settings;
        if !self.burned_in {
            if !self.observations.is_empty() || self.spec.is_some() {
                return Err("observations: there are observations before burn-in".into());
            }
            return Ok(());
        }
        let spec = self
            .spec
            .as_ref()
            .ok_or("spec: no histogram specification after burn-in")?;
        spec.validate().map_err(|e| format!("spec: {e}"))?;
        if spec.n_bins != s.n_bins || spec.n_batches != s.n_batches {
            return Err(format!(
                "spec: {} bins and {} batches, the settings say {} and {}",
                spec.n_bins, spec.n_batches, s.n_bins, s.n_batches
            ));
        }
        if self.observations.len() != self.chains.len() {
            return Err(format!(
                "observations: {} observation sets for {} chains",
                self.observations.len(),
                self.chains.len()
            ));
        }
        let nc = spec.class_names.len();
        let nb = spec.n_bins;
        let samples = self.samples_done();
        let most = match s.target_ess {
            None => s.samples_per_chain,
            Some(_) => s.max_samples_per_chain.max(s.samples_per_chain),
        };
        if samples > most {
            return Err(format!(
                "obs0.samples = {samples} is more than the run records ({most} samples per chain)"
            ));
        }
        for (c, o) in self.observations.iter().enumerate() {
            if o.samples != samples {
                return Err(format!(
                    "obs{c}.samples = {}, obs0.samples = {samples}: the chains disagree",
                    o.samples
                ));
            }
            if !(o.batch_len.is_power_of_two() && o.trace_stride.is_power_of_two()) {
                return Err(format!(
                    "obs{c}.batch_len = {} or obs{c}.trace_stride = {} is not a power of two",
                    o.batch_len, o.trace_stride
                ));
            }
            let slots = o.samples.div_ceil(o.batch_len) as usize;
            let sizes = [
                ("counts", o.counts.len(), nc.saturating_mul(nb)),
                ("overflow", o.overflow.len(), nc),
                ("sum", o.sum.len(), nc),
                ("sum2", o.sum2.len(), nc),
                ("max_seen", o.max_seen.len(), nc),
                ("min_seen", o.min_seen.len(), nc),
                (
                    "batch_counts",
                    o.batch_counts.len(),
                    slots.saturating_mul(nc * nb),
                ),
                (
                    "batch_mean_sum",
                    o.batch_mean_sum.len(),
                    slots.saturating_mul(nc),
                ),
                (
                    "force_batch_sum",
                    o.force_batch_sum.len(),
                    slots.saturating_mul(spec.n_forces),
                ),
                ("force_sum2", o.force_sum2.len(), spec.n_forces),
                ("trace_mean", o.trace_mean.len(), nc),
                ("trace_m2", o.trace_m2.len(), nc),
            ];
            for (name, got, want) in sizes {
                if got != want {
                    return Err(format!(
                        "obs{c}.{name} has {got} entries; the histogram specification and {} samples give {want}",
                        o.samples
                    ));
                }
            }
            if slots > 2 * spec.n_batches {
                return Err(format!(
                    "obs{c}.batch_len = {} leaves {slots} batch slots, more than 2 x {} batches",
                    o.batch_len, spec.n_batches
                ));
            }
            for ci in 0..nc {
                let binned: u128 = o.counts[ci * nb..(ci + 1) * nb]
                    .iter()
                    .map(|&x| x as u128)
                    .sum();
                let want = o.samples as u128 * spec.members[ci].len() as u128;
                if binned + o.overflow[ci] as u128 != want {
                    return Err(format!(
                        "obs{c}.counts: class {} has {} binned and {} overflowing observations, {} samples of {} forces give {want}",
                        spec.class_names[ci],
                        binned,
                        o.overflow[ci],
                        o.samples,
                        spec.members[ci].len()
                    ));
                }
                let in_batches: u128 = (0..slots)
                    .flat_map(|b| {
                        let at = (b * nc + ci) * nb;
                        o.batch_counts[at..at + nb].iter()
                    })
                    .map(|&x| x as u128)
                    .sum();
                if in_batches != binned {
                    return Err(format!(
                        "obs{c}.batch_counts: class {} has {in_batches} observations in its batches, {binned} in obs{c}.counts",
                        spec.class_names[ci]
                    ));
                }
            }
            finite(&format!("obs{c}.sum"), &o.sum)?;
            finite(&format!("obs{c}.sum2"), &o.sum2)?;
            finite(&format!("obs{c}.batch_mean_sum"), &o.batch_mean_sum)?;
            finite(&format!("obs{c}.force_batch_sum"), &o.force_batch_sum)?;
            finite(&format!("obs{c}.force_sum2"), &o.force_sum2)?;
            for (k, t) in o.trace_mean.iter().enumerate() {
                finite(&format!("obs{c}.trace_mean{k}"), &t.0)?;
                if t.0.len() > spec.trace_cap {
                    return Err(format!("obs{c}.trace_mean{k} is longer than the trace cap"));
                }
            }
            for (k, t) in o.trace_m2.iter().enumerate() {
                finite(&format!("obs{c}.trace_m2_{k}"), &t.0)?;
                if t.0.len() > spec.trace_cap {
                    return Err(format!("obs{c}.trace_m2_{k} is longer than the trace cap"));
                }
            }
            if o.samples > 0 {
                finite(&format!("obs{c}.max_seen"), &o.max_seen)?;
                finite(&format!("obs{c}.min_seen"), &o.min_seen)?;
            }
            if let Some(i) = o.sum2.iter().chain(&o.force_sum2).position(|&x| x < 0.0) {
                return Err(format!(
                    "obs{c}: a sum of squares (sum2 or force_sum2, entry {i}) is negative"
                ));
            }
        }
        Ok(())
    }

    fn validate_control(&self) -> std::result::Result<(), String> {
        let s = &self.settings;
        let ctl = &self.control;
        if s.target_ess.is_none() {
            if !ctl.checks.is_empty() || ctl.stopped.is_some() {
                return Err("control: target-ESS checks in a fixed-length run".into());
            }
            return Ok(());
        }
        let done = self.samples_done();
        let points: Vec<u64> = RunState::check_points(s).collect();
        if let Some(p) = points
            .iter()
            .find(|&&p| p < done && !ctl.checks.iter().any(|c| c.samples_per_chain == p))
        {
            return Err(format!(
                "control.checks: the rule checks at {p} samples per chain; the run has {done} but no check there"
            ));
        }
        let mut last = 0;
        for (k, c) in ctl.checks.iter().enumerate() {
            if !points.contains(&c.samples_per_chain) {
                return Err(format!(
                    "control.checks[{k}] at {} samples per chain is not a check point of the rule",
                    c.samples_per_chain
                ));
            }
            if c.samples_per_chain <= last && k > 0 || c.samples_per_chain > done {
                return Err(format!(
                    "control.checks[{k}] at {} samples per chain is out of order (or past the {done} recorded)",
                    c.samples_per_chain
                ));
            }
            let e = c.ess;
            if [e.class_mean, e.class_second_moment, e.slowest_force]
                .iter()
                .any(|x| x.is_nan() || *x < 0.0)
            {
                return Err(format!("control.checks[{k}]: an ESS is not a number >= 0"));
            }
            let rule = decision(s, c.samples_per_chain, &c.ess);
            let is_last = k + 1 == ctl.checks.len();
            let stored = if is_last { ctl.stopped } else { None };
            if rule != stored {
                return Err(format!(
                    "control: the check at {} samples per chain says {:?}, the stopping rule {:?}",
                    c.samples_per_chain, stored, rule
                ));
            }
            last = c.samples_per_chain;
        }
        if ctl.stopped.is_some() && (ctl.checks.is_empty() || last != done) {
            return Err(
                "control.stopped: the run is marked stopped away from its last check".into(),
            );
        }
        Ok(())
    }
}
