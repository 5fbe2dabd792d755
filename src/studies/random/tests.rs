//! Unit tests of the random-matrix study: fits, distances, seeds and settings.

use super::*;

#[test]
fn tail_fit_recovers_a_gaussian_times_exponential() {
    let b = XBinning::default();
    let d: Vec<f64> = (0..b.n_bins)
        .map(|k| (0.3 - 1.7 * b.centre(k) - 0.2 * b.centre(k).powi(2)).exp())
        .collect();
    let bins: Vec<usize> = (15..60).collect();
    let c = tail_fit(&d, &bins, &b);
    assert!(
        (c[0] - 0.3).abs() < 1e-9 && (c[1] + 1.7).abs() < 1e-9 && (c[2] + 0.2).abs() < 1e-9,
        "{c:?}"
    );
}

#[test]
fn line_and_distances() {
    let b = XBinning::default();
    let d: Vec<f64> = (0..b.n_bins).map(|k| 2.0 - 3.0 * b.centre(k)).collect();
    let (p0, s) = line_at_zero(&d, &b);
    assert!((p0 - 2.0).abs() < 1e-12 && (s + 3.0).abs() < 1e-12);
    let a = vec![1.0 / 6.0; 60];
    let mut c = a.clone();
    c[0] += 0.5;
    c[59] -= 0.5;
    // CDFs differ by 0.05 from edge 1 to edge 59; L1 = 2 * 0.5 * 0.1
    assert!((ks_distance(&a, 0.0, &c, 0.0, 0.1) - 0.05).abs() < 1e-12);
    assert!((l1_distance(&a, 0.0, &c, 0.0, 0.1) - 0.1).abs() < 1e-12);
    // a delta at 0 counts in both
    assert!((ks_distance(&a, 0.2, &a, 0.0, 0.1) - 0.2).abs() < 1e-12);
}

#[test]
fn seeds_differ_per_realization() {
    let s: Vec<u64> = (0..100).map(|r| realization_seed(1, r)).collect();
    let mut t = s.clone();
    t.sort_unstable();
    t.dedup();
    assert_eq!(t.len(), 100);
    assert_ne!(realization_seed(1, 0), realization_seed(2, 0));
}

#[test]
fn validate_names_the_bad_field() {
    RandomSettings::default().validate().unwrap();
    let bad = |f: fn(&mut RandomSettings)| {
        let mut s = RandomSettings::default();
        f(&mut s);
        match s.validate() {
            Err(crate::error::FneError::Setting { name, .. }) => name,
            other => panic!("expected a setting error, got {other:?}"),
        }
    };
    assert_eq!(bad(|s| s.realizations = 0), "realizations");
    assert_eq!(bad(|s| s.binning.x_max = f64::NAN), "x-bins");
    assert_eq!(bad(|s| s.binning.n_bins = 3), "x-bins");
    assert_eq!(bad(|s| s.fine_bins = 10), "fine-bins");
    assert_eq!(bad(|s| s.tail_from = f64::INFINITY), "tail_from");
    assert_eq!(bad(|s| s.sample.chains = 0), "chains");
    assert!(XBinning {
        x_max: 0.0,
        n_bins: 60
    }
    .validate()
    .is_err());
}

#[test]
fn short_densities_give_nan_fits_not_panics() {
    let b = XBinning::default();
    let (p0, s) = line_at_zero(&[1.0, 2.0], &b);
    assert!(p0.is_nan() && s.is_nan());
    assert!(tail_fit(&[1.0; 4], &[0, 1, 2, 9], &b)[0].is_nan());
}
