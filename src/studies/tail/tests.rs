use super::ladder::slope_for_tests;
use super::*;
use crate::constraints::ForceNetwork;
use crate::error::FneError;

#[test]
fn the_truncated_exponential_slope_inverts_its_mean() {
    for &(s, len) in &[(0.5f64, 1.0f64), (3.0, 2.0), (40.0, 0.3), (1e-3, 1.0)] {
        let mean = 1.0 / s - len / (s * len).exp_m1();
        let got = slope_for_tests(mean, len);
        assert!((got - s).abs() < 1e-6 * s, "s = {s}: got {got}");
    }
    assert_eq!(
        slope_for_tests(0.6, 1.0),
        0.0,
        "a rising density has no slope"
    );
}

#[test]
fn bad_settings_name_the_field() {
    let ok = TailSettings::default();
    assert!(ok.validate().is_ok());
    for (s, field) in [
        (
            TailSettings {
                down_to: 0.0,
                ..ok.clone()
            },
            "down_to",
        ),
        (
            TailSettings {
                down_to: 1.5,
                ..ok.clone()
            },
            "down_to",
        ),
        (
            TailSettings {
                down_to: f64::NAN,
                ..ok.clone()
            },
            "down_to",
        ),
        (
            TailSettings {
                class: String::new(),
                ..ok.clone()
            },
            "class",
        ),
        (
            TailSettings {
                forces: 0,
                ..ok.clone()
            },
            "forces",
        ),
        (
            TailSettings {
                drop: -1.0,
                ..ok.clone()
            },
            "drop",
        ),
        (
            TailSettings {
                shared_fraction: 1.0,
                ..ok.clone()
            },
            "shared_fraction",
        ),
        (
            TailSettings {
                fit_p_min: Some(0.5),
                ..ok.clone()
            },
            "fit_p_min",
        ),
    ] {
        match s.validate() {
            Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: {other:?}"),
        }
    }
}

#[test]
fn an_unknown_class_is_a_setting_error() {
    let net = ForceNetwork::stress_only(5, 1.0).unwrap();
    let s = TailSettings {
        class: "nope".into(),
        ..TailSettings::default()
    };
    match tail(net, &s) {
        Err(FneError::Setting { name, problem }) => {
            assert_eq!(name, "class");
            assert!(problem.contains("nope"), "{problem}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_full_covariance_reproduces_each_bins_error_and_adds_correlations() {
    let s = TailSettings {
        down_to: 1e-12,
        sample: crate::run::SampleSettings {
            samples_per_chain: 400,
            chains: 2,
            seed: 7,
            burn_in_sweeps: 20,
            burn_in_rule: crate::run::BurnInRule::Fixed,
            ..Default::default()
        },
        ..TailSettings::default()
    };
    let r = tail(ForceNetwork::stress_only(10, 2.5).unwrap(), &s).unwrap();
    let c = &r.curves[0];
    assert!(c.windows.len() > 3, "{} windows", c.windows.len());
    // a unit weight on bin i: its ln_p_se (the same per-window pieces summed)
    for i in 0..c.bins.len() {
        let mut g = vec![0.0; c.bins.len()];
        g[i] = 1.0;
        let se = c.linear_se(&g).unwrap();
        let want = c.bins[i].ln_p_se;
        assert!(
            (se - want).abs() <= 1e-9 * want,
            "bin {i}: {se} against {want}"
        );
    }
    // the difference of two bins of one window carries no offset: its variance is that of
    // the window's two ln fractions alone (the model of the fit gives the sum of both bins'
    // variances less twice their shared one, which counts the window's stitch as shared)
    let w = c.windows.len() / 2;
    let own: Vec<usize> = (0..c.bins.len())
        .filter(|&i| c.bins[i].window == w)
        .collect();
    let (i, j) = (own[0], own[own.len() - 1]);
    let t = &c.window_terms[w];
    let range = |k: usize| t.own.iter().find(|(b, _)| *b == k).unwrap().1[0].0.clone();
    let hist = crate::studies::scan::histogram::WindowHistogram {
        first_bin: 0,
        counts: t.counts.clone(),
        batch_counts: t.batch_counts.clone(),
    };
    let want = crate::studies::scan::histogram::combination_variance(
        &hist,
        &[(range(i), 1.0), (range(j), -1.0)],
    );
    let mut g = vec![0.0; c.bins.len()];
    g[i] = 1.0;
    g[j] = -1.0;
    let got = c.linear_se(&g).unwrap().powi(2);
    assert!((got - want).abs() <= 1e-9 * want, "{got} against {want}");
    let model = c.bin_covariance(i, i) + c.bin_covariance(j, j) - 2.0 * c.bin_covariance(i, j);
    assert!(
        (model - want).abs() > 1e-3 * want,
        "the model's {model} is {want}"
    );
    assert_eq!(c.linear_se(&g[1..]), None, "a weight per bin");
}

#[test]
fn with_lineages_every_chain_descends_from_its_own_chain_of_window_0() {
    let mut s = TailSettings {
        down_to: 1e-12,
        lineages: true,
        sample: crate::run::SampleSettings {
            samples_per_chain: 400,
            chains: 3,
            seed: 7,
            burn_in_sweeps: 20,
            burn_in_rule: crate::run::BurnInRule::Fixed,
            ..Default::default()
        },
        ..TailSettings::default()
    };
    let r = tail(ForceNetwork::stress_only(10, 2.5).unwrap(), &s).unwrap();
    let c = &r.curves[0];
    assert!(c.windows.len() > 3, "{} windows", c.windows.len());
    for t in &c.window_terms {
        assert_eq!(t.roots, vec![0, 1, 2]);
    }
    let f = c.fit.as_ref().unwrap();
    assert!(f.alpha_se_lineages.is_some());
    // the reported errors are the lineages'
    assert_eq!(f.errors, super::TailErrors::Lineages);
    assert_eq!(
        (Some(f.alpha_se), Some(f.c_se)),
        (f.alpha_se_lineages, f.c_se_lineages)
    );
    assert_ne!(f.alpha_se, f.alpha_se_model);
    // a bin of window 0: the spread of its ln fraction over the three chains, by hand
    let t = &c.window_terms[0];
    let (i, terms) = &t.own[3];
    let r0 = terms[0].0.clone();
    let n = t.counts.iter().sum::<u64>() as f64;
    let p = t.counts[r0.clone()].iter().sum::<u64>() as f64 / n;
    let dev: Vec<f64> = t
        .batch_counts
        .chunks(t.batches_per_chain)
        .map(|ch| {
            let (inside, all): (u64, u64) = ch.iter().fold((0, 0), |(a, b), bc| {
                (
                    a + bc[r0.clone()].iter().sum::<u64>(),
                    b + bc.iter().sum::<u64>(),
                )
            });
            all as f64 / n * (inside as f64 / all as f64 / p - 1.0)
        })
        .collect();
    let want = (1.5 * dev.iter().map(|d| d * d).sum::<f64>()).sqrt();
    let mut g = vec![0.0; c.bins.len()];
    g[*i] = 1.0;
    let got = c.lineage_se(&g).unwrap();
    assert!((got - want).abs() <= 1e-9 * want, "{got} against {want}");
    // without lineages the starts are pooled over chains and the lineages merge
    s.lineages = false;
    let r = tail(ForceNetwork::stress_only(10, 2.5).unwrap(), &s).unwrap();
    let merged = r.curves[0]
        .window_terms
        .iter()
        .any(|t| t.roots != vec![0, 1, 2]);
    let f = r.curves[0].fit.as_ref().unwrap();
    assert!(
        merged,
        "the pooled starts kept the lineages apart at this seed"
    );
    assert_eq!(f.alpha_se_lineages, None);
    // and the fit model's errors are reported
    assert_eq!(f.errors, super::TailErrors::FitModel);
    assert_eq!((f.alpha_se, f.c_se), (f.alpha_se_model, f.c_se_model));
}
