//! Which modes are slow on the patch route? Runs one chain on a jammed packing with
//! `--basis patches` and prints the integrated autocorrelation time (Sokal's window) of the
//! class means, var(f/<f>), and the long-wavelength Fourier modes of the contact stress
//! (pressure and anisotropy, wave vectors (1,0), (0,1), (1,1), (2,0) in units of 2π/L).
//! `cargo run --release --example patch_modes -- SCENE.json BURN SWEEPS SEED [RADIUS STRIDE
//! [COMPLEMENT_RADIUS]]`; env REFLECT=P sets the over-relaxation (the CLI's auto is 0.9),
//! COARSE=K appends the null-space projections of the divergence-free stress waves with
//! |k|_inf <= K as dense directions (measured and not taken: docs/patches.md).
use fne::constraints::ForceNetwork;
use fne::geometry::{ContactKind, Packing};
use fne::nullspace::patches::PatchSettings;
use fne::nullspace::projector::{ProjectionWork, Projector, ProjectorSettings};
use fne::run::{prepare, BasisKind, SampleSettings};
use fne::sample::{chain_rng, Polytope, Scratch};
use std::path::Path;

/// Integrated autocorrelation time with Sokal's automatic window (c = 5).
fn tau_int(x: &[f64]) -> f64 {
    let n = x.len();
    let m = x.iter().sum::<f64>() / n as f64;
    let v = x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / n as f64;
    if v == 0.0 {
        return f64::NAN;
    }
    let mut tau = 1.0;
    for t in 1..n / 2 {
        let c = (0..n - t).map(|i| (x[i] - m) * (x[i + t] - m)).sum::<f64>() / ((n - t) as f64 * v);
        tau += 2.0 * c;
        if (t as f64) >= 5.0 * tau {
            break;
        }
    }
    tau
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        eprintln!("usage: patch_modes SCENE.json BURN SWEEPS SEED [RADIUS STRIDE]");
        std::process::exit(2);
    }
    let packing = Packing::load(Path::new(&a[1])).expect("scene");
    let net = ForceNetwork::from_packing(&packing).expect("network");
    let burn: u64 = a[2].parse().expect("burn");
    let sweeps: usize = a[3].parse().expect("sweeps");
    let seed: u64 = a[4].parse().expect("seed");
    let mut patches = PatchSettings::default();
    if a.len() >= 7 {
        patches.radius = a[5].parse().expect("radius");
        patches.stride = a[6].parse().expect("stride");
    }
    if a.len() >= 8 {
        patches.complement_radius = a[7].parse().expect("complement radius");
    }
    let mut s = SampleSettings {
        basis: BasisKind::Patches,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    s.numerics.patches = patches;
    let t0 = std::time::Instant::now();
    let setup = prepare(net.clone(), &s).expect("setup");
    println!(
        "setup {:.1} s: {}",
        t0.elapsed().as_secs_f64(),
        setup.nullspace.basis_note
    );
    // Contact midpoints (periodic: i's centre plus half the branch vector) and stress weights.
    let lbox = packing.periodic_box.clone().unwrap_or(vec![1.0, 1.0]);
    let n = net.n_forces();
    let mut feats: Vec<(String, Vec<f64>)> = Vec::new();
    let mut xy = vec![[0.0f64; 2]; n];
    let mut wp = vec![0.0; n];
    let mut wa = vec![0.0; n];
    for (k, c) in packing.contacts.iter().enumerate() {
        if let ContactKind::Interparticle { i, .. } = c.kind {
            for (d, x) in xy[k].iter_mut().enumerate() {
                *x = packing.positions[i][d] + 0.5 * c.branch_length * c.direction[d];
            }
            wp[k] = c.branch_length;
            wa[k] = c.branch_length
                * (c.direction[0] * c.direction[0] - c.direction[1] * c.direction[1]);
        }
    }
    for (kx, ky) in [(1, 0), (0, 1), (1, 1), (2, 0)] {
        for (wn, w) in [("p", &wp), ("a", &wa)] {
            for (tn, ph) in [("cos", 0.0), ("sin", std::f64::consts::FRAC_PI_2)] {
                let v: Vec<f64> = (0..n)
                    .map(|k| {
                        let arg = 2.0
                            * std::f64::consts::PI
                            * (kx as f64 * xy[k][0] / lbox[0] + ky as f64 * xy[k][1] / lbox[1]);
                        w[k] * (arg - ph).cos()
                    })
                    .collect();
                feats.push((format!("{wn} {tn} ({kx},{ky})"), v));
            }
        }
    }
    let classes = net.classes();
    let mut series: Vec<Vec<f64>> =
        vec![Vec::with_capacity(sweeps); feats.len() + classes.len() + 1];
    // COARSE=K: append the null-space projections of the divergence-free stress waves
    // (Airy function cos/sin(k.x), 0 < |k|_inf <= K, half plane) as dense directions.
    let coarse: i64 = std::env::var("COARSE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(0);
    let mut chain = setup.chain;
    if let Some(r) = std::env::var("REFLECT").ok().and_then(|v| v.parse().ok()) {
        chain.reflect = r;
    }
    let extra = if coarse > 0 {
        let proj = Projector::new(&net, &ProjectorSettings::default()).expect("projector");
        let mut work = ProjectionWork::default();
        let mut dirs = setup.polytope.columns().expect("columns").clone();
        assert!(dirs.dense, "mixed layout expected");
        let mut added = 0;
        for kx in 0..=coarse {
            for ky in -coarse..=coarse {
                if (kx == 0 && ky <= 0) || (kx, ky) == (0, 0) {
                    continue;
                }
                let (qx, qy) = (
                    2.0 * std::f64::consts::PI * kx as f64 / lbox[0],
                    2.0 * std::f64::consts::PI * ky as f64 / lbox[1],
                );
                let q2 = qx * qx + qy * qy;
                for ph in [0.0, std::f64::consts::FRAC_PI_2] {
                    // sigma = -cos(q.x - ph) (q_perp q_perp^T) / |q|^2, q_perp = (qy, -qx)
                    let mut g: Vec<f64> = packing
                        .contacts
                        .iter()
                        .enumerate()
                        .map(|(c, ct)| {
                            let u = &ct.direction;
                            let un = (qy * u[0] - qx * u[1]).powi(2) / q2;
                            let arg = qx * xy[c][0] + qy * xy[c][1] - ph;
                            -arg.cos() * un
                        })
                        .collect();
                    proj.project(&mut g, 1, &mut work).expect("project");
                    let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
                    g.iter_mut().for_each(|x| *x /= norm);
                    dirs.vals.extend_from_slice(&g);
                    dirs.col_ptr.push(dirs.vals.len());
                    added += 1;
                }
            }
        }
        println!("added {added} coarse stress-wave directions (|k|_inf <= {coarse})");
        Some(Polytope::new(
            setup.polytope.offset.clone(),
            dirs,
            setup.polytope.inequalities.clone(),
            setup.polytope.force_unit,
        ))
    } else {
        None
    };
    let p = extra.as_ref().unwrap_or(&setup.polytope);
    let k = p.n_directions() as u64;
    let mut st = p.start_chain(chain_rng(seed, 0));
    let mut scratch = Scratch::default();
    let t1 = std::time::Instant::now();
    for _ in 0..burn {
        st.advance(p, &chain, k, &mut scratch).expect("advance");
    }
    let tb = t1.elapsed().as_secs_f64();
    for _ in 0..sweeps {
        st.advance(p, &chain, k, &mut scratch).expect("advance");
        let f = &st.f;
        for (j, (_, v)) in feats.iter().enumerate() {
            series[j].push(v.iter().zip(f).map(|(a, b)| a * b).sum());
        }
        for (c, m) in classes.members.iter().enumerate() {
            let s: f64 = m.iter().map(|&i| f[i]).sum::<f64>() / m.len().max(1) as f64;
            series[feats.len() + c].push(s);
        }
        let mean = f.iter().sum::<f64>() / n as f64;
        let m2 = f.iter().map(|x| (x / mean).powi(2)).sum::<f64>() / n as f64 - 1.0;
        series[feats.len() + classes.len()].push(m2);
    }
    println!(
        "{} directions, burn-in {burn} sweeps {tb:.1} s, {sweeps} sweeps {:.1} s",
        k,
        t1.elapsed().as_secs_f64() - tb
    );
    let mut names: Vec<String> = feats.iter().map(|(n, _)| n.clone()).collect();
    names.extend(classes.names.iter().map(|c| format!("class mean {c}")));
    names.push("var(f/<f>)".into());
    for (name, x) in names.iter().zip(&series) {
        println!("tau_int {:8.1} sweeps  {name}", tau_int(x));
    }
}
