//! Patch self-stresses of a packing for a few layouts: patches, columns, largest column.
//! `cargo run --release --example patch_counts -- SCENE.json [RADIUS:STRIDE ...]`
use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::nullspace::patches::{patch_self_stresses, PatchSettings};
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: patch_counts SCENE.json [RADIUS:STRIDE ...]");
        std::process::exit(2);
    };
    let packing = Packing::load(Path::new(path)).expect("scene");
    let net = ForceNetwork::from_packing(&packing).expect("network");
    for spec in &args[2..] {
        let (r, s) = spec.split_once(':').expect("RADIUS:STRIDE");
        let settings = PatchSettings {
            radius: r.parse().expect("radius"),
            stride: s.parse().expect("stride"),
            complement_radius: 0,
            ..Default::default()
        };
        let t = std::time::Instant::now();
        let p = patch_self_stresses(&net, &settings, &Default::default()).expect("patches");
        let nnz: usize = p.columns.iter().map(|c| c.len()).sum();
        let largest = p.columns.iter().map(|c| c.len()).max().unwrap_or(0);
        println!(
            "{path}: radius {r} stride {s}: {} patches, {} columns, mean nnz {:.0}, largest {largest} of {} forces, {:.2} s",
            p.patches,
            p.columns.len(),
            nnz as f64 / p.columns.len().max(1) as f64,
            net.n_forces(),
            t.elapsed().as_secs_f64()
        );
    }
}
