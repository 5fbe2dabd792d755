//! `fne tail` (umbrella sampling on one force, `studies::tail`): the stitched ln P against
//! exact laws far into the tail.

use fne::constraints::ForceNetwork;
use fne::run::SampleSettings;
use fne::studies::tail::{tail, TailCurve, TailSettings};

/// ln of the exact density of x = f/<f> averaged over [lo, hi] (force units) for n forces
/// summing to `total` (Sec. 6.3): CDF 1 - (1 - f/X)^(n-1), <f> = X/n.
fn simplex_ln_p(n: usize, total: f64, lo: f64, hi: f64) -> f64 {
    let m = (n - 1) as f64;
    let (u, v) = (1.0 - lo / total, 1.0 - hi.min(total) / total);
    // (u^m - v^m) / (hi - lo) * <f>, computed in logs
    let lu = m * u.ln();
    let lv = m * v.max(0.0).ln();
    let diff = lu + (-(lv - lu).exp()).ln_1p();
    diff - (hi - lo).ln() + (total / n as f64).ln()
}

fn settings(down_to: f64, samples: u64, seed: u64) -> TailSettings {
    TailSettings {
        down_to,
        sample: SampleSettings {
            samples_per_chain: samples,
            chains: 4,
            seed,
            burn_in_sweeps: 50,
            ..Default::default()
        },
        ..TailSettings::default()
    }
}

/// (max |z| of single bins, correlated chi^2, bins) of the curve against the exact law for
/// `n_law` forces.
fn compare(c: &TailCurve, n_law: usize, total: f64) -> (f64, f64, usize) {
    let mut worst = 0.0f64;
    for b in c.bins.iter().filter(|b| b.counts >= 20) {
        let z = (b.ln_p - simplex_ln_p(n_law, total, b.f_lo, b.f_hi)) / b.ln_p_se;
        worst = worst.max(z.abs());
    }
    let (chi2, used) = c.chi2_against(|lo, hi| simplex_ln_p(n_law, total, lo, hi), 20);
    (worst, chi2, used)
}

/// chi^2 of `used` bins is accepted below used + 5 sqrt(2 used).
fn accepted(chi2: f64, used: usize) -> bool {
    chi2 < used as f64 + 5.0 * (2.0 * used as f64).sqrt()
}

fn check_simplex(n: usize, samples: u64) {
    let total = 2.5;
    let net = ForceNetwork::stress_only(n, total).unwrap();
    let s = settings(1e-42, samples, 3);
    let r = tail(net, &s).unwrap();
    let c = &r.curves[0];
    println!(
        "n = {n}: {} windows, depth ln P = {:.2} (log10 {:.2}) at x = {:.4}, reached {}, \
         end point {}, <f> = {:.6} (exact {:.6})",
        c.windows.len(),
        c.depth_ln_p,
        c.depth_ln_p / std::f64::consts::LN_10,
        c.depth_x,
        c.reached,
        c.end_point,
        r.mean_force,
        total / n as f64
    );
    for b in c.bins.iter().step_by(7) {
        println!(
            "  w {:3} x {:.5} ln P {:9.3} ± {:.3} exact {:9.3} counts {}",
            b.window,
            b.x,
            b.ln_p,
            b.ln_p_se,
            simplex_ln_p(n, total, b.f_lo, b.f_hi),
            b.counts
        );
    }
    assert!(c.depth_ln_p <= (1e-40f64).ln(), "depth {}", c.depth_ln_p);
    let (z, chi2, used) = compare(c, n, total);
    println!("exact law: max |z| = {z:.2}, correlated chi2 = {chi2:.1} over {used} bins");
    assert!(z < 5.0 && accepted(chi2, used));
    for wrong in [n - 1, n + 1] {
        let (zw, chi2w, _) = compare(c, wrong, total);
        println!("wrong law n = {wrong}: max |z| = {zw:.2}, chi2 = {chi2w:.1}");
        assert!(!accepted(chi2w, used), "the law for {wrong} forces was not rejected");
    }
}

#[test]
fn simplex_of_ten_forces_down_to_1e_40() {
    check_simplex(10, 2000);
}

#[test]
fn simplex_of_hundred_forces_down_to_1e_40() {
    check_simplex(100, 2000);
}
