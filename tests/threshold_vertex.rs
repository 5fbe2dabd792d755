//! Extremal networks as true vertices (crossover from the interior-point LP), exactness of the
//! threshold recomputed from the purified forces, the cached bisection, and sampling just
//! inside the threshold.

mod common;

use fne::constraints::ForceNetwork;
use fne::geometry::generate::{hexagonal, hexagonal_with_anisotropy};
use fne::geometry::{ContactKind, Packing};
use fne::run::{sample, SampleSettings};
use fne::studies::threshold::{
    bisect, feasible_at, threshold, triangular_lattice_thresholds, ThresholdSettings,
};
use std::path::Path;

/// Row of each loaded force of the 0° lattice if every loaded force is a horizontal bond
/// (label bond0), else None.
fn rows_of_loaded(p: &Packing, f: &[f64], unit: f64) -> Option<Vec<usize>> {
    let lx = 6;
    let mut rows = Vec::new();
    for (c, &x) in p.contacts.iter().zip(f) {
        if x > 1e-7 * unit {
            if c.label.as_deref() != Some("bond0") {
                return None;
            }
            let ContactKind::Interparticle { i, .. } = c.kind else {
                return None;
            };
            rows.push(i / lx);
        }
    }
    Some(rows)
}

#[test]
fn lattice_tau_max_vertex_at_zero_degrees_is_one_straight_row() {
    let settings = ThresholdSettings::default();
    let p = common::packing_of(hexagonal(6, 6, 0.0, 1.0).unwrap());
    let t = threshold(&p, None, &settings).unwrap();
    let e = &t.max;
    assert!(e.vertex_error.is_none(), "{:?}", e.vertex_error);
    let v = e.vertex.as_ref().unwrap();
    // Rank condition: a row of 6 horizontal bonds carries x balance of rank 5 (a cycle) plus
    // the pressure row: 6 = number of loaded forces. Two rows would have rank 11 < 12.
    assert!(v.is_vertex);
    assert_eq!(v.n_loaded, 6, "{v:?}");
    assert_eq!(v.rank_support, 6);
    let rows = rows_of_loaded(&p, &v.forces, t.force_unit).expect("only horizontal bonds");
    assert_eq!(rows.len(), 6);
    assert!(rows.iter().all(|&r| r == rows[0]), "one row: {rows:?}");
    // Every bond of the row carries the same force 2 V p / 6 (r = 1).
    let loaded: Vec<f64> = v.forces.iter().cloned().filter(|&x| x > 0.0).collect();
    let vol = 36.0 * 3f64.sqrt() / 2.0;
    for x in &loaded {
        assert!((x - 2.0 * vol / 6.0).abs() < 1e-12 * x, "{loaded:?}");
    }
    // tau at the vertex equals the LP optimum to the LP's accuracy, and 1 to round-off.
    assert!((v.value - e.tau_centre).abs() < 1e-9);
    assert!((t.tau_max - 1.0).abs() < 1e-12, "{}", t.tau_max);
    // The same check rejects the face-centre network: it loads every row equally.
    let centre_rows = rows_of_loaded(&p, &e.forces, t.force_unit).unwrap();
    assert_eq!(centre_rows.len(), 36);
    assert!(!centre_rows.iter().all(|&r| r == centre_rows[0]));
}

#[test]
fn vertex_thresholds_equal_the_closed_form_to_round_off() {
    let settings = ThresholdSettings::default();
    let mut centre_worst: f64 = 0.0;
    for n in [6, 12] {
        for angle in [0.0, 15.0, 30.0] {
            let (amin, amax) = triangular_lattice_thresholds(angle);
            let p = common::packing_of(hexagonal(n, n, angle, 1.0).unwrap());
            let t = threshold(&p, None, &settings).unwrap();
            for (e, exact) in [(&t.max, amax), (&t.min, amin)] {
                assert!(
                    e.vertex_error.is_none(),
                    "{n} {angle}: {:?}",
                    e.vertex_error
                );
                let v = e.vertex.as_ref().unwrap();
                assert!(v.is_vertex && v.n_loaded == v.rank_support);
                assert!(v.equality_residual < 1e-12 && v.min_force_relative >= -1e-12);
                assert!(
                    (e.tau - exact).abs() < 1e-12,
                    "{n}x{n} at {angle}: vertex tau {} vs {exact} (diff {:.2e})",
                    e.tau,
                    e.tau - exact
                );
                assert!((e.tau - e.tau_centre).abs() < 1e-7);
                centre_worst = centre_worst.max((e.tau_centre - exact).abs());
            }
        }
    }
    // The comparison at 1e-12 is not met by the LP's own (face-centre) value: it is accurate
    // only to the LP tolerance (measured ~2.5e-9 on 6x6 at 0°).
    assert!(centre_worst > 1e-12, "{centre_worst}");
}

#[test]
fn diluted_vertices_pass_their_checks() {
    let settings = ThresholdSettings::default();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/diluted-16x16.json");
    let p = Packing::load(&path).unwrap();
    for angle in [0.0, 15.0, 30.0] {
        let t = threshold(&p, Some(angle), &settings).unwrap();
        for e in [&t.max, &t.min] {
            assert!(e.vertex_error.is_none(), "{angle}: {:?}", e.vertex_error);
            let v = e.vertex.as_ref().unwrap();
            assert!(v.is_vertex);
            // A vertex loads no more forces than there are independent equality rows, and
            // no more than the face centre (equal where the optimum is unique: 30°, tau_min).
            assert!(v.n_loaded <= t.n_equalities_independent);
            assert!(v.n_loaded <= e.n_loaded, "{} vs {}", v.n_loaded, e.n_loaded);
            // The vertex lies on the LP's optimal face: its tau equals the LP's to the LP's
            // accuracy (1e-7 as in tests/threshold.rs; measured worst 2.1e-8, tau_min at 0°,
            // where the vertex gives -0.418181818181817 = -23/55 to 1e-15).
            assert!(
                (v.value - e.tau_centre).abs() < 1e-7,
                "{angle}: {} vs {}",
                v.value,
                e.tau_centre
            );
        }
    }
}

#[test]
fn cached_bisection_margin_equals_the_uncached_one() {
    let settings = ThresholdSettings::default();
    let p = common::packing_of(hexagonal(6, 6, 15.0, 1.0).unwrap());
    let b = bisect(&p, None, &settings).unwrap();
    let (ok, m) = feasible_at(&p, 0.0, None, &settings).unwrap();
    assert!(ok);
    assert_eq!(m.unwrap(), b.margin_at_zero);
}

/// Sampling at tau = tau_c (1 - eps) on the 6x6 lattice at 15° (tau_c = 1/sqrt 3): the
/// fixed-tau polytope is a thin slab near the optimal face.
fn sample_near_threshold(eps: f64) {
    let (_, tc) = triangular_lattice_thresholds(15.0);
    let tau = tc * (1.0 - eps);
    let p = common::packing_of(hexagonal_with_anisotropy(6, 6, 15.0, 1.0, tau).unwrap());
    let net = ForceNetwork::from_packing(&p).unwrap();
    let s = SampleSettings {
        samples_per_chain: 1000,
        chains: 2,
        burn_in_sweeps: 50,
        burn_in_rule: fne::run::BurnInRule::Fixed,
        ..Default::default()
    };
    let (setup, _run, res) = sample(net, &s).unwrap();
    assert!(setup.nullspace.dimension > 0);
    // Still strictly inside: prepare pins no implicit zeros and finds a positive margin.
    assert!(setup.implicit_zeros.is_empty(), "eps {eps}");
    assert!(
        setup.interior.margin_relative > 1e-9,
        "eps {eps}: {:?}",
        setup.interior
    );
    assert!(
        res.min_force_seen_relative >= -1e-12,
        "eps {eps}: min force {:.3e} <f>",
        res.min_force_seen_relative
    );
    assert!(
        res.final_residual < 1e-9,
        "eps {eps}: {}",
        res.final_residual
    );
    for c in &res.chains {
        assert!(
            (c.zero_chords as f64) < 0.01 * c.moves as f64,
            "eps {eps}: {} zero chords in {} moves",
            c.zero_chords,
            c.moves
        );
    }
}

#[test]
fn sampling_works_at_one_minus_1e3_of_threshold() {
    sample_near_threshold(1e-3);
}

#[test]
fn sampling_works_at_one_minus_1e6_of_threshold() {
    sample_near_threshold(1e-6);
}
