//! Patch self-stresses (`--basis patches`, src/nullspace/patches.rs): every column lies in
//! null(A) and inside its patch, and with the complement they span null(A); the patch route
//! samples the dense route's ensemble on a jammed packing (P(f) bin by bin within 5 combined
//! standard errors, a wrong reference rejected); the same seed gives the same result.

mod common;
use common::max_z;
use fne::analysis::observe::ClassResult;
use fne::constraints::ForceNetwork;
use fne::geometry::{Packing, PackingFile};
use fne::nullspace::patches::{patch_self_stresses, PatchSettings};
use fne::nullspace::wheels::LocalSettings;
use fne::run::{BasisKind, BasisRoute, RunResults, SampleSettings, Setup};
use std::path::Path;

/// The shipped jammed packing (256 disks), with its anisotropy replaced when given.
fn jammed(anisotropy: Option<f64>) -> ForceNetwork {
    let path = common::shipped("jammed-256.json");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    if let Some(a) = anisotropy {
        v["target"]["anisotropy"] = serde_json::json!(a);
    }
    let file: PackingFile = serde_json::from_value(v).unwrap();
    let p = Packing::from_file(file, Path::new("jammed-256")).unwrap();
    ForceNetwork::from_packing(&p).unwrap()
}

#[test]
fn patch_columns_are_local_self_stresses_in_the_null_space() {
    let net = jammed(None);
    let small = PatchSettings {
        radius: 7,
        stride: 3,
        ..Default::default()
    };
    let p = patch_self_stresses(&net, &small, &LocalSettings::default()).unwrap();
    let n = net.n_forces();
    assert!(
        p.patches > 10 && p.columns.len() >= 10,
        "{} patches",
        p.patches
    );
    assert!(
        !p.columns.is_empty(),
        "no self-stress in {} patches",
        p.patches
    );
    let rows = net.rows();
    let mut largest = 0usize;
    for (k, col) in p.columns.iter().enumerate() {
        let mut x = vec![0.0; n];
        for &(i, v) in col {
            x[i] = v;
        }
        let norm: f64 = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12, "column {k}: norm {norm}");
        let ax = rows.mul_vec(&x);
        let worst = ax.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(worst < 1e-12, "column {k}: |A x| {worst:e}");
        largest = largest.max(col.len());
    }
    // local: a column of a 7-hop ball holds a fraction of the 532 forces
    assert!(largest < n / 2, "largest column {largest} of {n} forces");
    assert!(p.residual_balance < 1e-12 && p.residual_scale < 1e-12);
    // bad settings name the field
    let e = patch_self_stresses(
        &net,
        &PatchSettings {
            radius: 0,
            stride: 2,
            ..Default::default()
        },
        &Default::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("patches.radius"), "{e}");
    for bad in [-0.1, f64::NAN, f64::INFINITY] {
        let e = PatchSettings {
            min_coverage: bad,
            ..small
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("patches.min_coverage"), "{bad}: {e}");
    }
    // settings written before the field existed mean the threshold 0.3
    let old: PatchSettings = serde_json::from_str(r#"{"radius": 7, "stride": 3}"#).unwrap();
    assert_eq!(
        old.min_coverage,
        fne::nullspace::patches::PATCH_MIN_COVERAGE
    );
    assert_eq!(
        old,
        PatchSettings {
            complement_radius: 0,
            ..small
        }
    );
}

/// The setup of jammed-256 on `basis` with the patch settings `patches`.
fn prepare(basis: BasisKind, patches: PatchSettings) -> Setup {
    let mut s = SampleSettings {
        basis,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    s.numerics.patches = patches;
    fne::run::prepare(jammed(None), &s).unwrap()
}

/// Sample with fixed histogram edges [0, upper) so that runs can be compared bin by bin.
fn run(
    net: ForceNetwork,
    basis: BasisKind,
    seed: u64,
    patches: PatchSettings,
) -> (Setup, RunResults) {
    let mut settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        burn_in_sweeps: 5000,
        samples_per_chain: 40000,
        seed,
        basis,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    settings.numerics.patches = patches;
    common::sample_with_upper(net, &settings, 3.0)
}

fn all(res: &RunResults) -> &ClassResult {
    common::class(&res.classes, "all")
}

#[test]
fn patch_and_dense_routes_give_the_same_force_distribution_on_a_jammed_packing() {
    let small = PatchSettings {
        radius: 7,
        stride: 3,
        complement_radius: LOCAL_COMPLEMENT_RADIUS,
        ..Default::default()
    };
    let (sd, dense) = run(jammed(None), BasisKind::Dense, 31, small);
    let (sp, patch) = run(jammed(None), BasisKind::Patches, 32, small);
    assert_eq!(sp.nullspace.basis(), BasisKind::Patches);
    assert_eq!(sp.nullspace.dimension, sd.nullspace.dimension);
    match &sp.nullspace.route {
        BasisRoute::Mixed {
            wheels,
            wheel_rank,
            complement,
            span,
            patches,
            ..
        } => {
            assert!(*patches && *wheels > 0 && *wheel_rank > 0);
            assert_eq!(wheel_rank + complement, sd.nullspace.dimension);
            assert_eq!(span.rank, sd.nullspace.dimension);
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(sp.chain.moves, fne::sample::MoveKind::Coordinate);
    assert!(patch.final_residual < 1e-11, "{}", patch.final_residual);
    assert!(patch.min_force_seen_relative >= -1e-12);
    // a second independent route, the projector's isotropic moves
    let (_, projected) = run(jammed(None), BasisKind::Projected, 37, small);
    let (zp, used_p) = max_z(all(&projected), all(&patch));
    eprintln!("jammed-256: projected vs patches max z {zp:.2} over {used_p} bins");
    assert!(used_p >= 20 && zp < 5.0, "max z {zp:.2} over {used_p} bins");
    let (z, used) = max_z(all(&dense), all(&patch));
    eprintln!("jammed-256: dense vs patches max z {z:.2} over {used} bins");
    assert!(used >= 20 && z < 5.0, "max z {z:.2} over {used} bins");
    // the wrong reference: the same packing under anisotropic stress (its own is -0.006;
    // 0.1 and beyond need attractive forces)
    let (_, other) = run(jammed(Some(0.05)), BasisKind::Dense, 33, small);
    let (zw, _) = max_z(all(&other), all(&patch));
    eprintln!("anisotropy 0.05 vs patches: max z {zw:.2}");
    assert!(
        zw > 5.0,
        "a different stress was not rejected (max z {zw:.2})"
    );
    // same seed, same result
    let (_, again) = run(jammed(None), BasisKind::Patches, 32, small);
    assert_eq!(
        format!("{:?}", all(&again).bins),
        format!("{:?}", all(&patch).bins)
    );
}

/// Smallest singular value of `Vᵀ D` (V the dense orthonormal basis, D the directions scaled
/// to unit length): how well the worst-covered direction of null(A) is reached by a move.
fn worst_coverage(
    v: &fne::nullspace::basis::Directions,
    d: &fne::nullspace::basis::Directions,
    n: usize,
) -> f64 {
    let dense = |dirs: &fne::nullspace::basis::Directions, k: usize| {
        let mut x = vec![0.0; n];
        for (i, w) in dirs.col(k).entries() {
            x[i] = w;
        }
        let norm = x.iter().map(|y| y * y).sum::<f64>().sqrt();
        x.iter().map(|y| y / norm).collect::<Vec<f64>>()
    };
    let vs: Vec<Vec<f64>> = (0..v.len()).map(|k| dense(v, k)).collect();
    let ds: Vec<Vec<f64>> = (0..d.len()).map(|k| dense(d, k)).collect();
    let c = faer::Mat::from_fn(vs.len(), ds.len(), |i, j| {
        vs[i].iter().zip(&ds[j]).map(|(a, b)| a * b).sum::<f64>()
    });
    let s = fne::nullspace::svd::svd_seq(c.as_ref(), false, false)
        .unwrap()
        .s;
    s.iter().cloned().fold(f64::INFINITY, f64::min)
}

/// On jammed-256 (radius 7, stride 3) the 12 patch columns span 10 dimensions, two of them
/// only through near-cancelling combinations (singular values 1.5e-3 and 1.6e-5 of Vᵀ W):
/// coordinate moves froze those directions (var(f/<f>) stayed at its start value for 20000
/// sweeps, examples/patch_start.rs). Directions covered below PATCH_MIN_COVERAGE now join the
/// complement, so every direction of null(A) is reached by some move.
#[test]
fn weakly_covered_patch_directions_join_the_complement() {
    let small = PatchSettings {
        radius: 7,
        stride: 3,
        complement_radius: 0,
        ..Default::default()
    };
    let (sd, sp) = (
        prepare(BasisKind::Dense, small),
        prepare(BasisKind::Patches, small),
    );
    let n = sd.network.n_forces();
    let v = sd.polytope.columns().unwrap();
    let d = sp.polytope.columns().unwrap();
    let worst = worst_coverage(v, d, n);
    eprintln!("worst-covered direction: singular value {worst:.3e}");
    assert!(
        worst > 0.05,
        "a direction of null(A) is covered at {worst:e}"
    );
    match &sp.nullspace.route {
        BasisRoute::Mixed {
            wheels,
            wheel_rank,
            complement,
            span,
            ..
        } => {
            assert_eq!((*wheels, *wheel_rank, *complement), (12, 7, 24));
            assert!(span.orthogonality <= fne::nullspace::patches::PATCH_MIN_COVERAGE);
        }
        other => panic!("{other:?}"),
    }
    // `min_coverage` is the threshold the route uses: 0 leaves all 10 dimensions of the
    // columns' span to them, the two near-frozen ones included (the basis before the fix).
    let s0 = prepare(
        BasisKind::Patches,
        PatchSettings {
            min_coverage: 0.0,
            ..small
        },
    );
    match &s0.nullspace.route {
        BasisRoute::Mixed {
            wheel_rank,
            complement,
            ..
        } => assert_eq!((*wheel_rank, *complement), (10, 21)),
        other => panic!("{other:?}"),
    }
    assert!(
        s0.nullspace.basis_note.contains("singular value >= 0)"),
        "{}",
        s0.nullspace.basis_note
    );
    let worst0 = worst_coverage(v, s0.polytope.columns().unwrap(), n);
    assert!(
        worst0 < 1e-3,
        "threshold 0: worst-covered direction {worst0:e}"
    );
}

/// Regions of 8 hops on the 256-disk packing (the default, 12, is meant for thousands of
/// particles; 5-hop regions of this packing hold no self-stress).
const LOCAL_COMPLEMENT_RADIUS: usize = 8;

/// The localised complement (src/nullspace/localize.rs): its columns are exact self-stresses
/// of their regions (in null(A), unit norm, a fraction of the forces), they take over part
/// of the dense complement, and every direction of null(A) is still reached by some move.
#[test]
fn localised_complement_columns_are_local_self_stresses_and_shrink_the_dense_complement() {
    let prep = |complement_radius| {
        let patches = PatchSettings {
            radius: 7,
            stride: 3,
            complement_radius,
            ..Default::default()
        };
        prepare(BasisKind::Patches, patches)
    };
    let counts = |s: &Setup| match &s.nullspace.route {
        BasisRoute::Mixed {
            wheels,
            complement,
            span,
            ..
        } => {
            assert_eq!(span.rank, s.nullspace.dimension);
            (*wheels, *complement)
        }
        other => panic!("{other:?}"),
    };
    let (s0, s1) = (prep(0), prep(LOCAL_COMPLEMENT_RADIUS));
    let ((k0, c0), (k1, c1)) = (counts(&s0), counts(&s1));
    eprintln!(
        "patch columns {k0}, dense complement {c0}; localised: +{} columns, dense complement {c1}",
        k1 - k0
    );
    assert!(c0 > 0 && c1 < c0 && k1 > k0, "{k0} {c0} -> {k1} {c1}");
    assert!(s1
        .nullspace
        .basis_note
        .contains("localising the complement"));
    let net = &s1.network;
    let (n, rows) = (net.n_forces(), net.rows());
    let d = s1.polytope.columns().unwrap();
    for k in k0..k1 {
        let mut x = vec![0.0; n];
        let mut nnz = 0;
        for (i, v) in d.col(k).entries() {
            x[i] = v;
            nnz += 1;
        }
        let norm: f64 = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((norm - 1.0).abs() < 1e-12, "column {k}: norm {norm}");
        let worst = rows.mul_vec(&x).iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(worst < 1e-12, "column {k}: |A x| {worst:e}");
        assert!(nnz < n / 2, "column {k}: {nnz} of {n} forces");
    }
    let sd = prepare(BasisKind::Dense, PatchSettings::default());
    let worst = worst_coverage(sd.polytope.columns().unwrap(), d, n);
    assert!(
        worst > 0.05,
        "a direction of null(A) is covered at {worst:e}"
    );
    // settings stored before the field existed keep their dense complement
    let old: PatchSettings = serde_json::from_str(r#"{"radius": 8, "stride": 4}"#).unwrap();
    assert_eq!(old.complement_radius, 0);
    assert_eq!(
        PatchSettings::default().complement_radius,
        fne::nullspace::localize::DEFAULT_LOCALIZE_RADIUS
    );
}

/// `--basis auto` takes the patch route on a 2D jammed packing of at least
/// `AUTO_PATCHES_MIN_FORCES` forces (jammed 2048: 4300 forces, where it does 19x less work
/// than the dense basis from the projector, docs/patches.md), and keeps that dense basis
/// below (jammed 1024: 2141 forces, where the dense basis does 3.6x less work).
#[test]
fn auto_takes_the_patch_route_on_large_2d_jammed_packings_only() {
    use fne::geometry::generate::jammed::{jammed, JammedSettings};
    let settings = SampleSettings {
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let net = |n: usize| {
        let file = jammed(&JammedSettings::new(n)).expect("jammed").file;
        ForceNetwork::from_packing(&Packing::from_file(file, Path::new("jammed")).unwrap()).unwrap()
    };
    let big = net(2048);
    assert!(big.n_forces() >= fne::run::AUTO_PATCHES_MIN_FORCES);
    let s = fne::run::prepare(big, &settings).unwrap();
    let note = &s.nullspace.basis_note;
    assert!(note.starts_with("patches: auto"), "{note}");
    assert_eq!(s.nullspace.basis(), BasisKind::Patches, "{note}");
    assert!(s.polytope.n_directions() >= s.nullspace.dimension);
    let small = net(1024);
    assert!(small.n_forces() < fne::run::AUTO_PATCHES_MIN_FORCES);
    let s = fne::run::prepare(small, &settings).unwrap();
    assert_eq!(
        s.nullspace.route,
        BasisRoute::DenseFromProjector,
        "{}",
        s.nullspace.basis_note
    );
}
