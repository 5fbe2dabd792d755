//! `fne sample` and `fne merge`: parse, call the run driver, print the summary.

use super::out::outln;
use clap::Args;
use fne::error::FneError;
use fne::run::driver::{DriverSettings, RunDriver, RunObserver};
use fne::run::{self, BurnInRule, Reflect, SampleSettings};
use fne::sample::MoveKind;
use std::path::{Path, PathBuf};

#[derive(Args)]
pub(crate) struct SampleArgs {
    /// Packing file (JSON, docs/formats.md). Not needed with --resume.
    geometry: Option<PathBuf>,
    /// Output directory (created; must not hold another run or result of fne).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run whose checkpoint is in this directory, with its stored settings.
    /// --samples, --target-ess and --max-samples may extend it (the result equals an
    /// uninterrupted run with the new values); any other flag that changes results must be
    /// left out or equal the stored value.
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
    /// With --target-ess: the most samples per chain (a warning in summary.json if reached)
    /// [default: 1000000].
    #[arg(long)]
    max_samples: Option<u64>,
    /// Independent chains [default: 4].
    #[arg(long)]
    chains: Option<usize>,
    /// Seed of the run [default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Burn-in per chain (a sweep = one move per direction): `auto` runs doubling windows
    /// (100, 200, 400, ... sweeps; the earliest stop at 200) until the halves of a window agree
    /// within their batch-means errors (an F test) and the window's mean agrees with the
    /// previous window's (a trend test): docs/formats.md "Automatic burn-in"; the rule and
    /// its checks are in summary.json, `burn_in`; a number N burns in exactly N sweeps
    /// (a shard burns in a fixed number: without --burn-in it is 200) [default: auto].
    #[arg(long, value_parser = parse_burn_in)]
    burn_in: Option<BurnInArg>,
    /// With --burn-in auto: the most burn-in sweeps per chain (a warning in summary.json if
    /// the rule has not passed by then) [default: 51200].
    #[arg(long)]
    max_burn_in: Option<u64>,
    /// Sweeps between recorded samples [default: 1].
    #[arg(long)]
    thin: Option<u64>,
    /// Histogram bins per class [default: 40].
    #[arg(long)]
    bins: Option<usize>,
    /// Batches per chain for the error bars [default: 20].
    #[arg(long)]
    batches: Option<usize>,
    /// Move kind (default: isotropic for orthonormal bases up to dimension 16, coordinate otherwise).
    #[arg(long, value_enum)]
    moves: Option<MoveKind>,
    /// Null-space route: dense (SVD), local (wheel basis of a triangulated packing), projected
    /// (sparse Cholesky projector, any packing), mixed (the wheels that exist plus a dense
    /// complement: diluted lattices), or auto [default: auto].
    #[arg(long, value_enum)]
    basis: Option<run::BasisKind>,
    /// Patch route (--basis patches): radius of a patch in contact hops [default: 8].
    #[arg(long)]
    patch_radius: Option<usize>,
    /// Patch route (--basis patches): seeds more than this many hops apart [default: 4].
    #[arg(long)]
    patch_stride: Option<usize>,
    /// Local route: levels of coarse (multigrid) hat directions added to the wheels; 0 = wheels
    /// only. They relax the long-wavelength force fluctuations that wheels alone relax slowly
    /// [default: 8].
    #[arg(long)]
    coarse_levels: Option<usize>,
    /// Local route: add row-difference directions (load moved between parallel rows of bonds,
    /// adjacent and 2, 4, 8, ... apart, in the families loaded above the mean force: the slow
    /// mode under anisotropic stress): off, on, or
    /// auto (on for anisotropic or sheared stress targets) [default: auto].
    #[arg(long, value_enum)]
    row_moves: Option<run::RowMoves>,
    /// Patch route (--basis patches): radius in contact hops of the regions whose
    /// self-stresses localise the dense complement of the patch self-stresses; 0 keeps the
    /// complement dense [default: 12].
    #[arg(long)]
    complement_radius: Option<usize>,
    /// Coordinate moves: probability of an over-relaxed move that reflects the point through
    /// the chord's midpoint instead of drawing on the chord (0 = plain hit-and-run); auto =
    /// 0.9 with coordinate moves, 0 with isotropic moves [default: auto].
    #[arg(long)]
    reflect: Option<Reflect>,
    /// Dense route: rounding of the directions (affine scaling at the interior point) for thin
    /// polytopes near a failure threshold: off, auto (when the Dikin ellipsoid's condition
    /// number exceeds 10: jammed packings, scenes near a threshold), on [default: auto].
    #[arg(long, value_enum)]
    rounding: Option<fne::sample::rounding::Rounding>,
    /// Moves per sweep (default: the number of directions; for the projected route the
    /// dimension D). Shortens sweeps of very large scenes.
    #[arg(long)]
    sweep_moves: Option<u64>,
    /// Seconds between checkpoints (0: after every segment). May differ on --resume.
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

/// The value of --burn-in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum BurnInArg {
    Auto,
    Sweeps(u64),
}

fn parse_burn_in(s: &str) -> Result<BurnInArg, String> {
    if s.trim() == "auto" {
        return Ok(BurnInArg::Auto);
    }
    s.trim()
        .parse::<u64>()
        .map(BurnInArg::Sweeps)
        .map_err(|e| format!("`{s}` is neither `auto` nor a number of sweeps: {e}"))
}

/// Progress bar of a run on the terminal (hidden with --quiet).
struct Progress(indicatif::ProgressBar);

impl RunObserver for Progress {
    fn burn_in_started(&mut self) {
        self.0.set_message("burn-in (sweeps)");
    }
    fn burn_in_progress(&mut self, sweeps: u64, window_end: u64) {
        self.0.set_length(window_end);
        self.0.set_position(sweeps);
    }
    fn progress(&mut self, done: u64, total: u64) {
        self.0.set_message("sampling (samples per chain)");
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
            "{spinner} {msg} [{bar:40}] {pos}/{len}, eta {eta}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    Progress(b)
}

/// The run's settings from the command line (defaults: [`SampleSettings::sample_defaults`]).
fn settings_of(args: &SampleArgs) -> fne::Result<SampleSettings> {
    let d = SampleSettings::sample_defaults();
    if args.max_samples.is_some() && args.target_ess.is_none() {
        return Err(FneError::setting(
            "max-samples",
            "is the cap of a target-ESS run: give --target-ess too",
        ));
    }
    Ok(SampleSettings {
        samples_per_chain: args.samples.unwrap_or(if args.target_ess.is_some() {
            run::DEFAULT_SAMPLES_WITH_TARGET
        } else {
            run::DEFAULT_SAMPLES
        }),
        target_ess: args.target_ess,
        max_samples_per_chain: args.max_samples.unwrap_or(d.max_samples_per_chain),
        chains: args.chains.unwrap_or(d.chains),
        seed: args.seed.unwrap_or(d.seed),
        burn_in_sweeps: match args.burn_in {
            Some(BurnInArg::Sweeps(n)) => n,
            _ => d.burn_in_sweeps,
        },
        burn_in_rule: burn_in_rule_of(args)?,
        thin_sweeps: args.thin.unwrap_or(d.thin_sweeps),
        moves: args.moves,
        n_bins: args.bins.unwrap_or(d.n_bins),
        n_batches: args.batches.unwrap_or(d.n_batches),
        basis: args.basis.unwrap_or(d.basis),
        coarse_levels: args.coarse_levels.unwrap_or(d.coarse_levels),
        row_moves: args.row_moves.unwrap_or(d.row_moves),
        reflect: args.reflect.unwrap_or(d.reflect),
        rounding: args.rounding.unwrap_or(d.rounding),
        sweep_moves: args.sweep_moves,
        numerics: patch_numerics(
            args.basis.unwrap_or(d.basis),
            PatchFlags {
                radius: args.patch_radius,
                stride: args.patch_stride,
                complement_radius: args.complement_radius,
            },
            d.numerics,
        )?,
        ..d
    })
}

/// The patch-route flags of `fne sample` and `fne tail`.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PatchFlags {
    /// --patch-radius
    pub radius: Option<usize>,
    /// --patch-stride
    pub stride: Option<usize>,
    /// --complement-radius
    pub complement_radius: Option<usize>,
}

/// `numerics` with the patch layout of --patch-radius, --patch-stride and
/// --complement-radius; refused unless the route is `patches` (no other route reads them).
pub(crate) fn patch_numerics(
    basis: run::BasisKind,
    flags: PatchFlags,
    numerics: run::NumericsSettings,
) -> fne::Result<run::NumericsSettings> {
    let given = [
        ("patch-radius", flags.radius),
        ("patch-stride", flags.stride),
        ("complement-radius", flags.complement_radius),
    ];
    let Some(&(flag, _)) = given.iter().find(|(_, v)| v.is_some()) else {
        return Ok(numerics);
    };
    if basis != run::BasisKind::Patches {
        return Err(FneError::setting(
            flag,
            "only the patch route reads it: give --basis patches",
        ));
    }
    let mut n = numerics;
    n.patches.radius = flags.radius.unwrap_or(n.patches.radius);
    n.patches.stride = flags.stride.unwrap_or(n.patches.stride);
    n.patches.complement_radius = flags
        .complement_radius
        .unwrap_or(n.patches.complement_radius);
    n.patches.validate()?;
    Ok(n)
}

/// The burn-in rule of --burn-in and --max-burn-in.
fn burn_in_rule_of(args: &SampleArgs) -> fne::Result<BurnInRule> {
    match (args.burn_in, args.max_burn_in) {
        (Some(BurnInArg::Sweeps(_)), Some(_)) => Err(FneError::setting(
            "max-burn-in",
            "is the cap of the automatic burn-in: give --burn-in auto (or no --burn-in), not a fixed number",
        )),
        (Some(BurnInArg::Sweeps(_)), None) => Ok(BurnInRule::Fixed),
        // A shard sees only its own chains, so it cannot run the automatic rule, which
        // decides on all of them: its default is the fixed count.
        (None, None) if args.shard.is_some() => Ok(BurnInRule::Fixed),
        (None, Some(_)) if args.shard.is_some() => Err(FneError::setting(
            "max-burn-in",
            "is the cap of the automatic burn-in, which a shard cannot run (it decides on all chains together): drop --max-burn-in and give every shard the same --burn-in N",
        )),
        (_, max) => Ok(BurnInRule::Auto {
            max_sweeps: max.unwrap_or(run::DEFAULT_MAX_BURN_IN_SWEEPS),
        }),
    }
}

/// The name clap gives a value of an enum flag.
fn value_name<T: clap::ValueEnum>(v: &T) -> String {
    v.to_possible_value()
        .map_or_else(|| "?".into(), |p| p.get_name().to_string())
}

/// With --resume: refuse every given flag that changes results and differs from the stored
/// run (only --samples, --target-ess and --max-samples may extend it; --checkpoint-secs and
/// --quiet do not change results, nor does the thread count: runs are byte-identical for any
/// RAYON_NUM_THREADS).
fn check_resume_flags(args: &SampleArgs, dir: &Path, stored: &run::RunState) -> fne::Result<()> {
    let s = &stored.settings;
    let mut given: Vec<(&str, String, String)> = Vec::new();
    let mut cmp = |flag: &'static str, new: Option<String>, old: String| {
        if let Some(new) = new {
            if new != old {
                given.push((flag, new, old));
            }
        }
    };
    cmp(
        "chains",
        args.chains.map(|x| x.to_string()),
        s.chains.to_string(),
    );
    cmp("seed", args.seed.map(|x| x.to_string()), s.seed.to_string());
    let stored_burn_in = match s.burn_in_rule {
        BurnInRule::Fixed => s.burn_in_sweeps.to_string(),
        BurnInRule::Auto { .. } => "auto".to_string(),
    };
    cmp(
        "burn-in",
        args.burn_in.map(|x| match x {
            BurnInArg::Auto => "auto".to_string(),
            BurnInArg::Sweeps(n) => n.to_string(),
        }),
        stored_burn_in,
    );
    cmp(
        "max-burn-in",
        args.max_burn_in.map(|x| x.to_string()),
        match s.burn_in_rule {
            BurnInRule::Fixed => "none (fixed burn-in)".to_string(),
            BurnInRule::Auto { max_sweeps } => max_sweeps.to_string(),
        },
    );
    cmp(
        "thin",
        args.thin.map(|x| x.to_string()),
        s.thin_sweeps.to_string(),
    );
    cmp(
        "bins",
        args.bins.map(|x| x.to_string()),
        s.n_bins.to_string(),
    );
    cmp(
        "batches",
        args.batches.map(|x| x.to_string()),
        s.n_batches.to_string(),
    );
    cmp(
        "moves",
        args.moves.as_ref().map(value_name),
        s.moves
            .as_ref()
            .map_or("(default, not given)".into(), value_name),
    );
    cmp(
        "basis",
        args.basis.as_ref().map(value_name),
        value_name(&s.basis),
    );
    cmp(
        "patch-radius",
        args.patch_radius.map(|x| x.to_string()),
        s.numerics.patches.radius.to_string(),
    );
    cmp(
        "patch-stride",
        args.patch_stride.map(|x| x.to_string()),
        s.numerics.patches.stride.to_string(),
    );
    cmp(
        "coarse-levels",
        args.coarse_levels.map(|x| x.to_string()),
        s.coarse_levels.to_string(),
    );
    cmp(
        "row-moves",
        args.row_moves.as_ref().map(value_name),
        value_name(&s.row_moves),
    );
    cmp(
        "complement-radius",
        args.complement_radius.map(|x| x.to_string()),
        s.numerics.patches.complement_radius.to_string(),
    );
    cmp(
        "reflect",
        args.reflect.map(|x| x.to_string()),
        s.reflect.to_string(),
    );
    cmp(
        "rounding",
        args.rounding.as_ref().map(value_name),
        value_name(&s.rounding),
    );
    cmp(
        "sweep-moves",
        args.sweep_moves.map(|x| x.to_string()),
        s.sweep_moves
            .map_or("(default, not given)".into(), |x| x.to_string()),
    );
    let range = stored.first_chain..stored.first_chain + stored.chains.len();
    let stored_shard = if range == (0..s.chains) {
        "(none: all chains)".to_string()
    } else {
        format!("covering chains {}..{}", range.start, range.end)
    };
    if let Some((i, n)) = args.shard {
        let same = run::shard_range(s.chains, i, n).is_ok_and(|r| r == range);
        if !same {
            given.push(("shard", format!("{i}/{n}"), stored_shard));
        }
    }
    match given.first() {
        None => Ok(()),
        Some((flag, new, old)) => Err(FneError::setting(
            *flag,
            format!(
                "the run in {} has --{flag} {old}; --resume continues a run with its stored settings (only --samples, --target-ess and --max-samples can extend it): drop --{flag} {new}, or start a new run with --out{}",
                dir.display(),
                if given.len() > 1 {
                    format!(
                        " (also different: {})",
                        given[1..]
                            .iter()
                            .map(|(f, _, _)| format!("--{f}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                } else {
                    String::new()
                }
            ),
        )),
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
        Some(dir) => {
            let ext = run::Extension {
                samples_per_chain: args.samples,
                target_ess: args.target_ess,
                max_samples_per_chain: args.max_samples,
            };
            RunDriver::resume_with(dir, &ext, |stored| check_resume_flags(&args, dir, stored))?
        }
        None => {
            let geometry = args.geometry.as_deref().ok_or_else(|| {
                FneError::setting("geometry", "give a packing file (or --resume DIR)")
            })?;
            let out = args.out.as_deref().ok_or_else(|| {
                FneError::setting("out", "give an output directory with --out DIR")
            })?;
            RunDriver::start(geometry, out, &settings_of(&args)?, args.shard)?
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
        )?;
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
        print_summary(&m.setup, &m.outcome.results, &m.outcome.warnings, &args.out)?;
    }
    Ok(())
}

fn print_summary(
    setup: &run::Setup,
    res: &run::RunResults,
    warnings: &[String],
    out: &Path,
) -> fne::Result<()> {
    let ns = &setup.nullspace;
    outln!(
        "{}: {} forces, {} equations (rank {}), dimension {}, interior margin t/<f> = {:.3}",
        setup.network.name,
        ns.n_forces,
        ns.n_equations,
        ns.rank,
        ns.dimension,
        setup.interior.margin_relative
    );
    if setup.rounding.applied {
        outln!(
            "rounding: {} ({:.2} s)",
            setup.rounding.note,
            setup.rounding_seconds
        );
    }
    outln!(
        "{:<16} {:>6} {:>12} {:>10} {:>12} {:>10} {:>8} {:>8}",
        "class",
        "forces",
        "<f>",
        "+-",
        "var",
        "f_max",
        "ESS",
        "R-hat"
    );
    for c in &res.classes {
        outln!(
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
        outln!("slowest force    #{} ESS {:.0}", s.force, s.ess);
    }
    let b = &res.burn_in;
    match (b.rule, b.checks.last()) {
        ("auto", Some(c)) if !b.reached_cap => outln!(
            "burn-in          {} sweeps (auto: between-half F {:.2} < {:.2}, trend |z| {:.2} < {:.2} in the last window)",
            b.sweeps,
            c.max_f.unwrap_or(f64::NAN),
            c.f_crit.unwrap_or(f64::NAN),
            c.max_abs_z.unwrap_or(f64::NAN),
            c.z_crit.unwrap_or(f64::NAN)
        ),
        ("auto", _) => outln!(
            "burn-in          {} sweeps (auto: the cap, without passing; see the warning)",
            b.sweeps
        ),
        _ => outln!("burn-in          {} sweeps (fixed)", b.sweeps),
    }
    for w in warnings {
        outln!("warning: {w}");
    }
    outln!(
        "results in {}/ (histograms.csv, summary.json)",
        out.display()
    );
    Ok(())
}
