//! Speed against error (issue 5): the L1 error of the pooled single-force density
//! P(f/<f>) as a function of wall time, for every benchmark scene:
//!
//! - `snooker-3` (geometries/snooker-3.json), exact: interparticle (2/3)(√3 − f) on [0, √3],
//!   wall tent f on [0, 1], 2 − f on [1, 2]; the pooled class `all` (3 interparticle + 6 wall
//!   forces) is the mixture (3 P_ip + 6 P_wall) / 9.
//! - `stress-only-100`: [`ForceNetwork::stress_only`]`(100, 1)` (Sec. 6.3), exact
//!   (n−1)/X (1 − x/X)^(n−2).
//! - `snooker-6` (geometries/snooker-6.json), `jammed-256` (geometries/jammed-256.json, the
//!   disordered bidisperse packing, dense route) and the hexagonal L x L lattices `hex-N`
//!   (N = L², periodic, pressure 1, local wheel basis + coarse levels) for N = 256 ... 65536:
//!   against a reference run with 10x the largest sample count of the sweep (other seed).
//!
//! Error measure: L1 = Σ_b |p̂_b − p_b| w_b + |ô − o| over the histogram bins of width w_b
//! (p_b the exact density averaged over the bin, so binning itself is no error) plus the
//! overflow mass beyond the histogram's upper edge. L1 is invariant under f → f/<f>, so it
//! is the L1 error of P(f/<f>). "noise" = √(2/π) Σ_b σ_b w_b is the L1 that pure
//! statistical noise with the batch-means standard errors σ_b would give (E|N(0,σ)| =
//! √(2/π) σ); L1/noise ≈ 1 means no visible bias.
//!
//! Wall time is the whole `fne::run::sample` call: setup (boundedness, basis, interior
//! point) + burn-in (per scene, listed in the table) + sampling (1 sweep between samples),
//! 2 chains in parallel. CPU seconds are the process's user + system time over the same
//! call (/proc/self/stat, every thread), which is what to compare on a shared machine.
//! "samples" counts recorded network samples over both chains.
//!
//! Each scene's points are written to `DATA/NAME.csv` (default docs/data/speed-error/); the
//! table and the SVG are assembled from every CSV in DATA, so scenes can be run separately.
//!
//! Usage: `cargo bench --bench speed_error -- [--quick] [--svg PATH] [--data DIR]
//! [--only NAME[,NAME...]] [--skip NAME[,NAME...]] [--render]` (default SVG
//! docs/figures/speed-error.svg, and the CPU-time figure next to it with `-cpu`; `--render`
//! runs nothing and redraws table and figures from the CSVs;
//! `--quick` stops each sweep after its first two counts and uses 10x their largest for the
//! reference).

use fne::analysis::observe::ClassResult;
use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::plot::{render_svg, Figure, Scale, Series};
use fne::run::{sample, BasisKind, SampleSettings};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

const S3: f64 = 1.732_050_807_568_877_2;
const CHAINS: usize = 2;
const BINS: usize = 40;
/// Reference runs have this many times the largest sample count of the sweep.
const REFERENCE_FACTOR: u64 = 10;

/// One measured point of the sweep.
struct Point {
    samples: u64,
    seconds: f64,
    cpu_seconds: f64,
    l1: f64,
    noise: f64,
}

/// What a scene's histograms are compared with.
enum Truth {
    /// Exact CDF of the pooled single-force law.
    Exact(Box<dyn Fn(f64) -> f64>),
    /// A run with [`REFERENCE_FACTOR`] times the largest count, seed 12345.
    Reference,
}

struct Scene {
    name: &'static str,
    net: ForceNetwork,
    basis: BasisKind,
    burn_in: u64,
    /// Recorded samples over both chains, one run each.
    counts: Vec<u64>,
    /// Histogram upper edge (forces), fixed so that every run uses the same bins.
    upper: f64,
    truth: Truth,
}

/// Process CPU seconds (user + system, all threads) from /proc/self/stat (Linux; 0 elsewhere).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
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

fn settings(scene: &Scene, samples: u64, seed: u64) -> SampleSettings {
    SampleSettings {
        samples_per_chain: samples / CHAINS as u64,
        chains: CHAINS,
        seed,
        burn_in_sweeps: scene.burn_in,
        burn_in_rule: fne::run::BurnInRule::Fixed,
        n_bins: BINS,
        basis: scene.basis,
        histogram_upper: Some(scene.upper),
        ..Default::default()
    }
}

/// Run once; the pooled class, wall seconds and CPU seconds of the whole `sample` call.
fn run(scene: &Scene, samples: u64, seed: u64) -> (ClassResult, f64, f64) {
    let (t, c) = (Instant::now(), cpu_seconds());
    let (_, _, res) = sample(scene.net.clone(), &settings(scene, samples, seed))
        .expect("benchmark scenes sample");
    let (dt, dc) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
    (all(&res.classes).clone(), dt, dc)
}

fn load(name: &str) -> ForceNetwork {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("geometries")
        .join(name);
    ForceNetwork::from_packing(&Packing::load(&path).expect("shipped geometry loads"))
        .expect("shipped geometry assembles")
}

fn hex(l: usize) -> ForceNetwork {
    let file = fne::geometry::generate::hexagonal(l, l, 0.0, 1.0).expect("hexagonal generates");
    let p = Packing::from_file(file, Path::new("<hexagonal>")).expect("hexagonal validates");
    ForceNetwork::from_packing(&p).expect("hexagonal assembles")
}

/// Histogram upper edge at `k` times the pooled mean force of a short pilot (1000 samples,
/// its own seed), rounded up to 2 significant digits so the bins are printable.
fn upper_from_pilot(net: &ForceNetwork, basis: BasisKind, k: f64) -> f64 {
    let s = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 500,
        chains: CHAINS,
        seed: 999,
        n_bins: BINS,
        basis,
        ..Default::default()
    };
    let (_, _, res) = sample(net.clone(), &s).expect("pilot samples");
    let u = k * all(&res.classes).mean;
    let scale = 10f64.powf(u.log10().floor() - 1.0);
    (u / scale).ceil() * scale
}

/// Counts 10^a .. 10^b (both chains together).
fn decades(a: u32, b: u32) -> Vec<u64> {
    (a..=b).map(|k| 10u64.pow(k)).collect()
}

/// Every scene of issue 5, in the order of the table.
fn scenes(want: &dyn Fn(&str) -> bool) -> Vec<Scene> {
    let mut out = Vec::new();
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
        out.push(Scene {
            name: "snooker-3",
            net: load("snooker-3.json"),
            basis: BasisKind::Auto,
            burn_in: 200,
            counts: decades(3, 6),
            upper: 2.0,
            truth: Truth::Exact(Box::new(move |f| (3.0 * ip(f) + 6.0 * wall(f)) / 9.0)),
        });
    }
    if want("stress-only-100") {
        let n = 100usize;
        let cdf = move |x: f64| 1.0 - (1.0 - x.clamp(0.0, 1.0)).powi(n as i32 - 1);
        out.push(Scene {
            name: "stress-only-100",
            net: ForceNetwork::stress_only(n, 1.0).expect("stress-only network"),
            basis: BasisKind::Auto,
            burn_in: 200,
            counts: decades(3, 6),
            // 8 <f>: the exact overflow mass beyond is (1 - 0.08)^99 = 2.6e-4 (counted in L1)
            upper: 8.0 / n as f64,
            truth: Truth::Exact(Box::new(cdf)),
        });
    }
    if want("snooker-6") {
        let net = load("snooker-6.json");
        let upper = upper_from_pilot(&net, BasisKind::Auto, 4.0);
        out.push(Scene {
            name: "snooker-6",
            net,
            basis: BasisKind::Auto,
            burn_in: 200,
            counts: decades(3, 6),
            upper,
            truth: Truth::Reference,
        });
    }
    if want("jammed-256") {
        let net = load("jammed-256.json");
        let upper = upper_from_pilot(&net, BasisKind::Auto, 5.0);
        out.push(Scene {
            name: "jammed-256",
            net,
            basis: BasisKind::Auto,
            burn_in: 200,
            counts: decades(3, 5),
            upper,
            truth: Truth::Reference,
        });
    }
    // hexagonal lattices at pressure 1: <f> = 2 p V / (3N) = 1/√3 for every L (Eq. 6.2.9);
    // histograms to 5 <f>. Burn-in grows with L: the longest wavelengths relax in ~10^3
    // sweeps at L = 256 even with the coarse levels (docs/benchmarks.md).
    let hexes: [(&'static str, usize, u64, Vec<u64>); 5] = [
        ("hex-256", 16, 200, decades(3, 5)),
        ("hex-1024", 32, 200, decades(3, 5)),
        ("hex-4096", 64, 200, vec![1000, 3000, 10_000]),
        ("hex-16384", 128, 500, vec![300, 1000, 3000]),
        ("hex-65536", 256, 1000, vec![100, 300, 1000]),
    ];
    for (name, l, burn_in, counts) in hexes {
        if want(name) {
            out.push(Scene {
                name,
                net: hex(l),
                basis: BasisKind::Local,
                burn_in,
                counts,
                upper: 5.0 / S3,
                truth: Truth::Reference,
            });
        }
    }
    out
}

fn sweep(scene: &Scene, counts: &[u64]) -> (Vec<Point>, String) {
    let reference = match &scene.truth {
        Truth::Exact(_) => None,
        Truth::Reference => {
            let n_ref = REFERENCE_FACTOR * counts.last().copied().unwrap_or(1000);
            let (r, dt, dc) = run(scene, n_ref, 12345);
            eprintln!(
                "{}: reference {n_ref} samples, {dt:.1} s, {dc:.1} CPU s",
                scene.name
            );
            Some((r, n_ref, dt))
        }
    };
    let against = match &reference {
        None => "exact".to_string(),
        Some((_, n, dt)) => format!("reference run: {n} samples in {dt:.1} s"),
    };
    let pts = counts
        .iter()
        .map(|&n| {
            let (c, dt, dc) = run(scene, n, 1);
            let (l1, noise) = match (&scene.truth, &reference) {
                (Truth::Exact(cdf), _) => l1_exact(&c, cdf.as_ref()),
                (Truth::Reference, Some((r, _, _))) => l1_reference(&c, r),
                (Truth::Reference, None) => unreachable!("reference runs first"),
            };
            eprintln!(
                "{}: {n} samples, {dt:.3} s, {dc:.2} CPU s, L1 {l1:.4}, noise {noise:.4}",
                scene.name
            );
            Point {
                samples: n,
                seconds: dt,
                cpu_seconds: dc,
                l1,
                noise,
            }
        })
        .collect();
    (pts, against)
}

const CSV_HEADER: &str = "scene,against,burn_in,samples,wall_seconds,cpu_seconds,l1,noise";

fn write_csv(dir: &Path, scene: &Scene, pts: &[Point], against: &str) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for p in pts {
        let _ = writeln!(
            s,
            "{},{},{},{},{:.4},{:.3},{:.6},{:.6}",
            scene.name, against, scene.burn_in, p.samples, p.seconds, p.cpu_seconds, p.l1, p.noise
        );
    }
    let path = dir.join(format!("{}.csv", scene.name));
    let tmp = path.with_extension("csv.tmp");
    std::fs::write(&tmp, s)?;
    std::fs::rename(tmp, path)
}

/// One row of a scene CSV.
struct Row {
    scene: String,
    against: String,
    burn_in: String,
    p: Point,
}

fn read_csvs(dir: &Path, order: &[&str]) -> Vec<Row> {
    let mut rows = Vec::new();
    for name in order {
        let Ok(text) = std::fs::read_to_string(dir.join(format!("{name}.csv"))) else {
            continue;
        };
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            let num = |i: usize| {
                f.get(i)
                    .and_then(|x| x.parse::<f64>().ok())
                    .unwrap_or(f64::NAN)
            };
            if f.len() != 8 {
                continue;
            }
            rows.push(Row {
                scene: f[0].to_string(),
                against: f[1].to_string(),
                burn_in: f[2].to_string(),
                p: Point {
                    samples: f[3].parse().unwrap_or(0),
                    seconds: num(4),
                    cpu_seconds: num(5),
                    l1: num(6),
                    noise: num(7),
                },
            });
        }
    }
    rows
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let flag = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let quick = args.iter().any(|a| a == "--quick");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let svg = flag("--svg")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("docs/figures/speed-error.svg"));
    let data = flag("--data")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("docs/data/speed-error"));
    let list = |v: Option<String>| -> Vec<String> {
        v.map(|s| s.split(',').map(str::to_string).collect())
            .unwrap_or_default()
    };
    let only = list(flag("--only"));
    let skip = list(flag("--skip"));
    let render_only = args.iter().any(|a| a == "--render");
    let want = |n: &str| {
        !render_only
            && (only.is_empty() || only.iter().any(|o| o == n))
            && !skip.iter().any(|o| o == n)
    };

    let order = [
        "snooker-3",
        "stress-only-100",
        "snooker-6",
        "jammed-256",
        "hex-256",
        "hex-1024",
        "hex-4096",
        "hex-16384",
        "hex-65536",
    ];
    for scene in scenes(&want) {
        let counts: Vec<u64> = if quick {
            scene.counts.iter().take(2).copied().collect()
        } else {
            scene.counts.clone()
        };
        let (pts, against) = sweep(&scene, &counts);
        if let Err(e) = write_csv(&data, &scene, &pts, &against) {
            eprintln!("could not write {}: {e}", data.display());
            std::process::exit(1);
        }
    }

    let rows = read_csvs(&data, &order);
    println!(
        "| scene | against | burn-in sweeps | samples | wall s | CPU s | L1 of P(f/<f>) | noise L1 | L1/noise |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let p = &r.p;
        println!(
            "| {} | {} | {} | {} | {:.3} | {:.2} | {:.4} | {:.4} | {:.2} |",
            r.scene,
            r.against,
            r.burn_in,
            p.samples,
            p.seconds,
            p.cpu_seconds,
            p.l1,
            p.noise,
            p.l1 / p.noise
        );
    }

    // one figure against wall seconds (SVG), one against CPU seconds (SVG with `-cpu`)
    let cpu_svg = svg.with_file_name(format!(
        "{}-cpu.svg",
        svg.file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("speed-error")
    ));
    for (path, cpu) in [(&svg, false), (&cpu_svg, true)] {
        let t = |p: &Point| if cpu { p.cpu_seconds } else { p.seconds };
        let mut series = Vec::new();
        for name in order {
            let pts: Vec<&Point> = rows
                .iter()
                .filter(|r| r.scene == name)
                .map(|r| &r.p)
                .collect();
            if pts.is_empty() {
                continue;
            }
            let x: Vec<f64> = pts.iter().map(|p| t(p).max(0.005)).collect();
            let y: Vec<f64> = pts.iter().map(|p| p.l1).collect();
            series.push(Series::line(name, x, y));
        }
        // guide: error ∝ t^(-1/2) through the last point of the first scene
        if let Some(p) = rows
            .iter()
            .rev()
            .find(|r| r.scene == rows[0].scene)
            .map(|r| &r.p)
        {
            let t0 = t(p).max(0.005);
            let ts: Vec<f64> = [1e-2, 1e3].iter().map(|k| t0 * k).collect();
            let e: Vec<f64> = ts.iter().map(|ti| p.l1 * (ti / t0).powf(-0.5)).collect();
            series.push(Series::dashed("∝ t^(-1/2)", ts, e));
        }
        let fig = Figure {
            title: if cpu {
                "L1 error of P(f/<f>) against CPU time (2 chains, both threads)".into()
            } else {
                "L1 error of P(f/<f>) against wall time (2 chains)".into()
            },
            x_label: if cpu {
                "CPU seconds (setup + burn-in + sampling, both threads)".into()
            } else {
                "wall seconds (setup + burn-in + sampling)".into()
            },
            y_label: "L1 error".into(),
            x_scale: Scale::Log,
            y_scale: Scale::Log,
            series,
            ..Default::default()
        };
        if let Err(e) = render_svg(&fig, path) {
            eprintln!("could not write {}: {e}", path.display());
            std::process::exit(1);
        }
        eprintln!("wrote {}", path.display());
    }
}
