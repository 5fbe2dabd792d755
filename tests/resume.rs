//! Kill-and-resume: a run SIGKILLed after a checkpoint and resumed gives byte-identical
//! results to an uninterrupted run; resuming refuses a changed geometry; `--out` refuses a
//! directory that already holds a run.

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
    let d = scratch_dir("kill");
    let (d1, d2) = (d.join("D1"), d.join("D2"));
    let args = |out: &Path| -> Vec<std::ffi::OsString> {
        vec![
            "sample".into(),
            "geometries/snooker-6.json".into(),
            "--out".into(),
            out.into(),
            "--samples".into(),
            "200000".into(),
            "--checkpoint-secs".into(),
            "0".into(),
            "--quiet".into(),
        ]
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
        after_kill >= killed_at && after_kill < 200_000,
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
    eprintln!("killed at {after_kill} of 200000 samples per chain; outputs identical");
    let _ = std::fs::remove_dir_all(&d);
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
