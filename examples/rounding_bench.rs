//! Rounding measurements (docs/benchmarks.md, "Rounding"): for one scene, sample with the
//! dense route unrounded and with rounding variants, same seed, and print per variant the
//! pilot condition numbers, the rounding cost and the ESS per CPU-second of the slowest force
//! and of the class second moment (bulk ESS).
//!
//! `cargo run --release --example rounding_bench -- SCENE.json [SAMPLES [CHAINS [SEED [VARIANTS]]]]`
//! with VARIANTS a comma list of off, cov (covariance rounds only, the pilot in the
//! orthonormal basis first; up to 4 while the pilot's condition number is above 100),
//! affine (affine scaling at f0 only), meanK (affine at f0, then K times at the previous
//! pilot's mean forces), on (`--rounding on`: mean4), affcovN (affine at f0, then one
//! covariance round from pilots of N sweeps).
//! CPU seconds are the process's user + system time (/proc/self/stat), so they count every
//! thread; the machine may be loaded.

use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::run::{self, BasisKind, RunState, SampleSettings};
use fne::sample::rounding::{self, Rounding, RoundingParams};
use std::path::Path;

/// Process CPU seconds (user + system).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: rounding_bench SCENE.json [SAMPLES [CHAINS [SEED [VARIANTS]]]]");
        std::process::exit(2);
    };
    let num = |i: usize, d: u64| args.get(i).and_then(|x| x.parse().ok()).unwrap_or(d);
    let samples = num(2, 10_000);
    let chains = num(3, 4) as usize;
    let seed = num(4, 1);
    let variants = args.get(5).cloned().unwrap_or("off,cov,affine,on".into());
    let packing = Packing::load(Path::new(path)).expect("scene");
    let net = ForceNetwork::from_packing(&packing).expect("network");
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: samples,
        chains,
        seed,
        basis: BasisKind::Dense,
        ..Default::default()
    };
    let c0 = cpu_seconds();
    let base = run::prepare(net, &settings).expect("prepare");
    let setup_cpu = cpu_seconds() - c0;
    println!(
        "# {path}: {} forces, D = {}, margin/unit {:.3e}, moves {:?}, setup CPU {setup_cpu:.2} s, {chains} chains x {samples} samples, seed {seed}, Dikin condition {:.3e}",
        base.network.n_forces(),
        base.nullspace.dimension,
        base.interior.margin_relative,
        base.chain.moves,
        rounding::dikin_condition(&base.polytope).expect("dikin")
    );
    println!("variant | kappa pilots | rounding CPU s | chain CPU s | ESS slowest | ESS <f^2> bulk | ESS/CPU-s slowest | ESS/CPU-s <f^2> | R-hat <f^2>");
    for v in variants.split(',') {
        let params = match v {
            "off" => None,
            "cov" => Some(RoundingParams {
                affine_scaling: false,
                min_rounds: 1,
                max_rounds: 4,
                mean_scalings: 0,
                ..Default::default()
            }),
            "affine" => Some(RoundingParams {
                mean_scalings: 0,
                ..Default::default()
            }),
            "on" => Some(RoundingParams::default()),
            v if v.starts_with("mean") => Some(RoundingParams {
                mean_scalings: v[4..].parse().unwrap_or(1),
                ..Default::default()
            }),
            // affine scaling, then one covariance round from a pilot of N sweeps
            v if v.starts_with("affcov") => Some(RoundingParams {
                min_rounds: 1,
                max_rounds: 1,
                mean_scalings: 0,
                pilot_sweeps: v[6..].parse().expect("affcovN"),
                ..Default::default()
            }),
            other => panic!("unknown variant {other}"),
        };
        let mut setup = base.clone();
        let c1 = cpu_seconds();
        let mut kappas = String::from("-");
        if let Some(p) = params {
            let (poly, rep) =
                rounding::apply_with(base.polytope.clone(), Rounding::On, true, seed, &p)
                    .expect("rounding");
            setup.polytope = poly;
            kappas = rep
                .summary
                .conditions
                .iter()
                .map(|k| format!("{k:.2e}"))
                .collect::<Vec<_>>()
                .join(" > ");
        }
        let c2 = cpu_seconds();
        let mut run = RunState::new(&setup, &settings);
        run.burn_in(&setup).expect("burn-in");
        run.advance(&setup, samples).expect("advance");
        let c3 = cpu_seconds();
        let res = run.results(&setup).expect("results");
        let ess = res.slowest_force.as_ref().map_or(f64::NAN, |s| s.ess);
        let m2 = &res.classes[0].second_moment_diag;
        let chain = c3 - c2;
        println!(
            "{v} | {kappas} | {:.2} | {chain:.2} | {ess:.1} | {:.1} | {:.3e} | {:.3e} | {:.4}",
            c2 - c1,
            m2.ess_bulk,
            ess / chain,
            m2.ess_bulk / chain,
            m2.rhat
        );
    }
}
