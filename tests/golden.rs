//! Golden outputs: every file the `fne` binary writes (packings, info, histograms.csv,
//! summary.json, last-sample.csv, threshold and extremal networks, scan and random outputs,
//! exports, merged shards, SVG figures) for the shipped geometries at fixed seeds, pinned
//! against `tests/golden/`. A refactoring must leave all of them unchanged.
//!
//! - Texts are compared token by token: non-numeric text exactly, numbers to a relative
//!   1e-6 (plus 1e-9 absolute, for round-off values such as residuals of 1e-16), so that a
//!   different CPU (another SIMD path in faer) does not fail the test while any change of
//!   algorithm, random stream or format does. `FNE_GOLDEN_EXACT=1` demands identical bytes
//!   (use it on one machine before and after a change).
//! - Not pinned: `timing.json` (seconds) and `checkpoint.bin` (holds the geometry's absolute
//!   path; resume and merge are pinned through their outputs and by tests/resume.rs).
//! - `FNE_BLESS=1 cargo test --release --test golden` rewrites `tests/golden/` (only when an
//!   output is meant to change; say why in the commit).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

/// One command of the binary. `$R` in an argument is the scratch root; `out` is the case's
/// output (a directory, or a file when `out_is_file`), also reachable as `$R/<name>`.
struct Case {
    name: &'static str,
    args: &'static [&'static str],
    /// Pin stdout (with the scratch root replaced by `$R`) as `stdout.txt`.
    stdout: bool,
}

const fn case(name: &'static str, args: &'static [&'static str]) -> Case {
    Case {
        name,
        args,
        stdout: false,
    }
}

const fn printed(name: &'static str, args: &'static [&'static str]) -> Case {
    Case {
        name,
        args,
        stdout: true,
    }
}

const SHIPPED: [&str; 8] = [
    "snooker-3",
    "snooker-6",
    "snooker-10",
    "hexagonal-16x16",
    "diluted-16x16",
    "tetrahedron-3d",
    "fcc-2",
    "jammed-256",
];

fn cases() -> Vec<Case> {
    let mut v = vec![
        // Generators.
        case(
            "gen-snooker",
            &[
                "generate",
                "--quiet",
                "snooker",
                "--rows",
                "3",
                "--out",
                "$R/gen-snooker/p.json",
            ],
        ),
        case(
            "gen-hexagonal",
            &[
                "generate",
                "--quiet",
                "hexagonal",
                "--lx",
                "4",
                "--ly",
                "4",
                "--angle",
                "15",
                "--out",
                "$R/gen-hexagonal/p.json",
            ],
        ),
        case(
            "gen-tetrahedron",
            &[
                "generate",
                "--quiet",
                "tetrahedron",
                "--out",
                "$R/gen-tetrahedron/p.json",
            ],
        ),
        case(
            "gen-diluted",
            &[
                "generate",
                "--quiet",
                "diluted",
                "--n",
                "8",
                "--dilution",
                "0.1",
                "--seed",
                "3",
                "--out",
                "$R/gen-diluted/p.json",
            ],
        ),
        case(
            "gen-jammed",
            &[
                "generate",
                "--quiet",
                "jammed",
                "--n",
                "64",
                "--seed",
                "1",
                "--out",
                "$R/gen-jammed/p.json",
            ],
        ),
        case(
            "gen-fcc",
            &[
                "generate",
                "--quiet",
                "fcc",
                "--n",
                "2",
                "--six-rows",
                "--out",
                "$R/gen-fcc/p.json",
            ],
        ),
    ];
    // info (text and JSON) and a default-settings sample of every shipped geometry.
    for g in SHIPPED {
        let path: &'static str = Box::leak(format!("geometries/{g}.json").into_boxed_str());
        let info: &'static str = Box::leak(format!("info-{g}").into_boxed_str());
        let info_json: &'static str = Box::leak(format!("info-json-{g}").into_boxed_str());
        let sample: &'static str = Box::leak(format!("sample-{g}").into_boxed_str());
        let out: &'static str = Box::leak(format!("$R/sample-{g}").into_boxed_str());
        v.push(printed(
            info,
            Box::leak(vec!["info", path].into_boxed_slice()),
        ));
        v.push(printed(
            info_json,
            Box::leak(vec!["info", "--json", path].into_boxed_slice()),
        ));
        v.push(case(
            sample,
            Box::leak(
                vec![
                    "sample",
                    path,
                    "--samples",
                    "1000",
                    "--chains",
                    "2",
                    "--quiet",
                    "--out",
                    out,
                ]
                .into_boxed_slice(),
            ),
        ));
    }
    v.extend([
        // Sampler variants.
        printed(
            "sample-printed",
            &[
                "sample",
                "geometries/snooker-6.json",
                "--samples",
                "1000",
                "--out",
                "$R/sample-printed",
            ],
        ),
        case(
            "sample-coordinate",
            &[
                "sample",
                "geometries/snooker-6.json",
                "--moves",
                "coordinate",
                "--samples",
                "1000",
                "--seed",
                "7",
                "--quiet",
                "--out",
                "$R/sample-coordinate",
            ],
        ),
        case(
            "sample-reflect",
            &[
                "sample",
                "geometries/hexagonal-16x16.json",
                "--reflect",
                "0.9",
                "--samples",
                "500",
                "--chains",
                "2",
                "--quiet",
                "--out",
                "$R/sample-reflect",
            ],
        ),
        case(
            "sample-dense",
            &[
                "sample",
                "geometries/hexagonal-16x16.json",
                "--basis",
                "dense",
                "--samples",
                "300",
                "--chains",
                "2",
                "--quiet",
                "--out",
                "$R/sample-dense",
            ],
        ),
        case(
            "sample-projected",
            &[
                "sample",
                "geometries/hexagonal-16x16.json",
                "--basis",
                "projected",
                "--samples",
                "200",
                "--chains",
                "2",
                "--burn-in",
                "20",
                "--quiet",
                "--out",
                "$R/sample-projected",
            ],
        ),
        case(
            "sample-local",
            &[
                "sample",
                "geometries/hexagonal-16x16.json",
                "--basis",
                "local",
                "--coarse-levels",
                "2",
                "--samples",
                "500",
                "--chains",
                "2",
                "--quiet",
                "--out",
                "$R/sample-local",
            ],
        ),
        case(
            "sample-rounding",
            &[
                "sample",
                "geometries/jammed-256.json",
                "--rounding",
                "on",
                "--samples",
                "300",
                "--chains",
                "2",
                "--quiet",
                "--out",
                "$R/sample-rounding",
            ],
        ),
        case(
            "sample-target-ess",
            &[
                "sample",
                "geometries/snooker-6.json",
                "--target-ess",
                "300",
                "--samples",
                "200",
                "--max-samples",
                "20000",
                "--thin",
                "2",
                "--bins",
                "20",
                "--batches",
                "10",
                "--quiet",
                "--out",
                "$R/sample-target-ess",
            ],
        ),
        case(
            "sample-sweep-moves",
            &[
                "sample",
                "geometries/fcc-2.json",
                "--sweep-moves",
                "7",
                "--samples",
                "500",
                "--chains",
                "3",
                "--seed",
                "5",
                "--quiet",
                "--out",
                "$R/sample-sweep-moves",
            ],
        ),
        // Shards and their merge.
        case(
            "shard-0",
            &[
                "sample",
                "geometries/snooker-6.json",
                "--samples",
                "800",
                "--shard",
                "0/2",
                "--quiet",
                "--out",
                "$R/shard-0",
            ],
        ),
        case(
            "shard-1",
            &[
                "sample",
                "geometries/snooker-6.json",
                "--samples",
                "800",
                "--shard",
                "1/2",
                "--quiet",
                "--out",
                "$R/shard-1",
            ],
        ),
        case(
            "merge",
            &[
                "merge",
                "$R/shard-0",
                "$R/shard-1",
                "--quiet",
                "--out",
                "$R/merge",
            ],
        ),
        // Thresholds.
        printed(
            "threshold-hexagonal",
            &[
                "threshold",
                "geometries/hexagonal-16x16.json",
                "--angle",
                "15",
                "--out",
                "$R/threshold-hexagonal",
            ],
        ),
        printed(
            "threshold-diluted",
            &[
                "threshold",
                "geometries/diluted-16x16.json",
                "--bisect",
                "--out",
                "$R/threshold-diluted",
            ],
        ),
        printed(
            "threshold-jammed",
            &[
                "threshold",
                "geometries/jammed-256.json",
                "--out",
                "$R/threshold-jammed",
            ],
        ),
        // Yield surface of the diluted lattice (every 5 degrees).
        case(
            "yield-diluted",
            &[
                "yield",
                "geometries/diluted-16x16.json",
                "--angles",
                "0:180:5",
                "--quiet",
                "--out",
                "$R/yield-diluted",
            ],
        ),
        // Scan on a small lattice (adaptive and fixed windows).
        case(
            "scan",
            &[
                "scan",
                "$R/gen-hexagonal/p.json",
                "--steps",
                "3",
                "--windows",
                "4",
                "--samples",
                "300",
                "--chains",
                "2",
                "--burn-in",
                "50",
                "--quiet",
                "--out",
                "$R/scan",
            ],
        ),
        case(
            "scan-fixed",
            &[
                "scan",
                "$R/gen-hexagonal/p.json",
                "--steps",
                "2",
                "--windows",
                "3",
                "--fixed-windows",
                "--samples",
                "2000",
                "--chains",
                "2",
                "--burn-in",
                "50",
                "--quiet",
                "--out",
                "$R/scan-fixed",
            ],
        ),
        // Umbrella windows on one force (fne tail) of the 6-disk triangle.
        case(
            "tail",
            &[
                "tail",
                "geometries/snooker-6.json",
                "--class",
                "typeI",
                "--down-to",
                "1e-6",
                "--samples",
                "300",
                "--chains",
                "2",
                "--burn-in",
                "20",
                "--quiet",
                "--out",
                "$R/tail",
            ],
        ),
        // Random matrices.
        printed(
            "random",
            &[
                "random",
                "--like",
                "geometries/snooker-6.json",
                "--realizations",
                "2",
                "--samples",
                "500",
                "--out",
                "$R/random",
            ],
        ),
        case(
            "random-entries",
            &[
                "random",
                "--like",
                "geometries/snooker-10.json",
                "--kind",
                "sparse,dense",
                "--entries",
                "gaussian,cauchy",
                "--realizations",
                "2",
                "--samples",
                "300",
                "--seed",
                "4",
                "--quiet",
                "--out",
                "$R/random-entries",
            ],
        ),
        // Exports.
        case(
            "export-snooker",
            &[
                "export",
                "geometries/snooker-6.json",
                "--out",
                "$R/export-snooker/polytope.json",
            ],
        ),
        case(
            "export-hexagonal",
            &[
                "export",
                "geometries/hexagonal-16x16.json",
                "--out",
                "$R/export-hexagonal/polytope.json",
                "--basis-out",
                "$R/export-hexagonal/basis.json",
            ],
        ),
        // Figures.
        case(
            "plot-pdf",
            &[
                "plot",
                "--quiet",
                "pdf",
                "$R/sample-snooker-6",
                "--out",
                "$R/plot-pdf/pdf.svg",
                "--title",
                "golden",
            ],
        ),
        case(
            "plot-pdf-exact",
            &[
                "plot",
                "--quiet",
                "pdf",
                "$R/sample-snooker-3",
                "--log",
                "--exact",
                "snooker3-interparticle,snooker3-wall",
                "--out",
                "$R/plot-pdf-exact/pdf.svg",
            ],
        ),
        case(
            "plot-pdf-scaled",
            &[
                "plot",
                "--quiet",
                "pdf",
                "$R/sample-jammed-256",
                "--scaled",
                "--classes",
                "small-small,large-large",
                "--out",
                "$R/plot-pdf-scaled/pdf.svg",
            ],
        ),
        case(
            "plot-tail",
            &[
                "plot",
                "--quiet",
                "tail",
                "$R/sample-snooker-6",
                "--out",
                "$R/plot-tail/tail.svg",
            ],
        ),
        case(
            "plot-omega",
            &[
                "plot",
                "--quiet",
                "omega",
                "$R/scan",
                "--out",
                "$R/plot-omega/omega.svg",
            ],
        ),
        case(
            "plot-network",
            &[
                "plot",
                "--quiet",
                "network",
                "geometries/hexagonal-16x16.json",
                "--forces",
                "$R/threshold-hexagonal/extremal-max.csv",
                "--out",
                "$R/plot-network/network.svg",
            ],
        ),
    ]);
    v
}

/// Files of a case's output that are not pinned.
fn unpinned(name: &str) -> bool {
    matches!(name, "timing.json" | "checkpoint.bin")
}

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run_all(root: &Path) -> Vec<(String, String, Vec<u8>)> {
    let rs = root.to_str().expect("utf-8 scratch path");
    let mut produced = Vec::new();
    for c in cases() {
        let args: Vec<String> = c.args.iter().map(|a| a.replace("$R", rs)).collect();
        let dir = root.join(c.name);
        std::fs::create_dir_all(&dir).expect("case dir");
        let out = Command::new(env!("CARGO_BIN_EXE_fne"))
            .args(&args)
            .current_dir(repo())
            .output()
            .expect("run fne");
        assert!(
            out.status.success(),
            "case {} ({}) failed: {}",
            c.name,
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
        if c.stdout {
            let text = String::from_utf8_lossy(&out.stdout).replace(rs, "$R");
            produced.push((
                c.name.to_string(),
                "stdout.txt".to_string(),
                text.into_bytes(),
            ));
        }
        let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap_or_else(|e| panic!("case {}: no output in {}: {e}", c.name, dir.display()))
            .map(|e| e.expect("dir entry").path())
            .collect();
        files.sort();
        for f in files {
            let n = f
                .file_name()
                .and_then(|n| n.to_str())
                .expect("file name")
                .to_string();
            if unpinned(&n) {
                continue;
            }
            let bytes = std::fs::read(&f).expect("read output");
            let text = String::from_utf8(bytes.clone())
                .map(|t| t.replace(rs, "$R").into_bytes())
                .unwrap_or(bytes);
            produced.push((c.name.to_string(), n, text));
        }
    }
    produced
}

/// A number at the start of `s`: sign, digits, fraction, exponent (at least one digit).
fn number_len(s: &[u8]) -> usize {
    let mut i = 0;
    if i < s.len() && (s[i] == b'-' || s[i] == b'+') {
        i += 1;
    }
    let d0 = i;
    while i < s.len() && s[i].is_ascii_digit() {
        i += 1;
    }
    if i < s.len() && s[i] == b'.' {
        i += 1;
        while i < s.len() && s[i].is_ascii_digit() {
            i += 1;
        }
    }
    if !s[d0..i].iter().any(u8::is_ascii_digit) {
        return 0;
    }
    if i < s.len() && (s[i] == b'e' || s[i] == b'E') {
        let mut j = i + 1;
        if j < s.len() && (s[j] == b'-' || s[j] == b'+') {
            j += 1;
        }
        let e0 = j;
        while j < s.len() && s[j].is_ascii_digit() {
            j += 1;
        }
        if j > e0 {
            i = j;
        }
    }
    i
}

/// Text split into (is_number, token) runs.
fn tokens(s: &[u8]) -> Vec<(bool, &[u8])> {
    let mut out = Vec::new();
    let mut i = 0;
    let mut text_start = 0;
    while i < s.len() {
        let prev_is_word = i > 0 && (s[i - 1].is_ascii_alphanumeric() || s[i - 1] == b'_');
        let n = if prev_is_word { 0 } else { number_len(&s[i..]) };
        if n > 0 {
            if text_start < i {
                out.push((false, &s[text_start..i]));
            }
            out.push((true, &s[i..i + n]));
            i += n;
            text_start = i;
        } else {
            i += 1;
        }
    }
    if text_start < s.len() {
        out.push((false, &s[text_start..]));
    }
    out
}

/// None when `a` and `b` agree (text exactly, numbers to rel 1e-6 + abs 1e-9); else where not.
fn differ(a: &[u8], b: &[u8]) -> Option<String> {
    let (ta, tb) = (tokens(a), tokens(b));
    for (k, (x, y)) in ta.iter().zip(&tb).enumerate() {
        let same = match (x, y) {
            ((true, p), (true, q)) => {
                let p: f64 = std::str::from_utf8(p).ok()?.parse().ok()?;
                let q: f64 = std::str::from_utf8(q).ok()?.parse().ok()?;
                (p - q).abs() <= 1e-6 * p.abs().max(q.abs()) + 1e-9
            }
            ((false, p), (false, q)) => p == q,
            _ => false,
        };
        if !same {
            return Some(format!(
                "token {k}: golden {:?} vs now {:?}",
                String::from_utf8_lossy(x.1),
                String::from_utf8_lossy(y.1)
            ));
        }
    }
    (ta.len() != tb.len()).then(|| format!("{} tokens vs {}", ta.len(), tb.len()))
}

#[test]
fn every_output_matches_its_golden_copy() {
    let root = std::env::temp_dir().join(format!("fne-golden-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).expect("scratch dir");
    let produced = run_all(&root);
    let golden = repo().join("tests/golden");
    let exact = std::env::var_os("FNE_GOLDEN_EXACT").is_some();
    if std::env::var_os("FNE_BLESS").is_some() {
        let _ = std::fs::remove_dir_all(&golden);
        for (c, n, bytes) in &produced {
            std::fs::create_dir_all(golden.join(c)).expect("golden dir");
            std::fs::write(golden.join(c).join(n), bytes).expect("write golden");
        }
    }
    let mut problems = Vec::new();
    let mut now: BTreeSet<(String, String)> = BTreeSet::new();
    for (c, n, bytes) in &produced {
        now.insert((c.clone(), n.clone()));
        let g = golden.join(c).join(n);
        match std::fs::read(&g) {
            Err(_) => problems.push(format!("{c}/{n}: new output, no golden copy")),
            Ok(want) if exact && want != *bytes => {
                problems.push(format!("{c}/{n}: bytes differ (FNE_GOLDEN_EXACT)"))
            }
            Ok(want) => {
                if let Some(d) = differ(&want, bytes) {
                    problems.push(format!("{c}/{n}: {d}"));
                }
            }
        }
    }
    for entry in std::fs::read_dir(&golden).expect("tests/golden") {
        let c = entry.expect("entry").path();
        for f in std::fs::read_dir(&c).expect("case dir") {
            let f = f.expect("entry").path();
            let key = (
                c.file_name().unwrap().to_string_lossy().to_string(),
                f.file_name().unwrap().to_string_lossy().to_string(),
            );
            if !now.contains(&key) {
                problems.push(format!(
                    "{}/{}: golden output no longer written",
                    key.0, key.1
                ));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(
        problems.is_empty(),
        "{} outputs differ from tests/golden:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn the_comparison_rejects_a_changed_number_and_a_changed_word() {
    let a = b"class,mean\nall,0.788675,1.2e-3\n";
    assert!(differ(a, a).is_none());
    assert!(differ(a, b"class,mean\nall,0.7886750000001,1.2e-3\n").is_none());
    assert!(differ(a, b"class,mean\nall,0.788676,1.2e-3\n").is_some());
    assert!(differ(a, b"class,mean\nwall,0.788675,1.2e-3\n").is_some());
    assert!(differ(a, b"class,mean\nall,0.788675,1.2e-3\nx\n").is_some());
    // Words with digits are text, not numbers.
    assert!(differ(b"snooker-6 x2", b"snooker-7 x2").is_some());
}
