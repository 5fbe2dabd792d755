//! The sampling pipeline against exact results: the 3-ball triangle (Sec. 6.4.1), the 6-ball
//! triangle's force maxima and tail exponents (Sec. 6.4.2), and the hexagonal packing's mean
//! force (Eq. 6.2.9) and invariants.

mod common;
use common::{class, max_abs_z};
use fne::lp::interior::{face_dimension, maximise, InteriorSettings};
use fne::run::{prepare, sample, SampleSettings};
use fne::sample::{chain_rng, Scratch};

const S3: f64 = 1.7320508075688772;

#[test]
fn three_ball_has_dimension_two_and_contains_the_uniform_solution() {
    let net = common::shipped_network("snooker-3.json");
    let setup = prepare(net.clone(), &SampleSettings::default()).unwrap();
    assert_eq!(setup.nullspace.n_forces, 9);
    assert_eq!(setup.nullspace.rank, 7);
    assert_eq!(setup.nullspace.dimension, 2);
    // wall forces 1, interparticle sqrt(3)/3 solves A f = b with every force > 0
    let f: Vec<f64> = net
        .kinds
        .iter()
        .map(|k| match k {
            fne::constraints::ForceKind::Wall => 1.0,
            fne::constraints::ForceKind::Interparticle => S3 / 3.0,
        })
        .collect();
    let r = net.rows().mul_vec(&f);
    for (x, b) in r.iter().zip(net.rhs()) {
        assert!(
            (x - b).abs() < 1e-12,
            "uniform solution violates a row: {x} vs {b}"
        );
    }
    // and the uniform solution is also the max-min-force point: margin sqrt(3)/3
    assert!((setup.interior.margin - S3 / 3.0).abs() < 1e-7);
}

fn three_ball_run() -> fne::run::RunResults {
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 50_000,
        seed: 11,
        ..Default::default()
    };
    sample(common::shipped_network("snooker-3.json"), &settings)
        .unwrap()
        .2
}

#[test]
fn three_ball_interparticle_density_is_linear_and_wall_density_is_a_tent() {
    let res = three_ball_run();
    // interparticle: P(f) = (2/3)(sqrt3 - f) on [0, sqrt3]; CDF (2/3)(sqrt3 f - f^2/2)
    let ip = class(&res.classes, "interparticle");
    let cdf = |f: f64| {
        let f = f.clamp(0.0, S3);
        (2.0 / 3.0) * (S3 * f - f * f / 2.0)
    };
    let (z, used) = max_abs_z(ip, cdf, 50);
    assert!(used >= 30, "{used} bins");
    assert!(
        z < 5.0,
        "interparticle P(f) deviates from (2/3)(sqrt3 - f) by {z:.2} sigma"
    );
    // wrong slope: P(f) = c (sqrt3 - f)^2 (the n = 4 Boltzmann law) must be rejected
    let wrong = |f: f64| 1.0 - (1.0 - f.clamp(0.0, S3) / S3).powi(3);
    let (zw, _) = max_abs_z(ip, wrong, 50);
    assert!(zw > 5.0, "wrong interparticle law not rejected ({zw:.2})");

    // wall: f1 = lambda7 + 2 lambda9 on the uniform triangle of Fig. 6.3, a tent on [0, 2]:
    // P(f) = f on [0,1], 2 - f on [1,2].
    let wall = class(&res.classes, "wall");
    let tent = |f: f64| {
        let f = f.clamp(0.0, 2.0);
        if f <= 1.0 {
            f * f / 2.0
        } else {
            1.0 - (2.0 - f).powi(2) / 2.0
        }
    };
    let (z, used) = max_abs_z(wall, tent, 50);
    assert!(used >= 30, "{used} bins");
    assert!(z < 5.0, "wall P(f) deviates from the tent by {z:.2} sigma");
    // wrong: uniform on [0, 2]
    let (zw, _) = max_abs_z(wall, |f: f64| f.clamp(0.0, 2.0) / 2.0, 50);
    assert!(zw > 5.0, "uniform wall law not rejected ({zw:.2})");
    // means are fixed exactly by the rows: walls 1, interparticle sqrt3/3
    assert!((wall.mean - 1.0).abs() < 1e-12);
    assert!((ip.mean - S3 / 3.0).abs() < 1e-12);
}

#[test]
fn six_ball_sampled_maxima_approach_the_lp_maxima() {
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 50_000,
        seed: 5,
        ..Default::default()
    };
    let (setup, _, res) = sample(common::shipped_network("snooker-6.json"), &settings).unwrap();
    assert_eq!(setup.nullspace.dimension, 5);
    assert_eq!(setup.nullspace.n_forces, 18);
    for name in ["typeI", "typeII", "boundary"] {
        let c = class(&res.classes, name);
        let exact = c
            .f_max_exact
            .expect("exact maxima are computed for small scenes");
        assert!(
            c.f_max_seen <= exact * (1.0 + 1e-9),
            "{name}: sampled {} above the LP maximum {exact}",
            c.f_max_seen
        );
        assert!(
            c.f_max_seen >= 0.85 * exact,
            "{name}: sampled max {} far below LP max {exact}",
            c.f_max_seen
        );
    }
}

/// Near its maximum a force's density vanishes as (f_max - f)^(D-1-k). The survival function
/// P(f_max - f < delta) ~ delta^(D-k); conditional on the window delta0, y = gap/delta0 has
/// density e y^(e-1), e = D - k, whose maximum-likelihood estimate is -1/<ln y>.
#[test]
fn six_ball_force_tails_vanish_with_the_face_dimension_exponent() {
    let net = common::shipped_network("snooker-6.json");
    let settings = SampleSettings::default();
    let setup = prepare(net.clone(), &settings).unwrap();
    let d = setup.nullspace.dimension;
    let fm = setup.force_max.clone().unwrap();
    let is = InteriorSettings::default();
    let members = setup.classes.members[setup
        .classes
        .names
        .iter()
        .position(|n| n == "typeI")
        .unwrap()]
    .clone();
    // every type I force is maximal at a vertex (k = 0)
    for &i in &members {
        let sol = maximise(&net, &[(i, 1.0)], &is).unwrap();
        assert!((sol.x[i] - fm[i]).abs() < 1e-7);
        assert_eq!(
            face_dimension(&net, &[(i, 1.0)], fm[i], &is).unwrap(),
            0,
            "force {i}"
        );
    }
    let expected = d as f64; // survival exponent D - k, with k = 0
    let delta0 = 0.25;
    let n_batches = 20;
    let per_batch = 100_000;
    let mut st = setup.polytope.start_chain(chain_rng(21, 0));
    let mut s = Scratch::default();
    st.advance(&setup.polytope, &setup.chain, 2000, &mut s)
        .unwrap();
    let mut estimates = Vec::new();
    let (mut sum_ln, mut count) = (0.0, 0usize);
    for _ in 0..n_batches {
        let (mut bl, mut bc) = (0.0, 0usize);
        for _ in 0..per_batch {
            st.advance(&setup.polytope, &setup.chain, 5, &mut s)
                .unwrap();
            for &i in &members {
                let g = (fm[i] - st.f[i]) / fm[i];
                if g < delta0 {
                    bl += (g.max(1e-300) / delta0).ln();
                    bc += 1;
                }
            }
        }
        estimates.push(-(bc as f64) / bl);
        sum_ln += bl;
        count += bc;
    }
    let e_hat = -(count as f64) / sum_ln;
    let m = estimates.len() as f64;
    let mu = estimates.iter().sum::<f64>() / m;
    let se = (estimates.iter().map(|x| (x - mu).powi(2)).sum::<f64>() / (m - 1.0) / m).sqrt();
    println!("type I survival exponent near f_max: {e_hat:.3} +- {se:.3} from {count} samples (expected D - k = {expected})");
    assert!(count > 5000, "only {count} samples in the tail window");
    assert!(
        (e_hat - expected).abs() < 5.0 * se,
        "tail exponent {e_hat:.3} +- {se:.3}, expected {expected}"
    );
    // the cubic guide line of Fig. 6.6 (density exponent 3, survival 4) and exponent 6 are rejected
    for wrong in [expected - 1.0, expected + 1.0] {
        assert!(
            (e_hat - wrong).abs() > 5.0 * se,
            "wrong exponent {wrong} not rejected: {e_hat:.3} +- {se:.3}"
        );
    }
}

#[test]
fn hexagonal_mean_force_follows_from_the_stress_and_every_sample_is_balanced_and_repulsive() {
    let net = common::shipped_network("hexagonal-16x16.json");
    let settings = SampleSettings {
        samples_per_chain: 400,
        n_batches: 20,
        burn_in_sweeps: 20,
        burn_in_rule: fne::run::BurnInRule::Fixed,
        ..Default::default()
    };
    let setup = prepare(net.clone(), &settings).unwrap();
    assert_eq!(
        setup.nullspace.balance_rank,
        2 * 256 - 2,
        "periodic balance block has d dependencies"
    );
    assert_eq!(setup.nullspace.dimension, 3 * 256 - (2 * 256 - 2) - 3);
    // Eq. 6.2.9: sum_c f_c r_c = V tr(sigma) = V 2p; all r = 1 so <f> = 2 p V / (3N)
    let v = 16.0 * 16.0 * 3f64.sqrt() / 2.0;
    let expected_mean = 2.0 * 1.0 * v / (3.0 * 256.0);
    let rows = net.rows();
    let b = net.rhs();
    let mut st = setup.polytope.start_chain(chain_rng(2, 0));
    let mut s = Scratch::default();
    let k = setup.polytope.n_directions() as u64;
    let mut worst_res: f64 = 0.0;
    let mut worst_neg: f64 = 0.0;
    let mut mean_sum = 0.0;
    let n_samples = 300;
    for _ in 0..n_samples {
        st.advance(&setup.polytope, &setup.chain, k, &mut s)
            .unwrap();
        let res = rows.relative_residual(&st.f, &b);
        worst_res = worst_res.max(res);
        worst_neg = worst_neg.min(st.f.iter().cloned().fold(f64::INFINITY, f64::min));
        mean_sum += st.f.iter().sum::<f64>() / st.f.len() as f64;
    }
    assert!(
        worst_res < 1e-9,
        "A f = b violated by {worst_res:e} (relative)"
    );
    assert!(
        worst_neg >= -1e-12 * expected_mean,
        "a force reached {worst_neg:e}"
    );
    let mean = mean_sum / n_samples as f64;
    assert!(
        (mean - expected_mean).abs() < 1e-9 * expected_mean,
        "<f> = {mean}, Eq. 6.2.9 gives {expected_mean}"
    );
}
