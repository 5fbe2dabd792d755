//! Unit tests of the threshold settings (the LPs are tested in tests/threshold.rs and
//! tests/threshold_vertex.rs).

use super::*;

#[test]
fn validate_names_the_bad_field() {
    ThresholdSettings::default().validate().unwrap();
    let bad = |f: fn(&mut ThresholdSettings)| {
        let mut s = ThresholdSettings::default();
        f(&mut s);
        match s.validate() {
            Err(FneError::Setting { name, .. }) => name,
            other => panic!("expected a setting error, got {other:?}"),
        }
    };
    assert_eq!(bad(|s| s.rank_rtol = 0.0), "rank_rtol");
    assert_eq!(bad(|s| s.rank_rtol = f64::NAN), "rank_rtol");
    assert_eq!(bad(|s| s.margin_rtol = -1e-9), "margin_rtol");
    assert_eq!(bad(|s| s.bisect_tol = 0.5), "bisect_tol");
    assert_eq!(bad(|s| s.lp_tolerance = f64::INFINITY), "lp_tolerance");
}
