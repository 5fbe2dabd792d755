//! The `fne` command line: one module per subcommand, each parsing its arguments, calling
//! the library and printing. No numerics live here.

mod export;
mod generate;
mod info;
mod plot;
mod random;
mod sample;
mod scan;
mod tail;
mod threshold;

use clap::{Parser, Subcommand};
use fne::error::FneError;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "fne",
    version,
    about = "Sample the force network ensemble of static granular packings"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write a packing file (snooker triangles, lattices, jammed disks, 3D scenes).
    Generate(generate::GenerateArgs),
    /// Counts, ranks, null-space dimension and interior margin of a packing.
    Info(info::InfoArgs),
    /// Sample P(f) of the force network ensemble.
    Sample(sample::SampleArgs),
    /// Biaxial scan at fixed pressure: the ensemble versus the anisotropy tau, and ln Omega(tau).
    Scan(scan::ScanArgs),
    /// The deep tail of P(f) of a force class (to 1e-45 and below) by umbrella sampling on one force.
    Tail(tail::TailArgs),
    /// Combine the shards of one run (`fne sample --shard i/n`) into the unsharded result.
    Merge(sample::MergeArgs),
    /// Exact biaxial failure thresholds tau_min, tau_max of a 2D packing (two LPs).
    Threshold(threshold::ThresholdArgs),
    /// Compare a packing's P(f/<f>) with random constraint matrices (Sec. 6.6.2).
    Random(random::RandomArgs),
    /// Write the repulsive force polytope (A_eq triplets, b_eq, f >= 0) as JSON for peer samplers.
    Export(export::ExportArgs),
    /// SVG figures from fne's outputs.
    Plot(plot::PlotArgs),
}

/// Parse the command line, run the subcommand, report an error for people.
pub fn main() -> ExitCode {
    let result = match Cli::parse().command {
        Command::Generate(a) => generate::run(a),
        Command::Info(a) => info::run(a),
        Command::Sample(a) => sample::run(a),
        Command::Merge(a) => sample::merge(a),
        Command::Scan(a) => scan::run(a),
        Command::Tail(a) => tail::run(a),
        Command::Threshold(a) => threshold::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Random(a) => random::run(a),
        Command::Export(a) => export::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fne: error: {e}");
            let mut src = std::error::Error::source(&e);
            while let Some(s) = src {
                eprintln!("  caused by: {s}");
                src = s.source();
            }
            ExitCode::from(exit_code(&e))
        }
    }
}

/// 2 for what the user can fix (input, settings, infeasible targets), 1 for failures of fne.
fn exit_code(e: &FneError) -> u8 {
    match e {
        FneError::Io { .. }
        | FneError::Geometry { .. }
        | FneError::Setting { .. }
        | FneError::Inconsistent(_)
        | FneError::Infeasible(_)
        | FneError::Unbounded(_)
        | FneError::Parse { .. }
        | FneError::Resume { .. } => 2,
        _ => 1,
    }
}
