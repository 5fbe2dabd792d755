//! The exact biaxial failure threshold (Sec. 6.6.1): LP thresholds of the perfect triangular
//! lattice against the closed form, independence of N, rejection of wrong closed forms,
//! agreement with bisection, and the diluted lattice (shipped geometry) lying inside the
//! lattice's window.

mod common;

use fne::geometry::generate::diluted::disordered;
use fne::geometry::generate::hexagonal;
use fne::geometry::{Packing, PackingFile};
use fne::studies::threshold::{
    bisect, threshold, triangular_lattice_thresholds, ThresholdSettings,
};
use std::path::Path;

/// Agreement required between the LP thresholds and the closed form. The threshold LPs run
/// at clarabel tolerance 1e-10 and reach the closed form to ~3e-9 (measured), so 1e-7 is
/// a margin of ~30, and far below the differences the wrong formulas make (> 1e-2).
const TOL: f64 = 1e-7;

/// The closed form with the stress-axis angle not doubled (the classic slip: bond angles
/// enter the stress through 2α). Differs from the right one unless θ is a multiple of 60°.
fn wrong_thresholds_undoubled(angle_deg: f64) -> (f64, f64) {
    let max_cos = |phase: f64| {
        (0..3)
            .map(|k| (phase + 120.0 * k as f64).to_radians().cos())
            .fold(f64::NEG_INFINITY, f64::max)
    };
    (
        -1.0 / (2.0 * max_cos(angle_deg)),
        1.0 / (2.0 * max_cos(60.0 - angle_deg)),
    )
}

#[test]
fn closed_form_values() {
    // Hand-evaluated: θ = 0 → [-1/2, 1]; θ = 15° → [-1/√3, 1/√3]; θ = 30° → [-1, 1/2].
    let cases = [
        (0.0, -0.5, 1.0),
        (15.0, -1.0 / 3f64.sqrt(), 1.0 / 3f64.sqrt()),
        (30.0, -1.0, 0.5),
    ];
    for (a, lo, hi) in cases {
        let (tmin, tmax) = triangular_lattice_thresholds(a);
        assert!(
            (tmin - lo).abs() < 1e-14 && (tmax - hi).abs() < 1e-14,
            "{a}: {tmin} {tmax}"
        );
    }
}

#[test]
fn lattice_threshold_matches_closed_form_and_not_n() {
    let settings = ThresholdSettings::default();
    for angle in [0.0, 15.0, 30.0] {
        let (amin, amax) = triangular_lattice_thresholds(angle);
        let (wmin, wmax) = wrong_thresholds_undoubled(angle);
        let mut by_size = Vec::new();
        for n in [6, 12] {
            let p = common::packing_of(hexagonal(n, n, angle, 1.0).unwrap());
            let t = threshold(&p, None, &settings).unwrap();
            for e in [&t.max, &t.min] {
                assert_eq!(e.lp.status, "Solved", "{angle} {n}");
                assert!(
                    e.equality_residual < 1e-9 && e.min_force_relative > -1e-8,
                    "{angle} {n}: {e:?}"
                );
            }
            assert!(
                (t.tau_max - amax).abs() < TOL,
                "angle {angle}, {n}x{n}: tau_max {} vs {amax}",
                t.tau_max
            );
            assert!(
                (t.tau_min - amin).abs() < TOL,
                "angle {angle}, {n}x{n}: tau_min {} vs {amin}",
                t.tau_min
            );
            // The same comparison rejects the undoubled-angle formula where it differs ...
            if angle != 0.0 {
                assert!(
                    (t.tau_max - wmax).abs() > TOL || (t.tau_min - wmin).abs() > TOL,
                    "wrong formula accepted at {angle}"
                );
            }
            // ... and the symmetric guess tau_min = -tau_max where the sign matters.
            if angle != 15.0 {
                assert!(
                    (t.tau_min + t.tau_max).abs() > 0.4,
                    "tau_min = -tau_max at {angle}: {t:?}"
                );
            }
            by_size.push((t.tau_min, t.tau_max));
        }
        assert!(
            (by_size[0].0 - by_size[1].0).abs() < TOL && (by_size[0].1 - by_size[1].1).abs() < TOL,
            "{by_size:?}"
        );
    }
}

#[test]
fn angle_override_equals_regenerated_packing() {
    let settings = ThresholdSettings::default();
    let p0 = common::packing_of(hexagonal(6, 6, 0.0, 1.0).unwrap());
    let p15 = common::packing_of(hexagonal(6, 6, 15.0, 1.0).unwrap());
    let a = threshold(&p0, Some(15.0), &settings).unwrap();
    let b = threshold(&p15, None, &settings).unwrap();
    assert!((a.tau_max - b.tau_max).abs() < 1e-12 && (a.tau_min - b.tau_min).abs() < 1e-12);
}

#[test]
fn bisection_agrees_with_lp() {
    let settings = ThresholdSettings::default();
    // Bisection bracket 1e-9, plus the accuracy of the feasibility decision: the margin LP
    // runs at clarabel's default 1e-8 tolerances and "feasible" means t > 1e-9 force_unit,
    // which moves the boundary inwards by (1e-9 .. 1e-8) / (dt/dtau); near |tau| = 1 the
    // margin's slope is small (measured worst shift 2.4e-8, diluted lattice at 30°).
    let agree = settings.bisect_tol + 5e-8;
    for angle in [0.0, 30.0] {
        let p = common::packing_of(hexagonal(6, 6, angle, 1.0).unwrap());
        let t = threshold(&p, None, &settings).unwrap();
        let b = bisect(&p, None, &settings).unwrap();
        assert!(b.tau_max_bracket[1] - b.tau_max_bracket[0] <= settings.bisect_tol);
        assert!(
            (b.tau_max - t.tau_max).abs() < agree,
            "{angle}: {b:?} vs {}",
            t.tau_max
        );
        assert!(
            (b.tau_min - t.tau_min).abs() < agree,
            "{angle}: {b:?} vs {}",
            t.tau_min
        );
        // A deliberately shifted threshold is rejected by the same comparison.
        assert!((b.tau_max - (t.tau_max - 1e-6)).abs() > agree);
    }
    let p = Packing::load(&shipped()).unwrap();
    let t = threshold(&p, Some(15.0), &settings).unwrap();
    let b = bisect(&p, Some(15.0), &settings).unwrap();
    assert!(
        (b.tau_max - t.tau_max).abs() < agree,
        "{b:?} vs {}",
        t.tau_max
    );
    assert!(
        (b.tau_min - t.tau_min).abs() < agree,
        "{b:?} vs {}",
        t.tau_min
    );
}

fn shipped() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/diluted-16x16.json")
}

#[test]
fn shipped_diluted_geometry_is_current() {
    let text = std::fs::read_to_string(shipped()).unwrap();
    let on_disk: PackingFile = serde_json::from_str(&text).unwrap();
    assert_eq!(on_disk, disordered(16, 1, 0.1).unwrap(), "regenerate: fne generate diluted --n 16 --seed 1 --dilution 0.1 --out geometries/diluted-16x16.json");
}

#[test]
fn diluted_threshold_lies_inside_the_lattice_window() {
    let settings = ThresholdSettings::default();
    let p = Packing::load(&shipped()).unwrap();
    let mut strictly_inside = 0;
    for angle in [0.0, 15.0, 30.0] {
        let (amin, amax) = triangular_lattice_thresholds(angle);
        let t = threshold(&p, Some(angle), &settings).unwrap();
        assert!(
            t.tau_max <= amax + TOL && t.tau_min >= amin - TOL,
            "{angle}: {t:?}"
        );
        assert!(t.tau_max > 0.0 && t.tau_min < 0.0);
        strictly_inside += (t.tau_max < amax - 1e-3) as usize + (t.tau_min > amin + 1e-3) as usize;
        assert_eq!(t.max.forces.len(), p.contacts.len());
    }
    // Removing bonds lowers the threshold on at least one side at every angle, on both at 15°
    // (measured: 1 + 2 + 1 = 4 sides) ...
    assert_eq!(strictly_inside, 4);
    // ... but at θ = 0 tau_max stays 1: it needs only one unbroken horizontal chain (all load
    // on bond0 along that row balances every disk). Check that such a row exists here.
    let file: PackingFile =
        serde_json::from_str(&std::fs::read_to_string(shipped()).unwrap()).unwrap();
    let mut per_row = vec![0usize; 16];
    for c in file
        .contacts
        .iter()
        .filter(|c| c.label.as_deref() == Some("bond0"))
    {
        per_row[c.i / 16] += 1;
    }
    assert!(per_row.contains(&16), "{per_row:?}");
    let t0 = threshold(&p, Some(0.0), &settings).unwrap();
    assert!((t0.tau_max - 1.0).abs() < TOL);
    assert_eq!(
        t0.max.n_loaded % 16,
        0,
        "the tau_max network loads whole rows"
    );
}

#[test]
fn non_stress_target_is_a_setting_error() {
    let p = common::packing_of(fne::geometry::generate::snooker(3).unwrap());
    let e = threshold(&p, None, &ThresholdSettings::default()).unwrap_err();
    assert!(matches!(e, fne::FneError::Setting { .. }), "{e}");
}
