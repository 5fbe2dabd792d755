//! The `fne` command line: parses, calls the library, prints. Exit status 2 for bad input or
//! an impossible target, 1 for other failures.

use clap::{Args, Parser, Subcommand};
use fne::constraints::ForceNetwork;
use fne::error::FneError;
use fne::geometry::Packing;
use fne::output::{self, Checkpoint, CHECKPOINT_FORMAT};
use fne::pipeline::{self, RunState, SampleSettings};
use fne::sampler::MoveKind;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(name = "fne", version, about = "Sample the force network ensemble of static granular packings")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write a packing file (snooker triangles, hexagonal lattices, 3D scenes).
    Generate {
        #[command(subcommand)]
        scene: Scene,
    },
    /// Counts, ranks, null-space dimension and interior margin of a packing.
    Info {
        geometry: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Sample P(f) of the force network ensemble.
    Sample(SampleArgs),
    /// Write the repulsive force polytope (A_eq triplets, b_eq, f >= 0) as JSON for peer samplers.
    Export {
        geometry: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum Scene {
    /// N = rows(rows+1)/2 equal disks in an equilateral triangular frame.
    Snooker {
        #[arg(long)]
        rows: usize,
        #[arg(long)]
        out: PathBuf,
    },
    /// Periodic triangular lattice of equal disks (z = 6), stress axes at --angle degrees.
    Hexagonal {
        #[arg(long)]
        lx: usize,
        #[arg(long)]
        ly: usize,
        #[arg(long, default_value_t = 0.0)]
        angle: f64,
        #[arg(long, default_value_t = 1.0)]
        pressure: f64,
        #[arg(long)]
        out: PathBuf,
    },
    /// Four spheres in a tetrahedral frame (3D, boxed).
    Tetrahedron {
        #[arg(long)]
        out: PathBuf,
    },
    /// Periodic fcc crystal of 4 n^3 spheres (3D).
    Fcc {
        #[arg(long)]
        n: usize,
        #[arg(long, default_value_t = 1.0)]
        pressure: f64,
        /// Impose all six stress components instead of the pressure alone.
        #[arg(long)]
        six_rows: bool,
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Args)]
struct SampleArgs {
    /// Packing file (JSON, docs/formats.md). Not needed with --resume.
    geometry: Option<PathBuf>,
    /// Output directory (created; must not hold another run's checkpoint).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run whose checkpoint is in this directory.
    #[arg(long, conflicts_with_all = ["geometry", "out"])]
    resume: Option<PathBuf>,
    /// Recorded samples per chain.
    #[arg(long, default_value_t = 10_000)]
    samples: u64,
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
    /// Move kind (default: isotropic for the dense basis, coordinate for the local one).
    #[arg(long, value_enum)]
    moves: Option<MoveKind>,
    /// Null-space route: dense (SVD), local (wheel basis of a triangulated packing), or auto.
    #[arg(long, value_enum, default_value = "auto")]
    basis: pipeline::BasisKind,
    /// Seconds between checkpoints (0: after every segment).
    #[arg(long, default_value_t = 30.0)]
    checkpoint_secs: f64,
    /// No progress bar or summary on the terminal.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Generate { scene } => generate(scene),
        Command::Info { geometry, json } => info(&geometry, json),
        Command::Sample(args) => sample(args),
        Command::Export { geometry, out } => export(&geometry, &out),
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

fn exit_code(e: &FneError) -> u8 {
    match e {
        FneError::Io { .. }
        | FneError::Geometry { .. }
        | FneError::Setting { .. }
        | FneError::Inconsistent(_)
        | FneError::Infeasible(_)
        | FneError::Unbounded(_)
        | FneError::Resume { .. } => 2,
        _ => 1,
    }
}

fn generate(scene: Scene) -> fne::Result<()> {
    let (file, out) = match scene {
        Scene::Snooker { rows, out } => (fne::generate::snooker(rows)?, out),
        Scene::Hexagonal {
            lx,
            ly,
            angle,
            pressure,
            out,
        } => (fne::generate::hexagonal(lx, ly, angle, pressure)?, out),
        Scene::Tetrahedron { out } => (fne::generate::tetrahedral_frame()?, out),
        Scene::Fcc { n, pressure, six_rows, out } => (fne::generate::fcc(n, pressure, six_rows)?, out),
    };
    // Validate before writing: a generator must never write a file fne rejects.
    Packing::from_file(file.clone(), &out)?;
    let text = serde_json::to_string_pretty(&file).map_err(|e| FneError::Write {
        path: out.clone(),
        source: std::io::Error::other(e),
    })?;
    output::write_atomic(&out, text.as_bytes())?;
    eprintln!("wrote {} ({} particles)", out.display(), file.particles.len());
    Ok(())
}

fn info(path: &Path, json: bool) -> fne::Result<()> {
    let packing = Packing::load(path)?;
    let net = ForceNetwork::from_packing(&packing)?;
    let settings = SampleSettings {
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = pipeline::prepare(net, &settings)?;
    if json {
        let v = serde_json::json!({
            "scene": setup.network.name,
            "particles": setup.network.n_particles,
            "dimension": setup.network.dimension,
            "counts": setup.nullspace,
            "implicit_zeros": setup.implicit_zeros,
            "interior": setup.interior,
            "classes": setup.classes.names.iter().zip(&setup.classes.members).map(|(n, m)| serde_json::json!({"name": n, "forces": m.len()})).collect::<Vec<_>>(),
        });
        println!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return Ok(());
    }
    let ns = &setup.nullspace;
    println!("scene            {}", setup.network.name);
    println!("particles        {} (d = {})", setup.network.n_particles, setup.network.dimension);
    println!("forces           {}", ns.n_forces);
    println!(
        "equations        {} ({} balance, {} scale/stress {:?}, {} pinned)",
        ns.n_equations, ns.balance_rows, ns.scale_rows, setup.network.scale_names, ns.pinned_rows
    );
    println!("rank             {} (balance block {}), tolerance {:.2e}", ns.rank, ns.balance_rank, ns.rank_tol);
    println!("dimension        {} = forces - rank", ns.dimension);
    println!("basis            {:?} ({})", ns.basis, ns.basis_note);
    println!("residuals        |AV| {:.1e}, |Af0-b|/|b| {:.1e}", ns.residual_basis, ns.residual_particular);
    println!(
        "interior margin  t = {:.6e} (t/<f> = {:.4}), LP {}",
        setup.interior.margin, setup.interior.margin_relative, setup.interior.lp_status
    );
    if !setup.implicit_zeros.is_empty() {
        println!("implicit zeros   {:?} (zero in every solution; the face they leave is sampled)", setup.implicit_zeros);
    }
    for (n, m) in setup.classes.names.iter().zip(&setup.classes.members) {
        println!("class            {n}: {} forces", m.len());
    }
    Ok(())
}

fn export(path: &Path, out: &Path) -> fne::Result<()> {
    let packing = Packing::load(path)?;
    let net = ForceNetwork::from_packing(&packing)?;
    let e = fne::export::polytope(&net);
    let json = serde_json::to_vec(&e).map_err(|err| FneError::Write {
        path: out.to_path_buf(),
        source: std::io::Error::other(err),
    })?;
    output::write_atomic(out, &json)?;
    eprintln!("wrote {} ({} forces, {} equality rows)", out.display(), e.n_forces, e.n_eq);
    Ok(())
}

fn sample(args: SampleArgs) -> fne::Result<()> {
    let t0 = Instant::now();
    let (geometry, out, mut run, ck_hash) = match &args.resume {
        Some(dir) => {
            let ck = output::read_checkpoint(&dir.join("checkpoint.json"))?;
            (ck.geometry, dir.clone(), Some(ck.run), Some(ck.geometry_hash))
        }
        None => {
            let g = args
                .geometry
                .clone()
                .ok_or_else(|| FneError::setting("geometry", "give a packing file (or --resume DIR)"))?;
            let o = args.out.clone().ok_or_else(|| FneError::setting("out", "give an output directory with --out DIR"))?;
            (g, o, None, None)
        }
    };
    let bytes = std::fs::read(&geometry).map_err(|source| FneError::Io {
        path: geometry.clone(),
        source,
    })?;
    let hash = output::fnv1a_hex(&bytes);
    if let Some(h) = &ck_hash {
        if *h != hash {
            return Err(FneError::Resume {
                path: out.join("checkpoint.json"),
                problem: format!("{} has changed since the run started", geometry.display()),
            });
        }
    }
    let text = String::from_utf8(bytes).map_err(|_| FneError::geometry(&geometry, "file", "not UTF-8 text"))?;
    let packing = Packing::from_json_str(&text, &geometry)?;
    let net = ForceNetwork::from_packing(&packing)?;
    let settings = match &run {
        Some(r) => r.settings.clone(),
        None => SampleSettings {
            samples_per_chain: args.samples,
            chains: args.chains,
            seed: args.seed,
            burn_in_sweeps: args.burn_in,
            thin_sweeps: args.thin,
            moves: args.moves,
            n_bins: args.bins,
            n_batches: args.batches,
            basis: args.basis,
            ..Default::default()
        },
    };
    let setup = pipeline::prepare(net, &settings)?;
    let ck_path = out.join("checkpoint.json");
    if run.is_none() {
        if ck_path.exists() {
            return Err(FneError::setting(
                "out",
                format!("{} already holds a run (checkpoint.json); continue it with --resume {0}, or choose another --out", out.display()),
            ));
        }
        std::fs::create_dir_all(&out).map_err(|source| FneError::Write { path: out.clone(), source })?;
    }
    let run = run.get_or_insert_with(|| RunState::new(&setup, &settings));
    let geometry_abs = std::fs::canonicalize(&geometry).unwrap_or(geometry.clone());
    let save = |run: &RunState| -> fne::Result<()> {
        output::write_checkpoint(
            &ck_path,
            &Checkpoint {
                format: CHECKPOINT_FORMAT.into(),
                geometry: geometry_abs.clone(),
                geometry_hash: hash.clone(),
                run: run.clone(),
            },
        )
    };
    let total = settings.samples_per_chain;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} sampling [{bar:40}] {pos}/{len} samples per chain, eta {eta}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    let mut last_ck = Instant::now();
    // Seconds spent in burn-in and sampling (chains and recording; no checkpoint writes).
    let mut chain_seconds = 0.0;
    if !run.burned_in {
        bar.set_message("burn-in");
        let tb = Instant::now();
        run.burn_in(&setup)?;
        chain_seconds += tb.elapsed().as_secs_f64();
        save(run)?;
        last_ck = Instant::now();
    }
    let segment = (total / 100).max(1);
    bar.set_position(run.samples_done());
    while !run.is_complete() {
        let ta = Instant::now();
        run.advance(&setup, segment)?;
        chain_seconds += ta.elapsed().as_secs_f64();
        bar.set_position(run.samples_done());
        if last_ck.elapsed().as_secs_f64() >= args.checkpoint_secs {
            save(run)?;
            last_ck = Instant::now();
        }
    }
    save(run)?;
    bar.finish_and_clear();
    let res = run.results(&setup)?;
    let geometry_name = geometry.display().to_string();
    let summary = output::summary(&setup, &settings, &res, &geometry_name);
    let json = serde_json::to_vec_pretty(&summary).map_err(|e| FneError::Write {
        path: out.join("summary.json"),
        source: std::io::Error::other(e),
    })?;
    output::write_atomic(&out.join("histograms.csv"), &output::histograms_csv(&res)?)?;
    output::write_atomic(&out.join("summary.json"), &json)?;
    let timing = serde_json::json!({"setup_seconds": setup.setup_seconds, "chain_seconds_this_process": chain_seconds, "wall_seconds_this_process": t0.elapsed().as_secs_f64()});
    output::write_atomic(&out.join("timing.json"), timing.to_string().as_bytes())?;
    if !args.quiet {
        print_summary(&setup, &res, &summary.warnings, &out);
    }
    Ok(())
}

fn print_summary(setup: &pipeline::Setup, res: &pipeline::RunResults, warnings: &[String], out: &Path) {
    let ns = &setup.nullspace;
    println!(
        "{}: {} forces, {} equations (rank {}), dimension {}, interior margin t/<f> = {:.3}",
        setup.network.name, ns.n_forces, ns.n_equations, ns.rank, ns.dimension, setup.interior.margin_relative
    );
    println!("{:<16} {:>6} {:>12} {:>10} {:>12} {:>10} {:>8} {:>8}", "class", "forces", "<f>", "+-", "var", "f_max", "ESS", "R-hat");
    for c in &res.classes {
        println!(
            "{:<16} {:>6} {:>12.6} {:>10.2e} {:>12.6} {:>10.4} {:>8.0} {:>8.4}",
            c.name, c.n_forces, c.mean, c.mean_se, c.variance, c.f_max_seen, c.second_moment_diag.ess_bulk, c.second_moment_diag.rhat
        );
    }
    if let Some(s) = &res.slowest_force {
        println!("slowest force    #{} ESS {:.0}", s.force, s.ess);
    }
    for w in warnings {
        println!("warning: {w}");
    }
    println!("results in {}/ (histograms.csv, summary.json)", out.display());
}
