//! Shared helpers for the statistical tests: compare a sampled histogram with an exact
//! distribution bin by bin, in units of the bin's estimated standard error.
#![allow(dead_code)]

use fne::analysis::observe::ClassResult;

/// Largest |sampled - exact| / se over bins, where `exact_cdf` is the exact cumulative
/// distribution; bins with fewer than `min_count` counts are skipped (their batch error is
/// unreliable). Also returns the number of bins compared.
pub fn max_abs_z(
    class: &ClassResult,
    exact_cdf: impl Fn(f64) -> f64,
    min_count: u64,
) -> (f64, usize) {
    let mut worst: f64 = 0.0;
    let mut used = 0;
    for b in &class.bins {
        if b.count < min_count || b.density_se.is_nan() || b.density_se <= 0.0 {
            continue;
        }
        let exact = (exact_cdf(b.hi) - exact_cdf(b.lo)) / (b.hi - b.lo);
        let z = (b.density - exact) / b.density_se;
        worst = worst.max(z.abs());
        used += 1;
    }
    (worst, used)
}

pub fn class<'a>(classes: &'a [ClassResult], name: &str) -> &'a ClassResult {
    classes
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no class {name}"))
}

/// Largest |d1 - d2| / sqrt(se1^2 + se2^2) over bins where both runs have >= 50 counts, and
/// the number of bins compared (two runs on the same bins).
pub fn max_z(a: &ClassResult, b: &ClassResult) -> (f64, usize) {
    let mut worst: f64 = 0.0;
    let mut used = 0;
    for (x, y) in a.bins.iter().zip(&b.bins) {
        assert_eq!((x.lo, x.hi), (y.lo, y.hi));
        if x.count < 50 || y.count < 50 {
            continue;
        }
        let se = (x.density_se.powi(2) + y.density_se.powi(2)).sqrt();
        worst = worst.max((x.density - y.density).abs() / se);
        used += 1;
    }
    (worst, used)
}

/// A shipped geometry file, `geometries/NAME` (with its extension).
pub fn shipped(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("geometries")
        .join(name)
}

/// The constraint system of a shipped geometry.
pub fn shipped_network(name: &str) -> fne::constraints::ForceNetwork {
    let p = fne::geometry::Packing::load(&shipped(name)).expect("shipped geometry loads");
    fne::constraints::ForceNetwork::from_packing(&p).expect("shipped geometry has a network")
}

/// A generated packing file, validated as if read from a file named "generated".
pub fn packing_of(file: fne::geometry::PackingFile) -> fne::geometry::Packing {
    fne::geometry::Packing::from_file(file, std::path::Path::new("generated"))
        .expect("valid packing")
}

/// A fresh, empty scratch directory for one test (unique per process, test binary and tag).
pub fn scratch_dir(tag: &str) -> std::path::PathBuf {
    let d = scratch_path(tag);
    std::fs::create_dir_all(&d).expect("create scratch dir");
    d
}

/// A scratch path for one test that does not exist yet (for commands that create it);
/// every call gives a new path.
pub fn scratch_path(tag: &str) -> std::path::PathBuf {
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = CALLS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let bin = std::env::current_exe()
        .ok()
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_default();
    let d = std::env::temp_dir().join(format!("fne-test-{bin}-{}-{k}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Pooled mean of the per-sample values `traces` of several chains, its standard error (sd
/// over the square root of the bulk ESS across chains), the bulk ESS and the rank-normalised
/// split R-hat.
pub fn pooled_trace_stats(traces: &[&[f64]]) -> (f64, f64, f64, f64) {
    use fne::analysis::diagnostics;
    let x: Vec<f64> = traces.iter().flat_map(|t| t.iter().cloned()).collect();
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    let ess = diagnostics::ess_bulk(traces);
    let rhat = diagnostics::rank_normalized_split_rhat(traces);
    (mean, (var / ess).sqrt(), ess, rhat)
}
