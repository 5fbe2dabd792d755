//! Bad input runs the real binary: every broken geometry file must give exit status 2, a
//! message on stderr naming the file, the place (field path or line/column) and the problem,
//! no panic, and no output files.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn fne(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fne"))
        .args(args)
        .output()
        .expect("run fne")
}

/// Whether `dir` is absent or holds no files.
fn no_output(dir: &Path) -> bool {
    match std::fs::read_dir(dir) {
        Err(_) => true,
        Ok(mut it) => it.next().is_none(),
    }
}

/// Run `fne sample FILE --out DIR` and `fne info FILE` on the file at `path` and check the
/// contract: exit 2, stderr names the file, every string in `expect` (case-sensitive), no panic,
/// no output.
fn check_rejected(path: &Path, scratch: &Path, expect: &[&str]) {
    let out = scratch.join("out");
    let o = fne(&[
        "sample".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--samples".as_ref(),
        "100".as_ref(),
        "--quiet".as_ref(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "exit status for {}: stderr {err}",
        path.display()
    );
    assert!(!err.contains("panicked"), "panic: {err}");
    let name = path.display().to_string();
    assert!(err.contains(&name), "stderr does not name {name}: {err}");
    for e in expect {
        assert!(err.contains(e), "stderr lacks {e:?}: {err}");
    }
    assert!(no_output(&out), "output left in {}", out.display());
    let o = fne(&["info".as_ref(), path.as_os_str()]);
    let err2 = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "info exit status: {err2}");
    assert!(!err2.contains("panicked") && err2.contains(&name), "{err2}");
}

/// Write `text` as a geometry file and check it is rejected with `expect` in the message.
fn rejects(tag: &str, text: &str, expect: &[&str]) {
    let d = common::scratch_dir(tag);
    let path = d.join(format!("{tag}.json"));
    std::fs::write(&path, text).expect("write");
    check_rejected(&path, &d, expect);
    let _ = std::fs::remove_dir_all(&d);
}

/// A valid 2-disk scene in a box (two walls each), with `edit` applied to the JSON text.
fn scene(edit: impl Fn(&mut serde_json::Value)) -> String {
    let mut v = serde_json::json!({
        "format": "fne-packing", "version": 1, "dimension": 2,
        "particles": [{"position": [0.0, 0.0], "radius": 0.5}, {"position": [1.0, 0.0], "radius": 0.5}],
        "contacts": [{"i": 0, "j": 1}],
        "walls": [
            {"particle": 0, "normal": [1.0, 0.0], "wall": "left"},
            {"particle": 1, "normal": [-1.0, 0.0], "wall": "right"}
        ],
        "target": {"type": "wall_load", "wall": "left", "total": 1.0}
    });
    edit(&mut v);
    serde_json::to_string_pretty(&v).expect("json")
}

#[test]
fn the_base_scene_is_accepted() {
    // Guards the other tests: they fail for the reason they name, not because the base is bad.
    let d = common::scratch_dir("ok");
    let path = d.join("ok.json");
    std::fs::write(&path, scene(|_| {})).expect("write");
    let out = d.join("out");
    let o = fne(&[
        "sample".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--samples".as_ref(),
        "100".as_ref(),
        "--quiet".as_ref(),
    ]);
    // One force network only (f = 1 everywhere): the chord is a point, but it must run.
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("summary.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn truncated_json() {
    let full = scene(|_| {});
    rejects(
        "truncated",
        &full[..full.len() / 2],
        &["line ", "column ", "EOF"],
    );
}

#[test]
fn not_json_at_all() {
    rejects(
        "garbage",
        "this is not json\n",
        &["line 1, column ", "expected"],
    );
}

#[test]
fn wrong_types() {
    rejects(
        "radius-string",
        &scene(|v| v["particles"][0]["radius"] = "big".into()),
        &["line ", "invalid type", "expected f64"],
    );
    rejects(
        "dimension-float",
        &scene(|v| v["dimension"] = 2.5.into()),
        &["line ", "invalid type"],
    );
    rejects(
        "particles-object",
        &scene(|v| v["particles"] = serde_json::json!({"a": 1})),
        &["line ", "expected a sequence"],
    );
    rejects(
        "negative-index",
        &scene(|v| v["contacts"][0]["i"] = (-1).into()),
        &["line ", "invalid value"],
    );
    rejects(
        "unknown-field",
        &scene(|v| v["particles"][0]["colour"] = "red".into()),
        &["line ", "unknown field `colour`"],
    );
    rejects(
        "unknown-target",
        &scene(|v| v["target"]["type"] = "magic".into()),
        &["line ", "unknown variant `magic`"],
    );
}

#[test]
fn missing_fields() {
    rejects(
        "no-radius",
        &scene(|v| {
            v["particles"][1]
                .as_object_mut()
                .expect("obj")
                .remove("radius");
        }),
        &["line ", "missing field `radius`"],
    );
    rejects(
        "no-target",
        &scene(|v| {
            v.as_object_mut().expect("obj").remove("target");
        }),
        &["line ", "missing field `target`"],
    );
    rejects(
        "no-format",
        &scene(|v| {
            v.as_object_mut().expect("obj").remove("format");
        }),
        &["missing field `format`"],
    );
    rejects(
        "wrong-format",
        &scene(|v| v["format"] = "xyz".into()),
        &["format: expected \"fne-packing\""],
    );
    rejects(
        "wrong-version",
        &scene(|v| v["version"] = 7.into()),
        &["version: this fne reads version 1"],
    );
}

#[test]
fn non_finite_numbers() {
    // JSON has no NaN; the two ways it reaches us are a string and an overflowing literal.
    rejects(
        "nan-string",
        &scene(|v| v["particles"][0]["position"][0] = "NaN".into()),
        &["line ", "invalid type: string \"NaN\""],
    );
    let text = scene(|_| {}).replacen("\"radius\": 0.5", "\"radius\": 1e999", 1);
    assert!(text.contains("1e999"));
    rejects("overflow", &text, &["line ", "number out of range"]);
    let text = scene(|_| {}).replacen("\"total\": 1.0", "\"total\": -1e999", 1);
    rejects("overflow-target", &text, &["line ", "number out of range"]);
    let text = scene(|_| {}).replacen("\"total\": 1.0", "\"total\": NaN", 1);
    rejects("bare-nan", &text, &["line ", "expected value"]);
}

#[test]
fn negative_or_zero_radii() {
    rejects(
        "negative-radius",
        &scene(|v| v["particles"][1]["radius"] = (-0.5).into()),
        &["particles[1].radius", "positive"],
    );
    rejects(
        "zero-radius",
        &scene(|v| v["particles"][0]["radius"] = 0.0.into()),
        &["particles[0].radius", "positive"],
    );
}

#[test]
fn unknown_particle_ids() {
    rejects(
        "contact-id",
        &scene(|v| v["contacts"][0]["j"] = 2.into()),
        &["contacts[0].j", "particle 2 does not exist"],
    );
    rejects(
        "wall-id",
        &scene(|v| v["walls"][1]["particle"] = 9.into()),
        &["walls[1].particle", "particle 9 does not exist"],
    );
    rejects(
        "huge-id",
        &scene(|v| v["contacts"][0]["i"] = 18446744073709551615u64.into()),
        &["contacts[0].i", "does not exist"],
    );
}

#[test]
fn duplicate_and_self_contacts() {
    rejects(
        "duplicate",
        &scene(|v| v["contacts"] = serde_json::json!([{"i": 0, "j": 1}, {"i": 1, "j": 0}])),
        &["contacts[1]", "duplicate contact"],
    );
    rejects(
        "self",
        &scene(|v| v["contacts"] = serde_json::json!([{"i": 1, "j": 1}])),
        &["contacts[0]", "cannot touch itself"],
    );
    rejects(
        "duplicate-wall",
        &scene(|v| {
            v["walls"][1] = serde_json::json!({"particle": 0, "normal": [1.0, 0.0], "wall": "left"})
        }),
        &["walls[1]", "duplicate contact between particle 0 and wall"],
    );
}

#[test]
fn far_apart_and_overlapping_contacts() {
    rejects(
        "far",
        &scene(|v| v["particles"][1]["position"][0] = 3.0.into()),
        &["contacts[0]", "do not touch"],
    );
    rejects(
        "overlap",
        &scene(|v| v["particles"][1]["position"][0] = 0.5.into()),
        &["contacts[0]", "overlap"],
    );
    rejects(
        "coincident",
        &scene(|v| v["particles"][1]["position"][0] = 0.0.into()),
        &["contacts[0]", "overlap"],
    );
}

#[test]
fn empty_packings() {
    rejects(
        "no-particles",
        &scene(|v| {
            v["particles"] = serde_json::json!([]);
            v["contacts"] = serde_json::json!([]);
            v["walls"] = serde_json::json!([]);
        }),
        &["particles", "no particles"],
    );
    rejects(
        "no-contacts",
        &scene(|v| {
            v["contacts"] = serde_json::json!([]);
            v["walls"] = serde_json::json!([]);
            v["target"] = serde_json::json!({"type": "total_force", "total": 1.0});
        }),
        &["contacts", "no contacts"],
    );
    rejects("empty-file", "", &["line 1, column 0", "EOF"]);
    rejects("empty-object", "{}", &["missing field"]);
}

#[test]
fn absurd_sizes() {
    // Coordinates so large that distances overflow.
    rejects(
        "huge-coords",
        &scene(|v| {
            v["particles"][0]["position"][0] = (-1e308).into();
            v["particles"][1]["position"][0] = 1e308.into();
        }),
        &["contacts[0]", "overflows"],
    );
    // Radii so large that the radii sum overflows.
    rejects(
        "huge-radii",
        &scene(|v| {
            v["particles"][0]["radius"] = 1e308.into();
            v["particles"][1]["radius"] = 1e308.into();
            v["particles"][1]["position"][0] = 1.7e308.into();
        }),
        &["contacts[0]", "overflows"],
    );
    rejects(
        "dimension-7",
        &scene(|v| v["dimension"] = 7.into()),
        &["dimension", "must be 2 or 3"],
    );
    rejects(
        "dimension-huge",
        &scene(|v| v["dimension"] = 1e20.into()),
        &["line ", "invalid type"],
    );
    rejects(
        "short-position",
        &scene(|v| v["particles"][0]["position"] = serde_json::json!([0.0])),
        &["particles[0].position", "needs 2 coordinates"],
    );
    rejects(
        "zero-normal",
        &scene(|v| v["walls"][0]["normal"] = serde_json::json!([0.0, 0.0])),
        &["walls[0].normal", "non-zero"],
    );
    rejects(
        "tolerance",
        &scene(|v| v["contact_tolerance"] = 5.0.into()),
        &["contact_tolerance", "[0, 1)"],
    );
    rejects(
        "zero-load",
        &scene(|v| v["target"]["total"] = 0.0.into()),
        &["target.total", "positive"],
    );
    rejects(
        "no-such-wall",
        &scene(|v| v["target"]["wall"] = "ceiling".into()),
        &["target.wall", "\"ceiling\""],
    );
    rejects(
        "bad-box",
        &scene(|v| v["periodic_box"] = serde_json::json!([10.0, -1.0])),
        &["periodic_box[1]", "positive finite"],
    );
}

#[test]
fn unreadable_file_and_directory() {
    let d = common::scratch_dir("missing");
    check_rejected(
        &d.join("does-not-exist.json"),
        &d,
        &["cannot read the file", "No such file"],
    );
    let dir = d.join("a-directory.json");
    std::fs::create_dir_all(&dir).expect("mkdir");
    check_rejected(&dir, &d, &["cannot read the file"]);
    // Not UTF-8.
    let bin = d.join("binary.json");
    std::fs::write(&bin, [0xff, 0xfe, 0x00, 0x7b]).expect("write");
    check_rejected(&bin, &d, &["not UTF-8"]);
    // No read permission (meaningless for root, who reads anything).
    let locked = d.join("locked.json");
    std::fs::write(&locked, scene(|_| {})).expect("write");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o000)).expect("chmod");
        if std::fs::read(&locked).is_err() {
            check_rejected(&locked, &d, &["cannot read the file", "ermission denied"]);
        }
        std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o644)).expect("chmod");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// `--reflect` is a probability in [0, 1): anything else is a setting error naming the flag,
/// exit 2, and no output directory.
#[test]
fn reflect_outside_zero_one_is_rejected() {
    let d = common::scratch_dir("reflect");
    let geom = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/snooker-3.json");
    for bad in ["1", "1.5", "-0.1", "nan"] {
        let out = d.join(format!("out-{bad}"));
        let flag = format!("--reflect={bad}");
        let o = fne(&[
            "sample".as_ref(),
            geom.as_os_str(),
            flag.as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "--reflect {bad}: {err}");
        assert!(
            err.contains("'reflect'") && err.contains("probability"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert!(no_output(&out), "--reflect {bad} left output behind");
    }
    let _ = std::fs::remove_dir_all(&d);
}
