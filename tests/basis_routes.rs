//! The dense (SVD, isotropic moves) and local (wheel, coordinate moves) routes sample the
//! same ensemble: on the hexagonal 8x8 lattice at isotropic stress, P(f) of all forces agrees
//! bin by bin within 5 combined standard errors, while the P(f) of the same lattice at
//! anisotropy 0.3 (a different ensemble) is rejected.

use fne::constraints::ForceNetwork;
use fne::generate;
use fne::geometry::Packing;
use fne::observe::ClassResult;
use fne::pipeline::{prepare, BasisKind, RunResults, RunState, SampleSettings, Setup};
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
    let settings = SampleSettings {
        samples_per_chain: samples,
        seed,
        basis,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = prepare(net, &settings).unwrap();
    let mut state = RunState::new(&setup, &settings);
    state.burn_in(&setup).unwrap();
    let spec = state.spec.as_mut().unwrap();
    spec.upper.iter_mut().for_each(|u| *u = upper);
    state.advance(&setup, samples).unwrap();
    let res = state.results(&setup).unwrap();
    (setup, res)
}

fn all(res: &RunResults) -> &ClassResult {
    res.classes.iter().find(|c| c.name == "all").unwrap()
}

/// Largest |d1 - d2| / sqrt(se1^2 + se2^2) over bins where both runs have >= 50 counts.
fn max_z(a: &ClassResult, b: &ClassResult) -> (f64, usize) {
    let mut worst: f64 = 0.0;
    let mut used = 0;
    for (x, y) in a.bins.iter().zip(&b.bins) {
        assert_eq!((x.lo, x.hi), (y.lo, y.hi));
        if x.count < 50 || y.count < 50 {
            continue;
        }
        let se = (x.density_se.powi(2) + y.density_se.powi(2)).sqrt();
        worst = worst.max((x.density - y.density).abs() / se);
        used += 1;
    }
    (worst, used)
}

#[test]
fn dense_and_local_bases_give_the_same_force_distribution() {
    let unit = 1.0 / 3f64.sqrt(); // <f> at pressure 1
    let upper = 4.0 * unit;
    let (sd, dense) = run(hex(0.0), BasisKind::Dense, 6000, 3, upper);
    let (sl, local) = run(hex(0.0), BasisKind::Local, 6000, 4, upper);
    assert_eq!(sd.nullspace.basis, BasisKind::Dense);
    assert_eq!(sl.nullspace.basis, BasisKind::Local);
    assert_eq!(sd.nullspace.dimension, 63);
    assert_eq!(sl.nullspace.dimension, 63);
    // 64 wheels, then the coarse hats of radius 2 (src/multiscale.rs)
    assert_eq!(sl.nullspace.levels[0].columns, 64);
    assert_eq!(
        sl.polytope.n_directions(),
        sl.nullspace.levels.iter().map(|l| l.columns).sum::<usize>()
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
        samples_per_chain: 100,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = prepare(net, &settings).unwrap();
    assert_eq!(
        setup.nullspace.basis,
        BasisKind::Local,
        "{}",
        setup.nullspace.basis_note
    );
    assert_eq!(setup.nullspace.dimension, 20 * 20 - 1);
    assert_eq!(setup.chain.moves, fne::sampler::MoveKind::Coordinate);
    let p = Packing::from_file(generate::snooker(6).unwrap(), Path::new("s6")).unwrap();
    let net = ForceNetwork::from_packing(&p).unwrap();
    let setup = prepare(net, &settings).unwrap();
    assert_eq!(setup.nullspace.basis, BasisKind::Dense);
    // asking for the local basis where it does not exist is a typed error
    let net = ForceNetwork::from_packing(&p).unwrap();
    let e = prepare(
        net,
        &SampleSettings {
            basis: BasisKind::Local,
            ..settings
        },
    )
    .unwrap_err();
    assert!(matches!(e, fne::FneError::Setting { .. }), "{e}");
}
