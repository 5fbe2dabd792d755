//! Biaxial scans: the stitched umbrella-window ln Omega(tau) agrees with a direct histogram of
//! tau in the window-free polytope, and P(f) at fixed tau agrees with `sample` on a packing
//! whose target has that anisotropy.

mod common;
use fne::constraints::ForceNetwork;
use fne::geometry::generate;
use fne::geometry::Packing;
use fne::run::{sample, SampleSettings};
use fne::studies::scan::{direct_ln_omega, omega_curve, Anisotropy, ScanSettings};
use std::path::Path;

fn lattice(tau: f64) -> Packing {
    let f = if tau == 0.0 {
        generate::hexagonal(4, 4, 0.0, 1.0).unwrap()
    } else {
        generate::hexagonal_with_anisotropy(4, 4, 0.0, 1.0, tau).unwrap()
    };
    Packing::from_file(f, Path::new("hex4x4")).unwrap()
}

#[test]
fn lattice_anisotropy_range_is_minus_half_to_one_at_zero_angle() {
    // bond families at 0, 60, 120 degrees with zero shear: tau = (F0 - F60)/(F0 + 2 F60)
    let an = Anisotropy::of(&lattice(0.0)).unwrap();
    let (lo, hi) = an.range().unwrap();
    assert!((lo + 0.5).abs() < 1e-7, "tau_min {lo}");
    assert!((hi - 1.0).abs() < 1e-7, "tau_max {hi}");
}

#[test]
fn stitched_ln_omega_agrees_with_a_direct_histogram() {
    let an = Anisotropy::of(&lattice(0.0)).unwrap();
    let sample_settings = SampleSettings {
        samples_per_chain: 20_000,
        chains: 4,
        seed: 3,
        burn_in_sweeps: 100,
        burn_in_rule: fne::run::BurnInRule::Fixed,
        ..Default::default()
    };
    let s = ScanSettings {
        from: -0.4,
        to: 0.8,
        steps: 0,
        windows: 6,
        bins_per_window: 8,
        sample: sample_settings.clone(),
        ..Default::default()
    };
    let curve = omega_curve(&an, &s).unwrap();
    let nb = curve.ln_omega.len();
    let (direct, dse, dcount) = direct_ln_omega(&an, s.from, s.to, nb, &sample_settings).unwrap();
    // align the direct histogram at the same reference bin
    let gref = curve
        .tau_lo
        .iter()
        .position(|&t| t <= curve.tau_ref && curve.tau_ref < t + (s.to - s.from) / nb as f64)
        .unwrap();
    let (dref, dref_se) = (direct[gref], dse[gref]);
    let mut worst: f64 = 0.0;
    let mut worst_flat: f64 = 0.0;
    let mut used = 0;
    for g in 0..nb {
        if dcount[g] < 400 || g == gref {
            continue;
        }
        let d = direct[g] - dref;
        let e = (curve.ln_omega_se[g].powi(2) + dse[g].powi(2) + dref_se.powi(2)).sqrt();
        worst = worst.max(((curve.ln_omega[g] - d) / e).abs());
        // a deliberately wrong reference: a flat ln Omega
        worst_flat = worst_flat.max((d / e).abs());
        used += 1;
    }
    println!(
        "compared {used} bins, worst |z| = {worst:.2}, flat reference worst |z| = {worst_flat:.2}"
    );
    assert!(used >= 8, "only {used} bins with direct statistics");
    assert!(
        worst < 5.0,
        "stitched ln Omega deviates from the direct histogram by {worst:.2} sigma"
    );
    assert!(
        worst_flat > 5.0,
        "a flat ln Omega was not rejected ({worst_flat:.2})"
    );
    // the volume falls steeply towards the ends of the range
    assert!(
        curve.ln_omega[nb - 1] < -3.0,
        "ln Omega at tau = 0.8 is {}",
        curve.ln_omega[nb - 1]
    );
}

#[test]
fn fixed_tau_ensemble_of_a_scan_matches_sample_on_that_target() {
    let tau = 0.3;
    let an = Anisotropy::of(&lattice(0.0)).unwrap();
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 8_000,
        seed: 4,
        histogram_upper: Some(2.5),
        n_bins: 25,
        ..Default::default()
    };
    let (_, _, via_scan) = sample(an.at(tau), &settings).unwrap();
    let direct_net = ForceNetwork::from_packing(&lattice(tau)).unwrap();
    let (_, _, direct) = sample(
        direct_net,
        &SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            seed: 5,
            ..settings.clone()
        },
    )
    .unwrap();
    let a = common::class(&via_scan.classes, "all");
    let b = common::class(&direct.classes, "all");
    let mut worst: f64 = 0.0;
    for (x, y) in a.bins.iter().zip(&b.bins) {
        if x.count < 100 || y.count < 100 {
            continue;
        }
        let e = (x.density_se.powi(2) + y.density_se.powi(2)).sqrt();
        worst = worst.max(((x.density - y.density) / e).abs());
    }
    assert!(
        worst < 5.0,
        "P(f) at tau = {tau} from the scan and from sample differ by {worst:.2} sigma"
    );
    // the isotropic ensemble is a different one and must be distinguishable
    let (_, _, iso) = sample(an.at(0.0), &settings).unwrap();
    let c = common::class(&iso.classes, "all");
    let mut worst_wrong: f64 = 0.0;
    for (x, y) in a.bins.iter().zip(&c.bins) {
        if x.count < 100 || y.count < 100 {
            continue;
        }
        let e = (x.density_se.powi(2) + y.density_se.powi(2)).sqrt();
        worst_wrong = worst_wrong.max(((x.density - y.density) / e).abs());
    }
    assert!(
        worst_wrong > 5.0,
        "tau = 0 and tau = {tau} are indistinguishable ({worst_wrong:.2})"
    );
}
