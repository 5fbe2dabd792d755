//! `fne tail` (umbrella sampling on one force, `studies::tail`): the stitched ln P against
//! exact laws far into the tail.
//!
//! - Sec. 6.3 (n forces on a simplex summing to X): the stitched ln P equals
//!   ln[(n-1)/X (1 - x/X)^(n-2)] (bin-averaged) down to P <= 1e-40 for n = 10 and 100: no
//!   single bin off by 5 sigma, and the chi^2 with the bins' covariance below n + 5 sqrt(2n);
//!   the laws for n - 1 and n + 1 forces must fail that chi^2.
//! - The 3-disk snooker triangle: P(f) of the interparticle forces, (2/3)(sqrt 3 - f), to
//!   within 1e-12 of its end point sqrt 3; the law (1 - f/sqrt 3)^2 is rejected.
//! - A direct histogram (no windows, many samples) and the stitched curve agree where the
//!   direct one has counts; the direct histogram of another ensemble (n + 3) is rejected.
//! - `#[ignore]` tier: over 10 seeds, the spread of ln P at P = 1e-20 and 1e-40 matches the
//!   reported standard errors within a factor 1.5.
//! - `#[ignore]` tier: over 12 seeds of hex 16x16 down to 1e-40 (default settings: lineages
//!   on), the spread of the fit's alpha matches its reported error (`alpha_se`, from the
//!   chains' lineages) and its error with the full covariance of the bins within a factor 1.5.
//! - The CLI: bad input exits 2 with no output directory; one run writes tail.csv and
//!   summary.json and `fne plot tail` draws them.

use fne::constraints::ForceNetwork;
use fne::run::SampleSettings;
use fne::studies::tail::{tail, TailCurve, TailErrors, TailSettings};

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
            burn_in_rule: fne::run::BurnInRule::Fixed,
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

/// A wrong law is rejected when its chi^2 fails [`accepted`], or exceeds the exact law's by
/// more than 25 (a likelihood ratio of e^-12.5: 5 sigma for one parameter, here the number of
/// forces).
fn rejected_against(chi2_wrong: f64, chi2_exact: f64, used: usize) -> bool {
    !accepted(chi2_wrong, used) || chi2_wrong - chi2_exact > 25.0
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
    // the simplex's forces are exchangeable: the class is checked symmetric
    let k = r.symmetry.as_ref().expect("one force stands for the class");
    println!("symmetry check: {k:?}");
    assert!(r.from_symmetry && k.passed && k.forces[0] != k.forces[1]);
    let (z, chi2, used) = compare(c, n, total);
    println!("exact law: max |z| = {z:.2}, correlated chi2 = {chi2:.1} over {used} bins");
    assert!(z < 5.0 && accepted(chi2, used));
    for wrong in [n - 1, n + 1] {
        let (zw, chi2w, _) = compare(c, wrong, total);
        println!("wrong law n = {wrong}: max |z| = {zw:.2}, chi2 = {chi2w:.1}");
        assert!(
            rejected_against(chi2w, chi2, used),
            "the law for {wrong} forces was not rejected"
        );
    }
}

#[test]
fn simplex_of_ten_forces_down_to_1e_40() {
    check_simplex(10, 2000);
}

#[test]
fn simplex_of_hundred_forces_down_to_1e_40() {
    check_simplex(100, 6000);
}

/// One force standing for a class is checked against a second member in the free window: the
/// bonds of one direction of a lattice pass, the contacts of a disordered packing (class
/// 'all') fail and the summary's note says so.
#[test]
fn one_force_stands_for_a_class_only_where_the_class_is_symmetric() {
    let run = |path: &str, class: &str| {
        let packing = fne::geometry::Packing::load(std::path::Path::new(path)).unwrap();
        let net = ForceNetwork::from_packing(&packing).unwrap();
        let s = TailSettings {
            class: class.into(),
            ..settings(1e-2, 1000, 5)
        };
        tail(net, &s).unwrap()
    };
    let lattice = run("geometries/hexagonal-16x16.json", "bond0");
    let k = lattice.symmetry.clone().expect("checked");
    println!("hex 16x16 bond0: {k:?}");
    assert!(k.passed, "a lattice's bond class must pass: {k:?}");
    let jammed = run("geometries/jammed-256.json", "all");
    let k = jammed.symmetry.clone().expect("checked");
    println!("jammed-256 all: {k:?}");
    assert!(
        !k.passed,
        "a disordered packing's contacts are not equivalent: {k:?}"
    );
    let s = TailSettings {
        class: "all".into(),
        ..settings(1e-2, 1000, 5)
    };
    let summary = fne::studies::tail::summary(
        std::path::Path::new("j.json"),
        serde_json::Value::Null,
        &s,
        &jammed,
    );
    assert!(summary.note.contains("failed"), "{}", summary.note);
}

#[test]
fn three_disk_interparticle_law_to_its_end_point() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/snooker-3.json");
    let p = fne::geometry::Packing::load(&path).unwrap();
    let net = ForceNetwork::from_packing(&p).unwrap();
    let s = TailSettings {
        class: "interparticle".into(),
        ..settings(1e-10, 2000, 5)
    };
    let r = tail(net, &s).unwrap();
    let c = &r.curves[0];
    let s3 = 3f64.sqrt();
    // the LP's optimum to its tolerance, raised to the largest sample
    assert!((c.f_max - s3).abs() < 1e-7, "f_max = {}", c.f_max);
    let last = c.bins.iter().rfind(|b| b.counts >= 20).unwrap();
    println!(
        "{} windows, reached {}, end point {}, deepest bin f in [{:.3e}, {:.3e}] (sqrt 3 - f = \
         {:.2e}), ln P = {:.2}",
        c.windows.len(),
        c.reached,
        c.end_point,
        last.f_lo,
        last.f_hi,
        s3 - last.f_hi,
        last.ln_p
    );
    assert!(
        s3 - last.f_lo < 1e-8,
        "the windows stopped short of the end point"
    );
    let ln_mean = r.mean_force.ln();
    // the exact law averaged over a bin: linear, so its value at the centre
    let law = |lo: f64, hi: f64| (2.0 / 3.0 * (s3 - 0.5 * (lo + hi))).ln() + ln_mean;
    // wrong: the Boltzmann law for one more force, 2/sqrt 3 (1 - f/sqrt 3)^2 ... bin-averaged
    let wrong = |lo: f64, hi: f64| {
        let (u, v) = (1.0 - lo / s3, 1.0 - hi / s3);
        ((u.powi(3) - v.powi(3)) / (hi - lo)).ln() + ln_mean
    };
    let (chi2, used) = c.chi2_against(law, 20);
    let (chi2w, _) = c.chi2_against(wrong, 20);
    println!("exact law: chi2 = {chi2:.1} over {used} bins; (1 - f/X)^2: chi2 = {chi2w:.1}");
    assert!(accepted(chi2, used));
    assert!(rejected_against(chi2w, chi2, used));
}

#[test]
fn direct_histogram_and_stitched_curve_agree() {
    let (n, total) = (10, 2.5);
    let s = settings(1e-12, 4000, 11);
    let r = tail(ForceNetwork::stress_only(n, total).unwrap(), &s).unwrap();
    let c = &r.curves[0];
    let bins: Vec<(f64, f64)> = c.bins.iter().map(|b| (b.f_lo, b.f_hi)).collect();
    let direct_of = |m: usize| {
        fne::studies::tail::direct_ln_p(
            ForceNetwork::stress_only(m, total).unwrap(),
            c.force.min(m - 1),
            &bins,
            &SampleSettings {
                burn_in_rule: fne::run::BurnInRule::Fixed,
                samples_per_chain: 50_000,
                chains: 4,
                seed: 12,
                ..Default::default()
            },
        )
        .unwrap()
    };
    // max |z| of single bins, and chi^2 with the stitched bins' covariance (they share the
    // offsets below them) plus the direct histogram's own variances
    let z_of = |d: &[(f64, f64, u64)]| -> (f64, f64, usize) {
        let used: Vec<usize> = (0..c.bins.len())
            .filter(|&i| d[i].2 >= 100 && c.bins[i].window > 0 && c.bins[i].counts >= 20)
            .collect();
        let m = used.len();
        let res = nalgebra::DVector::from_fn(m, |k, _| {
            let (b, dl) = (&c.bins[used[k]], d[used[k]].0);
            b.ln_p - r.mean_force.ln() - dl
        });
        let cov = nalgebra::DMatrix::from_fn(m, m, |g, h| {
            let e = if g == h { d[used[g]].1.powi(2) } else { 0.0 };
            c.bin_covariance(used[g], used[h]) + e
        });
        let mut worst = 0.0f64;
        for k in 0..m {
            let (b, (l, e, cnt)) = (&c.bins[used[k]], d[used[k]]);
            let z = res[k] / cov[(k, k)].sqrt();
            worst = worst.max(z.abs());
            let ex = simplex_ln_p(n, total, b.f_lo, b.f_hi) - (total / n as f64).ln();
            println!(
                "  x {:.3} w {} stitched {:.4} ± {:.4}, direct {l:.4} ± {e:.4} ({cnt}), exact \
                 {ex:.4}, z {z:.2}",
                b.x,
                b.window,
                b.ln_p - r.mean_force.ln(),
                b.ln_p_se,
            );
        }
        let chi2 = (res.transpose() * cov.cholesky().unwrap().solve(&res))[(0, 0)];
        (worst, chi2, m)
    };
    let (z, chi2, used) = z_of(&direct_of(n));
    println!("direct histogram (n = {n}): {used} tail bins, max |z| = {z:.2}, chi2 = {chi2:.1}");
    assert!(used >= 10, "only {used} bins to compare");
    assert!(z < 5.0 && accepted(chi2, used));
    // the wrong reference: the direct histogram of 30 % more forces
    let (zw, chi2w, usedw) = z_of(&direct_of(n + 3));
    println!(
        "direct histogram of n = {}: max |z| = {zw:.2}, chi2 = {chi2w:.1}",
        n + 3
    );
    assert!(
        zw > 5.0 || rejected_against(chi2w, chi2, usedw),
        "another ensemble was not rejected"
    );
}

/// ln P and its reported error at the x where the exact law has ln P = `target`, by linear
/// interpolation between the bin centres around it, and the error of that interpolation from
/// the chains' lineages (None without them).
fn at_depth(
    c: &TailCurve,
    n: usize,
    total: f64,
    target: f64,
) -> Option<(f64, f64, f64, Option<f64>)> {
    let bins: Vec<usize> = (0..c.bins.len())
        .filter(|&i| c.bins[i].counts >= 20)
        .collect();
    for w in bins.windows(2) {
        let (a, b) = (&c.bins[w[0]], &c.bins[w[1]]);
        let (ea, eb) = (
            simplex_ln_p(n, total, a.f_lo, a.f_hi),
            simplex_ln_p(n, total, b.f_lo, b.f_hi),
        );
        if ea >= target && eb < target {
            let t = (ea - target) / (ea - eb);
            let dev = (a.ln_p - ea) * (1.0 - t) + (b.ln_p - eb) * t;
            let se = a.ln_p_se * (1.0 - t) + b.ln_p_se * t;
            let mut g = vec![0.0; c.bins.len()];
            (g[w[0]], g[w[1]]) = (1.0 - t, t);
            return Some((dev, se, a.x, c.lineage_se(&g)));
        }
    }
    None
}

#[test]
#[ignore = "slow: 10 seeds of n = 10 and of n = 100 (6000 samples per chain), several CPU minutes"]
fn reported_errors_match_the_spread_over_seeds() {
    let total = 2.5;
    let targets = [(1e-20f64).ln(), (1e-40f64).ln()];
    for (n, samples) in [(10, 2000), (100, 6000)] {
        let mut devs = vec![Vec::new(); targets.len()];
        let mut ses = vec![Vec::new(); targets.len()];
        let mut lineage_ses = vec![Vec::new(); targets.len()];
        for seed in 0..10 {
            let r = tail(
                ForceNetwork::stress_only(n, total).unwrap(),
                &settings(1e-42, samples, 100 + seed),
            )
            .unwrap();
            for (t, &target) in targets.iter().enumerate() {
                let (d, e, _, l) = at_depth(&r.curves[0], n, total, target).unwrap();
                devs[t].push(d);
                ses[t].push(e);
                lineage_ses[t].extend(l);
            }
        }
        for (t, &target) in targets.iter().enumerate() {
            let m = devs[t].len() as f64;
            let spread = (devs[t].iter().map(|d| d * d).sum::<f64>() / m).sqrt();
            let reported = (ses[t].iter().map(|e| e * e).sum::<f64>() / m).sqrt();
            let k = lineage_ses[t].len();
            let lineage = (lineage_ses[t].iter().map(|e| e * e).sum::<f64>() / k as f64).sqrt();
            println!(
                "n = {n}, ln P = {target:.1}: rms deviation from the exact law {spread:.3}, rms \
                 reported error {reported:.3}, ratio {:.2}; rms error from the lineages \
                 {lineage:.3} ({:.2}, {k} seeds with lineages apart)",
                spread / reported,
                spread / lineage
            );
            assert!(
                spread / reported < 1.5 && reported / spread < 1.5,
                "n = {n}: spread {spread:.3} against reported {reported:.3}"
            );
        }
    }
}

#[test]
#[ignore = "slow: 12 seeds of hex 16x16 down to 1e-40, ~100 CPU s"]
fn alpha_errors_match_the_spread_over_seeds() {
    let file = fne::geometry::generate::hexagonal(16, 16, 0.0, 1.0).unwrap();
    let p = fne::geometry::Packing::from_file(file, std::path::Path::new("hex16")).unwrap();
    let net = ForceNetwork::from_packing(&p).unwrap();
    let mut fits = Vec::new();
    for seed in 1..=12 {
        let s = TailSettings {
            class: "bond0".into(),
            down_to: 1e-40,
            sample: SampleSettings {
                seed,
                ..TailSettings::default().sample
            },
            ..TailSettings::default()
        };
        fits.push(
            tail(net.clone(), &s).unwrap().curves[0]
                .fit
                .clone()
                .unwrap(),
        );
    }
    let m = fits.len() as f64;
    let mean = fits.iter().map(|f| f.alpha).sum::<f64>() / m;
    let spread = (fits.iter().map(|f| (f.alpha - mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    let rms = |e: &dyn Fn(&fne::studies::tail::TailFit) -> f64| {
        (fits.iter().map(|f| e(f).powi(2)).sum::<f64>() / m).sqrt()
    };
    // the default reports the lineage errors
    for f in &fits {
        assert_eq!(f.errors, TailErrors::Lineages, "a lineage broke");
        assert_eq!(Some(f.alpha_se), f.alpha_se_lineages);
        assert_eq!(Some(f.c_se), f.c_se_lineages);
    }
    let reported = rms(&|f| f.alpha_se);
    let full = rms(&|f| f.alpha_se_full_cov.unwrap());
    let model = rms(&|f| f.alpha_se_model);
    let c_mean = fits.iter().map(|f| f.c).sum::<f64>() / m;
    let c_spread = (fits.iter().map(|f| (f.c - c_mean).powi(2)).sum::<f64>() / (m - 1.0)).sqrt();
    let c_reported = rms(&|f| f.c_se);
    println!(
        "hex 16x16, 12 seeds: alpha = {mean:.4}, spread {spread:.4}; rms alpha_se (lineages) \
         {reported:.4} (ratio {:.2}), alpha_se_full_cov {full:.4} ({:.2}), alpha_se_model \
         {model:.4} ({:.2}); c = {c_mean:.4}, spread {c_spread:.4}, rms c_se {c_reported:.4} \
         ({:.2})",
        spread / reported,
        spread / full,
        spread / model,
        c_spread / c_reported
    );
    for (name, e) in [("alpha_se", reported), ("alpha_se_full_cov", full)] {
        assert!(
            spread / e < 1.5 && e / spread < 1.5,
            "spread {spread:.4} against {name} {e:.4}"
        );
    }
}

fn fne_cmd(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_fne"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn scratch(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("fne-tail-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn bad_input_exits_2_without_output() {
    let gen = scratch("fcc");
    std::fs::create_dir_all(&gen).unwrap();
    let fcc = gen.join("fcc.json");
    let o = fne_cmd(&[
        "generate",
        "fcc",
        "--n",
        "2",
        "--out",
        fcc.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fcc = fcc.to_str().unwrap().to_string();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["geometries/snooker-6.json", "--down-to", "0"],
            "down_to",
        ),
        (
            vec!["geometries/snooker-6.json", "--down-to", "1"],
            "down_to",
        ),
        (
            vec!["geometries/snooker-6.json", "--down-to", "2e3"],
            "down_to",
        ),
        (vec!["geometries/snooker-6.json", "--class", ""], "class"),
        (vec!["geometries/snooker-6.json", "--class", "nope"], "nope"),
        (vec![&fcc, "--anisotropy", "0.25"], "anisotropy"),
        (
            vec!["geometries/snooker-6.json", "--lineages", "maybe"],
            "lineages",
        ),
    ];
    for (k, (args, word)) in cases.into_iter().enumerate() {
        let out = scratch(&format!("bad{k}"));
        let mut a = vec!["tail"];
        a.extend(args.iter().copied());
        a.extend(["--out", out.to_str().unwrap(), "--quiet"]);
        let o = fne_cmd(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert!(
            err.contains(word),
            "{a:?}: the message does not name '{word}': {err}"
        );
        assert!(!out.exists(), "{a:?} left output behind");
    }
}

#[test]
fn cli_writes_the_tail_and_plots_it() {
    let out = scratch("cli");
    let o = fne_cmd(&[
        "tail",
        "geometries/snooker-6.json",
        "--class",
        "typeI",
        "--down-to",
        "1e-8",
        "--samples",
        "500",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!("{}", String::from_utf8_lossy(&o.stdout));
    let csv = std::fs::read_to_string(out.join("tail.csv")).unwrap();
    assert!(csv.starts_with("force,window,f_lo,f_hi,f_over_mean,ln_p,ln_p_se"));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["class"], "typeI");
    assert_eq!(
        json["settings"]["lineages"], true,
        "lineages are the default"
    );
    assert!(json["forces"][0]["depth_log10_p"].as_f64().unwrap() <= -8.0);
    let svg = out.join("tail.svg");
    let o = fne_cmd(&[
        "plot",
        "tail",
        out.to_str().unwrap(),
        "--out",
        svg.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("<svg"));
}

#[test]
fn lineages_can_be_switched_off_and_on_explicitly() {
    for (flag, want) in [
        (vec!["--lineages", "off"], false),
        (vec!["--lineages"], true),
        (vec!["--lineages", "on"], true),
    ] {
        let out = scratch(&format!("lineages-{}", flag.join("-")));
        let mut a = vec![
            "tail",
            "geometries/snooker-6.json",
            "--class",
            "typeI",
            "--down-to",
            "1e-3",
            "--samples",
            "200",
            "--quiet",
        ];
        a.extend(flag.iter().copied());
        a.extend(["--out", out.to_str().unwrap()]);
        let o = fne_cmd(&a);
        assert!(
            o.status.success(),
            "{a:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(json["settings"]["lineages"], want, "{a:?}");
    }
}

#[test]
fn fits_of_summaries_without_the_errors_field_read_as_before() {
    let dir = scratch("old-summary");
    std::fs::create_dir_all(&dir).unwrap();
    let fit = |extra: &str| {
        format!(
            r#"{{"forces": [{{"force": 0, "fit": {{"alpha": 2.02, "alpha_se": 0.0059, {extra}
            "c": 0.45, "x_min": 5.0, "x_max": 14.8}}}}, {{"force": 1, "fit": null}}]}}"#
        )
    };
    let old = dir.join("old.json");
    std::fs::write(&old, fit("")).unwrap();
    let new = dir.join("new.json");
    std::fs::write(&new, fit(r#""errors": "lineages","#)).unwrap();
    let o = fne::studies::tail::read_tail_fits(&old).unwrap();
    let n = fne::studies::tail::read_tail_fits(&new).unwrap();
    assert_eq!(o.len(), 1);
    assert_eq!(
        (o[0].alpha, o[0].alpha_se, o[0].errors.as_deref()),
        (2.02, Some(0.0059), None)
    );
    assert_eq!(n[0].errors.as_deref(), Some("lineages"));
    assert_eq!(
        (n[0].alpha, n[0].c, n[0].x_max),
        (o[0].alpha, o[0].c, o[0].x_max)
    );
}
