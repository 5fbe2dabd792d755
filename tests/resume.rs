//! Kill-and-resume: a run (fixed length, or target ESS, or on the projected route killed
//! inside a batch of directions) SIGKILLed after a checkpoint and resumed gives byte-identical
//! results to an uninterrupted run; resuming refuses a changed
//! geometry, a truncated or corrupted checkpoint and an old JSON checkpoint; `--out` refuses a
//! directory that already holds a run.

mod common;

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

/// Samples per chain recorded in a checkpoint and whether the run is complete, if it is past
/// burn-in.
fn checkpoint_progress(path: &Path) -> Option<(u64, bool)> {
    let p = fne::run::checkpoint::peek(path).ok()?;
    p.burned_in.then_some((p.samples_per_chain, p.complete))
}

/// SIGKILL `fne sample GEOMETRY ARGS` after its first checkpoint with more than `kill_after`
/// samples per chain, before it is complete; resume it; compare with an uninterrupted run.
fn kill_resume_compare(tag: &str, geometry: &str, extra: &[&str], kill_after: u64) {
    let d = common::scratch_dir(tag);
    let (d1, d2) = (d.join("D1"), d.join("D2"));
    let args = |out: &Path| -> Vec<std::ffi::OsString> {
        let mut v: Vec<std::ffi::OsString> = vec![
            "sample".into(),
            geometry.into(),
            "--out".into(),
            out.into(),
            "--checkpoint-secs".into(),
            "0".into(),
            "--quiet".into(),
        ];
        v.extend(extra.iter().map(|a| a.into()));
        v
    };
    let mut child = fne()
        .args(args(&d1))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let ck = d1.join("checkpoint.bin");
    let t0 = Instant::now();
    let mut killed_at = None;
    while t0.elapsed() < Duration::from_secs(120) {
        if let Some((s, complete)) = checkpoint_progress(&ck) {
            assert!(
                !complete,
                "the run completed before it could be killed; make it longer"
            );
            // burn-in checkpoint has 0 samples; one with samples is a rewrite after burn-in
            if s > kill_after {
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
    let (after_kill, complete) = checkpoint_progress(&ck).expect("checkpoint survives the kill");
    assert!(
        after_kill >= killed_at && !complete,
        "checkpoint at {after_kill} samples, complete {complete}"
    );

    let o = run(fne().arg("sample").arg("--resume").arg(&d1).arg("--quiet"));
    assert!(
        o.status.success(),
        "resume failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let o = run(fne().args(args(&d2)));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["histograms.csv", "summary.json", "checkpoint.bin"] {
        let a = std::fs::read(d1.join(f)).expect("resumed output");
        let b = std::fs::read(d2.join(f)).expect("uninterrupted output");
        assert!(a == b, "{f} differs between the resumed run (killed at {after_kill} samples) and the uninterrupted one");
    }
    eprintln!("{tag}: killed at {after_kill} samples per chain; outputs identical");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn killed_and_resumed_run_equals_uninterrupted_run() {
    kill_resume_compare(
        "kill",
        "geometries/snooker-6.json",
        &["--samples", "200000"],
        0,
    );
}

/// A target-ESS run killed after some of its checks (at 200, 250, 313 and 392 samples per
/// chain) resumes to the same stop and the same bytes.
#[test]
fn killed_and_resumed_target_ess_run_equals_uninterrupted_run() {
    kill_resume_compare(
        "kill-ess",
        "geometries/hexagonal-16x16.json",
        &["--target-ess", "150", "--samples", "200", "--bins", "20"],
        400,
    );
}

#[test]
fn resume_refuses_a_changed_geometry_and_out_refuses_an_existing_run() {
    let d = common::scratch_dir("changed");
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

/// Replace `from` by `to` (same length) in the header and re-sign the checksum.
fn patch_header(bytes: &[u8], from: &str, to: &str) -> Vec<u8> {
    assert_eq!(from.len(), to.len());
    let mut b = bytes.to_vec();
    let at = b
        .windows(from.len())
        .position(|w| w == from.as_bytes())
        .unwrap_or_else(|| panic!("{from} not in the header"));
    b[at..at + to.len()].copy_from_slice(to.as_bytes());
    let n = b.len() - 8;
    let h = fne::run::checkpoint::checksum(&b[..n]);
    b[n..].copy_from_slice(&h.to_le_bytes());
    b
}

#[test]
fn resume_and_merge_refuse_damaged_old_or_foreign_checkpoints() {
    let d = common::scratch_dir("damaged");
    let out = d.join("run");
    let o = run(fne()
        .arg("sample")
        .arg("geometries/snooker-3.json")
        .arg("--out")
        .arg(&out)
        .args(["--samples", "300", "--quiet"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let good = std::fs::read(out.join("checkpoint.bin")).expect("checkpoint");
    let mut flipped = good.clone();
    let mid = good.len() / 2;
    flipped[mid] ^= 0x10;
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("flipped", flipped, "checksum does not match"),
        ("half", good[..good.len() / 2].to_vec(), "truncated"),
        ("odd", good[..good.len() - 3].to_vec(), "truncated"),
        ("header-only", good[..20].to_vec(), "truncated"),
        ("empty", Vec::new(), "not an fne checkpoint"),
        (
            "foreign",
            b"GIF89a, not a checkpoint".to_vec(),
            "not an fne checkpoint",
        ),
        (
            "old-json",
            br#"{"format":"fne-checkpoint-1","run":{}}"#.to_vec(),
            "JSON checkpoint of an earlier fne",
        ),
        (
            "other-version",
            patch_header(
                &good,
                "\"fne_version\":\"0.1.0\"",
                "\"fne_version\":\"0.0.9\"",
            ),
            "written by fne 0.0.9",
        ),
        (
            "other-format",
            patch_header(&good, "\"version\":2,", "\"version\":7,"),
            "format version 7",
        ),
    ];
    for (name, bytes, want) in &cases {
        let dir = d.join(name);
        std::fs::create_dir_all(&dir).expect("mkdir");
        std::fs::write(dir.join("checkpoint.bin"), bytes).expect("write");
        let o = run(fne().arg("sample").arg("--resume").arg(&dir).arg("--quiet"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(want) && err.contains("checkpoint.bin") && !err.contains("panicked"),
            "{name}: {err}"
        );
        let left: Vec<_> = std::fs::read_dir(&dir)
            .expect("ls")
            .map(|e| e.expect("entry").file_name())
            .collect();
        assert_eq!(left, vec!["checkpoint.bin"], "{name}: partial output");
        assert_eq!(
            &std::fs::read(dir.join("checkpoint.bin")).expect("read"),
            bytes
        );
        let merged = d.join(format!("{name}-merged"));
        let o = run(fne()
            .args(["merge", "--quiet", "--out"])
            .arg(&merged)
            .arg(&dir));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "merge {name}: {err}");
        assert!(err.contains(want), "merge {name}: {err}");
        assert!(
            !merged.join("summary.json").exists(),
            "merge {name} wrote results"
        );
    }
    // A directory with only an old checkpoint.json: resume explains, --out refuses it.
    let old = d.join("legacy");
    std::fs::create_dir_all(&old).expect("mkdir");
    std::fs::write(
        old.join("checkpoint.json"),
        b"{\"format\":\"fne-checkpoint-1\"}",
    )
    .expect("w");
    let o = run(fne().arg("sample").arg("--resume").arg(&old).arg("--quiet"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("earlier fne") && err.contains("checkpoint.json"),
        "{err}"
    );
    let o = run(fne()
        .arg("sample")
        .arg("geometries/snooker-3.json")
        .arg("--out")
        .arg(&old)
        .args(["--samples", "300", "--quiet"]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("already holds a run (checkpoint.json)"),
        "{err}"
    );
    // the undamaged checkpoint still resumes (complete: results rewritten identically)
    let summary = std::fs::read(out.join("summary.json")).expect("summary");
    let o = run(fne().arg("sample").arg("--resume").arg(&out).arg("--quiet"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(out.join("summary.json")).expect("summary"),
        summary
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// The binary checkpoint holds the run bit for bit, mid-run and with a target ESS.
#[test]
fn binary_checkpoint_round_trips_the_run_state_exactly() {
    use fne::constraints::ForceNetwork;
    use fne::geometry::Packing;
    use fne::run::checkpoint::{read, write, Input};
    use fne::run::{prepare, RunState, SampleSettings};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/snooker-6.json");
    let net = ForceNetwork::from_packing(&Packing::load(&path).unwrap()).unwrap();
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 300,
        target_ess: Some(5000.0),
        ..Default::default()
    };
    let setup = prepare(net, &settings).unwrap();
    let mut state = RunState::new(&setup, &settings);
    state.burn_in(&setup).unwrap();
    for _ in 0..5 {
        state.advance(&setup, 97).unwrap();
    }
    assert!(!state.control.checks.is_empty() && !state.is_complete());
    let d = common::scratch_dir("roundtrip");
    let input = Input {
        geometry: path.clone(),
        geometry_display: "snooker-6".into(),
        geometry_hash: "0123".into(),
    };
    let f = d.join("checkpoint.bin");
    let bytes = write(&f, &input, &state).unwrap();
    assert_eq!(bytes, std::fs::metadata(&f).unwrap().len());
    let back = read(&f).unwrap();
    assert!(back.run == state, "the run read back differs");
    assert_eq!(back.input, input);
    state.check_against(&setup).unwrap();
    // a run advanced by one more sample is a different checkpoint
    let mut other = back.run.clone();
    other.advance(&setup, 1).unwrap();
    assert!(other != state);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn killed_and_resumed_projected_run_equals_uninterrupted_run() {
    // 37 moves per sample against batches of 64 directions: every checkpoint falls inside a
    // batch, which the resumed chain regenerates.
    kill_resume_compare(
        "kill-projected",
        "geometries/diluted-16x16.json",
        &[
            "--samples",
            "4000",
            "--burn-in",
            "200",
            "--basis",
            "projected",
            "--sweep-moves",
            "37",
            "--chains",
            "2",
        ],
        0,
    );
}

#[test]
fn projected_chains_do_not_depend_on_segment_boundaries() {
    // The CLI always cuts a run into the same segments, so the kill test above cannot see a
    // chain that depends on where a segment (a fresh scratch) starts. Here one run goes in
    // a single segment and another in segments of 3 samples (37 moves each, batches of 64),
    // each segment starting from a JSON round trip of the state, as after a resume.
    use fne::constraints::ForceNetwork;
    use fne::geometry::Packing;
    use fne::run::{prepare, BasisKind, RunState, SampleSettings};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/diluted-16x16.json");
    let net = ForceNetwork::from_packing(&Packing::load(&path).expect("load")).expect("net");
    let settings = SampleSettings {
        samples_per_chain: 60,
        chains: 2,
        burn_in_sweeps: 5,
        burn_in_rule: fne::run::BurnInRule::Fixed,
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
