//! The projected route's interior point without an LP: the analytic centre by Newton's method
//! on sparse Cholesky factors (src/centre.rs), with the max-min-force LP only as a fallback.
//!
//! - On diluted lattices (up to 64 x 64, 11059 forces), a jammed packing and an umbrella
//!   window (inequality rows) the start is the analytic centre, strictly interior (every
//!   free force and inequality slack > 0, |A f − b|/|b| at round-off).
//! - Implicit zeros are still found (by the LP) and pinned, identically to the dense route
//!   and to one LP per force; the face is then started from its analytic centre.
//! - Infeasible targets are still `FneError::Infeasible`, unbounded ones `Unbounded`; a
//!   positive row combination (one solve) proves boundedness where no row is positive.
//! - Chains started at the analytic centre and at the LP's max-min point give the same P(f)
//!   within 5 combined standard errors, while a different ensemble (another anisotropy) is
//!   rejected.

mod common;
use common::max_z;
use fne::analysis::observe::ClassResult;
use fne::constraints::ForceNetwork;
use fne::error::FneError;
use fne::geometry::Packing;
use fne::nullspace::projector::ProjectionWork;
use fne::run::{prepare, BasisKind, RunResults, RunState, SampleSettings, Setup};
use fne::sample::DirectionSource;
use std::path::Path;

fn diluted(l: usize, seed: u64, dilution: f64) -> ForceNetwork {
    let file = fne::geometry::generate::diluted::disordered(l, seed, dilution).unwrap();
    let p = Packing::from_file(file, Path::new("diluted")).unwrap();
    ForceNetwork::from_packing(&p).unwrap()
}

fn jammed_256() -> ForceNetwork {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/jammed-256.json");
    ForceNetwork::from_packing(&Packing::load(&path).unwrap()).unwrap()
}

fn projected(samples: u64, seed: u64) -> SampleSettings {
    SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        basis: BasisKind::Projected,
        samples_per_chain: samples,
        seed,
        exact_fmax_limit: 0,
        ..Default::default()
    }
}

const CENTRE: &str = "not needed: analytic centre";

/// The start of a projected setup is strictly interior and on A f = b; returns the smallest
/// free force and inequality slack, relative to the force unit.
fn check_interior(setup: &Setup) -> (f64, f64) {
    // the projected route, or (auto, small forces x D) the dense basis built from its projector
    let ns = &setup.nullspace;
    assert!(
        ns.basis() == BasisKind::Projected
            || (ns.basis() == BasisKind::Dense
                && ns.basis_note.contains("from the sparse projector")),
        "{}",
        ns.basis_note
    );
    let net = &setup.network;
    let f = &setup.polytope.offset;
    let unit = net.force_unit;
    let mut pinned = vec![false; f.len()];
    for &p in &net.pins {
        pinned[p] = true;
        assert_eq!(f[p], 0.0, "pinned force {p} is {}", f[p]);
    }
    let min_force = (0..f.len())
        .filter(|&i| !pinned[i])
        .map(|i| f[i])
        .fold(f64::INFINITY, f64::min)
        / unit;
    let min_slack = net
        .inequalities
        .iter()
        .map(|g| (g.upper - g.eval(f)) / g.norm())
        .fold(f64::INFINITY, f64::min)
        / unit;
    assert!(
        min_force > 1e-6,
        "smallest free force {min_force:e} force units"
    );
    assert!(min_slack > 0.0, "smallest inequality slack {min_slack:e}");
    let res = net.rows().relative_residual(f, &net.rhs());
    assert!(res < 1e-12, "|A f - b|/|b| = {res:e}");
    assert!(setup.nullspace.residual_particular < 1e-12);
    // the reported margin is the start's
    let m = setup.interior.margin_relative;
    assert!(
        (m - min_force.min(min_slack)).abs() <= 1e-9 * m,
        "margin {m} vs {min_force} / {min_slack}"
    );
    (min_force, min_slack)
}

#[test]
fn the_start_is_a_strictly_interior_analytic_centre_on_diluted_and_jammed_scenes() {
    // 64 x 64 at dilution 0.1: 11059 forces, the auto route starts as the projected route
    // (and then stores the dense basis built from its projector: 11059 x 2866 fits).
    let auto = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        basis: BasisKind::Auto,
        ..projected(100, 1)
    };
    let cases = [
        ("diluted 12 x 12", diluted(12, 1, 0.1), projected(100, 1)),
        ("diluted 64 x 64", diluted(64, 1, 0.1), auto),
        ("jammed 256", jammed_256(), projected(100, 1)),
    ];
    for (name, net, settings) in cases {
        let setup = prepare(net, &settings).unwrap();
        let (f, _) = check_interior(&setup);
        let s = &setup.interior;
        eprintln!(
            "{name}: {} forces, {}, smallest force {f:.3e} force units",
            setup.network.n_forces(),
            s.lp_status
        );
        assert!(s.lp_status.starts_with(CENTRE), "{name}: {}", s.lp_status);
        assert!(setup.implicit_zeros.is_empty());
        assert!(s.iterations > 0 && s.iterations <= 60, "{name}: {s:?}");
    }
}

#[test]
fn newton_converges_to_the_symmetric_centre_of_the_lattice() {
    // The 8 x 8 lattice at anisotropy 0.3: translations map each bond family onto itself, so
    // the (unique) analytic centre has one force per family, fixed by the three stress rows:
    // the class-uniform solution. Converged tightly (from all forces equal to the force
    // unit), the iteration must find it.
    let file = fne::geometry::generate::hexagonal_with_anisotropy(8, 8, 0.0, 1.0, 0.3).unwrap();
    let net =
        ForceNetwork::from_packing(&Packing::from_file(file, Path::new("hex8")).unwrap()).unwrap();
    let (uniform, _) = fne::lp::start::class_uniform_point(&net, 1e-10).unwrap();
    let proj = fne::nullspace::projector::Projector::new(&net, &Default::default()).unwrap();
    let (rows, rhs, n_balance) = proj.independent_rows(&net);
    assert_eq!(rows.n_rows(), proj.rank());
    let tight = fne::lp::centre::CentreSettings {
        decrement_tol: 1e-8,
        ..Default::default()
    };
    let c = fne::lp::centre::analytic_centre(&net, &rows, &rhs, n_balance, &tight).unwrap();
    let gap = c
        .forces
        .iter()
        .zip(&uniform)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        / net.force_unit;
    eprintln!(
        "{} iterations, max |f - f_uniform| {gap:e} force units",
        c.iterations
    );
    assert!(
        gap < 1e-9,
        "centre and class-uniform solution differ by {gap:e}"
    );
    assert!(
        c.residual < 1e-12 && c.decrement < 1e-8 && c.iterations < 30,
        "residual {:e}, decrement {:e}, {} iterations",
        c.residual,
        c.decrement,
        c.iterations
    );
    // A wrong number of right-hand sides is refused, not read out of bounds.
    assert!(fne::lp::centre::analytic_centre(&net, &rows, &rhs[1..], n_balance, &tight).is_err());
}

#[test]
fn an_umbrella_window_start_satisfies_the_inequality_rows() {
    // 0.1 <= tau <= 0.2 on the 8 x 8 lattice: the class-uniform solution (tau = 0) lies
    // outside the window and is not used; the analytic centre includes the two slacks.
    let file = fne::geometry::generate::hexagonal(8, 8, 0.0, 1.0).unwrap();
    let packing = Packing::from_file(file, Path::new("hex8")).unwrap();
    let an = fne::studies::scan::Anisotropy::of(&packing).unwrap();
    let setup = prepare(an.window(0.1, 0.2), &projected(100, 1)).unwrap();
    let (_, slack) = check_interior(&setup);
    assert!(slack > 1e-3, "slack {slack:e}");
    assert!(
        setup.interior.lp_status.starts_with(CENTRE),
        "{}",
        setup.interior.lp_status
    );
    let tau = an.eval(&setup.polytope.offset);
    assert!(tau > 0.1 && tau < 0.2, "tau {tau}");
}

#[test]
fn implicit_zeros_are_still_found_and_pinned_on_the_projected_route() {
    // 12 x 12 at dilution 0.2, seed 3: 9 bonds carry no force in any solution. The analytic
    // centre does not exist; the LP finds the zeros as on the dense route, and the face is
    // started from its own analytic centre.
    let dense = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        basis: BasisKind::Dense,
        ..projected(100, 1)
    };
    let sd = prepare(diluted(12, 3, 0.2), &dense).unwrap();
    let sp = prepare(diluted(12, 3, 0.2), &projected(100, 1)).unwrap();
    assert_eq!(sp.implicit_zeros.len(), 9);
    assert_eq!(sp.implicit_zeros, sd.implicit_zeros);
    assert_eq!(sp.network.pins, sp.implicit_zeros);
    assert_eq!(sp.nullspace.dimension, sd.nullspace.dimension);
    assert!(sp.interior.margin_full <= 1e-9 * sp.network.force_unit);
    assert!(
        sp.interior.lp_status.starts_with(CENTRE),
        "{}",
        sp.interior.lp_status
    );
    check_interior(&sp);
}

#[test]
fn implicit_zeros_are_exactly_the_forces_whose_maximum_is_zero() {
    // The implicit-equality LPs over the polytope's cone against one LP per force.
    let net = diluted(12, 3, 0.2);
    let st = fne::lp::interior::InteriorSettings::default();
    let zeros = fne::lp::interior::implicit_zeros(&net, &st).unwrap();
    let brute: Vec<usize> = (0..net.n_forces())
        .filter(|&i| {
            let sol = fne::lp::interior::maximise(&net, &[(i, 1.0)], &st).unwrap();
            sol.x[i] <= 1e-7 * net.force_unit
        })
        .collect();
    assert_eq!(zeros.len(), 9);
    assert_eq!(zeros, brute);
}

#[test]
fn infeasible_and_unbounded_targets_keep_their_errors_on_the_projected_route() {
    let expect_infeasible = |name: &str, net: ForceNetwork| match prepare(net, &projected(100, 1)) {
        Err(FneError::Infeasible(m)) => {
            assert!(
                m.contains("attractive") || m.contains("repulsive"),
                "{name}: {m}"
            )
        }
        other => panic!(
            "{name}: expected Infeasible, got {:?}",
            other.map(|s| s.interior)
        ),
    };
    // anisotropy 1.5: beyond cos(2 theta) <= 1 of any bond
    let mut net = diluted(12, 1, 0.1);
    net.scale_rhs[1] = 1.5 * net.scale_rhs[0];
    expect_infeasible("diluted, anisotropy 1.5", net);
    // the jammed packing sheared far beyond its threshold
    let mut net = jammed_256();
    net.scale_rhs[1] = 0.5 * net.scale_rhs[0];
    expect_infeasible("jammed, anisotropy 0.5", net);
    // the 4 x 4 lattice just beyond tau_c = 1 (a class-uniform point does not exist)
    let mut net = {
        let file = fne::geometry::generate::hexagonal_with_anisotropy(4, 4, 0.0, 1.0, 0.5).unwrap();
        ForceNetwork::from_packing(&Packing::from_file(file, Path::new("hex4")).unwrap()).unwrap()
    };
    net.scale_rhs[1] = (1.0 + 1e-6) * net.scale_rhs[0];
    expect_infeasible("lattice beyond tau_c", net);

    // Two boxed clusters with the load on a wall of the first: the second cluster's forces
    // can grow without limit (no positive row combination exists, the LP says so).
    let walls: Vec<serde_json::Value> = [
        (0, "a-left", 1.0),
        (1, "a-right", -1.0),
        (2, "b-left", 1.0),
        (3, "b-right", -1.0),
    ]
    .iter()
    .map(|&(p, w, nx)| serde_json::json!({"particle": p, "normal": [nx, 0.0], "wall": w}))
    .collect();
    let two = serde_json::json!({
        "format": "fne-packing", "version": 1, "dimension": 2,
        "particles": [{"position": [0.0, 0.0], "radius": 0.5}, {"position": [1.0, 0.0], "radius": 0.5},
                      {"position": [5.0, 0.0], "radius": 0.5}, {"position": [6.0, 0.0], "radius": 0.5}],
        "contacts": [{"i": 0, "j": 1}, {"i": 2, "j": 3}],
        "walls": walls,
        "target": {"type": "wall_load", "wall": "a-left", "total": 1.0}
    });
    let p = Packing::from_file(serde_json::from_value(two).unwrap(), Path::new("two")).unwrap();
    let net = ForceNetwork::from_packing(&p).unwrap();
    let proj = fne::nullspace::projector::Projector::new(&net, &Default::default()).unwrap();
    assert!(!proj
        .ones_certify_bounded(&mut ProjectionWork::default())
        .unwrap());
    match prepare(net, &projected(100, 1)) {
        Err(FneError::Unbounded(m)) => assert!(m.contains("can grow without limit"), "{m}"),
        other => panic!("expected Unbounded, got {:?}", other.map(|s| s.interior)),
    }
}

#[test]
fn a_positive_row_combination_proves_boundedness_without_an_lp() {
    // snooker-6 has a wall-load target (no row is positive on every force), yet the
    // row-space part of the all-ones vector is positive: bounded, no boundedness LP.
    let file = fne::geometry::generate::snooker(6).unwrap();
    let net =
        ForceNetwork::from_packing(&Packing::from_file(file, Path::new("s6")).unwrap()).unwrap();
    let proj = fne::nullspace::projector::Projector::new(&net, &Default::default()).unwrap();
    assert!(proj
        .ones_certify_bounded(&mut ProjectionWork::default())
        .unwrap());
    let setup = prepare(net, &projected(100, 1)).unwrap();
    check_interior(&setup);
}

/// Sample `setup` from its offset, histogram edges fixed to [0, upper).
fn sample(setup: &Setup, settings: &SampleSettings, upper: f64) -> RunResults {
    let mut state = RunState::new(setup, settings);
    state.burn_in(setup).unwrap();
    let spec = state.spec.as_mut().unwrap();
    spec.upper.iter_mut().for_each(|u| *u = upper);
    state.advance(setup, settings.samples_per_chain).unwrap();
    state.results(setup).unwrap()
}

fn class<'a>(res: &'a RunResults, name: &str) -> &'a ClassResult {
    res.classes.iter().find(|c| c.name == name).unwrap()
}

/// The same setup started at the max-min-force LP point (the start before the analytic
/// centre), moved onto A f = b by the projector.
fn lp_started(setup: &Setup) -> Setup {
    let ip = fne::lp::interior::max_min_force(&setup.network, &Default::default()).unwrap();
    let mut f = ip.forces;
    let DirectionSource::Projected(p) = &setup.polytope.source else {
        panic!("not projected")
    };
    p.correct(&mut f, &mut ProjectionWork::default()).unwrap();
    let mut s = setup.clone();
    s.polytope.offset = f;
    s
}

#[test]
fn the_analytic_centre_start_samples_the_same_ensemble_as_the_lp_start() {
    let net = diluted(12, 1, 0.1);
    let upper = 5.0 * net.force_unit;
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        chains: 2,
        ..projected(1500, 21)
    };
    let centre = prepare(net.clone(), &settings).unwrap();
    assert!(centre.interior.lp_status.starts_with(CENTRE));
    let lp = lp_started(&centre);
    let gap: f64 = centre
        .polytope
        .offset
        .iter()
        .zip(&lp.polytope.offset)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        gap > 0.1 * net.force_unit,
        "the two starts differ ({gap:e})"
    );
    let a = sample(&centre, &settings, upper);
    let b = sample(
        &lp,
        &SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            seed: 22,
            ..settings.clone()
        },
        upper,
    );
    for name in ["all", "bond0", "bond60"] {
        let (z, used) = max_z(class(&a, name), class(&b, name));
        eprintln!("{name}: centre vs LP start, max z {z:.2} over {used} bins");
        assert!(
            used >= 20 && z < 5.0,
            "{name}: max z {z:.2} over {used} bins"
        );
    }
    // The wrong reference: the same lattice at anisotropy 0.15, from the LP start.
    let mut other = net;
    other.scale_rhs[1] = 0.15 * other.scale_rhs[0];
    let wrong = lp_started(&prepare(other, &settings).unwrap());
    let w = sample(
        &wrong,
        &SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            seed: 23,
            ..settings.clone()
        },
        upper,
    );
    let (zw, _) = max_z(class(&w, "bond0"), class(&a, "bond0"));
    eprintln!("anisotropy 0.15 vs centre start: bond0 max z {zw:.2}");
    assert!(
        zw > 5.0,
        "the anisotropic ensemble was not rejected ({zw:.2})"
    );
}
