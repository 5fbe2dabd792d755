//! Sec. 6.3: n forces with only sum f = X. The single-force density is the finite-size
//! Boltzmann law P(x; n) = (n-1)/X (1 - x/X)^(n-2), i.e. CDF 1 - (1 - x/X)^(n-1).

mod common;
use common::{class, max_abs_z};
use fne::constraints::ForceNetwork;
use fne::run::{sample, SampleSettings};
use fne::sample::MoveKind;

fn cdf(n: usize, total: f64) -> impl Fn(f64) -> f64 {
    move |x: f64| 1.0 - (1.0 - (x / total).clamp(0.0, 1.0)).powi(n as i32 - 1)
}

fn check(n: usize, samples: u64) {
    check_with(n, samples, SampleSettings::default());
}

fn check_with(n: usize, samples: u64, base: SampleSettings) {
    let total = 2.5;
    let net = ForceNetwork::stress_only(n, total).unwrap();
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: samples,
        seed: 7,
        ..base
    };
    let (setup, _, res) = sample(net, &settings).unwrap();
    assert_eq!(setup.nullspace.dimension, n - 1);
    let all = class(&res.classes, "all");
    // the mean is exact: X/n
    assert!((all.mean - total / n as f64).abs() < 1e-9 * total);
    let (z, used) = max_abs_z(all, cdf(n, total), 50);
    assert!(used >= 10, "only {used} bins compared");
    assert!(
        z < 5.0,
        "n = {n}: sampled P(x) deviates from (n-1)/X (1-x/X)^(n-2) by {z:.2} sigma"
    );
    // a deliberately wrong reference: the law for about 10% more forces must be rejected
    let wrong = n + (n / 10).max(1);
    let (zw, _) = max_abs_z(all, cdf(wrong, total), 50);
    assert!(
        zw > 5.0,
        "n = {n}: the wrong law (n = {wrong}) was not rejected (max z {zw:.2})"
    );
    assert!(res.min_force_seen_relative >= -1e-12);
}

#[test]
fn stress_only_three_forces_follow_finite_size_boltzmann() {
    check(3, 20_000);
}

#[test]
fn stress_only_ten_forces_follow_finite_size_boltzmann() {
    check(10, 20_000);
}

#[test]
fn stress_only_hundred_forces_follow_finite_size_boltzmann() {
    check(100, 5_000);
}

/// Over-relaxed coordinate moves (reflection through the chord midpoint with probability
/// 0.9) keep the uniform measure: the exact law holds, the wrong one is rejected.
#[test]
fn reflected_coordinate_moves_keep_the_finite_size_boltzmann_law() {
    for n in [10, 100] {
        check_with(
            n,
            5_000,
            SampleSettings {
                burn_in_rule: fne::run::BurnInRule::Fixed,
                moves: Some(MoveKind::Coordinate),
                reflect: fne::run::Reflect::Probability(0.9),
                ..Default::default()
            },
        );
    }
}
