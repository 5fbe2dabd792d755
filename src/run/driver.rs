//! The resumable run driver: a run directory from start to results.
//!
//! A run directory holds `checkpoint.bin` (written after burn-in, every
//! [`DriverSettings::checkpoint_secs`] and at the end), and, once the run is complete,
//! `histograms.csv`, `summary.json`, `last-sample.csv` and `timing.json` (seconds: the only
//! file that differs between identical runs). [`RunDriver::start`] opens a new directory (it
//! refuses one that already holds a run), [`RunDriver::resume`] continues from the checkpoint
//! (the geometry file must be unchanged: its hash is stored), [`merge`] combines the shards
//! of one run (`--shard i/n`) into the unsharded result. Progress and checkpoints are
//! reported to a [`RunObserver`].

use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::geometry::Packing;
use crate::io::outdir::{OutputDir, OutputKind};
use crate::io::{fnv1a_hex, write_atomic};
use crate::run::checkpoint::{self, Checkpoint, Input, CHECKPOINT_FILE, LEGACY_CHECKPOINT_FILE};
use crate::run::report;
use crate::run::{prepare, shard_range, Extension, RunResults, RunState, SampleSettings, Setup};
use crate::sample::DirectionSource;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Default [`DriverSettings::checkpoint_secs`].
pub const DEFAULT_CHECKPOINT_SECS: f64 = 30.0;

/// How the driver writes a run directory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverSettings {
    /// Seconds between checkpoints (0: after every segment). Default
    /// [`DEFAULT_CHECKPOINT_SECS`].
    pub checkpoint_secs: f64,
}

impl Default for DriverSettings {
    fn default() -> Self {
        DriverSettings {
            checkpoint_secs: DEFAULT_CHECKPOINT_SECS,
        }
    }
}

impl DriverSettings {
    /// Reject a checkpoint interval that is negative or not a number.
    pub fn validate(&self) -> Result<()> {
        if self.checkpoint_secs.is_nan() || self.checkpoint_secs < 0.0 {
            return Err(FneError::setting(
                "checkpoint-secs",
                format!(
                    "{} is not a number of seconds >= 0 (0 writes a checkpoint after every segment)",
                    self.checkpoint_secs
                ),
            ));
        }
        Ok(())
    }
}

/// Hooks the driver calls while a run progresses (the CLI draws a progress bar; a library
/// user may log or do nothing: `()` implements every hook as a no-op).
pub trait RunObserver {
    /// Burn-in of all chains is about to start.
    fn burn_in_started(&mut self) {}
    /// The automatic burn-in has run `sweeps` sweeps; its current window ends at
    /// `window_end`.
    fn burn_in_progress(&mut self, _sweeps: u64, _window_end: u64) {}
    /// `samples_done` of `total` samples per chain are recorded (`total` is the cap of a
    /// target-ESS run).
    fn progress(&mut self, _samples_done: u64, _total: u64) {}
    /// A checkpoint of `bytes` bytes was written.
    fn checkpoint_written(&mut self, _bytes: u64) {}
}

impl RunObserver for () {}

/// A packing file read for a run: the packing and the hash of its bytes, which identifies
/// it in checkpoints (a resumed or merged run refuses a changed file).
#[derive(Debug, Clone)]
pub struct GeometryInput {
    /// The file as given.
    pub path: PathBuf,
    /// FNV-1a hash of the file's bytes, hex.
    pub hash: String,
    /// The packing it holds.
    pub packing: Packing,
}

impl GeometryInput {
    /// Read, hash and parse a packing file.
    pub fn read(path: &Path) -> Result<GeometryInput> {
        Self::read_checked(path, |_| None)
    }

    /// Read and hash a packing file; `changed(hash)` may refuse the file (returning the
    /// error) before it is parsed, e.g. when its hash differs from a checkpoint's.
    pub fn read_checked(
        path: &Path,
        changed: impl FnOnce(&str) -> Option<FneError>,
    ) -> Result<GeometryInput> {
        let bytes = std::fs::read(path).map_err(|source| FneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let hash = fnv1a_hex(&bytes);
        if let Some(e) = changed(&hash) {
            return Err(e);
        }
        let text = String::from_utf8(bytes)
            .map_err(|_| FneError::geometry(path, "file", "not UTF-8 text"))?;
        let packing = Packing::from_json_str(&text, path)?;
        Ok(GeometryInput {
            path: path.to_path_buf(),
            hash,
            packing,
        })
    }
}

/// Seconds and counts of one process's part of a run (written to `timing.json`, never to
/// summary.json, which stays byte-reproducible).
#[derive(Debug, Clone, Default)]
pub struct Timing {
    /// Seconds spent reading the checkpoint (resume).
    pub checkpoint_read_seconds: f64,
    /// Seconds of burn-in and sampling (chains and recording; no checkpoint writes).
    pub chain_seconds: f64,
    /// Seconds spent writing checkpoints.
    pub checkpoint_seconds: f64,
    /// Checkpoints written by this process.
    pub checkpoints_written: u32,
    /// Size of the last checkpoint written, bytes.
    pub checkpoint_bytes: u64,
}

/// A run directory opened for sampling: the setup, the run state and where it is written.
#[derive(Debug)]
pub struct RunDriver {
    /// The run directory.
    pub dir: PathBuf,
    /// The geometry the checkpoint refers to (absolute path, display name, hash).
    pub input: Input,
    /// Settings of the run (for a resumed run: the stored ones).
    pub settings: SampleSettings,
    /// Everything computed before the chains start.
    pub setup: Setup,
    /// The chains and their observations.
    pub run: RunState,
    /// This process's seconds.
    pub timing: Timing,
    started: Instant,
    /// The lock on `dir`, held while the driver lives.
    _lock: OutputDir,
}

/// Results of a completed run, as written to its directory.
#[derive(Debug)]
pub struct RunOutcome {
    /// The pooled results (summary.json's `results`).
    pub results: RunResults,
    /// Warnings written to summary.json (R-hat, overflow, short batches, target not reached).
    pub warnings: Vec<String>,
}

/// The checkpoint of a run directory; an old `checkpoint.json` alone gets a clear refusal.
pub fn read_checkpoint_in(dir: &Path) -> Result<Checkpoint> {
    let bin = dir.join(CHECKPOINT_FILE);
    let legacy = dir.join(LEGACY_CHECKPOINT_FILE);
    if !bin.exists() && legacy.exists() {
        return Err(FneError::Resume {
            path: legacy,
            problem: "this checkpoint was written by an earlier fne (JSON, format fne-checkpoint-1); this fne writes checkpoint.bin (binary, growable batches) and cannot continue it: finish that run with the fne version that started it, or start it again".into(),
        });
    }
    checkpoint::read(&bin)
}

impl RunDriver {
    /// A new run of `geometry` into `out` (created; it must not hold another run), all
    /// chains or shard `i` of `n` of them.
    pub fn start(
        geometry: &Path,
        out: &Path,
        settings: &SampleSettings,
        shard: Option<(usize, usize)>,
    ) -> Result<RunDriver> {
        let started = Instant::now();
        // before any work: a shard cannot run the automatic burn-in
        if let (Some(_), crate::run::BurnInRule::Auto { .. }) = (shard, settings.burn_in_rule) {
            return Err(FneError::setting(
                "burn-in",
                "a sharded run needs a fixed --burn-in N: the automatic rule decides on all chains together, which no shard sees. Give the same --burn-in N to every shard (an unsharded run with --burn-in auto states in its summary.json, burn_in.sweeps, how many sweeps the scene needed)",
            ));
        }
        let lock = OutputDir::create(out, OutputKind::Run)?;
        // (on an error the guard removes the directory it created)
        let g = GeometryInput::read(geometry)?;
        let setup = prepare(ForceNetwork::from_packing(&g.packing)?, settings)?;
        let range = match shard {
            Some((i, n)) => shard_range(settings.chains, i, n)?,
            None => 0..settings.chains,
        };
        let run = RunState::new_shard(&setup, settings, range);
        let input = Input {
            geometry: std::fs::canonicalize(geometry).unwrap_or_else(|_| geometry.to_path_buf()),
            geometry_display: geometry.display().to_string(),
            geometry_hash: g.hash,
        };
        Ok(RunDriver {
            dir: out.to_path_buf(),
            input,
            settings: settings.clone(),
            setup,
            run,
            timing: Timing::default(),
            started,
            _lock: lock,
        })
    }

    /// Continue the run whose checkpoint is in `dir`, with its stored settings.
    pub fn resume(dir: &Path) -> Result<RunDriver> {
        Self::resume_with(dir, &Extension::default(), |_| Ok(()))
    }

    /// Continue the run whose checkpoint is in `dir` with its stored settings, extended by
    /// `ext` ([`RunState::extend`]: the result equals an uninterrupted run with the new
    /// values). `check` sees the stored run before anything is computed and may refuse it
    /// (the CLI refuses flags that differ from the stored settings). The directory is locked
    /// for the driver's lifetime.
    pub fn resume_with(
        dir: &Path,
        ext: &Extension,
        check: impl FnOnce(&RunState) -> Result<()>,
    ) -> Result<RunDriver> {
        let started = Instant::now();
        let lock = OutputDir::resume(dir)?;
        let mut ck = read_checkpoint_in(dir)?;
        check(&ck.run)?;
        ck.run.extend(ext)?;
        let checkpoint_read_seconds = started.elapsed().as_secs_f64();
        let ck_path = dir.join(CHECKPOINT_FILE);
        let g = GeometryInput::read_checked(&ck.input.geometry, |hash| {
            (hash != ck.input.geometry_hash).then(|| FneError::Resume {
                path: ck_path.clone(),
                problem: format!(
                    "{} has changed since the run started",
                    ck.input.geometry.display()
                ),
            })
        })?;
        let settings = ck.run.settings.clone();
        let setup = prepare(ForceNetwork::from_packing(&g.packing)?, &settings)?;
        ck.run
            .check_against(&setup)
            .map_err(|problem| FneError::Resume {
                path: ck_path.clone(),
                problem: problem.to_string(),
            })?;
        Ok(RunDriver {
            dir: dir.to_path_buf(),
            input: ck.input,
            settings,
            setup,
            run: ck.run,
            timing: Timing {
                checkpoint_read_seconds,
                ..Timing::default()
            },
            started,
            _lock: lock,
        })
    }

    fn save(&mut self, observer: &mut dyn RunObserver) -> Result<()> {
        let t = Instant::now();
        let bytes = checkpoint::write(&self.dir.join(CHECKPOINT_FILE), &self.input, &self.run)?;
        self.timing.checkpoint_seconds += t.elapsed().as_secs_f64();
        self.timing.checkpoints_written += 1;
        self.timing.checkpoint_bytes = bytes;
        observer.checkpoint_written(bytes);
        Ok(())
    }

    /// Burn in (unless done), sample until the run is complete with checkpoints on the way,
    /// then write histograms.csv, summary.json, last-sample.csv and timing.json.
    pub fn run_to_completion(
        &mut self,
        driver: &DriverSettings,
        observer: &mut dyn RunObserver,
    ) -> Result<RunOutcome> {
        self.run_to_completion_traced(driver, observer, None)
    }

    /// [`RunDriver::run_to_completion`], recording every draw of the segments run by this
    /// process into `trace` ([`crate::run::trace`]); the chains and outputs are the same.
    pub fn run_to_completion_traced(
        &mut self,
        driver: &DriverSettings,
        observer: &mut dyn RunObserver,
        trace: Option<&crate::run::trace::TraceRecorder>,
    ) -> Result<RunOutcome> {
        driver.validate()?;
        let total = match self.settings.target_ess {
            Some(_) => self.settings.max_samples_per_chain,
            None => self.settings.samples_per_chain,
        };
        let mut last_ck = Instant::now();
        if !self.run.burned_in {
            observer.burn_in_started();
            while !self.run.burned_in {
                let t = Instant::now();
                self.run
                    .burn_in_step(&self.setup, self.run.burn_in_segment())?;
                self.timing.chain_seconds += t.elapsed().as_secs_f64();
                if let (Some(b), crate::run::BurnInRule::Auto { max_sweeps }) =
                    (&self.run.burn, self.settings.burn_in_rule)
                {
                    let (_, end) = crate::run::burn_in::window_range(
                        b.window,
                        self.settings.burn_in_sweeps,
                        max_sweeps,
                    );
                    observer.burn_in_progress(b.sweeps_done, end);
                }
                if !self.run.burned_in && last_ck.elapsed().as_secs_f64() >= driver.checkpoint_secs
                {
                    self.save(observer)?;
                    last_ck = Instant::now();
                }
            }
            self.save(observer)?;
            last_ck = Instant::now();
        }
        observer.progress(self.run.samples_done(), total);
        while !self.run.is_complete() {
            let t = Instant::now();
            let segment =
                (self.run.samples_done().max(self.settings.samples_per_chain) / 100).max(1);
            self.run.advance_traced(&self.setup, segment, trace)?;
            self.timing.chain_seconds += t.elapsed().as_secs_f64();
            observer.progress(self.run.samples_done(), total);
            if last_ck.elapsed().as_secs_f64() >= driver.checkpoint_secs {
                self.save(observer)?;
                last_ck = Instant::now();
            }
        }
        self.save(observer)?;
        let outcome = write_results(
            &self.setup,
            &self.settings,
            &self.run,
            &self.dir,
            &self.input.geometry_display,
        )?;
        self.write_timing()?;
        Ok(outcome)
    }

    /// timing.json: setup, rounding, factorisation, chain and checkpoint seconds of this
    /// process.
    fn write_timing(&self) -> Result<()> {
        let factor_seconds = match &self.setup.polytope.source {
            DirectionSource::Projected(p) => Some(p.report.factor_seconds),
            DirectionSource::Columns(_) => None,
        };
        let t = &self.timing;
        let timing = serde_json::json!({"setup_seconds": self.setup.setup_seconds, "rounding_seconds": self.setup.rounding_seconds, "projector_factor_seconds": factor_seconds, "chain_seconds_this_process": t.chain_seconds, "checkpoint_seconds_this_process": t.checkpoint_seconds, "checkpoints_written": t.checkpoints_written, "checkpoint_bytes": t.checkpoint_bytes, "checkpoint_read_seconds": t.checkpoint_read_seconds, "wall_seconds_this_process": self.started.elapsed().as_secs_f64()});
        write_atomic(&self.dir.join("timing.json"), timing.to_string().as_bytes())
    }
}

/// Write histograms.csv, last-sample.csv (the first chain's final forces) and summary.json of
/// a complete run into `out`.
pub fn write_results(
    setup: &Setup,
    settings: &SampleSettings,
    run: &RunState,
    out: &Path,
    geometry: &str,
) -> Result<RunOutcome> {
    let results = run.results(setup)?;
    let mut summary = report::summary(setup, settings, &results, geometry);
    summary.chain_range = (run.first_chain, run.first_chain + run.chains.len());
    let json = serde_json::to_vec_pretty(&summary).map_err(|e| FneError::Write {
        path: out.join("summary.json"),
        source: std::io::Error::other(e),
    })?;
    write_atomic(
        &out.join("histograms.csv"),
        &report::histograms_csv(&results)?,
    )?;
    if let Some(c) = run.chains.first() {
        let mut s = String::from("contact,force\n");
        for (i, f) in c.f.iter().enumerate() {
            s.push_str(&format!("{i},{f:.12e}\n"));
        }
        write_atomic(&out.join("last-sample.csv"), s.as_bytes())?;
    }
    write_atomic(&out.join("summary.json"), &json)?;
    let warnings = summary.warnings;
    Ok(RunOutcome { results, warnings })
}

/// A merged run: its setup and state, with the results written to the output directory.
#[derive(Debug)]
pub struct Merged {
    /// The setup of the run the shards belong to.
    pub setup: Setup,
    /// The merged state (every chain, in global order).
    pub run: RunState,
    /// The results written.
    pub outcome: RunOutcome,
}

/// Combine the complete shards in `dirs` (one run's `--shard i/n` directories, any order)
/// into `out`: checkpoint.bin, histograms.csv, summary.json and last-sample.csv exactly as
/// the unsharded run writes them.
pub fn merge(out: &Path, dirs: &[PathBuf]) -> Result<Merged> {
    let lock = OutputDir::create(out, OutputKind::Run)?;
    merge_into(&lock, dirs)
}

fn merge_into(lock: &OutputDir, dirs: &[PathBuf]) -> Result<Merged> {
    let out = lock.path();
    let mut parts = Vec::new();
    let mut first: Option<Input> = None;
    for d in dirs {
        let ck = read_checkpoint_in(d)?;
        match &first {
            None => first = Some(ck.input.clone()),
            Some(i) if i.geometry_hash != ck.input.geometry_hash => {
                return Err(FneError::Resume {
                    path: d.join(CHECKPOINT_FILE),
                    problem: "this shard was run on a different geometry file".into(),
                })
            }
            _ => {}
        }
        parts.push(ck.run);
    }
    let input = first.ok_or_else(|| FneError::setting("merge", "no shard directories given"))?;
    let g = GeometryInput::read_checked(&input.geometry, |hash| {
        (hash != input.geometry_hash).then(|| FneError::Resume {
            path: input.geometry.clone(),
            problem: "the geometry file has changed since the shards were run".into(),
        })
    })?;
    let net = ForceNetwork::from_packing(&g.packing)?;
    let merged = RunState::merge(parts)?;
    let settings = merged.settings.clone();
    let setup = prepare(net, &settings)?;
    merged
        .check_against(&setup)
        .map_err(|problem| FneError::Resume {
            path: out.join(CHECKPOINT_FILE),
            problem: format!("the merged shards do not fit the geometry: {problem}"),
        })?;
    checkpoint::write(&out.join(CHECKPOINT_FILE), &input, &merged)?;
    let outcome = write_results(&setup, &settings, &merged, out, &input.geometry_display)?;
    Ok(Merged {
        setup,
        run: merged,
        outcome,
    })
}
