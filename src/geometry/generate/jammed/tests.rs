//! Unit tests of the jammed generator: radius laws, the soft potential, FIRE, the
//! neighbour list, the contact tolerance and the settings' validation.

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
    let mut sys = SoftDisks::new(10.0, vec![0.5, 0.7], vec![4.0, 5.0, 5.0, 5.0]);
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
    let mut sys = SoftDisks::new(10.0, vec![0.5; 3], vec![0.2, 5.0, 9.5, 5.0, 5.0, 5.0]);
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
    let cases: [(&str, Spoil); 7] = [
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
