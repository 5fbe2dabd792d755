//! Kill-and-resume: a run SIGKILLed after a checkpoint and resumed gives byte-identical
//! results to an uninterrupted run (also on the projected route, killed inside a batch of
//! directions); resuming refuses a changed geometry; `--out` refuses a directory that already
//! holds a run.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn scratch_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fne-resume-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

fn fne() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fne"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn run(c: &mut Command) -> Output {
    c.output().expect("run fne")
}

/// Samples per chain recorded in a checkpoint, if it is past burn-in.
fn checkpoint_progress(path: &Path) -> Option<u64> {
    let text = std::fs::read(path).ok()?;
    let v: serde_json::Value = serde_json::from_slice(&text).ok()?;
    if !v["run"]["burned_in"].as_bool()? {
        return None;
    }
    v["run"]["observations"][0]["samples"].as_u64()
}

#[test]
fn killed_and_resumed_run_equals_uninterrupted_run() {
    kill_and_resume("kill", "geometries/snooker-6.json", 200_000, &[]);
}

#[test]
fn killed_and_resumed_projected_run_equals_uninterrupted_run() {
    // 37 moves per sample against batches of 64 directions: every checkpoint (one per
    // segment of 40 samples) falls inside a batch, which the resumed chain regenerates.
    let ck = kill_and_resume(
        "kill-projected",
        "geometries/diluted-16x16.json",
        4000,
        &[
            "--basis",
            "projected",
            "--sweep-moves",
            "37",
            "--chains",
            "2",
        ],
    );
    let v: serde_json::Value = serde_json::from_slice(&ck).expect("checkpoint json");
    for c in v["run"]["chains"].as_array().expect("chains") {
        assert!(
            c["direction_rng"].is_object(),
            "a projected chain stores its direction stream"
        );
        assert_eq!(c["a"].as_array().map(|a| a.len()), Some(0));
    }
}

/// Run `geometry` with `samples` per chain and `extra` arguments, SIGKILL it after the first
/// checkpoint past burn-in, resume, and compare with an uninterrupted run. Returns the final
/// checkpoint's bytes.
fn kill_and_resume(tag: &str, geometry: &str, samples: u64, extra: &[&str]) -> Vec<u8> {
    let d = scratch_dir(tag);
    let (d1, d2) = (d.join("D1"), d.join("D2"));
    let args = |out: &Path| -> Vec<std::ffi::OsString> {
        let mut a: Vec<std::ffi::OsString> = vec![
            "sample".into(),
            geometry.into(),
            "--out".into(),
            out.into(),
            "--samples".into(),
            samples.to_string().into(),
            "--checkpoint-secs".into(),
            "0".into(),
            "--quiet".into(),
        ];
        a.extend(extra.iter().map(|x| x.into()));
        a
    };
    let mut child = fne()
        .args(args(&d1))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let ck = d1.join("checkpoint.json");
    let t0 = Instant::now();
    let mut killed_at = None;
    while t0.elapsed() < Duration::from_secs(120) {
        if let Some(s) = checkpoint_progress(&ck) {
            // burn-in checkpoint has 0 samples; one with samples is a rewrite after burn-in
            if s > 0 {
                killed_at = Some(s);
                break;
            }
        }
        if let Ok(Some(st)) = child.try_wait() {
            panic!("run ended ({st}) before it could be killed; make it longer");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let killed_at = killed_at.expect("no checkpoint after burn-in within 120 s");
    child.kill().expect("SIGKILL");
    let st = child.wait().expect("wait");
    assert!(
        !st.success(),
        "the run finished before the kill; the test did not interrupt it"
    );
    assert!(
        !d1.join("summary.json").exists(),
        "killed run wrote results"
    );
    let after_kill = checkpoint_progress(&ck).expect("checkpoint survives the kill");
    assert!(
        after_kill >= killed_at && after_kill < samples,
        "checkpoint at {after_kill} samples"
    );

    let o = run(fne().arg("sample").arg("--resume").arg(&d1).arg("--quiet"));
    assert!(
        o.status.success(),
        "resume failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = run(fne().args(args(&d2)));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["histograms.csv", "summary.json"] {
        let a = std::fs::read(d1.join(f)).expect("resumed output");
        let b = std::fs::read(d2.join(f)).expect("uninterrupted output");
        assert!(a == b, "{f} differs between the resumed run (killed at {after_kill} samples) and the uninterrupted one");
    }
    eprintln!(
        "{geometry}: killed at {after_kill} of {samples} samples per chain; outputs identical"
    );
    let ck = std::fs::read(d1.join("checkpoint.json")).expect("checkpoint");
    let _ = std::fs::remove_dir_all(&d);
    ck
}

#[test]
fn resume_refuses_a_changed_geometry_and_out_refuses_an_existing_run() {
    let d = scratch_dir("changed");
    let geo = d.join("scene.json");
    let original = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/snooker-3.json"),
    )
    .expect("read");
    std::fs::write(&geo, &original).expect("write");
    let out = d.join("run");
    let o = run(fne().arg("sample").arg(&geo).arg("--out").arg(&out).args([
        "--samples",
        "200",
        "--quiet",
    ]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = std::fs::read(out.join("summary.json")).expect("summary");

    // --out on a directory that holds a checkpoint is refused and changes nothing.
    let o = run(fne().arg("sample").arg(&geo).arg("--out").arg(&out).args([
        "--samples",
        "300",
        "--quiet",
    ]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("already holds a run") && err.contains("--resume"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        std::fs::read(out.join("summary.json")).expect("summary"),
        summary
    );

    // The unchanged file resumes (the run is complete: results are rewritten identically).
    let o = run(fne().arg("sample").arg("--resume").arg(&out).arg("--quiet"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(out.join("summary.json")).expect("summary"),
        summary
    );

    // One changed byte (still a valid packing) is refused.
    std::fs::write(&geo, original.replacen("\"snooker-3\"", "\"snooker-X\"", 1)).expect("write");
    let o = run(fne().arg("sample").arg("--resume").arg(&out).arg("--quiet"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("has changed since the run started") && err.contains("scene.json"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        std::fs::read(out.join("summary.json")).expect("summary"),
        summary
    );

    // A missing geometry is refused too.
    std::fs::remove_file(&geo).expect("rm");
    let o = run(fne().arg("sample").arg("--resume").arg(&out).arg("--quiet"));
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );

    // Resuming a directory without a checkpoint is refused.
    let o = run(fne()
        .arg("sample")
        .arg("--resume")
        .arg(d.join("nothing-here"))
        .arg("--quiet"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot resume"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn projected_chains_do_not_depend_on_segment_boundaries() {
    // The CLI always cuts a run into the same segments, so the kill test above cannot see a
    // chain that depends on where a segment (a fresh scratch) starts. Here one run goes in
    // a single segment and another in segments of 3 samples (37 moves each, batches of 64),
    // each segment starting from a JSON round trip of the state, as after a resume.
    use fne::constraints::ForceNetwork;
    use fne::geometry::Packing;
    use fne::pipeline::{prepare, BasisKind, RunState, SampleSettings};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/diluted-16x16.json");
    let net = ForceNetwork::from_packing(&Packing::load(&path).expect("load")).expect("net");
    let settings = SampleSettings {
        samples_per_chain: 60,
        chains: 2,
        burn_in_sweeps: 5,
        basis: BasisKind::Projected,
        sweep_moves: Some(37),
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = prepare(net, &settings).expect("prepare");
    let mut whole = RunState::new(&setup, &settings);
    whole.burn_in(&setup).expect("burn in");
    whole.advance(&setup, 60).expect("advance");
    let mut cut = RunState::new(&setup, &settings);
    cut.burn_in(&setup).expect("burn in");
    while !cut.is_complete() {
        let text = serde_json::to_string(&cut).expect("serialise");
        cut = serde_json::from_str(&text).expect("deserialise");
        cut.advance(&setup, 3).expect("advance");
    }
    assert!(!whole.chains[0].moves.is_multiple_of(64));
    assert!(
        whole == cut,
        "the chains differ when the run is cut into segments"
    );
    assert_eq!(
        serde_json::to_string(&whole.results(&setup).expect("results")).expect("json"),
        serde_json::to_string(&cut.results(&setup).expect("results")).expect("json")
    );
}
