//! The `fne` command line: one module per subcommand, each parsing its arguments, calling
//! the library and printing. No numerics live here.

mod export;
mod generate;
mod import;
mod info;
mod out;
mod plot;
mod random;
mod sample;
mod scan;
mod tail;
mod threshold;
mod yield_cmd;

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
    /// Yield surface tau_c(theta) over all loading angles, friction angle phi, ensembles.
    Yield(yield_cmd::YieldArgs),
    /// Compare a packing's P(f/<f>) with random constraint matrices (Sec. 6.6.2).
    Random(random::RandomArgs),
    /// Write the repulsive force polytope (A_eq triplets, b_eq, f >= 0) as JSON for peer samplers.
    Export(export::ExportArgs),
    /// SVG figures from fne's outputs.
    Plot(plot::PlotArgs),
    /// A packing file from a LAMMPS dump, an XYZ or a CSV particle list (contacts detected).
    Import(import::ImportArgs),
}

/// Parse the command line, run the subcommand, report an error for people.
///
/// Exit codes: 0 on success and when stdout's reader closed the pipe early (`fne info … |
/// head -1`: the rest of the output is not wanted); 2 for what the user can fix (input,
/// settings, a full disk or an unwritable output); 1 for failures of fne. Nothing is
/// printed with `println!`: a full stdout is an error, never a panic.
pub fn main() -> ExitCode {
    main_from(std::env::args_os())
}

/// [`main`] on the argument vector `args` (the first item is the program name): the whole
/// command line, in process (the `cli_args` fuzz target of `fuzz/` calls it).
pub fn main_from<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => return clap_exit(&e),
    };
    let result = match cli.command {
        Command::Generate(a) => generate::run(a),
        Command::Info(a) => info::run(a),
        Command::Sample(a) => sample::run(a),
        Command::Merge(a) => sample::merge(a),
        Command::Scan(a) => scan::run(a),
        Command::Tail(a) => tail::run(a),
        Command::Threshold(a) => threshold::run(a),
        Command::Yield(a) => yield_cmd::run(a),
        Command::Plot(a) => plot::run(a),
        Command::Random(a) => random::run(a),
        Command::Export(a) => export::run(a),
        Command::Import(a) => import::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if out::is_closed_stdout(&e) => ExitCode::SUCCESS,
        Err(e) => {
            out::note!("fne: error: {}", message(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

/// `--help`, `--version` and argument errors from clap. clap writes help and version to
/// stdout: a full stdout is reported (exit 2) and a closed one ends quietly, as for the
/// subcommands' own output.
fn clap_exit(e: &clap::Error) -> ExitCode {
    use std::io::Write;
    let printed = e.print().and_then(|()| std::io::stdout().flush());
    match printed {
        Ok(()) => ExitCode::from(u8::try_from(e.exit_code()).unwrap_or(2)),
        // a usage error whose message could not reach stderr: nothing more can be said
        Err(_) if e.use_stderr() => ExitCode::from(2),
        Err(source) => {
            let err = FneError::Write {
                path: out::STDOUT.into(),
                source,
            };
            if out::is_closed_stdout(&err) {
                return ExitCode::SUCCESS;
            }
            out::note!("fne: error: {}", message(&err));
            ExitCode::from(2)
        }
    }
}

/// The error and its chain of causes, each cause on its own line, leaving out a cause whose
/// text the message already contains (`FneError::Write` and `FneError::Io` show their
/// `#[source]` inline, so it is not repeated as "caused by").
fn message(e: &FneError) -> String {
    let mut text = e.to_string();
    let mut src = std::error::Error::source(e);
    while let Some(s) = src {
        let cause = s.to_string();
        if !text.contains(&cause) {
            text.push_str(&format!("\n  caused by: {cause}"));
        }
        src = s.source();
    }
    text
}

/// Write a whole output file atomically, or to stdout if `path` is `-`.
fn write_out(path: &std::path::Path, bytes: &[u8]) -> fne::Result<()> {
    if path == std::path::Path::new("-") {
        out::stdout_bytes(bytes)
    } else {
        fne::io::write_atomic(path, bytes)
    }
}

/// How an output path is named in notes (`-` is stdout).
fn shown(path: &std::path::Path) -> String {
    if path == std::path::Path::new("-") {
        out::STDOUT.to_string()
    } else {
        path.display().to_string()
    }
}

/// 2 for what the user can fix (input, settings, infeasible targets, umbrella windows that
/// need more samples, outputs that cannot be
/// written), 1 for failures of fne.
fn exit_code(e: &FneError) -> u8 {
    match e {
        FneError::Io { .. }
        | FneError::Geometry { .. }
        | FneError::Setting { .. }
        | FneError::Inconsistent(_)
        | FneError::Infeasible(_)
        | FneError::Unbounded(_)
        | FneError::Parse { .. }
        | FneError::Write { .. }
        | FneError::Resume { .. }
        | FneError::Output { .. }
        | FneError::ScanWindows { .. } => 2,
        _ => 1,
    }
}
