//! Unit tests of the rounding.

use super::pilot::{cholesky, eigenvalues};
use super::*;

#[test]
fn cholesky_reproduces_the_matrix() {
    let a = Mat::from_fn(3, 3, |i, j| if i == j { 4.0 } else { 1.0 });
    let l = cholesky(&a).expect("chol");
    let mut p = Mat::<f64>::zeros(3, 3);
    matmul(
        p.as_mut(),
        Accum::Replace,
        l.as_ref(),
        l.transpose(),
        1.0,
        Par::Seq,
    );
    for i in 0..3 {
        for j in 0..3 {
            assert!((p[(i, j)] - a[(i, j)]).abs() < 1e-12);
        }
        for j in i + 1..3 {
            assert_eq!(l[(i, j)], 0.0);
        }
    }
    let ev = eigenvalues(&a).expect("evd");
    let (lo, hi) = ev
        .iter()
        .fold((9.0f64, 0.0f64), |(l, h), &e| (l.min(e), h.max(e)));
    assert!((lo - 3.0).abs() < 1e-12 && (hi - 6.0).abs() < 1e-12);
}

#[test]
fn bad_rounding_params_are_refused_with_the_field_named() {
    assert!(RoundingParams::default().validate().is_ok());
    let d = RoundingParams::default();
    for (p, field) in [
        (
            RoundingParams {
                min_rounds: 2,
                max_rounds: 1,
                ..d
            },
            "rounding.min_rounds",
        ),
        (
            RoundingParams {
                pilot_sweeps: 0,
                ..d
            },
            "rounding.pilot_sweeps",
        ),
    ] {
        match p.validate() {
            Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}
