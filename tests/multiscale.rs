//! Coarse hat directions (src/multiscale.rs) relax the long-wavelength force fluctuations
//! that wheel moves alone relax slowly.
//!
//! The chains start at the uniform network (all forces equal), where the pooled second moment
//! <f^2> is lowest. On the hexagonal 64x64 lattice with wheels only and the default 200-sweep
//! burn-in, <f^2> is still low (the long wavelengths have not grown) and R-hat flags the
//! drift; with the coarse levels the same burn-in agrees with a 20x longer one. On 32x32, where a wheels-only
//! chain can be burnt in 100x longer, both routes agree.

mod common;

use fne::constraints::ForceNetwork;
use fne::geometry::generate;
use fne::geometry::Packing;
use fne::run::{prepare, BasisKind, RunState, SampleSettings};
use std::path::Path;

/// Pooled <f^2> of class "all", its standard error (sd of the per-sample class value over the
/// square root of the bulk ESS across chains), the bulk ESS and the rank-normalised split R-hat.
fn second_moment(
    l: usize,
    anisotropy: f64,
    coarse_levels: usize,
    burn_in: u64,
    seed: u64,
) -> (f64, f64, f64, f64) {
    let file = generate::hexagonal_with_anisotropy(l, l, 0.0, 1.0, anisotropy).unwrap();
    let p = Packing::from_file(file, Path::new("hex32")).unwrap();
    let net = ForceNetwork::from_packing(&p).unwrap();
    let settings = SampleSettings {
        samples_per_chain: 2000,
        chains: 4,
        seed,
        burn_in_sweeps: burn_in,
        burn_in_rule: fne::run::BurnInRule::Fixed,
        basis: BasisKind::Local,
        coarse_levels,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = prepare(net, &settings).unwrap();
    if coarse_levels > 0 {
        assert!(
            setup.nullspace.levels().len() >= 4,
            "{:?}",
            setup.nullspace.levels()
        );
    }
    let mut state = RunState::new(&setup, &settings);
    state.burn_in(&setup).unwrap();
    state.advance(&setup, settings.samples_per_chain).unwrap();
    let all = 0; // class "all" comes first
    let traces: Vec<&[f64]> = state
        .observations
        .iter()
        .map(|o| o.trace_m2[all].0.as_slice())
        .collect();
    common::pooled_trace_stats(&traces)
}

fn z(a: (f64, f64, f64, f64), b: (f64, f64, f64, f64)) -> f64 {
    (a.0 - b.0) / (a.1.powi(2) + b.1.powi(2)).sqrt()
}

fn show(label: &str, r: (f64, f64, f64, f64)) {
    eprintln!(
        "{label}: <f^2> = {:.6} +- {:.6} (bulk ESS {:.0}, R-hat {:.3})",
        r.0, r.1, r.2, r.3
    );
}

#[test]
fn coarse_levels_and_a_long_wheel_chain_agree_on_the_second_moment() {
    let reference = second_moment(32, 0.0, 0, 20_000, 11);
    let coarse = second_moment(32, 0.0, 8, 200, 12);
    let wrong = second_moment(32, 0.1, 8, 200, 13);
    show("32x32 wheels, burn-in 20000", reference);
    show("32x32 coarse, burn-in   200", coarse);
    show("32x32 coarse, anisotropy 0.1", wrong);
    let (zc, zw) = (z(coarse, reference), z(wrong, reference));
    eprintln!("z(coarse) = {zc:.2}, z(anisotropic reference) = {zw:.2}");
    assert!(zc.abs() < 5.0, "coarse-level chains disagree: z = {zc:.2}");
    assert!(
        zw.abs() > 5.0,
        "the anisotropic <f^2> was not rejected: z = {zw:.2}"
    );
}

#[test]
fn wheels_alone_leave_a_burn_in_bias_that_coarse_levels_remove() {
    let reference = second_moment(64, 0.0, 8, 4000, 21);
    let coarse = second_moment(64, 0.0, 8, 200, 22);
    let wheels = second_moment(64, 0.0, 0, 200, 23);
    show("64x64 coarse, burn-in 4000", reference);
    show("64x64 coarse, burn-in  200", coarse);
    show("64x64 wheels, burn-in  200", wheels);
    let (zc, zw) = (z(coarse, reference), z(wheels, reference));
    eprintln!("z(coarse) = {zc:.2}, z(wheels only) = {zw:.2}");
    assert!(zc.abs() < 5.0, "coarse-level chains disagree: z = {zc:.2}");
    // The wheels-only chains are still drifting: R-hat flags them (and their estimate is low
    // by ~0.4%, about 4 of its own, drift-inflated, standard errors: shown, not asserted).
    assert!(
        coarse.3 < 1.01 && reference.3 < 1.01,
        "coarse R-hat {:.3}",
        coarse.3
    );
    assert!(
        wheels.3 > 1.01,
        "wheels-only R-hat {:.3} did not flag the drift",
        wheels.3
    );
    // per sample the coarse levels mix <f^2> much faster
    assert!(
        coarse.2 > 3.0 * wheels.2,
        "ESS {:.0} vs {:.0}",
        coarse.2,
        wheels.2
    );
}
