//! Rounding of thin polytopes near the biaxial failure threshold (`fne::sample::rounding`): the
//! rounded chain samples the same ensemble (exact face law at tau_c (1 - 1e-6); rounded vs
//! unrounded bin by bin within 0.3 of tau_c; wrong references rejected), it mixes faster by
//! the measured margin, and checkpoints / resume / thread counts keep the bytes.

mod common;

use fne::analysis::observe::ClassResult;
use fne::constraints::ForceNetwork;
use fne::error::FneError;
use fne::geometry::{Packing, PackingFile};
use fne::run::{self, BasisKind, RunResults, RunState, SampleSettings};
use fne::sample::rounding::Rounding;
use fne::sample::MoveKind;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The periodic `l x l` triangular lattice at pressure 1, stress axes at `angle` degrees,
/// anisotropy `tau`.
fn lattice_file(l: usize, angle: f64, tau: f64) -> PackingFile {
    fne::geometry::generate::hexagonal_with_anisotropy(l, l, angle, 1.0, tau).expect("lattice")
}

fn net_of(f: PackingFile) -> ForceNetwork {
    ForceNetwork::from_packing(&Packing::from_file(f, Path::new("generated")).expect("packing"))
        .expect("network")
}

fn settings(samples: u64, chains: usize, seed: u64, rounding: Rounding) -> SampleSettings {
    SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: samples,
        chains,
        seed,
        rounding,
        basis: BasisKind::Dense,
        ..Default::default()
    }
}

/// Largest |difference| / combined standard error over the bins of two histograms of the
/// same range (bins with fewer than `min_count` counts in either run skipped), and the
/// number of bins compared.
fn max_abs_z_between(a: &ClassResult, b: &ClassResult, min_count: u64) -> (f64, usize) {
    assert_eq!(a.bins.len(), b.bins.len());
    let mut worst: f64 = 0.0;
    let mut used = 0;
    for (x, y) in a.bins.iter().zip(&b.bins) {
        assert_eq!((x.lo, x.hi), (y.lo, y.hi), "histograms on different ranges");
        let se = (x.density_se.powi(2) + y.density_se.powi(2)).sqrt();
        if x.count < min_count || y.count < min_count || se.is_nan() || se <= 0.0 {
            continue;
        }
        worst = worst.max((x.density - y.density).abs() / se);
        used += 1;
    }
    (worst, used)
}

fn sample(net: &ForceNetwork, s: &SampleSettings) -> (run::Setup, RunResults) {
    let (setup, _, res) = run::sample(net.clone(), s).expect("sample");
    (setup, res)
}

#[test]
fn rounded_sliver_matches_the_exact_face_law() {
    // tau = tau_c (1 - 1e-6) at 0 degrees on the 4x4 lattice: the 60/120-degree bonds carry
    // O(1e-6) and each horizontal row r one common force F_r + O(1e-6), with sum_r F_r =
    // 4 sqrt 3 (tests/hard_cases.rs, at_tau_c_the_face_is_the_simplex_of_row_forces). The
    // cross-section of the sliver does not depend on F_r away from O(1e-6) of the face's
    // boundary, so F_r / sum ~ Beta(1, 3) up to O(1e-6), far below the sampling error.
    let net = net_of(lattice_file(4, 0.0, 1.0 - 1e-6));
    let total = 4.0 * 3f64.sqrt();
    let cdf = |k: i32| move |f: f64| 1.0 - (1.0 - (f / total).clamp(0.0, 1.0)).powi(k);
    let (setup, res) = sample(&net, &settings(20_000, 2, 7, Rounding::On));
    assert!(setup.rounding.applied && setup.rounding.affine_scaling);
    assert!(setup.implicit_zeros.is_empty());
    assert_eq!(setup.nullspace.dimension, 15);
    assert_eq!(setup.chain.moves, MoveKind::Isotropic);
    let bond = common::class(&res.classes, "bond0");
    let (z, used) = common::max_abs_z(bond, cdf(3), 50);
    assert!(
        used >= 20 && z < 5.0,
        "rounded: row forces vs Beta(1,3): max |z| {z:.2} over {used} bins"
    );
    let (zw, _) = common::max_abs_z(bond, cdf(4), 50);
    assert!(zw > 5.0, "wrong reference Beta(1,4) not rejected ({zw:.2})");
    eprintln!("Beta(1,3): max |z| {z:.2} over {used} bins; Beta(1,4): {zw:.2}");
    assert!(res.min_force_seen_relative >= -1e-12);
    assert!(
        res.final_residual < 1e-12,
        "residual {:e}",
        res.final_residual
    );

    // Unrounded, same seed and length: the chain has not mixed (what is true, pinned).
    let (_, off) = sample(&net, &settings(20_000, 2, 7, Rounding::Off));
    let rhat_off = off.classes[0].second_moment_diag.rhat;
    let rhat_on = res.classes[0].second_moment_diag.rhat;
    assert!(rhat_on < 1.01, "rounded R-hat {rhat_on}");
    assert!(rhat_off > 1.1, "unrounded R-hat {rhat_off}");
    eprintln!("R-hat of <f^2>: rounded {rhat_on:.4}, unrounded {rhat_off:.4}");
}

#[test]
fn rounded_and_unrounded_chains_agree_bin_by_bin() {
    // tau = 0.7 at 0 degrees (tau_c = 1), 4x4 lattice, coordinate moves thinned by 10 sweeps:
    // close enough to tau_c for rounding to matter (Dikin condition 64), far enough for the
    // unrounded chain to mix in a test's time. Common histogram range for a bin-by-bin check.
    let run = |tau: f64, rounding: Rounding| {
        let s = SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            moves: Some(MoveKind::Coordinate),
            thin_sweeps: 10,
            histogram_upper: Some(8.0),
            ..settings(20_000, 4, 11, rounding)
        };
        sample(&net_of(lattice_file(4, 0.0, tau)), &s)
    };
    let (son, on) = run(0.7, Rounding::On);
    let (soff, off) = run(0.7, Rounding::Off);
    assert!(son.rounding.applied && !soff.rounding.applied);
    let dikin = son.rounding.dikin_condition.expect("dikin");
    assert!(dikin > 10.0, "Dikin condition {dikin}");
    for r in [&on, &off] {
        assert!(r.classes[0].second_moment_diag.rhat < 1.01);
        for c in &r.classes {
            assert!(c.overflow == 0, "{}: f_max seen {}", c.name, c.f_max_seen);
        }
    }
    for name in ["all", "bond0"] {
        let (z, used) = max_abs_z_between(
            common::class(&on.classes, name),
            common::class(&off.classes, name),
            50,
        );
        assert!(
            used >= 10 && z < 5.0,
            "{name}: rounded vs unrounded max |z| {z:.2} over {used} bins"
        );
        eprintln!("{name}: rounded vs unrounded max |z| {z:.2} over {used} bins");
    }
    // The inclined bonds are small (few bins on this range): compare their means.
    for name in ["bond60", "bond120"] {
        let (a, b) = (
            common::class(&on.classes, name),
            common::class(&off.classes, name),
        );
        let z = (a.mean - b.mean).abs() / (a.mean_se.powi(2) + b.mean_se.powi(2)).sqrt();
        assert!(z < 5.0, "{name}: <f> {} vs {} (|z| {z:.2})", a.mean, b.mean);
    }
    // A slightly different ensemble (tau = 0.71) is told apart by the same comparison.
    let (_, wrong) = run(0.71, Rounding::On);
    let (zw, _) = max_abs_z_between(
        common::class(&wrong.classes, "all"),
        common::class(&off.classes, "all"),
        50,
    );
    assert!(zw > 5.0, "tau 0.71 vs 0.7 not rejected ({zw:.2})");
    eprintln!("tau 0.71 vs 0.7: max |z| {zw:.2}");
}

#[test]
fn rounding_raises_the_ess_near_tau_c() {
    // 6x6 lattice at tau_c (1 - 1e-3), 0 degrees, D = 35, coordinate moves, 2 chains x 10000
    // samples. Measured with seeds 1-5 (examples/rounding_bench.rs): slowest-force ESS
    // 2.6-3.9 -> 310-500 (80-190x), class <f^2> bulk ESS 2.6-3.5 -> 3000-4500 (850-1600x);
    // the margins asserted (30x, 300x) leave room below both.
    let net = net_of(lattice_file(6, 0.0, 1.0 - 1e-3));
    let (_, off) = sample(&net, &settings(10_000, 2, 5, Rounding::Off));
    let (setup, on) = sample(&net, &settings(10_000, 2, 5, Rounding::On));
    assert_eq!(setup.nullspace.dimension, 35);
    assert_eq!(setup.chain.moves, MoveKind::Coordinate);
    let ess = |r: &RunResults| r.slowest_force.as_ref().expect("slowest").ess;
    let m2 = |r: &RunResults| r.classes[0].second_moment_diag.ess_bulk;
    assert!(
        ess(&on) > 30.0 * ess(&off),
        "slowest-force ESS {} (rounded) vs {} (unrounded)",
        ess(&on),
        ess(&off)
    );
    assert!(
        m2(&on) > 300.0 * m2(&off),
        "<f^2> ESS {} (rounded) vs {} (unrounded)",
        m2(&on),
        m2(&off)
    );
    eprintln!(
        "slowest-force ESS {:.0} -> {:.0}, <f^2> ESS {:.1} -> {:.0}",
        ess(&off),
        ess(&on),
        m2(&off),
        m2(&on)
    );
    // The report: a sliver (Dikin condition ~1e7), pilot condition numbers before and after.
    let r = &setup.rounding;
    assert!(r.dikin_condition.expect("dikin") > 1e6);
    assert_eq!(r.pilot_sweeps, fne::sample::rounding::PILOT_SWEEPS);
    let (before, after) = (
        r.condition_before.expect("before"),
        r.condition_after.expect("after"),
    );
    assert!(after < before, "pilot condition {before} -> {after}");
    assert!(setup.rounding_seconds > 0.0 && setup.rounding_seconds <= setup.setup_seconds);
}

#[test]
fn auto_rounds_slivers_only_and_on_needs_the_dense_route() {
    let iso = net_of(lattice_file(4, 0.0, 0.0));
    let thin = net_of(lattice_file(4, 15.0, (1.0 / 3f64.sqrt()) * (1.0 - 1e-3)));
    let prep = |net: &ForceNetwork, r: Rounding, basis: BasisKind| {
        run::prepare(
            net.clone(),
            &SampleSettings {
                burn_in_rule: fne::run::BurnInRule::Fixed,
                basis,
                ..settings(100, 1, 1, r)
            },
        )
    };
    let s = prep(&iso, Rounding::Auto, BasisKind::Dense).expect("iso");
    assert!(!s.rounding.applied, "{}", s.rounding.note);
    assert!((s.rounding.dikin_condition.expect("dikin") - 1.0).abs() < 1e-9);
    assert!(
        s.rounding.conditions.is_empty(),
        "no pilot when not applied"
    );
    let s = prep(&thin, Rounding::Auto, BasisKind::Dense).expect("thin");
    assert!(s.rounding.applied, "{}", s.rounding.note);
    let s = prep(&thin, Rounding::Off, BasisKind::Dense).expect("off");
    assert!(!s.rounding.applied && s.rounding.dikin_condition.is_none());
    // The local route is not rounded: auto leaves it, on refuses.
    let s = prep(&thin, Rounding::Auto, BasisKind::Local).expect("local auto");
    assert!(!s.rounding.applied);
    match prep(&thin, Rounding::On, BasisKind::Local) {
        Err(FneError::Setting { name, .. }) => assert_eq!(name, "rounding"),
        other => panic!(
            "expected a setting error, got {:?}",
            other.map(|s| s.rounding)
        ),
    }
}

#[test]
fn resumed_rounded_run_equals_uninterrupted_run() {
    // Library level: stop after 1500 of 4000 samples, write a checkpoint (the chains' `a` are
    // in rounded coordinates), prepare the setup again from scratch, read it, continue.
    let net = net_of(lattice_file(4, 15.0, (1.0 / 3f64.sqrt()) * (1.0 - 1e-6)));
    let s = settings(4000, 2, 3, Rounding::On);
    let (setup, _, whole) = run::sample(net.clone(), &s).expect("whole");
    let mut run = RunState::new(&setup, &s);
    run.burn_in(&setup).expect("burn-in");
    run.advance(&setup, 1500).expect("advance");
    let d = common::scratch_dir("lib");
    let ck = d.join(fne::run::checkpoint::CHECKPOINT_FILE);
    let input = fne::run::checkpoint::Input {
        geometry: d.join("generated.json"),
        geometry_display: "generated.json".into(),
        geometry_hash: "0".into(),
    };
    fne::run::checkpoint::write(&ck, &input, &run).expect("write checkpoint");
    let again = run::prepare(net.clone(), &s).expect("prepare again");
    let cols = |st: &run::Setup| st.polytope.columns().expect("columns").vals.clone();
    assert_eq!(cols(&again), cols(&setup), "re-prepared directions differ");
    assert_eq!(again.rounding, setup.rounding);
    let mut resumed = fne::run::checkpoint::read(&ck)
        .expect("read checkpoint")
        .run;
    resumed.check_against(&again).expect("fits");
    // The unrounded setup does not fit the rounded coordinates.
    let plain = run::prepare(net.clone(), &settings(4000, 2, 3, Rounding::Off)).expect("off");
    assert!(
        resumed.check_against(&plain).is_err(),
        "unrounded setup accepted"
    );
    resumed.advance(&again, 4000).expect("advance");
    let a = serde_json::to_string(&resumed.results(&again).expect("results")).expect("json");
    let b = serde_json::to_string(&whole).expect("json");
    assert!(a == b, "the resumed run differs from the uninterrupted one");
    // A checkpoint written before the field existed reads as rounding off.
    let mut v = serde_json::to_value(&run).expect("json");
    v["settings"]
        .as_object_mut()
        .expect("settings")
        .remove("rounding");
    let old: RunState = serde_json::from_value(v).expect("old checkpoint");
    assert_eq!(old.settings.rounding, Rounding::Off);
    let _ = std::fs::remove_dir_all(&d);
}

fn fne() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fne"))
}

#[test]
fn cli_kill_and_resume_with_rounding_is_byte_identical() {
    // As tests/resume.rs, with --rounding on, on a sliver; plus the same run on one thread.
    let d = common::scratch_dir("kill");
    let geo = d.join("sliver.json");
    let file = lattice_file(4, 15.0, (1.0 / 3f64.sqrt()) * (1.0 - 1e-6));
    std::fs::write(&geo, serde_json::to_vec(&file).expect("json")).expect("write");
    let args = |out: &Path| -> Vec<std::ffi::OsString> {
        vec![
            "sample".into(),
            geo.clone().into(),
            "--out".into(),
            out.into(),
            "--samples".into(),
            "60000".into(),
            "--chains".into(),
            "2".into(),
            "--basis".into(),
            "dense".into(),
            "--rounding".into(),
            "on".into(),
            "--checkpoint-secs".into(),
            "0".into(),
            "--quiet".into(),
        ]
    };
    let (d1, d2, d3) = (d.join("D1"), d.join("D2"), d.join("D3"));
    let mut child = fne()
        .args(args(&d1))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let ck = d1.join(fne::run::checkpoint::CHECKPOINT_FILE);
    let progress = || -> Option<u64> {
        let p = fne::run::checkpoint::peek(&ck).ok()?;
        p.burned_in.then_some(p.samples_per_chain)
    };
    let t0 = Instant::now();
    let mut ended_early = None;
    while t0.elapsed() < Duration::from_secs(300) {
        if progress().is_some_and(|s| s > 0) {
            break;
        }
        if let Ok(Some(st)) = child.try_wait() {
            ended_early = Some(st);
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let _ = child.kill();
    let status = child.wait().expect("wait");
    assert!(
        ended_early.is_none(),
        "run ended before it could be killed; make it longer"
    );
    let killed = !status.success();
    assert!(killed, "the run was not interrupted");
    let at = progress().expect("checkpoint survives the kill");
    assert!(at < 60_000, "checkpoint at {at} samples");
    let o = fne()
        .arg("sample")
        .arg("--resume")
        .arg(&d1)
        .arg("--quiet")
        .output()
        .expect("resume");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = fne().args(args(&d2)).output().expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = fne()
        .args(args(&d3))
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "histograms.csv",
        "summary.json",
        fne::run::checkpoint::CHECKPOINT_FILE,
    ] {
        let b = std::fs::read(d2.join(f)).expect("uninterrupted");
        assert!(
            std::fs::read(d1.join(f)).expect("resumed") == b,
            "{f}: resumed (killed at {at} samples) differs"
        );
        assert!(
            std::fs::read(d3.join(f)).expect("one thread") == b,
            "{f}: one thread differs"
        );
    }
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d2.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(v["rounding"]["applied"], serde_json::json!(true));
    let t: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d2.join("timing.json")).expect("timing"))
            .expect("json");
    assert!(t["rounding_seconds"].as_f64().expect("rounding_seconds") > 0.0);
    let _ = std::fs::remove_dir_all(&d);
}
