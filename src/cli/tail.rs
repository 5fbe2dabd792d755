//! `fne tail`: the deep tail of P(f) of one force class by umbrella sampling on one force.

use clap::{Args, ValueEnum};
use fne::constraints::ForceNetwork;
use fne::error::FneError;
use fne::geometry::Packing;
use fne::run::{self, SampleSettings};
use fne::studies::tail::{self as tl, TailSettings};
use std::path::PathBuf;

/// An on/off setting.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub(crate) enum Switch {
    On,
    Off,
}

#[derive(Args)]
pub(crate) struct TailArgs {
    /// Packing file.
    geometry: PathBuf,
    /// Output directory (tail.csv, summary.json).
    #[arg(long)]
    out: PathBuf,
    /// Force class whose tail is sampled (a class of the packing: all, interparticle, a label).
    #[arg(long, default_value = "all")]
    class: String,
    /// Place windows until the density P(f/<f>) falls below this, in (0, 1).
    #[arg(long, default_value_t = tl::DEFAULT_DOWN_TO)]
    down_to: f64,
    /// The tail at this anisotropy tau (2D stress target; pressure kept) instead of the
    /// packing's own target.
    #[arg(long, allow_hyphen_values = true)]
    anisotropy: Option<f64>,
    /// Forces of the class sampled, each with its own windows (1: the class is symmetric,
    /// e.g. a lattice; use several for disordered packings).
    #[arg(long, default_value_t = tl::DEFAULT_FORCES)]
    forces: usize,
    /// Recorded samples per chain in every window.
    #[arg(long, default_value_t = tl::DEFAULT_SAMPLES)]
    samples: u64,
    #[arg(long, default_value_t = 4)]
    chains: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Burn-in sweeps of every window.
    #[arg(long, default_value_t = tl::DEFAULT_BURN_IN)]
    burn_in: u64,
    /// Sweeps between recorded samples.
    #[arg(long, default_value_t = 1)]
    thin: u64,
    /// Worker threads (default: rayon's, one per core). The output does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Target fall of ln P across one window.
    #[arg(long, default_value_t = tl::DEFAULT_DROP)]
    drop: f64,
    /// Samples of a window above the next window's lower wall, as a fraction.
    #[arg(long, default_value_t = tl::DEFAULT_SHARED_FRACTION)]
    shared_fraction: f64,
    /// on (the default; `--lineages` alone means on): chain c of every window starts from
    /// chain c's states of the window below, so that the chains form independent lineages
    /// through the ladder, and the reported errors of alpha and c are their spread. off: the
    /// starts are pooled over all chains (before session 9) and the fit model's errors are
    /// reported.
    #[arg(long, value_enum, default_value = "on", num_args = 0..=1, default_missing_value = "on")]
    lineages: Switch,
    /// Output bins per window.
    #[arg(long, default_value_t = tl::DEFAULT_BINS_PER_WINDOW)]
    bins_per_window: usize,
    /// Most windows per force.
    #[arg(long, default_value_t = tl::DEFAULT_MAX_WINDOWS)]
    max_windows: usize,
    /// The fit of ln(-ln P) against ln(f/<f>) uses bins with P at most this ...
    #[arg(long, default_value_t = tl::DEFAULT_FIT_P_MAX)]
    fit_p_max: f64,
    /// ... and at least this (default: every deeper bin).
    #[arg(long)]
    fit_p_min: Option<f64>,
    /// Null-space route (as for `fne sample`).
    #[arg(long, value_enum, default_value = "auto")]
    basis: run::BasisKind,
    /// Patch route (--basis patches): radius of a patch in contact hops [default: 8].
    #[arg(long)]
    patch_radius: Option<usize>,
    /// Patch route (--basis patches): seeds more than this many hops apart [default: 4].
    #[arg(long)]
    patch_stride: Option<usize>,
    /// Patch route (--basis patches): radius in contact hops of the regions that localise
    /// the dense complement; 0 keeps it dense [default: 12].
    #[arg(long)]
    complement_radius: Option<usize>,
    #[arg(long)]
    quiet: bool,
}

/// The network to sample: the packing's own, or at anisotropy `tau` (2D stress targets).
fn network(packing: &Packing, tau: Option<f64>) -> fne::Result<ForceNetwork> {
    let Some(tau) = tau else {
        return ForceNetwork::from_packing(packing);
    };
    if packing.dimension != 2 {
        return Err(FneError::setting(
            "anisotropy",
            format!(
                "{} is a {}D packing: --anisotropy needs a 2D packing with a stress target \
                 (pressure, anisotropy and shear rows); in 3D the tail is taken at the \
                 packing's own target",
                packing.name, packing.dimension
            ),
        ));
    }
    if !tau.is_finite() || tau.abs() >= 1.0 {
        return Err(FneError::setting(
            "anisotropy",
            format!("must lie in (-1, 1), got {tau}"),
        ));
    }
    Ok(fne::studies::scan::Anisotropy::of(packing)?.at(tau))
}

pub(crate) fn run(args: TailArgs) -> fne::Result<()> {
    if let Some(t) = args.threads {
        if t == 0 {
            return Err(FneError::setting("threads", "must be at least 1"));
        }
        // a pool that already exists (library use) keeps its size
        let _ = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global();
    }
    let settings = TailSettings {
        class: args.class.clone(),
        forces: args.forces,
        down_to: args.down_to,
        drop: args.drop,
        shared_fraction: args.shared_fraction,
        bins_per_window: args.bins_per_window,
        max_windows: args.max_windows,
        fit_p_max: args.fit_p_max,
        fit_p_min: args.fit_p_min,
        lineages: args.lineages == Switch::On,
        sample: SampleSettings {
            samples_per_chain: args.samples,
            chains: args.chains,
            seed: args.seed,
            burn_in_sweeps: args.burn_in,
            burn_in_rule: fne::run::BurnInRule::Fixed,
            thin_sweeps: args.thin,
            basis: args.basis,
            numerics: super::sample::patch_numerics(
                args.basis,
                super::sample::PatchFlags {
                    radius: args.patch_radius,
                    stride: args.patch_stride,
                    complement_radius: args.complement_radius,
                },
                Default::default(),
            )?,
            ..Default::default()
        },
        ..TailSettings::default()
    };
    settings.validate()?;
    let packing = Packing::load(&args.geometry)?;
    let net = network(&packing, args.anisotropy)?;
    let _out = fne::io::outdir::OutputDir::create(&args.out, fne::io::outdir::OutputKind::Tail)?;
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new_spinner()
    };
    bar.set_message(format!(
        "umbrella windows on class '{}' down to P = {:e}",
        args.class, args.down_to
    ));
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let r = tl::tail(net, &settings)?;
    bar.finish_and_clear();
    let scene = serde_json::json!({
        "packing": packing.name,
        "dimension": packing.dimension,
        "anisotropy": args.anisotropy,
    });
    let written = tl::write_tail_outputs(&args.out, &args.geometry, scene, &settings, &r)?;
    if !args.quiet {
        super::out::outln!(
            "class '{}' ({} forces), <f> = {:.6}: {}",
            r.class,
            r.class_size,
            r.mean_force,
            if r.from_symmetry {
                "one force stands for the class (symmetric)"
            } else {
                "several forces sampled (class not taken as symmetric)"
            }
        );
        if let Some(k) = r.symmetry.as_ref().filter(|k| !k.passed) {
            super::out::outln!(
                "warning: class '{}' does not look symmetric: in the free window force {} \
                 against force {} gives z = {:.1} (<f - class mean>), {:.1} (<f_a - f_b>), {:.1} \
                 (<f_a^2 - f_b^2>), beyond {}; sample several forces with --forces",
                r.class,
                k.forces[0],
                k.forces[1],
                k.z_mean_vs_class,
                k.z_mean,
                k.z_second_moment,
                tl::SYMMETRY_Z_LIMIT
            );
        }
        for c in &r.curves {
            let depth = c.depth_ln_p / std::f64::consts::LN_10;
            print!(
                "force {}: {} windows, P(f/<f>) down to 1e{depth:.1} at f/<f> = {:.3}{}",
                c.force,
                c.windows.len(),
                c.depth_x,
                if c.reached {
                    ""
                } else if c.end_point {
                    " (end point f_max reached)"
                } else {
                    " (window budget used: not reached)"
                }
            );
            match &c.fit {
                Some(f) => {
                    let scaled = if f.chi2_per_dof > 1.0 {
                        format!(" (scaled by chi2/dof: ± {:.4})", f.alpha_se_scaled)
                    } else {
                        String::new()
                    };
                    let (source, model) = match f.errors {
                        tl::TailErrors::Lineages => (
                            format!(
                                "errors from the spread of {} lineages",
                                settings.sample.chains
                            ),
                            format!(
                                "; fit model: ± {:.4}, ± {:.4}{scaled}",
                                f.alpha_se_model, f.c_se_model
                            ),
                        ),
                        tl::TailErrors::FitModel => (
                            if settings.lineages {
                                "a lineage broke: errors of the fit model".to_string()
                            } else {
                                "errors of the fit model".to_string()
                            },
                            scaled,
                        ),
                    };
                    super::out::outln!(
                        "; fit P ~ exp(-c x^alpha) over P in [{:.1e}, {:.1e}]: alpha = {:.4} ± \
                         {:.4}, c = {:.4} ± {:.4} ({source}), chi2/dof {:.2}{model}",
                        f.p_min,
                        f.p_max,
                        f.alpha,
                        f.alpha_se,
                        f.c,
                        f.c_se,
                        f.chi2_per_dof,
                    )
                }
                None => super::out::outln!("; no fit (too few bins in the fit range)"),
            }
        }
        super::out::outln!(
            "results in {}/ ({}), {:.1} s",
            args.out.display(),
            written.join(", "),
            r.seconds
        );
    }
    Ok(())
}
