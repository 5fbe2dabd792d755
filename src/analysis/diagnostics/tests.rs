//! Unit tests of the diagnostics: known values, an independent reference implementation,
//! AR(1) chains and degenerate input.

use super::chains::{mean, sample_var};
use super::*;
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn normal_chains(seed: u64, m: usize, n: usize) -> Vec<Vec<f64>> {
    let mut r = rng(seed);
    (0..m)
        .map(|_| (0..n).map(|_| r.sample::<f64, _>(StandardNormal)).collect())
        .collect()
}

fn ar1_chain(r: &mut Xoshiro256PlusPlus, n: usize, rho: f64) -> Vec<f64> {
    let s = (1.0 - rho * rho).sqrt();
    let mut x: f64 = r.sample(StandardNormal); // stationary start
    (0..n)
        .map(|_| {
            let e: f64 = r.sample(StandardNormal);
            x = rho * x + s * e;
            x
        })
        .collect()
}

fn refs(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(|c| c.as_slice()).collect()
}

/// Replicate study behind the test tolerances (run with `--ignored --nocapture`): mean and
/// relative standard deviation of the estimators over independent seeds.
#[test]
#[ignore]
fn replicate_study() {
    fn stats(v: &[f64]) -> (f64, f64) {
        let mu = mean(v);
        (mu, sample_var(v).sqrt() / mu)
    }
    let reps = 200;
    for &(m, n) in &[(4usize, 1000usize)] {
        let mut bulk = vec![];
        let mut basic = vec![];
        let mut tail = vec![];
        let mut rh = vec![];
        for seed in 0..reps {
            let c = normal_chains(1000 + seed, m, n);
            let c = refs(&c);
            bulk.push(ess_bulk(&c));
            basic.push(ess_basic(&c));
            tail.push(ess_tail(&c));
            rh.push(rank_normalized_split_rhat(&c));
        }
        let mx = rh.iter().cloned().fold(0.0, f64::max);
        eprintln!(
            "iid {m}x{n}: bulk {:?} basic {:?} tail {:?} min/max bulk {} {} max rhat {mx}",
            stats(&bulk),
            stats(&basic),
            stats(&tail),
            bulk.iter().cloned().fold(f64::INFINITY, f64::min),
            bulk.iter().cloned().fold(0.0, f64::max)
        );
    }
    let rho = 0.9;
    for &(m, n) in &[(4usize, 10000usize)] {
        let theory = (m * n) as f64 * (1.0 - rho) / (1.0 + rho);
        let mut bulk = vec![];
        let mut basic = vec![];
        let mut bm = vec![];
        for seed in 0..reps {
            let mut r = rng(5000 + seed);
            let c: Vec<Vec<f64>> = (0..m).map(|_| ar1_chain(&mut r, n, rho)).collect();
            let cr = refs(&c);
            bulk.push(ess_bulk(&cr) / theory);
            basic.push(ess_basic(&cr) / theory);
            let k = ((n as f64).sqrt() as usize).max(2);
            bm.push(c.iter().map(|x| batch_means_ess(x, k)).sum::<f64>() / theory);
        }
        eprintln!(
            "ar1 {m}x{n}: bulk {:?} basic {:?} bm(sqrt n) {:?}",
            stats(&bulk),
            stats(&basic),
            stats(&bm)
        );
    }
    for &(n, b) in &[(400_000usize, 500usize)] {
        let theory = n as f64 * (1.0 - rho) / (1.0 + rho);
        let mut bm = vec![];
        for seed in 0..reps {
            let mut r = rng(9000 + seed);
            let x = ar1_chain(&mut r, n, rho);
            let mut acc = BatchMeans::new(b);
            x.iter().for_each(|&v| acc.push(v));
            bm.push(acc.ess() / theory);
        }
        eprintln!("ar1 single {n} batch {b}: {:?}", stats(&bm));
    }
    // Location shift of one chain by 1 sd, and one chain with 3x the sd.
    let (mut shift, mut wide_tail, mut wide_bulk, mut wide_split) =
        (vec![], vec![], vec![], vec![]);
    for seed in 0..reps {
        let mut c = normal_chains(20_000 + seed, 4, 1000);
        c[3].iter_mut().for_each(|x| *x += 1.0);
        shift.push(rank_normalized_split_rhat(&refs(&c)));
        let mut c = normal_chains(30_000 + seed, 4, 1000);
        c[3].iter_mut().for_each(|x| *x *= 3.0);
        wide_tail.push(rhat_tail(&refs(&c)));
        wide_bulk.push(rhat_bulk(&refs(&c)));
        wide_split.push(split_rhat(&refs(&c)));
    }
    let lo = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    eprintln!("shift rhat {:?} min {}", stats(&shift), lo(&shift));
    eprintln!("wide tail {:?} min {}", stats(&wide_tail), lo(&wide_tail));
    eprintln!("wide bulk {:?} max {}", stats(&wide_bulk), hi(&wide_bulk));
    eprintln!(
        "wide split {:?} max {}",
        stats(&wide_split),
        hi(&wide_split)
    );
}

fn assert_rel(got: f64, want: f64, tol: f64, what: &str) {
    assert!(
        ((got - want) / want).abs() <= tol,
        "{what}: got {got}, want {want} (rel tol {tol})"
    );
}

// ---- inverse normal CDF ----------------------------------------------------------------

#[test]
fn inv_normal_cdf_known_quantiles() {
    // Φ⁻¹(0.975) as given in the brief / standard tables.
    assert!((inv_normal_cdf(0.975) - 1.959963984540054).abs() < 1e-9);
    assert!((inv_normal_cdf(0.025) + 1.959963984540054).abs() < 1e-9);
    // Lower-tail references obtained by bisecting Φ(x) = erfc(−x/√2)/2 (libm erfc) to
    // machine precision; AS241 claims ~1e-16 relative accuracy, we ask for 1e-13.
    let refs = [
        (0.001, -3.090232306167814),
        (1e-10, -6.3613409024040575),
        (1e-300, -37.0470962993612),
        (0.3, -0.5244005127080409),
        (0.08, -1.4050715603096329),
        (0.42, -0.20189347914185096),
        (0.8413447460685429, 1.0), // Φ(1)
        (0.9, 1.2815515655446004),
    ];
    for (p, z) in refs {
        assert_rel(inv_normal_cdf(p), z, 1e-13, &format!("inv_normal_cdf({p})"));
    }
    assert_eq!(inv_normal_cdf(0.5), 0.0);
    assert_eq!(inv_normal_cdf(0.0), f64::NEG_INFINITY);
    assert_eq!(inv_normal_cdf(1.0), f64::INFINITY);
    assert!(inv_normal_cdf(-0.1).is_nan());
    assert!(inv_normal_cdf(1.1).is_nan());
    assert!(inv_normal_cdf(f64::NAN).is_nan());
    // Antisymmetry where 1 − p is exact, and continuity across the three regions of AS241
    // (|p − 1/2| = 0.425 and sqrt(−ln p) = 5).
    for k in 1..1024 {
        let p = k as f64 / 1024.0;
        assert!((inv_normal_cdf(p) + inv_normal_cdf(1.0 - p)).abs() < 1e-14);
    }
    for edge in [0.075, (-25.0f64).exp()] {
        let (a, b) = (inv_normal_cdf(edge * (1.0 - 1e-12)), inv_normal_cdf(edge));
        assert!(a < b && b - a < 1e-9, "discontinuity at {edge}: {a} {b}");
    }
}

// ---- small inputs computed by hand -----------------------------------------------------

#[test]
fn split_rhat_by_hand() {
    // Chains A = [1, 2, 3, 4], B = [2, 4, 6, 8], split into [1, 2], [3, 4], [2, 4], [6, 8]
    // (m = 4 chains of n = 2 draws).
    //   chain means 1.5, 3.5, 3, 7; grand mean 3.75
    //   chain variances (n − 1 = 1): 0.5, 0.5, 2, 2  →  W = 1.25
    //   var of the means = (2.25² + 0.25² + 0.75² + 3.25²)/3 = 16.25/3  (= B/n)
    //   R̂ = sqrt((n − 1)/n + (B/n)/W) = sqrt(1/2 + (16.25/3)/1.25) = sqrt(29/6)
    let want = (29.0f64 / 6.0).sqrt(); // 2.198484326378820
    let a = [1.0, 2.0, 3.0, 4.0];
    let b = [2.0, 4.0, 6.0, 8.0];
    assert_rel(split_rhat(&[&a, &b]), want, 1e-14, "even length");
    // Odd length: the middle draw is dropped (posterior's split_chains), so the huge value
    // in the middle changes nothing.
    let a5 = [1.0, 2.0, 1e6, 3.0, 4.0];
    let b5 = [2.0, 4.0, -1e6, 6.0, 8.0];
    assert_rel(split_rhat(&[&a5, &b5]), want, 1e-14, "odd length");
    // Unequal lengths: truncated to the shortest (first 4 draws of the longer chain).
    let b6 = [2.0, 4.0, 6.0, 8.0, 100.0, -100.0];
    assert_rel(split_rhat(&[&a, &b6]), want, 1e-14, "unequal lengths");
}

#[test]
fn ess_basic_by_hand() {
    // Two chains of 12 integers, split into m = 4 chains of n = 6:
    //   [3 1 4 1 5 9] [2 6 5 3 5 8] [9 7 9 3 2 3] [8 4 6 2 6 4]
    // Autocovariances (1/n normalisation, averaged over chains):
    //   acov(0) = 847/144, acov(1) = 331/864, acov(2) = −11/108, acov(3) = −335/288
    // W = acov(0)·n/(n−1) = 847/120; chain means 23/6, 29/6, 11/2, 5 have variance 211/432, so
    //   var⁺ = W·(n−1)/n + 211/432 = 847/144 + 211/432 = 172/27.
    // ρ̂_t = 1 − (W − acov(t))/var⁺: ρ̂_1 = −1317/27520 ≈ −0.0479
    // Geyer: ρ̂_0 + ρ̂_1 > 0, so one more pair (t < n − 5): ρ̂_2 + ρ̂_3 = −853/6880 − 7997/27520
    //   < 0 → stop with max_t = 2, pair not kept, ρ̂_2 < 0 so not kept either.
    // τ̂ = −1 + 2(ρ̂_0 + ρ̂_1) + 0 = 1 − 1317/13760 = 12443/13760;  ESS = 24/τ̂ = 330240/12443.
    let c1 = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0, 5.0, 3.0, 5.0, 8.0];
    let c2 = [9.0, 7.0, 9.0, 3.0, 2.0, 3.0, 8.0, 4.0, 6.0, 2.0, 6.0, 4.0];
    assert_rel(
        ess_basic(&[&c1, &c2]),
        330240.0 / 12443.0,
        1e-13,
        "ess_basic",
    );
    // The 95% quantile is the maximum 9, so that indicator is constant: tail ESS is NaN.
    assert!(ess_tail(&[&c1, &c2]).is_nan());
    assert!(ess_quantile(&[&c1, &c2], 0.05).is_finite());
}

#[test]
fn ess_cap_for_antithetic_chain() {
    // Perfectly alternating chains ±1, two chains of 24 → four halves of 12 starting at +1.
    // acov(0) = 1, acov(1) = −11/12; W = 12/11, var⁺ = 1 (equal chain means), so
    // ρ̂_1 = 1 − (12/11 + 11/12) < −1: the first pair sum is negative, max_t = 0,
    // τ̂ = −1 + ρ̂_0 = 0 and the cap τ̂ ≥ 1/log10(S) applies: ESS = S·log10(S), S = 48.
    let c: Vec<f64> = (0..24)
        .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
        .collect();
    assert_rel(
        ess_basic(&[&c, &c]),
        48.0 * 48f64.log10(),
        1e-14,
        "capped ESS",
    );
}

/// Deterministic AR(1) driven by a 64-bit LCG, reproducible bit for bit in any language.
fn lcg_ar(seed: u64, n: usize, rho: f64) -> Vec<f64> {
    let mut s = seed;
    let mut x = 0.0;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = (s >> 11) as f64 * 2f64.powi(-53);
            x = rho * x + (u - 0.5);
            x
        })
        .collect()
}

#[test]
fn matches_independent_reference_implementation() {
    // Reference values from a separate straight transcription of posterior's R code
    // (rhat_basic, rhat, ess_basic, ess_bulk, ess_tail; Stan's τ̂ sum) in Python, on the
    // same bit-identical inputs. Differences can only come from summation order.
    fn check(c: &[Vec<f64>], want: [f64; 6]) {
        let c = refs(c);
        let got = [
            split_rhat(&c),
            rhat_bulk(&c),
            rhat_tail(&c),
            ess_basic(&c),
            ess_bulk(&c),
            ess_tail(&c),
        ];
        let names = [
            "split_rhat",
            "bulk",
            "tail",
            "ess_basic",
            "ess_bulk",
            "ess_tail",
        ];
        for k in 0..6 {
            assert_rel(got[k], want[k], 1e-10, names[k]);
        }
        let d = Diagnostics::of(&c);
        assert_eq!(d.rhat, rank_normalized_split_rhat(&c));
        assert_eq!(d.rhat, want[1].max(want[2]));
        assert_eq!(d.ess_bulk, got[4]);
        assert_eq!(d.ess_tail, got[5]);
    }
    // Three chains of odd length 61 (middle draw dropped), ρ = 0.6.
    let c: Vec<Vec<f64>> = [1, 2, 3].iter().map(|&s| lcg_ar(s, 61, 0.6)).collect();
    check(
        &c,
        [
            1.0398277850527318,
            1.0373818778687587,
            1.0452754846554553,
            37.576821774121996,
            37.39812063570498,
            60.89836294723264,
        ],
    );
    // Two chains of 300, ρ = 0.9.
    let c: Vec<Vec<f64>> = [7, 8].iter().map(|&s| lcg_ar(s, 300, 0.9)).collect();
    check(
        &c,
        [
            1.058035522328612,
            1.0590917156843818,
            1.0007277202195224,
            33.147586058513056,
            31.318145644821243,
            137.9825866787792,
        ],
    );
    // Four chains of 101 integer values in −6..=4: many ties (average ranks).
    let c: Vec<Vec<f64>> = [11, 12, 13, 14]
        .iter()
        .map(|&s| {
            lcg_ar(s, 101, 0.8)
                .iter()
                .map(|v| (v * 4.0).trunc())
                .collect()
        })
        .collect();
    check(
        &c,
        [
            1.0279037100040522,
            1.0225572126808946,
            1.0486166298373405,
            53.02659554605646,
            56.06200168683518,
            73.04132707649336,
        ],
    );
}

// ---- statistical behaviour -------------------------------------------------------------
// Tolerances come from `replicate_study` (200 seeds each): they are ~4 standard deviations
// of the estimator at the given length, so a fixed seed is not tuned to pass.

#[test]
fn iid_normal_chains() {
    // S = 4000 iid draws: ESS ≈ S. Over 200 seeds, bulk ESS had mean 3930 and relative sd
    // 4.8% (≈ 190); [3200, 4800] is ±4 sd around S (the tail ESS, mean 3830, sd 4.5%, sits
    // ≥ 3.5 sd inside). R̂: B/W ~ F(7, ∞) for 8 split chains of 500, so R̂² − 1 ≈ (B/W − 1)/500
    // and even the 99.9% point of χ²₇/7 (3.5) gives R̂ < 1.003 (max over 200 seeds: 1.0025).
    let c = normal_chains(42, 4, 1000);
    let c = refs(&c);
    let d = Diagnostics::of(&c);
    for (what, v) in [
        ("bulk", d.ess_bulk),
        ("basic", ess_basic(&c)),
        ("tail", d.ess_tail),
    ] {
        assert!((3200.0..=4800.0).contains(&v), "{what} ESS {v}");
    }
    assert!(d.rhat < 1.01, "rank-normalised R̂ {}", d.rhat);
    assert!(split_rhat(&c) < 1.01);
    assert!(d.converged(400.0));
}

#[test]
fn ar1_chains_ess_and_batch_means() {
    // x_t = ρ x_{t−1} + sqrt(1 − ρ²) ε_t, ρ = 0.9: τ = (1 + ρ)/(1 − ρ) = 19.
    let rho = 0.9;
    let tau = (1.0 + rho) / (1.0 - rho);
    // Geyer ESS on 4 chains × 10⁴: over 200 seeds the ratio to S/τ had mean 0.99 and
    // relative sd 6.3% (4 × 2000: 12%, 4 × 5000: 8.4%), so ±25% is ≈ 4 sd at this length.
    let (m, n) = (4, 10_000);
    let mut r = rng(7);
    let c: Vec<Vec<f64>> = (0..m).map(|_| ar1_chain(&mut r, n, rho)).collect();
    let c = refs(&c);
    let theory = (m * n) as f64 / tau;
    assert_rel(ess_bulk(&c), theory, 0.25, "bulk ESS");
    assert_rel(ess_basic(&c), theory, 0.25, "basic ESS");
    assert!(rank_normalized_split_rhat(&c) < 1.01);

    // Batch means needs batches ≫ τ: with b = 500 the bias of τ̂ is −2ρ/(b(1 − ρ)²)/τ ≈ −1.9%
    // and the relative sd is sqrt(2/(K − 1)) = 5% for K = 800 batches; over 200 seeds the
    // ratio had mean 1.025, sd 5.2%, so ±25% is again ≳ 4 sd. (With the 4 × 10⁴ chains above
    // and b = sqrt(n) = 100 it is biased by +12%, as the formula predicts.)
    let x = ar1_chain(&mut r, 400_000, rho);
    let mut acc = BatchMeans::new(500);
    x.iter().for_each(|&v| acc.push(v));
    assert_eq!(acc.n(), 400_000);
    assert_eq!(acc.n_batches(), 800);
    let theory = x.len() as f64 / tau;
    assert_rel(acc.ess(), theory, 0.25, "streaming batch-means ESS");
    assert_rel(batch_means_ess(&x, 800), acc.ess(), 1e-9, "batch_means_ess");
    // SE of the mean: sqrt(σ² τ / N); relative error of an SE is half that of the ESS.
    let se = (tau / x.len() as f64).sqrt();
    assert_rel(acc.standard_error(), se, 0.125, "batch-means SE");
    assert_rel(acc.mean(), mean(&x), 1e-9, "running mean");
    assert_rel(acc.variance(), sample_var(&x), 1e-9, "running variance");
}

#[test]
fn shifted_chain_is_flagged() {
    // One of 4 chains shifted by 1 sd. Split chain means ≈ (0 ×6, 1 ×2): their variance is
    // 1.5/7 ≈ 0.21 against W ≈ 1, so R̂ ≈ sqrt(1 + 0.21) ≈ 1.10 (200 seeds: 1.102 ± 0.008).
    let mut c = normal_chains(3, 4, 1000);
    c[3].iter_mut().for_each(|x| *x += 1.0);
    let c = refs(&c);
    let d = Diagnostics::of(&c);
    assert!(d.rhat > 1.05, "R̂ {}", d.rhat);
    assert!(split_rhat(&c) > 1.05);
    assert!(rhat_bulk(&c) > 1.05);
    assert!(!d.converged(400.0));
}

#[test]
fn inflated_variance_is_flagged_by_tail_rhat() {
    // One of 4 chains with 3× the sd and the same mean. The chain means agree, so the classic
    // and bulk R̂ stay at 1 (200 seeds: 1.0000 ± 0.0007, max 1.0034); the folded draws
    // |x − median| of the wide chain are larger, so the tail R̂ sees it (1.146 ± 0.011).
    let mut c = normal_chains(4, 4, 1000);
    c[3].iter_mut().for_each(|x| *x *= 3.0);
    let c = refs(&c);
    assert!(rhat_tail(&c) > 1.05, "tail R̂ {}", rhat_tail(&c));
    assert!(rank_normalized_split_rhat(&c) > 1.05);
    assert!(rhat_bulk(&c) < 1.01, "bulk R̂ {}", rhat_bulk(&c));
    assert!(split_rhat(&c) < 1.01, "split R̂ {}", split_rhat(&c));
}

// ---- degenerate input ------------------------------------------------------------------

fn all_nan(c: &[&[f64]]) -> bool {
    let d = Diagnostics::of(c);
    [
        split_rhat(c),
        rhat_bulk(c),
        rhat_tail(c),
        rank_normalized_split_rhat(c),
        ess_basic(c),
        ess_bulk(c),
        ess_tail(c),
        ess_quantile(c, 0.5),
        d.rhat,
        d.ess_bulk,
        d.ess_tail,
    ]
    .iter()
    .all(|v| v.is_nan())
}

#[test]
fn degenerate_input_gives_nan() {
    let empty: [&[f64]; 0] = [];
    assert!(all_nan(&empty));
    assert!(all_nan(&[&[]]));
    assert!(all_nan(&[&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]])); // < 4 draws
    assert!(all_nan(&[&[1.0, 2.0, 3.0, 4.0], &[4.0, 5.0]])); // shortest < 4
    assert!(all_nan(&[&[2.5; 100], &[2.5; 100]])); // constant
    let mut nan = vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
    nan[2] = f64::NAN;
    assert!(all_nan(&[&nan]));
    nan[2] = f64::INFINITY;
    assert!(all_nan(&[&nan]));

    // 4 or 5 draws: R̂ is defined (halves of 2), ESS is not (halves < 3 draws).
    let a = [1.0, 3.0, 2.0, 5.0];
    assert!(split_rhat(&[&a]).is_finite());
    assert!(ess_basic(&[&a]).is_nan());
    // A constant chain next to a varying one: defined (W > 0).
    let k = [1.0; 8];
    let v = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0];
    assert!(split_rhat(&[&k, &v]).is_finite());
    assert!(ess_basic(&[&k, &v]).is_finite());
    assert!(ess_quantile(&[&v], 1.5).is_nan());

    // Serialises with NaN as null.
    let json = serde_json::to_string(&Diagnostics::of(&empty)).unwrap();
    assert_eq!(json, r#"{"rhat":null,"ess_bulk":null,"ess_tail":null}"#);
}

#[test]
fn single_chain_is_compared_with_itself() {
    let c = normal_chains(5, 1, 2000);
    let c = refs(&c);
    let d = Diagnostics::of(&c);
    assert!(d.rhat < 1.01, "{d:?}");
    // Same ±4 sd band as for 4 × 1000 (the ESS's relative sd depends on S, not on m).
    assert!((1600.0..=2400.0).contains(&d.ess_bulk), "{d:?}");
    // A trend within the single chain: the halves disagree.
    let trend: Vec<f64> = c[0]
        .iter()
        .enumerate()
        .map(|(i, x)| x + i as f64 / 500.0)
        .collect();
    assert!(rank_normalized_split_rhat(&[&trend]) > 1.05);
}

#[test]
fn batch_means_degenerate() {
    let x: Vec<f64> = (0..10).map(|i| i as f64).collect();
    assert!(batch_means_ess(&x, 1).is_nan());
    assert!(batch_means_ess(&x, 11).is_nan());
    assert!(batch_means_ess(&[3.0; 50], 5).is_nan());
    assert!(batch_means_ess(&[], 5).is_nan());
    let mut acc = BatchMeans::new(4);
    assert!(acc.mean().is_nan() && acc.variance().is_nan() && acc.ess().is_nan());
    for v in [1.0, 2.0, 3.0, 4.0, 5.0] {
        acc.push(v);
    }
    assert_eq!(acc.n_batches(), 1);
    assert!(acc.ess().is_nan() && acc.standard_error().is_nan());
    assert_eq!(acc.mean(), 3.0);
    assert_eq!(acc.variance(), 2.5);
    let mut k = BatchMeans::new(2);
    (0..10).for_each(|_| k.push(1e9));
    assert!(k.ess().is_nan());
    assert_eq!(k.standard_error(), 0.0);
    assert_eq!(k.mean(), 1e9);
}

#[test]
fn batch_means_is_shift_invariant() {
    // Large offset, small spread: the shifted accumulation keeps full precision.
    let mut r = rng(11);
    let x = ar1_chain(&mut r, 20_000, 0.5);
    let mut a = BatchMeans::new(100);
    let mut b = BatchMeans::new(100);
    for &v in &x {
        a.push(v);
        b.push(1e8 + v);
    }
    assert_rel(b.ess(), a.ess(), 1e-6, "ess");
    assert_rel(b.variance(), a.variance(), 1e-6, "variance");
    assert_rel(b.mean() - 1e8, a.mean(), 1e-6, "mean");
}

/// Batch means of AR(1) chains (φ = 0.9, τ = 19) in batches of b = 19: adjacent batch
/// means are correlated, and the exact factor is
/// τ_b = σ²τ / (b Var(batch mean)) = 19 / (19 − 2φ(1 − φ^b)/(1 − φ)²/b) ≈ 1.76.
#[test]
fn batch_means_variance_corrects_for_correlated_batches() {
    let (phi, b, m, chains) = (0.9f64, 19usize, 40usize, 200usize);
    let tau = (1.0 + phi) / (1.0 - phi);
    let exact =
        tau / (tau - 2.0 * phi * (1.0 - phi.powi(b as i32)) / (1.0 - phi).powi(2) / b as f64);
    let mut r = rng(17);
    let mut means = Vec::new();
    for _ in 0..chains {
        let x = ar1_chain(&mut r, b * m, phi);
        means.extend(x.chunks_exact(b).map(mean));
    }
    let v = batch_means_variance_flat(&means, m);
    assert_eq!(v.n, chains * m);
    assert!(
        (v.tau - exact).abs() < 0.15 * exact,
        "tau_b {} vs exact {exact}",
        v.tau
    );
    // long batches (b = 50 tau) are nearly uncorrelated: tau_b ~ 1 + 2 rho_1 ~ 1.02
    let mut means = Vec::new();
    for _ in 0..chains {
        let x = ar1_chain(&mut r, 950 * m, phi);
        means.extend(x.chunks_exact(950).map(mean));
    }
    let v = batch_means_variance_flat(&means, m);
    assert!(v.tau < 1.15, "long batches: tau_b {}", v.tau);
    assert_rel(
        v.variance_of_mean() / v.tau,
        v.uncorrected_variance_of_mean(),
        1e-12,
        "uncorrected",
    );
    // degenerate input
    assert!(batch_means_variance(&[&[1.0]]).tau.is_nan());
    assert_eq!(
        batch_means_variance(&[&[2.0, 2.0, 2.0], &[2.0, 2.0]]).tau,
        1.0
    );
    assert!(batch_means_variance(&[&[1.0, f64::NAN, 2.0]])
        .var_batch
        .is_nan());
}
