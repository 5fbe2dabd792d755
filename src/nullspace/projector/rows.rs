//! The rows the projector factors: the equality rows of a force network on its free forces,
//! scaled to unit norm, and the dependencies known without factoring.

use crate::constraints::{ForceNetwork, SparseRows};
use crate::error::{FneError, Result};

/// Equality rows restricted to the free forces and scaled to unit norm, with their
/// right-hand sides (scaled alike), the index in `ForceNetwork::rows()` of each, and the
/// number of balance rows (which come first).
pub(super) struct ScaledRows {
    pub(super) rows: SparseRows,
    pub(super) rhs: Vec<f64>,
    pub(super) origin: Vec<usize>,
    pub(super) n_balance: usize,
}

impl ScaledRows {
    /// The balance and scale rows of `net` on the forces not `pinned`; rows without a free
    /// force are left out ([`FneError::Inconsistent`] if their right-hand side is not 0).
    pub(super) fn of(net: &ForceNetwork, pinned: &[bool]) -> Result<ScaledRows> {
        let n = net.n_forces();
        let mb = net.balance.n_rows();
        let mut rows = SparseRows::new(n);
        let mut rhs = Vec::new();
        let mut origin = Vec::new();
        let mut n_balance = 0;
        for (block, r0, bvals) in [
            (&net.balance, 0, None),
            (&net.scale, mb, Some(&net.scale_rhs)),
        ] {
            for r in 0..block.n_rows() {
                let b = bvals.map_or(0.0, |v| v[r]);
                let (c, v) = block.row(r);
                let entries: Vec<(usize, f64)> = c
                    .iter()
                    .zip(v)
                    .filter(|(&j, _)| !pinned[j])
                    .map(|(&j, &x)| (j, x))
                    .collect();
                let norm = entries.iter().map(|e| e.1 * e.1).sum::<f64>().sqrt();
                if norm.is_nan() || norm <= 0.0 {
                    if b != 0.0 {
                        return Err(FneError::Inconsistent(format!(
                            "equality row {} has right-hand side {b:e} but no free force",
                            r0 + r
                        )));
                    }
                    continue;
                }
                rows.push_row(entries.into_iter().map(|(j, x)| (j, x / norm)).collect());
                rhs.push(b / norm);
                origin.push(r0 + r);
                if r0 == 0 {
                    n_balance += 1;
                }
            }
        }
        Ok(ScaledRows {
            rows,
            rhs,
            origin,
            n_balance,
        })
    }

    /// These rows without the ones marked in `drop`; a kept row counts as a balance row
    /// when its index here is below `n_balance`.
    pub(super) fn without(&self, drop: &[bool], n_balance: usize) -> ScaledRows {
        let mut r2 = SparseRows::new(self.rows.n_cols);
        let (mut b2, mut o2) = (Vec::new(), Vec::new());
        let mut nb = 0;
        for (k, &dropped) in drop.iter().enumerate().take(self.rows.n_rows()) {
            if dropped {
                continue;
            }
            let (c, v) = self.rows.row(k);
            r2.push_row(c.iter().cloned().zip(v.iter().cloned()).collect());
            b2.push(self.rhs[k]);
            o2.push(self.origin[k]);
            if k < n_balance {
                nb += 1;
            }
        }
        ScaledRows {
            rows: r2,
            rhs: b2,
            origin: o2,
            n_balance: nb,
        }
    }

    /// Known dependencies: in a packing without walls (periodic) every contact enters the
    /// balance of its two particles with opposite signs, so each component of the balance
    /// rows sums to zero and one particle's d rows (the last one's) are redundant.
    pub(super) fn known_dependent(&self, net: &ForceNetwork) -> Vec<bool> {
        let d = net.dimension.max(1);
        let origin = &self.origin;
        let n_balance = self.n_balance;
        let mut drop = vec![false; self.rows.n_rows()];
        if net.periodic && balance_sums_vanish(net) {
            if let Some(last) = origin[..n_balance].last().map(|&r| r / d) {
                for (k, &o) in origin[..n_balance].iter().enumerate() {
                    if o / d == last {
                        drop[k] = true;
                    }
                }
            }
        }
        drop
    }
}

/// Whether every component of the balance rows sums to zero over the particles, column by
/// column (up to 1e-14 of the column's largest entry): then the rows of any one particle are
/// minus the sum of the others.
fn balance_sums_vanish(net: &ForceNetwork) -> bool {
    let d = net.dimension;
    if d == 0 {
        return false;
    }
    let n = net.n_forces();
    let mut sum = vec![0.0; n * d];
    let mut big = vec![0.0f64; n];
    for r in 0..net.balance.n_rows() {
        let alpha = r % d;
        let (c, v) = net.balance.row(r);
        for (&j, &x) in c.iter().zip(v) {
            sum[j * d + alpha] += x;
            big[j] = big[j].max(x.abs());
        }
    }
    (0..n).all(|j| (0..d).all(|a| sum[j * d + a].abs() <= 1e-14 * big[j]))
}
