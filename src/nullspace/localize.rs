//! Local columns for the dense complement of the patch route.
//!
//! The patch self-stresses ([`crate::nullspace::patches`]) leave a complement in null(A)
//! (159 of 683 dimensions on jammed 4096) that the mixed route stores as dense orthonormal
//! columns: on jammed 4096 they are 80 % of the entries a sweep touches, and a dense column's
//! chord is short (every small force bounds it). That complement is localisable: choosing
//! m pivot forces by a column-pivoted QR of Cᵀ (the SCDM construction of Damle, Lin and
//! Ying) gives columns `psi_j = C C[pivot_j, :]ᵀ` (the projection of the unit vector of the
//! pivot force onto span C) whose weight lies near the pivot: on jammed 4096, median 0.90 of
//! |psi|² within 12 hops, 0.95 within 16 (examples/complement_local.rs).
//!
//! Each `psi_j` is cut to the ball of `radius` contact hops around the pivot force (the
//! contacts with both ends inside) and projected onto the null space of A restricted to
//! those contacts (least-norm correction with a sparse Cholesky factor of the region's
//! `A Aᵀ`, [`crate::nullspace::projector`]), so the result is an exact self-stress of the
//! region, hence a vector of null(A), with at most the region's contacts. The caller
//! verifies the columns ([`crate::nullspace::wheels`]) and checks the span again; whatever
//! the local columns do not cover stays in a (smaller) dense complement.

use crate::constraints::{ForceNetwork, SparseRows};
use crate::error::Result;
use crate::nullspace::projector::{ProjectionWork, Projector, ProjectorSettings};
use crate::nullspace::svd::col_pivots_seq;
use crate::nullspace::wheels::endpoints;
use faer::Mat;
use std::collections::VecDeque;

/// A local column: a particle of its pivot force, and its (force, value) entries.
pub type LocalColumn = (usize, Vec<(usize, f64)>);

/// Default radius (contact hops) of the region of a localised complement column.
pub const DEFAULT_LOCALIZE_RADIUS: usize = 12;

/// Local columns spanning (nearly) the complement `comp` (n x m column-major, orthonormal
/// columns in null(A)): one per pivot force, supported on the `radius`-hop region around
/// it, each an exact self-stress of its region (unit norm). Returns (a particle of the pivot
/// force, column) pairs; columns that vanish on their region are dropped.
pub fn localized_complement(
    net: &ForceNetwork,
    comp: &[f64],
    radius: usize,
) -> Result<Vec<LocalColumn>> {
    let n = net.n_forces();
    let m = comp.len().checked_div(n).unwrap_or(0);
    if m == 0 {
        return Ok(Vec::new());
    }
    let ends = endpoints(net)?;
    let c = Mat::<f64>::from_fn(n, m, |i, j| comp[j * n + i]);
    let pivots: Vec<usize> = col_pivots_seq(c.transpose())[..m].to_vec();
    let np = net.n_particles;
    let mut adj: Vec<Vec<(usize, usize)>> = vec![Vec::new(); np];
    let mut pinned = vec![false; n];
    for &p in &net.pins {
        pinned[p] = true;
    }
    for (k, &[i, j]) in ends.iter().enumerate() {
        if !pinned[k] {
            adj[i].push((j, k));
            adj[j].push((i, k));
        }
    }
    let rows = net.rows();
    let n_balance = net.balance.n_rows();
    let mut col_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for r in 0..rows.n_rows() {
        let (cols, vals) = rows.row(r);
        for (&k, &v) in cols.iter().zip(vals) {
            col_rows[k].push((r, v));
        }
    }
    let mut dist = vec![usize::MAX; np];
    let mut local = vec![usize::MAX; n];
    let mut row_local = vec![usize::MAX; rows.n_rows()];
    let mut count = vec![0usize; np];
    let mut out = Vec::with_capacity(m);
    for &piv in &pivots {
        // psi = C C[piv, :]ᵀ
        let coef: Vec<f64> = (0..m).map(|q| c[(piv, q)]).collect();
        // The region: particles within `radius` hops of the pivot's ends.
        let mut seen = Vec::new();
        let mut queue = VecDeque::new();
        for &p in &ends[piv] {
            if dist[p] == usize::MAX {
                dist[p] = 0;
                seen.push(p);
                queue.push_back(p);
            }
        }
        while let Some(p) = queue.pop_front() {
            if dist[p] == radius {
                continue;
            }
            for &(q, _) in &adj[p] {
                if dist[q] == usize::MAX {
                    dist[q] = dist[p] + 1;
                    seen.push(q);
                    queue.push_back(q);
                }
            }
        }
        let mut contacts: Vec<usize> = seen
            .iter()
            .flat_map(|&p| adj[p].iter().map(|&(_, k)| k))
            .filter(|&k| ends[k].iter().all(|&p| dist[p] != usize::MAX))
            .collect();
        contacts.sort_unstable();
        contacts.dedup();
        for &p in &seen {
            dist[p] = usize::MAX;
        }
        prune_floppy(&mut contacts, &ends, net.dimension + 1, &mut count);
        for (l, &k) in contacts.iter().enumerate() {
            local[k] = l;
        }
        let g: Vec<f64> = contacts
            .iter()
            .map(|&k| (0..m).map(|q| c[(k, q)] * coef[q]).sum())
            .collect();
        let sub = region_network(net, &contacts, &local, &col_rows, &mut row_local, n_balance);
        for &k in &contacts {
            local[k] = usize::MAX;
        }
        let mut g = g;
        // A region without a self-stress along psi (the projection vanishes, so its
        // relative residual cannot be met), or whose rows are nearly dependent beyond the
        // rigid-body modes, gives no column: the dense complement keeps that direction
        // (the caller's span check decides what remains).
        let Ok(proj) = Projector::new(&sub, &ProjectorSettings::default()) else {
            continue;
        };
        let mut work = ProjectionWork::default();
        if proj.project(&mut g, 1, &mut work).is_err() {
            continue;
        }
        let norm = g.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm.is_nan() || norm <= 0.0 {
            continue;
        }
        let col: Vec<(usize, f64)> = contacts
            .iter()
            .zip(&g)
            .map(|(&k, &x)| (k, x / norm))
            .filter(|&(_, x)| x.abs() > 1e-14)
            .collect();
        if !col.is_empty() {
            out.push((ends[piv][0], col));
        }
    }
    Ok(out)
}

/// Remove from `contacts` (sorted) the contacts of particles with fewer than `min_contacts`
/// of them, repeatedly: such a particle (fewer than d + 1 contacts in the region) carries no
/// self-stress of the region in general position, and its rows are what makes a region's
/// `A Aᵀ` nearly singular beyond the rigid-body modes. `count` is scratch (all 0 on entry
/// and on return).
fn prune_floppy(
    contacts: &mut Vec<usize>,
    ends: &[[usize; 2]],
    min_contacts: usize,
    count: &mut [usize],
) {
    loop {
        for &k in contacts.iter() {
            for &p in &ends[k] {
                count[p] += 1;
            }
        }
        let before = contacts.len();
        let kept: Vec<usize> = contacts
            .iter()
            .copied()
            .filter(|&k| ends[k].iter().all(|&p| count[p] >= min_contacts))
            .collect();
        for &k in contacts.iter() {
            for &p in &ends[k] {
                count[p] = 0;
            }
        }
        *contacts = kept;
        if contacts.len() == before {
            return;
        }
    }
}

/// The force network of the region `contacts` (forces re-indexed by `local`): the balance
/// rows of A that touch them, restricted to them. No stress rows: a self-stress of a region
/// that does not wrap the periodic box has zero stress (the virial is a combination of the
/// balance rows, so those rows would be dependent); a column of a region that wraps and
/// violates the stress rows fails the caller's verification on all of A.
fn region_network(
    net: &ForceNetwork,
    contacts: &[usize],
    local: &[usize],
    col_rows: &[Vec<(usize, f64)>],
    row_local: &mut [usize],
    n_balance: usize,
) -> ForceNetwork {
    let mut touched: Vec<usize> = Vec::new();
    for &k in contacts {
        for &(r, _) in &col_rows[k] {
            if r < n_balance && row_local[r] == usize::MAX {
                row_local[r] = 0;
                touched.push(r);
            }
        }
    }
    touched.sort_unstable();
    let mut entries: Vec<Vec<(usize, f64)>> = vec![Vec::new(); touched.len()];
    for (t, &r) in touched.iter().enumerate() {
        row_local[r] = t;
    }
    for &k in contacts {
        for &(r, v) in &col_rows[k] {
            if r < n_balance {
                entries[row_local[r]].push((local[k], v));
            }
        }
    }
    let nc = contacts.len();
    let mut balance = SparseRows::new(nc);
    for (t, &r) in touched.iter().enumerate() {
        row_local[r] = usize::MAX;
        balance.push_row(std::mem::take(&mut entries[t]));
    }
    ForceNetwork {
        name: format!("{} region", net.name),
        dimension: net.dimension,
        n_particles: balance.n_rows() / net.dimension.max(1),
        kinds: contacts.iter().map(|&k| net.kinds[k]).collect(),
        labels: vec![None; nc],
        balance,
        scale: SparseRows::new(nc),
        scale_names: Vec::new(),
        scale_rhs: Vec::new(),
        pins: Vec::new(),
        inequalities: Vec::new(),
        force_unit: net.force_unit,
        periodic: false,
    }
}
