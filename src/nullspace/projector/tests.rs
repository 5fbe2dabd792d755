//! Unit tests of the projector.

use super::*;
use crate::geometry::generate;
use crate::geometry::Packing;
use crate::nullspace::{self, NullSpaceSettings};
use rand::{RngExt, SeedableRng};
use std::path::Path;

fn hex(l: usize) -> ForceNetwork {
    let p = Packing::from_file(
        generate::hexagonal(l, l, 17.0, 1.0).unwrap(),
        Path::new("h"),
    )
    .unwrap();
    ForceNetwork::from_packing(&p).unwrap()
}

fn gaussians(n: usize, k: usize, seed: u64) -> Vec<f64> {
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
    (0..n * k)
        .map(|_| rng.sample::<f64, _>(rand_distr::StandardNormal))
        .collect()
}

#[test]
fn projection_equals_the_dense_orthogonal_projector() {
    for net in [
        hex(6),
        ForceNetwork::from_packing(
            &Packing::from_file(generate::snooker(6).unwrap(), Path::new("s")).unwrap(),
        )
        .unwrap(),
    ] {
        let n = net.n_forces();
        let ns = nullspace::dense(&net, &NullSpaceSettings::default()).unwrap();
        let pr = Projector::new(&net, &ProjectorSettings::default()).unwrap();
        assert_eq!(pr.dimension(), ns.dimension);
        assert_eq!(pr.rank(), ns.rank);
        assert_eq!(pr.balance_rank(), ns.balance_rank);
        let k = 5;
        let g = gaussians(n, k, 3);
        let mut p = g.clone();
        let mut w = ProjectionWork::default();
        let r = pr.project(&mut p, k, &mut w).unwrap();
        assert!(r.residual < 1e-13 && r.solves >= 1, "{r:?}");
        // V Vᵀ g with the SVD basis
        for c in 0..k {
            let gc = &g[c * n..(c + 1) * n];
            let mut q = vec![0.0; n];
            for j in 0..ns.dimension {
                let v = ns.column(j);
                let a: f64 = v.iter().zip(gc).map(|(x, y)| x * y).sum();
                for i in 0..n {
                    q[i] += a * v[i];
                }
            }
            let err = q
                .iter()
                .zip(&p[c * n..(c + 1) * n])
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(err < 1e-12, "{}: |P g - V Vᵀ g| = {err:e}", net.name);
        }
        // the least-norm solution equals the SVD one
        let (f0, _) = pr.least_norm_solution(&mut w).unwrap();
        let err = f0
            .iter()
            .zip(&ns.particular)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(err < 1e-12 * net.force_unit.max(1.0), "{err:e}");
    }
}

#[test]
fn dependent_rows_are_found_on_the_supernodal_fallback() {
    // 64 x 64: faer picks the supernodal factor. Hiding the periodicity (no known
    // dependency dropped) and duplicating the pressure row forces the simplicial
    // detection pass: 2 balance rows and 1 scale row are dependent.
    let mut net = hex(64);
    let np = 64 * 64;
    let ns_dim = np - 1;
    let clean = Projector::new(&net, &ProjectorSettings::default()).unwrap();
    assert!(clean.report.supernodal);
    assert_eq!(clean.dimension(), ns_dim);
    net.periodic = false;
    let (c, v) = net.scale.row(0);
    let row: Vec<(usize, f64)> = c.iter().cloned().zip(v.iter().cloned()).collect();
    net.scale
        .push_row(row.iter().map(|&(j, x)| (j, 2.0 * x)).collect());
    net.scale_rhs.push(2.0 * net.scale_rhs[0]);
    net.scale_names.push("pressure again".into());
    let pr = Projector::new(&net, &ProjectorSettings::default()).unwrap();
    assert_eq!(pr.report.dependent_rows, 3, "{:?}", pr.report);
    assert!(pr.report.detection_pass && !clean.report.detection_pass);
    assert_eq!(pr.report.dependent_balance_rows, 2);
    assert_eq!(pr.dimension(), ns_dim);
    assert_eq!(pr.balance_rank(), 2 * np - 2);
    let n = net.n_forces();
    let mut p = gaussians(n, 8, 5);
    let r = pr
        .project(&mut p, 8, &mut ProjectionWork::default())
        .unwrap();
    assert!(r.residual < 1e-13, "{r:?}");
    // the same projection as without the extra row
    let mut q = gaussians(n, 8, 5);
    clean
        .project(&mut q, 8, &mut ProjectionWork::default())
        .unwrap();
    let err = p
        .iter()
        .zip(&q)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(err < 1e-11, "{err:e}");
    // LP rows: independent, as many as the rank
    assert_eq!(pr.lp_equalities(&net).0.len(), pr.rank());
}

#[test]
fn pinned_forces_get_no_direction_and_an_inconsistent_row_is_reported() {
    let mut net = hex(6);
    net.pins = vec![0, 7];
    let pr = Projector::new(&net, &ProjectorSettings::default()).unwrap();
    let ns = nullspace::dense(&net, &NullSpaceSettings::default()).unwrap();
    assert_eq!(pr.dimension(), ns.dimension);
    let n = net.n_forces();
    let mut p = gaussians(n, 3, 1);
    pr.project(&mut p, 3, &mut ProjectionWork::default())
        .unwrap();
    for c in 0..3 {
        assert_eq!(p[c * n], 0.0);
        assert_eq!(p[c * n + 7], 0.0);
    }
    // a scale row on pinned forces only, with a non-zero target
    net.scale.push_row(vec![(0, 1.0), (7, 1.0)]);
    net.scale_rhs.push(1.0);
    net.scale_names.push("pinned load".into());
    assert!(matches!(
        Projector::new(&net, &ProjectorSettings::default()),
        Err(FneError::Inconsistent(_))
    ));
}

#[test]
fn bad_projector_settings_are_refused_with_the_field_named() {
    assert!(ProjectorSettings::default().validate().is_ok());
    let d = ProjectorSettings::default();
    for (s, field) in [
        (
            ProjectorSettings {
                pivot_tol: 0.0,
                ..d
            },
            "projector.pivot_tol",
        ),
        (
            ProjectorSettings {
                refine_tol: -1.0,
                ..d
            },
            "projector.refine_tol",
        ),
        (
            ProjectorSettings {
                fail_tol: f64::NAN,
                ..d
            },
            "projector.fail_tol",
        ),
        (
            ProjectorSettings { max_solves: 0, ..d },
            "projector.max_solves",
        ),
        (
            ProjectorSettings {
                batch_doubles: 0,
                ..d
            },
            "projector.batch_doubles",
        ),
    ] {
        match s.validate() {
            Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}
