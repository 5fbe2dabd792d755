//! The random matrices: a packing's constraint system as a [`Template`] and one realization
//! of an ensemble's balance block ([`random_network`]).

use super::{kind_name, EnsembleSpec, RandomKind, StressRowsMode};
use crate::constraints::{ForceNetwork, SparseRows};
use crate::error::{FneError, Result};
use crate::geometry::Packing;
use crate::nullspace::{self, NullSpaceSettings};
use rand::RngExt;
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

/// A packing's constraint system with the facts the random ensembles keep.
#[derive(Debug, Clone)]
pub struct Template {
    /// The packing (its contacts give the topology of `directions`).
    pub packing: Packing,
    /// The packing's own network.
    pub network: ForceNetwork,
    /// Rank of the packing's balance block.
    pub balance_rank: usize,
    /// A maximal set of independent balance rows (their count is `balance_rank`).
    pub independent_rows: Vec<usize>,
}

impl Template {
    /// Build from a validated packing.
    pub fn new(packing: Packing) -> Result<Template> {
        let network = ForceNetwork::from_packing(&packing)?;
        let rtol = NullSpaceSettings::default().rank_rtol;
        let independent_rows = nullspace::independent_rows(&network.balance, rtol)?;
        let balance_rank = if network.balance.n_rows() == 0 {
            0
        } else {
            nullspace::dense_rank(&network.balance, rtol)?
        };
        if balance_rank != independent_rows.len() {
            return Err(FneError::Numerical {
                stage: "balance rank".into(),
                detail: format!(
                    "SVD rank {balance_rank} but {} independent rows by pivoted QR",
                    independent_rows.len()
                ),
            });
        }
        Ok(Template {
            packing,
            network,
            balance_rank,
            independent_rows,
        })
    }

    /// Number of forces.
    pub fn n_forces(&self) -> usize {
        self.network.n_forces()
    }
}

/// Seed of realization `r` (matrix stream and chain seed): splitmix64 of `seed` and `r`.
pub fn realization_seed(seed: u64, r: usize) -> u64 {
    let mut z = seed ^ (r as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// An isotropic random unit vector in `d` dimensions.
fn unit_vector(d: usize, rng: &mut Xoshiro256PlusPlus) -> Vec<f64> {
    loop {
        let v: Vec<f64> = (0..d)
            .map(|_| rng.sample::<f64, _>(StandardNormal))
            .collect();
        let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if n > 1e-12 {
            return v.into_iter().map(|x| x / n).collect();
        }
    }
}

/// One realization of the ensemble: the packing's network with its balance block replaced.
/// Scale rows, kinds, labels and `force_unit` are the packing's (for `none`: see the module
/// doc).
pub fn random_network(
    t: &Template,
    spec: &EnsembleSpec,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<ForceNetwork> {
    let mut net = t.network.clone();
    let n = net.n_forces();
    let law = || {
        spec.entries.ok_or_else(|| {
            FneError::setting(
                "entries",
                format!("kind {} needs an entry law", kind_name(spec.kind)),
            )
        })
    };
    if spec.stress_rows == StressRowsMode::Recompute && spec.kind != RandomKind::Directions {
        return Err(FneError::setting(
            "stress-rows",
            "recompute applies to kind directions only",
        ));
    }
    match spec.kind {
        RandomKind::Packing => {}
        RandomKind::Directions => {
            let mut p = t.packing.clone();
            for c in p.contacts.iter_mut() {
                c.direction = unit_vector(p.dimension, rng);
            }
            // from_packing puts +u on j, -u on i and +n on a wall contact's particle.
            let rebuilt = ForceNetwork::from_packing(&p)?;
            net.balance = rebuilt.balance;
            if spec.stress_rows == StressRowsMode::Recompute {
                net.scale = rebuilt.scale;
                net.scale_names = rebuilt.scale_names;
                net.scale_rhs = rebuilt.scale_rhs;
                net.force_unit = rebuilt.force_unit;
            }
        }
        RandomKind::Sparse => {
            let e = law()?;
            let mut b = SparseRows::new(n);
            for &r in &t.independent_rows {
                let (cols, _) = t.network.balance.row(r);
                b.push_row(cols.iter().map(|&c| (c, e.draw(rng))).collect());
            }
            net.balance = b;
            net.periodic = false;
        }
        RandomKind::Dense => {
            let e = law()?;
            let mut b = SparseRows::new(n);
            for _ in 0..t.balance_rank {
                b.push_row((0..n).map(|c| (c, e.draw(rng))).collect());
            }
            net.balance = b;
            net.periodic = false;
        }
        RandomKind::None => {
            let total = n as f64 * t.network.force_unit;
            let mut s = ForceNetwork::stress_only(n, total)?;
            s.name = format!("{} (none)", t.network.name);
            s.kinds = net.kinds.clone();
            s.labels = net.labels.clone();
            net = s;
        }
    }
    if spec.kind != RandomKind::Packing {
        net.name = format!("{} [{}]", t.network.name, spec.label());
    }
    Ok(net)
}
