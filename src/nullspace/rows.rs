//! Row self-stresses: load moved between parallel straight rows of bonds.
//!
//! On a periodic packing a *row* is a closed chain of contacts in which, at every particle
//! on it, the two row contacts push along opposite directions (their balance coefficients
//! at the particle are negatives of each other). A uniform increment `+t` on every contact
//! of a row therefore balances every particle: the row vector lies in null of the balance
//! rows. It changes the stress by a fixed amount `s(r)` (its contacts' `r_c u_c u_cᵀ`
//! summed). Two rows with the same stress change (on a triangular lattice: two parallel
//! rows of one bond family) give a difference `r_i - r_j` that also keeps every stress row:
//! a long-wavelength self-stress in null(A) that moves load from one row to the other.
//!
//! Wheels and coarse hats are local (a wheel changes the row totals of its three families
//! by the discrete Laplacian pattern `-1, +2, -1`), so they move the row totals only
//! diffusively. The row differences are added as extra coordinate-move directions: for each
//! group of rows with equal stress change, one column `r_i - r_j` per pair of *adjacent* rows
//! (a contact joins a particle of row i to one of row j), plus, if the adjacency graph of
//! the group is not connected, one column joining each further component to the first. The
//! pairs of a connected graph span every load transfer inside the group (the vectors with
//! zero total), so the set spans the row modes; on a lattice each column is a transfer
//! between two neighbouring rows (2 L entries of ±1). Where the adjacency is a cycle (the
//! parallel rows of a periodic lattice) coarse levels follow: the pairs of rows 2, 4, 8, ...
//! apart along it, up to half the cycle ([`distant_pairs`]; measured in docs/benchmarks.md).
//!
//! Only the *loaded* groups get columns ([`loaded_groups`]): those whose mean force per
//! contact at the start point is at least the packing's mean force (every group when none
//! is). On a lattice under anisotropic stress that is the family along the compressive axis,
//! whose row profile is the slow mode; the less loaded families do not slow down (session 8's
//! diagnosis), and their columns, twice as long, held half the entries of a sweep at 64x64
//! without raising the ESS of the pooled ⟨f²⟩ (docs/benchmarks.md, session 9). Under equal
//! loads (an isotropic target with `--row-moves on`) every group is loaded. The choice
//! depends on the packing and the start point only, never on the chain's state: the moves
//! stay a fixed uniform mixture of fixed directions, so the chain keeps the uniform law on
//! the polytope (the wheels span null(A) without the rows).
//!
//! Every column is verified like a wheel ([`crate::nullspace::wheels`]): it balances every
//! particle and leaves every scale/stress row unchanged to [`LocalSettings::residual_tol`].
//! The columns lie in null(A), so appending them to a spanning set keeps the span (the local
//! route's span check, on the wheels, still holds); an over-complete set of directions is a
//! valid hit-and-run chain.

use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::nullspace::basis::Directions;
use crate::nullspace::wheels::{residuals_each, LocalSettings, Wheel};
use serde::Serialize;

/// Relative tolerance for two balance coefficient vectors to be antiparallel, and for two
/// rows to have the same stress change (relative to the largest entry compared).
pub const ROW_MATCH_RTOL: f64 = 1e-9;

/// What the row directions are, as reported in summaries (`counts.row_moves`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RowSummary {
    /// Closed straight rows found.
    pub rows: usize,
    /// Groups of rows with the same stress change (bond families on a lattice) holding at
    /// least two rows.
    pub families: usize,
    /// Row-difference columns appended to the directions.
    pub columns: usize,
    /// Families given transfer columns (adjacent and coarse levels): the loaded ones
    /// ([`loaded_groups`]).
    pub loaded_families: usize,
    /// Mean non-zeros per column.
    pub mean_nnz: f64,
    /// Largest relative residual of a column on a balance row.
    pub residual_balance: f64,
    /// Largest relative residual of a column on a scale/stress row.
    pub residual_scale: f64,
}

/// The verified row-difference columns of a packing ([`row_differences`]).
#[derive(Debug, Clone)]
pub struct RowColumns {
    /// Each column as (force, ±1) sorted by force.
    pub columns: Vec<Wheel>,
    /// What they are.
    pub summary: RowSummary,
}

fn unavailable(reason: impl Into<String>) -> FneError {
    FneError::Unavailable {
        method: "row moves".into(),
        reason: reason.into(),
    }
}

/// The balance coefficients of each force at each of its particles: `coef[c]` lists
/// (particle, d-vector).
fn coefficients(net: &ForceNetwork) -> Vec<Vec<(usize, Vec<f64>)>> {
    let d = net.dimension;
    let mut coef: Vec<Vec<(usize, Vec<f64>)>> = vec![Vec::new(); net.n_forces()];
    for r in 0..net.balance.n_rows() {
        let (p, alpha) = (r / d, r % d);
        let (cols, vals) = net.balance.row(r);
        for (&c, &v) in cols.iter().zip(vals) {
            let e = &mut coef[c];
            if e.last().map(|x| x.0) != Some(p) {
                e.push((p, vec![0.0; d]));
            }
            if let Some(x) = e.last_mut() {
                x.1[alpha] = v;
            }
        }
    }
    coef
}

/// The closed straight rows of `net` (each a list of forces in the order walked), from the
/// two end particles of every force. Open chains (ending at a particle without an
/// antiparallel partner) are not rows.
pub fn straight_rows(net: &ForceNetwork, ends: &[[usize; 2]]) -> Vec<Vec<usize>> {
    let n = net.n_forces();
    let coef = coefficients(net);
    let vec_at = |c: usize, p: usize| coef[c].iter().find(|x| x.0 == p).map(|x| &x.1);
    let mut at: Vec<Vec<usize>> = vec![Vec::new(); net.n_particles];
    for (c, &[i, j]) in ends.iter().enumerate() {
        at[i].push(c);
        at[j].push(c);
    }
    // The unique antiparallel partner of force c at particle p.
    let partner = |c: usize, p: usize| -> Option<usize> {
        let u = vec_at(c, p)?;
        let scale = u.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        if scale == 0.0 {
            return None;
        }
        let mut found = None;
        for &c2 in &at[p] {
            if c2 == c {
                continue;
            }
            let Some(v) = vec_at(c2, p) else { continue };
            if u.iter()
                .zip(v)
                .all(|(a, b)| (a + b).abs() <= ROW_MATCH_RTOL * scale)
            {
                if found.is_some() {
                    return None;
                }
                found = Some(c2);
            }
        }
        found
    };
    let mut visited = vec![false; n];
    let mut rows = Vec::new();
    for c0 in 0..n {
        if visited[c0] {
            continue;
        }
        visited[c0] = true;
        let mut row = vec![c0];
        let (mut c, mut p) = (c0, ends[c0][1]);
        let closed = loop {
            match partner(c, p) {
                None => break false,
                Some(c2) if c2 == c0 => break true,
                Some(c2) if visited[c2] || row.len() > n => break false,
                Some(c2) => {
                    visited[c2] = true;
                    row.push(c2);
                    p = if ends[c2][0] == p {
                        ends[c2][1]
                    } else {
                        ends[c2][0]
                    };
                    c = c2;
                }
            }
        };
        if closed && row.len() >= 2 {
            rows.push(row);
        }
    }
    rows
}

/// The stress change of the uniform unit load on `row`: the scale rows applied to it.
fn stress_change(net: &ForceNetwork, row: &[usize]) -> Vec<f64> {
    let n = net.n_forces();
    let mut x = vec![0.0; n];
    for &c in row {
        x[c] = 1.0;
    }
    net.scale.mul_vec(&x)
}

/// Group indices by equal vectors (to [`ROW_MATCH_RTOL`] of their largest entry), in order of
/// first appearance.
fn group_equal(s: &[Vec<f64>]) -> Vec<Vec<usize>> {
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, v) in s.iter().enumerate() {
        let hit = groups.iter_mut().find(|g| {
            let w = &s[g[0]];
            let scale = v
                .iter()
                .chain(w)
                .fold(0.0f64, |m, x| m.max(x.abs()))
                .max(f64::MIN_POSITIVE);
            v.len() == w.len()
                && v.iter()
                    .zip(w)
                    .all(|(a, b)| (a - b).abs() <= ROW_MATCH_RTOL * scale)
        });
        match hit {
            Some(g) => g.push(i),
            None => groups.push(vec![i]),
        }
    }
    groups
}

/// The pairs (i, j), i < j, of rows of `group` joined by a contact, plus one pair joining each
/// further connected component to the first; indices into `rows`.
fn adjacent_pairs(
    group: &[usize],
    rows: &[Vec<usize>],
    ends: &[[usize; 2]],
    np: usize,
) -> Vec<(usize, usize)> {
    let mut row_of = vec![usize::MAX; np];
    for &r in group {
        for &c in &rows[r] {
            for &p in &ends[c] {
                row_of[p] = r;
            }
        }
    }
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    for &[i, j] in ends {
        let (a, b) = (row_of[i], row_of[j]);
        if a != usize::MAX && b != usize::MAX && a != b {
            pairs.push((a.min(b), a.max(b)));
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    // Union-find over the group's rows: join the components to the first row.
    let mut parent: Vec<usize> = (0..rows.len()).collect();
    fn root(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    for &(a, b) in &pairs {
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        parent[ra.max(rb)] = ra.min(rb);
    }
    let first = group[0];
    for &r in &group[1..] {
        let (ra, rf) = (root(&mut parent, r), root(&mut parent, first));
        if ra != rf {
            pairs.push((first.min(r), first.max(r)));
            parent[ra.max(rf)] = ra.min(rf);
        }
    }
    pairs
}

/// Coarse levels of transfers: when the adjacency of `group` is a cycle (every row has two
/// neighbours: parallel rows of a periodic lattice), the pairs of rows `s` apart along it for
/// s = 2, 4, 8, ... up to half the cycle; otherwise none. A transfer between adjacent rows
/// moves the long-wavelength row profile only diffusively (its relaxation time grows as the
/// square of the number of rows); these levels move it in a few steps, as the coarse hats do
/// for the wheels.
fn distant_pairs(group: &[usize], pairs: &[(usize, usize)]) -> Vec<(usize, usize)> {
    let m = group.len();
    let neighbours = |r: usize| {
        pairs
            .iter()
            .filter_map(move |&(a, b)| match (a == r, b == r) {
                (true, _) => Some(b),
                (_, true) => Some(a),
                _ => None,
            })
    };
    if m < 4 || group.iter().any(|&r| neighbours(r).count() != 2) {
        return Vec::new();
    }
    let mut order = vec![group[0]];
    while order.len() < m {
        let last = order[order.len() - 1];
        match neighbours(last).find(|r| !order.contains(r)) {
            Some(r) => order.push(r),
            None => return Vec::new(),
        }
    }
    let mut out = Vec::new();
    let mut s = 2;
    while 2 * s <= m {
        for i in 0..m {
            let (a, b) = (order[i], order[(i + s) % m]);
            out.push((a.min(b), a.max(b)));
        }
        s *= 2;
    }
    out
}

/// Relative slack of the comparison in [`loaded_groups`], so that equally loaded groups
/// (an isotropic target) all count as loaded despite round-off.
pub const LOADED_RTOL: f64 = 1e-9;

/// Which of `groups` (of `rows`) are loaded: the mean of `start` over the group's contacts is
/// at least the mean over all forces (to [`LOADED_RTOL`]); every group when none is. `start`
/// is a strictly feasible point fixed before sampling (the local route's offset), so the
/// choice is state-independent.
pub fn loaded_groups(groups: &[Vec<usize>], rows: &[Vec<usize>], start: &[f64]) -> Vec<bool> {
    let mean = start.iter().sum::<f64>() / start.len().max(1) as f64;
    let loaded: Vec<bool> = groups
        .iter()
        .map(|g| {
            let (sum, n) = g
                .iter()
                .flat_map(|&r| &rows[r])
                .fold((0.0, 0usize), |(s, n), &c| (s + start[c], n + 1));
            sum / n.max(1) as f64 >= mean * (1.0 - LOADED_RTOL)
        })
        .collect();
    if loaded.contains(&true) {
        loaded
    } else {
        vec![true; groups.len()]
    }
}

/// The verified row-difference columns of `net` (module docs) for the groups loaded at the
/// point `start` (a force vector, e.g. the local route's offset), or
/// [`FneError::Unavailable`] when the packing has no two rows with the same stress change (no
/// periodic rows, or a column fails the residual check).
pub fn row_differences(
    net: &ForceNetwork,
    ends: &[[usize; 2]],
    settings: &LocalSettings,
    start: &[f64],
) -> Result<RowColumns> {
    settings.validate()?;
    if start.len() != net.n_forces() {
        return Err(FneError::setting(
            "row-moves",
            format!(
                "the start point has {} forces, the packing {}",
                start.len(),
                net.n_forces()
            ),
        ));
    }
    let rows = straight_rows(net, ends);
    let s: Vec<Vec<f64>> = rows.iter().map(|r| stress_change(net, r)).collect();
    let groups: Vec<Vec<usize>> = group_equal(&s)
        .into_iter()
        .filter(|g| g.len() >= 2)
        .collect();
    let loaded = loaded_groups(&groups, &rows, start);
    let mut columns: Vec<Wheel> = Vec::new();
    for (g, _) in groups.iter().zip(&loaded).filter(|x| *x.1) {
        let mut pairs = adjacent_pairs(g, &rows, ends, net.n_particles);
        pairs.extend(distant_pairs(g, &pairs));
        pairs.sort_unstable();
        pairs.dedup();
        for (a, b) in pairs {
            let mut col: Wheel = rows[a].iter().map(|&c| (c, 1.0)).collect();
            col.extend(rows[b].iter().map(|&c| (c, -1.0)));
            col.sort_unstable_by_key(|e| e.0);
            columns.push(col);
        }
    }
    if columns.is_empty() {
        return Err(unavailable(format!(
            "no two closed straight rows with the same stress change ({} rows)",
            rows.len()
        )));
    }
    let tol = settings.residual_tol;
    let (mut res_b, mut res_s) = (0.0f64, 0.0f64);
    for (k, (b, sres)) in residuals_each(net, &columns).into_iter().enumerate() {
        if b > tol || sres > tol {
            return Err(unavailable(format!(
                "row-difference column {k} misses null(A) (relative residuals {b:.2e} balance, {sres:.2e} stress)"
            )));
        }
        res_b = res_b.max(b);
        res_s = res_s.max(sres);
    }
    let nnz: usize = columns.iter().map(|c| c.len()).sum();
    let summary = RowSummary {
        rows: rows.len(),
        families: groups.len(),
        columns: columns.len(),
        loaded_families: loaded.iter().filter(|&&x| x).count(),
        mean_nnz: nnz as f64 / columns.len() as f64,
        residual_balance: res_b,
        residual_scale: res_s,
    };
    Ok(RowColumns { columns, summary })
}

/// `dirs` (sparse layout) with the row columns appended.
pub fn append_rows(mut dirs: Directions, rows: &RowColumns) -> Directions {
    assert!(
        !dirs.dense,
        "append_rows: the local route's columns are sparse"
    );
    for col in &rows.columns {
        dirs.push_sparse_column(col);
    }
    dirs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::test_fixtures::hex;
    use crate::nullspace::wheels::endpoints;

    #[test]
    fn rows_of_a_triangular_lattice_and_their_differences_lie_in_null_space() {
        for (l, aniso) in [(8usize, 0.0), (12, 0.3)] {
            let net = hex(l, l, aniso);
            let ends = endpoints(&net).unwrap();
            let rows = straight_rows(&net, &ends);
            // every contact is on exactly one row
            let mut seen = vec![0u8; net.n_forces()];
            for r in &rows {
                for &c in r {
                    seen[c] += 1;
                }
            }
            assert!(
                seen.iter().all(|&k| k == 1),
                "{l}: a contact on 0 or 2 rows"
            );
            let start = vec![1.0; net.n_forces()];
            let rc = row_differences(&net, &ends, &LocalSettings::default(), &start).unwrap();
            assert_eq!(rc.summary.families, 3, "{l}: {:?}", rc.summary);
            // equal load everywhere: every family is loaded and gets its columns
            assert_eq!(rc.summary.loaded_families, 3, "{l}: {:?}", rc.summary);
            assert!(rc.summary.residual_balance < 1e-14);
            assert!(rc.summary.residual_scale < 1e-13);
            let full = net.rows();
            for col in &rc.columns {
                let mut w = vec![0.0; net.n_forces()];
                for &(c, x) in col {
                    w[c] = x;
                }
                let aw = full.mul_vec(&w);
                assert!(aw.iter().all(|x| x.abs() < 1e-12), "{l}: A w != 0");
                // a transfer between two equal rows: as many +1 as -1
                let s: f64 = w.iter().sum();
                assert_eq!(s, 0.0);
            }
            // one row alone is not in null(A): it changes the stress
            let mut w = vec![0.0; net.n_forces()];
            for &c in &rows[0] {
                w[c] = 1.0;
            }
            assert!(net.scale.mul_vec(&w).iter().any(|x| x.abs() > 1e-3));
        }
    }

    #[test]
    fn transfers_go_to_the_families_loaded_at_the_start_point() {
        // compressive axis at 17 degrees: bond0 (along x) carries more than the mean
        let net = hex(16, 16, 0.4);
        let ends = endpoints(&net).unwrap();
        let (start, _) = crate::lp::start::class_uniform_point(&net, 1e-10).unwrap();
        let rows = straight_rows(&net, &ends);
        let s: Vec<Vec<f64>> = rows.iter().map(|r| stress_change(&net, r)).collect();
        let groups: Vec<Vec<usize>> = group_equal(&s);
        assert_eq!(groups.len(), 3);
        let loaded = loaded_groups(&groups, &rows, &start);
        let bond0 = groups
            .iter()
            .position(|g| g.iter().any(|&r| rows[r].contains(&0)))
            .unwrap();
        assert!(loaded[bond0], "{loaded:?}");
        let k = loaded.iter().filter(|&&x| x).count();
        assert!(k == 1 || k == 2, "{loaded:?}");
        let rc = row_differences(&net, &ends, &LocalSettings::default(), &start).unwrap();
        assert_eq!(rc.summary.loaded_families, k);
        // adjacent transfers and the levels s = 2, 4, ... (m rows: m pairs each, m/2 at
        // s = m/2) only for the loaded families
        let count = |g: &Vec<usize>, loaded: bool| {
            let m = g.len();
            let mut c = if loaded { m } else { 0 };
            let mut step = 2;
            while loaded && 2 * step <= m {
                c += if 2 * step == m { m / 2 } else { m };
                step *= 2;
            }
            c
        };
        let expect: usize = groups.iter().zip(&loaded).map(|(g, &c)| count(g, c)).sum();
        assert_eq!(rc.summary.columns, expect, "{:?}", rc.summary);
        // an isotropic target loads every family equally: all get their levels
        let iso = hex(16, 16, 0.0);
        let (start, _) = crate::lp::start::class_uniform_point(&iso, 1e-10).unwrap();
        let rc = row_differences(&iso, &ends, &LocalSettings::default(), &start).unwrap();
        assert_eq!(rc.summary.loaded_families, 3);
        // the choice follows the start point: all load on contact 0 loads its family only
        let mut start = vec![0.0; iso.n_forces()];
        start[0] = 1.0;
        let lone = loaded_groups(&groups, &rows, &start);
        assert_eq!(lone.iter().filter(|&&x| x).count(), 1, "{lone:?}");
        assert!(lone[bond0]);
        // no group at the mean (here: load only off the rows given) means every group
        assert_eq!(loaded_groups(&groups[1..], &rows, &start), vec![true; 2]);
    }
}
