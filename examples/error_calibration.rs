//! Calibration of the batch-means standard errors on short runs: R independent runs of the
//! 3-ball triangle (exact P(f): interparticle (2/3)(√3 − f) on [0, √3], wall tent on [0, 2]),
//! each of S samples per chain (4 chains); for every bin with at least 2% of the mass,
//! z = (density − exact) / SE. With honest errors the z's have root mean square ("sd(z)", about
//! 0) ≈ 1.
//!
//! Three SEs of the same density: `fixed20`, the estimator before growable batches (20 batches
//! per chain of S/20 samples, plain variance of batch means; computed here by pairing the 40
//! slots when S = 20·2^k), `plain` (the current batches, no correction for correlated batches)
//! and `corrected` (the reported one: [`fne::analysis::diagnostics::batch_means_variance`]).
//!
//! `cargo run --release --example error_calibration -- [SCENE] [R] [S...]`: SCENE `snooker-3`
//! (default) or `stress-N` (N forces with only Σ f = 1, exact CDF 1 − (1 − x)^(N−1), bins on
//! [0, 4/N]) or `hex-L` (hexagonal L x L, pressure 1, against a reference run of 4 x 10^5
//! samples, bins on [0, 5<f>]); default R = 400, S = 40 80 160 320 640 1280.

use fne::analysis::diagnostics::batch_means_variance_flat;
use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::run::{sample, SampleSettings};
use std::path::Path;

const S3: f64 = 1.732_050_807_568_877_2;
const BINS: usize = 10;
const UPPER: f64 = 2.0;

fn cdf(scene: &str, class: &str, f: f64) -> f64 {
    if let Some(n) = scene.strip_prefix("stress-") {
        let n: i32 = n.parse().expect("stress-N");
        return 1.0 - (1.0 - f.clamp(0.0, 1.0)).powi(n - 1);
    }
    match class {
        "interparticle" => {
            let f = f.clamp(0.0, S3);
            (2.0 / 3.0) * (S3 * f - f * f / 2.0)
        }
        "wall" => {
            let f = f.clamp(0.0, 2.0);
            if f <= 1.0 {
                f * f / 2.0
            } else {
                1.0 - (2.0 - f).powi(2) / 2.0
            }
        }
        _ => unreachable!(),
    }
}

/// Root mean square of the z-scores (about 0, so that a bias counts too).
fn sd(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

fn main() {
    let mut raw: Vec<String> = std::env::args().skip(1).collect();
    let scene = if raw.first().is_some_and(|a| a.parse::<u64>().is_err()) {
        raw.remove(0)
    } else {
        "snooker-3".to_string()
    };
    let args: Vec<u64> = raw
        .iter()
        .map(|a| a.parse().expect("integer arguments"))
        .collect();
    let r = args.first().copied().unwrap_or(400);
    let counts: Vec<u64> = if args.len() > 1 {
        args[1..].to_vec()
    } else {
        vec![40, 80, 160, 320, 640, 1280]
    };
    let (net, upper, classes): (ForceNetwork, f64, Vec<&str>) = if let Some(l) =
        scene.strip_prefix("hex-")
    {
        let l: usize = l.parse().expect("hex-L");
        let file = fne::geometry::generate::hexagonal(l, l, 0.0, 1.0).expect("hexagonal");
        let p = Packing::from_file(file, Path::new("<hexagonal>")).expect("packing");
        let net = ForceNetwork::from_packing(&p).expect("net");
        let mean = 2.0 * (l * l) as f64 * 3f64.sqrt() / 2.0 / (3 * l * l) as f64;
        (net, 5.0 * mean, vec!["all"])
    } else if let Some(n) = scene.strip_prefix("stress-") {
        let n: usize = n.parse().expect("stress-N");
        // sum f = 1: the bins cover [0, 4/n]
        (
            ForceNetwork::stress_only(n, 1.0).expect("stress-only"),
            4.0 / n as f64,
            vec!["all"],
        )
    } else {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/snooker-3.json");
        let net = ForceNetwork::from_packing(&Packing::load(&path).expect("load")).expect("net");
        (net, UPPER, vec!["interparticle", "wall"])
    };
    let base = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        chains: 4,
        n_bins: BINS,
        histogram_upper: Some(upper),
        exact_fmax_limit: 0,
        ..Default::default()
    };
    // hex-L has no exact P(f): a reference run of 4 x 100000 samples (seed 7) stands in, and
    // z uses sqrt(se^2 + se_ref^2)
    let reference = scene.starts_with("hex-").then(|| {
        let settings = SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            samples_per_chain: 100_000,
            seed: 7,
            ..base.clone()
        };
        sample(net.clone(), &settings).expect("reference").2
    });
    println!("{scene}, 4 chains, {BINS} bins on [0, {upper}], R = {r} runs per row");
    println!(
        "S/chain  batch_len  batches/chain  sd(z) fixed20  sd(z) plain  sd(z) corrected  bins"
    );
    for &s in &counts {
        let mut z_fixed = Vec::new();
        let mut z_plain = Vec::new();
        let mut z_corr = Vec::new();
        let mut info = (0, 0);
        for seed in 0..r {
            let settings = SampleSettings {
                burn_in_rule: fne::run::BurnInRule::Fixed,
                samples_per_chain: s,
                seed: 1000 + seed,
                ..base.clone()
            };
            let (_, run, res) = sample(net.clone(), &settings).expect("sample");
            let spec = run.spec.as_ref().expect("spec");
            let nc = spec.class_names.len();
            let b = run.observations[0].batch_len;
            let m = run.observations[0].completed_batches();
            info = (b, m);
            let nt = (s * 4) as f64;
            for (c, class) in res.classes.iter().enumerate() {
                if !classes.contains(&class.name.as_str()) {
                    continue;
                }
                let k = class.n_forces as f64;
                for (bi, bin) in class.bins.iter().enumerate() {
                    let w = bin.hi - bin.lo;
                    let (exact, se_ref) = match &reference {
                        Some(rr) => {
                            let rb = &rr.classes[c].bins[bi];
                            (rb.density, rb.density_se)
                        }
                        None => (
                            (cdf(&scene, &class.name, bin.hi) - cdf(&scene, &class.name, bin.lo))
                                / w,
                            0.0,
                        ),
                    };
                    if exact * w < 0.02 {
                        continue;
                    }
                    let z = |se: f64| (bin.density - exact) / (se * se + se_ref * se_ref).sqrt();
                    let series = |pair: bool| -> (Vec<f64>, usize, f64) {
                        let mut v = Vec::new();
                        let mm = if pair { m / 2 } else { m };
                        let bl = if pair { 2 * b } else { b } as f64;
                        for o in &run.observations {
                            for j in 0..mm {
                                let cnt =
                                    |jj: usize| o.batch_counts[(jj * nc + c) * BINS + bi] as f64;
                                let x = if pair {
                                    cnt(2 * j) + cnt(2 * j + 1)
                                } else {
                                    cnt(j)
                                };
                                v.push(x / (bl * k * w));
                            }
                        }
                        (v, mm, bl)
                    };
                    let (v, mm, bl) = series(false);
                    let bv = batch_means_variance_flat(&v, mm);
                    let se_plain =
                        (bl * bv.uncorrected_variance_of_mean() * bv.n as f64 / nt).sqrt();
                    let se_corr = bin.density_se;
                    if s % 20 == 0 && m == 40 {
                        let (v2, mm2, bl2) = series(true);
                        let bv2 = batch_means_variance_flat(&v2, mm2);
                        let se_fixed =
                            (bl2 * bv2.uncorrected_variance_of_mean() * bv2.n as f64 / nt).sqrt();
                        z_fixed.push(z(se_fixed));
                    }
                    z_plain.push(z(se_plain));
                    z_corr.push(z(se_corr));
                }
            }
        }
        let f = if z_fixed.is_empty() {
            "-".to_string()
        } else {
            format!("{:.3}", sd(&z_fixed))
        };
        println!(
            "{s:>7}  {:>9}  {:>13}  {f:>13}  {:>11.3}  {:>15.3}  {}",
            info.0,
            info.1,
            sd(&z_plain),
            sd(&z_corr),
            z_corr.len() / r as usize
        );
    }
}
