//! Cost of hit-and-run moves: dense basis with isotropic moves (O(n D) per move) against
//! the local wheel basis with coordinate moves (O(12) per move), and coordinate moves along
//! a dense basis (O(n) per move) on jammed packings: geometries/jammed-256.json (532 forces)
//! and `fne generate jammed --n 1024 --seed 1` (2141 forces; generated here, and its SVD
//! takes ~10 s of the bench's setup). `cargo bench --bench moves`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use fne::constraints::ForceNetwork;
use fne::geometry::generate;
use fne::geometry::generate::jammed::{jammed, JammedSettings};
use fne::geometry::Packing;
use fne::run::{prepare, BasisKind, SampleSettings};
use fne::sample::{chain_rng, MoveKind, Scratch};
use std::path::Path;

fn hex(l: usize) -> ForceNetwork {
    let p = Packing::from_file(
        generate::hexagonal(l, l, 0.0, 1.0).unwrap(),
        Path::new("hex"),
    )
    .unwrap();
    ForceNetwork::from_packing(&p).unwrap()
}

fn moves(c: &mut Criterion) {
    let mut g = c.benchmark_group("moves");
    for (l, basis) in [
        (16, BasisKind::Dense),
        (16, BasisKind::Local),
        (64, BasisKind::Local),
        (256, BasisKind::Local),
    ] {
        let settings = SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            basis,
            exact_fmax_limit: 0,
            ..Default::default()
        };
        let setup = prepare(hex(l), &settings).unwrap();
        let mut chain = setup.polytope.start_chain(chain_rng(1, 0));
        let mut s = Scratch::default();
        let n_moves = 1000u64;
        g.throughput(Throughput::Elements(n_moves));
        g.bench_function(format!("hex-{}/{:?}", l * l, basis), |b| {
            b.iter(|| {
                chain
                    .advance(&setup.polytope, &setup.chain, n_moves, &mut s)
                    .unwrap()
            })
        });
    }
    // Dense coordinate moves: per force entry per move = time per move / n.
    let jammed_1024 = || {
        let mut s = JammedSettings::new(1024);
        s.seed = 1;
        let file = jammed(&s).unwrap().file;
        ForceNetwork::from_packing(&Packing::from_file(file, Path::new("jammed-1024")).unwrap())
            .unwrap()
    };
    let jammed_256 = || {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("geometries/jammed-256.json");
        ForceNetwork::from_packing(&Packing::load(&path).unwrap()).unwrap()
    };
    for (name, net) in [("jammed-256", jammed_256()), ("jammed-1024", jammed_1024())] {
        let settings = SampleSettings {
            burn_in_rule: fne::run::BurnInRule::Fixed,
            basis: BasisKind::Dense,
            moves: Some(MoveKind::Coordinate),
            exact_fmax_limit: 0,
            ..Default::default()
        };
        let n = net.n_forces();
        let setup = prepare(net, &settings).unwrap();
        let mut chain = setup.polytope.start_chain(chain_rng(1, 0));
        let mut s = Scratch::default();
        // Burn in so that the chord is typical (not the LP point's).
        let k = setup.polytope.n_directions() as u64;
        chain
            .advance(&setup.polytope, &setup.chain, 50 * k, &mut s)
            .unwrap();
        let n_moves = 1000u64;
        g.throughput(Throughput::Elements(n_moves));
        g.bench_function(format!("{name}-{n}-forces/dense-coordinate"), |b| {
            b.iter(|| {
                chain
                    .advance(&setup.polytope, &setup.chain, n_moves, &mut s)
                    .unwrap()
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = moves
}
criterion_main!(benches);
