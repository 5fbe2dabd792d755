use super::ladder::slope_for_tests;
use super::*;
use crate::constraints::ForceNetwork;
use crate::error::FneError;

#[test]
fn the_truncated_exponential_slope_inverts_its_mean() {
    for &(s, len) in &[(0.5f64, 1.0f64), (3.0, 2.0), (40.0, 0.3), (1e-3, 1.0)] {
        let mean = 1.0 / s - len / (s * len).exp_m1();
        let got = slope_for_tests(mean, len);
        assert!((got - s).abs() < 1e-6 * s, "s = {s}: got {got}");
    }
    assert_eq!(
        slope_for_tests(0.6, 1.0),
        0.0,
        "a rising density has no slope"
    );
}

#[test]
fn bad_settings_name_the_field() {
    let ok = TailSettings::default();
    assert!(ok.validate().is_ok());
    for (s, field) in [
        (
            TailSettings {
                down_to: 0.0,
                ..ok.clone()
            },
            "down_to",
        ),
        (
            TailSettings {
                down_to: 1.5,
                ..ok.clone()
            },
            "down_to",
        ),
        (
            TailSettings {
                down_to: f64::NAN,
                ..ok.clone()
            },
            "down_to",
        ),
        (
            TailSettings {
                class: String::new(),
                ..ok.clone()
            },
            "class",
        ),
        (
            TailSettings {
                forces: 0,
                ..ok.clone()
            },
            "forces",
        ),
        (
            TailSettings {
                drop: -1.0,
                ..ok.clone()
            },
            "drop",
        ),
        (
            TailSettings {
                shared_fraction: 1.0,
                ..ok.clone()
            },
            "shared_fraction",
        ),
        (
            TailSettings {
                fit_p_min: Some(0.5),
                ..ok.clone()
            },
            "fit_p_min",
        ),
    ] {
        match s.validate() {
            Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn an_unknown_class_is_a_setting_error() {
    let net = ForceNetwork::stress_only(5, 1.0).unwrap();
    let s = TailSettings {
        class: "nope".into(),
        ..TailSettings::default()
    };
    match tail(net, &s) {
        Err(FneError::Setting { name, problem }) => {
            assert_eq!(name, "class");
            assert!(problem.contains("nope"), "{problem}");
        }
        other => panic!("{other:?}"),
    }
}
