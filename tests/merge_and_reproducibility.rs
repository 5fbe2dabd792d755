//! Same input, seed and settings give identical bytes, whatever the thread count; shards of a
//! run merge into exactly the unsharded result; a different seed gives different samples.

mod common;

use std::path::Path;
use std::process::Command;

fn fne() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fne"))
}

fn run(out: &Path, extra: &[&str], threads: &str) {
    run_seed(out, extra, threads, "9")
}

fn run_seed(out: &Path, extra: &[&str], threads: &str, seed: &str) {
    let st = fne()
        .arg("sample")
        .arg(common::shipped("snooker-6.json"))
        .args([
            "--samples",
            "1000",
            "--chains",
            "4",
            "--seed",
            seed,
            "--quiet",
            "--out",
        ])
        .arg(out)
        .args(extra)
        .env("RAYON_NUM_THREADS", threads)
        .status()
        .unwrap();
    assert!(st.success());
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn shards_merge_into_the_unsharded_run_bit_for_bit() {
    // a shard burns in a fixed 200 sweeps (the automatic rule needs all chains), so the
    // unsharded run it is compared with does too
    let full = common::scratch_path("full");
    run(&full, &["--burn-in", "200"], "2");
    let (a, b, c) = (
        common::scratch_path("s0"),
        common::scratch_path("s1"),
        common::scratch_path("s2"),
    );
    run(&a, &["--shard", "0/3"], "2");
    run(&b, &["--shard", "1/3"], "1");
    run(&c, &["--shard", "2/3"], "2");
    let merged = common::scratch_path("merged");
    // any order of shard directories
    let st = fne()
        .args(["merge", "--quiet", "--out"])
        .arg(&merged)
        .arg(&c)
        .arg(&a)
        .arg(&b)
        .status()
        .unwrap();
    assert!(st.success());
    for f in ["histograms.csv", "summary.json"] {
        assert!(
            read(&full.join(f)) == read(&merged.join(f)),
            "{f} of the merged shards differs from the unsharded run"
        );
    }
    // a missing shard is refused
    let st = fne()
        .args(["merge", "--quiet", "--out"])
        .arg(common::scratch_path("partial"))
        .arg(&a)
        .arg(&c)
        .output()
        .unwrap();
    assert_eq!(st.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&st.stderr).contains("missing"));
    // a shard's own summary covers only its chains, so it differs from the full run
    assert!(read(&a.join("histograms.csv")) != read(&full.join("histograms.csv")));
}

#[test]
fn same_seed_gives_identical_output_for_any_thread_count_and_another_seed_does_not() {
    let one = common::scratch_path("t1");
    let two = common::scratch_path("t2");
    run(&one, &[], "1");
    run(&two, &[], "2");
    for f in ["histograms.csv", "summary.json"] {
        assert!(
            read(&one.join(f)) == read(&two.join(f)),
            "{f} depends on the thread count"
        );
    }
    let other = common::scratch_path("seed");
    run_seed(&other, &[], "2", "10");
    assert!(read(&one.join("histograms.csv")) != read(&other.join("histograms.csv")));
}

/// Run `fne ARGS --quiet --out OUT` with `threads` rayon threads.
fn run_args(out: &Path, args: &[&str], threads: &str) {
    let st = fne()
        .args(args)
        .args(["--quiet", "--out"])
        .arg(out)
        .env("RAYON_NUM_THREADS", threads)
        .status()
        .unwrap();
    assert!(st.success(), "fne {args:?} failed");
}

#[test]
fn dense_svd_basis_patch_basis_and_threshold_vertices_do_not_depend_on_the_thread_count() {
    // 768 forces: large enough for faer to split a parallel SVD between threads (before the
    // SVDs were made sequential these outputs differed between 1 and 2 threads).
    let hex = common::shipped("hexagonal-16x16.json");
    let hex = hex.to_str().unwrap();
    let sample = [
        "sample",
        hex,
        "--basis",
        "dense",
        "--samples",
        "200",
        "--chains",
        "2",
    ];
    let threshold = ["threshold", hex];
    // the patch route with its localised complement (pivoted QR, region factorisations)
    let jammed = common::shipped("jammed-256.json");
    let jammed = jammed.to_str().unwrap();
    let patches = [
        "sample",
        jammed,
        "--basis",
        "patches",
        "--complement-radius",
        "8",
        "--samples",
        "200",
        "--chains",
        "2",
    ];
    for (what, args, files) in [
        (
            "patches",
            &patches[..],
            &["histograms.csv", "summary.json", "last-sample.csv"][..],
        ),
        (
            "sample",
            &sample[..],
            &["histograms.csv", "summary.json", "last-sample.csv"][..],
        ),
        (
            "threshold",
            &threshold[..],
            &["threshold.json", "extremal-max.csv"][..],
        ),
    ] {
        let one = common::scratch_path(&format!("{what}-t1"));
        let two = common::scratch_path(&format!("{what}-t2"));
        run_args(&one, args, "1");
        run_args(&two, args, "2");
        for f in files {
            assert!(
                read(&one.join(f)) == read(&two.join(f)),
                "{what}: {f} depends on the thread count"
            );
        }
    }
}
