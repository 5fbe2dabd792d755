//! Is the patch route's dense complement localisable? Builds `--basis patches`, takes the
//! orthonormal complement C (n x m), selects m pivot forces by a column-pivoted QR of Cᵀ
//! (SCDM, Damle-Lin-Ying) and prints, for psi_j = C C[pivot_j, :]ᵀ, the fraction of |psi_j|²
//! on the forces within r contact hops of the pivot force.
//! `cargo run --release --example complement_local -- SCENE.json`
use faer::Mat;
use fne::constraints::ForceNetwork;
use fne::geometry::{ContactKind, Packing};
use fne::run::{prepare, BasisKind, SampleSettings};
use std::collections::VecDeque;
use std::path::Path;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let packing = Packing::load(Path::new(&a[1])).expect("scene");
    let net = ForceNetwork::from_packing(&packing).expect("network");
    let s = SampleSettings {
        basis: BasisKind::Patches,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = prepare(net.clone(), &s).expect("setup");
    let dirs = setup.polytope.columns().expect("columns");
    let n = dirs.n_forces;
    let (k0, k1) = (dirs.n_sparse, dirs.len());
    let m = k1 - k0;
    let c = Mat::<f64>::from_fn(n, m, |i, j| match dirs.col(k0 + j) {
        fne::nullspace::basis::Column::Dense(v) => v[i],
        fne::nullspace::basis::Column::Sparse(..) => panic!("dense complement expected"),
    });
    let t = std::time::Instant::now();
    let qr = c.transpose().to_owned().col_piv_qr();
    let perm = qr.P().arrays().0.to_vec();
    println!(
        "complement {m} columns of {n}; QRCP {:.2} s",
        t.elapsed().as_secs_f64()
    );
    let np = packing.n_particles();
    let mut ends = vec![[0usize; 2]; n];
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); np];
    for (k, ct) in packing.contacts.iter().enumerate() {
        if let ContactKind::Interparticle { i, j } = ct.kind {
            ends[k] = [i, j];
            adj[i].push(j);
            adj[j].push(i);
        }
    }
    let radii = [2usize, 4, 8, 12, 16, 24, 32];
    let mut frac = vec![Vec::new(); radii.len()];
    for &piv in &perm[..m] {
        let row: Vec<f64> = (0..m).map(|q| c[(piv, q)]).collect();
        let psi: Vec<f64> = (0..n)
            .map(|i| (0..m).map(|q| c[(i, q)] * row[q]).sum())
            .collect();
        let tot: f64 = psi.iter().map(|x| x * x).sum();
        let mut dist = vec![usize::MAX; np];
        let mut queue = VecDeque::new();
        for &p in &ends[piv] {
            dist[p] = 0;
            queue.push_back(p);
        }
        while let Some(p) = queue.pop_front() {
            for &q in &adj[p] {
                if dist[q] == usize::MAX {
                    dist[q] = dist[p] + 1;
                    queue.push_back(q);
                }
            }
        }
        for (r, &rad) in radii.iter().enumerate() {
            let inside: f64 = (0..n)
                .filter(|&i| dist[ends[i][0]].max(dist[ends[i][1]]) <= rad)
                .map(|i| psi[i] * psi[i])
                .sum();
            frac[r].push(inside / tot);
        }
    }
    for (r, &rad) in radii.iter().enumerate() {
        let mut v = frac[r].clone();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        println!(
            "r {rad:3}: fraction of |psi|^2 inside: min {:.3} p10 {:.3} median {:.3} max {:.3}",
            v[0],
            v[v.len() / 10],
            v[v.len() / 2],
            v[v.len() - 1]
        );
    }
}
