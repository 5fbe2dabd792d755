//! `fne sample --resume DIR` honours its flags (issue 14, item 4), through the real binary:
//! - extending `--samples` (fixed-length run), `--target-ess` and `--max-samples` (target-ESS
//!   run) continues the run, and the result is byte-identical to an uninterrupted run with the
//!   new values; shortening below what was recorded, or a new rule that would have stopped
//!   earlier, is refused;
//! - every other flag of `fne sample` that changes results is refused with exit 2 naming it,
//!   unless it equals the stored value; the checkpoint is left unchanged;
//! - flags that do not change results (`--checkpoint-secs`, `--quiet`) and another thread
//!   count (`RAYON_NUM_THREADS`) are accepted.
//!
//! `FNE_BIN=/path/to/fne` runs the tests against another binary (e.g. main's, to see them fail).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> PathBuf {
    std::env::var_os("FNE_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_fne")))
}

fn fne(args: &[&str]) -> Output {
    fne_env(args, None)
}

fn fne_env(args: &[&str], threads: Option<&str>) -> Output {
    let mut c = Command::new(bin());
    c.args(args).current_dir(env!("CARGO_MANIFEST_DIR"));
    if let Some(t) = threads {
        c.env("RAYON_NUM_THREADS", t);
    }
    c.output().expect("run fne")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fne-resumeflags-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

const G: &str = "geometries/snooker-6.json";

fn start(out: &Path, extra: &[&str]) {
    let mut a = vec!["sample", G, "--quiet", "--out", s(out)];
    a.extend_from_slice(extra);
    ok(&fne(&a), "start");
}

fn resume(dir: &Path, extra: &[&str]) -> Output {
    let mut a = vec!["sample", "--resume", s(dir), "--quiet"];
    a.extend_from_slice(extra);
    fne(&a)
}

/// The result files of two runs are byte-identical.
fn same_results(a: &Path, b: &Path, what: &str) {
    for f in ["histograms.csv", "summary.json", "last-sample.csv"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(x == y, "{what}: {f} differs from the uninterrupted run's");
    }
}

#[test]
fn extending_samples_equals_an_uninterrupted_run() {
    let d = scratch("samples");
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    start(&a, &["--samples", "2000"]);
    ok(&resume(&a, &["--samples", "5000"]), "extend to 5000");
    start(&b, &["--samples", "5000"]);
    same_results(&a, &b, "2000 extended to 5000");
    // twice, with flags that do not change results and another thread count
    start(&c, &["--samples", "1000", "--seed", "3"]);
    ok(
        &fne_env(
            &[
                "sample",
                "--resume",
                s(&c),
                "--quiet",
                "--samples",
                "3000",
                "--checkpoint-secs",
                "0",
                "--seed",
                "3",
                "--chains",
                "4",
            ],
            Some("1"),
        ),
        "extend with equal flags, one thread",
    );
    ok(&resume(&c, &["--samples", "5000"]), "extend again");
    let e = d.join("e");
    start(&e, &["--samples", "5000", "--seed", "3"]);
    same_results(&c, &e, "1000 -> 3000 -> 5000");
    // shortening is refused
    let before = std::fs::read(a.join("checkpoint.bin")).unwrap();
    let r = resume(&a, &["--samples", "3000"]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("'samples'"));
    assert_eq!(std::fs::read(a.join("checkpoint.bin")).unwrap(), before);
    // the same length is a no-op that keeps the results
    ok(&resume(&a, &["--samples", "5000"]), "same length");
    same_results(&a, &b, "same length again");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn extending_target_ess_and_max_samples_equals_an_uninterrupted_run() {
    let d = scratch("target");
    let base = [
        "--samples",
        "500",
        "--target-ess",
        "100",
        "--max-samples",
        "3000",
    ];
    // a higher target
    let (a, b) = (d.join("a"), d.join("b"));
    start(&a, &base);
    ok(&resume(&a, &["--target-ess", "2500"]), "raise the target");
    start(
        &b,
        &[
            "--samples",
            "500",
            "--target-ess",
            "2500",
            "--max-samples",
            "3000",
        ],
    );
    same_results(&a, &b, "target 100 -> 2500");
    let summary = std::fs::read_to_string(a.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"max_samples\""),
        "the raised target should hit the cap here"
    );
    // then a higher cap on the same run (it stopped at max_samples)
    ok(&resume(&a, &["--max-samples", "12000"]), "raise the cap");
    let c = d.join("c");
    start(
        &c,
        &[
            "--samples",
            "500",
            "--target-ess",
            "2500",
            "--max-samples",
            "12000",
        ],
    );
    same_results(&a, &c, "cap 3000 -> 12000");
    // a lower target that the stored checks already met before the last: refused
    let before = std::fs::read(a.join("checkpoint.bin")).unwrap();
    let r = resume(&a, &["--target-ess", "50"]);
    assert_eq!(
        r.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&r.stderr)
    );
    assert!(String::from_utf8_lossy(&r.stderr).contains("'target-ess'"));
    assert_eq!(std::fs::read(a.join("checkpoint.bin")).unwrap(), before);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn every_flag_that_changes_results_is_refused_unless_equal() {
    let d = scratch("refuse");
    let a = d.join("a");
    start(&a, &["--samples", "600"]);
    let before = std::fs::read(a.join("checkpoint.bin")).unwrap();
    let summary = std::fs::read(a.join("summary.json")).unwrap();
    let changed: [(&str, &str); 14] = [
        ("seed", "2"),
        ("chains", "8"),
        ("burn-in", "50"),
        ("max-burn-in", "999"),
        ("thin", "2"),
        ("bins", "10"),
        ("batches", "10"),
        ("moves", "coordinate"),
        ("basis", "projected"),
        ("coarse-levels", "2"),
        ("reflect", "0.5"),
        ("rounding", "on"),
        ("sweep-moves", "3"),
        ("shard", "0/2"),
    ];
    for (flag, value) in changed {
        let r = resume(&a, &[&format!("--{flag}"), value]);
        let err = String::from_utf8_lossy(&r.stderr);
        assert_eq!(r.status.code(), Some(2), "--{flag} {value}: {err}");
        assert!(
            err.contains(&format!("'{flag}'")) && err.contains(s(&a)),
            "--{flag} {value}: {err}"
        );
        assert_eq!(std::fs::read(a.join("checkpoint.bin")).unwrap(), before);
        assert_eq!(std::fs::read(a.join("summary.json")).unwrap(), summary);
    }
    // the stored values (the defaults here) are accepted, and change nothing
    let same = [
        "--seed",
        "1",
        "--chains",
        "4",
        "--burn-in",
        "auto",
        "--max-burn-in",
        "51200",
        "--thin",
        "1",
        "--bins",
        "40",
        "--batches",
        "20",
        "--basis",
        "auto",
        "--coarse-levels",
        "8",
        "--reflect",
        "auto",
        "--rounding",
        "auto",
        "--shard",
        "0/1",
        "--checkpoint-secs",
        "5",
    ];
    ok(&resume(&a, &same), "equal flags");
    assert_eq!(std::fs::read(a.join("summary.json")).unwrap(), summary);
    std::fs::remove_dir_all(&d).unwrap();
}
