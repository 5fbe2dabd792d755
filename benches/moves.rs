//! Cost of hit-and-run moves: dense basis with isotropic moves (O(n D) per move) against
//! the local wheel basis with coordinate moves (O(12) per move). `cargo bench --bench moves`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use fne::constraints::ForceNetwork;
use fne::geometry::generate;
use fne::geometry::Packing;
use fne::run::{prepare, BasisKind, SampleSettings};
use fne::sample::{chain_rng, Scratch};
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
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(3));
    targets = moves
}
criterion_main!(benches);
