//! Nothing a user does loses a run (issue 14, items 1-3), through the real binary:
//! - every command that writes a directory (sample, merge, scan, threshold, random) refuses
//!   one that holds a run or result of any kind, or stale files of one (timing.json), with
//!   exit 2 and a message naming the directory and what is there, and leaves it unchanged;
//! - every command that writes one file (export, generate, plot) refuses a directory, a file
//!   of a run directory and its own input;
//! - atomic writes never replace a symbolic link, FIFO or device node: links to files are
//!   written through (the target replaced atomically), FIFOs and character devices streamed
//!   into, directories and dangling links refused;
//! - an output directory is locked while a run writes it: of two `fne sample --out d` started
//!   together exactly one succeeds (with the results of an undisturbed run), the other exits 2
//!   naming the holder.
//!
//! `FNE_BIN=/path/to/fne` runs the tests against another binary (e.g. main's, to see them fail).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

fn bin() -> PathBuf {
    std::env::var_os("FNE_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_fne")))
}

fn fne(args: &[&str]) -> Output {
    Command::new(bin())
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdin(Stdio::null())
        .output()
        .expect("run fne")
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fne-outsafe-{tag}-{}", std::process::id()));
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

/// Exit 2, no panic, and stderr names `names`.
fn refused(o: &Output, what: &str, names: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{what}: expected exit 2, got {:?}: {err}",
        o.status
    );
    assert!(!err.contains("panicked"), "{what}: panic: {err}");
    for n in names {
        assert!(
            err.contains(n),
            "{what}: message does not name {n:?}: {err}"
        );
    }
}

/// Every file of a directory and its bytes.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap_or_default(),
            )
        })
        .collect()
}

const SNOOKER: &str = "geometries/snooker-3.json";

fn sample(out: &Path, extra: &[&str]) -> Output {
    let mut a = vec![
        "sample",
        SNOOKER,
        "--samples",
        "400",
        "--quiet",
        "--out",
        s(out),
    ];
    a.extend_from_slice(extra);
    fne(&a)
}

/// A finished run, two finished shards, a scan, a threshold result and a random study.
struct Outputs {
    run: PathBuf,
    s0: PathBuf,
    s1: PathBuf,
    scan: PathBuf,
    threshold: PathBuf,
    random: PathBuf,
    hex: PathBuf,
}

fn outputs(d: &Path) -> Outputs {
    let o = Outputs {
        run: d.join("run"),
        s0: d.join("s0"),
        s1: d.join("s1"),
        scan: d.join("scan"),
        threshold: d.join("threshold"),
        random: d.join("random"),
        hex: d.join("hex.json"),
    };
    ok(&sample(&o.run, &[]), "sample");
    ok(&sample(&o.s0, &["--shard", "0/2"]), "shard 0");
    ok(&sample(&o.s1, &["--shard", "1/2"]), "shard 1");
    ok(
        &fne(&[
            "generate",
            "--quiet",
            "hexagonal",
            "--lx",
            "4",
            "--ly",
            "4",
            "--out",
            s(&o.hex),
        ]),
        "generate",
    );
    ok(&scan(&o.hex, &o.scan), "scan");
    ok(&threshold(&o.threshold), "threshold");
    ok(&random(&o.random), "random");
    o
}

fn scan(hex: &Path, out: &Path) -> Output {
    fne(&[
        "scan",
        s(hex),
        "--steps",
        "2",
        "--windows",
        "0",
        "--samples",
        "200",
        "--chains",
        "2",
        "--burn-in",
        "20",
        "--quiet",
        "--out",
        s(out),
    ])
}

fn threshold(out: &Path) -> Output {
    fne(&[
        "threshold",
        "geometries/hexagonal-16x16.json",
        "--quiet",
        "--out",
        s(out),
    ])
}

fn random(out: &Path) -> Output {
    fne(&[
        "random",
        "--like",
        "geometries/snooker-6.json",
        "--realizations",
        "2",
        "--samples",
        "200",
        "--quiet",
        "--out",
        s(out),
    ])
}

#[test]
fn merge_refuses_a_shard_and_any_finished_run() {
    let d = scratch("merge");
    let o = outputs(&d);
    for target in [&o.s1, &o.s0, &o.run] {
        let before = snapshot(target);
        let r = fne(&["merge", s(&o.s0), s(&o.s1), "--quiet", "--out", s(target)]);
        refused(
            &r,
            "merge into a run",
            &[s(target), "already holds", "checkpoint.bin"],
        );
        assert_eq!(snapshot(target), before, "{} was changed", target.display());
    }
    let m = d.join("m");
    ok(
        &fne(&["merge", s(&o.s0), s(&o.s1), "--quiet", "--out", s(&m)]),
        "merge",
    );
    let before = snapshot(&m);
    let r = fne(&["merge", s(&o.s0), s(&o.s1), "--quiet", "--out", s(&m)]);
    refused(&r, "second merge", &[s(&m), "already holds"]);
    assert_eq!(snapshot(&m), before);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn every_directory_writer_refuses_every_kind_of_output() {
    let d = scratch("kinds");
    let o = outputs(&d);
    // only the stale timing.json of an old run
    let stale = d.join("stale");
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::copy(o.run.join("timing.json"), stale.join("timing.json")).unwrap();
    let targets = [&o.run, &o.s1, &o.scan, &o.threshold, &o.random, &stale];
    for t in targets {
        let before = snapshot(t);
        let writers: Vec<(&str, Output)> = vec![
            ("sample", sample(t, &[])),
            (
                "merge",
                fne(&["merge", s(&o.s0), s(&o.s1), "--quiet", "--out", s(t)]),
            ),
            ("scan", scan(&o.hex, t)),
            ("threshold", threshold(t)),
            ("random", random(t)),
        ];
        for (what, r) in writers {
            refused(
                &r,
                &format!("{what} into {}", t.display()),
                &[s(t), "already holds"],
            );
            assert_eq!(snapshot(t), before, "{what} changed {}", t.display());
        }
    }
    // a directory with unrelated files only is fine, and they stay
    let notes = d.join("notes");
    std::fs::create_dir_all(&notes).unwrap();
    std::fs::write(notes.join("README.txt"), "mine").unwrap();
    ok(&sample(&notes, &[]), "sample into a directory of notes");
    assert_eq!(std::fs::read(notes.join("README.txt")).unwrap(), b"mine");
    // the lock file is gone after the run
    assert!(!o.run.join(".fne.lock").exists() && !notes.join(".fne.lock").exists());
    // a file where a directory is wanted
    let file = d.join("file.txt");
    std::fs::write(&file, "x").unwrap();
    for (what, r) in [
        ("sample", sample(&file, &[])),
        ("threshold", threshold(&file)),
    ] {
        refused(
            &r,
            &format!("{what} into a file"),
            &[s(&file), "not a directory"],
        );
    }
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn single_file_writers_refuse_run_files_directories_and_their_inputs() {
    let d = scratch("files");
    let run = d.join("run");
    ok(&sample(&run, &[]), "sample");
    let before = snapshot(&run);
    let forces = run.join("last-sample.csv");
    let sum = run.join("summary.json");
    let cases: Vec<(&str, Output, &Path)> = vec![
        ("export", fne(&["export", SNOOKER, "--out", s(&sum)]), &sum),
        (
            "export --basis-out",
            fne(&[
                "export",
                SNOOKER,
                "--out",
                s(&d.join("e.json")),
                "--basis-out",
                s(&run.join("checkpoint.bin")),
            ]),
            &run,
        ),
        (
            "generate",
            fne(&[
                "generate",
                "--quiet",
                "snooker",
                "--rows",
                "3",
                "--out",
                s(&sum),
            ]),
            &sum,
        ),
        (
            "plot pdf",
            fne(&[
                "plot",
                "pdf",
                s(&run),
                "--out",
                s(&run.join("histograms.csv")),
            ]),
            &run,
        ),
        (
            "plot network onto its input",
            fne(&["plot", "network", SNOOKER, s(&forces), "--out", s(&forces)]),
            &forces,
        ),
        (
            "export into a directory",
            fne(&["export", SNOOKER, "--out", s(&d)]),
            &d,
        ),
        (
            "generate into a directory",
            fne(&[
                "generate",
                "--quiet",
                "snooker",
                "--rows",
                "3",
                "--out",
                s(&run),
            ]),
            &run,
        ),
    ];
    for (what, r, p) in cases {
        refused(&r, what, &[s(p)]);
    }
    assert_eq!(snapshot(&run), before, "a run file was changed");
    // an SVG beside the run is fine
    ok(
        &fne(&["plot", "pdf", s(&run), "--out", s(&run.join("pf.svg"))]),
        "plot beside a run",
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[cfg(unix)]
#[test]
fn atomic_writes_keep_links_fifos_and_devices() {
    use std::os::unix::fs::FileTypeExt;
    let d = scratch("special");
    let exports = |out: &Path| fne(&["export", SNOOKER, "--out", s(out)]);
    let generates = |out: &Path| {
        fne(&[
            "generate",
            "--quiet",
            "snooker",
            "--rows",
            "3",
            "--out",
            s(out),
        ])
    };
    let plain = d.join("plain.json");
    ok(&exports(&plain), "export");
    let want = std::fs::read(&plain).unwrap();
    // a symbolic link to a file (also through a second link): the link stays, the target is replaced
    for (i, w) in [exports, generates].into_iter().enumerate() {
        let target = d.join(format!("target{i}.json"));
        std::fs::write(&target, "old").unwrap();
        let link = d.join(format!("link{i}.json"));
        let link2 = d.join(format!("link2-{i}.json"));
        std::os::unix::fs::symlink(&target, &link).unwrap();
        std::os::unix::fs::symlink(&link, &link2).unwrap();
        ok(&w(&link2), "write through two links");
        for l in [&link, &link2] {
            assert!(std::fs::symlink_metadata(l)
                .unwrap()
                .file_type()
                .is_symlink());
        }
        let got = std::fs::read(&target).unwrap();
        assert_ne!(got, b"old");
        if i == 0 {
            assert_eq!(got, want);
        }
    }
    // a dangling link is refused and stays
    let dangling = d.join("dangling.json");
    std::os::unix::fs::symlink(d.join("nowhere/x.json"), &dangling).unwrap();
    refused(
        &exports(&dangling),
        "dangling link",
        &[s(&dangling), "symbolic link"],
    );
    assert!(std::fs::symlink_metadata(&dangling)
        .unwrap()
        .file_type()
        .is_symlink());
    // a FIFO is written into, and stays a FIFO
    let fifo = d.join("fifo");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(&fifo).unwrap())
    };
    ok(&exports(&fifo), "export into a FIFO");
    assert_eq!(reader.join().unwrap(), want);
    assert!(std::fs::symlink_metadata(&fifo)
        .unwrap()
        .file_type()
        .is_fifo());
    // character devices (private copies of /dev/null and /dev/full, where mknod is allowed)
    let null = d.join("null");
    let full = d.join("full");
    let made = Command::new("mknod")
        .arg(&null)
        .args(["c", "1", "3"])
        .status();
    if made.is_ok_and(|s| s.success())
        && Command::new("mknod")
            .arg(&full)
            .args(["c", "1", "7"])
            .status()
            .unwrap()
            .success()
    {
        ok(&exports(&null), "export into a null device");
        ok(&generates(&null), "generate into a null device");
        let r = exports(&full);
        assert!(!r.status.success(), "a full device must fail");
        assert!(!String::from_utf8_lossy(&r.stderr).contains("panicked"));
        assert!(!generates(&full).status.success());
        for n in [&null, &full] {
            assert!(
                std::fs::symlink_metadata(n)
                    .unwrap()
                    .file_type()
                    .is_char_device(),
                "{} was replaced",
                n.display()
            );
        }
    } else {
        eprintln!("mknod not allowed: device cases skipped");
    }
    // a directory at a file path
    let dir = d.join("adir");
    std::fs::create_dir_all(&dir).unwrap();
    refused(
        &exports(&dir),
        "export into a directory",
        &[s(&dir), "directory"],
    );
    assert!(dir.is_dir());
    // no temporary file is left anywhere
    let left: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp"))
        .collect();
    assert!(left.is_empty(), "temporary files left: {left:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn two_runs_on_one_directory_one_wins_intact() {
    let d = scratch("lock");
    let args = |out: &Path| -> Vec<String> {
        [
            "sample",
            "geometries/snooker-6.json",
            "--samples",
            "20000",
            "--checkpoint-secs",
            "0",
            "--quiet",
            "--out",
            s(out),
        ]
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let reference = d.join("reference");
    let r = Command::new(bin())
        .args(args(&reference))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    ok(&r, "reference run");
    let want = snapshot(&reference);
    for trial in 0..6 {
        let out = d.join(format!("t{trial}"));
        let spawn = || {
            Command::new(bin())
                .args(args(&out))
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        };
        let (a, b) = (spawn(), spawn());
        let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
        let wins = [&a, &b].iter().filter(|o| o.status.success()).count();
        assert_eq!(
            wins,
            1,
            "trial {trial}: {wins} runs succeeded: {} / {}",
            String::from_utf8_lossy(&a.stderr),
            String::from_utf8_lossy(&b.stderr)
        );
        let loser = if a.status.success() { &b } else { &a };
        let err = String::from_utf8_lossy(&loser.stderr);
        assert_eq!(loser.status.code(), Some(2), "trial {trial}: {err}");
        assert!(err.contains(s(&out)), "trial {trial}: {err}");
        assert!(
            err.contains("is in use: fne process")
                || err.contains("is in use: another fne process")
                || err.contains("already holds"),
            "trial {trial}: {err}"
        );
        let got = snapshot(&out);
        for f in ["histograms.csv", "summary.json", "last-sample.csv"] {
            assert_eq!(got.get(f), want.get(f), "trial {trial}: {f} differs");
        }
        let names: Vec<&String> = got.keys().collect();
        assert_eq!(
            names,
            want.keys().collect::<Vec<_>>(),
            "trial {trial}: other files"
        );
    }
    // a resume while the run is going: refused, naming the holder's pid
    let out = d.join("held");
    let mut long = args(&out);
    long[3] = "200000".into();
    let mut child = Command::new(bin())
        .args(long)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while !out.join("checkpoint.bin").exists() && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let r = fne(&["sample", "--resume", s(&out), "--quiet"]);
    let pid = format!("fne process {}", child.id());
    child.kill().unwrap();
    child.wait().unwrap();
    refused(&r, "resume of a running run", &[s(&out), "is in use", &pid]);
    std::fs::remove_dir_all(&d).unwrap();
}
