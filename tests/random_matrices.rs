//! Random constraint matrices (Sec. 6.6.2, src/random.rs).
//!
//! - `none` is the Sec. 6.3 ensemble: with the realization-to-realization errors its P(x),
//!   x = f/<f>, must match the finite-size Boltzmann law P(x; n) = (n-1)/n (1 - x/n)^(n-2)
//!   (X = n in units of <f>) bin by bin, and the law for ~10% more forces must be rejected.
//! - Same seed, same matrices and bit-identical histograms; another seed, other matrices.
//! - Empty polytopes are counted: for a dense m x n block of i.i.d. symmetric entries with the
//!   single row sum f = X, a repulsive network exists iff the n columns do not lie in an open
//!   half-space of R^m (Gordan), which by Wendel's theorem has probability
//!   P(Bin(n-1, 1/2) >= m). The counted fraction must match it within 5 sigma, and the value
//!   for m - 1 rows must be rejected.

use fne::geometry::{Packing, PackingFile, TargetSpec};
use fne::run::SampleSettings;
use fne::studies::random::{
    self, EnsembleSpec, EntryLaw, Outcome, RandomKind, RandomSettings, StressRowsMode, Template,
};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::Path;

fn template(path: &str, target: Option<TargetSpec>) -> Template {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let text = std::fs::read_to_string(&p).unwrap();
    let mut file: PackingFile = serde_json::from_str(&text).unwrap();
    if let Some(t) = target {
        file.target = t;
    }
    Template::new(Packing::from_file(file, &p).unwrap()).unwrap()
}

fn spec(kind: RandomKind, entries: Option<EntryLaw>) -> EnsembleSpec {
    EnsembleSpec {
        kind,
        entries,
        stress_rows: StressRowsMode::Keep,
    }
}

fn settings(realizations: usize, samples: u64, seed: u64) -> RandomSettings {
    RandomSettings {
        sample: SampleSettings {
            samples_per_chain: samples,
            chains: 2,
            burn_in_sweeps: 100,
            burn_in_rule: fne::run::BurnInRule::Fixed,
            ..Default::default()
        },
        realizations,
        seed,
        ..Default::default()
    }
}

/// Largest |density - exact| / se over bins with at least `min_count` pooled observations.
fn max_abs_z(
    r: &random::EnsembleResult,
    s: &RandomSettings,
    cdf: impl Fn(f64) -> f64,
    min_count: f64,
) -> (f64, usize) {
    let w = s.binning.width();
    let mut worst: f64 = 0.0;
    let mut used = 0;
    for b in 0..s.binning.n_bins {
        if r.pooled_counts[b] < min_count || r.density_se[b].is_nan() || r.density_se[b] <= 0.0 {
            continue;
        }
        let (lo, hi) = (b as f64 * w, (b + 1) as f64 * w);
        let exact = (cdf(hi) - cdf(lo)) / w;
        worst = worst.max(((r.density[b] - exact) / r.density_se[b]).abs());
        used += 1;
    }
    (worst, used)
}

#[test]
fn none_reproduces_finite_size_boltzmann() {
    let t = template("geometries/snooker-6.json", None);
    let n = t.n_forces();
    assert_eq!(n, 18);
    let s = settings(20, 5000, 11);
    let r = random::run_ensemble(&t, &spec(RandomKind::None, None), &s).unwrap();
    assert_eq!(r.counts.sampled, 20);
    for x in &r.realizations {
        assert_eq!(x.balance_rows, 0);
        assert_eq!(x.dimension, n - 1);
        assert!(x.variance_x.is_finite() && x.zero_fraction == 0.0 && x.overflow_fraction < 1e-2);
    }
    let law =
        |m: usize| move |x: f64| 1.0 - (1.0 - (x / n as f64).clamp(0.0, 1.0)).powi(m as i32 - 1);
    // in units of <f> = X/n the law has X = n; `m` forces gives CDF 1 - (1 - x/n)^(m-1)
    let (z, used) = max_abs_z(&r, &s, law(n), 50.0);
    assert!(used >= 30, "only {used} bins compared");
    assert!(
        z < 5.0,
        "none: P(x) deviates from the finite-size Boltzmann law by {z:.2} sigma"
    );
    let wrong = n + (n / 10).max(1);
    let (zw, _) = max_abs_z(&r, &s, law(wrong), 50.0);
    eprintln!("none: max z {z:.2} over {used} bins; wrong law n = {wrong}: {zw:.2}");
    assert!(
        zw > 5.0,
        "the law for n = {wrong} was not rejected (max z {zw:.2})"
    );
    // Var(x) of the law is (n-1)/(n+1)
    let v = r.shape.as_ref().unwrap().variance;
    let exact_v = (n as f64 - 1.0) / (n as f64 + 1.0);
    assert!(
        (v.value - exact_v).abs() < 5.0 * v.se,
        "variance {} +- {} vs {exact_v}",
        v.value,
        v.se
    );
}

#[test]
fn same_seed_same_matrices_and_histograms() {
    let t = template("geometries/snooker-6.json", None);
    for sp in [
        spec(RandomKind::Dense, Some(EntryLaw::Gaussian)),
        spec(RandomKind::Sparse, Some(EntryLaw::Cauchy)),
        spec(RandomKind::Directions, None),
    ] {
        let m = |seed: u64| {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            random::random_network(&t, &sp, &mut rng).unwrap().balance
        };
        assert_eq!(m(5), m(5), "{}", sp.label());
        assert_ne!(m(5), m(6), "{}", sp.label());
    }
    // histograms: an ensemble with sampled realizations, run twice
    let s = settings(6, 400, 3);
    let sp = spec(RandomKind::None, None);
    let a = random::run_ensemble(&t, &sp, &s).unwrap();
    let b = random::run_ensemble(&t, &sp, &s).unwrap();
    let bits = |r: &random::EnsembleResult| {
        r.realizations
            .iter()
            .flat_map(|x| x.density.iter().map(|d| d.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&a), bits(&b));
    let c = random::run_ensemble(&t, &sp, &settings(6, 400, 4)).unwrap();
    assert_ne!(bits(&a), bits(&c));
    // and for random matrices: outcomes and histograms repeat
    let sp = spec(RandomKind::Dense, Some(EntryLaw::Uniform));
    let tt = template(
        "geometries/snooker-6.json",
        Some(TargetSpec::TotalForce { total: 18.0 }),
    );
    let s = settings(12, 200, 8);
    let a = random::run_ensemble(&tt, &sp, &s).unwrap();
    let b = random::run_ensemble(&tt, &sp, &s).unwrap();
    let outcomes =
        |r: &random::EnsembleResult| r.realizations.iter().map(|x| x.outcome).collect::<Vec<_>>();
    assert_eq!(outcomes(&a), outcomes(&b));
    assert_eq!(bits(&a), bits(&b));
}

fn binomial_tail(n: u64, m: u64) -> f64 {
    // P(Bin(n, 1/2) >= m)
    let mut c = 1.0f64; // C(n, 0)
    let mut s = 0.0;
    for k in 0..=n {
        if k >= m {
            s += c;
        }
        c = c * (n - k) as f64 / (k + 1) as f64;
    }
    s / 2f64.powi(n as i32)
}

#[test]
fn infeasible_realizations_are_counted() {
    // 18 forces, a dense 12 x 18 Gaussian block and sum f = 18
    let t = template(
        "geometries/snooker-6.json",
        Some(TargetSpec::TotalForce { total: 18.0 }),
    );
    let (n, m) = (t.n_forces() as u64, t.balance_rank as u64);
    assert_eq!((n, m), (18, 12));
    let r_total = 600;
    let s = settings(r_total, 40, 21);
    let r =
        random::run_ensemble(&t, &spec(RandomKind::Dense, Some(EntryLaw::Gaussian)), &s).unwrap();
    let c = &r.counts;
    assert_eq!(c.realizations, r_total);
    assert_eq!(
        c.sampled + c.infeasible + c.unbounded + c.inconsistent + c.failed,
        r_total
    );
    assert_eq!(c.unbounded + c.inconsistent + c.failed, 0, "{c:?}");
    for x in &r.realizations {
        assert_eq!(x.balance_rows, 12);
        match x.outcome {
            Outcome::Sampled => assert_eq!(x.density.len(), s.binning.n_bins),
            _ => assert!(x.message.is_some() && x.density.is_empty()),
        }
    }
    let p_obs = c.sampled as f64 / r_total as f64;
    let check = |p: f64| ((p_obs - p) / (p * (1.0 - p) / r_total as f64).sqrt()).abs();
    let p = binomial_tail(n - 1, m);
    assert!((p - 9402.0 / 131072.0).abs() < 1e-12);
    let z = check(p);
    assert!(
        z < 5.0,
        "feasible fraction {p_obs:.3} vs Wendel {p:.3}: {z:.2} sigma"
    );
    let pw = binomial_tail(n - 1, m - 1);
    let zw = check(pw);
    eprintln!("feasible {p_obs:.4}, Wendel {p:.4} ({z:.2} sigma), wrong {pw:.4} ({zw:.2} sigma)");
    assert!(
        zw > 5.0,
        "the wrong value {pw:.3} was not rejected ({zw:.2} sigma)"
    );
}
