//! Patch self-stresses: local bases of null(A) for disordered (jammed) packings, where no
//! wheel closes but every region of a few hundred particles is over-constrained.
//!
//! A *patch* is the ball of `radius` contact hops around a seed particle; seeds are chosen
//! greedily in particle order, each at more than `stride` hops from the earlier ones, until
//! every particle with a contact is within `stride` hops of a seed. The patch's self-stresses
//! are the null space of A restricted to the patch's contacts (both ends in the ball; the
//! rows they touch: the patch particles' balance rows and the stress/scale rows), by a
//! sequential SVD ([`crate::nullspace::svd`]); each is a vector of null(A) supported inside
//! the patch, exactly (no geometry enters: a patch that wraps the periodic box keeps only
//! the self-stresses that also satisfy the stress rows). Every column is verified like a
//! wheel ([`crate::nullspace::wheels`]: relative residual on the balance and stress rows at
//! most `residual_tol`).
//!
//! Measured on the jammed 4096-disk packing (`fne generate jammed --n 4096 --seed 1`, z =
//! 4.34, D = 683; scripts/patch_selfstress.py, square patches): a patch of 1/8 of the box
//! side (66 particles) holds no self-stress, 1/4 (259 particles) 3-18, 3/8 (578) 40-48;
//! patches of side 1/4 on a grid of stride 1/16 (2639 columns of ~350 non-zeros) span all
//! of null(A). The columns are redundant and not orthogonal; coordinate hit-and-run along
//! them, with the orthonormal complement of their span ([`crate::nullspace::mixed`]), is a
//! fixed mixture of uniform-chord kernels along directions spanning null(A), hence exact.

use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::nullspace::svd::svd_seq;
use crate::nullspace::wheels::{endpoints, keep_verified, LocalSettings};
use crate::nullspace::DEFAULT_RANK_RTOL;
use faer::Mat;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Default patch radius, in contact hops.
pub const DEFAULT_PATCH_RADIUS: usize = 8;
/// Default least hop distance between seeds.
pub const DEFAULT_PATCH_STRIDE: usize = 4;

/// Least singular value of the patch columns' coordinates (unit columns) for a direction of
/// their span to be left to them; the weaker ones join the complement
/// ([`crate::nullspace::mixed::mixed_basis_from`]). Measured on jammed-256 at the defaults
/// (radius 8, stride 4; `fne sample geometries/jammed-256.json --basis patches --reflect 0
/// --rounding off --chains 2 --samples 40000`): threshold 0 / 0.1 / 0.3 / 0.5 leave 20 / 18 /
/// 15 / 12 of the 27 columns' dimensions to them; slowest-force ESS 40 (at 0.1) / 238 / 539,
/// ESS of <f^2> 480 / 863 / 1269 (dense: 680 and 988). A larger threshold moves more of the
/// work to dense columns, which is what the patch route is meant to avoid on large packings.
pub const PATCH_MIN_COVERAGE: f64 = 0.3;

/// How patches are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PatchSettings {
    /// Radius of a patch in contact hops (>= 1). Default [`DEFAULT_PATCH_RADIUS`].
    pub radius: usize,
    /// Seeds are more than this many hops apart (>= 1). Default [`DEFAULT_PATCH_STRIDE`].
    pub stride: usize,
    /// Radius in contact hops of the regions that localise the dense complement
    /// ([`crate::nullspace::localize`]); 0 keeps it dense. Default
    /// [`crate::nullspace::localize::DEFAULT_LOCALIZE_RADIUS`]; checkpoints without the
    /// field read 0 (the complement they were sampled with).
    #[serde(default)]
    pub complement_radius: usize,
    /// Least singular value of the columns' coordinates (unit columns) for a direction of
    /// their span to be left to them; the weaker directions join the dense complement
    /// (finite, >= 0; 0 keeps every direction of rank). Default [`PATCH_MIN_COVERAGE`]
    /// (also the serde default: settings without the field mean 0.3).
    pub min_coverage: f64,
}

impl Default for PatchSettings {
    fn default() -> Self {
        PatchSettings {
            radius: DEFAULT_PATCH_RADIUS,
            stride: DEFAULT_PATCH_STRIDE,
            complement_radius: crate::nullspace::localize::DEFAULT_LOCALIZE_RADIUS,
            min_coverage: PATCH_MIN_COVERAGE,
        }
    }
}

impl PatchSettings {
    /// [`FneError::Setting`] naming the first field out of range.
    pub fn validate(&self) -> Result<()> {
        if self.radius == 0 {
            return Err(FneError::setting(
                "patches.radius",
                "must be at least 1 hop",
            ));
        }
        if self.stride == 0 {
            return Err(FneError::setting(
                "patches.stride",
                "must be at least 1 hop",
            ));
        }
        if !(self.min_coverage.is_finite() && self.min_coverage >= 0.0) {
            return Err(FneError::setting(
                "patches.min_coverage",
                format!("must be finite and >= 0, not {}", self.min_coverage),
            ));
        }
        Ok(())
    }
}

/// The verified patch self-stresses of a packing.
#[derive(Debug, Clone, Default)]
pub struct PatchSelfStresses {
    /// The seed particle of each column.
    pub seeds: Vec<usize>,
    /// The columns: (force, value) sorted by force, unit length.
    pub columns: Vec<Vec<(usize, f64)>>,
    /// Patches laid out (including those without a self-stress).
    pub patches: usize,
    /// Largest relative residual of a kept column on the balance rows.
    pub residual_balance: f64,
    /// Largest relative residual of a kept column on the stress/scale rows.
    pub residual_scale: f64,
}

/// Particles within `radius` hops of `seed` (BFS over `adj`), marking them in `mark` with
/// `stamp`; returns them in BFS order.
fn ball(
    seed: usize,
    radius: usize,
    adj: &[Vec<usize>],
    mark: &mut [usize],
    stamp: usize,
) -> Vec<usize> {
    let mut out = vec![seed];
    let mut queue = VecDeque::from([(seed, 0usize)]);
    mark[seed] = stamp;
    while let Some((p, h)) = queue.pop_front() {
        if h == radius {
            continue;
        }
        for &q in &adj[p] {
            if mark[q] != stamp {
                mark[q] = stamp;
                out.push(q);
                queue.push_back((q, h + 1));
            }
        }
    }
    out
}

/// The patch self-stresses of `net` laid out by `settings`, each column verified with
/// `local.residual_tol`. [`FneError::Unavailable`] where forces do not join two particles.
pub fn patch_self_stresses(
    net: &ForceNetwork,
    settings: &PatchSettings,
    local: &LocalSettings,
) -> Result<PatchSelfStresses> {
    settings.validate()?;
    local.validate()?;
    let ends = endpoints(net)?;
    let np = net.n_particles;
    let n = net.n_forces();
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); np];
    let mut pcontacts: Vec<Vec<usize>> = vec![Vec::new(); np];
    let mut pinned = vec![false; n];
    for &p in &net.pins {
        pinned[p] = true;
    }
    for (c, &[i, j]) in ends.iter().enumerate() {
        if !pinned[c] {
            adj[i].push(j);
            adj[j].push(i);
            pcontacts[i].push(c);
            pcontacts[j].push(c);
        }
    }
    // Column access to all rows of A (balance, then stress/scale rows).
    let rows = net.rows();
    let m = rows.n_rows();
    let mut col_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for r in 0..m {
        let (cols, vals) = rows.row(r);
        for (&c, &v) in cols.iter().zip(vals) {
            col_rows[c].push((r, v));
        }
    }
    let mut covered = vec![usize::MAX; np];
    let mut inside = vec![usize::MAX; np];
    let mut row_local = vec![usize::MAX; m];
    let mut out = PatchSelfStresses::default();
    let mut cands: Vec<(usize, Vec<(usize, f64)>)> = Vec::new();
    for seed in 0..np {
        if adj[seed].is_empty() || covered[seed] != usize::MAX {
            continue;
        }
        ball(seed, settings.stride, &adj, &mut covered, seed);
        let members = ball(seed, settings.radius, &adj, &mut inside, seed);
        out.patches += 1;
        // The patch's contacts: both ends inside (each once, increasing).
        let mut contacts: Vec<usize> = members
            .iter()
            .flat_map(|&p| pcontacts[p].iter().copied())
            .filter(|&c| {
                let [a, b] = ends[c];
                inside[a] == seed && inside[b] == seed
            })
            .collect();
        contacts.sort_unstable();
        contacts.dedup();
        if contacts.is_empty() {
            continue;
        }
        let mut touched: Vec<usize> = Vec::new();
        for &c in &contacts {
            for &(r, _) in &col_rows[c] {
                if row_local[r] == usize::MAX {
                    row_local[r] = touched.len();
                    touched.push(r);
                }
            }
        }
        let mut a = Mat::<f64>::zeros(touched.len(), contacts.len());
        for (k, &c) in contacts.iter().enumerate() {
            for &(r, v) in &col_rows[c] {
                a[(row_local[r], k)] = v;
            }
        }
        for &r in &touched {
            row_local[r] = usize::MAX;
        }
        let svd = svd_seq(a.as_ref(), false, true).map_err(|e| FneError::Numerical {
            stage: "patch self-stresses (SVD)".into(),
            detail: format!("{e:?}"),
        })?;
        let smax = svd.s.first().copied().unwrap_or(0.0);
        let rank = svd
            .s
            .iter()
            .filter(|&&x| x > DEFAULT_RANK_RTOL * smax)
            .count();
        for k in rank..contacts.len() {
            let col: Vec<(usize, f64)> = contacts
                .iter()
                .enumerate()
                .map(|(i, &c)| (c, svd.v[(i, k)]))
                .filter(|&(_, x)| x.abs() > 1e-14)
                .collect();
            if !col.is_empty() {
                cands.push((seed, col));
            }
        }
    }
    let (seeds, ws) = cands.into_iter().unzip();
    let kept = keep_verified(net, seeds, ws, local.residual_tol);
    out.residual_balance = kept.residual_balance;
    out.residual_scale = kept.residual_scale;
    out.seeds = kept.particles;
    out.columns = kept.wheels;
    Ok(out)
}
