//! `fne generate jammed --dim 3`: soft spheres in a periodic cubic box. The soft forces
//! balance every sphere and meet the six stress rows of the measured target, rattlers (fewer
//! than 4 contacts) are gone, the ensemble dimension is n_forces − (3N' − 3) − 6, the
//! pipeline samples it, the generator is deterministic by seed, and `--dim 2` is the old
//! generator byte for byte.

mod common;

use fne::constraints::ForceNetwork;
use fne::geometry::generate::jammed::{self, JammedPacking, JammedSettings, StressChoice};
use fne::run::{self, SampleSettings};
use std::process::Command;

use common::{
    assert_soft_forces_balance, balance_residual, contact_counts, jammed_via_json as load,
    stress_residual,
};

fn spheres(n: usize, seed: u64, stress: StressChoice) -> JammedPacking {
    let mut s = JammedSettings::new(n);
    s.dim = 3;
    s.seed = seed;
    s.stress = stress;
    jammed::jammed(&s).expect("3D jammed packing")
}

#[test]
fn soft_spheres_balance_meet_six_stress_rows_and_sample() {
    for seed in [1, 2] {
        let n = 128;
        let j = spheres(n, seed, StressChoice::Measured);
        let p = load(&j);
        let r = &j.report;
        assert_eq!((p.dimension, r.dim), (3, 3));
        let lbox = p.periodic_box.as_ref().expect("periodic");
        assert_eq!(lbox.len(), 3);
        assert!(lbox.iter().all(|&x| x == r.box_length));
        assert!((0.6..0.7).contains(&r.phi), "seed {seed}: phi {}", r.phi);
        let pj = r.phi_jamming.expect("jamming point");
        assert!((r.phi - pj - 0.01).abs() < 1e-12);
        assert_eq!(j.file.name, format!("jammed3d-128-bidisperse1.4-s{seed}"));

        // Rattlers keep their place without contacts; everyone else has >= d + 1 = 4.
        let z = contact_counts(&p);
        assert!(z.iter().all(|&k| k == 0 || k >= 4), "seed {seed}: {z:?}");
        let rattlers = z.iter().filter(|&&k| k == 0).count();
        assert_eq!(rattlers, r.rattlers);
        let live = n - rattlers;
        assert_eq!(p.contacts.len(), r.contacts);
        assert!((r.z - 2.0 * r.contacts as f64 / live as f64).abs() < 1e-12);
        assert!((r.excess_z - (r.z - 6.0 * (1.0 - 1.0 / live as f64))).abs() < 1e-12);
        assert!(
            r.contacts > 3 * live - 3 + 6,
            "seed {seed}: not hyperstatic"
        );

        // Six stress rows: the soft forces' tensor / p, trace 3.
        let net = ForceNetwork::from_packing(&p).unwrap();
        assert_eq!(net.scale_rhs, r.stress_tensor);
        assert_eq!(net.scale_rhs.len(), 6);
        let trace: f64 = net.scale_rhs[..3].iter().sum();
        assert!((trace - 3.0).abs() < 1e-12, "{trace}");
        assert!(net.scale_rhs[3..].iter().any(|&x| x != 0.0));

        // The soft forces balance every sphere and meet the stress rows.
        assert_soft_forces_balance(&net, &j.forces, &format!("seed {seed}"));

        // The pipeline: rank of a rigid periodic 3D network plus six stress rows.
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
        assert_eq!(ns.balance_rank, 3 * live - 3, "seed {seed}");
        assert_eq!(ns.rank, ns.balance_rank + 6);
        assert_eq!(ns.dimension, r.contacts - (3 * live - 3) - 6);
        assert!(ns.dimension > 0);
        assert!(setup.implicit_zeros.is_empty());
        assert!(setup.interior.margin_relative > 0.0);
        assert!(res.min_force_seen_relative >= -1e-12);
        assert!(res.final_residual < 1e-9, "{:e}", res.final_residual);
        assert!(res.chains.iter().all(|c| c.moves > 0));
    }
}

#[test]
fn pressure_and_isotropic_targets_in_3d() {
    let j = spheres(128, 1, StressChoice::Isotropic);
    let net = ForceNetwork::from_packing(&load(&j)).unwrap();
    assert_eq!(net.scale_rhs, vec![1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
    assert!(balance_residual(&net, &j.forces) < 1e-9);
    // The soft forces miss the isotropic tensor by their own deviation from it.
    let own = j
        .report
        .stress_tensor
        .iter()
        .zip(&net.scale_rhs)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    let miss = stress_residual(&net, &j.forces);
    assert!(
        miss > 1e-6 && (miss - own).abs() < 1e-9,
        "{miss:e} vs {own:e}"
    );

    let j = spheres(128, 1, StressChoice::Pressure);
    let net = ForceNetwork::from_packing(&load(&j)).unwrap();
    assert_eq!(net.scale_rhs, vec![1.0]);
    assert!(stress_residual(&net, &j.forces) < 1e-9);
}

fn fne() -> Command {
    Command::new(env!("CARGO_BIN_EXE_fne"))
}

#[test]
fn cli_3d_is_deterministic_and_dim_2_is_the_default() {
    let d = common::scratch_dir("j3d");
    let run = |args: &[&str], out: &str| {
        let st = fne()
            .args(["generate", "jammed", "--quiet"])
            .args(args)
            .arg("--out")
            .arg(d.join(out))
            .status()
            .unwrap();
        assert!(st.success(), "{args:?}");
        std::fs::read(d.join(out)).unwrap()
    };
    let a = run(&["--dim", "3", "--n", "128", "--seed", "3"], "a.json");
    let b = run(&["--dim", "3", "--n", "128", "--seed", "3"], "b.json");
    let c = run(&["--dim", "3", "--n", "128", "--seed", "4"], "c.json");
    assert_eq!(a, b, "same seed, different bytes");
    assert_ne!(a, c, "different seeds, same file");
    let mut s = JammedSettings::new(128);
    s.dim = 3;
    s.seed = 3;
    let j = jammed::jammed(&s).unwrap();
    assert_eq!(
        a,
        serde_json::to_string_pretty(&j.file).unwrap().into_bytes()
    );
    // --dim 2 is the default and the library's 2D generator.
    let two = run(&["--dim", "2", "--n", "64", "--seed", "3"], "two.json");
    let default = run(&["--n", "64", "--seed", "3"], "default.json");
    assert_eq!(two, default);
    let mut s = JammedSettings::new(64);
    s.seed = 3;
    let j2 = jammed::jammed(&s).unwrap();
    assert_eq!(j2.file.dimension, 2);
    assert_eq!(
        two,
        serde_json::to_string_pretty(&j2.file).unwrap().into_bytes()
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn cli_bad_dimension_fails_cleanly_naming_the_field() {
    let d = common::scratch_dir("j3dbad");
    for dim in ["4", "1", "x", "2.5"] {
        let out = d.join("x.json");
        let o = fne()
            .args(["generate", "jammed", "--n", "128", "--dim", dim, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "--dim {dim}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("dim"), "--dim {dim}: {err}");
        assert!(!out.exists(), "--dim {dim} left a file");
        assert!(std::fs::read_dir(&d).unwrap().next().is_none());
    }
    // Too few spheres for the box: refused with the field named.
    let o = fne()
        .args(["generate", "jammed", "--n", "16", "--dim", "3", "--out"])
        .arg(d.join("y.json"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("n") && err.contains("spheres"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}
