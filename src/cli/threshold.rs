//! `fne threshold`: exact biaxial failure thresholds and extremal networks.

use super::out::outln;
use clap::Args;
use fne::geometry::Packing;
use std::path::PathBuf;

#[derive(Args)]
pub(crate) struct ThresholdArgs {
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

pub(crate) fn run(args: ThresholdArgs) -> fne::Result<()> {
    use fne::studies::threshold as th;
    let packing = Packing::load(&args.geometry)?;
    let settings = th::ThresholdSettings::default();
    let out = match &args.out {
        Some(d) => Some(fne::io::outdir::OutputDir::create(
            d,
            fne::io::outdir::OutputKind::Threshold,
        )?),
        None => None,
    };
    let t = th::threshold(&packing, args.angle, &settings)?;
    let quiet = args.quiet;
    macro_rules! say {
        ($($a:tt)*) => {
            if !quiet {
                outln!($($a)*);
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
    if let Some(out) = &out {
        th::write_threshold_outputs(out, &args.geometry, &packing, &t, b.as_ref())?;
        say!(
            "results in {}/ (threshold.json, extremal-max.csv, extremal-min.csv)",
            out.path().display()
        );
    }
    Ok(())
}
