//! Run control and short-run errors: a `--target-ess` run stops at the first check where every
//! ESS of the rule reaches the target, identically for any thread count; bad values are
//! refused; the sample cap is reported. Batch-means errors of very short runs are calibrated
//! against the exact stress-only law (Sec. 6.3).

mod common;

use fne::constraints::ForceNetwork;
use fne::run::{sample, EssReached, RunState, SampleSettings};
use std::path::Path;
use std::process::{Command, Output};

fn fne() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_fne"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

fn run(c: &mut Command) -> Output {
    c.output().expect("run fne")
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(dir.join("summary.json")).expect("summary")).unwrap()
}

#[test]
fn target_ess_run_stops_at_the_first_check_that_reaches_the_target() {
    let target = 1000.0;
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 500,
        target_ess: Some(target),
        seed: 3,
        ..Default::default()
    };
    let (_, run, res) = sample(common::shipped_network("snooker-6.json"), &settings).unwrap();
    let checks = &run.control.checks;
    assert!(
        checks.len() >= 3,
        "the target is reached after {} checks; the test needs a few",
        checks.len()
    );
    let schedule: Vec<u64> = RunState::check_points(&settings)
        .take(checks.len())
        .collect();
    assert_eq!(
        schedule,
        checks
            .iter()
            .map(|c| c.samples_per_chain)
            .collect::<Vec<_>>()
    );
    assert_eq!(&schedule[..3], &[500, 625, 782]);
    let (last, before) = checks.split_last().unwrap();
    assert!(
        last.ess.min() >= target,
        "stopped with ESS {}",
        last.ess.min()
    );
    for c in before {
        assert!(
            c.ess.min() < target,
            "ESS {} at {} samples already met the target: the run stopped late",
            c.ess.min(),
            c.samples_per_chain
        );
    }
    assert_eq!(run.samples_done(), last.samples_per_chain);
    // the summary reports the ESS the rule saw, and each part of the rule
    let st = &res.stopping;
    assert_eq!(
        st.stopped_because,
        Some(fne::run::StopReason::TargetReached)
    );
    assert_eq!(st.samples_per_chain, last.samples_per_chain);
    assert_eq!(st.ess_min, last.ess.min());
    let again = EssReached::of(&res.classes, res.slowest_force.as_ref());
    assert_eq!(again, last.ess);
    assert!(again.class_second_moment >= target && again.slowest_force >= target);
    assert_eq!(
        st.checks.len(),
        checks.len(),
        "every check is listed in the summary"
    );
}

#[test]
fn target_ess_stop_is_the_same_for_any_thread_count_and_the_cap_is_reported() {
    let go = |out: &Path, threads: &str, extra: &[&str]| {
        let o = run(fne()
            .arg("sample")
            .arg("geometries/snooker-6.json")
            .arg("--out")
            .arg(out)
            .args([
                "--target-ess",
                "2000",
                "--seed",
                "5",
                "--chains",
                "3",
                "--quiet",
            ])
            .args(extra)
            .env("RAYON_NUM_THREADS", threads));
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (one, two) = (common::scratch_path("t1"), common::scratch_path("t2"));
    go(&one, "1", &[]);
    go(&two, "2", &[]);
    for f in ["histograms.csv", "summary.json", "checkpoint.bin"] {
        assert!(
            std::fs::read(one.join(f)).unwrap() == std::fs::read(two.join(f)).unwrap(),
            "{f} depends on the thread count"
        );
    }
    let s = summary(&one);
    let st = &s["results"]["stopping"];
    assert_eq!(st["stopped_because"], "target_reached");
    assert!(st["ess_min"].as_f64().unwrap() >= 2000.0);
    assert!(s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .all(|w| !w.as_str().unwrap().contains("target ESS")));
    // with a cap below the stop the run ends there, with a warning
    let capped = common::scratch_path("cap");
    go(&capped, "2", &["--max-samples", "1500"]);
    let s = summary(&capped);
    let st = &s["results"]["stopping"];
    assert_eq!(st["stopped_because"], "max_samples", "{st}");
    assert_eq!(st["samples_per_chain"], 1500);
    assert!(st["ess_min"].as_f64().unwrap() < 2000.0);
    assert!(
        s["warnings"].as_array().unwrap().iter().any(|w| w
            .as_str()
            .unwrap()
            .contains("target ESS 2000 was not reached")),
        "{}",
        s["warnings"]
    );
    for d in [one, two, capped] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn bad_target_ess_settings_are_refused_with_the_flag_named() {
    let cases: &[(&[&str], &str)] = &[
        (&["--target-ess", "0"], "target-ess"),
        (&["--target-ess=-5"], "target-ess"),
        (&["--target-ess", "NaN"], "target-ess"),
        (&["--target-ess", "1e9"], "use more --chains"),
        (
            &[
                "--target-ess",
                "100",
                "--samples",
                "5000",
                "--max-samples",
                "1000",
            ],
            "max-samples",
        ),
        (&["--target-ess", "100", "--shard", "0/2"], "--shard"),
        (&["--max-samples", "1000"], "--target-ess"),
    ];
    for (i, (extra, want)) in cases.iter().enumerate() {
        let out = common::scratch_path(&format!("bad{i}"));
        let o = run(fne()
            .arg("sample")
            .arg("geometries/snooker-3.json")
            .arg("--out")
            .arg(&out)
            .arg("--quiet")
            .args(*extra));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(
            err.contains(want) && !err.contains("panicked"),
            "{extra:?}: {err}"
        );
        assert!(!out.join("checkpoint.bin").exists(), "{extra:?} left a run");
    }
}

/// Batch-means z-scores of R = 100 independent 20-sample runs (4 chains) of the stress-only
/// ensemble n = 100, Σ f = 1, against the exact law 1 − (1 − x)^(n−1), over the bins holding
/// ≥ 2% of the mass. With 20 samples per chain every batch is one sample, far shorter than the
/// autocorrelation time: the classical batch-means error (the estimator before the correction,
/// sd of batch means / √M) is too small, the reported one (corrected for correlated batches)
/// is not. Root mean square of z about 0: ~1 for honest errors; the wrong law n = 110 must give
/// clearly more.
#[test]
fn short_run_batch_errors_are_calibrated_against_the_exact_stress_only_law() {
    let n = 100usize;
    let bins = 10;
    let upper = 4.0 / n as f64;
    let net = ForceNetwork::stress_only(n, 1.0).unwrap();
    let cdf = |m: usize, x: f64| 1.0 - (1.0 - x.clamp(0.0, 1.0)).powi(m as i32 - 1);
    let (mut z_new, mut z_old, mut z_wrong) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..100u64 {
        let settings = SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            samples_per_chain: 20,
            chains: 4,
            seed: 1000 + r,
            n_bins: bins,
            histogram_upper: Some(upper),
            exact_fmax_limit: 0,
            ..Default::default()
        };
        let (_, state, res) = sample(net.clone(), &settings).unwrap();
        let all = res.classes.iter().position(|c| c.name == "all").unwrap();
        let class = &res.classes[all];
        let nc = res.classes.len();
        assert!(state
            .observations
            .iter()
            .all(|o| o.batch_len == 1 && o.completed_batches() == 20));
        for (b, bin) in class.bins.iter().enumerate() {
            let w = bin.hi - bin.lo;
            let exact = (cdf(n, bin.hi) - cdf(n, bin.lo)) / w;
            if exact * w < 0.02 {
                continue;
            }
            // the classical estimate from the same 80 one-sample batches
            let dens: Vec<f64> = state
                .observations
                .iter()
                .flat_map(|o| {
                    (0..20).map(move |j| o.batch_counts[(j * nc + all) * bins + b] as f64)
                })
                .map(|c| c / (n as f64 * w))
                .collect();
            let m = dens.len() as f64;
            let mu = dens.iter().sum::<f64>() / m;
            let old_se =
                (dens.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (m - 1.0) / m).sqrt();
            z_new.push((bin.density - exact) / bin.density_se);
            z_old.push((bin.density - exact) / old_se);
            let wrong = (cdf(n + 10, bin.hi) - cdf(n + 10, bin.lo)) / w;
            z_wrong.push((bin.density - wrong) / bin.density_se);
        }
    }
    let rms = |v: &[f64]| (v.iter().map(|z| z * z).sum::<f64>() / v.len() as f64).sqrt();
    let (new, old, wrong) = (rms(&z_new), rms(&z_old), rms(&z_wrong));
    println!(
        "{} z-scores: rms {new:.3} (reported errors), {old:.3} (classical batch means), {wrong:.3} (reported errors, wrong law n = {})",
        z_new.len(),
        n + 10
    );
    assert!(z_new.len() >= 600, "{} bins compared", z_new.len());
    assert!(
        (0.7..=1.4).contains(&new),
        "the reported errors are off: rms z = {new:.3}"
    );
    assert!(
        old > 1.4,
        "the classical estimate was expected to be too small here: rms z = {old:.3}"
    );
    assert!(
        wrong > 1.4,
        "the wrong law is not rejected: rms z = {wrong:.3}"
    );
}
