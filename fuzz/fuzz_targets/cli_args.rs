//! Fuzz the whole command line in process: the input is an argument vector (one argument per
//! line, any bytes), run through the real CLI (`src/cli`, compiled into this target) from
//! clap's parsing through settings validation to the subcommand itself. Contract: an exit
//! code, never a panic.
//!
//! The CLI runs in a scratch directory restored before every input: copies of
//! geometries/snooker-3.json and snooker-6.json, `hex.json` (`fne generate hexagonal --lx 3
//! --ly 4`: periodic, with a stress target, for threshold, scan and yield) and a finished 2-chain
//! run of snooker-3 in `run/` (for --resume, merge and plot). Seeds: `fuzz/seed-corpus.sh`.
//!
//! So that nothing outside it is touched and each input finishes quickly, an input is skipped
//! when an argument starts with `/`, contains `=/` or `..`, or holds a number above 100 in
//! absolute value (between `=`, `,`, `/` and `:`): huge sizes and sample counts would run as
//! long as they ask. Those are covered by tests/cli_fuzz.rs through the binary, with a per-case
//! time limit. Also skipped: `scan` without `--samples` (the default scan of hex.json takes 3 s
//! in release and 40-90 s in this instrumented build, which held the first runs at ~10
//! inputs/s; tests/scan.rs and the golden tests run default scans). Threads: 1.
#![no_main]

#[allow(dead_code)]
#[path = "../../src/cli/mod.rs"]
mod cli;

use libfuzzer_sys::fuzz_target;
use std::ffi::OsString;
use std::os::unix::ffi::OsStringExt;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const LIMIT: f64 = 100.0;

/// The pristine fixtures (built once) and the scratch directory the CLI runs in (the cwd).
struct Dirs {
    pristine: PathBuf,
    scratch: PathBuf,
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("scratch dir");
    for e in std::fs::read_dir(from).expect("fixture dir") {
        let e = e.expect("fixture entry");
        let t = to.join(e.file_name());
        if e.file_type().expect("file type").is_dir() {
            copy_tree(&e.path(), &t);
        } else {
            std::fs::copy(e.path(), &t).expect("copy fixture");
        }
    }
}

fn dirs() -> &'static Dirs {
    static DIRS: OnceLock<Dirs> = OnceLock::new();
    DIRS.get_or_init(|| {
        // SAFETY: set once, before the CLI or rayon start any thread.
        unsafe { std::env::set_var("RAYON_NUM_THREADS", "1") };
        let base = std::env::temp_dir().join(format!("fne-fuzz-cli-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let pristine = base.join("pristine");
        let scratch = base.join("scratch");
        std::fs::create_dir_all(&pristine).expect("fixture dir");
        let geo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometries");
        for g in ["snooker-3.json", "snooker-6.json"] {
            std::fs::copy(geo.join(g), pristine.join(g)).expect("copy geometry");
        }
        std::env::set_current_dir(&pristine).expect("cd fixtures");
        let made = cli::main_from([
            "fne",
            "generate",
            "hexagonal",
            "--lx",
            "3",
            "--ly",
            "4",
            "--out",
            "hex.json",
            "--quiet",
        ]);
        assert!(
            pristine.join("hex.json").is_file(),
            "fixture hex.json: {made:?}"
        );
        let made = cli::main_from([
            "fne",
            "sample",
            "snooker-3.json",
            "--out",
            "run",
            "--samples",
            "50",
            "--chains",
            "2",
            "--quiet",
        ]);
        assert!(
            pristine.join("run/summary.json").is_file(),
            "fixture run: {made:?}"
        );
        copy_tree(&pristine, &scratch);
        std::env::set_current_dir(&scratch).expect("cd scratch");
        Dirs { pristine, scratch }
    })
}

/// Empty the scratch directory and copy the fixtures back.
fn restore(d: &Dirs) {
    if let Ok(entries) = std::fs::read_dir(&d.scratch) {
        for e in entries.flatten() {
            let p = e.path();
            let _ = if e.file_type().is_ok_and(|t| t.is_dir()) {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
        }
    }
    copy_tree(&d.pristine, &d.scratch);
}

/// Whether an argument could reach outside the scratch directory or ask for a long run.
fn unsafe_arg(a: &[u8]) -> bool {
    if a.first() == Some(&b'/') || a.windows(2).any(|w| w == b"=/" || w == b"..") {
        return true;
    }
    String::from_utf8_lossy(a)
        .split(['=', ',', '/', ':'])
        .filter_map(|t| t.trim().parse::<f64>().ok())
        .any(|x| x.is_finite() && x.abs() > LIMIT)
}

fuzz_target!(|data: &[u8]| {
    let args: Vec<&[u8]> = data.split(|&b| b == b'\n').collect();
    if args.len() > 64 || args.iter().any(|a| unsafe_arg(a)) {
        return;
    }
    if args.first() == Some(&&b"scan"[..]) && !args.iter().any(|a| a.starts_with(b"--samples")) {
        return;
    }
    let d = dirs();
    restore(d);
    let argv = std::iter::once(OsString::from("fne"))
        .chain(args.iter().map(|a| OsString::from_vec(a.to_vec())));
    let _ = cli::main_from(argv);
});
