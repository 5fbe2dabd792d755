//! fne as a library, end to end: sample a shipped packing, run it resumably in a directory
//! (checkpoint, resume, shards and their merge), find the exact biaxial failure thresholds
//! and scan the ensemble in the anisotropy.
//!
//! `cargo run --release --example quickstart` (about 10 s); it writes into a temporary
//! directory and removes it at the end.

use fne::studies::scan::{fixed_tau_points, Anisotropy, ScanSettings};
use fne::{DriverSettings, ForceNetwork, Packing, RunDriver, SampleSettings, ThresholdSettings};
use std::path::Path;

fn main() -> fne::Result<()> {
    // 1. One call: prepare (null space, interior point, polytope) and sample to completion.
    let snooker = Path::new("geometries/snooker-6.json");
    let packing = Packing::load(snooker)?;
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 5000,
        ..Default::default()
    };
    let (setup, _run, results) = fne::sample(ForceNetwork::from_packing(&packing)?, &settings)?;
    println!(
        "{}: {} forces, polytope dimension {}, route {:?}",
        setup.network.name,
        setup.nullspace.n_forces,
        setup.nullspace.dimension,
        setup.nullspace.basis()
    );
    for c in &results.classes {
        println!(
            "  {:<14} <f> = {:.5} ± {:.1e}   var = {:.5}   R-hat {:.4}",
            c.name, c.mean, c.mean_se, c.variance, c.second_moment_diag.rhat
        );
    }

    // 2. A resumable run in a directory: the driver checkpoints as it goes; a run that was
    //    interrupted continues with RunDriver::resume and gives the same bytes.
    let dir = std::env::temp_dir().join(format!("fne-quickstart-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let driver_settings = DriverSettings::default();
    let mut run = RunDriver::start(snooker, &dir.join("run"), &settings, None)?;
    let outcome = run.run_to_completion(&driver_settings, &mut ())?;
    println!(
        "run directory {}: {} warnings, checkpoint of {} bytes",
        run.dir.display(),
        outcome.warnings.len(),
        run.timing.checkpoint_bytes
    );
    // Resuming a complete run only rewrites its results (the first driver holds the
    // directory's lock until it is dropped).
    drop(run);
    RunDriver::resume(&dir.join("run"))?.run_to_completion(&driver_settings, &mut ())?;

    // 3. Shards: two halves of the chains, run anywhere, merged into the unsharded result.
    for i in 0..2 {
        let shard = dir.join(format!("shard-{i}"));
        RunDriver::start(snooker, &shard, &settings, Some((i, 2)))?
            .run_to_completion(&driver_settings, &mut ())?;
    }
    let merged = fne::merge(
        &dir.join("merged"),
        &[dir.join("shard-0"), dir.join("shard-1")],
    )?;
    let same = std::fs::read(dir.join("run/histograms.csv")).ok()
        == std::fs::read(dir.join("merged/histograms.csv")).ok();
    println!(
        "merged {} chains; histograms identical to the unsharded run: {same}",
        merged.run.chains.len()
    );

    // 4. Exact failure thresholds of the 16x16 triangular lattice at 15 degrees (two LPs).
    let lattice = Packing::load(Path::new("geometries/hexagonal-16x16.json"))?;
    let t = fne::threshold(&lattice, Some(15.0), &ThresholdSettings::default())?;
    println!(
        "hexagonal 16x16 at 15 deg: tau_min = {:+.9}, tau_max = {:+.9}",
        t.tau_min, t.tau_max
    );

    // 5. The ensemble at three anisotropies inside the feasible range, at fixed pressure
    //    (the stress axes of the packing file, here 0 degrees).
    let an = Anisotropy::of(&lattice)?;
    let (lo, hi) = an.range()?;
    println!("scan at the packing's own stress axes: feasible tau in [{lo:+.6}, {hi:+.6}]");
    let scan = ScanSettings {
        from: 0.5 * lo,
        to: 0.5 * hi,
        steps: 3,
        windows: 0,
        sample: SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            samples_per_chain: 500,
            chains: 2,
            ..Default::default()
        },
        ..Default::default()
    };
    for p in fixed_tau_points(&an, &lattice, &scan) {
        match p.classes.first() {
            Some(c) => println!(
                "  tau = {:+.4}: <f> = {:.5}, var(f) = {:.5}",
                p.tau, c.mean, c.variance
            ),
            None => println!("  tau = {:+.4}: {}", p.tau, p.error.unwrap_or_default()),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}
