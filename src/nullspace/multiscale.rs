//! Coarse ("multigrid") directions built from a local basis.
//!
//! With wheel moves alone a force network relaxes like a membrane: the wheel coefficients
//! `a_p` play the role of a height (Airy stress) field and the forces are its discrete
//! second differences, `f - f0 = W a`. A single-wheel move changes one height, so long
//! wavelengths relax slowly (a mode of wavelength `l` needs of order `l^4` sweeps), and the
//! class moments and the slowest forces inherit that time.
//!
//! The cure of multigrid Monte Carlo (Goodman & Sokal 1989) applies directly: add directions
//! that move a smooth bump of heights. For a centre particle `p` and a radius `s` (in contact
//! hops) the hat `phi_q = max(0, s - dist(p, q))` is, on a triangular lattice, the piecewise
//! linear finite-element hat of a coarse lattice of spacing `s`. Its second differences vanish
//! wherever `phi` is linear, so the direction `W phi` is non-zero only on the contacts that
//! straddle the hat's 12 kink lines: O(s) non-zeros, not O(s^2). All entries are integers, so
//! the interior cancellation is exact in floating point and `W phi` lies in null(A) as
//! exactly as the wheels do.
//!
//! Any fixed set of directions that contains a spanning set gives a valid hit-and-run chain
//! (each move is a uniform chord move; choosing the direction with fixed probabilities keeps
//! the uniform measure invariant), so the coarse columns are simply appended to the wheels and
//! every column stays equally likely. Levels `s = 2, 4, 8, ...` up to half the graph
//! eccentricity; centres are chosen greedily in particle order at mutual distance at least
//! `s`, so level `s` has about `N / s^2` columns of about `12 s` non-zeros: the coarse levels
//! add about a third to the columns and each coarse column is tried about once per sweep
//! (weighting coarse levels more was measured and costs more than it gains; docs/benchmarks.md).

use crate::nullspace::basis::Directions;
use serde::Serialize;
use std::collections::VecDeque;

/// One level of directions, as reported in summaries.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct LevelSummary {
    /// Hat radius in contact hops (1: the wheels themselves).
    pub radius: usize,
    /// Columns of this level.
    pub columns: usize,
    /// Mean non-zeros per column.
    pub mean_nnz: f64,
}

/// Breadth-first distances from `p`, up to `max_d` hops (`usize::MAX` beyond).
fn bfs(adj: &[Vec<usize>], p: usize, max_d: usize, dist: &mut [usize], seen: &mut Vec<usize>) {
    for &q in seen.iter() {
        dist[q] = usize::MAX;
    }
    seen.clear();
    let mut queue = VecDeque::new();
    dist[p] = 0;
    seen.push(p);
    queue.push_back(p);
    while let Some(q) = queue.pop_front() {
        let dq = dist[q];
        if dq == max_d {
            continue;
        }
        for &r in &adj[q] {
            if dist[r] == usize::MAX {
                dist[r] = dq + 1;
                seen.push(r);
                queue.push_back(r);
            }
        }
    }
}

/// Append up to `max_levels` levels of coarse hat columns to `wheels` (one column per
/// particle, column `p` = wheel of particle `p`; `ends` = the two particles of each force).
/// Returns the per-level summary, fine level first. With `max_levels == 0`, or a contact graph
/// too small for radius 2, `wheels` is returned unchanged.
pub fn add_coarse_levels(
    wheels: Directions,
    ends: &[[usize; 2]],
    max_levels: usize,
) -> (Directions, Vec<LevelSummary>) {
    let np = wheels.len();
    let n = wheels.n_forces;
    let fine = LevelSummary {
        radius: 1,
        columns: np,
        mean_nnz: wheels.nnz() as f64 / np.max(1) as f64,
    };
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); np];
    for &[i, j] in ends {
        if i < np && j < np {
            adj[i].push(j);
            adj[j].push(i);
        }
    }
    let mut dist = vec![usize::MAX; np];
    let mut seen = Vec::new();
    // Eccentricity of particle 0 bounds the useful radius.
    bfs(&adj, 0, usize::MAX - 1, &mut dist, &mut seen);
    let ecc = seen.iter().map(|&q| dist[q]).max().unwrap_or(0);
    let mut radii = Vec::new();
    let mut s = 2;
    while radii.len() < max_levels && 2 * s <= ecc {
        radii.push(s);
        s *= 2;
    }
    if radii.is_empty() {
        return (wheels, vec![fine]);
    }
    let mut d = wheels;
    let mut levels = vec![fine];
    let mut acc = vec![0.0f64; n];
    let mut touched: Vec<usize> = Vec::new();
    let mut blocked = vec![usize::MAX; np];
    for &s in &radii {
        let start_cols = d.len();
        let start_nnz = d.nnz();
        // Greedy centres: a particle is a centre unless a chosen centre is closer than s.
        for b in blocked.iter_mut() {
            *b = usize::MAX;
        }
        for p in 0..np {
            if blocked[p] != usize::MAX {
                continue;
            }
            bfs(&adj, p, s, &mut dist, &mut seen);
            for &q in &seen {
                let w = (s - dist[q]) as f64;
                if dist[q] < s {
                    blocked[q] = p;
                }
                if w == 0.0 {
                    continue;
                }
                let (rows, vals) = d.column(q);
                for (&c, &v) in rows.iter().zip(vals) {
                    let c = c as usize;
                    if acc[c] == 0.0 {
                        touched.push(c);
                    }
                    acc[c] += w * v;
                }
            }
            touched.sort_unstable();
            touched.dedup();
            for &c in &touched {
                if acc[c] != 0.0 {
                    d.rows.push(c as u32);
                    d.vals.push(acc[c]);
                }
                acc[c] = 0.0;
            }
            touched.clear();
            if d.rows.len() > *d.col_ptr.last().unwrap_or(&0) {
                d.col_ptr.push(d.rows.len());
            }
        }
        let cols = d.len() - start_cols;
        levels.push(LevelSummary {
            radius: s,
            columns: cols,
            mean_nnz: (d.nnz() - start_nnz) as f64 / cols.max(1) as f64,
        });
    }
    (d, levels)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::ForceNetwork;
    use crate::geometry::generate;
    use crate::geometry::Packing;
    use crate::nullspace::wheels::{endpoints, wheel_basis, LocalSettings};
    use std::path::Path;

    fn hex(l: usize) -> ForceNetwork {
        let file = generate::hexagonal(l, l, 0.0, 1.0).unwrap();
        let p = Packing::from_file(file, Path::new("hex")).unwrap();
        ForceNetwork::from_packing(&p).unwrap()
    }

    #[test]
    fn coarse_hats_lie_in_null_space_and_touch_only_their_kink_lines() {
        let net = hex(32);
        let b = wheel_basis(&net, &LocalSettings::default()).unwrap();
        let np = b.directions.len();
        let ends = endpoints(&net).unwrap();
        let (d, levels) = add_coarse_levels(b.directions, &ends, 8);
        // 32x32 torus: eccentricity 21, radii 2, 4, 8
        let radii: Vec<usize> = levels.iter().map(|l| l.radius).collect();
        assert_eq!(radii, vec![1, 2, 4, 8]);
        assert_eq!(levels.iter().map(|l| l.columns).sum::<usize>(), d.len());
        let rows = net.rows();
        for k in np..d.len() {
            let mut w = vec![0.0; net.n_forces()];
            let (r, v) = d.column(k);
            for (&i, &x) in r.iter().zip(v) {
                w[i as usize] = x;
            }
            let scale = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let aw = rows.mul_vec(&w);
            assert!(aw.iter().all(|x| x.abs() < 1e-13 * scale), "column {k}");
        }
        for l in &levels[1..] {
            // a hat of radius s covers ~3 s^2 particles (~9 s^2 contacts) but moves only the
            // contacts across its 12 kink lines: 12 s of them
            let s = l.radius as f64;
            assert!(
                (l.mean_nnz - 12.0 * s).abs() <= 1e-9,
                "radius {s}: {} non-zeros per column",
                l.mean_nnz
            );
            // centres at mutual distance >= s on a lattice of 1024 particles
            assert!(l.columns * l.radius * l.radius <= 2 * np, "{l:?}");
        }
    }

    #[test]
    fn no_coarse_levels_when_disabled_or_too_small() {
        let net = hex(4);
        let b = wheel_basis(&net, &LocalSettings::default()).unwrap();
        let ends = endpoints(&net).unwrap();
        let (d, levels) = add_coarse_levels(b.directions.clone(), &ends, 8);
        assert_eq!(levels.len(), 1, "{levels:?}");
        assert_eq!(d.nnz(), b.directions.nnz());
        let net = hex(32);
        let b = wheel_basis(&net, &LocalSettings::default()).unwrap();
        let ends = endpoints(&net).unwrap();
        let (d, levels) = add_coarse_levels(b.directions.clone(), &ends, 0);
        assert_eq!((levels.len(), d.len()), (1, 1024));
    }
}
