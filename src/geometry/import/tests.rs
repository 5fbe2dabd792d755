use super::*;

fn square(n: usize) -> RawParticles {
    // n x n square lattice of touching unit disks... square lattices are floppy; use a
    // triangular lattice instead (periodic, z = 6).
    let (lx, ly) = (n as f64, n as f64 * 3f64.sqrt() / 2.0);
    let mut positions = Vec::new();
    for r in 0..n {
        for c in 0..n {
            let x = c as f64 + if r % 2 == 1 { 0.5 } else { 0.0 };
            positions.push(vec![x, r as f64 * 3f64.sqrt() / 2.0]);
        }
    }
    RawParticles {
        dimension: 2,
        radii: vec![0.5; positions.len()],
        positions,
        boundary: Boundary::Periodic(vec![lx, ly]),
        lines: Vec::new(),
        box_line: 0,
        source: "lattice".into(),
    }
}

#[test]
fn triangular_lattice_has_three_contacts_per_disk() {
    let im = build(&square(4), &ImportSettings::default(), Path::new("t")).unwrap();
    assert_eq!(im.report.contacts, 48);
    assert_eq!(im.report.rattlers, 0);
    assert!((im.report.z - 6.0).abs() < 1e-12);
}

#[test]
fn overlap_beyond_tolerance_is_an_error() {
    let mut raw = square(4);
    raw.radii[5] = 0.6;
    let e = build(&raw, &ImportSettings::default(), Path::new("t")).unwrap_err();
    assert!(e.to_string().contains("overlap by"), "{e}");
}

#[test]
fn rattlers_lose_their_contacts() {
    // a lattice with one disk shrunk: it touches nobody, and nothing else changes
    let mut raw = square(4);
    raw.radii[5] = 0.4;
    let s = ImportSettings {
        tolerance: 1e-6,
        ..Default::default()
    };
    let im = build(&raw, &s, Path::new("t")).unwrap();
    assert_eq!(im.report.rattlers, 1);
    assert_eq!(im.report.contacts, 48 - 6);
}

#[test]
fn rattler_removal_cascades() {
    // chain 0-1-2 with 1 and 2 in a triangle with 3: particle 0 has one contact
    let pairs = [(0, 1), (1, 2), (1, 3), (2, 3)];
    let (alive, _, n) = without_rattlers(4, &pairs, &[], 3);
    assert_eq!(n, 4, "removing 0 leaves 1, 2, 3 with two contacts each");
    assert!(alive.iter().all(|a| !a));
}
