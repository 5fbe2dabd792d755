//! A bounded-time fuzzer over the command-line argument set of every subcommand, through the
//! real binary (issue 14). Each case is a random subcommand with a random subset of its flags
//! and random values (huge, negative, NaN, infinite, empty, unicode, missing or odd files),
//! in a fresh scratch directory. Contract: never exit 101 or print "panicked", never leave a
//! partial output behind a failure (the output directory absent or empty), and finish within
//! the per-case time limit unless the arguments ask for a long run (huge sample counts,
//! which are recorded, not failed).
//!
//! `#[ignore]` tier (it runs for a while): `FNE_FUZZ_SECS=120 cargo test --release --test
//! cli_fuzz -- --ignored --nocapture` (default 60 s; `FNE_FUZZ_SEED` picks the sequence).
//! Findings and the inputs tried are in docs/robustness.md ("CLI argument fuzz").

mod common;

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Per-case time limit.
const CASE_LIMIT: Duration = Duration::from_secs(15);

const NUMBERS: &[&str] = &[
    "0",
    "1",
    "2",
    "3",
    "7",
    "100",
    "-1",
    "-0",
    "0.5",
    "1e-300",
    "1e300",
    "1e308",
    "1e309",
    "NaN",
    "nan",
    "inf",
    "-inf",
    "18446744073709551615",
    "18446744073709551616",
    "9223372036854775807",
    "4294967296",
    "100000000",
    "",
    " ",
    "ü∂",
    "0x10",
    "1/0",
    "0/2",
    "1/2",
    "3/2",
    "2/0",
];

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = [
        "geometries/snooker-3.json",
        "geometries/snooker-6.json",
        "geometries/hexagonal-16x16.json",
        "/dev/null",
        "/nonexistent/file.json",
        "",
        "-",
        ".",
        "Cargo.toml",
        "ü.json",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.push(dir.join("run").display().to_string());
    v
}

/// A subcommand, its positional slots and its flags (name, takes a value).
type Grammar = (&'static str, usize, Vec<(&'static str, bool)>);

/// Every subcommand's [`Grammar`].
fn grammar() -> Vec<Grammar> {
    vec![
        ("info", 1, vec![("--json", false)]),
        (
            "sample",
            1,
            vec![
                ("--samples", true),
                ("--target-ess", true),
                ("--max-samples", true),
                ("--chains", true),
                ("--seed", true),
                ("--burn-in", true),
                ("--thin", true),
                ("--bins", true),
                ("--batches", true),
                ("--moves", true),
                ("--basis", true),
                ("--coarse-levels", true),
                ("--reflect", true),
                ("--rounding", true),
                ("--sweep-moves", true),
                ("--checkpoint-secs", true),
                ("--shard", true),
                ("--resume", true),
                ("--quiet", false),
            ],
        ),
        (
            "scan",
            1,
            vec![
                ("--from", true),
                ("--to", true),
                ("--steps", true),
                ("--windows", true),
                ("--bins-per-window", true),
                ("--max-windows", true),
                ("--shared-fraction", true),
                ("--min-shared", true),
                ("--fixed-windows", false),
                ("--samples", true),
                ("--chains", true),
                ("--seed", true),
                ("--burn-in", true),
                ("--quiet", false),
            ],
        ),
        (
            "threshold",
            1,
            vec![("--angle", true), ("--bisect", false), ("--quiet", false)],
        ),
        (
            "random",
            0,
            vec![
                ("--like", true),
                ("--kind", true),
                ("--entries", true),
                ("--realizations", true),
                ("--seed", true),
                ("--samples", true),
                ("--chains", true),
                ("--burn-in", true),
                ("--x-max", true),
                ("--x-bins", true),
                ("--fine-bins", true),
                ("--quiet", false),
            ],
        ),
        ("export", 1, vec![("--basis-out", true)]),
        ("merge", 2, vec![("--quiet", false)]),
        (
            "plot pdf",
            1,
            vec![
                ("--log", false),
                ("--scaled", false),
                ("--classes", true),
                ("--exact", true),
                ("--title", true),
            ],
        ),
        (
            "plot tail",
            1,
            vec![("--classes", true), ("--guides", true)],
        ),
        ("plot network", 2, vec![("--title", true)]),
        ("generate snooker", 0, vec![("--rows", true)]),
        (
            "generate hexagonal",
            0,
            vec![
                ("--lx", true),
                ("--ly", true),
                ("--angle", true),
                ("--pressure", true),
            ],
        ),
        (
            "generate jammed",
            0,
            vec![
                ("--n", true),
                ("--dim", true),
                ("--radii", true),
                ("--phi", true),
                ("--dphi", true),
                ("--seed", true),
            ],
        ),
        (
            "generate diluted",
            0,
            vec![("--n", true), ("--seed", true), ("--dilution", true)],
        ),
    ]
}

const WORDS: &[&str] = &[
    "dense",
    "local",
    "projected",
    "auto",
    "coordinate",
    "isotropic",
    "on",
    "off",
    "all",
    "wall",
    "directions,sparse",
    "none",
    "uniform",
    "gaussian,cauchy",
    "bidisperse",
    "power:2:1",
    "",
    "ü",
    "1:2",
    "boltzmann:3:1",
];

/// Flags whose values are words or paths; the others take numbers (mostly).
const WORD_FLAGS: &[&str] = &[
    "--moves",
    "--basis",
    "--rounding",
    "--kind",
    "--entries",
    "--radii",
    "--exact",
    "--classes",
    "--guides",
    "--title",
    "--resume",
    "--like",
    "--basis-out",
    "--shard",
];

fn value(flag: &str, rng: &mut Xoshiro256PlusPlus, files: &[String]) -> String {
    if !WORD_FLAGS.contains(&flag) && rng.random_bool(0.85) {
        return NUMBERS[rng.random_range(0..NUMBERS.len())].to_string();
    }
    if flag == "--resume" || flag == "--like" {
        return files[rng.random_range(0..files.len())].clone();
    }
    match rng.random_range(0..3) {
        0 => NUMBERS[rng.random_range(0..NUMBERS.len())].to_string(),
        1 => WORDS[rng.random_range(0..WORDS.len())].to_string(),
        _ => files[rng.random_range(0..files.len())].clone(),
    }
}

/// Whether the arguments ask for a long run (a timeout is then not a finding).
fn asks_for_long_run(args: &[String]) -> bool {
    args.windows(2).any(|w| {
        let big = w[1].parse::<f64>().is_ok_and(|x| x >= 1e5);
        big && [
            "--samples",
            "--burn-in",
            "--thin",
            "--max-samples",
            "--sweep-moves",
            "--realizations",
            "--steps",
            "--windows",
            "--max-windows",
            "--rows",
            "--lx",
            "--ly",
            "--n",
            "--target-ess",
            "--min-shared",
            "--coarse-levels",
            "--fine-bins",
            "--chains",
        ]
        .contains(&w[0].as_str())
    })
}

#[test]
#[ignore]
fn cli_arguments_never_panic_hang_or_leave_partial_output() {
    let secs: u64 = std::env::var("FNE_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let seed: u64 = std::env::var("FNE_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let g = grammar();
    let t0 = Instant::now();
    let (mut cases, mut ok, mut refused, mut long) = (0usize, 0usize, 0usize, Vec::new());
    let mut findings = Vec::new();
    let base = common::scratch_dir("cli-fuzz");
    // every case runs in the scratch directory, on copies of the shipped files: a path the
    // fuzzer gives to an output flag (e.g. --basis-out geometries/snooker-6.json) must not
    // reach the repository
    let repo = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::create_dir_all(base.join("geometries")).unwrap();
    for g in ["snooker-3.json", "snooker-6.json", "hexagonal-16x16.json"] {
        std::fs::copy(
            repo.join("geometries").join(g),
            base.join("geometries").join(g),
        )
        .unwrap();
    }
    std::fs::copy(repo.join("Cargo.toml"), base.join("Cargo.toml")).unwrap();
    // a finished run for --resume, merge and plot
    let run = base.join("run");
    let st = Command::new(env!("CARGO_BIN_EXE_fne"))
        .current_dir(&base)
        .args([
            "sample",
            "geometries/snooker-6.json",
            "--samples",
            "200",
            "--quiet",
            "--out",
        ])
        .arg(&run)
        .status()
        .unwrap();
    assert!(st.success());
    let fs = files(&base);
    while t0.elapsed().as_secs() < secs {
        cases += 1;
        let dir = base.join(format!("c{cases}"));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("out");
        let (cmd, npos, flags) = &g[rng.random_range(0..g.len())];
        let mut args: Vec<String> = cmd.split(' ').map(String::from).collect();
        for _ in 0..*npos {
            if rng.random_bool(0.9) {
                args.push(fs[rng.random_range(0..fs.len())].clone());
            }
        }
        for (f, takes) in flags {
            if rng.random_bool(0.3) {
                args.push(f.to_string());
                if *takes {
                    args.push(value(f, &mut rng, &fs));
                }
            }
        }
        if rng.random_bool(0.9) && !cmd.starts_with("info") && !cmd.starts_with("threshold") {
            args.push("--out".into());
            args.push(if cmd.starts_with("plot") {
                dir.join("out/f.svg").display().to_string()
            } else if cmd.starts_with("generate") || cmd.starts_with("export") {
                if rng.random_bool(0.2) {
                    "-".into()
                } else {
                    out.join("p.json").display().to_string()
                }
            } else {
                out.display().to_string()
            });
        }
        let mut child = Command::new(env!("CARGO_BIN_EXE_fne"))
            .current_dir(&base)
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let started = Instant::now();
        let status = loop {
            if let Some(s) = child.try_wait().unwrap() {
                break Some(s);
            }
            if started.elapsed() > CASE_LIMIT {
                let _ = child.kill();
                let _ = child.wait();
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        let mut err = String::new();
        if let Some(mut e) = child.stderr.take() {
            use std::io::Read;
            let _ = e.read_to_string(&mut err);
        }
        match status {
            None if asks_for_long_run(&args) => long.push(args.join(" ")),
            None => findings.push(format!("timeout: fne {}", args.join(" "))),
            Some(s) if s.code() == Some(101) || err.contains("panicked") => {
                findings.push(format!("panic: fne {}\n{err}", args.join(" ")))
            }
            Some(s) if s.success() => ok += 1,
            Some(s) => {
                refused += 1;
                let partial = std::fs::read_dir(&out).is_ok_and(|mut it| it.next().is_some());
                if partial {
                    findings.push(format!(
                        "partial output after exit {:?}: fne {}",
                        s.code(),
                        args.join(" ")
                    ));
                }
                if s.code() != Some(2) {
                    findings.push(format!(
                        "exit {:?}: fne {}\n{err}",
                        s.code(),
                        args.join(" ")
                    ));
                }
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
    eprintln!(
        "cli fuzz: {cases} cases in {:.0} s (seed {seed}): {ok} ran, {refused} refused, {} long runs stopped at {} s, {} findings",
        t0.elapsed().as_secs_f64(),
        long.len(),
        CASE_LIMIT.as_secs(),
        findings.len()
    );
    for l in &long {
        eprintln!("long run (not a finding): fne {l}");
    }
    for f in &findings {
        eprintln!("FINDING {f}");
    }
    let _ = std::fs::remove_dir_all(&base);
    assert!(findings.is_empty(), "{} findings", findings.len());
}
