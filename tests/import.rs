//! `fne import`: packings read from LAMMPS dumps, XYZ and CSV files. A jammed packing made by
//! `fne generate jammed` (the library) is written as a dump, an extended XYZ and a CSV file
//! and read back: the same particles and exactly the same contacts. A hand-made dump with two
//! timesteps, shuffled columns and walls gives the contacts worked out by hand. Bad files get
//! `FILE: line L: PROBLEM`, exit 2, and no output.

use fne::geometry::generate::jammed::{jammed, JammedSettings};
use fne::geometry::{Packing, PackingFile};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn fne(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_fne"))
        .args(args)
        .output()
        .expect("run fne")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fne-import-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn import_ok(args: &[&str]) -> PackingFile {
    let o = fne(args);
    assert!(
        o.status.success(),
        "fne {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out = args[args.iter().position(|a| *a == "--out").expect("--out") + 1];
    let text = std::fs::read_to_string(out).expect("output");
    let file: PackingFile = serde_json::from_str(&text).expect("packing json");
    Packing::from_file(file.clone(), Path::new(out)).expect("the import validates");
    file
}

/// (i, j, shift) of every contact.
fn pairs(f: &PackingFile) -> Vec<(usize, usize, Option<Vec<i64>>)> {
    f.contacts
        .iter()
        .map(|c| (c.i, c.j, c.shift.clone()))
        .collect()
}

/// A jammed packing of 64 disks (rattlers keep their place without contacts).
fn jammed64() -> PackingFile {
    let mut st = JammedSettings::new(64);
    st.seed = 3;
    jammed(&st).expect("jammed").file
}

/// The packing as a LAMMPS dump: two timesteps (the first with the disks squeezed, so that
/// reading it would fail), columns in the order `cols`, atoms in a shuffled order, the box
/// starting at `lo`; scaled coordinates if `scaled`.
fn write_dump(f: &PackingFile, path: &Path, lo: f64, scaled: bool) {
    let l = f.periodic_box.as_ref().expect("periodic");
    let n = f.particles.len();
    // a fixed permutation: k -> (k * 37 + 11) mod n (37 is coprime to 64)
    let order: Vec<usize> = (0..n).map(|k| (k * 37 + 11) % n).collect();
    let mut text = String::new();
    for (ts, squeeze) in [(5000u64, 0.7), (10000, 1.0)] {
        text.push_str(&format!(
            "ITEM: TIMESTEP\n{ts}\nITEM: NUMBER OF ATOMS\n{n}\nITEM: BOX BOUNDS pp pp pp\n{lo:?} {:?}\n{lo:?} {:?}\n-0.5 0.5\n",
            lo + l[0],
            lo + l[1]
        ));
        let (cx, cy) = if scaled { ("xs", "ys") } else { ("x", "y") };
        text.push_str(&format!("ITEM: ATOMS type {cy} radius id z {cx} vx\n"));
        for &k in &order {
            let p = &f.particles[k];
            let (x, y) = (p.position[0] * squeeze, p.position[1]);
            let (x, y) = if scaled {
                (x / l[0], y / l[1])
            } else {
                (x + lo, y + lo)
            };
            text.push_str(&format!("1 {y:?} {:?} {} 0 {x:?} 0.0\n", p.radius, k + 1));
        }
    }
    std::fs::write(path, text).expect("write dump");
}

#[test]
fn lammps_dump_of_a_jammed_packing_gives_back_its_contacts() {
    let dir = scratch("roundtrip");
    let f = jammed64();
    let tol = f.contact_tolerance.expect("tolerance").to_string();
    let dump = dir.join("j.dump");
    write_dump(&f, &dump, 0.0, false);
    let out = dir.join("j.json");
    let g = import_ok(&[
        "import",
        "lammps",
        s(&dump),
        "--overlapping",
        "--tolerance",
        &tol,
        "--out",
        s(&out),
        "--quiet",
    ]);
    assert_eq!(g.particles, f.particles, "same particles, bit for bit");
    assert_eq!(pairs(&g), pairs(&f), "the jammed generator's contacts");
    assert_eq!(g.periodic_box, f.periodic_box);
    // The first timestep (disks squeezed in x) overlaps beyond the tolerance.
    let bad = dir.join("bad.json");
    let o = fne(&[
        "import",
        "lammps",
        s(&dump),
        "--overlapping",
        "--tolerance",
        &tol,
        "--timestep",
        "5000",
        "--out",
        s(&bad),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("j.dump: line ") && err.contains("overlap by"),
        "{err}"
    );
    assert!(!bad.exists());
    // A shifted box origin and scaled coordinates give the same contact network.
    let dump2 = dir.join("s.dump");
    write_dump(&f, &dump2, -3.25, true);
    let g2 = import_ok(&[
        "import",
        "lammps",
        s(&dump2),
        "--overlapping",
        "--tolerance",
        &tol,
        "--out",
        s(&dir.join("s.json")),
        "--quiet",
    ]);
    assert_eq!(pairs(&g2), pairs(&f));
    // Without --overlapping, near contacts (gaps below the tolerance) are contacts too.
    let g3 = import_ok(&[
        "import",
        "lammps",
        s(&dump),
        "--tolerance",
        &tol,
        "--out",
        s(&dir.join("t.json")),
        "--quiet",
    ]);
    assert!(pairs(&g3).len() >= pairs(&f).len());
    for c in pairs(&f) {
        assert!(pairs(&g3).contains(&c) || g3.contacts.len() > f.contacts.len());
    }
}

#[test]
fn xyz_and_csv_give_the_same_contacts() {
    let dir = scratch("xyzcsv");
    let f = jammed64();
    let tol = f.contact_tolerance.expect("tolerance").to_string();
    let l = f.periodic_box.clone().expect("periodic");
    let mut xyz = format!(
        "{}\nLattice=\"{:?} 0 0 0 {:?} 0 0 0 1\" Properties=species:S:1:pos:R:3:radius:R:1\n",
        f.particles.len(),
        l[0],
        l[1]
    );
    let mut csv = String::from("# a jammed packing\nid,radius,x,y\n");
    for (k, p) in f.particles.iter().enumerate() {
        xyz.push_str(&format!(
            "A {:?} {:?} 0 {:?}\n",
            p.position[0], p.position[1], p.radius
        ));
        csv.push_str(&format!(
            "{k},{:?},{:?},{:?}\n",
            2.0 * p.radius,
            p.position[0],
            p.position[1]
        ));
    }
    std::fs::write(dir.join("j.xyz"), xyz).expect("xyz");
    std::fs::write(dir.join("j.csv"), csv).expect("csv");
    let gx = import_ok(&[
        "import",
        "xyz",
        s(&dir.join("j.xyz")),
        "--overlapping",
        "--tolerance",
        &tol,
        "--out",
        s(&dir.join("x.json")),
        "--quiet",
    ]);
    assert_eq!(pairs(&gx), pairs(&f));
    assert_eq!(gx.particles, f.particles);
    let boxarg = format!("{:?},{:?}", l[0], l[1]);
    let gc = import_ok(&[
        "import",
        "csv",
        s(&dir.join("j.csv")),
        "--diameter-column",
        "radius",
        "--box",
        &boxarg,
        "--overlapping",
        "--tolerance",
        &tol,
        "--out",
        s(&dir.join("c.json")),
        "--quiet",
    ]);
    // the column named "radius" holds diameters here: read as such, halved
    assert_eq!(pairs(&gc), pairs(&f));
}

/// Four unit-diameter disks in a 2 x 2 box with fixed walls (ff ff) at timestep 200; at
/// timestep 100 they were apart. Columns shuffled, atoms out of order, one per-frame header
/// item fne does not need (UNITS).
const HAND_DUMP: &str = "ITEM: UNITS
lj
ITEM: TIMESTEP
100
ITEM: NUMBER OF ATOMS
4
ITEM: BOX BOUNDS ff ff pp
0.0 3.0
0.0 3.0
-0.5 0.5
ITEM: ATOMS diameter id y type x
1.0 1 0.5 1 0.5
1.0 2 0.5 1 2.5
1.0 3 2.5 1 0.5
1.0 4 2.5 1 2.5
ITEM: TIMESTEP
200
ITEM: NUMBER OF ATOMS
4
ITEM: BOX BOUNDS ff ff pp
0.0 2.0
0.0 2.0
-0.5 0.5
ITEM: ATOMS diameter id y type x
1.0 4 1.5 1 1.5
1.0 2 0.5 1 1.5
1.0 1 0.5 1 0.5
1.0 3 1.5 1 0.5
";

#[test]
fn hand_made_dump_two_timesteps_shuffled_columns_and_walls() {
    let dir = scratch("hand");
    let dump = dir.join("box.dump");
    std::fs::write(&dump, HAND_DUMP).expect("write");
    let out = dir.join("box.json");
    let o = fne(&["import", "lammps", s(&dump), "--out", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("timestep 200 (the last"),
        "says which timestep: {err}"
    );
    let g: PackingFile =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("out")).expect("json");
    // particles ordered by id: 1 (0.5,0.5), 2 (1.5,0.5), 3 (0.5,1.5), 4 (1.5,1.5)
    let pos: Vec<Vec<f64>> = g.particles.iter().map(|p| p.position.clone()).collect();
    assert_eq!(
        pos,
        vec![
            vec![0.5, 0.5],
            vec![1.5, 0.5],
            vec![0.5, 1.5],
            vec![1.5, 1.5]
        ]
    );
    assert!(g.particles.iter().all(|p| p.radius == 0.5));
    assert_eq!(g.periodic_box, None);
    // the square: 0-1, 0-2, 1-3, 2-3 (no diagonals), and two walls per disk
    assert_eq!(
        pairs(&g),
        vec![(0, 1, None), (0, 2, None), (1, 3, None), (2, 3, None)]
    );
    let mut walls: Vec<(usize, String)> = g
        .walls
        .iter()
        .map(|w| (w.particle, w.wall.clone()))
        .collect();
    walls.sort();
    let expect: Vec<(usize, String)> = [
        (0, "xlo"),
        (0, "ylo"),
        (1, "xhi"),
        (1, "ylo"),
        (2, "xlo"),
        (2, "yhi"),
        (3, "xhi"),
        (3, "yhi"),
    ]
    .iter()
    .map(|(p, w)| (*p, w.to_string()))
    .collect();
    assert_eq!(walls, expect);
    // the wall at xlo pushes towards +x
    let w = g.walls.iter().find(|w| w.wall == "xlo").expect("xlo");
    assert_eq!(w.normal, vec![1.0, 0.0]);
    // the earlier timestep: nothing touches
    let o = fne(&[
        "import",
        "lammps",
        s(&dump),
        "--timestep",
        "100",
        "--out",
        s(&dir.join("t100.json")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no contacts"));
    // the packing samples
    let o = fne(&[
        "sample",
        s(&out),
        "--samples",
        "200",
        "--chains",
        "2",
        "--out",
        s(&dir.join("run")),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `text` as a dump must be rejected with exit 2, `FILE: line L:` and every string of `expect`
/// on stderr, and no output file.
fn rejected(name: &str, text: &str, extra: &[&str], line: usize, expect: &[&str]) {
    let dir = scratch(name);
    let dump = dir.join(format!("{name}.dump"));
    std::fs::write(&dump, text).expect("write");
    let out = dir.join("out.json");
    let mut args = vec!["import", "lammps", s(&dump), "--out", s(&out)];
    args.extend_from_slice(extra);
    let o = fne(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{name}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    let place = format!("{name}.dump: line {line}: ");
    assert!(err.contains(&place), "{name}: expected '{place}' in: {err}");
    for e in expect {
        assert!(err.contains(e), "{name}: expected '{e}' in: {err}");
    }
    assert!(!out.exists(), "{name}: no output");
}

fn last_frame() -> String {
    HAND_DUMP[HAND_DUMP.find("ITEM: TIMESTEP\n200").expect("frame")..].to_string()
}

#[test]
fn bad_dumps_name_the_line_and_the_problem() {
    let good = last_frame();
    // line numbers in `good`: 1 TIMESTEP, 5 BOX BOUNDS, 9 ATOMS header, 10-13 atoms
    rejected(
        "missing-radius",
        &good.replace("ATOMS diameter id", "ATOMS size id"),
        &[],
        9,
        &["no column 'radius'", "--radius-column"],
    );
    rejected(
        "named-column-missing",
        &good,
        &["--radius-column", "rad"],
        9,
        &["no column 'rad'"],
    );
    rejected(
        "not-a-number",
        &good.replace("1.0 2 0.5 1 1.5", "1.0 2 0.5 1 abc"),
        &[],
        11,
        &["column 'x': 'abc' is not a number"],
    );
    rejected(
        "nan",
        &good.replace("1.0 2 0.5 1 1.5", "1.0 2 nan 1 1.5"),
        &[],
        11,
        &["not finite"],
    );
    rejected(
        "short-row",
        &good.replace("1.0 2 0.5 1 1.5", "1.0 2 0.5 1"),
        &[],
        11,
        &["4 values", "5 columns"],
    );
    rejected(
        "overlap",
        &good.replace("1.0 2 0.5 1 1.5", "1.0 2 0.5 1 1.3"),
        &["--target", "total-force"],
        11,
        &["overlap by", "beyond the contact tolerance"],
    );
    rejected(
        "outside-wall",
        &good.replace("0.0 2.0\n0.0 2.0", "0.0 1.8\n0.0 2.0"),
        &[],
        11,
        &["crosses the wall", "wrong box"],
    );
    rejected(
        "mixed-box",
        &good.replace("ff ff pp", "pp ff pp"),
        &[],
        5,
        &["periodic in some axes"],
    );
    rejected(
        "small-periodic-box",
        &good.replace("ff ff pp", "pp pp pp"),
        &[],
        5,
        &["not larger than twice the largest contact distance"],
    );
    rejected(
        "triclinic",
        &good.replace("BOX BOUNDS ff ff pp", "BOX BOUNDS xy xz yz ff ff pp"),
        &[],
        5,
        &["triclinic"],
    );
    rejected(
        "truncated",
        &good[..good.rfind("1.0 3").expect("row")],
        &[],
        12,
        &["4 atoms announced, 3 atom lines found"],
    );
    rejected(
        "duplicate-id",
        &good.replace("1.0 3 1.5 1 0.5", "1.0 2 1.5 1 0.5"),
        &[],
        13,
        &["atom id 2 appears twice"],
    );
    rejected(
        "not-a-dump",
        "id x y radius\n1 0 0 1\n",
        &[],
        1,
        &["expected an 'ITEM:' header"],
    );
    rejected(
        "bad-timestep",
        &good.replace("TIMESTEP\n200", "TIMESTEP\n2e2"),
        &[],
        2,
        &["not an integer"],
    );
}
