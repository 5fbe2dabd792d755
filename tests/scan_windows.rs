//! Adaptive umbrella windows of `fne scan` (`scan::omega_curve`): where the fixed layout
//! fails because the density of tau changes steeply inside a window (near the thresholds of
//! the 4x4 triangular lattice), the adaptive placement succeeds and its ln Omega agrees with
//! single-window histograms of tau; the same seed gives the same bytes (also with another
//! number of threads); where the density is flat the placement is the fixed layout; the
//! reported errors match the scatter over seeds; stuck placements are typed errors naming
//! tau; `fne scan` writes the windows (windows.csv, scan.json).
//!
//! Reference curves come from `scan::single_window_ln_omega`: one hit-and-run window
//! lo <= tau <= hi, no stitching, so ln of its histogram is ln Omega up to a constant. The
//! constant is fitted (inverse-variance weighted), and the scan is accepted when every bin
//! with at least MIN_COUNT reference counts has |z| < 5 and chi^2 < n + 5 sqrt(2 n) (n bins,
//! n - 1 degrees of freedom). The z use the reported standard errors of ln Omega relative to
//! the scan's reference bin, whose stitching part is common to the bins of a stretch and
//! absorbed by the fitted constant, so they are conservative there; neighbouring bins are
//! correlated, so chi^2 is only roughly chi^2(n - 1). The errors themselves are checked
//! against the scatter over seeds (`reported_ln_omega_errors_match_the_scatter_over_seeds`).

use fne::error::FneError;
use fne::geometry::generate;
use fne::geometry::Packing;
use fne::run::SampleSettings;
use fne::studies::scan::{
    omega_curve, single_window_ln_omega, Anisotropy, OmegaCurve, ScanSettings,
};
use std::path::Path;

const MIN_COUNT: u64 = 20;

fn lattice(angle: f64) -> Anisotropy {
    let f = generate::hexagonal(4, 4, angle, 1.0).unwrap();
    Anisotropy::of(&Packing::from_file(f, Path::new("hex4x4")).unwrap()).unwrap()
}

fn settings(from: f64, to: f64, windows: usize, samples: u64, seed: u64) -> ScanSettings {
    ScanSettings {
        from,
        to,
        steps: 0,
        windows,
        bins_per_window: 8,
        sample: SampleSettings {
            samples_per_chain: samples,
            chains: 4,
            seed,
            burn_in_sweeps: 100,
            burn_in_rule: fne::run::BurnInRule::Fixed,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// ln Omega up to a constant on the scan's grid from one window over its bins [a, b).
struct Reference {
    ln: Vec<f64>,
    se: Vec<f64>,
    counts: Vec<u64>,
}

fn reference(
    an: &Anisotropy,
    s: &ScanSettings,
    curve: &OmegaCurve,
    (a, b): (usize, usize),
    samples: u64,
    seed: u64,
) -> Reference {
    let (ln, se, counts) = single_window_ln_omega(
        an,
        curve.tau_lo[a],
        curve.tau_hi[b - 1],
        s.from,
        s.to,
        curve.ln_omega.len(),
        &SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            samples_per_chain: samples,
            seed,
            ..s.sample.clone()
        },
    )
    .unwrap();
    Reference { ln, se, counts }
}

/// (max |z|, chi^2, bins) of `curve` against `r` transformed by `wrong` (identity for the
/// real comparison), with the additive constant fitted.
fn compare(
    curve: &OmegaCurve,
    r: &Reference,
    wrong: impl Fn(usize, f64) -> f64,
) -> (f64, f64, usize) {
    let bins: Vec<usize> = (0..curve.ln_omega.len())
        .filter(|&g| r.counts[g] >= MIN_COUNT && curve.ln_omega[g].is_finite())
        .collect();
    let var = |g: usize| curve.ln_omega_se[g].powi(2) + r.se[g].powi(2);
    let (mut num, mut den) = (0.0, 0.0);
    for &g in &bins {
        num += (curve.ln_omega[g] - wrong(g, r.ln[g])) / var(g);
        den += 1.0 / var(g);
    }
    let c = num / den;
    let (mut worst, mut chi2) = (0.0f64, 0.0);
    for &g in &bins {
        let z = (curve.ln_omega[g] - wrong(g, r.ln[g]) - c) / var(g).sqrt();
        worst = worst.max(z.abs());
        chi2 += z * z;
    }
    (worst, chi2, bins.len())
}

fn accepted((worst, chi2, n): (f64, f64, usize)) -> bool {
    worst < 5.0 && chi2 < n as f64 + 5.0 * (2.0 * n as f64).sqrt()
}

/// The deliberately wrong reference: ln Omega steeper by TILT about the reference's most
/// populated bin.
const TILT: f64 = 0.2;
fn tilt(r: &Reference) -> impl Fn(usize, f64) -> f64 + '_ {
    let g0 = (0..r.counts.len()).max_by_key(|&g| r.counts[g]).unwrap();
    move |_, x| x + TILT * (x - r.ln[g0])
}

/// Checks the curve against single-window references over the given bin ranges (seeds 7,
/// 8, ...), each accepted, and that the tilted references, taken together, are rejected.
fn check_against(
    an: &Anisotropy,
    s: &ScanSettings,
    curve: &OmegaCurve,
    ranges: &[(usize, usize)],
    samples: u64,
) {
    let mut total = 0;
    let mut tilted = (0.0f64, 0.0, 0);
    for (k, &range) in ranges.iter().enumerate() {
        let r = reference(an, s, curve, range, samples, 7 + k as u64);
        let good = compare(curve, &r, |_, x| x);
        let bad = compare(curve, &r, tilt(&r));
        println!(
            "reference over tau in [{:.4}, {:.4}): {} bins, max |z| = {:.2}, chi^2 = {:.1}; \
             tilted by {TILT}: max |z| = {:.2}, chi^2 = {:.1}",
            curve.tau_lo[range.0],
            curve.tau_hi[range.1 - 1],
            good.2,
            good.0,
            good.1,
            bad.0,
            bad.1
        );
        assert!(good.2 >= 5, "{range:?}: only {} bins to compare", good.2);
        assert!(
            accepted(good),
            "{range:?}: the scan disagrees with the reference: {good:?}"
        );
        tilted = (tilted.0.max(bad.0), tilted.1 + bad.1, tilted.2 + bad.2);
        total += good.2;
    }
    println!(
        "tilted references together: {} bins, max |z| = {:.2}, chi^2 = {:.1} (rejected above {:.1})",
        tilted.2,
        tilted.0,
        tilted.1,
        tilted.2 as f64 + 5.0 * (2.0 * tilted.2 as f64).sqrt()
    );
    assert!(total >= 15, "only {total} bins compared");
    assert!(
        !accepted(tilted),
        "the tilted references were not rejected: {tilted:?}"
    );
}

fn nominal_step(s: &ScanSettings) -> usize {
    s.bins_per_window - s.bins_per_window / 4
}

#[test]
fn adaptive_windows_cross_the_steep_fall_towards_tau_max_where_the_fixed_layout_fails() {
    // tau_max = 1: Omega ~ (1 - tau)^m with m ~ 12, so a nominal window near 0.9 spans a
    // factor > 1e3 of density and its top (shared) bins stay empty at 4 x 500 samples.
    let an = lattice(0.0);
    let s = settings(0.6, 0.99, 6, 500, 1);
    let fixed = omega_curve(
        &an,
        &ScanSettings {
            adaptive: false,
            ..s.clone()
        },
    );
    match &fixed {
        Err(FneError::ScanWindows { tau, problem }) => {
            println!("fixed layout: stuck at tau = {tau}: {problem}");
            assert!(problem.contains("share no populated bin"), "{problem}");
            assert!(*tau > 0.8 && *tau < s.to, "{tau}");
        }
        other => panic!("the fixed layout was expected to fail here: {other:?}"),
    }
    let curve = omega_curve(&an, &s).unwrap();
    let w = &curve.windows;
    println!("{} windows (6 nominal):", w.len());
    for x in w {
        println!("  {x:?}");
    }
    assert!(w.len() > 6);
    assert_eq!(w[0].first_bin, 0);
    assert!((w.last().unwrap().hi - s.to).abs() < 1e-12);
    assert!(
        w.windows(2)
            .any(|p| p[1].first_bin - p[0].first_bin < nominal_step(&s)),
        "no window advanced by less than the nominal step"
    );
    for p in w.windows(2) {
        assert!(p[1].first_bin > p[0].first_bin && p[1].first_bin < p[0].first_bin + p[0].bins);
        assert!(p[1].shared_counts_previous >= s.min_shared && p[1].shared_counts >= s.min_shared);
    }
    // the curve reaches far down the tail
    let lowest = curve
        .ln_omega
        .iter()
        .cloned()
        .filter(|x| x.is_finite())
        .fold(0.0, f64::min);
    assert!(lowest < -15.0, "lowest ln Omega {lowest}");
    let nb = curve.ln_omega.len();
    check_against(&an, &s, &curve, &[(0, nb), (20, nb)], 20_000);
}

#[test]
fn adaptive_windows_narrow_where_the_density_rises_steeply_from_tau_min() {
    // At 30 degrees the lattice's range is [-1, 1/2] and Omega rises steeply from tau = -1:
    // the second nominal window's samples crowd at its top, away from the shared bins.
    let an = lattice(30.0);
    let s = settings(-0.99, 0.3, 5, 500, 1);
    let fixed = omega_curve(
        &an,
        &ScanSettings {
            adaptive: false,
            ..s.clone()
        },
    );
    match &fixed {
        Err(FneError::ScanWindows { tau, problem }) => {
            println!("fixed layout: stuck at tau = {tau}: {problem}");
            assert!(
                problem.contains("windows 0 and 1 share no populated bin"),
                "{problem}"
            );
        }
        other => panic!("the fixed layout was expected to fail here: {other:?}"),
    }
    let curve = omega_curve(&an, &s).unwrap();
    let w = &curve.windows;
    println!("{} windows (5 nominal):", w.len());
    for x in w {
        println!("  {x:?}");
    }
    let narrowed: Vec<_> = w.iter().filter(|x| x.narrowed).collect();
    assert!(!narrowed.is_empty(), "no window was narrowed");
    assert!(narrowed.iter().any(|x| x.attempts > 1 && x.bins <= 4));
    assert!(w.iter().all(|x| x.bins >= 2));
    assert!((w.last().unwrap().hi - s.to).abs() < 1e-12);
    for p in w.windows(2) {
        assert!(p[1].first_bin > p[0].first_bin);
        assert!(p[1].first_bin + p[1].bins > p[0].first_bin + p[0].bins);
        assert!(p[1].shared_counts >= s.min_shared);
    }
    let nb = curve.ln_omega.len();
    check_against(&an, &s, &curve, &[(4, 12), (10, 20), (18, nb)], 15_000);
}

#[test]
fn adaptive_scan_is_reproducible_byte_for_byte_also_with_one_thread() {
    // the rising case: narrowed and resampled windows
    let an = lattice(30.0);
    let s = settings(-0.99, 0.3, 5, 300, 5);
    let a = serde_json::to_string(&omega_curve(&an, &s).unwrap()).unwrap();
    let b = serde_json::to_string(&omega_curve(&an, &s).unwrap()).unwrap();
    assert_eq!(a, b);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let c = pool.install(|| serde_json::to_string(&omega_curve(&an, &s).unwrap()).unwrap());
    assert_eq!(a, c);
    assert!(a.contains("\"narrowed\":true"));
    // another seed is another curve
    let d = serde_json::to_string(
        &omega_curve(
            &an,
            &ScanSettings {
                sample: SampleSettings {
                    burn_in_rule: fne::run::BurnInRule::Fixed,
                    seed: 6,
                    ..s.sample.clone()
                },
                ..s.clone()
            },
        )
        .unwrap(),
    )
    .unwrap();
    assert_ne!(a, d);
}

#[test]
fn adaptive_windows_keep_the_fixed_layout_where_the_density_is_flat() {
    let an = lattice(0.0);
    let s = settings(-0.25, 0.35, 5, 2000, 11);
    let fixed_settings = ScanSettings {
        adaptive: false,
        ..s.clone()
    };
    let curve = omega_curve(&an, &s).unwrap();
    let step = nominal_step(&s);
    assert_eq!(curve.windows.len(), 5);
    for (w, x) in curve.windows.iter().enumerate() {
        assert_eq!(
            (x.first_bin, x.bins, x.narrowed, x.attempts),
            (w * step, 8, false, 1)
        );
    }
    // same placement and streams: the fixed layout's curve bit for bit
    let same_seed = omega_curve(&an, &fixed_settings).unwrap();
    assert_eq!(
        serde_json::to_string(&curve).unwrap(),
        serde_json::to_string(&same_seed).unwrap()
    );
    // and within errors of a fixed-layout run with another seed
    let other = omega_curve(
        &an,
        &ScanSettings {
            sample: SampleSettings {
                burn_in_rule: fne::run::BurnInRule::Fixed,
                seed: 12,
                ..s.sample.clone()
            },
            ..fixed_settings
        },
    )
    .unwrap();
    let (mut worst, mut chi2, mut used) = (0.0f64, 0.0, 0);
    for g in 0..curve.ln_omega.len() {
        let gref = (curve.tau_ref - curve.tau_lo[0]) / (curve.tau_hi[0] - curve.tau_lo[0]);
        if curve.counts[g] < 100 || other.counts[g] < 100 || g == gref.floor() as usize {
            continue;
        }
        let z = (curve.ln_omega[g] - other.ln_omega[g])
            / (curve.ln_omega_se[g].powi(2) + other.ln_omega_se[g].powi(2)).sqrt();
        worst = worst.max(z.abs());
        chi2 += z * z;
        used += 1;
    }
    println!(
        "adaptive (seed 11) against fixed (seed 12): {used} bins, max |z| = {worst:.2}, \
         chi^2 = {chi2:.1}"
    );
    assert!(used >= 25 && worst < 5.0, "{used} bins, max |z| {worst}");
}

#[test]
fn stuck_adaptive_windows_give_a_typed_error_naming_tau() {
    let an = lattice(0.0);
    // the window budget: the steep fall needs more than the nominal 6 windows
    let s = ScanSettings {
        max_windows: 6,
        ..settings(0.6, 0.99, 6, 500, 1)
    };
    match omega_curve(&an, &s) {
        Err(FneError::ScanWindows { tau, problem }) => {
            println!("max_windows: tau = {tau}: {problem}");
            assert!(tau > s.from && tau < s.to);
            assert!(problem.contains("--max-windows") && problem.contains("--to"));
        }
        other => panic!("expected a ScanWindows error: {other:?}"),
    }
    // coarse bins at the tip: the density falls by more than the samples resolve in one bin
    let s = ScanSettings {
        min_shared: 100,
        ..ScanSettings {
            bins_per_window: 4,
            ..settings(0.8, 1.0, 2, 100, 1)
        }
    };
    match omega_curve(&an, &s) {
        Err(FneError::ScanWindows { tau, problem }) => {
            println!("falling: tau = {tau}: {problem}");
            assert!(tau > s.from && tau < s.to);
            assert!(problem.contains("falls faster") && problem.contains("--samples"));
        }
        other => panic!("expected a ScanWindows error: {other:?}"),
    }
    // and rising from tau = -1 at 30 degrees
    let s = ScanSettings {
        bins_per_window: 4,
        ..settings(-1.0, 0.0, 2, 200, 1)
    };
    match omega_curve(&lattice(30.0), &s) {
        Err(FneError::ScanWindows { tau, problem }) => {
            println!("rising: tau = {tau}: {problem}");
            assert!(tau > s.from && tau < s.to);
            assert!(problem.contains("rises faster") && problem.contains("--from"));
        }
        other => panic!("expected a ScanWindows error: {other:?}"),
    }
    // invalid settings are setting errors
    for bad in [
        ScanSettings {
            max_windows: 3,
            ..settings(0.0, 0.5, 4, 100, 1)
        },
        ScanSettings {
            shared_fraction: 0.0,
            ..settings(0.0, 0.5, 4, 100, 1)
        },
        ScanSettings {
            min_shared: 0,
            ..settings(0.0, 0.5, 4, 100, 1)
        },
    ] {
        assert!(matches!(
            omega_curve(&an, &bad),
            Err(FneError::Setting { .. })
        ));
    }
}

#[test]
fn cli_scan_of_the_4x4_lattice_succeeds_with_few_samples_and_lists_its_windows() {
    // docs/make-figures.sh scans the full range [tau_min, tau_max] of the 4x4 lattice; the
    // fixed layout needed >= 2000 samples per chain and window there ("windows 8 and 9 share
    // no populated bin" at 1500)
    let dir = std::env::temp_dir().join(format!("fne-scan-windows-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let geometry = dir.join("hexagonal-4x4.json");
    let fne = |args: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_fne"))
            .args(args)
            .output()
            .expect("run fne")
    };
    let g = geometry.to_str().unwrap();
    let out = fne(&[
        "generate",
        "hexagonal",
        "--lx",
        "4",
        "--ly",
        "4",
        "--out",
        g,
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scan_dir = dir.join("scan");
    let sd = scan_dir.to_str().unwrap();
    let args = [
        "scan",
        g,
        "--samples",
        "200",
        "--steps",
        "1",
        "--out",
        sd,
        "--quiet",
    ];
    let out = fne(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(scan_dir.join("windows.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "window,lo,hi,first_bin,bins,samples,narrowed,attempts,shared_bins,\
         shared_counts_previous,shared_counts"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.len() > 10, "{} windows", rows.len());
    assert!(rows.iter().any(|r| r[6] == "true"), "no narrowed window");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(scan_dir.join("scan.json")).unwrap()).unwrap();
    let windows = json["omega"]["windows"].as_array().unwrap();
    assert_eq!(windows.len(), rows.len());
    assert_eq!(json["settings"]["max_windows"], 40);
    assert!(json["omega"]["ln_omega"].as_array().unwrap().len() == 62);
    // the fixed layout still fails here, with the typed error's message and exit code 1
    // (into a new directory: the first scan's is refused, it holds a scan)
    let fixed_dir = scan_dir.with_extension("fixed");
    let fd = fixed_dir.to_str().unwrap();
    let mut fixed: Vec<&str> = args
        .iter()
        .map(|a| if *a == sd { fd } else { *a })
        .collect();
    fixed.push("--fixed-windows");
    let out = fne(&fixed);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("ln Omega umbrella windows stuck at tau = ")
            && err.contains("share no populated bin"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn reported_ln_omega_errors_match_the_scatter_over_seeds() {
    // the steep fall towards tau_max with adaptive windows (13 windows, offsets chained over
    // all of them): per bin, the standard deviation of ln Omega over 8 seeds against the rms
    // reported standard error
    let an = lattice(0.0);
    let runs: Vec<OmegaCurve> = (21..29)
        .map(|seed| omega_curve(&an, &settings(0.6, 0.99, 6, 500, seed)).unwrap())
        .collect();
    let nb = runs[0].ln_omega.len();
    let mut ratios = Vec::new();
    for g in 0..nb {
        if runs.iter().any(|c| {
            !c.ln_omega[g].is_finite()
                || c.ln_omega_se[g].is_nan()
                || c.ln_omega_se[g] <= 0.0
                || c.counts[g] < 20
        }) {
            continue;
        }
        let n = runs.len() as f64;
        let mean = runs.iter().map(|c| c.ln_omega[g]).sum::<f64>() / n;
        let sd = (runs
            .iter()
            .map(|c| (c.ln_omega[g] - mean).powi(2))
            .sum::<f64>()
            / (n - 1.0))
            .sqrt();
        let se = (runs.iter().map(|c| c.ln_omega_se[g].powi(2)).sum::<f64>() / n).sqrt();
        ratios.push(sd / se);
    }
    let rms = (ratios.iter().map(|r| r * r).sum::<f64>() / ratios.len() as f64).sqrt();
    println!(
        "{} bins: rms of (scatter over 8 seeds / reported error) = {rms:.2}",
        ratios.len()
    );
    assert!(ratios.len() >= 25);
    // 8 seeds give each ratio to ~25 % and neighbouring bins are correlated, so the band is
    // a factor sqrt(2) either way; errors reported half or twice as large fall outside it
    let ok = |r: f64| r > 0.7 && r < 1.4;
    assert!(ok(rms), "reported errors off by a factor {rms:.2}");
    assert!(!ok(rms / 0.5) && !ok(rms / 2.0));
}
