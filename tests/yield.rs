//! The yield surface (`fne yield`, `fne::studies::yield_surface`): the lattice's τ_c(θ)
//! against the closed form of docs/threshold.md at every degree and two sizes, φ = arcsin τ_c,
//! agreement of the polygon with cold threshold LPs at every sampled angle (zero shear and the
//! target's own shear), rejection of wrong closed forms, ensembles, and bad input.

mod common;

use fne::geometry::generate::hexagonal;
use fne::geometry::Packing;
use fne::studies::threshold::{threshold, ThresholdSettings};
use fne::studies::yield_surface::{
    ensemble_yield, lattice_closed_form, target_shear, yield_surface, AngleRange, EnsembleSpec,
    Need, SectionShear, YieldSettings,
};
use std::path::Path;
use std::process::{Command, Output};

/// Agreement with the closed form (the brief's 1e-7; the support LPs run at clarabel
/// tolerance 1e-12 and reach the closed form to ~1e-11).
const CLOSED_TOL: f64 = 1e-7;
/// Agreement with cold threshold LPs (vertex values, exact to round-off).
const COLD_TOL: f64 = 1e-9;

fn fne(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fne"))
        .args(args)
        .output()
        .expect("run fne")
}

fn lattice(n: usize, angle: f64) -> Packing {
    Packing::from_file(hexagonal(n, n, angle, 1.0).unwrap(), Path::new("lattice")).unwrap()
}

/// Largest deviation of the surface's (τ_min, τ_max) from `reference` over the angles.
fn worst_deviation(rows: &[(f64, f64, f64)], reference: impl Fn(f64) -> (f64, f64)) -> (f64, f64) {
    let mut worst = (0.0f64, f64::NAN);
    for &(th, lo, hi) in rows {
        let (rlo, rhi) = reference(th);
        let d = (lo - rlo).abs().max((hi - rhi).abs());
        if d > worst.0 {
            worst = (d, th);
        }
    }
    worst
}

/// The closed form with the loading angle not doubled.
fn wrong_undoubled(theta: f64) -> (f64, f64) {
    let (lo, hi) = lattice_closed_form(theta / 2.0, 0.0);
    (lo, hi)
}

/// The symmetric guess τ_min = −τ_max.
fn wrong_symmetric(theta: f64) -> (f64, f64) {
    let (_, hi) = lattice_closed_form(theta, 0.0);
    (-hi, hi)
}

fn read_yield_csv(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

#[test]
fn lattice_surface_is_the_closed_form_at_every_degree_and_two_sizes() {
    let angles = AngleRange::parse("0:180:1").unwrap().angles();
    for n in [6, 12] {
        let s = yield_surface(&lattice(n, 0.0), &Need::Full, &YieldSettings::default()).unwrap();
        let rows: Vec<(f64, f64, f64)> = s
            .rows(&angles, SectionShear::Zero)
            .iter()
            .map(|r| (r.theta_deg, r.tau_min.unwrap(), r.tau_max.unwrap()))
            .collect();
        let (d, th) = worst_deviation(&rows, |t| lattice_closed_form(t, 0.0));
        assert!(d < CLOSED_TOL, "{n}x{n}: {d:e} at {th} deg");
        // The same comparison rejects wrong closed forms.
        for (name, wrong) in [
            ("undoubled", wrong_undoubled as fn(f64) -> (f64, f64)),
            ("symmetric", wrong_symmetric),
        ] {
            let (d, _) = worst_deviation(&rows, wrong);
            assert!(d > 1e-2, "{name} closed form not rejected: {d:e}");
        }
        let ex = s.extremes.as_ref().unwrap();
        assert!((ex.tau_c_min - 0.5).abs() < CLOSED_TOL);
        assert!((ex.tau_c_max - 1.0).abs() < CLOSED_TOL);
        assert!(s.max_edge_excess <= s.settings.edge_tol);
    }
    // A lattice generated with its target axes at 15 degrees has the same bonds: the surface
    // (which keeps only the pressure) is the same, and reproducible.
    let s = yield_surface(&lattice(6, 0.0), &Need::Full, &YieldSettings::default()).unwrap();
    let r = yield_surface(&lattice(6, 15.0), &Need::Full, &YieldSettings::default()).unwrap();
    assert_eq!(s.vertices(), r.vertices(), "not reproducible");
}

#[test]
fn phi_is_arcsin_of_tau_on_the_lattice_via_the_binary() {
    let dir = tempdir("phi");
    let geo = dir.join("h6.json");
    let o = fne(&[
        "generate",
        "--quiet",
        "hexagonal",
        "--lx",
        "6",
        "--ly",
        "6",
        "--out",
        geo.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let out = dir.join("y");
    let o = fne(&[
        "yield",
        geo.to_str().unwrap(),
        "--angles",
        "0:180:1",
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = read_yield_csv(&out.join("yield.csv"));
    assert_eq!(rows.len(), 181);
    let mut worst: f64 = 0.0;
    let mut wrong: f64 = 0.0;
    for r in &rows {
        let th: f64 = r[0].parse().unwrap();
        let v: Vec<f64> = r[1..5].iter().map(|x| x.parse().unwrap()).collect();
        let (lo, hi) = lattice_closed_form(th, 0.0);
        let (pp, pm) = (hi.asin().to_degrees(), (-lo).asin().to_degrees());
        // At tau_c = 1 (theta = 0, 90, 180) arcsin has infinite slope: a 1e-12 error in tau
        // moves phi by 1e-4 degrees, so compare there through sin.
        worst = worst
            .max((v[2].to_radians().sin() - hi).abs())
            .max((v[3].to_radians().sin() + lo).abs());
        if hi < 0.999 && -lo < 0.999 {
            worst = worst.max((v[2] - pp).abs()).max((v[3] - pm).abs());
        }
        // The wrong reference: phi = arctan(tau) instead of arcsin.
        wrong = wrong.max((v[2] - hi.atan().to_degrees()).abs());
        assert_eq!(r[5], "Solved");
    }
    assert!(worst < 1e-6, "phi vs arcsin(closed form): {worst:e}");
    assert!(wrong > 1.0, "arctan not rejected: {wrong}");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let ex = &summary["surface"]["extremes"];
    assert!(
        (ex["phi_min_deg"].as_f64().unwrap() - 30.0).abs() < 1e-5,
        "{ex}"
    );
    for f in [
        "polygon.csv",
        "extremal-weakest.csv",
        "extremal-strongest.csv",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
}

/// The polygon against cold `threshold` LPs (two LPs and two vertex crossovers per angle) at
/// every sampled angle: `shear` = the target's shear (what `fne threshold` fixes) or zero.
fn check_against_cold(p: &Packing, angles: &[f64], full: bool) {
    let fixed = target_shear(p).unwrap();
    let shear = match fixed {
        Some(v) => SectionShear::Fixed(v),
        None => SectionShear::Free,
    };
    let need = if full {
        Need::Full
    } else {
        Need::Angles {
            angles: angles.to_vec(),
            shear,
        }
    };
    let s = yield_surface(p, &need, &YieldSettings::default()).unwrap();
    let mut worst: f64 = 0.0;
    let mut worst_centre: f64 = 0.0;
    let mut with_vertex = 0;
    let mut wrong: f64 = 0.0;
    for &th in angles {
        let cold = threshold(p, Some(th), &ThresholdSettings::default()).unwrap();
        let (lo, hi, _) = s.section(th, shear).unwrap();
        for (mine, ext) in [(hi, &cold.max), (lo, &cold.min)] {
            if ext.vertex_error.is_none() {
                // The crossover's vertex: exact to round-off.
                worst = worst.max((mine - ext.tau).abs());
                with_vertex += 1;
            } else {
                // No vertex (rank condition): the cold value is the LP's face centre, good
                // to its tolerance only (docs/threshold.md measured up to 2.1e-8).
                worst_centre = worst_centre.max((mine - ext.tau).abs());
            }
        }
        // A deliberately wrong section: the shear convention dropped (zero instead of the
        // target's) when the target's shear is not zero, else the free shear.
        let other = if fixed.is_some_and(|v| v.abs() > 1e-3) {
            SectionShear::Zero
        } else {
            SectionShear::Free
        };
        let (wlo, whi, _) = s.section(th, other).unwrap();
        wrong = wrong
            .max((whi - cold.tau_max).abs())
            .max((wlo - cold.tau_min).abs());
    }
    eprintln!(
        "{}: {with_vertex} of {} cold values from a vertex, worst {worst:.1e}; face centres worst {worst_centre:.1e}",
        p.name,
        2 * angles.len()
    );
    assert!(
        with_vertex * 4 >= 3 * 2 * angles.len(),
        "{}: too few vertices",
        p.name
    );
    assert!(
        worst < COLD_TOL,
        "{}: polygon vs cold threshold {worst:e}",
        p.name
    );
    assert!(
        worst_centre < 3e-8,
        "{}: polygon vs cold face centre {worst_centre:e}",
        p.name
    );
    assert!(
        wrong > 1e-4,
        "{}: wrong convention not rejected ({wrong:e})",
        p.name
    );
}

#[test]
fn polygon_equals_cold_thresholds_at_every_sampled_angle() {
    // CI-sized subset: every 15 degrees on the 6x6 lattice and the shipped diluted lattice
    // (shear 0), every 30 degrees on jammed-256 (its target fixes shear/p = -0.038).
    let a15 = AngleRange::parse("0:180:15").unwrap().angles();
    // The diluted lattice with the whole polygon and with only what the angles need.
    check_against_cold(&lattice(6, 0.0), &a15, true);
    let diluted = Packing::load(&common::shipped("diluted-16x16.json")).unwrap();
    check_against_cold(&diluted, &a15, true);
    check_against_cold(&diluted, &a15, false);
    let jammed = Packing::load(&common::shipped("jammed-256.json")).unwrap();
    let a30 = AngleRange::parse("0:150:30").unwrap().angles();
    check_against_cold(&jammed, &a30, false);
}

#[test]
fn diluted_surface_lies_inside_the_lattice_surface() {
    let diluted = Packing::load(&common::shipped("diluted-16x16.json")).unwrap();
    let angles = AngleRange::parse("0:179:1").unwrap().angles();
    let need = Need::Angles {
        angles: angles.clone(),
        shear: SectionShear::Zero,
    };
    let s = yield_surface(&diluted, &need, &YieldSettings::default()).unwrap();
    for r in s.rows(&angles, SectionShear::Zero) {
        let (lo, hi) = lattice_closed_form(r.theta_deg, 0.0);
        assert!(r.tau_max.unwrap() <= hi + 1e-9 && r.tau_min.unwrap() >= lo - 1e-9);
    }
    let ex = s.extremes.as_ref().unwrap();
    assert!(ex.tau_c_min < 0.5 - 1e-3, "{}", ex.tau_c_min);
}

#[test]
fn ensembles_are_reproducible_and_equal_their_members_run_alone() {
    let angles = AngleRange::parse("0:180:5").unwrap().angles();
    let spec = EnsembleSpec::parse("diluted --n 8 --dilution 0.1 --seed 1..3").unwrap();
    let set = YieldSettings::default();
    let a = ensemble_yield(&spec, &angles, &set, |_, _| {}).unwrap();
    let b = ensemble_yield(&spec, &angles, &set, |_, _| {}).unwrap();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    assert_eq!(a.summary.k, 3);
    let (_, p) = spec.packing(1).unwrap();
    let need = Need::Angles {
        angles: angles.clone(),
        shear: SectionShear::Zero,
    };
    let alone = yield_surface(&p, &need, &set).unwrap();
    let rows = alone.rows(&angles, SectionShear::Zero);
    for (x, y) in rows.iter().zip(&a.members[1].rows) {
        assert_eq!(x.tau_max, y.tau_max);
    }
    let mean: f64 = a.members.iter().map(|m| m.phi_plus.mean).sum::<f64>() / 3.0;
    assert!((a.summary.phi_mean_deg.mean - mean).abs() < 1e-12);
}

/// A diluted lattice past the threshold where repulsive networks carry the pressure has no
/// yield surface: alone it is an error (no repulsive network), in an ensemble it is listed
/// as excluded with that reason and the other packings make the statistics.
#[test]
fn ensemble_excludes_packings_that_carry_no_pressure() {
    let angles = AngleRange::parse("0:180:5").unwrap().angles();
    let spec = EnsembleSpec::parse("diluted --n 16 --dilution 0.2 --seed 3..4").unwrap();
    let set = YieldSettings::default();
    let (_, floppy) = spec.packing(1).unwrap();
    let need = Need::Angles {
        angles: angles.clone(),
        shear: SectionShear::Zero,
    };
    let alone = yield_surface(&floppy, &need, &set);
    assert!(
        matches!(alone, Err(fne::error::FneError::Infeasible(_))),
        "seed 4 must carry no pressure: {alone:?}"
    );
    let e = ensemble_yield(&spec, &angles, &set, |_, _| {}).unwrap();
    assert_eq!(e.summary.k, 1);
    assert_eq!(e.summary.excluded.len(), 1, "{:?}", e.summary.excluded);
    let why = &e.summary.excluded[0];
    assert!(
        why.contains("seed 4") && why.contains("no repulsive force network"),
        "{why}"
    );
}

fn tempdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("fne-yield-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn bad_input_exits_2_without_output() {
    let dir = tempdir("bad");
    let out = dir.join("out");
    let o3 = common::shipped("fcc-2.json");
    let hex = common::shipped("hexagonal-16x16.json");
    let snooker = common::shipped("snooker-6.json");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![o3.display().to_string()], "2D"),
        (vec![snooker.display().to_string()], "stress target"),
        (
            vec![
                hex.display().to_string(),
                "--angles".into(),
                "10:0:1".into(),
            ],
            "empty",
        ),
        (
            vec![
                hex.display().to_string(),
                "--angles".into(),
                "0:nan:1".into(),
            ],
            "finite",
        ),
        (
            vec!["--ensemble".into(), "jammed --n 64 --seed 3..1".into()],
            "--ensemble",
        ),
        (
            vec!["--ensemble".into(), "cubic --n 4".into()],
            "unknown generator",
        ),
    ];
    for (args, what) in cases {
        let mut a: Vec<&str> = vec!["yield"];
        a.extend(args.iter().map(String::as_str));
        a.extend(["--out", out.to_str().unwrap()]);
        let o = fne(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(what), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} left output");
    }
}
