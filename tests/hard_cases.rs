//! Numerically hard cases (issue 6): dependent rows, implicit equalities, ill-conditioned
//! geometry, force scales 1e-12 and 1e12, long chains, empty or unbounded ensembles and thin
//! polytopes near the failure threshold. Every sampled case checks: no recorded force below
//! -1e-12 force_unit, |A f - b| / |b| below a stated tolerance, no stall (zero-length chords
//! far fewer than moves), and reproducibility by seed.

mod common;

use fne::constraints::ForceNetwork;
use fne::error::FneError;
use fne::geometry::{Packing, PackingFile};
use fne::run::{self, RunResults, SampleSettings, Setup};
use fne::sample::{chain_rng, ChainSettings, MoveKind, Scratch};
use std::path::Path;

fn net_of(f: PackingFile) -> ForceNetwork {
    ForceNetwork::from_packing(
        &Packing::from_file(f, Path::new("generated")).expect("valid packing"),
    )
    .expect("network")
}

fn net_of_json(v: serde_json::Value) -> ForceNetwork {
    net_of(serde_json::from_value(v).expect("packing json"))
}

fn shipped(name: &str) -> ForceNetwork {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("geometries")
        .join(name);
    ForceNetwork::from_packing(&Packing::load(&path).expect("load")).expect("network")
}

fn settings(samples: u64) -> SampleSettings {
    SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: samples,
        chains: 2,
        seed: 7,
        ..Default::default()
    }
}

/// Sample twice with the same seed and check the invariants of every sampled case.
/// `residual_tol` bounds |A f - b| / |b| in the final states.
fn check_run(net: &ForceNetwork, s: &SampleSettings, residual_tol: f64) -> (Setup, RunResults) {
    let (setup, _, res) = run::sample(net.clone(), s).expect("sample");
    assert!(
        res.min_force_seen_relative >= -1e-12,
        "a recorded force is {:.3e} force_unit",
        res.min_force_seen_relative
    );
    assert!(
        res.final_residual <= residual_tol,
        "|Af-b|/|b| = {:.3e} > {residual_tol:e}",
        res.final_residual
    );
    for c in &res.chains {
        assert!(c.moves > 0);
        assert!(
            c.zero_chords * 10 < c.moves,
            "stall: {} zero chords in {} moves",
            c.zero_chords,
            c.moves
        );
    }
    let (_, _, again) = run::sample(net.clone(), s).expect("sample again");
    let a = serde_json::to_string(&res).expect("json");
    let b = serde_json::to_string(&again).expect("json");
    assert!(a == b, "two runs with the same seed differ");
    (setup, res)
}

// ---------------------------------------------------------------- dependent rows

#[test]
fn periodic_hexagonal_has_two_dependent_balance_rows() {
    let net = net_of(fne::geometry::generate::hexagonal(4, 4, 0.0, 1.0).expect("gen"));
    let (setup, _) = check_run(&net, &settings(500), 1e-12);
    let ns = &setup.nullspace;
    assert_eq!(ns.balance_rows, 32);
    assert_eq!(ns.balance_rank, 30, "periodic balance rank is dN - d");
    assert_eq!(ns.dimension, ns.n_forces - ns.rank);
    assert_eq!(ns.scale_rows, 3, "pressure, anisotropy and shear rows");
    assert_eq!(ns.rank, 30 + 3);
}

#[test]
fn a_duplicated_scale_row_changes_nothing() {
    let net = shipped("snooker-6.json");
    let mut dup = net.clone();
    let (c, v) = net.scale.row(0);
    dup.scale
        .push_row(c.iter().cloned().zip(v.iter().cloned()).collect());
    dup.scale_names
        .push(format!("{} (again)", net.scale_names[0]));
    dup.scale_rhs.push(net.scale_rhs[0]);
    let s = settings(500);
    let (a, ra) = check_run(&net, &s, 1e-12);
    let (b, rb) = check_run(&dup, &s, 1e-12);
    assert_eq!(b.nullspace.n_equations, a.nullspace.n_equations + 1);
    assert_eq!(b.nullspace.rank, a.nullspace.rank);
    assert_eq!(b.nullspace.dimension, a.nullspace.dimension);
    // Same polytope, same interior point up to the LP's tolerance: the ensembles agree.
    let (ma, mb) = (ra.classes[0].mean, rb.classes[0].mean);
    let se = (ra.classes[0].mean_se.powi(2) + rb.classes[0].mean_se.powi(2)).sqrt();
    assert!(
        (ma - mb).abs() < 5.0 * se + 1e-12 * ma,
        "<f> {ma} vs {mb} (se {se})"
    );
}

#[test]
fn fcc_with_six_stress_rows() {
    let net = net_of(fne::geometry::generate::fcc(2, 1.0, true).expect("gen"));
    assert_eq!(net.scale.n_rows(), 6);
    let (setup, _) = check_run(&net, &settings(200), 1e-12);
    let ns = &setup.nullspace;
    assert_eq!(ns.balance_rank, 3 * 32 - 3);
    assert_eq!(ns.dimension, ns.n_forces - ns.rank);
}

// ---------------------------------------------------------------- implicit equalities

/// Disks 0, 1, 2 in a row along x (radii `r`, exactly collinear unless `lift` raises disk 1)
/// between a left and a right wall; disks 0 and 2 sit between a bottom and a top wall, disk 1
/// has no vertical support (with `lift > 0` a top wall balances the slight arch). Extras that
/// carry no force in any solution: a dangling chain 3-4 on top of disk 1 and a disk 5 that
/// touches two walls pushing in independent directions. Target: total force `total`.
/// Forces: contacts first ((0,1), (1,2), then the extras' (1,3), (3,4)), then the walls in the
/// order listed (left, right, b0, t0, b2, t2, then the arch or the extras' walls).
fn row_scene(r: [f64; 3], lift: f64, extras: bool, total: f64) -> ForceNetwork {
    let x1 = r[0] + r[1];
    let x2 = x1 + r[1] + r[2];
    let mut particles = vec![
        serde_json::json!({"position": [0.0, 0.0], "radius": r[0]}),
        serde_json::json!({"position": [x1, lift], "radius": r[1]}),
        serde_json::json!({"position": [x2, 0.0], "radius": r[2]}),
    ];
    let mut contacts = vec![
        serde_json::json!({"i": 0, "j": 1, "label": "chain"}),
        serde_json::json!({"i": 1, "j": 2, "label": "chain"}),
    ];
    let mut walls = vec![
        serde_json::json!({"particle": 0, "normal": [1.0, 0.0], "wall": "left", "label": "chain"}),
        serde_json::json!({"particle": 2, "normal": [-1.0, 0.0], "wall": "right", "label": "chain"}),
        serde_json::json!({"particle": 0, "normal": [0.0, 1.0], "wall": "bottom"}),
        serde_json::json!({"particle": 0, "normal": [0.0, -1.0], "wall": "top"}),
        serde_json::json!({"particle": 2, "normal": [0.0, 1.0], "wall": "bottom"}),
        serde_json::json!({"particle": 2, "normal": [0.0, -1.0], "wall": "top"}),
    ];
    if lift > 0.0 {
        walls.push(serde_json::json!({"particle": 1, "normal": [0.0, -1.0], "wall": "top", "label": "arch"}));
    }
    if extras {
        particles.push(serde_json::json!({"position": [x1, lift + r[1] + 0.5], "radius": 0.5}));
        particles.push(serde_json::json!({"position": [x1, lift + r[1] + 1.5], "radius": 0.5}));
        particles.push(serde_json::json!({"position": [x2 + 10.0, 0.0], "radius": 0.5}));
        contacts.push(serde_json::json!({"i": 1, "j": 3, "label": "dead"}));
        contacts.push(serde_json::json!({"i": 3, "j": 4, "label": "dead"}));
        walls.push(serde_json::json!({"particle": 5, "normal": [0.0, 1.0], "wall": "bottom", "label": "dead"}));
        walls.push(serde_json::json!({"particle": 5, "normal": [0.6, 0.8], "wall": "slope", "label": "dead"}));
    }
    net_of_json(serde_json::json!({
        "format": "fne-packing", "version": 1, "name": "row", "dimension": 2,
        "particles": particles, "contacts": contacts, "walls": walls,
        "target": {"type": "total_force", "total": total}
    }))
}

/// CDF of each chain force s in [`row_scene`] without lift: 4 s + 2 b0 + 2 b2 = T uniform on
/// the simplex, so 4 s / T ~ Beta(1, 2). `k` = 2 is the truth, k = 3 a wrong reference.
fn chain_cdf(total: f64, k: i32) -> impl Fn(f64) -> f64 {
    move |s: f64| {
        let x = (4.0 * s / total).clamp(0.0, 1.0);
        1.0 - (1.0 - x).powi(k)
    }
}

#[test]
fn implicit_zeros_are_found_and_the_face_is_the_known_simplex() {
    let net = row_scene([0.5; 3], 0.0, true, 8.0);
    let (setup, res) = check_run(&net, &settings(20_000), 1e-12);
    let dead: Vec<usize> = (0..net.n_forces())
        .filter(|&i| net.labels[i].as_deref() == Some("dead"))
        .collect();
    assert_eq!(dead.len(), 4);
    assert_eq!(
        setup.implicit_zeros, dead,
        "the dangling chain and the unbalanceable disk carry no force"
    );
    assert_eq!(setup.nullspace.dimension, 2, "face: s, b0, b2 on a plane");
    let dead_class = common::class(&res.classes, "dead");
    assert_eq!(dead_class.f_max_seen, 0.0);
    let chain = common::class(&res.classes, "chain");
    let (z, used) = common::max_abs_z(chain, chain_cdf(8.0, 2), 50);
    assert!(used >= 20, "{used} bins compared");
    assert!(z < 5.0, "chain forces vs Beta(1,2): max |z| = {z:.2}");
    let (zw, _) = common::max_abs_z(chain, chain_cdf(8.0, 3), 50);
    assert!(
        zw > 5.0,
        "the wrong reference Beta(1,3) is not rejected (max |z| {zw:.2})"
    );
}

#[test]
fn implicit_zeros_on_the_projected_route() {
    // The same face sampled with the sparse projector: the LP on the projector's independent
    // rows finds the same dead forces, which are removed as columns.
    let net = row_scene([0.5; 3], 0.0, true, 8.0);
    let s = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        basis: run::BasisKind::Projected,
        ..settings(20_000)
    };
    let (setup, res) = check_run(&net, &s, 1e-12);
    assert_eq!(setup.nullspace.basis(), run::BasisKind::Projected);
    let dead: Vec<usize> = (0..net.n_forces())
        .filter(|&i| net.labels[i].as_deref() == Some("dead"))
        .collect();
    assert_eq!(setup.implicit_zeros, dead);
    assert_eq!(setup.nullspace.dimension, 2);
    assert_eq!(common::class(&res.classes, "dead").f_max_seen, 0.0);
    let chain = common::class(&res.classes, "chain");
    let (z, used) = common::max_abs_z(chain, chain_cdf(8.0, 2), 50);
    assert!(
        used >= 20 && z < 5.0,
        "projected: chain forces vs Beta(1,2): max |z| {z:.2} over {used} bins"
    );
    let (zw, _) = common::max_abs_z(chain, chain_cdf(8.0, 3), 50);
    assert!(zw > 5.0, "projected: Beta(1,3) not rejected ({zw:.2})");
}

#[test]
fn exactly_collinear_contacts_and_radii_ratio_ten() {
    // The middle disk is held by two exactly collinear contacts only; radii 0.5, 5, 0.5.
    // Branch lengths do not enter a total-force target, so the ensemble is the same simplex.
    let net = row_scene([0.5, 5.0, 0.5], 0.0, false, 8.0);
    let (setup, res) = check_run(&net, &settings(20_000), 1e-12);
    assert!(setup.implicit_zeros.is_empty());
    let chain = common::class(&res.classes, "chain");
    let (z, used) = common::max_abs_z(chain, chain_cdf(8.0, 2), 50);
    assert!(
        used >= 20 && z < 5.0,
        "radii ratio 10: max |z| = {z:.2} over {used} bins"
    );
    let (zw, _) = common::max_abs_z(chain, chain_cdf(8.0, 3), 50);
    assert!(zw > 5.0, "wrong reference not rejected ({zw:.2})");
}

#[test]
fn contact_angles_differing_by_1e_8_rad() {
    // Disk 1 raised by 5e-9: the two chain contacts make angles +-5e-9 rad with x (1e-8
    // apart); the top wall on disk 1 balances the tiny vertical components.
    let lift = 5e-9;
    let net = row_scene([0.5; 3], lift, false, 8.0);
    let (setup, res) = check_run(&net, &settings(20_000), 1e-12);
    assert!(setup.implicit_zeros.is_empty());
    // The arch force is exactly (f01 + f12) sin(a): check it on a chain state.
    let (_, run, _) = run::sample(net.clone(), &settings(100)).expect("sample");
    let f = &run.chains[0].f;
    let sin_a = lift / (1.0f64 + lift * lift).sqrt();
    let arch = (f[0] + f[1]) * sin_a;
    assert!(
        (f[8] - arch).abs() <= 1e-6 * arch,
        "arch force {} vs {arch}",
        f[8]
    );
    // The chain forces still follow Beta(1, 2) (the arch changes the simplex by ~1e-8).
    let chain = common::class(&res.classes, "chain");
    let (z, used) = common::max_abs_z(chain, chain_cdf(8.0, 2), 50);
    assert!(used >= 20 && z < 5.0, "max |z| = {z:.2}");
}

fn scaled(base: &ForceNetwork, lam: f64) -> ForceNetwork {
    let mut net = base.clone();
    for x in net.scale_rhs.iter_mut() {
        *x *= lam;
    }
    net.force_unit *= lam;
    net
}

#[test]
fn force_scales_2_pow_40_are_exactly_covariant() {
    // Scaling by a power of two is exact in floating point, and the LPs are solved in units of
    // the force scale, so every force of every sample is exactly lambda times the unscaled one:
    // means scale exactly and the histograms (in f/<f>) are identical.
    let base = shipped("snooker-6.json");
    let s = settings(2000);
    let (_, r1) = check_run(&base, &s, 1e-12);
    for lam in [2f64.powi(-40), 2f64.powi(40)] {
        let (_, r) = check_run(&scaled(&base, lam), &s, 1e-12);
        for (a, b) in r.classes.iter().zip(&r1.classes) {
            assert_eq!(
                a.mean,
                lam * b.mean,
                "class {}: <f> at lambda {lam:e}",
                a.name
            );
            let counts_a: Vec<u64> = a.bins.iter().map(|x| x.count).collect();
            let counts_b: Vec<u64> = b.bins.iter().map(|x| x.count).collect();
            assert_eq!(
                counts_a, counts_b,
                "class {}: histogram changes at lambda {lam:e}",
                a.name
            );
        }
    }
}

#[test]
fn force_scales_1e_minus_12_and_1e12_are_covariant() {
    // Non-binary scales round the right-hand sides; the chains then differ from the unscaled
    // ones by round-off that hit-and-run carries along (measured: 5.5e-9 relative in a class
    // mean after 2000 samples), so the check is: means scale to 1e-6 relative and every
    // histogram bin in f/<f> agrees to 1e-3 of the bin's count, far below the 5-sigma error.
    let base = shipped("snooker-6.json");
    let s = settings(2000);
    let (_, r1) = check_run(&base, &s, 1e-12);
    for lam in [1e-12, 1e12] {
        let (_, r) = check_run(&scaled(&base, lam), &s, 1e-12);
        for (a, b) in r.classes.iter().zip(&r1.classes) {
            let rel = (a.mean / lam / b.mean - 1.0).abs();
            assert!(
                rel < 1e-6,
                "class {}: <f> scales with relative error {rel:.2e} at lambda {lam:e}",
                a.name
            );
            for (x, y) in a.bins.iter().zip(&b.bins) {
                let dc = x.count.abs_diff(y.count) as f64;
                assert!(
                    dc <= 1e-3 * y.count as f64 + 2.0,
                    "class {}: bin count {} vs {} at lambda {lam:e}",
                    a.name,
                    x.count,
                    y.count
                );
            }
        }
    }
}

// ---------------------------------------------------------------- long chain

/// Runs one coordinate-move chain of `moves` moves on the 16x16 hexagonal lattice, checking
/// |A f - b|/|b| and the smallest force every sample, and compares P(f) of all forces over the
/// first and second half (20 bins, 10 batches per half).
fn long_chain(moves: u64) {
    let net = shipped("hexagonal-16x16.json");
    let s = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        moves: Some(MoveKind::Coordinate),
        exact_fmax_limit: 0,
        ..settings(100)
    };
    let setup = run::prepare(net, &s).expect("prepare");
    let p = &setup.polytope;
    let k = p.n_directions() as u64;
    let unit = setup.network.force_unit;
    let cs = ChainSettings {
        moves: MoveKind::Coordinate,
        resync_every: setup.chain.resync_every,
        reflect: 0.0,
    };
    let mut chain = p.start_chain(chain_rng(11, 0));
    let mut scratch = Scratch::default();
    chain
        .advance(p, &cs, 200 * k, &mut scratch)
        .expect("burn-in");
    let rows = setup.network.rows();
    let b = setup.network.rhs();
    let samples = (moves / k).max(400) / 20 * 20;
    let (nb, upper) = (20usize, 6.0 * unit);
    let nbatch = 20usize;
    let per_batch = samples / nbatch as u64;
    let mut hist = vec![vec![0u64; nb]; nbatch];
    let (mut worst_res, mut worst_min) = (0.0f64, f64::INFINITY);
    for t in 0..samples {
        chain.advance(p, &cs, k, &mut scratch).expect("advance");
        let batch = (t / per_batch) as usize;
        for &x in &chain.f {
            let bin = (x.max(0.0) / upper * nb as f64) as usize;
            if bin < nb {
                hist[batch][bin] += 1;
            }
        }
        if t % 64 == 0 || t + 1 == samples {
            let r = rows.relative_residual(&chain.f, &b);
            worst_res = worst_res.max(r);
        }
        worst_min = worst_min.min(chain.f.iter().cloned().fold(f64::INFINITY, f64::min));
    }
    assert!(worst_res < 1e-10, "|Af-b|/|b| reached {worst_res:.3e}");
    assert!(
        worst_min >= -1e-12 * unit,
        "a force reached {:.3e} <f>",
        worst_min / unit
    );
    assert!(
        chain.zero_chords * 10 < chain.moves,
        "stall: {} zero chords",
        chain.zero_chords
    );
    // Per half: mean and batch standard error of each bin's count per batch.
    let half = |h: usize| -> Vec<(f64, f64)> {
        let bs = &hist[h * nbatch / 2..(h + 1) * nbatch / 2];
        (0..nb)
            .map(|j| {
                let v: Vec<f64> = bs.iter().map(|x| x[j] as f64).collect();
                let m = v.iter().sum::<f64>() / v.len() as f64;
                let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
                (m, (var / v.len() as f64).sqrt())
            })
            .collect()
    };
    let (h1, h2) = (half(0), half(1));
    let z = |a: &[(f64, f64)], b: &[(f64, f64)], stretch: f64| -> f64 {
        (0..nb)
            .filter(|&j| a[j].0 > 100.0 && b[j].0 > 100.0)
            .map(|j| {
                let bj = b[j].0 * stretch.powi(j as i32);
                (a[j].0 - bj).abs() / (a[j].1.powi(2) + b[j].1.powi(2)).sqrt().max(1e-300)
            })
            .fold(0.0, f64::max)
    };
    let zz = z(&h1, &h2, 1.0);
    eprintln!("long chain: {} moves, max |z| halves {zz:.2}, |Af-b|/|b| {worst_res:.2e}, min f/<f> {:.2e}, drift {:.2e}", chain.moves, worst_min / unit, chain.max_drift);
    assert!(zz < 5.0, "P(f) of the two halves differ: max |z| = {zz:.2}");
    // A deliberately distorted second half (P(f) tilted by 2% per bin) must be told apart.
    let zw = z(&h1, &h2, 1.02);
    assert!(
        zw > 5.0,
        "the tilted reference is not rejected (max |z| {zw:.2})"
    );
}

/// CI size: as many moves as fit in about 30 s (about 9 us per coordinate move on the dense
/// 257-column basis, one core).
#[test]
fn long_chain_3e6_moves() {
    long_chain(3_000_000);
}

/// 1e7 moves: 0.9 s on the local route (`cargo test --release --test hard_cases -- --ignored long_chain_1e7`).
#[test]
#[ignore = "1e7 moves: about 1 s; run with --ignored"]
fn long_chain_1e7_moves() {
    long_chain(10_000_000);
}

/// 1e9 moves: 82 s measured on the local route (about 80 ns per move).
#[test]
#[ignore = "1e9 moves: about 90 s; run with --ignored"]
fn long_chain_1e9_moves() {
    long_chain(1_000_000_000);
}

// ---------------------------------------------------------------- empty or unbounded

#[test]
fn infeasible_anisotropy_is_reported() {
    // At angle 0 the anisotropy of the triangular lattice lies in [-1/2, 1]: -0.99 is impossible.
    let net = net_of(
        fne::geometry::generate::hexagonal_with_anisotropy(4, 4, 0.0, 1.0, -0.99).expect("gen"),
    );
    match run::prepare(net, &settings(100)) {
        Err(FneError::Infeasible(m)) => {
            assert!(m.contains("attractive") || m.contains("repulsive"), "{m}")
        }
        other => panic!("expected Infeasible, got {:?}", other.map(|s| s.interior)),
    }
}

#[test]
fn no_scale_row_is_unbounded() {
    let mut net = shipped("snooker-6.json");
    net.scale = fne::constraints::SparseRows::new(net.n_forces());
    net.scale_names.clear();
    net.scale_rhs.clear();
    match run::prepare(net, &settings(100)) {
        Err(FneError::Unbounded(m)) => assert!(m.contains("force scale"), "{m}"),
        other => panic!("expected Unbounded, got {:?}", other.map(|s| s.interior)),
    }
}

#[test]
fn disconnected_packings() {
    // (a) One unconfined cluster (two touching disks, no walls) with a total-force target:
    // balance forces the contact force to 0, so A f = b has no solution at all (not even
    // an attractive one): Inconsistent, reported before any LP.
    let free_pair = net_of_json(serde_json::json!({
        "format": "fne-packing", "version": 1, "dimension": 2,
        "particles": [{"position": [0.0, 0.0], "radius": 0.5}, {"position": [1.0, 0.0], "radius": 0.5}],
        "contacts": [{"i": 0, "j": 1}],
        "target": {"type": "total_force", "total": 1.0}
    }));
    match run::prepare(free_pair, &settings(100)) {
        Err(FneError::Inconsistent(m)) => assert!(m.contains("contradict"), "{m}"),
        other => panic!(
            "expected Inconsistent, got {:?}",
            other.map(|s| (s.interior, s.implicit_zeros, s.nullspace))
        ),
    }
    // (b) Two boxed clusters, the load fixed on a wall of the first only: the second cluster's
    // forces are not fixed by anything.
    let box_pair = |x0: f64, w: &str| {
        vec![
            serde_json::json!({"particle": if x0 == 0.0 {0} else {2}, "normal": [1.0, 0.0], "wall": format!("{w}-left")}),
            serde_json::json!({"particle": if x0 == 0.0 {1} else {3}, "normal": [-1.0, 0.0], "wall": format!("{w}-right")}),
        ]
    };
    let mut walls = box_pair(0.0, "a");
    walls.extend(box_pair(5.0, "b"));
    let two = serde_json::json!({
        "format": "fne-packing", "version": 1, "dimension": 2,
        "particles": [{"position": [0.0, 0.0], "radius": 0.5}, {"position": [1.0, 0.0], "radius": 0.5},
                      {"position": [5.0, 0.0], "radius": 0.5}, {"position": [6.0, 0.0], "radius": 0.5}],
        "contacts": [{"i": 0, "j": 1}, {"i": 2, "j": 3}],
        "walls": walls,
        "target": {"type": "wall_load", "wall": "a-left", "total": 1.0}
    });
    match run::prepare(net_of_json(two.clone()), &settings(100)) {
        Err(FneError::Unbounded(m)) => assert!(m.contains("can grow without limit"), "{m}"),
        other => panic!("expected Unbounded, got {:?}", other.map(|s| s.interior)),
    }
    // (c) The same two clusters with a total-force target: a valid ensemble (the load is
    // shared between the clusters), not an error.
    let mut shared = two;
    shared["target"] = serde_json::json!({"type": "total_force", "total": 1.0});
    let (setup, _) = check_run(&net_of_json(shared), &settings(500), 1e-12);
    assert_eq!(setup.nullspace.dimension, 1);
}

// ---------------------------------------------------------------- thin polytopes

/// The 4x4 lattice at angle 0 with the anisotropy row set to `tau * p`.
fn lattice_at(tau: f64) -> ForceNetwork {
    let mut net = net_of(
        fne::geometry::generate::hexagonal_with_anisotropy(4, 4, 0.0, 1.0, 0.5).expect("gen"),
    );
    assert_eq!(net.scale_names[1], "anisotropy*pressure");
    net.scale_rhs[1] = tau * net.scale_rhs[0];
    net
}

#[test]
fn tau_c_of_the_lattice_at_angle_0_is_one() {
    // Bond families at 0, 60, 120 degrees: anisotropy coefficient / pressure coefficient is
    // cos(2 theta) = 1, -1/2, -1/2, so the extremes are all load on the 0-degree chains (tau =
    // 1) and none on them (tau = -1/2). The LP agrees to its tolerance.
    let net = lattice_at(0.5);
    let p = net.scale_rhs[0];
    let (c, v) = net.scale.row(1);
    let aniso: Vec<(usize, f64)> = c.iter().cloned().zip(v.iter().cloned()).collect();
    let mut free = net.clone();
    free.scale = fne::constraints::SparseRows::new(net.n_forces());
    let (c0, v0) = net.scale.row(0);
    free.scale
        .push_row(c0.iter().cloned().zip(v0.iter().cloned()).collect());
    free.scale_rhs = vec![p];
    free.scale_names = vec!["pressure".into()];
    let st = fne::lp::interior::InteriorSettings::default();
    let hi = -fne::lp::interior::maximise(&free, &aniso, &st)
        .expect("lp")
        .objective
        / p;
    let neg: Vec<(usize, f64)> = aniso.iter().map(|&(i, x)| (i, -x)).collect();
    let lo = fne::lp::interior::maximise(&free, &neg, &st)
        .expect("lp")
        .objective
        / p;
    assert!((hi - 1.0).abs() < 1e-6, "tau_c max {hi}");
    assert!((lo + 0.5).abs() < 1e-6, "tau_c min {lo}");
}

#[test]
fn thin_polytopes_below_tau_c_sample() {
    for eps in [1e-3, 1e-6] {
        let (setup, _) = check_run(&lattice_at(1.0 - eps), &settings(1000), 1e-12);
        assert!(
            setup.implicit_zeros.is_empty(),
            "eps {eps:e}: nothing vanishes identically"
        );
        assert!(
            (setup.interior.margin_relative / eps - 1.0).abs() < 0.1,
            "margin {} at eps {eps:e}",
            setup.interior.margin_relative
        );
        assert_eq!(setup.nullspace.dimension, 15);
    }
}

#[test]
fn within_1e_9_of_tau_c_the_face_is_sampled() {
    // The slab is thinner than the interior-point tolerance (margin_rtol 1e-9): the 60 and
    // 120 degree bonds are pinned and the tau_c face is sampled; the anisotropy row then holds
    // to 1e-9 relative, which bounds the stated residual.
    let (setup, res) = check_run(&lattice_at(1.0 - 1e-9), &settings(1000), 1e-9);
    assert_eq!(setup.implicit_zeros.len(), 32);
    assert!(res.final_residual > 0.0);
}

#[test]
fn at_tau_c_the_face_is_the_simplex_of_row_forces() {
    // Exactly tau_c = 1: every 60/120-degree bond vanishes (32 implicit zeros); each of the 4
    // horizontal rows carries one common force F_r, and sum_r F_r is fixed: the face is a
    // 3-simplex, so F_r / sum ~ Beta(1, 3). Box 4 x 4 sqrt(3)/2, V = 8 sqrt(3); the pressure
    // row is sum_r 4 F_r r / (2 V) with r = 1, so p = 1 gives sum_r F_r = V / 2 = 4 sqrt(3).
    let net = lattice_at(1.0);
    let (setup, res) = check_run(&net, &settings(20_000), 1e-12);
    let bond0: Vec<usize> = (0..net.n_forces())
        .filter(|&i| net.labels[i].as_deref() == Some("bond0"))
        .collect();
    let mut zeros: Vec<usize> = (0..net.n_forces()).filter(|i| !bond0.contains(i)).collect();
    zeros.sort_unstable();
    assert_eq!(setup.implicit_zeros, zeros);
    assert_eq!(setup.nullspace.dimension, 3);
    let total = 4.0 * 3f64.sqrt();
    let bond = common::class(&res.classes, "bond0");
    let cdf = |k: i32| move |f: f64| 1.0 - (1.0 - (f / total).clamp(0.0, 1.0)).powi(k);
    let (z, used) = common::max_abs_z(bond, cdf(3), 50);
    assert!(
        used >= 20 && z < 5.0,
        "row forces vs Beta(1,3): max |z| {z:.2} over {used} bins"
    );
    let (zw, _) = common::max_abs_z(bond, cdf(4), 50);
    assert!(zw > 5.0, "wrong reference not rejected ({zw:.2})");
}

#[test]
fn beyond_tau_c_is_infeasible() {
    match run::prepare(lattice_at(1.0 + 1e-6), &settings(100)) {
        Err(FneError::Infeasible(_)) => {}
        other => panic!("expected Infeasible, got {:?}", other.map(|s| s.interior)),
    }
}
