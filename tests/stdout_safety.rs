//! Output safety of every printing subcommand, through the real binary (issue 14, item 6):
//! a stdout whose reader went away (`fne info … | head -1`) ends quietly with exit 0; a full
//! stdout (`> /dev/full`) is an error with exit 2 and one message naming `<stdout>`; a full
//! stderr (notes, "wrote …") never panics. Before the fix each of these panicked (exit 101,
//! "failed printing to stdout") or, for `--help`, lost the output with exit 0.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fne"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn full() -> Stdio {
    Stdio::from(
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .expect("/dev/full"),
    )
}

/// Run with stdout on /dev/full.
fn to_full(args: &[String]) -> Output {
    bin()
        .args(args)
        .stdout(full())
        .stderr(Stdio::piped())
        .output()
        .expect("run fne")
}

/// Run with stdout a pipe whose reading end is closed before fne writes.
fn to_closed_pipe(args: &[String]) -> Output {
    let mut child = bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn fne");
    drop(child.stdout.take());
    child.wait_with_output().expect("wait fne")
}

/// Run with stderr on /dev/full (stdout captured).
fn stderr_full(args: &[String]) -> Output {
    bin()
        .args(args)
        .stdout(Stdio::piped())
        .stderr(full())
        .output()
        .expect("run fne")
}

fn s(v: &[&str]) -> Vec<String> {
    v.iter().map(|x| x.to_string()).collect()
}

fn p(x: &Path) -> String {
    x.display().to_string()
}

/// The printing commands, with fresh output paths under `dir` (`tag` keeps runs apart).
/// Sample and shard runs that `merge` needs are made first.
fn printing_commands(dir: &Path, tag: &str) -> Vec<(String, Vec<String>)> {
    let o = |n: &str| p(&dir.join(format!("{tag}-{n}")));
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| dir.join(format!("{tag}-shard{i}")))
        .collect();
    for (i, d) in shards.iter().enumerate() {
        let st = bin()
            .args(s(&[
                "sample",
                "geometries/snooker-6.json",
                "--samples",
                "200",
                "--shard",
                &format!("{i}/2"),
                "--quiet",
                "--out",
            ]))
            .arg(d)
            .status()
            .expect("shard");
        assert!(st.success());
    }
    let hex = dir.join(format!("{tag}-hex.json"));
    let st = bin()
        .args(s(&[
            "generate",
            "hexagonal",
            "--lx",
            "4",
            "--ly",
            "4",
            "--out",
        ]))
        .arg(&hex)
        .status()
        .expect("generate");
    assert!(st.success());
    vec![
        ("info".into(), s(&["info", "geometries/snooker-6.json"])),
        (
            "info --json".into(),
            s(&["info", "geometries/snooker-6.json", "--json"]),
        ),
        (
            "threshold".into(),
            s(&["threshold", "geometries/hexagonal-16x16.json"]),
        ),
        (
            "sample".into(),
            s(&[
                "sample",
                "geometries/snooker-3.json",
                "--samples",
                "200",
                "--out",
                &o("sample"),
            ]),
        ),
        (
            "merge".into(),
            s(&[
                "merge",
                &p(&shards[0]),
                &p(&shards[1]),
                "--out",
                &o("merge"),
            ]),
        ),
        (
            "scan".into(),
            s(&[
                "scan",
                &p(&hex),
                "--steps",
                "2",
                "--windows",
                "0",
                "--samples",
                "100",
                "--chains",
                "2",
                "--burn-in",
                "10",
                "--out",
                &o("scan"),
            ]),
        ),
        (
            "random".into(),
            s(&[
                "random",
                "--like",
                "geometries/snooker-6.json",
                "--kind",
                "none",
                "--realizations",
                "1",
                "--samples",
                "100",
                "--out",
                &o("random"),
            ]),
        ),
        (
            "export --out -".into(),
            s(&["export", "geometries/snooker-6.json", "--out", "-"]),
        ),
        (
            "generate --out -".into(),
            s(&["generate", "snooker", "--rows", "3", "--out", "-"]),
        ),
        ("--help".into(), s(&["--help"])),
        ("sample --help".into(), s(&["sample", "--help"])),
        ("--version".into(), s(&["--version"])),
    ]
}

#[test]
fn a_full_stdout_is_an_error_with_exit_2_for_every_printing_command() {
    let dir = common::scratch_dir("stdout-full");
    for (name, args) in printing_commands(&dir, "full") {
        let o = to_full(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{name}: panic: {err}");
        assert_eq!(o.status.code(), Some(2), "{name}: stderr {err}");
        assert!(
            err.contains("<stdout>: cannot write: No space left on device"),
            "{name}: {err}"
        );
        assert_eq!(
            err.matches("No space left").count(),
            1,
            "{name}: the cause is given once: {err}"
        );
    }
}

#[test]
fn a_closed_stdout_ends_quietly_for_every_printing_command() {
    let dir = common::scratch_dir("stdout-closed");
    for (name, args) in printing_commands(&dir, "closed") {
        let o = to_closed_pipe(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "{name}: panic: {err}");
        assert_eq!(o.status.code(), Some(0), "{name}: stderr {err}");
        assert!(!err.contains("error"), "{name}: {err}");
    }
    // The run's results are complete although its summary could not be printed.
    let run = dir.join("closed-sample");
    for f in ["histograms.csv", "summary.json", "checkpoint.bin"] {
        assert!(run.join(f).is_file(), "{f} missing");
    }
}

#[test]
fn a_full_stderr_never_panics() {
    let dir = common::scratch_dir("stderr-full");
    let cases = [
        s(&[
            "export",
            "geometries/snooker-6.json",
            "--out",
            &p(&dir.join("e.json")),
        ]),
        s(&[
            "generate",
            "snooker",
            "--rows",
            "3",
            "--out",
            &p(&dir.join("g.json")),
        ]),
        // An error message to a full stderr: the exit status still says what happened.
        s(&["info", "no-such-file.json"]),
        s(&["sample", "--no-such-flag"]),
    ];
    let want = [Some(0), Some(0), Some(2), Some(2)];
    for (args, code) in cases.iter().zip(want) {
        let o = stderr_full(args);
        assert_eq!(o.status.code(), code, "{args:?}");
    }
    assert!(dir.join("e.json").is_file() && dir.join("g.json").is_file());
}

#[test]
fn export_and_generate_write_to_stdout_with_a_dash() {
    let o = bin()
        .args(s(&["export", "geometries/snooker-6.json", "--out", "-"]))
        .output()
        .expect("run");
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("polytope JSON");
    assert_eq!(v["n_forces"], 18);
    assert!(!Path::new(env!("CARGO_MANIFEST_DIR")).join("-").exists());
    let o = bin()
        .args(s(&["generate", "snooker", "--rows", "3", "--out", "-"]))
        .output()
        .expect("run");
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("packing JSON");
    assert!(v["particles"].is_array());
}
