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

/// A generated jammed packing read back through JSON text, as the CLI writes it.
pub fn jammed_via_json(
    j: &fne::geometry::generate::jammed::JammedPacking,
) -> fne::geometry::Packing {
    let text = serde_json::to_string_pretty(&j.file).expect("packing serialises");
    fne::geometry::Packing::from_json_str(&text, std::path::Path::new("jammed.json"))
        .expect("valid packing")
}

/// Largest |balance row · f| over the particles, relative to the mean force.
pub fn balance_residual(net: &fne::constraints::ForceNetwork, f: &[f64]) -> f64 {
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    net.balance
        .mul_vec(f)
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()))
        / mean
}

/// Largest |stress row · f − target|, relative to the largest target component (the
/// pressure in 2D, the largest normal stress in 3D).
pub fn stress_residual(net: &fne::constraints::ForceNetwork, f: &[f64]) -> f64 {
    let scale = net.scale_rhs.iter().fold(0.0f64, |m, b| m.max(b.abs()));
    net.scale
        .mul_vec(f)
        .iter()
        .zip(&net.scale_rhs)
        .fold(0.0f64, |m, (x, b)| m.max((x - b).abs()))
        / scale
}

/// Contacts per particle (interparticle contacts only).
pub fn contact_counts(p: &fne::geometry::Packing) -> Vec<usize> {
    let mut z = vec![0; p.n_particles()];
    for c in &p.contacts {
        if let fne::geometry::ContactKind::Interparticle { i, j } = c.kind {
            z[i] += 1;
            z[j] += 1;
        }
    }
    z
}

/// The soft forces of a generated packing are a repulsive member of its ensemble: all
/// positive, balancing every particle and meeting the stress rows to 1e-9; and the check can
/// fail: dropping the largest force breaks the balance by more than 1e-2.
pub fn assert_soft_forces_balance(net: &fne::constraints::ForceNetwork, f: &[f64], what: &str) {
    assert!(
        f.iter().all(|&x| x > 0.0),
        "{what}: a soft force is not positive"
    );
    let res = balance_residual(net, f);
    assert!(res < 1e-9, "{what}: balance residual {res:e}");
    let sres = stress_residual(net, f);
    assert!(sres < 1e-9, "{what}: stress residual {sres:e}");
    let mut wrong = f.to_vec();
    let kmax = (0..wrong.len())
        .max_by(|&a, &b| wrong[a].total_cmp(&wrong[b]))
        .expect("at least one force");
    wrong[kmax] = 0.0;
    assert!(
        balance_residual(net, &wrong) > 1e-2,
        "{what}: the check cannot fail"
    );
}

/// Sample `net` with `settings` and histogram edges [0, `upper`) for every class, so that runs
/// of different routes can be compared bin by bin: setup, burn-in, the edges set, then
/// `samples_per_chain` samples.
pub fn sample_with_upper(
    net: fne::constraints::ForceNetwork,
    settings: &fne::run::SampleSettings,
    upper: f64,
) -> (fne::run::Setup, fne::run::RunResults) {
    let setup = fne::run::prepare(net, settings).expect("setup");
    let mut state = fne::run::RunState::new(&setup, settings);
    state.burn_in(&setup).expect("burn-in");
    let spec = state.spec.as_mut().expect("histogram spec after burn-in");
    spec.upper.iter_mut().for_each(|u| *u = upper);
    state
        .advance(&setup, settings.samples_per_chain)
        .expect("sampling");
    let res = state.results(&setup).expect("results");
    (setup, res)
}
