//! `fne random`: the packing against random constraint matrices (Sec. 6.6.2).
use std::time::Instant;

use super::out::{note, outln};
use clap::Args;
use fne::geometry::Packing;
use fne::run::SampleSettings;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct RandomArgs {
    /// Packing whose number of forces, scale/stress rows and balance rank are kept.
    #[arg(long)]
    like: PathBuf,
    /// Kinds of random balance block (comma-separated); the packing itself is always run as
    /// the reference.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "directions,sparse,dense,none"
    )]
    kind: Vec<fne::studies::random::RandomKind>,
    /// Entry laws for sparse and dense (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "uniform")]
    entries: Vec<fne::studies::random::EntryLaw>,
    /// Stress rows of `directions`: keep the packing's or recompute them from the random
    /// directions.
    #[arg(long, value_enum, default_value = "keep")]
    stress_rows: fne::studies::random::StressRowsMode,
    /// Realizations per ensemble (random matrices; for the packing: independent runs).
    #[arg(long, default_value_t = 10)]
    realizations: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory (created).
    #[arg(long)]
    out: PathBuf,
    /// Recorded samples per chain per realization.
    #[arg(long, default_value_t = 4000)]
    samples: u64,
    #[arg(long, default_value_t = 2)]
    chains: usize,
    #[arg(long, default_value_t = 200)]
    burn_in: u64,
    #[arg(long, default_value_t = 1)]
    thin: u64,
    /// Upper end of the common x = f/<f> binning.
    #[arg(long, default_value_t = 6.0)]
    x_max: f64,
    #[arg(long, default_value_t = 60)]
    x_bins: usize,
    /// Bins in f per realization before re-binning into x.
    #[arg(long, default_value_t = 1200)]
    fine_bins: usize,
    /// No table on the terminal.
    #[arg(long)]
    quiet: bool,
}

pub(crate) fn run(args: RandomArgs) -> fne::Result<()> {
    use fne::studies::random::{self, RandomSettings, Template, XBinning};
    let t0 = Instant::now();
    let packing = Packing::load(&args.like)?;
    let template = Template::new(packing)?;
    let settings = RandomSettings {
        sample: SampleSettings {
            samples_per_chain: args.samples,
            chains: args.chains,
            burn_in_sweeps: args.burn_in,
            burn_in_rule: fne::run::BurnInRule::Fixed,
            thin_sweeps: args.thin,
            ..Default::default()
        },
        realizations: args.realizations,
        seed: args.seed,
        binning: XBinning {
            x_max: args.x_max,
            n_bins: args.x_bins,
        },
        fine_bins: args.fine_bins,
        ..Default::default()
    };
    settings.validate()?;
    let out = fne::io::outdir::OutputDir::create(&args.out, fne::io::outdir::OutputKind::Random)?;
    let specs = random::ensembles(&args.kind, &args.entries, args.stress_rows);
    let study = random::run_study(&template, &specs, &settings, |spec| {
        if !args.quiet {
            note!(
                "{}: {} realizations ...",
                spec.label(),
                settings.realizations
            );
        }
    })?;
    random::write_random_outputs(
        &out,
        &args.like,
        &template,
        &settings,
        &study,
        t0.elapsed().as_secs_f64(),
    )?;
    if !args.quiet {
        print_random_table(&study.comparisons)?;
        outln!(
            "results in {}/ (comparison.json, histograms.csv, realizations.csv)",
            args.out.display()
        );
    }
    Ok(())
}

fn print_random_table(cs: &[fne::studies::random::Comparison]) -> fne::Result<()> {
    let pm = |e: Option<fne::studies::random::Estimate>| {
        e.map_or("-".to_string(), |e| format!("{:.3}({:.3})", e.value, e.se))
    };
    outln!(
        "{:<20} {:>4} {:>5} {:>5} {:>5} {:>5} {:>14} {:>14} {:>14} {:>14} {:>14} {:>14} {:>14}",
        "ensemble",
        "R",
        "samp",
        "infs",
        "unbd",
        "fail",
        "KS",
        "L1",
        "P(0)",
        "P'(0)",
        "var",
        "tail c1",
        "tail c2"
    );
    for c in cs {
        let s = c.shape.as_ref();
        outln!(
            "{:<20} {:>4} {:>5} {:>5} {:>5} {:>5} {:>14} {:>14} {:>14} {:>14} {:>14} {:>14} {:>14}",
            c.label,
            c.counts.realizations,
            c.counts.sampled,
            c.counts.infeasible,
            c.counts.unbounded,
            c.counts.failed + c.counts.inconsistent,
            pm(c.ks),
            pm(c.l1),
            pm(s.map(|s| s.p0)),
            pm(s.map(|s| s.slope0)),
            pm(s.map(|s| s.variance)),
            pm(s.map(|s| s.tail_c1)),
            pm(s.map(|s| s.tail_c2)),
        );
    }
    Ok(())
}
