//! Checkpoint size and write/read time, binary (`checkpoint.bin`) against the JSON encoding of
//! the same run state (the earlier `checkpoint.json`: serde_json with f64 bit patterns).
//!
//! `cargo run --release --example checkpoint_io -- [L] [SAMPLES...]`: hexagonal L x L
//! (default 128: 49152 forces), 4 chains, burn-in 5 sweeps, the given samples per chain
//! (default 40 41: the 2B and B + 1 batch slots of B = 20, the largest and smallest states).
//! Timings are wall-clock on whatever else the machine is doing; files go to the temp dir.

use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::run::checkpoint::{self, Input};
use fne::run::{prepare, RunState, SampleSettings};
use std::path::Path;
use std::time::Instant;

fn main() {
    let args: Vec<u64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("integer arguments"))
        .collect();
    let l = args.first().copied().unwrap_or(128) as usize;
    let counts: Vec<u64> = if args.len() > 1 {
        args[1..].to_vec()
    } else {
        vec![40, 41]
    };
    let file = fne::geometry::generate::hexagonal(l, l, 0.0, 1.0).expect("hexagonal");
    let p = Packing::from_file(file, Path::new("<hexagonal>")).expect("packing");
    let net = ForceNetwork::from_packing(&p).expect("network");
    let dir = std::env::temp_dir().join(format!("fne-ckio-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let input = Input {
        geometry: "<hexagonal>".into(),
        geometry_display: "<hexagonal>".into(),
        geometry_hash: "0".into(),
    };
    for &n in &counts {
        let settings = SampleSettings {
            samples_per_chain: n,
            burn_in_sweeps: 5,
            burn_in_rule: fne::run::BurnInRule::Fixed,
            ..Default::default()
        };
        let setup = prepare(net.clone(), &settings).expect("prepare");
        let mut run = RunState::new(&setup, &settings);
        run.burn_in(&setup).expect("burn-in");
        run.advance(&setup, n).expect("advance");
        let slots = run.observations[0]
            .samples
            .div_ceil(run.observations[0].batch_len);
        println!(
            "hexagonal {l}x{l}: {} forces, 4 chains, {n} samples per chain, {slots} batch slots",
            setup.network.n_forces()
        );
        let bin = dir.join("checkpoint.bin");
        let json = dir.join("checkpoint.json");
        for rep in 0..3 {
            let t = Instant::now();
            let bytes = checkpoint::write(&bin, &input, &run).expect("write bin");
            let tw = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let back = checkpoint::read(&bin).expect("read bin");
            let tr = t.elapsed().as_secs_f64();
            assert!(back.run == run, "binary round trip");
            let t = Instant::now();
            let text = serde_json::to_vec(&run).expect("json");
            fne::io::write_atomic(&json, &text).expect("write json");
            let tjw = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let raw = std::fs::read(&json).expect("read json");
            let jback: RunState = serde_json::from_slice(&raw).expect("parse json");
            let tjr = t.elapsed().as_secs_f64();
            assert!(jback == run, "json round trip");
            println!(
                "  rep {rep}: binary {:.1} MB write {tw:.3} s read {tr:.3} s | JSON {:.1} MB write {tjw:.3} s read {tjr:.3} s",
                bytes as f64 / 1e6,
                text.len() as f64 / 1e6
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
