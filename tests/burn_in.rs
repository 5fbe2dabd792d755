//! The automatic burn-in (`--burn-in auto`, the default of `fne sample`): it removes the bias a
//! fixed 200-sweep burn-in leaves on a scene with a long transient; it is the same however the
//! burn-in is cut into checkpointed steps (in the library, and by SIGKILL and `--resume`); it
//! states its record in summary.json; a shard burns in a fixed number; bad combinations of
//! flags are refused.

mod common;

use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::run::checkpoint::{read, write, Input};
use fne::run::{prepare, BurnInRule, RunState, SampleSettings};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn fne() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fne"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn run(c: &mut Command) -> Output {
    c.output().expect("run fne")
}

/// `fne sample GEOMETRY --quiet --out OUT EXTRA...`, which must succeed: its summary.json.
fn sample_ok(geometry: &str, out: &Path, extra: &[&str]) -> serde_json::Value {
    let o = run(fne()
        .args(["sample", geometry, "--quiet", "--out"])
        .arg(out)
        .args(extra));
    assert!(
        o.status.success(),
        "{extra:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    summary(out)
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary is JSON")
}

/// The automatic burn-in cut into its smallest steps, each from a binary checkpoint round trip
/// (as after a kill and `--resume`), ends in the same state as one uninterrupted burn-in.
#[test]
fn automatic_burn_in_does_not_depend_on_where_it_is_checkpointed() {
    let settings = SampleSettings {
        samples_per_chain: 50,
        chains: 3,
        seed: 11,
        ..Default::default()
    };
    assert!(matches!(settings.burn_in_rule, BurnInRule::Auto { .. }));
    burn_in_cut_into_checkpointed_steps_equals_the_whole(settings);
}

/// The fixed burn-in, cut the same way, too.
#[test]
fn fixed_burn_in_does_not_depend_on_where_it_is_checkpointed() {
    burn_in_cut_into_checkpointed_steps_equals_the_whole(SampleSettings {
        samples_per_chain: 50,
        chains: 3,
        seed: 11,
        burn_in_sweeps: 501,
        burn_in_rule: BurnInRule::Fixed,
        ..Default::default()
    });
}

fn burn_in_cut_into_checkpointed_steps_equals_the_whole(settings: SampleSettings) {
    let path = common::shipped("hexagonal-16x16.json");
    let net = ForceNetwork::from_packing(&Packing::load(&path).expect("load")).expect("net");
    let setup = prepare(net, &settings).expect("prepare");
    let mut whole = RunState::new(&setup, &settings);
    whole.burn_in(&setup).expect("burn in");
    let record = whole.burn_in_record.clone().expect("a burn-in record");
    let auto = matches!(settings.burn_in_rule, BurnInRule::Auto { .. });
    assert!(
        !auto || record.sweeps > settings.burn_in_sweeps,
        "the lattice is expected to need more than the minimum (test premise)"
    );

    let d = common::scratch_dir("burn-in-steps");
    let f = d.join("checkpoint.bin");
    let input = Input {
        geometry: path.clone(),
        geometry_display: "hexagonal-16x16".into(),
        geometry_hash: "0".into(),
    };
    let mut cut = RunState::new(&setup, &settings);
    let mut steps = 0;
    while !cut.burned_in {
        write(&f, &input, &cut).expect("write checkpoint");
        cut = read(&f).expect("read checkpoint").run;
        cut.check_against(&setup)
            .expect("checkpoint fits the setup");
        // odd steps, so that step ends fall inside windows and batches
        cut.burn_in_step(&setup, 37).expect("burn-in step");
        steps += 1;
    }
    assert!(
        !auto
            || whole
                .burn_in_record
                .as_ref()
                .is_some_and(|r| r.checks.len() >= 3),
        "the burn-in closed fewer than 3 windows (test premise)"
    );
    assert!(
        steps > 10,
        "only {steps} steps: the test did not cut the burn-in"
    );
    assert!(
        cut == whole,
        "the burn-in differs when cut into {steps} checkpointed steps"
    );
    whole.advance(&setup, 50).expect("advance");
    cut.advance(&setup, 50).expect("advance");
    assert_eq!(
        serde_json::to_string(&whole.results(&setup).expect("results")).expect("json"),
        serde_json::to_string(&cut.results(&setup).expect("results")).expect("json")
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// `fne sample` SIGKILLed inside its automatic burn-in and resumed gives the bytes of an
/// uninterrupted run.
#[test]
fn run_killed_inside_the_automatic_burn_in_resumes_to_the_same_bytes() {
    kill_inside_burn_in_and_compare("burn-in-kill", &["--max-burn-in", "6400"]);
}

/// The same for a shard's long fixed burn-in (checkpointed every eighth of it).
#[test]
fn shard_killed_inside_a_fixed_burn_in_resumes_to_the_same_bytes() {
    kill_inside_burn_in_and_compare(
        "burn-in-kill-fixed",
        &["--burn-in", "3000", "--shard", "1/2"],
    );
}

/// SIGKILL `fne sample` on the diluted lattice with `extra` after its checkpoint has been
/// rewritten 6 times inside the burn-in, resume it, compare with an uninterrupted run.
fn kill_inside_burn_in_and_compare(tag: &str, extra: &[&str]) {
    let d = common::scratch_dir(tag);
    let (d1, d2) = (d.join("D1"), d.join("D2"));
    let args = |out: &Path| -> Vec<std::ffi::OsString> {
        let mut v: Vec<std::ffi::OsString> = vec![
            "sample".into(),
            "geometries/diluted-16x16.json".into(),
            "--samples".into(),
            "300".into(),
            "--seed".into(),
            "5".into(),
            "--checkpoint-secs".into(),
            "0".into(),
            "--quiet".into(),
            "--out".into(),
            out.into(),
        ];
        v.extend(extra.iter().map(|a| a.into()));
        v
    };
    let mut child = fne()
        .args(args(&d1))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let ck = d1.join("checkpoint.bin");
    let t0 = Instant::now();
    // kill after the checkpoint has been rewritten a few times inside the burn-in (past the
    // first windows, so that their moments are in the checkpoint)
    let mut rewrites = 0;
    let mut last = None;
    while t0.elapsed() < Duration::from_secs(120) && rewrites < 6 {
        if let Ok(p) = fne::run::checkpoint::peek(&ck) {
            assert!(
                !p.burned_in,
                "the burn-in ended before the kill; make it longer"
            );
            let stamp = std::fs::metadata(&ck).and_then(|m| m.modified()).ok();
            if stamp != last {
                rewrites += 1;
                last = stamp;
            }
        }
        if let Ok(Some(st)) = child.try_wait() {
            panic!("run ended ({st}) before it could be killed");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().expect("SIGKILL");
    let st = child.wait().expect("wait");
    assert!(!st.success(), "the run finished before the kill");
    let p = fne::run::checkpoint::peek(&ck).expect("checkpoint survives the kill");
    assert!(!p.burned_in, "the kill was not inside the burn-in");
    assert!(
        !d1.join("summary.json").exists(),
        "killed run wrote results"
    );

    let o = run(fne().arg("sample").arg("--resume").arg(&d1).arg("--quiet"));
    assert!(
        o.status.success(),
        "resume: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = run(fne().args(args(&d2)));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "histograms.csv",
        "summary.json",
        "checkpoint.bin",
        "last-sample.csv",
    ] {
        let a = std::fs::read(d1.join(f)).expect("resumed output");
        let b = std::fs::read(d2.join(f)).expect("uninterrupted output");
        assert!(
            a == b,
            "{f} differs between the resumed and the uninterrupted run"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// summary.json states the rule, the sweeps and every window check; a run that reaches
/// `--max-burn-in` warns; a fixed `--burn-in N` records no checks.
#[test]
fn summary_states_the_burn_in_rule_its_sweeps_and_a_cap_warning() {
    let d = common::scratch_dir("burn-in-summary");
    let auto = d.join("auto");
    let s = sample_ok(
        "geometries/hexagonal-16x16.json",
        &auto,
        &["--samples", "200"],
    );
    let b = &s["results"]["burn_in"];
    assert_eq!(b["rule"], "auto");
    let sweeps = b["sweeps"].as_u64().expect("sweeps");
    let checks = b["checks"].as_array().expect("checks");
    assert_eq!(
        checks.last().expect("a check")["end_sweep"].as_u64(),
        Some(sweeps)
    );
    assert_eq!(checks.last().expect("a check")["pass"], true);
    assert!(checks[..checks.len() - 1]
        .iter()
        .all(|c| c["pass"] == false));
    assert_eq!(b["reached_cap"], false);
    assert!((200..=51_200).contains(&sweeps));

    // a cap below what the lattice needs: the run goes on, with a warning
    let capped = d.join("capped");
    let s = sample_ok(
        "geometries/hexagonal-16x16.json",
        &capped,
        &["--samples", "200", "--max-burn-in", "300"],
    );
    assert_eq!(s["results"]["burn_in"]["reached_cap"], true);
    assert_eq!(s["results"]["burn_in"]["sweeps"], 300);
    let warnings = s["warnings"].to_string();
    assert!(
        warnings.contains("--max-burn-in 300"),
        "no cap warning in {warnings}"
    );

    let fixed = d.join("fixed");
    let s = sample_ok(
        "geometries/hexagonal-16x16.json",
        &fixed,
        &["--samples", "200", "--burn-in", "50"],
    );
    assert_eq!(s["results"]["burn_in"]["rule"], "fixed");
    assert_eq!(s["results"]["burn_in"]["sweeps"], 50);
    assert_eq!(
        s["results"]["burn_in"]["checks"].as_array().map(Vec::len),
        Some(0)
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A shard burns in a fixed count; `--burn-in auto --shard`, `--max-burn-in` with a fixed
/// count, and a changed `--burn-in` on `--resume` are refused with exit 2 and no output.
#[test]
fn shards_use_a_fixed_burn_in_and_bad_burn_in_flags_are_refused() {
    let d = common::scratch_dir("burn-in-flags");
    let shard = sample_ok(
        "geometries/snooker-6.json",
        &d.join("shard"),
        &["--samples", "100", "--shard", "0/2"],
    );
    assert_eq!(shard["results"]["burn_in"]["rule"], "fixed");
    assert_eq!(shard["results"]["burn_in"]["sweeps"], 200);
    // a fixed count below the automatic rule's minimum is fine
    let short = sample_ok(
        "geometries/snooker-6.json",
        &d.join("short"),
        &["--samples", "100", "--burn-in", "10"],
    );
    assert_eq!(short["results"]["burn_in"]["sweeps"], 10);

    let cases: [(&[&str], &str); 3] = [
        (&["--shard", "0/2", "--burn-in", "auto"], "burn-in"),
        (&["--shard", "0/2", "--max-burn-in", "1000"], "max-burn-in"),
        (
            &["--burn-in", "100", "--max-burn-in", "1000"],
            "max-burn-in",
        ),
    ];
    for (i, (extra, named)) in cases.iter().enumerate() {
        let out = d.join(format!("bad-{i}"));
        let o = run(fne()
            .args(["sample", "geometries/snooker-6.json", "--samples", "100"])
            .args(*extra)
            .arg("--out")
            .arg(&out));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(err.contains(&format!("'{named}'")), "{extra:?}: {err}");
        assert!(!out.exists(), "{extra:?} left output");
    }

    let auto = d.join("auto");
    sample_ok("geometries/snooker-6.json", &auto, &["--samples", "100"]);
    let before = std::fs::read(auto.join("summary.json")).expect("summary");
    for extra in [["--burn-in", "300"], ["--max-burn-in", "999"]] {
        let o = run(fne()
            .args(["sample", "--resume"])
            .arg(&auto)
            .args(extra)
            .arg("--quiet"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(
            err.contains(&format!("'{}'", &extra[0][2..])),
            "{extra:?}: {err}"
        );
    }
    assert_eq!(
        std::fs::read(auto.join("summary.json")).expect("summary"),
        before
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Pooled <f^2> of class "all" on the hexagonal 64x64 lattice from 4 chains x 2000 samples: the
/// mean, its standard error (sd of the per-sample class value over the square root of the
/// bulk ESS across chains), the bulk ESS, the split R-hat, and the burn-in sweeps run.
fn hex_second_moment(
    l: usize,
    coarse_levels: usize,
    rule: BurnInRule,
    burn_in: u64,
    chains: usize,
    samples: u64,
    seed: u64,
) -> (f64, f64, f64, f64, u64) {
    use fne::geometry::generate;
    use fne::run::BasisKind;
    let file = generate::hexagonal_with_anisotropy(l, l, 0.0, 1.0, 0.0).expect("lattice");
    let p = Packing::from_file(file, Path::new("hex64")).expect("packing");
    let net = ForceNetwork::from_packing(&p).expect("net");
    let settings = SampleSettings {
        samples_per_chain: samples,
        chains,
        seed,
        burn_in_sweeps: burn_in,
        burn_in_rule: rule,
        basis: BasisKind::Local,
        coarse_levels,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = prepare(net, &settings).expect("prepare");
    let mut state = RunState::new(&setup, &settings);
    state.burn_in(&setup).expect("burn in");
    let sweeps = state.burn_in_record.as_ref().map_or(burn_in, |r| r.sweeps);
    state
        .advance(&setup, settings.samples_per_chain)
        .expect("advance");
    let traces: Vec<&[f64]> = state
        .observations
        .iter()
        .map(|o| o.trace_m2[0].0.as_slice())
        .collect();
    let (mean, se, ess, rhat) = common::pooled_trace_stats(&traces);
    (mean, se, ess, rhat, sweeps)
}

/// On the hexagonal 32x32 lattice with wheel moves only, long wavelengths relax in ~ℓ⁴ sweeps
/// from the uniform start (docs/theory.md), where <f²> is lowest: a fixed 200-sweep burn-in
/// leaves <f²> low, and must be rejected against a reference from the coarse-level route; the
/// automatic rule must see the transient, run longer, and agree with the reference within 5σ
/// (it reduces the bias; it does not remove it: its runs sit ~1-3σ low, see below).
/// Over seeds 23, 33, 43, 53 (reference 21, 31, 41, 51) the fixed burn-in gave z = −7.6, −5.5,
/// −10.4, −3.6 and the automatic one (its F test, session 11) z = +1.6, −1.6, −2.2, −3.0, each
/// at the cap of 51200 sweeps (docs/formats.md, "Automatic burn-in").
#[test]
fn automatic_burn_in_reduces_the_start_bias_that_a_fixed_burn_in_leaves_to_within_5_sigma() {
    let z = |a: (f64, f64, f64, f64, u64), b: (f64, f64, f64, f64, u64)| {
        (a.0 - b.0) / (a.1.powi(2) + b.1.powi(2)).sqrt()
    };
    let reference = hex_second_moment(32, 8, BurnInRule::Fixed, 4000, 4, 8000, 21);
    let fixed = hex_second_moment(32, 0, BurnInRule::Fixed, 200, 8, 2000, 23);
    let auto = hex_second_moment(32, 0, BurnInRule::auto(), 200, 8, 2000, 23);
    for (label, r) in [
        ("coarse, fixed 4000", reference),
        ("wheels, fixed 200", fixed),
        ("wheels, auto", auto),
    ] {
        eprintln!(
            "{label}: <f^2> = {:.6} +- {:.6} (ESS {:.0}, R-hat {:.3}, burn-in {} sweeps)",
            r.0, r.1, r.2, r.3, r.4
        );
    }
    let (zf, za) = (z(fixed, reference), z(auto, reference));
    eprintln!("z(fixed 200) = {zf:.2}, z(auto) = {za:.2}");
    assert!(reference.3 < 1.01, "reference R-hat {:.3}", reference.3);
    assert!(
        zf < -5.0,
        "the fixed 200-sweep burn-in was not rejected: z = {zf:.2}"
    );
    assert!(
        auto.4 > 4 * 200,
        "the automatic rule stopped at {} sweeps",
        auto.4
    );
    assert!(
        za.abs() < 5.0,
        "the automatic burn-in disagrees with the reference: z = {za:.2}"
    );
}

/// A checkpoint decoded in the middle of an automatic burn-in is checked as strictly as the
/// chains: a pilot chain outside the polytope, move counters that do not match the sweeps
/// done, and a finished automatic burn-in without its record are refused.
#[test]
fn a_tampered_burn_in_in_a_checkpoint_is_refused() {
    let path = common::shipped("hexagonal-16x16.json");
    let net = ForceNetwork::from_packing(&Packing::load(&path).expect("load")).expect("net");
    let settings = SampleSettings {
        samples_per_chain: 20,
        chains: 2,
        ..Default::default()
    };
    let setup = prepare(net, &settings).expect("prepare");
    let mut run = RunState::new(&setup, &settings);
    run.burn_in_step(&setup, 150).expect("burn-in step");
    assert!(!run.burned_in && run.burn.is_some());
    run.validate_decoded().expect("an honest state is valid");
    run.check_against(&setup).expect("an honest state fits");

    let mut bad = run.clone();
    bad.burn.as_mut().expect("burn").pilot.f[0] = -1.0;
    let e = bad.validate_decoded().expect_err("a negative pilot force");
    assert!(e.contains("pilot.f[0]"), "{e}");

    let mut bad = run.clone();
    bad.burn
        .as_mut()
        .expect("burn")
        .pilot
        .f
        .iter_mut()
        .for_each(|x| *x *= 10.0);
    let e = bad
        .check_against(&setup)
        .expect_err("a pilot off the constraints");
    assert!(e.0.contains("pilot"), "{}", e.0);

    let mut bad = run.clone();
    bad.burn.as_mut().expect("burn").sweeps_done += 1;
    let e = bad
        .check_against(&setup)
        .expect_err("counters off by one sweep");
    assert!(e.0.contains("move counters"), "{}", e.0);

    let mut done = run.clone();
    done.burn_in(&setup).expect("burn in");
    done.validate_decoded()
        .expect("a finished burn-in is valid");
    let mut bad = done.clone();
    bad.burn_in_record = None;
    let e = bad.validate_decoded().expect_err("no record");
    assert!(e.contains("burn_in_record"), "{e}");
    let mut bad = done.clone();
    bad.burn_in_record.as_mut().expect("record").sweeps += 100;
    assert!(
        bad.validate_decoded().is_err(),
        "a record with other sweeps was accepted"
    );
}
