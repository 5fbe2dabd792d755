//! Slow mode or bias? Samples jammed-256 with the dense and the patch directions and
//! starts patch chains from a late state of a dense chain (and the reverse), printing the
//! pooled var(f/<f>) of the non-pinned forces in blocks of sweeps.
//! `cargo run --release --example patch_start -- SCENE.json RADIUS STRIDE SWEEPS BLOCKS SEED`
use faer::Mat;
use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::nullspace::patches::PatchSettings;
use fne::run::{prepare, BasisKind, SampleSettings, Setup};
use fne::sample::{chain_rng, ChainState, Polytope, Scratch};
use std::path::Path;

fn setup(net: &ForceNetwork, basis: BasisKind, patches: PatchSettings) -> Setup {
    let mut s = SampleSettings {
        basis,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    s.numerics.patches = patches;
    prepare(net.clone(), &s).expect("setup")
}

/// var(f/<f>) over the free forces of one state.
fn m2(f: &[f64], free: &[usize]) -> f64 {
    let mean = free.iter().map(|&i| f[i]).sum::<f64>() / free.len() as f64;
    free.iter().map(|&i| (f[i] / mean).powi(2)).sum::<f64>() / free.len() as f64 - 1.0
}

/// Run `blocks` blocks of `sweeps` sweeps each; print the block means; return the state.
fn run(
    label: &str,
    s: &Setup,
    p: &Polytope,
    st: ChainState,
    sweeps: u64,
    blocks: usize,
    free: &[usize],
) -> ChainState {
    run_cov(label, s, p, st, sweeps, blocks, free, None).0
}

/// [`run`], also accumulating the covariance of the coordinates `Vᵀ f` (V orthonormal).
#[allow(clippy::too_many_arguments)]
fn run_cov(
    label: &str,
    s: &Setup,
    p: &Polytope,
    mut st: ChainState,
    sweeps: u64,
    blocks: usize,
    free: &[usize],
    v: Option<&[Vec<f64>]>,
) -> (ChainState, Mat<f64>) {
    let d = v.map(|v| v.len()).unwrap_or(0);
    let mut sum = vec![0.0; d];
    let mut sum2 = Mat::<f64>::zeros(d, d);
    let mut count = 0.0;
    let mut scratch = Scratch::default();
    let k = p.n_directions() as u64;
    let mut out = Vec::new();
    let t = std::time::Instant::now();
    for _ in 0..blocks {
        let mut acc = 0.0;
        for _ in 0..sweeps {
            st.advance(p, &s.chain, k, &mut scratch).expect("advance");
            acc += m2(&st.f, free);
            if let Some(v) = v {
                let c: Vec<f64> = v
                    .iter()
                    .map(|col| col.iter().zip(&st.f).map(|(a, b)| a * b).sum())
                    .collect();
                for i in 0..d {
                    sum[i] += c[i];
                    for j in 0..d {
                        sum2[(i, j)] += c[i] * c[j];
                    }
                }
                count += 1.0;
            }
        }
        out.push(acc / sweeps as f64);
    }
    let mean = out.iter().sum::<f64>() / out.len() as f64;
    let sd = (out.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (out.len() - 1) as f64).sqrt()
        / (out.len() as f64).sqrt();
    let blk: Vec<String> = out.iter().map(|x| format!("{x:.4}")).collect();
    println!(
        "{label}: var {mean:.4} +- {sd:.4} (blocks of {sweeps} sweeps, {} directions, {:.1} s): {}",
        k,
        t.elapsed().as_secs_f64(),
        blk.join(" ")
    );
    let cov = Mat::from_fn(d, d, |i, j| {
        sum2[(i, j)] / count - sum[i] * sum[j] / (count * count)
    });
    (st, cov)
}

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 7 {
        eprintln!("usage: patch_start SCENE.json RADIUS STRIDE SWEEPS BLOCKS SEED");
        std::process::exit(2);
    }
    let packing = Packing::load(Path::new(&a[1])).expect("scene");
    let net = ForceNetwork::from_packing(&packing).expect("network");
    let patches = PatchSettings {
        radius: a[2].parse().expect("radius"),
        stride: a[3].parse().expect("stride"),
        complement_radius: 0,
        ..Default::default()
    };
    let sweeps: u64 = a[4].parse().expect("sweeps");
    let blocks: usize = a[5].parse().expect("blocks");
    let seed: u64 = a[6].parse().expect("seed");
    let sd = setup(&net, BasisKind::Dense, patches);
    let sp = setup(&net, BasisKind::Patches, patches);
    let n = net.n_forces();
    let pinned: Vec<bool> = (0..n)
        .map(|i| sd.implicit_zeros.contains(&i) || net.pins.contains(&i))
        .collect();
    let free: Vec<usize> = (0..n).filter(|&i| !pinned[i]).collect();
    println!(
        "forces {n}, free {}, D {}, patch note: {}",
        free.len(),
        sd.nullspace.dimension,
        sp.nullspace.basis_note
    );
    let with_offset = |p: &Polytope, f: &[f64]| {
        Polytope::new(
            f.to_vec(),
            p.columns().expect("columns").clone(),
            p.inequalities.clone(),
            p.force_unit,
        )
    };
    if a.get(7).map(|x| x == "sv").unwrap_or(false) {
        sv_mode(&sd, &sp);
        return;
    }
    if a.get(7).map(|x| x == "starts").unwrap_or(false) {
        starts_mode(&sd, &sp, sweeps, blocks, seed, &free);
        return;
    }
    if a.get(7).map(|x| x == "cov").unwrap_or(false) {
        cov_mode(&sd, &sp, sweeps, blocks, seed, &free);
        return;
    }
    let d0 = sd.polytope.start_chain(chain_rng(seed, 0));
    let d_end = run(
        "dense from centre",
        &sd,
        &sd.polytope,
        d0,
        sweeps,
        blocks,
        &free,
    );
    let p0 = sp.polytope.start_chain(chain_rng(seed, 1));
    let p_end = run(
        "patch from centre",
        &sp,
        &sp.polytope,
        p0,
        sweeps,
        blocks,
        &free,
    );
    let pd = with_offset(&sp.polytope, &d_end.f);
    let st = pd.start_chain(chain_rng(seed, 2));
    run(
        "patch from the dense end state",
        &sp,
        &pd,
        st,
        sweeps,
        blocks,
        &free,
    );
    let dp = with_offset(&sd.polytope, &p_end.f);
    let st = dp.start_chain(chain_rng(seed, 3));
    run(
        "dense from the patch end state",
        &sd,
        &dp,
        st,
        sweeps,
        blocks,
        &free,
    );
}

/// Covariance of the null-space coordinates under the dense and the patch chains, in the
/// eigenbasis of the dense chain's covariance: per eigenvector u, u' C_patch u / u' C_dense u.
fn cov_mode(sd: &Setup, sp: &Setup, sweeps: u64, blocks: usize, seed: u64, free: &[usize]) {
    let dirs = sd.polytope.columns().expect("dense columns");
    let n = sd.polytope.n_forces();
    let v: Vec<Vec<f64>> = (0..dirs.len())
        .map(|k| {
            let mut x = vec![0.0; n];
            for (i, w) in dirs.col(k).entries() {
                x[i] = w;
            }
            x
        })
        .collect();
    let (_, cd) = run_cov(
        "dense",
        sd,
        &sd.polytope,
        sd.polytope.start_chain(chain_rng(seed, 0)),
        sweeps,
        blocks,
        free,
        Some(&v),
    );
    let (_, cp) = run_cov(
        "patch",
        sp,
        &sp.polytope,
        sp.polytope.start_chain(chain_rng(seed, 1)),
        sweeps,
        blocks,
        free,
        Some(&v),
    );
    let e = fne::nullspace::svd::svd_seq(cd.as_ref(), true, false).expect("svd");
    let d = v.len();
    for k in 0..d {
        let u: Vec<f64> = (0..d).map(|i| e.u[(i, k)]).collect();
        let q = |c: &Mat<f64>| -> f64 {
            (0..d)
                .map(|i| (0..d).map(|j| u[i] * c[(i, j)] * u[j]).sum::<f64>())
                .sum()
        };
        // the direction in force space: where it is large
        let mut x = vec![0.0; n];
        for (j, col) in v.iter().enumerate() {
            for i in 0..n {
                x[i] += u[j] * col[i];
            }
        }
        let mut idx: Vec<usize> = (0..n).collect();
        idx.sort_by(|&a, &b| x[b].abs().total_cmp(&x[a].abs()));
        let part = x.iter().map(|y| y.powi(4)).sum::<f64>().recip();
        println!(
            "eig {k}: dense {:.3e} patch {:.3e} ratio {:.3} | participation {part:.0} forces, largest {:?}",
            q(&cd),
            q(&cp),
            q(&cp) / q(&cd),
            &idx[..4]
        );
    }
}

/// `blocks` chains of `sweeps` sweeps from independent late states of one dense chain (2000
/// sweeps apart), with the patch and (control) the dense directions, and from the centre;
/// the mean of var(f/<f>) over the chains in windows of sweeps.
fn starts_mode(sd: &Setup, sp: &Setup, sweeps: u64, chains: usize, seed: u64, free: &[usize]) {
    let mut scratch = Scratch::default();
    let kd = sd.polytope.n_directions() as u64;
    let mut st = sd.polytope.start_chain(chain_rng(seed, 0));
    st.advance(&sd.polytope, &sd.chain, 2000 * kd, &mut scratch)
        .expect("advance");
    let mut states = Vec::new();
    for _ in 0..chains {
        st.advance(&sd.polytope, &sd.chain, 2000 * kd, &mut scratch)
            .expect("advance");
        states.push(st.f.clone());
    }
    let edges: Vec<u64> = [0u64, 10, 100, 1000, 10000, 100000, 1000000]
        .into_iter()
        .filter(|&e| e < sweeps)
        .chain([sweeps])
        .collect();
    let nw = edges.len() - 1;
    for (label, s, from_centre) in [
        ("patch", sp, false),
        ("dense", sd, false),
        ("patch from centre", sp, true),
        ("dense from centre", sd, true),
    ] {
        let mut per = vec![Vec::new(); nw];
        for (c, f) in states.iter().enumerate() {
            let p = if from_centre {
                s.polytope.clone()
            } else {
                Polytope::new(
                    f.clone(),
                    s.polytope.columns().expect("columns").clone(),
                    s.polytope.inequalities.clone(),
                    s.polytope.force_unit,
                )
            };
            let k = p.n_directions() as u64;
            let mut ch = p.start_chain(chain_rng(seed + 1000, c));
            for w in 0..nw {
                let mut acc = 0.0;
                for _ in edges[w]..edges[w + 1] {
                    ch.advance(&p, &s.chain, k, &mut scratch).expect("advance");
                    acc += m2(&ch.f, free);
                }
                per[w].push(acc / (edges[w + 1] - edges[w]) as f64);
            }
        }
        let cells: Vec<String> = (0..nw)
            .map(|w| {
                let x = &per[w];
                let m = x.iter().sum::<f64>() / x.len() as f64;
                let se = (x.iter().map(|y| (y - m).powi(2)).sum::<f64>()
                    / (x.len() - 1) as f64
                    / x.len() as f64)
                    .sqrt();
                format!("[{},{}): {m:.4} +- {se:.4}", edges[w], edges[w + 1])
            })
            .collect();
        println!("{label} ({} chains): {}", states.len(), cells.join(" | "));
    }
}

/// Singular values of the patch columns' coordinates `Vᵀ W` (V the dense orthonormal basis).
fn sv_mode(sd: &Setup, sp: &Setup) {
    let dv = sd.polytope.columns().expect("dense columns");
    let dp = sp.polytope.columns().expect("patch columns");
    let k = dp.n_sparse;
    let n = sd.polytope.n_forces();
    let v: Vec<Vec<f64>> = (0..dv.len())
        .map(|i| {
            let mut x = vec![0.0; n];
            for (r, w) in dv.col(i).entries() {
                x[r] = w;
            }
            x
        })
        .collect();
    let c = Mat::from_fn(dv.len(), k, |i, j| {
        dp.col(j).entries().map(|(r, w)| v[i][r] * w).sum::<f64>()
    });
    let e = fne::nullspace::svd::svd_seq(c.as_ref(), false, false).expect("svd");
    let sv: Vec<String> = e.s.iter().map(|x| format!("{x:.3e}")).collect();
    println!(
        "{k} patch columns, singular values of Vᵀ W: {}",
        sv.join(" ")
    );
    let nnz: Vec<usize> = (0..k).map(|j| dp.col(j).entries().count()).collect();
    println!("patch column sizes: {nnz:?}");
}
