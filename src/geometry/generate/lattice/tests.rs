//! Unit tests of the lattice generators: counts, orderings, balance, stress and the shipped
//! files under `geometries/`.
#![allow(clippy::needless_range_loop)]

use super::*;
use crate::geometry::{ContactKind, Packing};
use std::path::{Path, PathBuf};

fn load(f: PackingFile) -> Packing {
    Packing::from_file(f, Path::new("gen")).expect("generated packing validates")
}

fn n_walls(p: &Packing) -> usize {
    p.contacts
        .iter()
        .filter(|c| matches!(c.kind, ContactKind::Wall { .. }))
        .count()
}

/// Max over particles and axes of |Σ forces|.
fn balance_residual(p: &Packing, f: &[f64]) -> f64 {
    assert_eq!(f.len(), p.contacts.len());
    let d = p.dimension;
    let mut net = vec![vec![0.0; d]; p.n_particles()];
    for (c, &fc) in p.contacts.iter().zip(f) {
        match &c.kind {
            ContactKind::Interparticle { i, j } => {
                for a in 0..d {
                    net[*j][a] += fc * c.direction[a];
                    net[*i][a] -= fc * c.direction[a];
                }
            }
            ContactKind::Wall { particle, .. } => {
                for a in 0..d {
                    net[*particle][a] += fc * c.direction[a];
                }
            }
        }
    }
    net.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// σ = (1/V) Σ f r u uᵀ (periodic packings).
fn stress(p: &Packing, f: &[f64]) -> Vec<Vec<f64>> {
    let d = p.dimension;
    let v = p.box_volume().expect("periodic");
    let mut s = vec![vec![0.0; d]; d];
    for (c, &fc) in p.contacts.iter().zip(f) {
        for a in 0..d {
            for b in 0..d {
                s[a][b] += fc * c.branch_length * c.direction[a] * c.direction[b] / v;
            }
        }
    }
    s
}

fn wall_load(p: &Packing, f: &[f64], name: &str) -> f64 {
    p.contacts
        .iter()
        .zip(f)
        .filter(|(c, _)| matches!(&c.kind, ContactKind::Wall { wall, .. } if wall == name))
        .map(|(_, x)| x)
        .sum()
}

/// Rank of the balance matrix stacked with the given extra rows (SVD, relative tol).
fn rank(p: &Packing, extra: &[Vec<f64>]) -> usize {
    let d = p.dimension;
    let m = d * p.n_particles() + extra.len();
    let nf = p.contacts.len();
    let mut a = nalgebra::DMatrix::<f64>::zeros(m, nf);
    for (k, c) in p.contacts.iter().enumerate() {
        match &c.kind {
            ContactKind::Interparticle { i, j } => {
                for ax in 0..d {
                    a[(d * j + ax, k)] += c.direction[ax];
                    a[(d * i + ax, k)] -= c.direction[ax];
                }
            }
            ContactKind::Wall { particle, .. } => {
                for ax in 0..d {
                    a[(d * particle + ax, k)] += c.direction[ax];
                }
            }
        }
    }
    for (r, row) in extra.iter().enumerate() {
        for k in 0..nf {
            a[(d * p.n_particles() + r, k)] = row[k];
        }
    }
    let sv = a.singular_values();
    let max = sv.iter().cloned().fold(0.0, f64::max);
    sv.iter().filter(|&&s| s > 1e-10 * max).count()
}

fn wall_row(p: &Packing, name: &str) -> Vec<f64> {
    p.contacts
        .iter()
        .map(|c| match &c.kind {
            ContactKind::Wall { wall, .. } if wall == name => 1.0,
            _ => 0.0,
        })
        .collect()
}

/// Every wall's contact points (x - r n) lie on one plane with normal n.
fn assert_walls_planar(p: &Packing) {
    let mut planes: std::collections::HashMap<String, (Vec<f64>, f64)> = Default::default();
    for c in &p.contacts {
        if let ContactKind::Wall { particle, wall } = &c.kind {
            let x = &p.positions[*particle];
            let off: f64 = (0..p.dimension)
                .map(|a| (x[a] - p.radii[*particle] * c.direction[a]) * c.direction[a])
                .sum();
            let e = planes
                .entry(wall.clone())
                .or_insert((c.direction.clone(), off));
            for a in 0..p.dimension {
                assert!(
                    (e.0[a] - c.direction[a]).abs() < 1e-15,
                    "wall {wall} normals differ"
                );
            }
            assert!(
                (e.1 - off).abs() < 1e-12,
                "wall {wall} contact points not coplanar"
            );
        }
    }
}

/// Uniform snooker solution: walls 1, interparticle √3/3.
fn snooker_uniform(p: &Packing) -> Vec<f64> {
    p.contacts
        .iter()
        .map(|c| match c.kind {
            ContactKind::Wall { .. } => 1.0,
            ContactKind::Interparticle { .. } => 3f64.sqrt() / 3.0,
        })
        .collect()
}

#[test]
fn snooker_3_counts_balance_and_thesis_matrix() {
    let p = load(snooker(2).unwrap());
    assert_eq!(p.n_particles(), 3);
    assert_eq!(p.contacts.len(), 9);
    assert_eq!(n_walls(&p), 6);
    assert_walls_planar(&p);

    // Uniform solution by hand: bottom-left ball, u(0→1) = (1,0), u(0→2) = (1/2, √3/2),
    // left wall (√3/2, -1/2), bottom wall (0, 1), interparticle g:
    // x: √3/2 w - g - g/2 = 0, y: b - w/2 - √3/2 g = 0 → g = √3/3 gives w = 1, b = 1.
    let f = snooker_uniform(&p);
    assert!(
        balance_residual(&p, &f) < 1e-12,
        "{}",
        balance_residual(&p, &f)
    );
    assert!((wall_load(&p, &f, "bottom") - 2.0).abs() < 1e-12);
    assert!(
        matches!(&p.target, TargetSpec::WallLoad { wall, total } if wall == "bottom" && *total == 2.0)
    );

    // Eq. (6.2.4) of the thesis; columns f1..f9 = walls[0..6] then contacts[0..3]
    // (in the resolved packing, interparticle contacts come first, then walls).
    let s = 3f64.sqrt() / 2.0;
    let thesis = [
        [0.0, 0.0, 0.0, 0.0, 0.0, s, -1.0, 0.0, -0.5],
        [1.0, 0.0, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0, -s],
        [0.0, 0.0, -s, 0.0, 0.0, 0.0, 1.0, 0.5, 0.0],
        [0.0, 1.0, -0.5, 0.0, 0.0, 0.0, 0.0, -s, 0.0],
        [0.0, 0.0, 0.0, -s, s, 0.0, 0.0, -0.5, 0.5],
        [0.0, 0.0, 0.0, -0.5, -0.5, 0.0, 0.0, s, s],
    ];
    for col in 0..9 {
        let k = if col < 6 { 3 + col } else { col - 6 };
        let c = &p.contacts[k];
        let mut a = [0.0; 6];
        match &c.kind {
            ContactKind::Interparticle { i, j } => {
                for ax in 0..2 {
                    a[2 * j + ax] += c.direction[ax];
                    a[2 * i + ax] -= c.direction[ax];
                }
            }
            ContactKind::Wall { particle, .. } => {
                for ax in 0..2 {
                    a[2 * particle + ax] += c.direction[ax];
                }
            }
        }
        for row in 0..6 {
            assert!(
                (a[row] - thesis[row][col]).abs() < 1e-15,
                "A[{row}][{col}] = {} but thesis has {}",
                a[row],
                thesis[row][col]
            );
        }
    }
    // 9 forces, 6 balance rows (rank 6) + 1 load row: a 2D solution space (Sec. 6.4.1).
    assert_eq!(9 - rank(&p, &[wall_row(&p, "bottom")]), 2);
    // Fig. 6.2 solution: f1 = f4 = 2, f5 = f6 = 1, f9 = √3, others 0.
    let mut g = vec![0.0; 9];
    g[3] = 2.0; // f1
    g[6] = 2.0; // f4
    g[7] = 1.0; // f5
    g[8] = 1.0; // f6
    g[2] = 3f64.sqrt(); // f9
    assert!(balance_residual(&p, &g) < 1e-12);
}

#[test]
fn snooker_6_counts_labels_and_balance() {
    let p = load(snooker(3).unwrap());
    assert_eq!(p.n_particles(), 6);
    assert_eq!(p.contacts.len(), 18);
    assert_eq!(n_walls(&p), 9);
    assert_walls_planar(&p);
    let count = |l: &str| {
        p.contacts
            .iter()
            .filter(|c| c.label.as_deref() == Some(l))
            .count()
    };
    assert_eq!(count("boundary"), 9);
    assert_eq!(count("typeI"), 6);
    assert_eq!(count("typeII"), 3);
    // Type II bonds form the inner triangle of balls 1, 3, 4 (the middle-of-side balls),
    // none of which is a corner (each touches exactly one wall).
    for c in &p.contacts {
        if let ContactKind::Interparticle { i, j } = c.kind {
            let inner = [1, 3, 4].contains(&i) && [1, 3, 4].contains(&j);
            assert_eq!(c.label.as_deref() == Some("typeII"), inner);
        }
    }
    for b in [1, 3, 4] {
        let w = p
            .contacts
            .iter()
            .filter(|c| matches!(c.kind, ContactKind::Wall { particle, .. } if particle == b))
            .count();
        assert_eq!(w, 1);
    }
    let f = snooker_uniform(&p);
    assert!(balance_residual(&p, &f) < 1e-12);
    assert!((wall_load(&p, &f, "bottom") - 3.0).abs() < 1e-12);
    // 2 × 6 + 1 = 13 independent equations, 18 forces: 5-dimensional (Sec. 6.4.2).
    assert_eq!(18 - rank(&p, &[wall_row(&p, "bottom")]), 5);
}

#[test]
fn snooker_general_rows_have_positive_balanced_solution() {
    for rows in 2..=12 {
        let file = snooker(rows).unwrap();
        assert_eq!(file.walls.len(), 3 * rows);
        assert_eq!(file.contacts.len(), 3 * rows * (rows - 1) / 2);
        let p = load(file);
        assert_eq!(p.n_particles(), rows * (rows + 1) / 2);
        assert_walls_planar(&p);
        let f = snooker_uniform(&p);
        assert!(balance_residual(&p, &f) < 1e-12, "rows {rows}");
        assert!((wall_load(&p, &f, "bottom") - rows as f64).abs() < 1e-12);
        // corner balls touch two walls, other side balls one
        let walls_of = |b: usize| {
            p.contacts
                .iter()
                .filter(|c| matches!(c.kind, ContactKind::Wall { particle, .. } if particle == b))
                .count()
        };
        let top = p.n_particles() - 1;
        assert_eq!((walls_of(0), walls_of(rows - 1), walls_of(top)), (2, 2, 2));
    }
}

#[test]
fn snooker_rejects_bad_rows() {
    for rows in [0, 1] {
        let e = snooker(rows).unwrap_err();
        assert!(matches!(e, FneError::Setting { .. }), "{e}");
    }
    assert!(matches!(snooker(usize::MAX), Err(FneError::Setting { .. })));
    assert!(matches!(snooker(10_000), Err(FneError::Setting { .. })));
}

#[test]
fn hexagonal_counts_labels_balance_and_stress() {
    for (lx, ly) in [(3, 4), (4, 6), (5, 4), (16, 16)] {
        let file = hexagonal(lx, ly, 30.0, 2.5).unwrap();
        let p = load(file);
        let n = lx * ly;
        assert_eq!(p.n_particles(), n);
        assert_eq!(p.contacts.len(), 3 * n);
        for (k, c) in p.contacts.iter().enumerate() {
            let want = ["bond0", "bond60", "bond120"][k % 3];
            assert_eq!(c.label.as_deref(), Some(want));
            let (ux, uy) = (c.direction[0], c.direction[1]);
            let s = 3f64.sqrt() / 2.0;
            let expect = [(1.0, 0.0), (0.5, s), (-0.5, s)][k % 3];
            assert!((ux - expect.0).abs() < 1e-12 && (uy - expect.1).abs() < 1e-12);
            assert!((c.branch_length - 1.0).abs() < 1e-12);
        }
        // every particle has 6 contacts
        let mut z = vec![0; n];
        for c in &p.contacts {
            if let ContactKind::Interparticle { i, j } = c.kind {
                z[i] += 1;
                z[j] += 1;
            }
        }
        assert!(z.iter().all(|&k| k == 6));
        let f0 = 2.5 / 3f64.sqrt();
        let f = vec![f0; 3 * n];
        assert!(balance_residual(&p, &f) < 1e-12);
        let s = stress(&p, &f);
        assert!((s[0][0] - 2.5).abs() < 1e-12 && (s[1][1] - 2.5).abs() < 1e-12);
        assert!(s[0][1].abs() < 1e-12);
        assert!(
            matches!(p.target, TargetSpec::Stress { angle_deg: Some(a), pressure: Some(q), .. } if a == 30.0 && q == 2.5)
        );
    }
}

/// Stress rows in the test's own convention: σ_ab V = Σ f r u_a u_b, one row per (a, b).
fn stress_rows(p: &Packing, comps: &[(usize, usize)]) -> Vec<Vec<f64>> {
    comps
        .iter()
        .map(|&(a, b)| {
            p.contacts
                .iter()
                .map(|c| c.branch_length * c.direction[a] * c.direction[b])
                .collect()
        })
        .collect()
}

#[test]
fn periodic_lattices_have_expected_ensemble_dimension() {
    // 2D periodic: balance rank 2N - 2; with the three stress rows, dim = 3N - 2N + 2 - 3.
    let p = load(hexagonal(4, 4, 0.0, 1.0).unwrap());
    let n = p.n_particles();
    assert_eq!(rank(&p, &[]), 2 * n - 2);
    let rows = stress_rows(&p, &[(0, 0), (1, 1), (0, 1)]);
    assert_eq!(3 * n - rank(&p, &rows), n - 1);
    // 3D periodic fcc: balance rank 3N - 3; six stress rows or the trace alone.
    let p = load(fcc(2, 1.0, true).unwrap());
    let n = p.n_particles();
    assert_eq!(rank(&p, &[]), 3 * n - 3);
    let six = stress_rows(&p, &[(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]);
    assert_eq!(6 * n - rank(&p, &six), 6 * n - (3 * n - 3) - 6);
    let trace: Vec<f64> = (0..6 * n)
        .map(|k| six[0][k] + six[1][k] + six[2][k])
        .collect();
    assert_eq!(6 * n - rank(&p, &[trace]), 6 * n - (3 * n - 3) - 1);
}

#[test]
fn hexagonal_rejects_bad_settings() {
    let bad = [
        hexagonal(2, 4, 0.0, 1.0),
        hexagonal(4, 5, 0.0, 1.0),
        hexagonal(4, 2, 0.0, 1.0),
        hexagonal(4, 4, f64::NAN, 1.0),
        hexagonal(4, 4, f64::INFINITY, 1.0),
        hexagonal(4, 4, 0.0, 0.0),
        hexagonal(4, 4, 0.0, -1.0),
        hexagonal(4, 4, 0.0, f64::NAN),
        hexagonal_with_anisotropy(4, 4, 0.0, 1.0, 1.0),
        hexagonal(usize::MAX, 4, 0.0, 1.0),
    ];
    for r in bad {
        assert!(matches!(r, Err(FneError::Setting { .. })), "{r:?}");
    }
}

#[test]
fn tetrahedron_is_valid_balanced_and_five_dimensional() {
    let p = load(tetrahedral_frame().unwrap());
    assert_eq!(p.n_particles(), 4);
    assert_eq!(p.contacts.len(), 18);
    assert_eq!(n_walls(&p), 12);
    assert_walls_planar(&p);
    // each sphere touches 3 walls
    for b in 0..4 {
        let w = p
            .contacts
            .iter()
            .filter(|c| matches!(c.kind, ContactKind::Wall { particle, .. } if particle == b))
            .count();
        assert_eq!(w, 3);
    }
    // symmetric solution: walls 1, bonds 1/√6
    let f: Vec<f64> = p
        .contacts
        .iter()
        .map(|c| match c.kind {
            ContactKind::Wall { .. } => 1.0,
            ContactKind::Interparticle { .. } => 1.0 / 6f64.sqrt(),
        })
        .collect();
    assert!(
        balance_residual(&p, &f) < 1e-12,
        "{}",
        balance_residual(&p, &f)
    );
    assert!((wall_load(&p, &f, "floor") - 3.0).abs() < 1e-12);
    // 12 balance rows (full rank) + 1 load row: 18 - 13 = 5 dimensions.
    assert_eq!(rank(&p, &[]), 12);
    assert_eq!(18 - rank(&p, &[wall_row(&p, "floor")]), 5);
    // The four wall loads are tied together by global balance: the rows "load(floor)"
    // and "load(side k)" are linear combinations of the balance rows plus each other.
    for side in ["side0", "side1", "side2"] {
        let mut diff = wall_row(&p, "floor");
        for (x, y) in diff.iter_mut().zip(wall_row(&p, side)) {
            *x -= y;
        }
        assert_eq!(
            rank(&p, &[diff]),
            12,
            "load(floor) - load({side}) not implied"
        );
    }
}

#[test]
fn fcc_counts_balance_and_stress() {
    for n in [2, 3] {
        for six in [false, true] {
            let p = load(fcc(n, 1.5, six).unwrap());
            let np = 4 * n * n * n;
            assert_eq!(p.n_particles(), np);
            assert_eq!(p.contacts.len(), 6 * np);
            let mut z = vec![0; np];
            for c in &p.contacts {
                if let ContactKind::Interparticle { i, j } = c.kind {
                    z[i] += 1;
                    z[j] += 1;
                }
                assert!((c.branch_length - 1.0).abs() < 1e-12);
            }
            assert!(z.iter().all(|&k| k == 12));
            let f0 = 1.5 / (2.0 * 2f64.sqrt());
            let f = vec![f0; 6 * np];
            assert!(balance_residual(&p, &f) < 1e-12);
            let s = stress(&p, &f);
            for a in 0..3 {
                for b in 0..3 {
                    let want = if a == b { 1.5 } else { 0.0 };
                    assert!((s[a][b] - want).abs() < 1e-12, "σ[{a}][{b}] = {}", s[a][b]);
                }
            }
            match &p.target {
                TargetSpec::Stress {
                    tensor: Some(t),
                    pressure: None,
                    ..
                } => {
                    assert!(six);
                    assert_eq!(t, &vec![1.5, 1.5, 1.5, 0.0, 0.0, 0.0]);
                }
                TargetSpec::Stress {
                    tensor: None,
                    pressure: Some(q),
                    ..
                } => {
                    assert!(!six);
                    assert_eq!(*q, 1.5);
                }
                t => panic!("unexpected target {t:?}"),
            }
        }
    }
}

#[test]
fn fcc_rejects_bad_settings() {
    for r in [
        fcc(1, 1.0, false),
        fcc(0, 1.0, true),
        fcc(2, 0.0, false),
        fcc(2, f64::NAN, true),
        fcc(usize::MAX, 1.0, false),
        fcc(200, 1.0, false),
    ] {
        assert!(matches!(r, Err(FneError::Setting { .. })), "{r:?}");
    }
}

#[test]
fn generated_files_round_trip_through_json() {
    for (name, file) in shipped_geometries().unwrap() {
        let text = serde_json::to_string_pretty(&file).unwrap();
        let p = Packing::from_json_str(&text, Path::new(name)).unwrap();
        assert_eq!(p.contacts.len(), file.contacts.len() + file.walls.len());
        let back: PackingFile = serde_json::from_str(&text).unwrap();
        assert_eq!(back, file, "{name}");
    }
}

fn geometries_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries")
}

/// Writes the shipped geometry files: `cargo test --release -- --ignored regenerate_shipped_geometries`.
#[test]
#[ignore]
fn regenerate_shipped_geometries() {
    let dir = geometries_dir();
    std::fs::create_dir_all(&dir).unwrap();
    for (name, file) in shipped_geometries().unwrap() {
        let mut text = serde_json::to_string_pretty(&file).unwrap();
        text.push('\n');
        std::fs::write(dir.join(name), text).unwrap();
    }
}

#[test]
fn shipped_geometries_are_current() {
    let dir = geometries_dir();
    for (name, file) in shipped_geometries().unwrap() {
        let path = dir.join(name);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e}; run `cargo test --release -- --ignored regenerate_shipped_geometries`",
                path.display()
            )
        });
        let on_disk: PackingFile = serde_json::from_str(&text).unwrap();
        assert!(
            on_disk == file,
            "{} is stale; run `cargo test --release -- --ignored regenerate_shipped_geometries`",
            path.display()
        );
        Packing::load(&path).unwrap();
    }
}
