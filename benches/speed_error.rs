//! Speed against error (issue 5): the L1 error of the pooled single-force density
//! P(f/<f>) as a function of wall time, for three scenes:
//!
//! - `snooker-3` (geometries/snooker-3.json), exact: interparticle (2/3)(√3 − f) on [0, √3],
//!   wall tent f on [0, 1], 2 − f on [1, 2]; the pooled class `all` (3 interparticle + 6 wall
//!   forces) is the mixture (3 P_ip + 6 P_wall) / 9.
//! - `stress-only-100`: [`ForceNetwork::stress_only`]`(100, 1)` (Sec. 6.3), exact
//!   (n−1)/X (1 − x/X)^(n−2).
//! - `hex-256`: hexagonal 16x16 (periodic, pressure 1, local wheel basis), against a
//!   reference run with 10x the largest sample count of the sweep (other seed).
//!
//! Error measure: L1 = Σ_b |p̂_b − p_b| w_b + |ô − o| over the histogram bins of width w_b
//! (p_b the exact density averaged over the bin, so binning itself is no error) plus the
//! overflow mass beyond the histogram's upper edge. L1 is invariant under f → f/<f>, so it
//! is the L1 error of P(f/<f>). "noise" = √(2/π) Σ_b σ_b w_b is the L1 that pure
//! statistical noise with the batch-means standard errors σ_b would give (E|N(0,σ)| =
//! √(2/π) σ); L1/noise ≈ 1 means no visible bias.
//!
//! Wall time is the whole `fne::pipeline::sample` call: setup (boundedness, basis, interior
//! point) + burn-in (200 sweeps) + sampling (1 sweep between samples), 2 chains in parallel.
//! "samples" counts recorded network samples over both chains.
//!
//! Usage: `cargo bench --bench speed_error -- [--quick] [--svg PATH] [--only NAME]`
//! (default SVG docs/figures/speed-error.svg; `--quick` stops at 1e4 samples).

use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::observe::ClassResult;
use fne::pipeline::{sample, BasisKind, SampleSettings};
use fne::plot::{render_svg, Figure, Scale, Series};
use std::path::{Path, PathBuf};
use std::time::Instant;

const S3: f64 = 1.732_050_807_568_877_2;
const CHAINS: usize = 2;
const BINS: usize = 40;

/// One measured point of the sweep.
struct Point {
    samples: u64,
    seconds: f64,
    l1: f64,
    noise: f64,
}

/// The pooled class `all`.
fn all(classes: &[ClassResult]) -> &ClassResult {
    classes
        .iter()
        .find(|c| c.name == "all")
        .expect("every run has the pooled class `all`")
}

/// Fraction of all observations beyond the histogram (density sums to 1 over bins + overflow).
fn overflow_fraction(c: &ClassResult) -> f64 {
    let inside: f64 = c.bins.iter().map(|b| b.density * (b.hi - b.lo)).sum();
    (1.0 - inside).max(0.0)
}

/// L1 error and noise level of `c` against an exact CDF.
fn l1_exact(c: &ClassResult, cdf: &dyn Fn(f64) -> f64) -> (f64, f64) {
    let mut l1 = 0.0;
    let mut noise = 0.0;
    for b in &c.bins {
        let w = b.hi - b.lo;
        let exact = (cdf(b.hi) - cdf(b.lo)) / w;
        l1 += (b.density - exact).abs() * w;
        if b.density_se.is_finite() {
            noise += b.density_se * w;
        }
    }
    let upper = c.bins.last().map_or(0.0, |b| b.hi);
    l1 += (overflow_fraction(c) - (1.0 - cdf(upper))).abs();
    (l1, noise * (2.0 / std::f64::consts::PI).sqrt())
}

/// L1 difference of `c` and a reference histogram on the same bins; noise of both.
fn l1_reference(c: &ClassResult, r: &ClassResult) -> (f64, f64) {
    assert_eq!(c.bins.len(), r.bins.len(), "same binning");
    let mut l1 = 0.0;
    let mut noise = 0.0;
    for (b, rb) in c.bins.iter().zip(&r.bins) {
        let w = b.hi - b.lo;
        l1 += (b.density - rb.density).abs() * w;
        let s = (b.density_se.powi(2) + rb.density_se.powi(2)).sqrt();
        if s.is_finite() {
            noise += s * w;
        }
    }
    l1 += (overflow_fraction(c) - overflow_fraction(r)).abs();
    (l1, noise * (2.0 / std::f64::consts::PI).sqrt())
}

fn settings(samples: u64, seed: u64, upper: f64, basis: BasisKind) -> SampleSettings {
    SampleSettings {
        samples_per_chain: samples / CHAINS as u64,
        chains: CHAINS,
        seed,
        burn_in_sweeps: 200,
        n_bins: BINS,
        basis,
        histogram_upper: Some(upper),
        ..Default::default()
    }
}

/// Run once; the pooled class and the wall seconds of the whole `sample` call.
fn run(net: &ForceNetwork, s: &SampleSettings) -> (ClassResult, f64) {
    let t = Instant::now();
    let (_, _, res) = sample(net.clone(), s).expect("benchmark scenes sample");
    let dt = t.elapsed().as_secs_f64();
    (all(&res.classes).clone(), dt)
}

fn load(name: &str) -> ForceNetwork {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("geometries")
        .join(name);
    ForceNetwork::from_packing(&Packing::load(&path).expect("shipped geometry loads"))
        .expect("shipped geometry assembles")
}

fn hex(l: usize) -> ForceNetwork {
    let file = fne::generate::hexagonal(l, l, 0.0, 1.0).expect("hexagonal generates");
    let p = Packing::from_file(file, Path::new("<hexagonal>")).expect("hexagonal validates");
    ForceNetwork::from_packing(&p).expect("hexagonal assembles")
}

fn sweep_exact(
    name: &str,
    net: &ForceNetwork,
    counts: &[u64],
    upper: f64,
    basis: BasisKind,
    cdf: &dyn Fn(f64) -> f64,
) -> Vec<Point> {
    counts
        .iter()
        .map(|&n| {
            let (c, dt) = run(net, &settings(n, 1, upper, basis));
            let (l1, noise) = l1_exact(&c, cdf);
            eprintln!("{name}: {n} samples, {dt:.3} s, L1 {l1:.4}, noise {noise:.4}");
            Point {
                samples: n,
                seconds: dt,
                l1,
                noise,
            }
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quick = args.iter().any(|a| a == "--quick");
    let svg = args
        .iter()
        .position(|a| a == "--svg")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/figures/speed-error.svg")
        });
    let only: Option<String> = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let want = |n: &str| only.as_deref().is_none_or(|o| o == n);
    let max_pow = if quick { 4 } else { 6 };
    let counts: Vec<u64> = (3..=max_pow).map(|k| 10u64.pow(k)).collect();
    let hex_counts: Vec<u64> = (3..=max_pow.min(5)).map(|k| 10u64.pow(k)).collect();

    let mut scenes: Vec<(String, Vec<Point>, String)> = Vec::new();
    if want("snooker-3") {
        let ip = |f: f64| {
            let f = f.clamp(0.0, S3);
            (2.0 / 3.0) * (S3 * f - f * f / 2.0)
        };
        let wall = |f: f64| {
            let f = f.clamp(0.0, 2.0);
            if f <= 1.0 {
                f * f / 2.0
            } else {
                1.0 - (2.0 - f).powi(2) / 2.0
            }
        };
        let mix = move |f: f64| (3.0 * ip(f) + 6.0 * wall(f)) / 9.0;
        let net = load("snooker-3.json");
        let pts = sweep_exact("snooker-3", &net, &counts, 2.0, BasisKind::Auto, &mix);
        scenes.push(("snooker-3".into(), pts, "exact".into()));
    }
    if want("stress-only-100") {
        let n = 100usize;
        let total = 1.0;
        let cdf = move |x: f64| 1.0 - (1.0 - (x / total).clamp(0.0, 1.0)).powi(n as i32 - 1);
        let net = ForceNetwork::stress_only(n, total).expect("stress-only network");
        // 8 <f>: the exact overflow mass beyond is (1 - 0.08)^99 = 2.6e-4 (counted in L1)
        let upper = 8.0 * total / n as f64;
        let pts = sweep_exact(
            "stress-only-100",
            &net,
            &counts,
            upper,
            BasisKind::Auto,
            &cdf,
        );
        scenes.push(("stress-only-100".into(), pts, "exact".into()));
    }
    if want("hex-256") {
        let net = hex(16);
        // <f> = 2 p V / (3N) with V = 16 * 16 sqrt3/2 (Eq. 6.2.9); histogram to 5 <f>
        let mean = 2.0 * (16.0 * 16.0 * S3 / 2.0) / (3.0 * 256.0);
        let upper = 5.0 * mean;
        let n_ref = 10 * hex_counts.last().copied().unwrap_or(1000);
        let (reference, dt_ref) = run(&net, &settings(n_ref, 12345, upper, BasisKind::Local));
        eprintln!("hex-256 reference: {n_ref} samples, {dt_ref:.1} s");
        let pts = hex_counts
            .iter()
            .map(|&n| {
                let (c, dt) = run(&net, &settings(n, 1, upper, BasisKind::Local));
                let (l1, noise) = l1_reference(&c, &reference);
                eprintln!("hex-256: {n} samples, {dt:.3} s, L1 {l1:.4}, noise {noise:.4}");
                Point {
                    samples: n,
                    seconds: dt,
                    l1,
                    noise,
                }
            })
            .collect();
        scenes.push((
            "hex-256".into(),
            pts,
            format!("reference run, {n_ref} samples, {dt_ref:.1} s"),
        ));
    }

    println!("| scene | against | samples | wall s | L1 of P(f/<f>) | noise L1 | L1/noise |");
    println!("|---|---|---|---|---|---|---|");
    for (name, pts, against) in &scenes {
        for p in pts {
            println!(
                "| {name} | {against} | {} | {:.3} | {:.4} | {:.4} | {:.2} |",
                p.samples,
                p.seconds,
                p.l1,
                p.noise,
                p.l1 / p.noise
            );
        }
    }

    let mut series = Vec::new();
    for (name, pts, _) in &scenes {
        let x: Vec<f64> = pts.iter().map(|p| p.seconds).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.l1).collect();
        series.push(Series::line(name.clone(), x, y));
    }
    // guide: error ∝ t^(-1/2) through the first point of the first scene
    if let Some(p) = scenes.first().and_then(|s| s.1.first()) {
        let t: Vec<f64> = [1.0, 1e4].iter().map(|k| p.seconds * k).collect();
        let e: Vec<f64> = t
            .iter()
            .map(|ti| p.l1 * (ti / p.seconds).powf(-0.5))
            .collect();
        series.push(Series::dashed("∝ t^(-1/2)", t, e));
    }
    let fig = Figure {
        title: "L1 error of P(f/<f>) against wall time (2 chains)".into(),
        x_label: "wall seconds (setup + burn-in + sampling)".into(),
        y_label: "L1 error".into(),
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        series,
        ..Default::default()
    };
    if let Err(e) = render_svg(&fig, &svg) {
        eprintln!("could not write {}: {e}", svg.display());
        std::process::exit(1);
    }
    eprintln!("wrote {}", svg.display());
}
