//! `--patch-radius` / `--patch-stride` / `--complement-radius` of `fne sample` and `fne tail`: the layout reaches the
//! patch route (the basis note counts the columns the library finds for that layout, and a
//! layout without self-stresses is refused by the route), `--resume` refuses another layout,
//! and the flags are refused without `--basis patches` or out of range (exit 2, no output).

mod common;
use fne::nullspace::patches::{patch_self_stresses, PatchSettings};
use std::path::Path;
use std::process::Output;

fn fne(args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_fne"))
        .args(args)
        .env("RAYON_NUM_THREADS", "1")
        .output()
        .expect("run fne")
}

fn text(p: &Path) -> String {
    p.to_str().expect("utf-8 scratch path").to_string()
}

/// The number of verified patch columns the library finds on jammed-256 with `s`.
fn columns(s: PatchSettings) -> usize {
    let net = common::shipped_network("jammed-256.json");
    patch_self_stresses(&net, &s, &Default::default())
        .unwrap()
        .columns
        .len()
}

#[test]
fn sample_uses_the_given_patch_layout() {
    let geom = text(&common::shipped("jammed-256.json"));
    let small = PatchSettings {
        radius: 7,
        stride: 3,
        ..Default::default()
    };
    let k = columns(small);
    assert_ne!(
        k,
        columns(PatchSettings::default()),
        "layouts not told apart"
    );
    let out = common::scratch_path("patch-flags-sample");
    let o = fne(&[
        "sample",
        &geom,
        "--basis",
        "patches",
        "--patch-radius",
        "7",
        "--patch-stride",
        "3",
        "--complement-radius",
        "0",
        "--chains",
        "1",
        "--samples",
        "20",
        "--burn-in",
        "10",
        "--quiet",
        "--out",
        &text(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let note = s["counts"]["basis_note"].as_str().unwrap();
    assert!(
        note.contains(&format!(": {k} verified patch self-stresses")),
        "{note}"
    );
    assert_eq!(s["settings"]["numerics"]["patches"]["radius"], 7);
    assert_eq!(s["settings"]["numerics"]["patches"]["stride"], 3);
    assert_eq!(s["settings"]["numerics"]["patches"]["complement_radius"], 0);
    // --resume compares the layout with the stored one
    let dir = text(&out);
    let other = fne(&["sample", "--resume", &dir, "--quiet", "--patch-radius", "8"]);
    let err = String::from_utf8_lossy(&other.stderr);
    assert_eq!(other.status.code(), Some(2), "{err}");
    assert!(
        err.contains("'patch-radius'") && err.contains(&dir),
        "{err}"
    );
    let other = fne(&[
        "sample",
        "--resume",
        &dir,
        "--quiet",
        "--complement-radius",
        "12",
    ]);
    let err = String::from_utf8_lossy(&other.stderr);
    assert_eq!(other.status.code(), Some(2), "{err}");
    assert!(err.contains("'complement-radius'"), "{err}");
    let same = fne(&[
        "sample",
        "--resume",
        &dir,
        "--quiet",
        "--patch-radius",
        "7",
        "--patch-stride",
        "3",
        "--complement-radius",
        "0",
    ]);
    assert!(
        same.status.success(),
        "{}",
        String::from_utf8_lossy(&same.stderr)
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn tail_uses_the_given_patch_layout() {
    let geom = text(&common::shipped("jammed-256.json"));
    // A ball of one hop (a particle and its neighbours' contacts with it) holds no
    // self-stress: the route refuses the layout, so the tail must have passed it on.
    let out = common::scratch_path("patch-flags-tail");
    let o = fne(&[
        "tail",
        &geom,
        "--basis",
        "patches",
        "--patch-radius",
        "1",
        "--samples",
        "20",
        "--max-windows",
        "1",
        "--quiet",
        "--out",
        &text(&out),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "radius 1 accepted");
    assert!(err.contains("holds a self-stress"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.join("summary.json").exists(), "partial output");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn patch_flags_need_the_patch_route_and_a_positive_value() {
    let geom = text(&common::shipped("jammed-256.json"));
    let cases: [(&[&str], &str); 5] = [
        (&["sample", "--patch-radius", "3"], "patch-radius"),
        (&["sample", "--complement-radius", "4"], "complement-radius"),
        (
            &["tail", "--basis", "dense", "--patch-stride", "2"],
            "patch-stride",
        ),
        (
            &["sample", "--basis", "patches", "--patch-radius", "0"],
            "patches.radius",
        ),
        (
            &["tail", "--basis", "patches", "--patch-stride", "0"],
            "patches.stride",
        ),
    ];
    for (args, name) in cases {
        let out = common::scratch_path("patch-flags-bad");
        let mut a = vec![args[0], geom.as_str()];
        a.extend_from_slice(&args[1..]);
        let o_path = text(&out);
        a.extend_from_slice(&["--quiet", "--out", &o_path]);
        let o = fne(&a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(name), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!out.exists(), "{args:?} left output behind");
    }
}
