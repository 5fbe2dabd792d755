//! Setup cost of the exact dense null-space routes on one scene (issue 13, item 1): the full
//! SVD, the column-pivoted QR of Aᵀ (independent rows, as the LPs use), the projector's
//! factorisation and its dense orthonormal basis, and `prepare` with `--basis auto` and
//! `--basis dense` (best of REPEAT runs, exact force maxima off: they cost the same on every
//! route). CPU seconds are the process's user + system time.
//!
//! `cargo run --release --example setup_routes -- SCENE.json [PARTS [REPEAT]]` with PARTS a
//! comma list of svd, qr, projector, auto, dense (default: all but dense), REPEAT default 1.

use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::nullspace::projector::{ProjectionWork, Projector, ProjectorSettings};
use fne::nullspace::{self, NullSpaceSettings};
use fne::run::{prepare, BasisKind, SampleSettings};
use std::path::Path;
use std::time::Instant;

/// Process CPU seconds (user + system).
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| f.get(i).and_then(|x| x.parse::<f64>().ok()).unwrap_or(0.0);
    (tick(11) + tick(12)) / 100.0
}

fn timed<T>(what: &str, f: impl FnOnce() -> T) -> T {
    let (t, c) = (Instant::now(), cpu_seconds());
    let x = f();
    println!(
        "{what:<28} wall {:>8.3} s  cpu {:>8.2} s",
        t.elapsed().as_secs_f64(),
        cpu_seconds() - c
    );
    x
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: setup_routes SCENE.json [PARTS]");
        std::process::exit(2);
    };
    let parts = args
        .get(2)
        .cloned()
        .unwrap_or("svd,qr,projector,auto".into());
    let has = |p: &str| parts.split(',').any(|x| x == p);
    let repeat: usize = args.get(3).and_then(|r| r.parse().ok()).unwrap_or(1);
    let net = ForceNetwork::from_packing(&Packing::load(Path::new(path)).unwrap()).unwrap();
    println!(
        "{path}: {} forces, {} rows",
        net.n_forces(),
        net.rows().n_rows()
    );
    if has("svd") {
        let ns = timed("full SVD", || {
            nullspace::dense(&net, &NullSpaceSettings::default()).unwrap()
        });
        println!(
            "  dimension {}, |A V| {:.1e}",
            ns.dimension, ns.residual_basis
        );
    }
    if has("qr") {
        let sel = timed("col-piv QR of A^T", || {
            nullspace::independent_rows(&net.rows(), 1e-10).unwrap()
        });
        println!("  {} independent rows", sel.len());
    }
    if has("projector") {
        let proj = timed("projector factor", || {
            Projector::new(&net, &ProjectorSettings::default()).unwrap()
        });
        let mut work = ProjectionWork::default();
        let (q, r) = timed("projector dense basis", || {
            proj.dense_null_basis(&net, &mut work).unwrap()
        });
        // FNV-1a of the bits: the same basis from sequential and parallel products?
        let hash = q.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, v| {
            (h ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3)
        });
        println!(
            "  dimension {}, |A Q| {r:.1e}, {} entries, bits hash {hash:016x}",
            proj.dimension(),
            q.len()
        );
    }
    for (name, basis) in [("auto", BasisKind::Auto), ("dense", BasisKind::Dense)] {
        if has(name) {
            let settings = SampleSettings {
                burn_in_rule: fne::run::BurnInRule::Fixed,
                basis,
                exact_fmax_limit: 0,
                ..Default::default()
            };
            let (mut best_wall, mut best_cpu) = (f64::INFINITY, f64::INFINITY);
            let mut last = None;
            for _ in 0..repeat {
                let (t, c) = (Instant::now(), cpu_seconds());
                let s = prepare(net.clone(), &settings).unwrap();
                best_wall = best_wall.min(t.elapsed().as_secs_f64());
                best_cpu = best_cpu.min(cpu_seconds() - c);
                last = Some(s);
            }
            let s = last.expect("one run");
            let route = format!("{:?}", s.nullspace.route);
            println!(
                "prepare --basis {name:<6} best of {repeat}: wall {best_wall:>8.4} s  cpu {best_cpu:>7.2} s  route {}, dimension {}: {}",
                route.split('(').next().unwrap_or(""),
                s.nullspace.dimension,
                s.nullspace.basis_note.chars().take(90).collect::<String>()
            );
        }
    }
}
