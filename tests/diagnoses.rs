//! Right diagnoses through the real binary (issue 14, items 5, 7, 8, 9, 10): each bad input or
//! setting gets exit 2 and one message naming the file or flag and what is wrong, no panic and
//! no output; diagnostics do not depend on the force unit; zero- and one-dimensional
//! ensembles work on every route. Each case failed (or was accepted) before the fix.

mod common;

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fne(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fne"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("run fne")
}

fn p(x: &Path) -> String {
    x.display().to_string()
}

/// Exit 2, every string of `expect` on stderr, no panic, the cause given once, `out` absent
/// or empty.
fn refused(o: &Output, expect: &[&str], out: Option<&Path>) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!err.contains("caused by"), "one message: {err}");
    for e in expect {
        assert!(err.contains(e), "stderr lacks {e:?}: {err}");
    }
    if let Some(d) = out {
        let empty = std::fs::read_dir(d).map_or(true, |mut it| it.next().is_none());
        assert!(empty, "output left in {}", d.display());
    }
}

fn write_json(dir: &Path, name: &str, v: &Value) -> PathBuf {
    let f = dir.join(name);
    std::fs::write(&f, serde_json::to_string_pretty(v).unwrap()).unwrap();
    f
}

fn shipped(name: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(common::shipped(name)).unwrap()).unwrap()
}

#[test]
fn anisotropy_outside_minus_one_one_is_a_geometry_error() {
    let dir = common::scratch_dir("anisotropy");
    let hex = dir.join("hex.json");
    assert!(fne(&[
        "generate",
        "--quiet",
        "hexagonal",
        "--lx",
        "4",
        "--ly",
        "4",
        "--out",
        &p(&hex)
    ])
    .status
    .success());
    let base: Value = serde_json::from_str(&std::fs::read_to_string(&hex).unwrap()).unwrap();
    for (k, (a, shear, place)) in [
        (2.0, 0.0, "target.anisotropy"),
        (1.0, 0.0, "target.anisotropy"),
        (-1.5, 0.0, "target.anisotropy"),
        (0.8, 0.7, "target.shear"),
    ]
    .into_iter()
    .enumerate()
    {
        let mut v = base.clone();
        v["target"]["anisotropy"] = json!(a);
        v["target"]["shear"] = json!(shear);
        let f = write_json(&dir, &format!("a{k}.json"), &v);
        let out = dir.join(format!("o{k}"));
        let o = fne(&[
            "sample",
            &p(&f),
            "--samples",
            "100",
            "--quiet",
            "--out",
            &p(&out),
        ]);
        refused(&o, &[&p(&f), place], Some(&out));
        refused(&fne(&["info", &p(&f)]), &[&p(&f), place], None);
    }
    // inside the range still works
    let mut v = base.clone();
    v["target"]["anisotropy"] = json!(0.3);
    let f = write_json(&dir, "ok.json", &v);
    assert!(fne(&["info", &p(&f)]).status.success());
}

/// Positions and radii times `s` (walls and targets unchanged).
fn scaled_lengths(v: &Value, s: f64) -> Value {
    let mut v = v.clone();
    for part in v["particles"].as_array_mut().unwrap() {
        part["radius"] = json!(part["radius"].as_f64().unwrap() * s);
        for x in part["position"].as_array_mut().unwrap() {
            *x = json!(x.as_f64().unwrap() * s);
        }
    }
    v
}

#[test]
fn lengths_that_underflow_are_diagnosed_as_such() {
    let dir = common::scratch_dir("underflow");
    for (k, s) in [1e-160, 1e-200, 1e-300].into_iter().enumerate() {
        let f = write_json(
            &dir,
            &format!("s{k}.json"),
            &scaled_lengths(&shipped("snooker-6.json"), s),
        );
        let o = fne(&["info", &p(&f)]);
        refused(&o, &[&p(&f), "underflow", "rescale"], None);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("overlap"), "{err}");
    }
    // 1e-100 is fine
    let f = write_json(
        &dir,
        "fine.json",
        &scaled_lengths(&shipped("snooker-6.json"), 1e-100),
    );
    assert!(fne(&["info", &p(&f)]).status.success());
}

#[test]
fn write_errors_exit_2_with_one_message() {
    let dir = common::scratch_dir("write-errors");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let cases: Vec<Vec<String>> = vec![
        vec![
            "export".into(),
            "geometries/snooker-6.json".into(),
            "--out".into(),
            p(&dir.join("no/such/dir/x.json")),
        ],
        vec![
            "generate".into(),
            "snooker".into(),
            "--rows".into(),
            "3".into(),
            "--out".into(),
            p(&file.join("x.json")),
        ],
        vec![
            "sample".into(),
            "geometries/snooker-3.json".into(),
            "--samples".into(),
            "100".into(),
            "--quiet".into(),
            "--out".into(),
            p(&file),
        ],
        vec![
            "threshold".into(),
            "geometries/hexagonal-16x16.json".into(),
            "--quiet".into(),
            "--out".into(),
            p(&file),
        ],
    ];
    for args in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = fne(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(!err.contains("caused by"), "{args:?}: {err}");
        // one cause at most (the output-dir check refuses some of these before any write,
        // with no OS error at all)
        assert!(err.matches("(os error").count() <= 1, "{args:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn settings_that_cannot_work_are_setting_errors() {
    let dir = common::scratch_dir("settings");
    let hex = dir.join("hex.json");
    assert!(fne(&[
        "generate",
        "--quiet",
        "hexagonal",
        "--lx",
        "4",
        "--ly",
        "4",
        "--out",
        &p(&hex)
    ])
    .status
    .success());
    let hex = p(&hex);
    let out = dir.join("out");
    let o = p(&out);
    let s6 = "geometries/snooker-6.json";
    let sample = |extra: &[&str]| {
        let mut a = vec!["sample", s6, "--samples", "100", "--quiet", "--out", &o];
        a.extend_from_slice(extra);
        fne(&a)
    };
    let scan = |extra: &[&str]| {
        let mut a = vec![
            "scan",
            &hex,
            "--samples",
            "100",
            "--chains",
            "2",
            "--burn-in",
            "10",
            "--quiet",
            "--out",
            &o,
        ];
        a.extend_from_slice(extra);
        fne(&a)
    };
    let cases: Vec<(Output, &[&str])> = vec![
        (
            sample(&["--reflect", "0.5", "--moves", "isotropic"]),
            &["'reflect'", "coordinate"],
        ),
        // isotropic is the default on snooker-6
        (
            sample(&["--reflect", "0.5"]),
            &["'reflect'", "--moves coordinate"],
        ),
        (sample(&["--bins", "100000000"]), &["'bins'", "limit"]),
        (sample(&["--batches", "1000000"]), &["'batches'", "limit"]),
        (sample(&["--chains", "1000000"]), &["'chains'", "limit"]),
        (
            sample(&["--bins", "1000000", "--chains", "8"]),
            &["bins/batches/chains", "bytes", "limit"],
        ),
        (scan(&["--max-windows", "0"]), &["'max-windows'"]),
        (scan(&["--bins-per-window", "0"]), &["'bins_per_window'"]),
        (scan(&["--steps", "0"]), &["'steps'"]),
        (scan(&["--steps", "100000000"]), &["'steps'"]),
    ];
    for (o, expect) in &cases {
        refused(o, expect, Some(&out));
    }
    // coordinate moves with reflection still run
    let ok = sample(&["--reflect", "0.5", "--moves", "coordinate"]);
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
}

/// `--reflect auto` (the default) is 0.9 with coordinate moves and 0 with isotropic ones:
/// the default run is byte for byte the run with that probability given, and summary.json
/// states the probability used; a run with the other probability differs.
#[test]
fn default_reflect_is_point_nine_for_coordinate_moves_and_zero_for_isotropic() {
    let dir = common::scratch_dir("reflect-auto");
    let run = |geom: &str, tag: &str, extra: &[&str]| {
        let out = dir.join(tag);
        let o = p(&out);
        let mut a = vec![
            "sample",
            geom,
            "--samples",
            "200",
            "--chains",
            "2",
            "--burn-in",
            "20",
            "--quiet",
            "--out",
            &o,
        ];
        a.extend_from_slice(extra);
        let r = fne(&a);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let summary: Value =
            serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
        let hist = std::fs::read(out.join("histograms.csv")).unwrap();
        (summary, hist)
    };
    // hexagonal 16x16: the local route, coordinate moves
    let hex = "geometries/hexagonal-16x16.json";
    let (s_auto, h_auto) = run(hex, "hex-auto", &[]);
    let (s_09, h_09) = run(hex, "hex-0.9", &["--reflect", "0.9"]);
    let (_, h_0) = run(hex, "hex-0", &["--reflect", "0"]);
    assert_eq!(s_auto["moves"], "coordinate");
    assert_eq!(s_auto["settings"]["reflect"], "auto");
    assert_eq!(s_auto["reflect"], 0.9);
    assert_eq!(s_09["reflect"], 0.9);
    assert_eq!(h_auto, h_09, "auto is not 0.9 on coordinate moves");
    assert_ne!(h_auto, h_0, "0 and 0.9 gave the same histograms");
    // snooker-6: isotropic moves (D <= 16), where auto means none
    let s6 = "geometries/snooker-6.json";
    let (s_auto, h_auto) = run(s6, "s6-auto", &[]);
    let (_, h_0) = run(s6, "s6-0", &["--reflect", "0"]);
    assert_eq!(s_auto["moves"], "isotropic");
    assert_eq!(s_auto["reflect"], 0.0);
    assert_eq!(h_auto, h_0, "auto is not 0 on isotropic moves");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bins_that_do_not_fit_are_refused_before_anything_is_written() {
    let dir = common::scratch_dir("bins-fast");
    let out = dir.join("out");
    let t0 = std::time::Instant::now();
    let o = fne(&[
        "sample",
        "geometries/snooker-6.json",
        "--bins",
        "100000000",
        "--quiet",
        "--out",
        &p(&out),
    ]);
    refused(&o, &["'bins'"], Some(&out));
    assert!(t0.elapsed().as_secs() < 30);
}

#[test]
fn reserved_class_labels_are_refused() {
    let dir = common::scratch_dir("labels");
    for (k, (label, ok)) in [
        ("all", false),
        ("label:wall", false),
        ("label:x", false),
        ("", false),
        ("a,b", false),
        ("wall", true),
        ("interparticle", true),
        ("rim", true),
    ]
    .into_iter()
    .enumerate()
    {
        let mut v = shipped("snooker-6.json");
        v["contacts"][0]["label"] = json!(label);
        let f = write_json(&dir, &format!("l{k}.json"), &v);
        let o = fne(&["info", &p(&f)]);
        if ok {
            assert!(
                o.status.success(),
                "{label}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
        } else {
            refused(&o, &[&p(&f), "contacts[0].label"], None);
        }
    }
    // a label on a wall contact is checked as well
    let mut v = shipped("snooker-6.json");
    v["walls"][1]["label"] = json!("all");
    let f = write_json(&dir, "wall.json", &v);
    refused(
        &fne(&["info", &p(&f)]),
        &["walls[1].label", "reserved"],
        None,
    );
    // "wall" on an interparticle contact is its own class, apart from the built-in one
    let mut v = shipped("snooker-6.json");
    v["contacts"][0]["label"] = json!("wall");
    let f = write_json(&dir, "wall-label.json", &v);
    let o = fne(&["info", &p(&f), "--json"]);
    let info: Value = serde_json::from_slice(&o.stdout).unwrap();
    let classes = info["classes"].as_array().unwrap();
    let forces = |n: &str| {
        classes
            .iter()
            .find(|c| c["name"] == n)
            .map(|c| c["forces"].clone())
    };
    assert_eq!(forces("label:wall"), Some(json!(1)));
    assert!(forces("wall").is_some());
}

#[test]
fn plot_refuses_empty_histograms_and_bad_forces() {
    let dir = common::scratch_dir("plot");
    let run = dir.join("run");
    assert!(fne(&[
        "sample",
        "geometries/snooker-6.json",
        "--samples",
        "200",
        "--quiet",
        "--out",
        &p(&run)
    ])
    .status
    .success());
    let h = run.join("histograms.csv");
    let header = std::fs::read_to_string(&h)
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    std::fs::write(&h, format!("{header}\n")).unwrap();
    let svg = dir.join("pdf.svg");
    let o = fne(&["plot", "pdf", &p(&run), "--out", &p(&svg)]);
    refused(&o, &["histograms.csv", "no histogram rows"], None);
    assert!(!svg.exists());
    std::fs::write(&h, "").unwrap();
    refused(
        &fne(&["plot", "pdf", &p(&run), "--out", &p(&svg)]),
        &["histograms.csv"],
        None,
    );
    assert!(!svg.exists());

    let n = shipped("snooker-6.json")["contacts"]
        .as_array()
        .unwrap()
        .len()
        + shipped("snooker-6.json")["walls"].as_array().unwrap().len();
    for (k, bad) in ["NaN", "inf", "-0.5", "-inf"].into_iter().enumerate() {
        let mut csv = String::from("contact,force\n");
        for c in 0..n {
            csv.push_str(&format!("{c},{}\n", if c == 2 { bad } else { "1.0" }));
        }
        let f = dir.join(format!("f{k}.csv"));
        std::fs::write(&f, csv).unwrap();
        let svg = dir.join(format!("n{k}.svg"));
        let o = fne(&[
            "plot",
            "network",
            "geometries/snooker-6.json",
            &p(&f),
            "--out",
            &p(&svg),
        ]);
        refused(&o, &[&p(&f)], None);
        assert!(!svg.exists());
    }
}

/// One disk between two walls (D = 0) and one disk in a box of four walls with a total-force
/// target (D = 1: f_left = f_right, f_bottom = f_top, f_left + f_bottom = 2).
fn tiny(dimension_one: bool) -> Value {
    let mut walls = vec![
        json!({"particle": 0, "normal": [1.0, 0.0], "wall": "left"}),
        json!({"particle": 0, "normal": [-1.0, 0.0], "wall": "right"}),
    ];
    let target = if dimension_one {
        walls.push(json!({"particle": 0, "normal": [0.0, 1.0], "wall": "bottom"}));
        walls.push(json!({"particle": 0, "normal": [0.0, -1.0], "wall": "top"}));
        json!({"type": "total_force", "total": 4.0})
    } else {
        json!({"type": "wall_load", "wall": "left", "total": 1.0})
    };
    json!({
        "format": "fne-packing", "version": 1, "name": "tiny", "dimension": 2,
        "particles": [{"position": [0.0, 0.0], "radius": 1.0}],
        "contacts": [], "walls": walls, "target": target
    })
}

#[test]
fn zero_and_one_dimensional_ensembles_on_every_route() {
    let dir = common::scratch_dir("tiny");
    for (d, file) in [(0u64, "d0.json"), (1, "d1.json")] {
        let f = write_json(&dir, file, &tiny(d == 1));
        let info = fne(&["info", &p(&f), "--json"]);
        assert!(info.status.success());
        let v: Value = serde_json::from_slice(&info.stdout).unwrap();
        assert_eq!(v["counts"]["dimension"], json!(d));
        for basis in ["dense", "projected", "auto"] {
            for moves in ["coordinate", "isotropic"] {
                for rounding in ["off", "on"] {
                    let out = dir.join(format!("o-{d}-{basis}-{moves}-{rounding}"));
                    let o = fne(&[
                        "sample",
                        &p(&f),
                        "--basis",
                        basis,
                        "--moves",
                        moves,
                        "--rounding",
                        rounding,
                        "--samples",
                        "400",
                        "--quiet",
                        "--out",
                        &p(&out),
                    ]);
                    let err = String::from_utf8_lossy(&o.stderr).to_string();
                    let tag = format!("D={d} {basis} {moves} rounding {rounding}");
                    // the projected route has isotropic moves and no rounding only: those are
                    // setting errors that say so, on any dimension
                    if basis == "projected" && (moves == "coordinate" || rounding == "on") {
                        refused(&o, &["invalid setting"], None);
                        continue;
                    }
                    assert!(o.status.success(), "{tag}: {err}");
                    let s: Value = serde_json::from_str(
                        &std::fs::read_to_string(out.join("summary.json")).unwrap(),
                    )
                    .unwrap();
                    let all = &s["results"]["classes"][0];
                    let mean = all["mean"].as_f64().unwrap();
                    assert!(
                        // D = 0: f = 1 on both walls; D = 1: four forces summing to 4
                        (mean - 1.0).abs() < 1e-12,
                        "{tag}: mean {mean}"
                    );
                    let (lo, hi) = (
                        all["f_min_seen"].as_f64().unwrap(),
                        all["f_max_seen"].as_f64().unwrap(),
                    );
                    if d == 0 {
                        // a single point: every sample the same network (f = 1 on both walls)
                        assert!(
                            (lo - 1.0).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12,
                            "{tag}: {lo} {hi}"
                        );
                    } else {
                        // f_left = 1 + t, f_bottom = 1 - t, t uniform on [-1, 1]
                        assert!(
                            (-1e-12..0.05).contains(&lo) && hi > 1.95 && hi <= 2.0 + 1e-12,
                            "{tag}: {lo} {hi}"
                        );
                        let var = all["variance"].as_f64().unwrap();
                        // var of 1 + t with t uniform on [-1, 1] is 1/3; 400 x 4 samples
                        assert!((var - 1.0 / 3.0).abs() < 0.05, "{tag}: variance {var}");
                    }
                }
            }
        }
    }
}

/// snooker-3 with its wall load times `scale`.
fn snooker3_scaled(dir: &Path, scale: f64) -> PathBuf {
    let mut v = shipped("snooker-3.json");
    v["target"]["total"] = json!(2.0 * scale);
    write_json(dir, &format!("s3-{scale:e}.json"), &v)
}

#[test]
fn a_tiny_force_unit_does_not_stop_a_target_ess_run_at_its_first_check() {
    let dir = common::scratch_dir("tiny-unit");
    let mut stops = Vec::new();
    for scale in [1.0, 1e-200, 1e-9, 1e200] {
        let f = snooker3_scaled(&dir, scale);
        let out = dir.join(format!("o-{scale:e}"));
        let o = fne(&[
            "sample",
            &p(&f),
            "--target-ess",
            "3000",
            "--quiet",
            "--out",
            &p(&out),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let s: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        let st = &s["results"]["stopping"];
        let checks: Vec<u64> = st["checks"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c[0].as_u64().unwrap())
            .collect();
        assert!(
            checks.len() > 1,
            "scale {scale}: stopped at its first check {checks:?}"
        );
        assert!(
            st["ess_min"].as_f64().is_some_and(|e| e >= 3000.0),
            "scale {scale}: {st}"
        );
        // the second moments' diagnostics exist at every scale
        for c in s["results"]["classes"].as_array().unwrap() {
            assert!(
                c["second_moment_diag"]["ess_bulk"].is_number(),
                "scale {scale}: {c}"
            );
            for b in c["bins"].as_array().unwrap() {
                if b["count"].as_u64().unwrap() > 100 {
                    assert!(
                        b["density_se"].as_f64().unwrap() > 0.0,
                        "scale {scale}: {b}"
                    );
                }
            }
        }
        stops.push((checks, st["stopped_because"].clone()));
    }
    // the same decision at every scale
    for s in &stops[1..] {
        assert_eq!(s, &stops[0]);
    }
}
