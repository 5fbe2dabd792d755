use super::polygon::{chord, convex_hull, radial_extremes, support};
use super::*;

fn triangle() -> Vec<[f64; 2]> {
    // The lattice's triangle at theta = 0: vertices (cos 2a, sin 2a), a = 0, 60, 120 deg.
    (0..3)
        .map(|k| {
            let a = (120.0 * k as f64).to_radians();
            [a.cos(), a.sin()]
        })
        .collect()
}

#[test]
fn chords_of_the_lattice_triangle_are_the_closed_form() {
    let v = triangle();
    for i in 0..=36 {
        let th = 5.0 * i as f64;
        let t = (2.0 * th).to_radians();
        let c = chord(&v, [0.0, 0.0], [t.cos(), t.sin()]).unwrap();
        let (lo, hi) = crate::studies::threshold::triangular_lattice_thresholds(th);
        assert!((c.hi - hi).abs() < 1e-14, "{th}: {} vs {hi}", c.hi);
        assert!((c.lo - lo).abs() < 1e-14, "{th}: {} vs {lo}", c.lo);
    }
    // Support function: the projection of the triangle.
    let (h, _) = support(&v, [1.0, 0.0]);
    assert!((h - 1.0).abs() < 1e-15);
    let ((hmin, _), (rmax, _)) = radial_extremes(&v).unwrap();
    assert!((hmin - 0.5).abs() < 1e-15 && (rmax - 1.0).abs() < 1e-15);
    // A line off the polygon misses it.
    assert!(chord(&v, [0.0, 2.0], [1.0, 0.0]).is_none());
}

#[test]
fn the_hull_drops_interior_collinear_and_repeated_points() {
    let pts = vec![
        [0.0, 0.0],
        [1.0, 0.0],
        [0.5, 0.0],
        [1.0, 1.0],
        [0.0, 1.0],
        [0.5, 0.5],
        [1.0, 1.0],
    ];
    let h = convex_hull(&pts);
    assert_eq!(h, vec![0, 1, 3, 4]);
}

#[test]
fn bad_settings_and_angle_ranges_are_refused_with_the_field_named() {
    let mut s = YieldSettings::default();
    s.validate().unwrap();
    s.edge_tol = 0.0;
    assert!(s.validate().unwrap_err().to_string().contains("edge_tol"));
    let s = YieldSettings {
        initial_directions: 2,
        ..Default::default()
    };
    assert!(s
        .validate()
        .unwrap_err()
        .to_string()
        .contains("initial_directions"));
    assert_eq!(AngleRange::parse("0:180:1").unwrap().angles().len(), 181);
    assert_eq!(AngleRange::parse("0:1:0.1").unwrap().angles().len(), 11);
    assert_eq!(AngleRange::parse("15").unwrap().angles(), vec![15.0]);
    for bad in [
        "10:0:1", "0:nan:1", "0:inf:1", "0:10:0", "0:10:-1", "a:b", "1:2:3:4",
    ] {
        let e = AngleRange::parse(bad).unwrap_err().to_string();
        assert!(e.contains("--angles"), "{bad}: {e}");
    }
}

#[test]
fn ensemble_specs_parse_and_bad_ones_name_the_problem() {
    match EnsembleSpec::parse("jammed --n 64 --seed 1..5 --radii bidisperse").unwrap() {
        EnsembleSpec::Jammed { settings, seeds } => {
            assert_eq!(settings.n, 64);
            assert_eq!(seeds, vec![1, 2, 3, 4, 5]);
        }
        _ => panic!("not jammed"),
    }
    assert_eq!(
        EnsembleSpec::parse("diluted --n 8 --dilution 0.1 --seed 3,5")
            .unwrap()
            .len(),
        2
    );
    for (bad, what) in [
        ("", "empty"),
        ("cubic --n 4", "unknown generator"),
        ("jammed --seed 1..3", "--n is missing"),
        ("jammed --n 64 --seed 5..1", "empty"),
        ("jammed --n 64 --seed x", "seed"),
        ("jammed --n 64 --dilution 0.1", "does not take --dilution"),
        ("jammed --n 64 --seed", "pairs"),
        ("jammed --n 3", "n"),
        ("diluted --n 8 --dilution 0.5", "dilution"),
    ] {
        let e = EnsembleSpec::parse(bad).unwrap_err().to_string();
        assert!(e.contains("--ensemble") && e.contains(what), "{bad}: {e}");
    }
}

#[test]
fn a_small_lattice_surface_is_the_closed_form_triangle() {
    let f = crate::geometry::generate::hexagonal(4, 4, 0.0, 1.0).unwrap();
    let p = crate::geometry::Packing::from_file(f, std::path::Path::new("h4")).unwrap();
    let s = yield_surface(&p, &Need::Full, &YieldSettings::default()).unwrap();
    assert_eq!(s.hull.len(), 3, "{:?}", s.vertices());
    for th in [0.0, 7.0, 15.0, 30.0, 44.0, 90.0, 135.0] {
        let (lo, hi, st) = s.section(th, SectionShear::Zero).unwrap();
        let (clo, chi) = lattice_closed_form(th, 0.0);
        assert!(
            (hi - chi).abs() < 1e-8 && (lo - clo).abs() < 1e-8,
            "{th}: {lo} {hi}"
        );
        assert_eq!(st, LpStatus::Solved);
    }
    let ex = s.extremes.as_ref().unwrap();
    assert!((ex.tau_c_min - 0.5).abs() < 1e-8 && (ex.tau_c_max - 1.0).abs() < 1e-8);
    assert!(ex.harmonic2 < 1e-6, "{}", ex.harmonic2);
    // Angles equal modulo 180 degrees count once.
    assert_eq!(
        distinct_angles(&[0.0, 90.0, 180.0, 360.0, 45.0]),
        vec![0.0, 90.0, 45.0]
    );
    assert!(s.fabric.anisotropy < 1e-12);
}
