//! One point of the patch-layout scan (docs/patches.md, "Jammed 4096: reference and scan"):
//! `fne sample SCENE --basis patches --chains CHAINS --burn-in BURN --samples SAMPLES --seed SEED`
//! with the patch radius, stride and coverage threshold set (no CLI flags for them), into
//! OUT (summary.json, timing.json as `fne sample`; numerics.patches is in its settings).
//! `cargo run --release --example patch_scan -- SCENE OUT RADIUS STRIDE COVERAGE BURN SAMPLES SEED [CHAINS]`
//! (BURN: a number of sweeps, or `auto`; CHAINS: default 1). With FNE_SCAN_TRACE=SPEC set,
//! also trace.npy/trace.json as `fne sample --trace SPEC` (every draw's class moments). Prints one JSON line: the layout, the basis
//! sizes, setup and chain CPU seconds of this process (user + system, /proc/self/stat:
//! Linux; run it with RAYON_NUM_THREADS=1) and the run's ESS.
use fne::nullspace::patches::PatchSettings;
use fne::run::driver::{DriverSettings, RunDriver};
use fne::run::{BasisKind, BasisRoute, BurnInRule, SampleSettings};
use std::path::Path;

/// CPU seconds (user + system) of this process so far, from /proc/self/stat (clock ticks of
/// 1/100 s); NaN where that file cannot be read.
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // the fields after the command name (which may hold spaces) in parentheses
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<&str> = rest.split_whitespace().collect();
    // utime and stime are fields 14 and 15 of the line, 12th and 13th after the name
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok());
    match (tick(11), tick(12)) {
        (Some(u), Some(s)) => (u + s) / 100.0,
        _ => f64::NAN,
    }
}

fn main() -> fne::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 9 && a.len() != 10 {
        eprintln!("usage: patch_scan SCENE OUT RADIUS STRIDE COVERAGE BURN SAMPLES SEED [CHAINS]");
        std::process::exit(2);
    }
    let num = |i: usize, what: &str| -> fne::Result<f64> {
        a[i].parse::<f64>()
            .map_err(|_| fne::error::FneError::setting(what, format!("not a number: {}", a[i])))
    };
    let mut s = SampleSettings::sample_defaults();
    s.basis = BasisKind::Patches;
    s.chains = if a.len() == 10 {
        num(9, "chains")? as usize
    } else {
        1
    };
    s.samples_per_chain = num(7, "samples")? as u64;
    s.seed = num(8, "seed")? as u64;
    if a[6] == "auto" {
        s.burn_in_rule = BurnInRule::Auto {
            max_sweeps: fne::run::DEFAULT_MAX_BURN_IN_SWEEPS,
        };
    } else {
        s.burn_in_rule = BurnInRule::Fixed;
        s.burn_in_sweeps = num(6, "burn-in")? as u64;
    }
    s.numerics.patches = PatchSettings {
        radius: num(3, "radius")? as usize,
        stride: num(4, "stride")? as usize,
        min_coverage: num(5, "coverage")?,
        // the session-10 scan ran without the localised complement; FNE_SCAN_COMPLEMENT
        // sets its radius (0: dense complement)
        complement_radius: std::env::var("FNE_SCAN_COMPLEMENT")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(0),
    };
    let t = cpu_s();
    let mut driver = RunDriver::start(Path::new(&a[1]), Path::new(&a[2]), &s, None)?;
    let setup_s = cpu_s() - t;
    let (cols, rank, complement) = match &driver.setup.nullspace.route {
        BasisRoute::Mixed {
            wheels,
            wheel_rank,
            complement,
            ..
        } => (*wheels, *wheel_rank, *complement),
        _ => (0, 0, 0),
    };
    let t = cpu_s();
    let trace = match std::env::var("FNE_SCAN_TRACE") {
        Ok(spec) => Some(fne::run::trace::TraceRecorder::new(
            &driver.setup,
            &fne::run::trace::TraceSpec::parse(&spec)?,
            driver.run.first_chain,
            driver.run.chains.len(),
        )?),
        Err(_) => None,
    };
    let out = driver.run_to_completion_traced(
        &DriverSettings {
            checkpoint_secs: 1e9,
        },
        &mut (),
        trace.as_ref(),
    )?;
    if let Some(t) = &trace {
        t.write(&driver.dir)?;
    }
    let chain_s = cpu_s() - t;
    let r = &out.results;
    let classes: Vec<String> = r
        .classes
        .iter()
        .map(|c| {
            format!(
                "\"{}\": [{:.1}, {:.1}]",
                c.name, c.mean_diag.ess_bulk, c.second_moment_diag.ess_bulk
            )
        })
        .collect();
    println!(
        "{{\"radius\": {}, \"stride\": {}, \"min_coverage\": {}, \"columns\": {cols}, \"rank\": {rank}, \"complement\": {complement}, \"setup_s\": {setup_s:.2}, \"chain_s\": {chain_s:.2}, \"chains\": {}, \"burn_in_sweeps\": {}, \"burn_in_cap\": {}, \"ess_bulk_mean_m2\": {{{}}}, \"slowest_force_ess\": {:.1}}}",
        s.numerics.patches.radius,
        s.numerics.patches.stride,
        s.numerics.patches.min_coverage,
        s.chains,
        r.burn_in.sweeps,
        r.burn_in.reached_cap,
        classes.join(", "),
        r.slowest_force.as_ref().map_or(-1.0, |f| f.ess)
    );
    Ok(())
}
