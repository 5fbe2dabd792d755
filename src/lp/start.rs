//! Start points and equality rows without an LP: the class-uniform solution of `A f = b`
//! (exact on lattices, where it is the symmetric interior point) and the independent
//! equality rows of a periodic packing without a dense rank decision.

use crate::constraints::ForceNetwork;
use faer::prelude::Solve;
use faer::Mat;

/// A solution of `A f = b` that is constant on each group of forces sharing a label (first
/// trying one constant for all forces), found by least squares over the few constants; it is
/// returned with its relative residual `|A f - b| / |b|` when every row is solved to a
/// relative backward error `|(A f - b)_r| / (sum_c |A_rc f_c| + |b_r|) <= tol` and every
/// constant is strictly positive. On a triangular lattice at isotropic stress all forces are
/// equal; with an anisotropy the three bond directions carry three different constants.
pub fn class_uniform_point(net: &ForceNetwork, tol: f64) -> Option<(Vec<f64>, f64)> {
    let n = net.n_forces();
    let rows = net.rows();
    let b = net.rhs();
    let bnorm = b
        .iter()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    let mut labels: Vec<Option<String>> = Vec::new();
    let group: Vec<usize> = net
        .labels
        .iter()
        .map(|l| match labels.iter().position(|x| x == l) {
            Some(k) => k,
            None => {
                labels.push(l.clone());
                labels.len() - 1
            }
        })
        .collect();
    let candidates: Vec<(usize, Vec<usize>)> = vec![(1, vec![0; n]), (labels.len(), group)];
    for (k, g) in candidates {
        if k == 0 || k > 16 {
            continue;
        }
        // M = A [1_g1 ... 1_gk], m x k
        let m = rows.n_rows();
        let mut mm = vec![0.0; m * k];
        for r in 0..m {
            let (cols, vals) = rows.row(r);
            for (&c, &v) in cols.iter().zip(vals) {
                mm[r * k + g[c]] += v;
            }
        }
        let mut ata = Mat::<f64>::zeros(k, k);
        let mut atb = Mat::<f64>::zeros(k, 1);
        for r in 0..m {
            for i in 0..k {
                atb[(i, 0)] += mm[r * k + i] * b[r];
                for j in 0..k {
                    ata[(i, j)] += mm[r * k + i] * mm[r * k + j];
                }
            }
        }
        let t = ata.partial_piv_lu().solve(&atb);
        let tv: Vec<f64> = (0..k).map(|i| t[(i, 0)]).collect();
        if !tv.iter().all(|x| x.is_finite() && *x > 0.0) {
            continue;
        }
        let f: Vec<f64> = g.iter().map(|&gi| tv[gi]).collect();
        let af = rows.mul_vec(&f);
        let res = af
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
            / bnorm;
        // Row-wise backward error: round-off in the contact directions of a large lattice
        // adds up in |A f - b| over 10^5 rows, but each row is solved to a few ulps.
        let backward = (0..m)
            .map(|r| {
                let (cols, vals) = rows.row(r);
                let scale: f64 = cols
                    .iter()
                    .zip(vals)
                    .map(|(&c, &v)| (v * f[c]).abs())
                    .sum::<f64>()
                    + b[r].abs();
                (af[r] - b[r]).abs() / scale.max(f64::MIN_POSITIVE)
            })
            .fold(0.0f64, f64::max);
        if backward <= tol {
            return Some((f, res));
        }
    }
    None
}

/// Independent equality rows of a periodic packing without a dense rank decision: the
/// balance rows minus the last particle's d rows (their sum over all particles vanishes),
/// then the scale/stress rows and pins. Valid when the balance block has rank dN - d and
/// the stress rows are independent of it (checked by [`crate::nullspace::wheels::wheel_basis`]).
pub fn reduced_equalities(net: &ForceNetwork) -> (Vec<Vec<(usize, f64)>>, Vec<f64>) {
    let rows = net.rows();
    let rhs = net.rhs();
    let mb = net.balance.n_rows();
    let skip = if net.periodic { net.dimension } else { 0 };
    let mut eq = Vec::new();
    let mut r_out = Vec::new();
    for (r, &b) in rhs.iter().enumerate().take(rows.n_rows()) {
        if r + skip >= mb && r < mb {
            continue;
        }
        let (c, v) = rows.row(r);
        eq.push(c.iter().cloned().zip(v.iter().cloned()).collect());
        r_out.push(b);
    }
    (eq, r_out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::test_fixtures::hex;

    #[test]
    fn class_uniform_point_solves_anisotropic_target() {
        let net = hex(6, 6, 0.0);
        let (f, res) = class_uniform_point(&net, 1e-12).unwrap();
        assert!(res < 1e-13);
        assert!(f.iter().all(|&x| (x - 1.0 / 3f64.sqrt()).abs() < 1e-12));
        let net = hex(6, 6, 0.2);
        let (f, res) = class_uniform_point(&net, 1e-12).unwrap();
        assert!(res < 1e-12);
        let mut distinct: Vec<f64> = f.clone();
        distinct.sort_by(|a, b| a.partial_cmp(b).unwrap());
        distinct.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        assert_eq!(
            distinct.len(),
            3,
            "three bond classes, three forces: {distinct:?}"
        );
        // reduced rows are independent: as many as the rank
        let (eq, _) = reduced_equalities(&net);
        assert_eq!(eq.len(), 2 * 36 - 2 + 3);
    }
}
