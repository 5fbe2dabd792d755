//! `fne yield`: the yield surface τ_c(θ) over all loading angles, the Mohr–Coulomb friction
//! angle, and its mean and spread over an ensemble of packings.

use clap::{Args, ValueEnum};
use fne::error::FneError;
use fne::geometry::Packing;
use fne::studies::yield_surface as ys;
use std::path::PathBuf;
use std::time::Instant;

/// Which shear the thresholds keep in the loading axes.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum ShearArg {
    /// sigma_12 = 0 in the loading axes (principal axes at theta): the yield surface.
    Zero,
    /// The target's own shear (fixed in the loading axes, or free without one): what
    /// `fne threshold --angle theta` computes for the same file.
    Target,
}

#[derive(Args)]
pub(crate) struct YieldArgs {
    /// 2D packing file(s) with a stress target (only the pressure is kept); more than one
    /// file is an ensemble.
    geometry: Vec<PathBuf>,
    /// Loading angles FROM:TO:STEP in degrees from the packing's x axis (TO included).
    #[arg(long, default_value = "0:180:1")]
    angles: String,
    /// Generated ensemble, e.g. "jammed --n 256 --seed 1..20 [--radii bidisperse]" or
    /// "diluted --n 16 --dilution 0.1 --seed 1..20" (instead of files).
    #[arg(long, conflicts_with = "geometry")]
    ensemble: Option<String>,
    /// Shear in the loading axes (one packing only; ensembles use zero).
    #[arg(long, value_enum, default_value = "zero")]
    shear: ShearArg,
    /// A segment of the polygon is an edge when no support point lies farther beyond it.
    #[arg(long, default_value_t = ys::DEFAULT_EDGE_TOL)]
    edge_tol: f64,
    /// Resolve the whole polygon (every vertex), not only what the angles and the extremes
    /// need.
    #[arg(long)]
    full: bool,
    /// Write yield.csv, polygon.csv, extremal-*.csv, summary.json (ensemble: ensemble.csv,
    /// yield-mean.csv, summary.json) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print nothing on success (the results are in --out).
    #[arg(long)]
    quiet: bool,
}

pub(crate) fn run(args: YieldArgs) -> fne::Result<()> {
    let range = ys::AngleRange::parse(&args.angles)?;
    let angles = range.angles();
    let settings = ys::YieldSettings {
        edge_tol: args.edge_tol,
        ..Default::default()
    };
    settings.validate()?;
    let _out = match &args.out {
        Some(o) => Some(fne::io::outdir::OutputDir::create(
            o,
            fne::io::outdir::OutputKind::Yield,
        )?),
        None => None,
    };
    let quiet = args.quiet;
    macro_rules! say {
        ($($a:tt)*) => {
            if !quiet {
                super::out::outln!($($a)*);
            }
        };
    }
    let t0 = Instant::now();
    let spec_text = args.ensemble.clone();
    let spec = match (&args.ensemble, args.geometry.len()) {
        (Some(s), _) => Some(ys::EnsembleSpec::parse(s)?),
        (None, 0) => {
            return Err(FneError::setting(
                "geometry",
                "give a packing file, several files, or --ensemble SPEC",
            ))
        }
        (None, 1) => None,
        (None, _) => Some(ys::EnsembleSpec::Files(args.geometry.clone())),
    };
    if let Some(spec) = spec {
        if matches!(args.shear, ShearArg::Target) {
            return Err(FneError::setting(
                "--shear",
                "an ensemble uses --shear zero (the friction angle)",
            ));
        }
        // progress per packing goes to stderr (best effort: a closed terminal cannot fail it)
        let e = ys::ensemble_yield(&spec, &angles, &settings, |k, m| {
            if quiet {
                return;
            }
            super::out::note!(
                "[{}/{}] {}: N {}, {} LPs, {} vertices, phi mean {:.4} deg (min {:.4}, max {:.4}), anisotropy {:.4}, fabric {:.4}",
                k + 1,
                spec.len(),
                m.label,
                m.n_particles,
                m.n_lps,
                m.n_vertices,
                m.phi_plus.mean,
                m.phi_plus.min,
                m.phi_plus.max,
                m.anisotropy,
                m.fabric.anisotropy
            );
        })?;
        let s = &e.summary;
        say!(
            "ensemble of {} ({} excluded: no repulsive network at isotropic stress or at any stress, or the generator failed): phi mean over theta {:.4} +- {:.4} deg (std {:.4}), min {:.4} +- {:.4}, max {:.4} +- {:.4}; surface anisotropy {:.4} +- {:.4}; {:.2} s",
            s.k,
            s.excluded.len(),
            s.phi_mean_deg.mean,
            s.phi_mean_deg.se,
            s.phi_mean_deg.std,
            s.phi_min_deg.mean,
            s.phi_min_deg.se,
            s.phi_max_deg.mean,
            s.phi_max_deg.se,
            s.anisotropy.mean,
            s.anisotropy.se,
            t0.elapsed().as_secs_f64()
        );
        if let Some(out) = &args.out {
            let label = spec_text.unwrap_or_else(|| {
                args.geometry
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(" ")
            });
            ys::write_ensemble_outputs(out, &label, &e)?;
            say!(
                "results in {}/ (ensemble.csv, yield-mean.csv, summary.json)",
                out.display()
            );
        }
        return Ok(());
    }
    let path = &args.geometry[0];
    let packing = Packing::load(path)?;
    let shear = match args.shear {
        ShearArg::Zero => ys::SectionShear::Zero,
        ShearArg::Target => match ys::target_shear(&packing)? {
            Some(s) => ys::SectionShear::Fixed(s),
            None => ys::SectionShear::Free,
        },
    };
    let need = if args.full {
        ys::Need::Full
    } else {
        ys::Need::Angles {
            angles: angles.clone(),
            shear,
        }
    };
    let surface = ys::yield_surface(&packing, &need, &settings)?;
    let rows = surface.rows(&angles, shear);
    let secs = t0.elapsed().as_secs_f64();
    let (pp, pm) = ys::phi_stats(&rows);
    say!(
        "{}: {} forces, {} particles, pressure {}; {} support LPs in {} rounds ({} segments settled without an LP), polygon of {} vertices (max edge excess {:.1e}{}); {} angles",
        surface.scene,
        surface.n_forces,
        surface.n_particles,
        surface.pressure,
        surface.support.len(),
        surface.rounds,
        surface.settled_by_depth,
        surface.hull.len(),
        surface.max_edge_excess,
        if surface.full {
            String::new()
        } else {
            format!(
                ", resolved where needed; largest unresolved depth {:.1e}",
                surface.max_unresolved_depth
            )
        },
        rows.len()
    );
    if let (Some(pp), Some(pm)) = (pp, pm) {
        say!(
            "phi+ over theta: min {:.6} max {:.6} mean {:.6} deg; phi-: min {:.6} max {:.6} mean {:.6} deg",
            pp.min, pp.max, pp.mean, pm.min, pm.max, pm.mean
        );
    }
    if let Some(ex) = &surface.extremes {
        say!(
            "weakest theta {:.4} deg: tau_c {:.12} (phi {:.6} deg); strongest theta {:.4} deg: tau_c {:.12} (phi {:.6} deg); anisotropy {:.6}, two-fold harmonic {:.6} at {:.3} deg; fabric {:.6} at {:.3} deg",
            ex.weakest_deg, ex.tau_c_min, ex.phi_min_deg, ex.strongest_deg, ex.tau_c_max, ex.phi_max_deg, ex.anisotropy, ex.harmonic2, ex.harmonic2_deg, surface.fabric.anisotropy, surface.fabric.angle_deg
        );
    } else {
        say!("the isotropic load is not strictly inside the yield surface (no friction angle)");
    }
    say!("time {secs:.3} s");
    if let Some(out) = &args.out {
        let names = ys::write_yield_outputs(out, path, &packing, &surface, &rows, shear)?;
        say!("results in {}/ ({})", out.display(), names.join(", "));
    }
    Ok(())
}
