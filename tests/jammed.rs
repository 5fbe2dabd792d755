//! `fne generate jammed`: the soft forces of the FIRE minimum are a repulsive member of the
//! force network ensemble (balance to 1e-9 relative, stress rows met), the ensemble dimension
//! is n_forces − rank with the rank of a rigid periodic network (2N' − 2 + stress rows), the
//! pipeline samples it, and the generator is deterministic by seed.

mod common;

use fne::constraints::ForceNetwork;
use fne::error::FneError;
use fne::geometry::generate::jammed::{
    self, Density, JammedPacking, JammedSettings, RadiusLaw, StressChoice,
};
use fne::geometry::ContactKind;
use fne::run::{self, SampleSettings};
use std::process::Command;

use common::{
    assert_soft_forces_balance, balance_residual, contact_counts, jammed_via_json as load,
    stress_residual,
};

fn generate(n: usize, seed: u64) -> JammedPacking {
    let mut s = JammedSettings::new(n);
    s.seed = seed;
    jammed::jammed(&s).expect("jammed packing")
}

#[test]
fn soft_forces_are_a_balanced_member_and_the_ensemble_has_positive_dimension() {
    for (n, seed) in [(64, 1), (64, 2), (256, 1), (256, 2)] {
        let j = generate(n, seed);
        let p = load(&j);
        let r = &j.report;
        assert_eq!(p.contacts.len(), r.contacts);
        assert_eq!(j.forces.len(), r.contacts);

        // Rattlers keep their place without contacts; everyone else has >= 3 contacts.
        let z = contact_counts(&p);
        assert!(z.iter().all(|&k| k == 0 || k >= 3), "n {n} seed {seed}");
        let rattlers = z.iter().filter(|&&k| k == 0).count();
        assert_eq!(rattlers, r.rattlers);
        let live = n - rattlers;
        assert!((r.z - 2.0 * r.contacts as f64 / live as f64).abs() < 1e-12);
        // More contacts than the isostatic count plus the three stress rows.
        assert!(
            r.contacts > 2 * live - 2 + 3,
            "n {n} seed {seed}: not hyperstatic"
        );
        assert!(r.excess_z > 0.0);

        // Labels follow the radii.
        for c in &p.contacts {
            let ContactKind::Interparticle { i, j: k } = c.kind else {
                panic!("wall contact")
            };
            let want = jammed::bidisperse_label(p.radii[i], p.radii[k]);
            assert_eq!(c.label.as_deref(), Some(want));
        }

        // (a) the soft forces balance every disk and meet the stress target.
        let net = ForceNetwork::from_packing(&p).unwrap();
        // (a wrong variant is caught: the largest force dropped)
        assert_soft_forces_balance(&net, &j.forces, &format!("n {n} seed {seed}"));

        // (b) the pipeline's dimension: n_forces − rank, rank of a rigid periodic network.
        let settings = SampleSettings {
            samples_per_chain: 200,
            chains: 2,
            seed: 5,
            burn_in_sweeps: 20,
            burn_in_rule: fne::run::BurnInRule::Fixed,
            n_batches: 10,
            ..Default::default()
        };
        let (setup, _, res) = run::sample(net, &settings).expect("sample");
        let ns = &setup.nullspace;
        assert_eq!(ns.n_forces, r.contacts);
        assert_eq!(ns.balance_rank, 2 * live - 2, "n {n} seed {seed}");
        assert_eq!(ns.rank, ns.balance_rank + 3);
        assert_eq!(ns.dimension, ns.n_forces - ns.rank);
        assert!(ns.dimension > 0);
        assert!(setup.implicit_zeros.is_empty());
        assert!(setup.interior.margin_relative > 0.0);

        // (c) sampling stays repulsive and on the constraints.
        assert!(res.min_force_seen_relative >= -1e-12);
        assert!(res.final_residual < 1e-9, "{:e}", res.final_residual);
        assert!(res.chains.iter().all(|c| c.moves > 0));
        let names: Vec<&str> = res.classes.iter().map(|c| c.name.as_str()).collect();
        for want in ["small-small", "small-large", "large-large"] {
            assert!(names.contains(&want), "{names:?}");
        }
    }
}

#[test]
fn isotropic_and_pressure_targets() {
    let mut s = JammedSettings::new(64);
    s.stress = StressChoice::Isotropic;
    let j = jammed::jammed(&s).unwrap();
    let net = ForceNetwork::from_packing(&load(&j)).unwrap();
    assert_eq!(net.scale_rhs, vec![1.0, 0.0, 0.0]);
    // Balanced, but the soft forces miss the isotropic rows by their own anisotropy/shear.
    assert!(balance_residual(&net, &j.forces) < 1e-9);
    let miss = stress_residual(&net, &j.forces);
    // Row values at pressure 1: anisotropy row = a p, shear row = σxy / p.
    let own = j.report.anisotropy.abs().max(j.report.shear.abs());
    assert!(
        miss > 1e-6 && (miss - own).abs() < 1e-9,
        "{miss:e} vs {own:e}"
    );

    s.stress = StressChoice::Pressure;
    let j = jammed::jammed(&s).unwrap();
    let net = ForceNetwork::from_packing(&load(&j)).unwrap();
    assert_eq!(net.scale_rhs, vec![1.0]);
    assert!(stress_residual(&net, &j.forces) < 1e-9);
}

#[test]
fn continuous_laws_have_the_requested_polydispersity() {
    for law in ["uniform:0.2", "lognormal:0.3"] {
        let mut s = JammedSettings::new(256);
        s.radii = RadiusLaw::parse(law).unwrap();
        s.seed = 3;
        let j = jammed::jammed(&s).unwrap();
        let p = load(&j);
        let n = p.n_particles() as f64;
        let mean = p.radii.iter().sum::<f64>() / n;
        let sd = (p.radii.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let want = if law.starts_with("uniform") { 0.2 } else { 0.3 };
        // Standard error of a sample CV of 256 draws is about want / sqrt(2 * 256) < 0.015.
        assert!((sd / mean - want).abs() < 0.05, "{law}: cv {}", sd / mean);
        assert!((mean - 0.5).abs() < 0.05, "{law}: mean {mean}");
        if law.starts_with("uniform") {
            let half = 0.5 * 3f64.sqrt() * 0.2;
            assert!(p.radii.iter().all(|r| (r - 0.5).abs() <= half));
        }
        assert!(p.contacts.iter().all(|c| c.label.is_none()));
        let net = ForceNetwork::from_packing(&p).unwrap();
        assert!(balance_residual(&net, &j.forces) < 1e-9, "{law}");
        assert!(stress_residual(&net, &j.forces) < 1e-9, "{law}");
        let z = contact_counts(&p);
        assert!(z.iter().all(|&k| k == 0 || k >= 3));
    }
}

/// The jamming search can end in a coarse minimum that is still relaxing: compressed by dphi
/// and fully minimised it unjams. Those seeds (they failed with "is not jammed" before the
/// search was repeated) now give jammed packings whose soft forces balance.
#[test]
fn a_search_that_ends_in_a_relaxing_state_is_repeated() {
    for (law, seed) in [("lognormal:0.2", 13), ("uniform:0.3", 3)] {
        let mut s = JammedSettings::new(256);
        s.radii = RadiusLaw::parse(law).unwrap();
        s.seed = seed;
        let j = jammed::jammed(&s).unwrap_or_else(|e| panic!("{law} seed {seed}: {e}"));
        let p = load(&j);
        let net = ForceNetwork::from_packing(&p).unwrap();
        assert!(balance_residual(&net, &j.forces) < 1e-9, "{law}");
        assert!(j.forces.iter().all(|&f| f > 0.0));
    }
}

#[test]
fn fixed_phi_and_unjammed_phi() {
    let mut s = JammedSettings::new(64);
    s.density = Density::Phi(0.88);
    let j = jammed::jammed(&s).unwrap();
    assert!((j.report.phi - 0.88).abs() < 1e-12);
    assert!(j.report.phi_jamming.is_none());
    assert_eq!(j.report.minimisations, 1);
    s.density = Density::Phi(0.70);
    let e = jammed::jammed(&s).unwrap_err();
    assert!(
        matches!(&e, FneError::Setting { name, .. } if name == "phi")
            && e.to_string().contains("not jammed"),
        "{e}"
    );
}

#[test]
fn bad_settings_are_rejected() {
    for law in [
        "gaussian:0.2",
        "uniform",
        "uniform:0.6",
        "lognormal:-1",
        "bidisperse:0.5",
        "uniform:x",
    ] {
        assert!(
            matches!(RadiusLaw::parse(law), Err(FneError::Setting { .. })),
            "{law}"
        );
    }
    for (n, density) in [
        (8, Density::AboveJamming(0.01)),
        (64, Density::Phi(1.2)),
        (64, Density::Phi(f64::NAN)),
        (64, Density::AboveJamming(0.0)),
    ] {
        let mut s = JammedSettings::new(n);
        s.density = density;
        assert!(matches!(jammed::jammed(&s), Err(FneError::Setting { .. })));
    }
}

fn fne() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fne"))
}

#[test]
fn cli_is_deterministic_by_seed_and_writes_forces() {
    let d = common::scratch_dir("det");
    let run = |seed: &str, out: &str, extra: &[&str]| {
        let st = fne()
            .args([
                "generate", "jammed", "--n", "64", "--seed", seed, "--quiet", "--out",
            ])
            .arg(d.join(out))
            .args(extra)
            .status()
            .unwrap();
        assert!(st.success());
        std::fs::read(d.join(out)).unwrap()
    };
    let forces = d.join("forces.csv");
    let a = run("3", "a.json", &["--forces-out", forces.to_str().unwrap()]);
    let b = run("3", "b.json", &[]);
    let c = run("4", "c.json", &[]);
    assert_eq!(a, b, "same seed, different bytes");
    assert_ne!(a, c, "different seeds, same file");
    // The forces file matches the library's soft forces and plots.
    let mut s = JammedSettings::new(64);
    s.seed = 3;
    let j = jammed::jammed(&s).unwrap();
    assert_eq!(
        a,
        (serde_json::to_string_pretty(&j.file).unwrap()).into_bytes()
    );
    let text = std::fs::read_to_string(&forces).unwrap();
    let f: Vec<f64> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert_eq!(f, j.forces);
    let st = fne()
        .args(["plot", "network", "--quiet"])
        .arg(d.join("a.json"))
        .arg("--forces")
        .arg(&forces)
        .arg("--out")
        .arg(d.join("net.svg"))
        .status()
        .unwrap();
    assert!(st.success());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn cli_bad_input_fails_cleanly_without_output() {
    let d = common::scratch_dir("bad");
    for args in [
        vec!["--n", "64", "--radii", "gaussian:0.2"],
        vec!["--n", "4"],
        vec!["--n", "64", "--phi", "0.7"],
        vec!["--n", "64", "--phi", "0.85", "--dphi", "0.01"],
        vec!["--n", "64", "--stress", "sideways"],
    ] {
        let out = d.join("x.json");
        let o = fne()
            .args(["generate", "jammed"])
            .args(&args)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(!o.stderr.is_empty());
        assert!(!out.exists(), "{args:?} left a file");
        assert!(
            std::fs::read_dir(&d).unwrap().next().is_none(),
            "{args:?} left a temp file"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}
