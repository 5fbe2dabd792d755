//! Row moves (`--row-moves`, src/nullspace/rows.rs): on an anisotropic triangular lattice the
//! local route with the row-difference directions samples the dense route's ensemble (P(f)
//! bin by bin within 5 combined standard errors; another anisotropy is rejected as the
//! reference); the same seed gives the same bytes; `--resume` keeps the stored setting and
//! refuses a changed one; settings stored without the field read as off; `on` is refused off
//! the local route.

mod common;
use common::max_z;
use fne::constraints::ForceNetwork;
use fne::geometry::generate;
use fne::run::{prepare, BasisKind, BurnInRule, RowMoves, SampleSettings};
use std::path::Path;
use std::process::Command;

fn hex(l: usize, anisotropy: f64) -> ForceNetwork {
    let file = generate::hexagonal_with_anisotropy(l, l, 0.0, 1.0, anisotropy).unwrap();
    ForceNetwork::from_packing(&common::packing_of(file)).unwrap()
}

fn settings(basis: BasisKind, rows: RowMoves, samples: u64, seed: u64) -> SampleSettings {
    SampleSettings {
        burn_in_rule: BurnInRule::Fixed,
        burn_in_sweeps: 1000,
        samples_per_chain: samples,
        chains: 2,
        seed,
        basis,
        row_moves: rows,
        exact_fmax_limit: 0,
        ..Default::default()
    }
}

#[test]
fn row_moves_sample_the_dense_routes_ensemble_on_an_anisotropic_lattice() {
    let (l, a, upper) = (8, 0.4, 4.0);
    let s = settings(BasisKind::Local, RowMoves::On, 20000, 31);
    let (sr, rows) = common::sample_with_upper(hex(l, a), &s, upper);
    let summary = sr.nullspace.row_moves.as_ref().expect("row moves on");
    // 8 rows of bond0, 4 of each diagonal family (their rows wrap twice); only bond0, the
    // family loaded above the mean force (compressive axis along x), gets columns: adjacent
    // pairs 8, rows 2 apart 8, 4 apart 4. With every family (before session 9) it was 32:
    // adjacent 4 + 4 and rows 2 apart 2 + 2 more.
    assert_eq!(
        (
            summary.rows,
            summary.families,
            summary.loaded_families,
            summary.columns
        ),
        (16, 3, 1, 20)
    );
    assert!(summary.residual_scale < 1e-13, "{summary:?}");
    // the rows are appended after the wheels and the coarse hats
    let hats: usize = sr.nullspace.levels().iter().map(|l| l.columns).sum();
    assert_eq!(sr.polytope.n_directions(), hats + 20);
    assert!(rows.final_residual < 1e-11, "{}", rows.final_residual);
    assert!(rows.min_force_seen_relative >= -1e-12);
    let d = settings(BasisKind::Dense, RowMoves::Off, 20000, 32);
    let (sd, dense) = common::sample_with_upper(hex(l, a), &d, upper);
    assert_eq!(sd.nullspace.basis(), BasisKind::Dense);
    assert_eq!(sd.nullspace.dimension, sr.nullspace.dimension);
    for class in ["all", "bond0", "bond60"] {
        let (z, used) = max_z(
            common::class(&dense.classes, class),
            common::class(&rows.classes, class),
        );
        eprintln!("hex {l}x{l} at {a}, {class}: dense vs rows max z {z:.2} over {used} bins");
        assert!(
            used >= 15 && z < 5.0,
            "{class}: max z {z:.2} over {used} bins"
        );
    }
    // the wrong reference: another anisotropy
    let (_, other) = common::sample_with_upper(hex(l, 0.3), &d, upper);
    let (zw, _) = max_z(
        common::class(&other.classes, "bond0"),
        common::class(&rows.classes, "bond0"),
    );
    eprintln!("anisotropy 0.3 vs rows at {a}: max z {zw:.2}");
    assert!(
        zw > 5.0,
        "another anisotropy was not rejected (max z {zw:.2})"
    );
}

#[test]
fn row_moves_auto_follows_the_target_and_on_needs_the_local_route() {
    let auto = settings(BasisKind::Local, RowMoves::Auto, 100, 1);
    let s = prepare(hex(8, 0.25), &auto).unwrap();
    assert!(s.nullspace.row_moves.is_some(), "auto at anisotropy 0.25");
    let s = prepare(hex(8, 0.0), &auto).unwrap();
    assert!(
        s.nullspace.row_moves.is_none(),
        "auto on an isotropic target"
    );
    let off = settings(BasisKind::Local, RowMoves::Off, 100, 1);
    assert!(prepare(hex(8, 0.25), &off)
        .unwrap()
        .nullspace
        .row_moves
        .is_none());
    let on_dense = settings(BasisKind::Dense, RowMoves::On, 100, 1);
    match prepare(hex(8, 0.25), &on_dense).unwrap_err() {
        fne::FneError::Setting { name, problem } => {
            assert_eq!(name, "row-moves");
            assert!(problem.contains("local"), "{problem}");
        }
        other => panic!("{other:?}"),
    }
    // settings stored before the field existed (old checkpoints, summaries) read as off,
    // and off is not written
    let mut v = serde_json::to_value(SampleSettings::default()).unwrap();
    assert!(v.get("row_moves").is_none(), "off is omitted");
    v["row_moves"] = "on".into();
    let on: SampleSettings = serde_json::from_value(v.clone()).unwrap();
    assert_eq!(on.row_moves, RowMoves::On);
    v.as_object_mut().unwrap().remove("row_moves");
    let old: SampleSettings = serde_json::from_value(v).unwrap();
    assert_eq!(old.row_moves, RowMoves::Off);
}

fn fne() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fne"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn ok(c: &mut Command) {
    let o = c.output().expect("run fne");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn same(a: &Path, b: &Path, what: &str) {
    for f in ["histograms.csv", "summary.json", "checkpoint.bin"] {
        let x = std::fs::read(a.join(f)).expect("output");
        let y = std::fs::read(b.join(f)).expect("output");
        assert!(x == y, "{f} differs: {what}");
    }
}

#[test]
fn row_moves_runs_are_reproducible_and_resume_with_the_stored_setting() {
    let d = common::scratch_dir("rows-cli");
    let geo = d.join("hex.json");
    let file = generate::hexagonal_with_anisotropy(12, 12, 0.0, 1.0, 0.3).unwrap();
    std::fs::write(&geo, serde_json::to_string(&file).unwrap()).unwrap();
    let sample_with = |out: &Path, samples: &str, rows: &str| {
        let mut c = fne();
        c.arg("sample").arg(&geo).arg("--out").arg(out).args([
            "--basis",
            "local",
            "--row-moves",
            rows,
            "--chains",
            "2",
            "--seed",
            "7",
            "--burn-in",
            "200",
            "--samples",
            samples,
            "--quiet",
        ]);
        c
    };
    let sample = |out: &Path, samples: &str| sample_with(out, samples, "on");
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    ok(&mut sample(&a, "600"));
    ok(&mut sample(&b, "600"));
    same(&a, &b, "two runs with the same seed");
    let text = std::fs::read_to_string(a.join("summary.json")).unwrap();
    assert!(text.contains("\"row_moves\": \"on\""), "setting in summary");
    assert!(
        text.contains("\"families\": 3") && text.contains("\"loaded_families\": 1"),
        "counts.row_moves in summary"
    );
    // 300 samples, then resumed to 600: the same bytes as the uninterrupted run
    ok(&mut sample(&c, "300"));
    let o = fne()
        .arg("sample")
        .arg("--resume")
        .arg(&c)
        .args(["--row-moves", "off", "--samples", "600", "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("row-moves"), "{err}");
    ok(fne()
        .arg("sample")
        .arg("--resume")
        .arg(&c)
        .args(["--samples", "600", "--quiet"]));
    same(&a, &c, "resumed from 300 to 600 samples vs 600 at once");
    // without the rows the same seed gives another chain
    let e = d.join("e");
    ok(&mut sample_with(&e, "600", "off"));
    let x = std::fs::read(a.join("histograms.csv")).unwrap();
    let y = std::fs::read(e.join("histograms.csv")).unwrap();
    assert!(x != y, "row moves changed nothing");
    let _ = std::fs::remove_dir_all(&d);
}

/// `fne sample` defaults to `--row-moves auto`: the rows are added on an anisotropic lattice
/// (the default run is byte for byte the `--row-moves on` run) and not on an isotropic one.
#[test]
fn fne_sample_adds_rows_by_default_only_under_anisotropic_stress() {
    let d = common::scratch_dir("rows-default");
    let run = |anisotropy: f64, tag: &str, extra: &[&str]| {
        let geo = d.join(format!("hex-{tag}.json"));
        let file = generate::hexagonal_with_anisotropy(8, 8, 0.0, 1.0, anisotropy).unwrap();
        std::fs::write(&geo, serde_json::to_string(&file).unwrap()).unwrap();
        let out = d.join(tag);
        ok(fne()
            .arg("sample")
            .arg(&geo)
            .arg("--out")
            .arg(&out)
            .args(extra)
            .args([
                "--basis",
                "local",
                "--chains",
                "2",
                "--burn-in",
                "50",
                "--samples",
                "200",
                "--quiet",
            ]));
        out
    };
    let auto = run(0.3, "aniso-auto", &[]);
    let on = run(0.3, "aniso-on", &["--row-moves", "on"]);
    let text = std::fs::read_to_string(auto.join("summary.json")).unwrap();
    assert!(text.contains("\"row_moves\": \"auto\""), "{text}");
    assert!(text.contains("\"families\": 3"), "no rows under anisotropy");
    let h = |p: &Path| std::fs::read(p.join("histograms.csv")).unwrap();
    assert!(h(&auto) == h(&on), "auto is not on under anisotropy");
    let iso = run(0.0, "iso-auto", &[]);
    let off = run(0.0, "iso-off", &["--row-moves", "off"]);
    let text = std::fs::read_to_string(iso.join("summary.json")).unwrap();
    assert!(
        !text.contains("\"families\""),
        "rows on an isotropic lattice"
    );
    assert!(
        h(&iso) == h(&off),
        "auto is not off on an isotropic lattice"
    );
    let _ = std::fs::remove_dir_all(&d);
}
