//! Unit tests of the jammed generator: radius laws, the soft potential, FIRE, the
//! neighbour list (2D and 3D), the cube root, rattler removal, the contact tolerance and the
//! settings' validation.

use super::*;

#[test]
fn radius_laws_parse_and_print_back() {
    for (text, law) in [
        ("bidisperse", RadiusLaw::Bidisperse { ratio: 1.4 }),
        ("bidisperse:1.2", RadiusLaw::Bidisperse { ratio: 1.2 }),
        (
            "uniform:0.2",
            RadiusLaw::Uniform {
                polydispersity: 0.2,
            },
        ),
        (
            "lognormal:0.3",
            RadiusLaw::LogNormal {
                polydispersity: 0.3,
            },
        ),
    ] {
        let parsed = RadiusLaw::parse(text).unwrap();
        assert_eq!(parsed, law);
        assert_eq!(RadiusLaw::parse(&parsed.to_string()).unwrap(), law);
    }
}

#[test]
fn bidisperse_radii_are_half_and_half() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
    let r = RadiusLaw::DEFAULT.radii(10, &mut rng);
    assert_eq!(r.iter().filter(|&&x| x == BASE_RADIUS).count(), 5);
    assert_eq!(r.iter().filter(|&&x| x == 0.7).count(), 5);
    assert_eq!(bidisperse_label(0.5, 0.7), "small-large");
    assert_eq!(bidisperse_label(0.7, 0.5), "small-large");
    assert_eq!(bidisperse_label(0.7, 0.7), "large-large");
}

/// Two overlapping disks: the FIRE minimum separates them to contact (zero energy), and
/// the force of the harmonic potential is (1/σ)(1 − d/σ) along the centre line.
#[test]
fn fire_relaxes_an_overlapping_pair_and_forces_are_harmonic() {
    let mut sys = SoftDisks::<2>::new(10.0, vec![0.5, 0.7], vec![4.0, 5.0, 5.0, 5.0]);
    let mut f = vec![0.0; 4];
    let ev = sys.eval(&mut f);
    let (s, d) = (1.2, 1.0);
    let fm = (1.0 - d / s) / s;
    assert!((f[2] - fm).abs() < 1e-15 && (f[0] + fm).abs() < 1e-15);
    assert!((ev.energy - 0.5 * (1.0 - d / s) * (1.0 - d / s)).abs() < 1e-15);
    let stop = Stop {
        rel: 1e-12,
        energy_floor: 1e-30,
        max_steps: 100_000,
    };
    let (_, ev) = fire(&mut sys, &stop).unwrap();
    assert!(ev.energy < 1e-28);
    let gap = sys.x[2] - sys.x[0];
    assert!((1.2 - 1e-12..1.5).contains(&gap), "{gap}");
}

/// The pair through the periodic boundary is found with its image.
#[test]
fn neighbour_list_wraps_around_the_box() {
    let mut sys = SoftDisks::<2>::new(10.0, vec![0.5; 3], vec![0.2, 5.0, 9.5, 5.0, 5.0, 5.0]);
    let mut f = vec![0.0; 6];
    let ev = sys.eval(&mut f);
    // disks 0 and 1 overlap through x = 0 (distance 0.7), disk 2 is alone.
    assert!(ev.energy > 0.0);
    assert!(f[0] > 0.0 && f[2] < 0.0 && f[4] == 0.0);
}

#[test]
fn tolerance_is_just_above_the_largest_overlap() {
    let j = jammed(&JammedSettings::new(32)).unwrap();
    let tol = j.file.contact_tolerance.unwrap();
    assert!(tol > j.report.max_overlap && tol < 1.2 * j.report.max_overlap);
}

/// The field named in a settings error.
fn setting_name(e: FneError) -> String {
    match e {
        FneError::Setting { name, .. } => name,
        other => panic!("not a settings error: {other}"),
    }
}

#[test]
fn settings_validation_names_the_field() {
    assert!(JammedSettings::new(64).validate().is_ok());
    type Spoil = fn(&mut JammedSettings);
    let cases: [(&str, Spoil); 9] = [
        ("dim", |s| s.dim = 4),
        ("dim", |s| s.dim = 1),
        ("n", |s| s.n = 8),
        ("radii", |s| s.radii = RadiusLaw::Bidisperse { ratio: 0.5 }),
        ("phi", |s| s.density = Density::Phi(f64::NAN)),
        ("dphi", |s| s.density = Density::AboveJamming(0.2)),
        ("force_tol", |s| s.force_tol = -1e-12),
        ("force_tol", |s| s.force_tol = 1e-2),
        ("max_steps", |s| s.max_steps = 0),
    ];
    for (field, spoil) in cases {
        let mut s = JammedSettings::new(64);
        spoil(&mut s);
        assert_eq!(setting_name(s.validate().unwrap_err()), field);
        // The generator refuses them before any work.
        assert_eq!(setting_name(jammed(&s).unwrap_err()), field);
    }
}

#[test]
fn radius_law_and_density_validation_name_their_fields() {
    let bad_law = RadiusLaw::Uniform {
        polydispersity: 0.6,
    };
    assert_eq!(setting_name(bad_law.validate().unwrap_err()), "radii");
    assert!(RadiusLaw::DEFAULT.validate().is_ok());
    assert_eq!(
        setting_name(Density::Phi(1.0).validate().unwrap_err()),
        "phi"
    );
    assert_eq!(
        setting_name(Density::AboveJamming(0.0).validate().unwrap_err()),
        "dphi"
    );
    assert!(Density::DEFAULT.validate().is_ok());
}

/// The cell list finds exactly the pairs of the brute-force search, in 3D with several cells
/// per axis and through the periodic faces.
#[test]
fn neighbour_list_3d_matches_brute_force() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let n = 400;
    let r = RadiusLaw::DEFAULT.radii(n, &mut rng);
    let l = soft::box_length::<3>(&r, 0.55);
    let x: Vec<f64> = (0..3 * n).map(|_| radii::unit(&mut rng) * l).collect();
    let mut sys = SoftDisks::<3>::new(l, r.clone(), x.clone());
    sys.rebuild();
    let rmax = 0.7;
    assert!(
        l / (2.0 * rmax + sys.skin) >= 3.0,
        "box {l} has fewer than 3 cells"
    );
    let mut got: Vec<(u32, u32)> = sys.pairs.iter().map(|p| (p.i, p.j)).collect();
    got.sort_unstable();
    let mut want = Vec::new();
    for i in 0..n {
        for j in (i + 1)..n {
            let d2: f64 = (0..3)
                .map(|a| {
                    let dx = x[3 * j + a] - x[3 * i + a];
                    let dx = dx - l * (dx / l).round();
                    dx * dx
                })
                .sum();
            let c = r[i] + r[j] + sys.skin;
            if d2 < c * c {
                want.push((i as u32, j as u32));
            }
        }
    }
    assert!(want.len() > n, "too few pairs to test: {}", want.len());
    assert_eq!(got, want);
    // A pair through the x = 0 face is a harmonic overlap in 3D too.
    let mut two = SoftDisks::<3>::new(10.0, vec![0.5; 2], vec![0.2, 5.0, 5.0, 9.5, 5.0, 5.0]);
    let mut f = vec![0.0; 6];
    let ev = two.eval(&mut f);
    let fm = (1.0 - 0.7) / 1.0;
    assert!(
        (f[0] - fm).abs() < 1e-12 && (f[3] + fm).abs() < 1e-12,
        "{f:?}"
    );
    assert!(f[1] == 0.0 && f[2] == 0.0);
    assert!((ev.energy - 0.5 * 0.3 * 0.3).abs() < 1e-12);
}

#[test]
fn cube_root_is_accurate_and_sphere_phi_round_trips() {
    for v in [1e-3, 0.5, 1.0, 2.0, 27.0, 3063.7, 1e6] {
        let y = soft::cube_root(v);
        assert!((y * y * y - v).abs() <= 4.0 * f64::EPSILON * v, "{v}: {y}");
    }
    assert_eq!(soft::cube_root(27.0), 3.0);
    // φ of spheres: one sphere of radius 0.5 in a box of side 1 fills π/6.
    let sys = SoftDisks::<3>::new(1.0, vec![0.5], vec![0.5; 3]);
    assert!((sys.phi() - std::f64::consts::PI / 6.0).abs() < 1e-15);
    let l = soft::box_length::<3>(&[0.5, 0.7], 0.6);
    let want = ((0.125 + 0.343) * 4.0 / 3.0 * std::f64::consts::PI / 0.6).cbrt();
    assert!((l - want).abs() < 1e-14 * want, "{l} vs {want}");
}

/// Removing a rattler can make a neighbour a rattler: the removal repeats until every
/// remaining particle has at least d + 1 contacts.
#[test]
fn rattlers_are_removed_iteratively() {
    // Particles 0..5 form a complete graph K5 (4 contacts each); 5 touches 0, 1, 2 and 6;
    // 6 touches 5 only. In 3D (min 4) 6 goes in the first round; 5, left with 3, in the
    // second; K5 stays.
    let mut pairs = Vec::new();
    for i in 0..5 {
        for j in (i + 1)..5 {
            pairs.push((i, j));
        }
    }
    pairs.extend([(0, 5), (1, 5), (2, 5), (5, 6)]);
    let (alive, n_r) = contacts::without_rattlers(7, &pairs, min_contacts(3));
    assert_eq!(n_r, 2);
    assert_eq!(alive.iter().filter(|&&a| a).count(), 10);
    assert!(pairs
        .iter()
        .zip(&alive)
        .all(|(&(i, j), &a)| a == (i < 5 && j < 5)));
    // In 2D (min 3) particle 5 keeps 3 contacts after 6 leaves.
    let (alive, n_r) = contacts::without_rattlers(7, &pairs, min_contacts(2));
    assert_eq!(n_r, 1);
    assert_eq!(alive.iter().filter(|&&a| !a).count(), 1);
    assert_eq!(MIN_CONTACTS, min_contacts(2));
}
