//! The dense (SVD, isotropic moves), local (wheel, coordinate moves) and projected (sparse
//! Cholesky projector, batched isotropic moves) routes sample the same ensemble: on the
//! hexagonal 8x8 lattice at isotropic stress, P(f) of all forces agrees bin by bin within 5
//! combined standard errors, while the P(f) of the same lattice at anisotropy 0.3 (a
//! different ensemble) is rejected. The projected route also agrees with the dense one on a
//! walled scene (snooker-6), on an umbrella window of a biaxial scan (extra inequality rows)
//! and on a diluted lattice, where no local basis exists.

mod common;
use common::max_z;
use fne::analysis::observe::ClassResult;
use fne::constraints::ForceNetwork;
use fne::geometry::generate;
use fne::geometry::Packing;
use fne::run::{prepare, BasisKind, RunResults, SampleSettings, Setup};
use std::path::Path;

fn hex(anisotropy: f64) -> ForceNetwork {
    let file = generate::hexagonal_with_anisotropy(8, 8, 0.0, 1.0, anisotropy).unwrap();
    let p = Packing::from_file(file, Path::new("hex8")).unwrap();
    ForceNetwork::from_packing(&p).unwrap()
}

/// Sample with fixed histogram edges [0, upper) so that runs can be compared bin by bin.
fn run(
    net: ForceNetwork,
    basis: BasisKind,
    samples: u64,
    seed: u64,
    upper: f64,
) -> (Setup, RunResults) {
    run_with(net, basis, samples, seed, upper, None)
}

/// [`run`] with an optional number of moves per sweep.
fn run_with(
    net: ForceNetwork,
    basis: BasisKind,
    samples: u64,
    seed: u64,
    upper: f64,
    sweep_moves: Option<u64>,
) -> (Setup, RunResults) {
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: samples,
        seed,
        basis,
        exact_fmax_limit: 0,
        sweep_moves,
        ..Default::default()
    };
    common::sample_with_upper(net, &settings, upper)
}

fn all(res: &RunResults) -> &ClassResult {
    common::class(&res.classes, "all")
}

#[test]
fn dense_and_local_bases_give_the_same_force_distribution() {
    let unit = 1.0 / 3f64.sqrt(); // <f> at pressure 1
    let upper = 4.0 * unit;
    let (sd, dense) = run(hex(0.0), BasisKind::Dense, 6000, 3, upper);
    let (sl, local) = run(hex(0.0), BasisKind::Local, 6000, 4, upper);
    assert_eq!(sd.nullspace.basis(), BasisKind::Dense);
    assert_eq!(sl.nullspace.basis(), BasisKind::Local);
    assert_eq!(sd.nullspace.dimension, 63);
    assert_eq!(sl.nullspace.dimension, 63);
    // 64 wheels, then the coarse hats of radius 2 (src/multiscale.rs)
    assert_eq!(sl.nullspace.levels()[0].columns, 64);
    assert_eq!(
        sl.polytope.n_directions(),
        sl.nullspace
            .levels()
            .iter()
            .map(|l| l.columns)
            .sum::<usize>()
    );
    // the local basis and its offset are exact to round-off, and the chains stay on A f = b
    assert!(
        sl.nullspace.residual_basis < 1e-14,
        "{}",
        sl.nullspace.residual_basis
    );
    assert!(
        sl.nullspace.residual_particular < 1e-13,
        "{}",
        sl.nullspace.residual_particular
    );
    assert!(local.final_residual < 1e-11, "{}", local.final_residual);
    assert!(local.min_force_seen_relative >= -1e-12);
    let (z, used) = max_z(all(&dense), all(&local));
    assert!(used >= 25, "only {used} bins compared");
    eprintln!("dense vs local: max z {z:.2} over {used} bins");
    assert!(
        z < 5.0,
        "dense and local P(f) differ by {z:.2} combined sigma"
    );
    // a deliberately wrong reference: the lattice at anisotropy 0.3
    let (_, aniso) = run(hex(0.3), BasisKind::Dense, 6000, 5, upper);
    let (zw, _) = max_z(all(&aniso), all(&local));
    eprintln!("anisotropic reference vs local: max z {zw:.2}");
    assert!(
        zw > 5.0,
        "the anisotropic P(f) was not rejected (max z {zw:.2})"
    );
}

#[test]
fn auto_chooses_local_for_large_lattices_and_dense_for_boxed_scenes() {
    let file = generate::hexagonal(20, 20, 0.0, 1.0).unwrap();
    let p = Packing::from_file(file, Path::new("hex24")).unwrap();
    let net = ForceNetwork::from_packing(&p).unwrap();
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 100,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = prepare(net, &settings).unwrap();
    assert_eq!(
        setup.nullspace.basis(),
        BasisKind::Local,
        "{}",
        setup.nullspace.basis_note
    );
    assert_eq!(setup.nullspace.dimension, 20 * 20 - 1);
    assert_eq!(setup.chain.moves, fne::sample::MoveKind::Coordinate);
    let p = Packing::from_file(generate::snooker(6).unwrap(), Path::new("s6")).unwrap();
    let net = ForceNetwork::from_packing(&p).unwrap();
    let setup = prepare(net, &settings).unwrap();
    assert_eq!(setup.nullspace.basis(), BasisKind::Dense);
    // asking for the local basis where it does not exist is a typed error
    let net = ForceNetwork::from_packing(&p).unwrap();
    let e = prepare(
        net,
        &SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            basis: BasisKind::Local,
            ..settings
        },
    )
    .unwrap_err();
    assert!(matches!(e, fne::FneError::Setting { .. }), "{e}");
}

fn class<'a>(res: &'a RunResults, name: &str) -> &'a ClassResult {
    res.classes.iter().find(|c| c.name == name).unwrap()
}

/// Invariants of a projected run: the offset and directions are exact to round-off and the
/// chains stay on A f = b, with no negative force recorded.
fn check_projected(setup: &Setup, res: &RunResults) {
    assert_eq!(
        setup.nullspace.basis(),
        BasisKind::Projected,
        "{}",
        setup.nullspace.basis_note
    );
    assert_eq!(setup.chain.moves, fne::sample::MoveKind::Isotropic);
    assert!(
        setup.nullspace.residual_basis < 1e-13,
        "{}",
        setup.nullspace.residual_basis
    );
    assert!(
        setup.nullspace.residual_particular < 1e-12,
        "{}",
        setup.nullspace.residual_particular
    );
    assert!(res.final_residual < 1e-11, "{}", res.final_residual);
    assert!(res.min_force_seen_relative >= -1e-12);
    for c in &res.chains {
        assert!(c.zero_chords * 100 < c.moves, "{c:?}");
        assert!(c.max_drift < 1e-10, "{c:?}");
    }
}

#[test]
fn projected_route_gives_the_lattice_force_distribution() {
    let unit = 1.0 / 3f64.sqrt();
    let upper = 4.0 * unit;
    let (sd, dense) = run(hex(0.0), BasisKind::Dense, 6000, 3, upper);
    let (sl, local) = run(hex(0.0), BasisKind::Local, 6000, 4, upper);
    let (sp, proj) = run(hex(0.0), BasisKind::Projected, 3000, 6, upper);
    check_projected(&sp, &proj);
    assert_eq!(sp.nullspace.dimension, 63);
    assert_eq!(sp.nullspace.rank, sd.nullspace.rank);
    assert_eq!(sp.nullspace.balance_rank, sd.nullspace.balance_rank);
    assert_eq!(sp.polytope.n_directions(), 63);
    for (name, other) in [("dense", &dense), ("local", &local)] {
        let (z, used) = max_z(all(other), all(&proj));
        eprintln!("{name} vs projected: max z {z:.2} over {used} bins");
        assert!(used >= 25, "only {used} bins compared");
        assert!(
            z < 5.0,
            "{name} and projected P(f) differ by {z:.2} combined sigma"
        );
    }
    let _ = sl;
    let (_, aniso) = run(hex(0.3), BasisKind::Dense, 6000, 5, upper);
    let (zw, _) = max_z(all(&aniso), all(&proj));
    eprintln!("anisotropic reference vs projected: max z {zw:.2}");
    assert!(
        zw > 5.0,
        "the anisotropic P(f) was not rejected by the projected run (max z {zw:.2})"
    );
}

#[test]
fn projected_route_on_walls_and_on_an_umbrella_window() {
    // snooker-6: walls, a wall-load target, five dimensions.
    let p = Packing::from_file(generate::snooker(6).unwrap(), Path::new("s6")).unwrap();
    let snooker = ForceNetwork::from_packing(&p).unwrap();
    let upper = 3.0;
    let (sd, dense) = run(snooker.clone(), BasisKind::Dense, 40_000, 7, upper);
    let (sp, proj) = run(snooker, BasisKind::Projected, 40_000, 8, upper);
    check_projected(&sp, &proj);
    assert_eq!(sp.nullspace.dimension, sd.nullspace.dimension);
    assert_eq!(sp.nullspace.rank, sd.nullspace.rank);
    for name in ["wall", "interparticle"] {
        let (z, used) = max_z(class(&dense, name), class(&proj, name));
        eprintln!("snooker-6 {name}: dense vs projected max z {z:.2} over {used} bins");
        assert!(
            used >= 20 && z < 5.0,
            "{name}: max z {z:.2} over {used} bins"
        );
    }
    // The wrong reference: the wall forces against the interparticle ones.
    let (zw, _) = max_z(class(&dense, "interparticle"), class(&proj, "wall"));
    assert!(zw > 5.0, "wall vs interparticle not rejected ({zw:.2})");

    // An umbrella window 0.1 <= tau <= 0.2 of the lattice's biaxial scan: two extra
    // inequality rows; the free polytope has one more dimension (64).
    let file = generate::hexagonal(8, 8, 0.0, 1.0).unwrap();
    let packing = Packing::from_file(file, Path::new("hex8")).unwrap();
    let an = fne::studies::scan::Anisotropy::of(&packing).unwrap();
    let unit = 1.0 / 3f64.sqrt();
    let upper = 4.0 * unit;
    let (_, dense) = run(an.window(0.1, 0.2), BasisKind::Dense, 6000, 9, upper);
    let (sp, proj) = run(an.window(0.1, 0.2), BasisKind::Projected, 3000, 10, upper);
    check_projected(&sp, &proj);
    assert_eq!(sp.nullspace.dimension, 64);
    assert_eq!(sp.polytope.inequalities.len(), 2);
    let (z, used) = max_z(class(&dense, "bond0"), class(&proj, "bond0"));
    eprintln!("window: dense vs projected bond0 max z {z:.2} over {used} bins");
    assert!(
        used >= 20 && z < 5.0,
        "window bond0: max z {z:.2} over {used} bins"
    );
    // The wrong reference: the neighbouring window 0.2 <= tau <= 0.3.
    let (_, shifted) = run(an.window(0.2, 0.3), BasisKind::Dense, 6000, 11, upper);
    let (zw, _) = max_z(class(&shifted, "bond0"), class(&proj, "bond0"));
    eprintln!("shifted window vs projected: max z {zw:.2}");
    assert!(zw > 5.0, "the shifted window was not rejected ({zw:.2})");
}

#[test]
fn projected_route_on_a_diluted_lattice_without_local_basis() {
    // 12 x 12 at dilution 0.2, seed 3: 9 bonds carry no force in any solution (pinned).
    let net = |seed| {
        let file = fne::geometry::generate::diluted::disordered(12, seed, 0.2).unwrap();
        let p = Packing::from_file(file, Path::new("diluted")).unwrap();
        ForceNetwork::from_packing(&p).unwrap()
    };
    // no wheel basis: asking for it is a typed error
    let e = prepare(
        net(3),
        &SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            basis: BasisKind::Local,
            samples_per_chain: 100,
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(e, fne::FneError::Setting { .. }), "{e}");
    let unit = 0.6;
    let upper = 5.0 * unit;
    let (sd, dense) = run(net(3), BasisKind::Dense, 6000, 12, upper);
    let (sp, proj) = run(net(3), BasisKind::Projected, 3000, 13, upper);
    check_projected(&sp, &proj);
    assert_eq!(sp.nullspace.dimension, sd.nullspace.dimension);
    assert_eq!(sp.nullspace.rank, sd.nullspace.rank);
    assert_eq!(sp.nullspace.balance_rank, sd.nullspace.balance_rank);
    assert_eq!(sp.implicit_zeros.len(), 9);
    assert_eq!(sp.implicit_zeros, sd.implicit_zeros);
    let (z, used) = max_z(all(&dense), all(&proj));
    eprintln!("diluted: dense vs projected max z {z:.2} over {used} bins");
    assert!(used >= 25 && z < 5.0, "max z {z:.2} over {used} bins");
    // The wrong reference: the undiluted lattice.
    let (_, full) = run(hex(0.0), BasisKind::Dense, 6000, 14, upper);
    let (zw, _) = max_z(all(&full), all(&proj));
    eprintln!("undiluted reference vs diluted projected: max z {zw:.2}");
    assert!(zw > 5.0, "the undiluted P(f) was not rejected ({zw:.2})");
}

#[test]
fn auto_avoids_the_svd_for_large_scenes_without_local_basis() {
    // diluted 40x40 at dilution 0.1: 4320 forces, wheels that do not span null(A) (fewer
    // than half its dimension, so not the mixed basis) -> the projector, and as forces x D
    // fits the budget, the dense orthonormal basis built from it (no SVD). At dilution 0.05
    // most particles keep their wheel and auto takes the mixed basis (tests/mixed_basis.rs).
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 100,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let net = |l| {
        let file = fne::geometry::generate::diluted::disordered(l, 1, 0.1).unwrap();
        let p = Packing::from_file(file, Path::new("diluted")).unwrap();
        ForceNetwork::from_packing(&p).unwrap()
    };
    let big = net(40);
    assert!(big.n_forces() > fne::run::AUTO_PROJECTED_MIN_FORCES);
    let setup = prepare(big, &settings).unwrap();
    assert_eq!(setup.nullspace.basis(), BasisKind::Dense);
    let note = &setup.nullspace.basis_note;
    assert!(
        note.starts_with("dense: auto, an orthonormal basis of null(A) from the sparse projector")
            && note.contains("instead of projected: auto, the local basis is not available"),
        "{note}"
    );
    assert_eq!(setup.nullspace.dimension, setup.polytope.n_directions());
    // coordinate moves do not exist on the projected route: a typed error
    let e = prepare(
        net(8),
        &SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            basis: BasisKind::Projected,
            moves: Some(fne::sample::MoveKind::Coordinate),
            ..settings.clone()
        },
    )
    .unwrap_err();
    assert!(matches!(e, fne::FneError::Setting { .. }), "{e}");
}
