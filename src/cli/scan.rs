//! `fne scan`: the ensemble versus the anisotropy at fixed pressure, and ln Omega.

use super::out::{out, outln};
use clap::Args;
use fne::error::FneError;
use fne::geometry::Packing;
use fne::run::SampleSettings;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct ScanArgs {
    /// Packing file with a 2D stress target.
    geometry: PathBuf,
    #[arg(long)]
    out: PathBuf,
    /// Anisotropy range (default: the exact range [tau_min, tau_max] from two LPs).
    #[arg(long, allow_hyphen_values = true)]
    from: Option<f64>,
    #[arg(long, allow_hyphen_values = true)]
    to: Option<f64>,
    /// Fixed-tau ensembles sampled across the range (end points included).
    #[arg(long, default_value_t = 9)]
    steps: usize,
    /// Nominal umbrella windows for ln Omega (0: none); with --bins-per-window they set the tau
    /// grid. The actual windows are placed adaptively (narrower and more of them where the
    /// density of tau changes steeply) and listed in windows.csv.
    #[arg(long, default_value_t = 10)]
    windows: usize,
    #[arg(long, default_value_t = 8)]
    bins_per_window: usize,
    /// Most umbrella windows the adaptive placement may use (default: 4 x --windows).
    #[arg(long)]
    max_windows: Option<usize>,
    /// Counts wanted in the bins shared by consecutive windows, as a fraction of a window's
    /// samples.
    #[arg(long, default_value_t = fne::studies::scan::DEFAULT_SHARED_FRACTION)]
    shared_fraction: f64,
    /// Fewest counts accepted in the shared bins where the fraction cannot be reached.
    #[arg(long, default_value_t = fne::studies::scan::DEFAULT_MIN_SHARED)]
    min_shared: u64,
    /// The fixed layout of earlier versions: exactly --windows windows advancing by 3/4 of
    /// their bins (fails where the density of tau changes steeply within a window).
    #[arg(long)]
    fixed_windows: bool,
    /// Recorded samples per chain, for every tau and every window.
    #[arg(long, default_value_t = 5000)]
    samples: u64,
    #[arg(long, default_value_t = 4)]
    chains: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[arg(long, default_value_t = 100)]
    burn_in: u64,
    #[arg(long)]
    quiet: bool,
}

pub(crate) fn run(args: ScanArgs) -> fne::Result<()> {
    use fne::studies::scan::{fixed_tau_points, omega_curve, Anisotropy, ScanSettings};
    let packing = Packing::load(&args.geometry)?;
    let an = Anisotropy::of(&packing)?;
    let (tmin, tmax) = an.range()?;
    let from = args.from.unwrap_or(tmin);
    let to = args.to.unwrap_or(tmax);
    if from.is_nan() || to.is_nan() || from >= to {
        return Err(FneError::setting(
            "from/to",
            format!("need from < to, got {from} and {to}"),
        ));
    }
    let sample = SampleSettings {
        samples_per_chain: args.samples,
        chains: args.chains,
        seed: args.seed,
        burn_in_sweeps: args.burn_in,
        burn_in_rule: fne::run::BurnInRule::Fixed,
        ..Default::default()
    };
    sample.validate()?;
    if args.steps == 0 {
        return Err(FneError::setting(
            "steps",
            "needs at least 1 fixed-tau ensemble (the scan samples --steps anisotropies)",
        ));
    }
    if args.max_windows == Some(0) {
        return Err(FneError::setting(
            "max-windows",
            "must be at least 1 (leave it out for 4 x --windows)",
        ));
    }
    let settings = ScanSettings {
        from,
        to,
        steps: args.steps,
        windows: args.windows,
        bins_per_window: args.bins_per_window,
        max_windows: args
            .max_windows
            .unwrap_or(fne::studies::scan::DEFAULT_MAX_WINDOWS_FACTOR * args.windows.max(1)),
        shared_fraction: args.shared_fraction,
        min_shared: args.min_shared,
        adaptive: !args.fixed_windows,
        sample,
    };
    settings.validate()?;
    let out = fne::io::outdir::OutputDir::create(&args.out, fne::io::outdir::OutputKind::Scan)?;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new_spinner()
    };
    bar.set_message(format!(
        "fixed-tau ensembles at {} anisotropies",
        args.steps
    ));
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let points = fixed_tau_points(&an, &packing, &settings);
    bar.set_message(format!(
        "ln Omega over umbrella windows ({} nominal)",
        args.windows
    ));
    let curve = if args.windows > 0 {
        Some(omega_curve(&an, &settings)?)
    } else {
        None
    };
    bar.finish_and_clear();
    let written = fne::studies::scan::write_scan_outputs(
        &out,
        &args.geometry,
        (tmin, tmax),
        &settings,
        &points,
        curve.as_ref(),
    )?;
    if !args.quiet {
        outln!("exact anisotropy range: tau_min = {tmin:.9}, tau_max = {tmax:.9}");
        outln!(
            "{:>10} {:>6} {:>12} {:>12} {:>10}",
            "tau",
            "dim",
            "<f>",
            "var(f)",
            "<f cos2>/<f>"
        );
        for p in &points {
            match p.classes.first() {
                Some(c) => outln!(
                    "{:>10.5} {:>6} {:>12.6} {:>12.6} {:>10.5}",
                    p.tau,
                    p.dimension,
                    c.mean,
                    c.variance,
                    p.f_cos2_over_f
                ),
                None => outln!("{:>10.5}  {}", p.tau, p.error.clone().unwrap_or_default()),
            }
        }
        if let Some(c) = &curve {
            let narrowed: Vec<&fne::studies::scan::ScanWindow> =
                c.windows.iter().filter(|x| x.narrowed).collect();
            out!(
                "ln Omega: {} umbrella windows ({} nominal), {} narrowed",
                c.windows.len(),
                args.windows,
                narrowed.len()
            );
            match narrowed.iter().min_by_key(|x| x.bins) {
                Some(x) => outln!(
                    " (narrowest: {} bins, tau in [{:.5}, {:.5}])",
                    x.bins,
                    x.lo,
                    x.hi
                ),
                None => outln!(),
            }
        }
        outln!(
            "results in {}/ ({})",
            args.out.display(),
            written.join(", ")
        );
    }
    Ok(())
}
