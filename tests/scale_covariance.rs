//! Scale covariance (issue 14): forces in any unit and lengths in any unit give the same
//! ensemble. With the force scale lambda and the length scale mu, every force is lambda times
//! the unit-scale force, so means / lambda, the histograms in f / <f> (counts, and densities
//! times lambda), R-hat, ESS and the target-ESS stopping decision must not change.
//!
//! * `power_of_two_scales_are_exactly_covariant` (proptest, CI-sized: 8 cases): lambda =
//!   2^k, k in [-500, 500] (10^±150), mu = 2^j, j in [-330, 330] (10^±100). Scaling by a
//!   power of two is exact in floating point, so every compared number is bit-identical
//!   (relative difference 0).
//!
//! Lengths are scaled on the wall-load scene (snooker-3), where they enter only through the
//! unit contact normals. On a stress-target scene the stress rows scale as 1/mu against the
//! balance rows, so the SVD gives another (equally valid) basis of the same null space and
//! the chains differ sample by sample: the ensemble is the same, the samples are not. The
//! lattice is scaled in its forces only (pressure times lambda).
//! * `decimal_scales_are_covariant_to_round_off`: lambda = 10^±150, 10^±9, mu = 10^±100.
//!   The scaled chains follow the unit-scale chains up to round-off; moments, densities and
//!   ESS agree to 1e-9 relative, the histogram counts and the stopping decision exactly.
//!   R-hat is compared to 1e-4: its folded (tail) half ranks |x - median|, and the two draws
//!   next to the median tie or not depending on the last bit (observed: differences of
//!   ~2e-6).
//!
//! Before the fix the second-moment R-hat and ESS were null below ~1e-9 force units, a
//! 1e-200 run stopped at its first check on a null ESS, and above ~1e154 every density_se was
//! 0 (f^2 under/overflowed).

mod common;

use fne::analysis::observe::ClassResult;
use fne::constraints::ForceNetwork;
use fne::geometry::{Packing, PackingFile, TargetSpec};
use fne::run::{sample, RunResults, SampleSettings};
use proptest::prelude::*;
use std::path::Path;

/// The packing file of `scene` with forces times `lambda` and lengths times `mu`.
fn scene(scene: usize, lambda: f64, mu: f64) -> PackingFile {
    let mut f: PackingFile = match scene {
        0 => serde_json::from_str(
            &std::fs::read_to_string(common::shipped("snooker-3.json")).unwrap(),
        )
        .unwrap(),
        _ => fne::geometry::generate::hexagonal(4, 4, 15.0, 1.0).unwrap(),
    };
    for p in &mut f.particles {
        p.radius *= mu;
        for x in &mut p.position {
            *x *= mu;
        }
    }
    if let Some(b) = &mut f.periodic_box {
        for x in b {
            *x *= mu;
        }
    }
    match &mut f.target {
        TargetSpec::WallLoad { total, .. } | TargetSpec::TotalForce { total } => *total *= lambda,
        TargetSpec::Stress {
            pressure,
            shear,
            volume,
            ..
        } => {
            // stress = sum f r n / V: forces x lambda, lengths x mu -> stress x lambda / mu
            if let Some(p) = pressure {
                *p *= lambda / mu;
            }
            if let Some(s) = shear {
                *s *= lambda / mu;
            }
            if let Some(v) = volume {
                *v *= mu * mu;
            }
        }
    }
    f
}

fn run(file: PackingFile, settings: &SampleSettings) -> RunResults {
    let p = Packing::from_file(file, Path::new("scaled")).expect("valid packing");
    let net = ForceNetwork::from_packing(&p).expect("network");
    sample(net, settings).expect("sample").2
}

fn settings(target: bool, seed: u64) -> SampleSettings {
    SampleSettings {
        samples_per_chain: if target { 500 } else { 1500 },
        target_ess: target.then_some(1500.0),
        max_samples_per_chain: 20_000,
        chains: 3,
        seed,
        burn_in_sweeps: 50,
        burn_in_rule: fne::run::BurnInRule::Fixed,
        ..Default::default()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / a.abs().max(b.abs())
    }
}

/// Same within `tol` relative, NaN matching NaN.
fn close(what: &str, a: f64, b: f64, tol: f64) -> std::result::Result<(), String> {
    if (a.is_nan() && b.is_nan()) || rel(a, b) <= tol {
        Ok(())
    } else {
        Err(format!(
            "{what}: {a:e} (unit scale) vs {b:e} (scaled back), rel {:.2e}",
            rel(a, b)
        ))
    }
}

/// Compare `scaled` (forces times `lambda`) with `unit`; R-hat within `rhat_tol`.
fn compare(
    unit: &RunResults,
    scaled: &RunResults,
    lambda: f64,
    tol: f64,
    rhat_tol: f64,
) -> std::result::Result<(), String> {
    for (a, b) in unit.classes.iter().zip(&scaled.classes) {
        let n = &a.name;
        close(&format!("{n} mean"), a.mean, b.mean / lambda, tol)?;
        // the second moment in force units^2 may not be representable (1e-300, 1e300):
        // compare it through the mean and the density instead, and the variance relative to
        // the mean squared
        let var = |c: &ClassResult, l: f64| (c.variance / l) / l;
        let v = var(b, lambda);
        if v.is_finite() && v != 0.0 {
            close(&format!("{n} variance"), a.variance, v, tol.max(1e-9))?;
        }
        let m = a.mean.abs();
        if (a.mean_se - b.mean_se / lambda).abs() > tol.max(1e-9) * m.max(a.mean_se) {
            return Err(format!(
                "{n} mean_se {} vs {}",
                a.mean_se,
                b.mean_se / lambda
            ));
        }
        for (d, e, what) in [
            (&a.mean_diag, &b.mean_diag, "mean"),
            (
                &a.second_moment_diag,
                &b.second_moment_diag,
                "second moment",
            ),
        ] {
            close(&format!("{n} {what} R-hat"), d.rhat, e.rhat, rhat_tol)?;
            close(&format!("{n} {what} bulk ESS"), d.ess_bulk, e.ess_bulk, tol)?;
            close(&format!("{n} {what} tail ESS"), d.ess_tail, e.ess_tail, tol)?;
        }
        for (k, (x, y)) in a.bins.iter().zip(&b.bins).enumerate() {
            if x.count != y.count {
                return Err(format!("{n} bin {k}: count {} vs {}", x.count, y.count));
            }
            close(
                &format!("{n} bin {k} density"),
                x.density,
                y.density * lambda,
                tol,
            )?;
            // x = f / <f>: the bin edges over the class mean
            close(
                &format!("{n} bin {k} edge / <f>"),
                x.hi / a.mean,
                y.hi / b.mean,
                tol,
            )?;
            if x.count > 0 && x.density_se > 0.0 {
                close(
                    &format!("{n} bin {k} density_se"),
                    x.density_se,
                    y.density_se * lambda,
                    tol,
                )?;
            }
        }
    }
    let (s, t) = (&unit.stopping, &scaled.stopping);
    if s.stopped_because != t.stopped_because || s.samples_per_chain != t.samples_per_chain {
        return Err(format!(
            "stopping: {:?} at {} vs {:?} at {}",
            s.stopped_because, s.samples_per_chain, t.stopped_because, t.samples_per_chain
        ));
    }
    close("ess_min", s.ess_min, t.ess_min, tol)?;
    for (x, y) in s.checks.iter().zip(&t.checks) {
        if x.0 != y.0 {
            return Err(format!("checks {:?} vs {:?}", s.checks, t.checks));
        }
        close("check ESS", x.1, y.1, tol)?;
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, failure_persistence: None, ..ProptestConfig::default() })]
    #[test]
    fn power_of_two_scales_are_exactly_covariant(
        k in -500i32..=500,
        j in -330i32..=330,
        which in 0usize..2,
        target in any::<bool>(),
        seed in 1u64..1000,
    ) {
        // lengths only where they enter through the contact normals (see the module docs)
        let (lambda, mu) = (2f64.powi(k), if which == 0 { 2f64.powi(j) } else { 1.0 });
        let s = settings(target, seed);
        let unit = run(scene(which, 1.0, 1.0), &s);
        let scaled = run(scene(which, lambda, mu), &s);
        let r = compare(&unit, &scaled, lambda, 0.0, 0.0);
        prop_assert!(r.is_ok(), "lambda 2^{}, mu 2^{}, scene {}: {:?}", k, j, which, r);
    }
}

#[test]
fn decimal_scales_are_covariant_to_round_off() {
    for (which, lambda, mu, target) in [
        (0, 1e-150, 1e100, true),
        (0, 1e150, 1e-100, true),
        (0, 1e-9, 1.0, true),
    ] {
        let s = settings(target, 7);
        let unit = run(scene(which, 1.0, 1.0), &s);
        let scaled = run(scene(which, lambda, mu), &s);
        if let Err(e) = compare(&unit, &scaled, lambda, 1e-9, 1e-4) {
            panic!("lambda {lambda:e}, mu {mu:e}, scene {which}: {e}");
        }
    }
}

/// On the lattice (D = 15, isotropic moves) the chains of a decimal force scale part from the
/// unit-scale chains after enough moves: the last-bit differences of the scaled numbers are
/// amplified by the chord end points, as between any two nearby starts. The ensembles must
/// still agree bin by bin within 5 combined standard errors (P(f/<f>)), and a 2 % wider
/// ensemble must be rejected.
#[test]
fn decimal_force_scales_on_the_lattice_agree_statistically() {
    // common bins: [0, 3 <f>) at every scale
    let s = |lambda: f64| SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 20_000,
        chains: 4,
        seed: 3,
        histogram_upper: Some(3.0 * lambda),
        ..Default::default()
    };
    let unit = run(scene(1, 1.0, 1.0), &s(1.0));
    for lambda in [1e150, 1e-150, 1e-9, 1e9] {
        let scaled = run(scene(1, lambda, 1.0), &s(lambda));
        for (a, b) in unit.classes.iter().zip(&scaled.classes) {
            let (z, used) = max_z_scaled(a, b, lambda);
            assert!(
                used >= 10 && z < 5.0,
                "lambda {lambda:e} class {}: max z {z:.2} over {used} bins",
                a.name
            );
            let ds = (a.mean - b.mean / lambda).abs();
            let se = (a.mean_se.powi(2) + (b.mean_se / lambda).powi(2)).sqrt();
            assert!(
                ds <= 5.0 * se + 1e-12 * a.mean,
                "lambda {lambda:e} class {} mean",
                a.name
            );
        }
    }
    // the check rejects a wrong ensemble: the lattice at 1.02 times the pressure, compared as
    // if it were at the unit pressure (every force 2 % too large)
    let wrong = run(scene(1, 1.02, 1.0), &s(1.0));
    let worst = unit
        .classes
        .iter()
        .zip(&wrong.classes)
        .map(|(a, b)| max_z_scaled(a, b, 1.0).0)
        .fold(0.0, f64::max);
    assert!(
        worst > 5.0,
        "a 2 % force error was not seen (max z {worst:.2})"
    );
}

/// Largest |density difference| / combined SE over bins with >= 50 counts in both runs, `b`
/// at forces times `lambda` (its bin edges divided by lambda must be `a`'s to 1e-9), and the
/// number of bins compared.
fn max_z_scaled(a: &ClassResult, b: &ClassResult, lambda: f64) -> (f64, usize) {
    let mut worst: f64 = 0.0;
    let mut used = 0;
    for (x, y) in a.bins.iter().zip(&b.bins) {
        assert!(
            rel(x.hi, y.hi / lambda) < 1e-9,
            "bin edges {} vs {}",
            x.hi,
            y.hi / lambda
        );
        if x.count < 50 || y.count < 50 {
            continue;
        }
        let se = (x.density_se.powi(2) + (y.density_se * lambda).powi(2)).sqrt();
        worst = worst.max((x.density - y.density * lambda).abs() / se);
        used += 1;
    }
    (worst, used)
}

/// The comparison can fail: a run with a different seed, and one whose forces are 1.001
/// times too large, are rejected.
#[test]
fn the_comparison_rejects_a_different_ensemble() {
    let s = settings(false, 7);
    let unit = run(scene(0, 1.0, 1.0), &s);
    let other_seed = run(scene(0, 1.0, 1.0), &settings(false, 8));
    assert!(compare(&unit, &other_seed, 1.0, 1e-9, 1e-4).is_err());
    let scaled = run(scene(0, 1024.0, 1.0), &s);
    assert!(compare(&unit, &scaled, 1024.0, 0.0, 0.0).is_ok());
    assert!(compare(&unit, &scaled, 1024.0 * 1.001, 1e-9, 1e-4).is_err());
}
