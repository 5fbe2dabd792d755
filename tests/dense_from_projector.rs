//! `--basis auto` above 500 forces without wheels stores a dense orthonormal basis of null(A)
//! built from the sparse projector (projected Gaussian directions + Cholesky QR, no SVD)
//! when forces x dimension fits the budget. The sampler on it is the dense route's (tested
//! elsewhere against exact laws); what is new is the basis, so these tests pin its span.

use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::nullspace::projector::{ProjectionWork, Projector, ProjectorSettings};
use fne::nullspace::{self, NullSpaceSettings};
use fne::run::{prepare, BasisKind, SampleSettings};
use std::path::Path;

fn jammed(n: usize) -> ForceNetwork {
    let file = fne::geometry::generate::jammed::jammed(
        &fne::geometry::generate::jammed::JammedSettings::new(n),
    )
    .unwrap()
    .file;
    ForceNetwork::from_packing(&Packing::from_file(file, Path::new("jammed")).unwrap()).unwrap()
}

fn diluted(l: usize, seed: u64, dilution: f64) -> ForceNetwork {
    let file = fne::geometry::generate::diluted::disordered(l, seed, dilution).unwrap();
    let p = Packing::from_file(file, Path::new("diluted")).unwrap();
    ForceNetwork::from_packing(&p).unwrap()
}

/// `|| V^T Q ||_F^2` for column-major n x d bases: d when the orthonormal V and Q span the
/// same space, less by ~1 per direction of Q outside span(V).
fn shared_dimension(v: &[f64], q: &[f64], n: usize) -> f64 {
    let (dv, dq) = (v.len() / n, q.len() / n);
    let mut s = 0.0;
    for a in 0..dv {
        for b in 0..dq {
            let x: f64 = (0..n).map(|i| v[a * n + i] * q[b * n + i]).sum();
            s += x * x;
        }
    }
    s
}

#[test]
fn projector_basis_is_orthonormal_and_spans_the_svd_null_space() {
    for (name, net) in [
        ("diluted 12 x 12", diluted(12, 1, 0.1)),
        ("jammed 256", {
            let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/jammed-256.json");
            ForceNetwork::from_packing(&Packing::load(&path).unwrap()).unwrap()
        }),
        ("jammed 512", jammed(512)),
    ] {
        let n = net.n_forces();
        let svd = nullspace::dense(&net, &NullSpaceSettings::default()).unwrap();
        let proj = Projector::new(&net, &ProjectorSettings::default()).unwrap();
        assert_eq!(proj.dimension(), svd.dimension, "{name}: dimension");
        let (q, residual) = proj
            .dense_null_basis(&net, &mut ProjectionWork::default())
            .unwrap();
        let d = svd.dimension;
        assert_eq!(q.len(), n * d);
        assert!(residual < 1e-12, "{name}: |A Q| = {residual:e}");
        // orthonormal columns
        let mut worst = 0.0f64;
        for a in 0..d {
            for b in 0..=a {
                let x: f64 = (0..n).map(|i| q[a * n + i] * q[b * n + i]).sum();
                worst = worst.max((x - if a == b { 1.0 } else { 0.0 }).abs());
            }
        }
        assert!(worst < 1e-12, "{name}: |Q^T Q - I| = {worst:e}");
        // the same space as the SVD's null space
        let shared = shared_dimension(&svd.basis, &q, n);
        assert!(
            (shared - d as f64).abs() < 1e-8,
            "{name}: shared {shared} of {d}"
        );
        // a deliberately wrong basis (one column replaced by a unit vector along one force,
        // which does not balance) is told apart
        let mut wrong = q.clone();
        for (i, w) in wrong.iter_mut().enumerate().take(n) {
            *w = if i == 0 { 1.0 } else { 0.0 };
        }
        let shared_wrong = shared_dimension(&svd.basis, &wrong, n);
        assert!(
            shared_wrong < d as f64 - 0.5,
            "{name}: wrong basis shares {shared_wrong} of {d}"
        );
    }
}

#[test]
fn auto_stores_the_projector_basis_above_the_projected_threshold() {
    // 40 x 40 at dilution 0.1: above AUTO_PROJECTED_MIN_FORCES, wheels that do not span
    // null(A) and are fewer than half its dimension (at 0.05 auto takes the mixed basis,
    // tests/mixed_basis.rs)
    let net = diluted(40, 1, 0.1);
    let n = net.n_forces();
    assert!(n > fne::run::AUTO_PROJECTED_MIN_FORCES, "{n} forces");
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 100,
        ..Default::default()
    };
    let setup = prepare(net.clone(), &settings).unwrap();
    let ns = &setup.nullspace;
    assert_eq!(ns.basis(), BasisKind::Dense, "{}", ns.basis_note);
    assert_eq!(ns.route, fne::run::BasisRoute::DenseFromProjector);
    assert!(
        ns.basis_note.contains("from the sparse projector"),
        "{}",
        ns.basis_note
    );
    assert!(ns.residual_basis < 1e-10);
    let cols = setup.polytope.columns().expect("stored directions");
    assert_eq!(cols.len(), ns.dimension);
    let f0 = &setup.polytope.offset;
    assert!(f0.iter().all(|&f| f > 0.0), "start strictly positive");
    assert!(net.rows().relative_residual(f0, &net.rhs()) < 1e-10);
    // --basis projected still gives the projected route
    let projected = prepare(
        net,
        &SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            basis: BasisKind::Projected,
            ..settings
        },
    )
    .unwrap();
    assert_eq!(projected.nullspace.basis(), BasisKind::Projected);
    assert_eq!(projected.nullspace.dimension, ns.dimension);
}

#[test]
fn auto_keeps_the_svd_for_small_scenes_and_the_projector_basis_above() {
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 100,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    // jammed 128: 254 forces, at most AUTO_DENSE_MAX_FORCES: the SVD
    let small = jammed(128);
    assert!(small.n_forces() <= fne::run::AUTO_DENSE_MAX_FORCES);
    let s = prepare(small, &settings).unwrap();
    assert!(
        matches!(s.nullspace.route, fne::run::BasisRoute::DenseSvd(_)),
        "{}",
        s.nullspace.basis_note
    );
    // the shipped jammed-256 (532 forces, no wheels): the projector's dense basis, the same
    // dimension as the SVD's, a start on A f = b
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/jammed-256.json");
    let net = ForceNetwork::from_packing(&Packing::load(&path).unwrap()).unwrap();
    assert!(net.n_forces() > fne::run::AUTO_PROJECTED_MIN_FORCES);
    let s = prepare(net.clone(), &settings).unwrap();
    assert_eq!(s.nullspace.route, fne::run::BasisRoute::DenseFromProjector);
    assert!(s.nullspace.residual_basis < 1e-12);
    let svd = nullspace::dense(&net, &NullSpaceSettings::default()).unwrap();
    assert_eq!(s.nullspace.dimension, svd.dimension);
    assert_eq!(s.polytope.n_directions(), svd.dimension);
    assert!(net.rows().relative_residual(&s.polytope.offset, &net.rhs()) < 1e-10);
    assert!(s.polytope.offset.iter().all(|&f| f > 0.0));
    assert!(s
        .polytope
        .columns()
        .is_some_and(|d| d.dense && d.orthonormal));
}

#[test]
fn projector_basis_has_the_same_bits_on_any_number_of_threads() {
    // jammed 1024: 2141 forces, D = 134, several batches projected in parallel
    let net = jammed(1024);
    let proj = Projector::new(&net, &ProjectorSettings::default()).unwrap();
    assert!(proj.dimension() > proj.batch_size(), "one batch only");
    let basis = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            proj.dense_null_basis(&net, &mut ProjectionWork::default())
                .unwrap()
        })
    };
    let (q1, r1) = basis(1);
    assert!(r1 < 1e-12, "|A Q| = {r1:e}");
    for threads in [2, 3] {
        let (q, r) = basis(threads);
        assert_eq!(r.to_bits(), r1.to_bits(), "{threads} threads");
        assert!(
            q.iter().zip(&q1).all(|(a, b)| a.to_bits() == b.to_bits()),
            "{threads} threads: Q differs"
        );
    }
}
