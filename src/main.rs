//! The `fne` command line: parses, calls the library, prints. Exit status 2 for bad input or
//! an impossible target, 1 for other failures.

use clap::{Args, Parser, Subcommand};
use fne::run::checkpoint::{self, Checkpoint, Input, CHECKPOINT_FILE, LEGACY_CHECKPOINT_FILE};
use fne::constraints::ForceNetwork;
use fne::error::FneError;
use fne::geometry::Packing;
use fne::run::report;
use fne::run::{self, RunState, SampleSettings};
use fne::sample::MoveKind;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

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
    Generate {
        #[command(subcommand)]
        scene: Scene,
        /// Print nothing on success.
        #[arg(long, global = true)]
        quiet: bool,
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
    /// Biaxial scan at fixed pressure: the ensemble versus the anisotropy tau, and ln Omega(tau).
    Scan(ScanArgs),
    /// Combine the shards of one run (`fne sample --shard i/n`) into the unsharded result.
    Merge {
        /// Output directory of the merged result.
        #[arg(long)]
        out: PathBuf,
        /// The shards' output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        #[arg(long)]
        quiet: bool,
    },
    /// Exact biaxial failure thresholds tau_min, tau_max of a 2D packing (two LPs).
    Threshold(ThresholdArgs),
    /// Compare a packing's P(f/<f>) with random constraint matrices (Sec. 6.6.2).
    Random(RandomArgs),
    /// Write the repulsive force polytope (A_eq triplets, b_eq, f >= 0) as JSON for peer samplers.
    Export {
        geometry: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Also write the local wheel basis of null(A) (triplets, one dependent wheel dropped).
        #[arg(long)]
        basis_out: Option<PathBuf>,
    },
    /// SVG figures from fne's outputs.
    Plot {
        #[command(subcommand)]
        figure: PlotFigure,
        /// Print nothing on success.
        #[arg(long, global = true)]
        quiet: bool,
    },
}

#[derive(Subcommand)]
enum PlotFigure {
    /// P(f) per class with error bars (from a `fne sample` output directory).
    Pdf {
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Comma-separated classes (default: every class but "all").
        #[arg(long, value_delimiter = ',')]
        classes: Vec<String>,
        /// P(f/<f>) instead of P(f).
        #[arg(long)]
        scaled: bool,
        /// Logarithmic P axis.
        #[arg(long)]
        log: bool,
        /// Exact curves, comma-separated: snooker3-interparticle, snooker3-wall, boltzmann:N:X.
        #[arg(long, value_delimiter = ',')]
        exact: Vec<String>,
        #[arg(long, default_value = "")]
        title: String,
    },
    /// P(f) against f_max - f on log-log axes (Fig. 6.6 inset), f_max the exact LP maximum.
    Tail {
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_delimiter = ',')]
        classes: Vec<String>,
        /// Guide lines c (f_max - f)^P, comma-separated: P (every class) or CLASS=P, e.g.
        /// typeI=4,boundary=3; c is fitted in the window f_max - f < f_max/4.
        #[arg(long, value_delimiter = ',', default_value = "3,4")]
        guides: Vec<String>,
        #[arg(long, default_value = "")]
        title: String,
    },
    /// ln Omega against the anisotropy (from a `fne scan` output directory).
    Omega {
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "")]
        title: String,
    },
    /// A force network drawn on its 2D packing (line width proportional to force).
    Network {
        geometry: PathBuf,
        /// CSV with a `force` column (and optionally `contact`): e.g. extremal-max.csv of
        /// `fne threshold`, or last-sample.csv of `fne sample`.
        #[arg(long)]
        forces: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "")]
        title: String,
    },
}

#[derive(Args)]
struct ThresholdArgs {
    /// 2D packing file with a stress target (its pressure and shear are kept).
    geometry: PathBuf,
    /// Stress axes in degrees from the packing's x axis (default: the target's angle).
    #[arg(long)]
    angle: Option<f64>,
    /// Cross-check by bisection on tau with the max-min-force LP (to 1e-9).
    #[arg(long)]
    bisect: bool,
    /// Write threshold.json, extremal-max.csv and extremal-min.csv here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print nothing on success (the results are in --out).
    #[arg(long)]
    quiet: bool,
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
    /// Bond-diluted periodic triangular lattice of n x n disks (contacts touch exactly).
    Diluted {
        #[arg(long)]
        n: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Fraction of the 3 n^2 bonds removed, in [0, 1/3).
        #[arg(long)]
        dilution: f64,
        #[arg(long)]
        out: PathBuf,
    },
    /// Disordered jammed soft-disk packing in a periodic box (FIRE quench, rattlers removed).
    Jammed {
        /// Number of disks (at least 16).
        #[arg(long)]
        n: usize,
        /// Radius law: bidisperse (50:50, ratio 1.4), bidisperse:RATIO, uniform:P or
        /// lognormal:P (P = std/mean of the radii).
        #[arg(long, default_value = "bidisperse")]
        radii: String,
        /// Fixed packing fraction (one quench); default: the configuration's jamming point
        /// plus --dphi.
        #[arg(long, conflicts_with = "dphi")]
        phi: Option<f64>,
        /// Compression above the jamming point found by bisection (default 0.01).
        #[arg(long)]
        dphi: Option<f64>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Stress target (pressure 1): measured (the soft forces' anisotropy and shear),
        /// pressure (one row), isotropic (anisotropy 0, shear 0; may be infeasible).
        #[arg(long, value_enum, default_value = "measured")]
        stress: fne::geometry::generate::jammed::StressChoice,
        /// Also write the soft forces (contact,force; scaled to pressure 1) as CSV.
        #[arg(long)]
        forces_out: Option<PathBuf>,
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
struct ScanArgs {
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

#[derive(Args)]
struct RandomArgs {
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

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Generate { scene, quiet } => generate(scene, quiet),
        Command::Info { geometry, json } => info(&geometry, json),
        Command::Sample(args) => sample(args),
        Command::Merge { out, dirs, quiet } => merge(&out, &dirs, quiet),
        Command::Scan(args) => scan(args),
        Command::Threshold(args) => threshold(args),
        Command::Plot { figure, quiet } => plot(figure, quiet),
        Command::Random(args) => random(args),
        Command::Export {
            geometry,
            out,
            basis_out,
        } => export(&geometry, &out, basis_out.as_deref()),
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
        | FneError::Parse { .. }
        | FneError::Resume { .. } => 2,
        _ => 1,
    }
}

fn generate(scene: Scene, quiet: bool) -> fne::Result<()> {
    let mut extra: Option<(fne::geometry::generate::jammed::JammedPacking, Option<PathBuf>, f64)> = None;
    let (file, out) = match scene {
        Scene::Jammed {
            n,
            radii,
            phi,
            dphi,
            seed,
            stress,
            forces_out,
            out,
        } => {
            let t0 = Instant::now();
            let mut s = fne::geometry::generate::jammed::JammedSettings::new(n);
            s.radii = fne::geometry::generate::jammed::RadiusLaw::parse(&radii)?;
            s.density = match (phi, dphi) {
                (Some(p), _) => fne::geometry::generate::jammed::Density::Phi(p),
                (None, d) => fne::geometry::generate::jammed::Density::AboveJamming(d.unwrap_or(0.01)),
            };
            s.seed = seed;
            s.stress = stress;
            let j = fne::geometry::generate::jammed::jammed(&s)?;
            let file = j.file.clone();
            extra = Some((j, forces_out, t0.elapsed().as_secs_f64()));
            (file, out)
        }
        Scene::Snooker { rows, out } => (fne::geometry::generate::snooker(rows)?, out),
        Scene::Hexagonal {
            lx,
            ly,
            angle,
            pressure,
            out,
        } => (fne::geometry::generate::hexagonal(lx, ly, angle, pressure)?, out),
        Scene::Diluted {
            n,
            seed,
            dilution,
            out,
        } => (fne::geometry::generate::diluted::disordered(n, seed, dilution)?, out),
        Scene::Tetrahedron { out } => (fne::geometry::generate::tetrahedral_frame()?, out),
        Scene::Fcc {
            n,
            pressure,
            six_rows,
            out,
        } => (fne::geometry::generate::fcc(n, pressure, six_rows)?, out),
    };
    // Validate before writing: a generator must never write a file fne rejects.
    Packing::from_file(file.clone(), &out)?;
    let text = serde_json::to_string_pretty(&file).map_err(|e| FneError::Write {
        path: out.clone(),
        source: std::io::Error::other(e),
    })?;
    if let Some((j, Some(fpath), _)) = &extra {
        let mut csv = String::from("contact,force\n");
        for (k, f) in j.forces.iter().enumerate() {
            csv.push_str(&format!("{k},{f:e}\n"));
        }
        fne::io::write_atomic(fpath, csv.as_bytes())?;
    }
    fne::io::write_atomic(&out, text.as_bytes())?;
    if quiet {
        return Ok(());
    }
    if let Some((j, _, secs)) = &extra {
        let r = &j.report;
        let pj = r
            .phi_jamming
            .map(|p| format!(" (phi_J {p:.5})"))
            .unwrap_or_default();
        eprintln!(
            "jammed: N {}, phi {:.5}{pj}, rattlers {}, contacts {}, z {:.4}, z - 4(1 - 1/N') {:.4}, E/N {:.3e}, p {:.3e}, anisotropy {:.2e}, shear/p {:.2e}, residual {:.1e}, max overlap {:.2e}, {} FIRE steps in {} minimisations, {:.2} s",
            r.n,
            r.phi,
            r.rattlers,
            r.contacts,
            r.z,
            r.excess_z,
            r.energy_per_disk,
            r.soft_pressure,
            r.anisotropy,
            r.shear,
            r.residual,
            r.max_overlap,
            r.fire_steps,
            r.minimisations,
            secs
        );
    }
    eprintln!(
        "wrote {} ({} particles)",
        out.display(),
        file.particles.len()
    );
    Ok(())
}

fn info(path: &Path, json: bool) -> fne::Result<()> {
    let packing = Packing::load(path)?;
    let net = ForceNetwork::from_packing(&packing)?;
    let settings = SampleSettings {
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = run::prepare(net, &settings)?;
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
    println!(
        "particles        {} (d = {})",
        setup.network.n_particles, setup.network.dimension
    );
    println!("forces           {}", ns.n_forces);
    println!(
        "equations        {} ({} balance, {} scale/stress {:?}, {} pinned)",
        ns.n_equations, ns.balance_rows, ns.scale_rows, setup.network.scale_names, ns.pinned_rows
    );
    let how = match &ns.route {
        run::BasisRoute::Projected | run::BasisRoute::DenseFromProjector => {
            "from the pivots of the sparse Cholesky factor of A Aᵀ, no SVD".to_string()
        }
        run::BasisRoute::DenseSvd(f) if f.rank_tol > 0.0 => {
            format!("SVD, tolerance {:.2e}", f.rank_tol)
        }
        _ => "from the wheel-basis span check, no SVD".to_string(),
    };
    println!(
        "rank             {} (balance block {}), {how}",
        ns.rank, ns.balance_rank
    );
    println!("dimension        {} = forces - rank", ns.dimension);
    println!("basis            {:?} ({})", ns.basis(), ns.basis_note);
    if let fne::sample::DirectionSource::Projected(p) = &setup.polytope.source {
        println!(
            "projector        A Aᵀ formed, ordered and factored in {:.3} s",
            p.report.factor_seconds
        );
    }
    println!(
        "residuals        |AV| {:.1e}, |Af0-b|/|b| {:.1e}",
        ns.residual_basis, ns.residual_particular
    );
    println!(
        "interior margin  t = {:.6e} (t/<f> = {:.4}), LP {}",
        setup.interior.margin, setup.interior.margin_relative, setup.interior.lp_status
    );
    if !setup.implicit_zeros.is_empty() {
        println!(
            "implicit zeros   {:?} (zero in every solution; the face they leave is sampled)",
            setup.implicit_zeros
        );
    }
    for (n, m) in setup.classes.names.iter().zip(&setup.classes.members) {
        println!("class            {n}: {} forces", m.len());
    }
    Ok(())
}

fn export(path: &Path, out: &Path, basis_out: Option<&Path>) -> fne::Result<()> {
    let packing = Packing::load(path)?;
    let net = ForceNetwork::from_packing(&packing)?;
    if let Some(bp) = basis_out {
        let b = fne::export::wheel_basis(&net)?;
        let json = serde_json::to_vec(&b).map_err(|err| FneError::Write {
            path: bp.to_path_buf(),
            source: std::io::Error::other(err),
        })?;
        fne::io::write_atomic(bp, &json)?;
        eprintln!(
            "wrote {} ({} x {} wheel basis, {} non-zeros)",
            bp.display(),
            b.n_forces,
            b.n_directions,
            b.vals.len()
        );
    }
    let e = fne::export::polytope(&net);
    let json = serde_json::to_vec(&e).map_err(|err| FneError::Write {
        path: out.to_path_buf(),
        source: std::io::Error::other(err),
    })?;
    fne::io::write_atomic(out, &json)?;
    eprintln!(
        "wrote {} ({} forces, {} equality rows)",
        out.display(),
        e.n_forces,
        e.n_eq
    );
    Ok(())
}

fn sample(args: SampleArgs) -> fne::Result<()> {
    let t0 = Instant::now();
    let mut ck_read_seconds = 0.0;
    let (geometry, out, mut run, ck_hash, display) = match &args.resume {
        Some(dir) => {
            let ck = read_checkpoint_in(dir)?;
            ck_read_seconds = t0.elapsed().as_secs_f64();
            (
                ck.input.geometry,
                dir.clone(),
                Some(ck.run),
                Some(ck.input.geometry_hash),
                Some(ck.input.geometry_display),
            )
        }
        None => {
            let g = args.geometry.clone().ok_or_else(|| {
                FneError::setting("geometry", "give a packing file (or --resume DIR)")
            })?;
            let o = args.out.clone().ok_or_else(|| {
                FneError::setting("out", "give an output directory with --out DIR")
            })?;
            (g, o, None, None, None)
        }
    };
    let display = display.unwrap_or_else(|| geometry.display().to_string());
    let bytes = std::fs::read(&geometry).map_err(|source| FneError::Io {
        path: geometry.clone(),
        source,
    })?;
    let hash = fne::io::fnv1a_hex(&bytes);
    if let Some(h) = &ck_hash {
        if *h != hash {
            return Err(FneError::Resume {
                path: out.join(CHECKPOINT_FILE),
                problem: format!("{} has changed since the run started", geometry.display()),
            });
        }
    }
    let text = String::from_utf8(bytes)
        .map_err(|_| FneError::geometry(&geometry, "file", "not UTF-8 text"))?;
    let packing = Packing::from_json_str(&text, &geometry)?;
    let net = ForceNetwork::from_packing(&packing)?;
    let settings = match &run {
        Some(r) => r.settings.clone(),
        None => SampleSettings {
            samples_per_chain: args.samples.unwrap_or(if args.target_ess.is_some() {
                1000
            } else {
                10_000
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
        },
    };
    let setup = run::prepare(net, &settings)?;
    let ck_path = out.join(CHECKPOINT_FILE);
    if let Some(r) = &run {
        r.check_against(&setup)
            .map_err(|problem| FneError::Resume {
                path: ck_path.clone(),
                problem: problem.to_string(),
            })?;
    }
    if run.is_none() {
        for name in [CHECKPOINT_FILE, LEGACY_CHECKPOINT_FILE] {
            if out.join(name).exists() {
                return Err(FneError::setting(
                    "out",
                    format!("{} already holds a run ({name}); continue it with --resume {0}, or choose another --out", out.display()),
                ));
            }
        }
        std::fs::create_dir_all(&out).map_err(|source| FneError::Write {
            path: out.clone(),
            source,
        })?;
    }
    let run = match run.as_mut() {
        Some(r) => r,
        None => {
            let range = match args.shard {
                Some((i, n)) => run::shard_range(settings.chains, i, n)?,
                None => 0..settings.chains,
            };
            run.insert(RunState::new_shard(&setup, &settings, range))
        }
    };
    let geometry_abs = std::fs::canonicalize(&geometry).unwrap_or(geometry.clone());
    let input = Input {
        geometry: geometry_abs,
        geometry_display: display.clone(),
        geometry_hash: hash.clone(),
    };
    let mut ck_seconds = 0.0;
    let mut ck_writes = 0u32;
    let mut ck_bytes = 0u64;
    let mut save = |run: &RunState| -> fne::Result<()> {
        let t = Instant::now();
        ck_bytes = checkpoint::write(&ck_path, &input, run)?;
        ck_seconds += t.elapsed().as_secs_f64();
        ck_writes += 1;
        Ok(())
    };
    let total = match settings.target_ess {
        Some(_) => settings.max_samples_per_chain,
        None => settings.samples_per_chain,
    };
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(total);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} sampling [{bar:40}] {pos}/{len} samples per chain, eta {eta}",
            )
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
    bar.set_position(run.samples_done());
    while !run.is_complete() {
        let ta = Instant::now();
        let segment = (run.samples_done().max(settings.samples_per_chain) / 100).max(1);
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
    write_results(&setup, &settings, run, &out, &display, args.quiet)?;
    // Times live here, not in summary.json (which is byte-reproducible).
    let factor_seconds = match &setup.polytope.source {
        fne::sample::DirectionSource::Projected(p) => Some(p.report.factor_seconds),
        fne::sample::DirectionSource::Columns(_) => None,
    };
    let timing = serde_json::json!({"setup_seconds": setup.setup_seconds, "rounding_seconds": setup.rounding_seconds, "projector_factor_seconds": factor_seconds, "chain_seconds_this_process": chain_seconds, "checkpoint_seconds_this_process": ck_seconds, "checkpoints_written": ck_writes, "checkpoint_bytes": ck_bytes, "checkpoint_read_seconds": ck_read_seconds, "wall_seconds_this_process": t0.elapsed().as_secs_f64()});
    fne::io::write_atomic(&out.join("timing.json"), timing.to_string().as_bytes())
}

/// Write histograms.csv and summary.json for a complete run and print the summary.
fn write_results(
    setup: &run::Setup,
    settings: &SampleSettings,
    run: &RunState,
    out: &Path,
    geometry: &str,
    quiet: bool,
) -> fne::Result<()> {
    let res = run.results(setup)?;
    let mut summary = report::summary(setup, settings, &res, geometry);
    summary.chain_range = (run.first_chain, run.first_chain + run.chains.len());
    let json = serde_json::to_vec_pretty(&summary).map_err(|e| FneError::Write {
        path: out.join("summary.json"),
        source: std::io::Error::other(e),
    })?;
    fne::io::write_atomic(&out.join("histograms.csv"), &report::histograms_csv(&res)?)?;
    if let Some(c) = run.chains.first() {
        let mut s = String::from("contact,force\n");
        for (i, f) in c.f.iter().enumerate() {
            s.push_str(&format!("{i},{f:.12e}\n"));
        }
        fne::io::write_atomic(&out.join("last-sample.csv"), s.as_bytes())?;
    }
    fne::io::write_atomic(&out.join("summary.json"), &json)?;
    if !quiet {
        print_summary(setup, &res, &summary.warnings, out);
    }
    Ok(())
}

/// The checkpoint of a run directory; an old `checkpoint.json` alone gets a clear refusal.
fn read_checkpoint_in(dir: &Path) -> fne::Result<Checkpoint> {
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

fn merge(out: &Path, dirs: &[PathBuf], quiet: bool) -> fne::Result<()> {
    let mut parts = Vec::new();
    let mut geometry: Option<(PathBuf, String, String)> = None;
    for d in dirs {
        let ck = read_checkpoint_in(d)?;
        match &geometry {
            None => {
                geometry = Some((
                    ck.input.geometry.clone(),
                    ck.input.geometry_hash.clone(),
                    ck.input.geometry_display.clone(),
                ))
            }
            Some((_, h, _)) if *h != ck.input.geometry_hash => {
                return Err(FneError::Resume {
                    path: d.join(CHECKPOINT_FILE),
                    problem: "this shard was run on a different geometry file".into(),
                })
            }
            _ => {}
        }
        parts.push(ck.run);
    }
    let (gpath, ghash, gdisplay) =
        geometry.ok_or_else(|| FneError::setting("merge", "no shard directories given"))?;
    let bytes = std::fs::read(&gpath).map_err(|source| FneError::Io {
        path: gpath.clone(),
        source,
    })?;
    if fne::io::fnv1a_hex(&bytes) != ghash {
        return Err(FneError::Resume {
            path: gpath.clone(),
            problem: "the geometry file has changed since the shards were run".into(),
        });
    }
    let text = String::from_utf8(bytes)
        .map_err(|_| FneError::geometry(&gpath, "file", "not UTF-8 text"))?;
    let net = ForceNetwork::from_packing(&Packing::from_json_str(&text, &gpath)?)?;
    let merged = RunState::merge(parts)?;
    let settings = merged.settings.clone();
    let setup = run::prepare(net, &settings)?;
    std::fs::create_dir_all(out).map_err(|source| FneError::Write {
        path: out.to_path_buf(),
        source,
    })?;
    merged
        .check_against(&setup)
        .map_err(|problem| FneError::Resume {
            path: out.join(CHECKPOINT_FILE),
            problem: format!("the merged shards do not fit the geometry: {problem}"),
        })?;
    checkpoint::write(
        &out.join(CHECKPOINT_FILE),
        &Input {
            geometry: gpath.clone(),
            geometry_display: gdisplay.clone(),
            geometry_hash: ghash,
        },
        &merged,
    )?;
    write_results(&setup, &settings, &merged, out, &gdisplay, quiet)
}

fn scan(args: ScanArgs) -> fne::Result<()> {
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
        ..Default::default()
    };
    sample.validate()?;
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
    std::fs::create_dir_all(&args.out).map_err(|source| FneError::Write {
        path: args.out.clone(),
        source,
    })?;
    let mut csv = String::from("tau,class,mean,mean_se,variance,ess_second_moment,dimension,implicit_zeros,fabric_xx,fabric_yy,fabric_xy,f_cos2_over_f,error\n");
    for p in &points {
        if p.classes.is_empty() {
            csv.push_str(&format!(
                "{},,,,,,,,,,,,\"{}\"\n",
                p.tau,
                p.error.clone().unwrap_or_default().replace('"', "'")
            ));
        }
        for c in &p.classes {
            csv.push_str(&format!(
                "{},{},{:.10e},{:.3e},{:.10e},{:.1},{},{},{:.10e},{:.10e},{:.10e},{:.10e},\n",
                p.tau,
                c.name,
                c.mean,
                c.mean_se,
                c.variance,
                c.ess_second_moment,
                p.dimension,
                p.implicit_zeros,
                p.fabric[0],
                p.fabric[1],
                p.fabric[2],
                p.f_cos2_over_f
            ));
        }
    }
    fne::io::write_atomic(&args.out.join("scan.csv"), csv.as_bytes())?;
    if let Some(c) = &curve {
        let mut o = String::from("tau_lo,tau_hi,ln_omega,ln_omega_se,count\n");
        for g in 0..c.ln_omega.len() {
            o.push_str(&format!(
                "{:.8},{:.8},{:.6e},{:.3e},{}\n",
                c.tau_lo[g], c.tau_hi[g], c.ln_omega[g], c.ln_omega_se[g], c.counts[g]
            ));
        }
        fne::io::write_atomic(&args.out.join("omega.csv"), o.as_bytes())?;
        let mut o = String::from(
            "window,lo,hi,first_bin,bins,samples,narrowed,attempts,shared_bins,\
             shared_counts_previous,shared_counts\n",
        );
        for (w, x) in c.windows.iter().enumerate() {
            o.push_str(&format!(
                "{w},{:.8},{:.8},{},{},{},{},{},{},{},{}\n",
                x.lo,
                x.hi,
                x.first_bin,
                x.bins,
                x.samples,
                x.narrowed,
                x.attempts,
                x.shared_bins,
                x.shared_counts_previous,
                x.shared_counts
            ));
        }
        fne::io::write_atomic(&args.out.join("windows.csv"), o.as_bytes())?;
    }
    let json = serde_json::json!({
        "geometry": args.geometry.display().to_string(),
        "tau_min": tmin, "tau_max": tmax,
        "settings": settings,
        "points": points,
        "omega": curve,
    });
    fne::io::write_atomic(
        &args.out.join("scan.json"),
        serde_json::to_string_pretty(&json)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    if !args.quiet {
        println!("exact anisotropy range: tau_min = {tmin:.9}, tau_max = {tmax:.9}");
        println!(
            "{:>10} {:>6} {:>12} {:>12} {:>10}",
            "tau", "dim", "<f>", "var(f)", "<f cos2>/<f>"
        );
        for p in &points {
            match p.classes.first() {
                Some(c) => println!(
                    "{:>10.5} {:>6} {:>12.6} {:>12.6} {:>10.5}",
                    p.tau, p.dimension, c.mean, c.variance, p.f_cos2_over_f
                ),
                None => println!("{:>10.5}  {}", p.tau, p.error.clone().unwrap_or_default()),
            }
        }
        if let Some(c) = &curve {
            let narrowed: Vec<&fne::studies::scan::ScanWindow> =
                c.windows.iter().filter(|x| x.narrowed).collect();
            print!(
                "ln Omega: {} umbrella windows ({} nominal), {} narrowed",
                c.windows.len(),
                args.windows,
                narrowed.len()
            );
            match narrowed.iter().min_by_key(|x| x.bins) {
                Some(x) => println!(
                    " (narrowest: {} bins, tau in [{:.5}, {:.5}])",
                    x.bins, x.lo, x.hi
                ),
                None => println!(),
            }
        }
        println!(
            "results in {}/ (scan.csv, omega.csv, windows.csv, scan.json)",
            args.out.display()
        );
    }
    Ok(())
}

fn plot(figure: PlotFigure, quiet: bool) -> fne::Result<()> {
    use fne::plot::figures;
    let out = match figure {
        PlotFigure::Pdf {
            dir,
            out,
            classes,
            scaled,
            log,
            exact,
            title,
        } => {
            let h = figures::read_histograms(&dir.join("histograms.csv"))?;
            let fig = figures::pdf_figure(
                &h,
                &figures::PdfOptions {
                    classes,
                    scaled,
                    log_y: log,
                    exact,
                    title,
                },
            )?;
            figures::save(&fig, &out)?;
            out
        }
        PlotFigure::Tail {
            dir,
            out,
            classes,
            guides,
            title,
        } => {
            let h = figures::read_histograms(&dir.join("histograms.csv"))?;
            let summary_path = dir.join("summary.json");
            let text = std::fs::read_to_string(&summary_path).map_err(|source| FneError::Io {
                path: summary_path.clone(),
                source,
            })?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| FneError::geometry(&summary_path, "file", e.to_string()))?;
            let all = v["results"]["classes"]
                .as_array()
                .cloned()
                .unwrap_or_default();
            let names: Vec<String> = if classes.is_empty() {
                all.iter()
                    .filter_map(|c| c["name"].as_str().map(String::from))
                    .filter(|n| n != "all")
                    .collect()
            } else {
                classes
            };
            let mut with_max = Vec::new();
            for n in names {
                let c = all
                    .iter()
                    .find(|c| c["name"] == n.as_str())
                    .ok_or_else(|| FneError::setting("classes", format!("no class '{n}'")))?;
                let m = c["f_max_exact"].as_f64().ok_or_else(|| {
                    FneError::setting(
                        "classes",
                        format!(
                            "class '{n}' has no exact f_max (computed for scenes up to 400 forces)"
                        ),
                    )
                })?;
                with_max.push((n, m));
            }
            let guides = guides
                .iter()
                .map(|g| figures::Guide::parse(g))
                .collect::<fne::Result<Vec<_>>>()?;
            figures::save(&figures::tail_figure(&h, &with_max, &guides, &title)?, &out)?;
            out
        }
        PlotFigure::Omega { dir, out, title } => {
            figures::save(
                &figures::omega_figure(&dir.join("omega.csv"), &title)?,
                &out,
            )?;
            out
        }
        PlotFigure::Network {
            geometry,
            forces,
            out,
            title,
        } => {
            let p = Packing::load(&geometry)?;
            let f = figures::read_forces(&forces)?;
            let title = if title.is_empty() {
                let file = forces.file_name().map(|n| n.to_string_lossy().into_owned());
                format!("{}: {}", p.name, file.unwrap_or_default())
            } else {
                title
            };
            figures::save_network(&figures::network_picture(&p, &f, &title)?, &out)?;
            out
        }
    };
    if !quiet {
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}

fn print_summary(
    setup: &run::Setup,
    res: &run::RunResults,
    warnings: &[String],
    out: &Path,
) {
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

fn threshold(args: ThresholdArgs) -> fne::Result<()> {
    use fne::studies::threshold as th;
    let packing = Packing::load(&args.geometry)?;
    let settings = th::ThresholdSettings::default();
    let t = th::threshold(&packing, args.angle, &settings)?;
    let quiet = args.quiet;
    macro_rules! say {
        ($($a:tt)*) => {
            if !quiet {
                println!($($a)*);
            }
        };
    }
    let b = if args.bisect {
        Some(th::bisect(&packing, args.angle, &settings)?)
    } else {
        None
    };
    say!(
        "{}: {} forces, {} particles, angle {} deg, pressure {}, shear {}",
        t.scene,
        t.n_forces,
        t.n_particles,
        t.angle_deg,
        t.pressure,
        t.shear
            .map(|s| s.to_string())
            .unwrap_or_else(|| "free".into())
    );
    for (name, e) in [("tau_max", &t.max), ("tau_min", &t.min)] {
        say!(
            "{name} = {:+.10} (face centre)  LP {} ({} iterations, primal res {:.1e}, dual res {:.1e}), |Af-b|/unit {:.1e}, min f/unit {:.1e}, {} loaded forces",
            e.tau_centre, e.lp.status, e.lp.iterations, e.lp.primal_residual, e.lp.dual_residual, e.equality_residual, e.min_force_relative, e.n_loaded
        );
        match (&e.vertex, &e.vertex_error) {
            (Some(v), None) => say!(
                "  vertex: tau = {:+.15}, {} loaded forces, reduced system of rank {}, |Af-b|/unit {:.1e}, optimal face of dimension {}",
                v.value, v.n_loaded, v.rank_support, v.equality_residual, v.optimal_face_dimension
            ),
            (_, Some(why)) => say!("  no vertex: {why}"),
            (None, None) => {}
        }
    }
    if let Some(b) = &b {
        say!(
            "bisection: tau_max in [{:+.10}, {:+.10}], tau_min in [{:+.10}, {:+.10}] ({} margin LPs); differences from the LP {:.1e}, {:.1e}",
            b.tau_max_bracket[0],
            b.tau_max_bracket[1],
            b.tau_min_bracket[0],
            b.tau_min_bracket[1],
            b.lps,
            b.tau_max - t.tau_max,
            b.tau_min - t.tau_min
        );
    }
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out).map_err(|source| FneError::Write {
            path: out.clone(),
            source,
        })?;
        let v = serde_json::json!({
            "fne_version": env!("CARGO_PKG_VERSION"),
            "geometry": args.geometry.display().to_string(),
            "threshold": t,
            "bisection": b,
        });
        let json = serde_json::to_vec_pretty(&v).map_err(|e| FneError::Write {
            path: out.join("threshold.json"),
            source: std::io::Error::other(e),
        })?;
        fne::io::write_atomic(
            &out.join("extremal-max.csv"),
            &th::extremal_csv(&packing, &t.max, t.force_unit)?,
        )?;
        fne::io::write_atomic(
            &out.join("extremal-min.csv"),
            &th::extremal_csv(&packing, &t.min, t.force_unit)?,
        )?;
        fne::io::write_atomic(&out.join("threshold.json"), &json)?;
        say!(
            "results in {}/ (threshold.json, extremal-max.csv, extremal-min.csv)",
            out.display()
        );
    }
    Ok(())
}

fn random(args: RandomArgs) -> fne::Result<()> {
    use fne::studies::random::{self, RandomSettings, Template, XBinning};
    let t0 = Instant::now();
    let packing = Packing::load(&args.like)?;
    let template = Template::new(packing)?;
    let settings = RandomSettings {
        sample: SampleSettings {
            samples_per_chain: args.samples,
            chains: args.chains,
            burn_in_sweeps: args.burn_in,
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
    std::fs::create_dir_all(&args.out).map_err(|source| FneError::Write {
        path: args.out.clone(),
        source,
    })?;
    let specs = random::ensembles(&args.kind, &args.entries, args.stress_rows);
    let mut results = Vec::new();
    let mut timing = Vec::new();
    for spec in &specs {
        let ts = Instant::now();
        if !args.quiet {
            eprintln!(
                "{}: {} realizations ...",
                spec.label(),
                settings.realizations
            );
        }
        results.push(random::run_ensemble(&template, spec, &settings)?);
        timing.push(
            serde_json::json!({"ensemble": spec.label(), "seconds": ts.elapsed().as_secs_f64()}),
        );
    }
    let comparisons: Vec<random::Comparison> = results
        .iter()
        .map(|r| random::compare(&results[0], r, &settings))
        .collect();
    let table = serde_json::json!({
        "fne_version": env!("CARGO_PKG_VERSION"),
        "like": args.like.display().to_string(),
        "scene": template.network.name,
        "n_forces": template.n_forces(),
        "balance_rows": template.network.balance.n_rows(),
        "balance_rank": template.balance_rank,
        "scale_rows": template.network.scale_names,
        "settings": settings,
        "comparisons": comparisons,
    });
    let json = serde_json::to_vec_pretty(&table).map_err(|e| FneError::Write {
        path: args.out.join("comparison.json"),
        source: std::io::Error::other(e),
    })?;
    fne::io::write_atomic(
        &args.out.join("histograms.csv"),
        &random::histograms_csv(&results, &settings.binning)?,
    )?;
    fne::io::write_atomic(
        &args.out.join("realizations.csv"),
        &random::realizations_csv(&results)?,
    )?;
    fne::io::write_atomic(&args.out.join("comparison.json"), &json)?;
    let tj = serde_json::json!({"ensembles": timing, "wall_seconds": t0.elapsed().as_secs_f64()});
    fne::io::write_atomic(&args.out.join("timing.json"), tj.to_string().as_bytes())?;
    if !args.quiet {
        print_random_table(&comparisons);
        println!(
            "results in {}/ (comparison.json, histograms.csv, realizations.csv)",
            args.out.display()
        );
    }
    Ok(())
}

fn print_random_table(cs: &[fne::studies::random::Comparison]) {
    let pm = |e: Option<fne::studies::random::Estimate>| {
        e.map_or("-".to_string(), |e| format!("{:.3}({:.3})", e.value, e.se))
    };
    println!(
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
        println!(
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
}
