//! `fne sample` and `fne merge`: parse, call the run driver, print the summary.

use clap::Args;
use fne::error::FneError;
use fne::run::driver::{DriverSettings, RunDriver, RunObserver};
use fne::run::{self, SampleSettings};
use fne::sample::MoveKind;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub(crate) struct SampleArgs {
    /// Packing file (JSON, docs/formats.md). Not needed with --resume.
    geometry: Option<PathBuf>,
    /// Output directory (created; must not hold another run's checkpoint).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run whose checkpoint is in this directory.
    #[arg(long, conflicts_with_all = ["geometry", "out"])]
    resume: Option<PathBuf>,
    /// Recorded samples per chain (default 10000); with --target-ess the minimum, where the
    /// first check is made (default 1000).
    #[arg(long)]
    samples: Option<u64>,
    /// Sample until the smallest bulk ESS of the class means and second moments and the
    /// slowest force's batch-means ESS are all at least this (checked at --samples and then
    /// every quarter more samples). Not with --shard.
    #[arg(long, conflicts_with = "shard")]
    target_ess: Option<f64>,
    /// With --target-ess: the most samples per chain (a warning in summary.json if reached).
    #[arg(long, requires = "target_ess", default_value_t = run::DEFAULT_MAX_SAMPLES)]
    max_samples: u64,
    #[arg(long, default_value_t = 4)]
    chains: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Burn-in sweeps per chain (a sweep = one move per direction).
    #[arg(long, default_value_t = 200)]
    burn_in: u64,
    /// Sweeps between recorded samples.
    #[arg(long, default_value_t = 1)]
    thin: u64,
    #[arg(long, default_value_t = 40)]
    bins: usize,
    #[arg(long, default_value_t = 20)]
    batches: usize,
    /// Move kind (default: isotropic for orthonormal bases up to dimension 16, coordinate otherwise).
    #[arg(long, value_enum)]
    moves: Option<MoveKind>,
    /// Null-space route: dense (SVD), local (wheel basis of a triangulated packing), projected
    /// (sparse Cholesky projector, any packing), or auto.
    #[arg(long, value_enum, default_value = "auto")]
    basis: run::BasisKind,
    /// Local route: levels of coarse (multigrid) hat directions added to the wheels; 0 = wheels
    /// only. They relax the long-wavelength force fluctuations that wheels alone relax slowly.
    #[arg(long, default_value_t = 8)]
    coarse_levels: usize,
    /// Coordinate moves: probability of an over-relaxed move that reflects the point through
    /// the chord's midpoint instead of drawing on the chord (0 = plain hit-and-run).
    #[arg(long, default_value_t = 0.0)]
    reflect: f64,
    /// Dense route: rounding of the directions (affine scaling at the interior point) for thin
    /// polytopes near a failure threshold: off, auto (when the Dikin ellipsoid's condition
    /// number exceeds 10), on.
    #[arg(long, value_enum, default_value = "off")]
    rounding: fne::sample::rounding::Rounding,
    /// Moves per sweep (default: the number of directions; for the projected route the
    /// dimension D). Shortens sweeps of very large scenes.
    #[arg(long)]
    sweep_moves: Option<u64>,
    /// Seconds between checkpoints (0: after every segment).
    #[arg(long, default_value_t = 30.0)]
    checkpoint_secs: f64,
    /// Run only shard I of N of the chains (e.g. 0/4); combine the shards with `fne merge`.
    #[arg(long, value_parser = parse_shard)]
    shard: Option<(usize, usize)>,
    /// Write trace.npy (chains x draws x k) and trace.json: every recorded draw of the
    /// forces chosen by SPEC (all, a count chosen evenly, or a list of indices such as
    /// 0,5,17) and of the class moments. Not with --resume or --shard.
    #[arg(long, conflicts_with_all = ["resume", "shard"])]
    trace: Option<String>,
    /// No progress bar or summary on the terminal.
    #[arg(long)]
    quiet: bool,
}

fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s.split_once('/').ok_or("expected I/N, e.g. 0/4")?;
    let i = a
        .trim()
        .parse::<usize>()
        .map_err(|e| format!("shard index: {e}"))?;
    let n = b
        .trim()
        .parse::<usize>()
        .map_err(|e| format!("shard count: {e}"))?;
    if n == 0 || i >= n {
        return Err(format!("need 0 <= I < N, got {i}/{n}"));
    }
    Ok((i, n))
}

/// Progress bar of a run on the terminal (hidden with --quiet).
struct Progress(indicatif::ProgressBar);

impl RunObserver for Progress {
    fn burn_in_started(&mut self) {
        self.0.set_message("burn-in");
    }
    fn progress(&mut self, done: u64, total: u64) {
        self.0.set_length(total);
        self.0.set_position(done);
    }
}

fn progress_bar(quiet: bool) -> Progress {
    if quiet {
        return Progress(indicatif::ProgressBar::hidden());
    }
    let b = indicatif::ProgressBar::new(0);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} sampling [{bar:40}] {pos}/{len} samples per chain, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Progress(b)
}

/// The run's settings from the command line.
fn settings_of(args: &SampleArgs) -> SampleSettings {
    SampleSettings {
        samples_per_chain: args.samples.unwrap_or(if args.target_ess.is_some() {
            run::DEFAULT_SAMPLES_WITH_TARGET
        } else {
            run::DEFAULT_SAMPLES
        }),
        target_ess: args.target_ess,
        max_samples_per_chain: args.max_samples,
        chains: args.chains,
        seed: args.seed,
        burn_in_sweeps: args.burn_in,
        thin_sweeps: args.thin,
        moves: args.moves,
        n_bins: args.bins,
        n_batches: args.batches,
        basis: args.basis,
        coarse_levels: args.coarse_levels,
        reflect: args.reflect,
        rounding: args.rounding,
        sweep_moves: args.sweep_moves,
        ..Default::default()
    }
}

/// Run `fne sample`.
pub(crate) fn run(args: SampleArgs) -> fne::Result<()> {
    let trace_spec = args
        .trace
        .as_deref()
        .map(fne::run::trace::TraceSpec::parse)
        .transpose()?;
    let mut driver = match &args.resume {
        Some(dir) => RunDriver::resume(dir)?,
        None => {
            let geometry = args.geometry.as_deref().ok_or_else(|| {
                FneError::setting("geometry", "give a packing file (or --resume DIR)")
            })?;
            let out = args.out.as_deref().ok_or_else(|| {
                FneError::setting("out", "give an output directory with --out DIR")
            })?;
            RunDriver::start(geometry, out, &settings_of(&args), args.shard)?
        }
    };
    let trace = match &trace_spec {
        Some(spec) => Some(fne::run::trace::TraceRecorder::new(
            &driver.setup,
            spec,
            driver.run.first_chain,
            driver.run.chains.len(),
        )?),
        None => None,
    };
    let mut bar = progress_bar(args.quiet);
    let outcome = driver.run_to_completion_traced(
        &DriverSettings {
            checkpoint_secs: args.checkpoint_secs,
        },
        &mut bar,
        trace.as_ref(),
    )?;
    if let Some(t) = &trace {
        t.write(&driver.dir)?;
    }
    bar.0.finish_and_clear();
    if !args.quiet {
        print_summary(
            &driver.setup,
            &outcome.results,
            &outcome.warnings,
            &driver.dir,
        );
    }
    Ok(())
}

/// `fne merge` arguments.
#[derive(Args)]
pub(crate) struct MergeArgs {
    /// Output directory of the merged result.
    #[arg(long)]
    out: PathBuf,
    /// The shards' output directories.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    #[arg(long)]
    quiet: bool,
}

/// Run `fne merge`.
pub(crate) fn merge(args: MergeArgs) -> fne::Result<()> {
    let m = fne::run::driver::merge(&args.out, &args.dirs)?;
    if !args.quiet {
        print_summary(&m.setup, &m.outcome.results, &m.outcome.warnings, &args.out);
    }
    Ok(())
}

fn print_summary(setup: &run::Setup, res: &run::RunResults, warnings: &[String], out: &Path) {
    let ns = &setup.nullspace;
    println!(
        "{}: {} forces, {} equations (rank {}), dimension {}, interior margin t/<f> = {:.3}",
        setup.network.name,
        ns.n_forces,
        ns.n_equations,
        ns.rank,
        ns.dimension,
        setup.interior.margin_relative
    );
    if setup.rounding.mode != fne::sample::rounding::Rounding::Off {
        println!(
            "rounding: {} ({:.2} s)",
            setup.rounding.note, setup.rounding_seconds
        );
    }
    println!(
        "{:<16} {:>6} {:>12} {:>10} {:>12} {:>10} {:>8} {:>8}",
        "class", "forces", "<f>", "+-", "var", "f_max", "ESS", "R-hat"
    );
    for c in &res.classes {
        println!(
            "{:<16} {:>6} {:>12.6} {:>10.2e} {:>12.6} {:>10.4} {:>8.0} {:>8.4}",
            c.name,
            c.n_forces,
            c.mean,
            c.mean_se,
            c.variance,
            c.f_max_seen,
            c.second_moment_diag.ess_bulk,
            c.second_moment_diag.rhat
        );
    }
    if let Some(s) = &res.slowest_force {
        println!("slowest force    #{} ESS {:.0}", s.force, s.ess);
    }
    for w in warnings {
        println!("warning: {w}");
    }
    println!(
        "results in {}/ (histograms.csv, summary.json)",
        out.display()
    );
}
