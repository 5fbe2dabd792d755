//! Local (sparse) null-space basis: the "wheel" moves of a triangulated packing.
//!
//! For a particle `p` with neighbours `Q`, the wheel of `p` is the force increment `+1` on
//! every contact of `p` (the spokes) and `-1` on every contact between two neighbours of `p`
//! (the ring). On a triangular lattice of equal disks every triangle `p, q, q'` is
//! equilateral, so at a neighbour `q` the spoke pushes along `u_pq` and the two ring contacts
//! (each at 120° from it) pull it back: `u_pq + u_qq- + u_qq+ = 0`; at `p` the six spokes
//! cancel. Spokes and ring point along the same six directions with equal branch lengths, so
//! `sum_c w_c r_c u_c u_c^T = 0`: every stress row is unchanged. The wheel therefore lies in
//! null(A) of the full system (balance + stress rows) and has 12 non-zeros, so a coordinate
//! hit-and-run move along it costs O(12) instead of O(n D) for an isotropic move in a dense
//! basis.
//!
//! The construction is generic: it is attempted for any packing from its contact graph
//! (read off the balance rows), and every wheel is accepted only if it balances every
//! particle and leaves every scale/stress row unchanged to [`LocalSettings::residual_tol`].
//! The wheels must also span null(A):
//! - up to [`LocalSettings::dense_check_max_forces`] forces, by comparing the dense rank of
//!   the wheel matrix with the dense null-space dimension (SVD);
//! - above, by the count argument for a perfect periodic triangulation in 2D (every particle
//!   has 6 spokes and 6 ring contacts, `n = 3N`, every contact is in exactly two rings, 3
//!   stress rows): the balance block of a periodic packing has exactly d dependent rows, so
//!   `dim null(A) = 3N - (2N - 2) - 3 = N - 1`, and the N wheels have rank `N - 1` (their sum
//!   is 0: every contact is a spoke of its 2 end particles and in the ring of the 2 particles
//!   opposite it). The count is checked densely on small lattices in the tests.
//!
//! The N wheels are one more than the dimension (the sum vanishes); an over-complete set of
//! directions is fine for hit-and-run: each move is a uniform chord move in force space and
//! leaves the uniform measure invariant.

use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::nullspace::basis::Directions;
use crate::nullspace::{self, DEFAULT_RANK_RTOL};
use faer::Mat;
use serde::Serialize;

/// Default [`LocalSettings::residual_tol`].
pub const DEFAULT_RESIDUAL_TOL: f64 = 1e-12;
/// Default [`LocalSettings::dense_check_max_forces`].
pub const DEFAULT_DENSE_CHECK_MAX_FORCES: usize = 3000;

/// Settings of the wheel construction.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
#[serde(default)]
pub struct LocalSettings {
    /// A wheel is accepted when `max |A w| <= residual_tol * max|A_row|` for every balance
    /// and stress row (dimensionless); in (0, 1). Default [`DEFAULT_RESIDUAL_TOL`].
    pub residual_tol: f64,
    /// Largest number of forces for which the span of the wheels is checked by dense SVD;
    /// above it the count argument is used (0: always the count argument). Default
    /// [`DEFAULT_DENSE_CHECK_MAX_FORCES`].
    pub dense_check_max_forces: usize,
}

impl Default for LocalSettings {
    fn default() -> Self {
        LocalSettings {
            residual_tol: DEFAULT_RESIDUAL_TOL,
            dense_check_max_forces: DEFAULT_DENSE_CHECK_MAX_FORCES,
        }
    }
}

impl LocalSettings {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        let t = self.residual_tol;
        if !(t.is_finite() && t > 0.0 && t < 1.0) {
            return Err(FneError::setting(
                "local.residual_tol",
                format!("{t:e} is not in (0, 1)"),
            ));
        }
        Ok(())
    }
}

/// How the span of the wheels was established.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SpanCheck {
    /// Dense SVD: rank of the wheel matrix equals the dense null-space dimension.
    Dense {
        /// Rank of the n x N wheel matrix.
        wheel_rank: usize,
        /// Dimension of null(A), `n - rank(A)`.
        null_dimension: usize,
    },
    /// Count argument for a perfect periodic 2D triangulation (see module docs).
    Count,
}

/// A verified local basis.
#[derive(Debug, Clone)]
pub struct LocalBasis {
    /// One column per wheel (N columns, 12 non-zeros each on a triangular lattice).
    pub directions: Directions,
    /// Dimension of null(A) (N - 1 on a periodic triangular lattice with 3 stress rows).
    pub dimension: usize,
    /// Rank of the balance block (dN - d for a periodic packing).
    pub balance_rank: usize,
    /// Largest |balance row . w| over all wheels and rows, relative to the row's largest entry.
    pub residual_balance: f64,
    /// Largest |stress row . w| over all wheels and rows, relative to the row's largest entry.
    pub residual_scale: f64,
    /// How the span of the wheels was established.
    pub span_check: SpanCheck,
}

/// The reason the wheel basis does not exist here ([`FneError::Unavailable`]).
fn unavailable(reason: impl Into<String>) -> FneError {
    FneError::Unavailable {
        method: "local (wheel) basis".into(),
        reason: reason.into(),
    }
}

/// The two end particles of every force, read from the balance rows (`d` rows per particle).
/// [`FneError::Unavailable`] if a force touches other than two particles (walls, 0-d
/// systems).
pub fn endpoints(net: &ForceNetwork) -> Result<Vec<[usize; 2]>> {
    let d = net.dimension;
    if d == 0 || net.n_particles == 0 {
        return Err(unavailable("the system has no particles"));
    }
    let n = net.n_forces();
    let mut ends: Vec<Vec<usize>> = vec![Vec::with_capacity(2); n];
    for r in 0..net.balance.n_rows() {
        let p = r / d;
        let (cols, _) = net.balance.row(r);
        for &c in cols {
            if ends[c].last() != Some(&p) {
                ends[c].push(p);
            }
        }
    }
    ends.into_iter()
        .enumerate()
        .map(|(c, e)| match e.as_slice() {
            [a, b] if a != b => Ok([*a, *b]),
            _ => Err(unavailable(format!(
                "force {c} does not join two particles (wall contact?)"
            ))),
        })
        .collect()
}

/// A wheel: (force, +-1) entries sorted by force.
pub type Wheel = Vec<(usize, f64)>;

/// The contacts of every particle as (neighbour, force).
fn adjacency(np: usize, ends: &[[usize; 2]]) -> Vec<Vec<(usize, usize)>> {
    let mut adj: Vec<Vec<(usize, usize)>> = vec![Vec::new(); np];
    for (c, &[i, j]) in ends.iter().enumerate() {
        adj[i].push((j, c));
        adj[j].push((i, c));
    }
    adj
}

/// The wheel of particle `p` as a (force, +-1) list sorted by force, or why it has none.
fn wheel_of(
    p: usize,
    adj: &[Vec<(usize, usize)>],
) -> std::result::Result<Vec<(usize, f64)>, String> {
    let q: Vec<usize> = adj[p].iter().map(|e| e.0).collect();
    for (k, a) in q.iter().enumerate() {
        if q[..k].contains(a) {
            return Err(format!("particle {p} has two contacts with particle {a}"));
        }
    }
    let mut w: Vec<(usize, f64)> = adj[p].iter().map(|&(_, c)| (c, 1.0)).collect();
    let n_spokes = w.len();
    for &a in &q {
        for &(b, c) in &adj[a] {
            if a < b && b != p && q.contains(&b) {
                w.push((c, -1.0));
            }
        }
    }
    if w.len() == n_spokes {
        return Err(format!("particle {p} has no ring of contacts around it"));
    }
    w.sort_unstable_by_key(|e| e.0);
    Ok(w)
}

/// The wheel of every particle as (force, +-1) lists, sorted by force, or the reason none
/// exists (a particle with two contacts to the same neighbour, no ring, ...).
fn wheels(net: &ForceNetwork, ends: &[[usize; 2]]) -> Result<Vec<Vec<(usize, f64)>>> {
    let adj = adjacency(net.n_particles, ends);
    (0..net.n_particles)
        .map(|p| wheel_of(p, &adj).map_err(unavailable))
        .collect()
}

/// The wheels that exist where the packing is locally a triangulation: for every particle
/// (in order) whose wheel can be formed, touches no pinned force and lies in null(A) of the
/// balance and scale/stress rows to `settings.residual_tol` (as [`wheel_basis`] checks
/// every wheel), the particle, the wheel as (force, +-1) sorted by force. The rest are
/// dropped.
pub fn verified_wheels(net: &ForceNetwork, settings: &LocalSettings) -> Result<VerifiedWheels> {
    settings.validate()?;
    let ends = endpoints(net)?;
    let adj = adjacency(net.n_particles, &ends);
    let mut pinned = vec![false; net.n_forces()];
    for &p in &net.pins {
        pinned[p] = true;
    }
    let cands: Vec<(usize, Wheel)> = (0..net.n_particles)
        .filter_map(|p| wheel_of(p, &adj).ok().map(|w| (p, w)))
        .filter(|(_, w)| w.iter().all(|&(c, _)| !pinned[c]))
        .collect();
    let (particles, ws) = cands.into_iter().unzip();
    Ok(keep_verified(net, particles, ws, settings.residual_tol))
}

/// The columns `ws` (with their particles) whose relative residuals on the balance and on
/// the stress/scale rows are both at most `tol` ([`residuals_each`]), with the largest
/// residuals kept: the verification shared by wheels and patch self-stresses.
pub(crate) fn keep_verified(
    net: &ForceNetwork,
    particles: Vec<usize>,
    ws: Vec<Vec<(usize, f64)>>,
    tol: f64,
) -> VerifiedWheels {
    let res = residuals_each(net, &ws);
    let mut out = VerifiedWheels::default();
    for ((p, w), (b, s)) in particles.into_iter().zip(ws).zip(res) {
        if b <= tol && s <= tol {
            out.residual_balance = out.residual_balance.max(b);
            out.residual_scale = out.residual_scale.max(s);
            out.particles.push(p);
            out.wheels.push(w);
        }
    }
    out
}

/// The wheels that exist in a packing ([`verified_wheels`]).
#[derive(Debug, Clone, Default)]
pub struct VerifiedWheels {
    /// The particle of each wheel, increasing.
    pub particles: Vec<usize>,
    /// The wheels.
    pub wheels: Vec<Wheel>,
    /// Largest relative residual of a kept wheel on a balance row.
    pub residual_balance: f64,
    /// Largest relative residual of a kept wheel on a scale/stress row.
    pub residual_scale: f64,
}

/// Build and verify the wheel basis of `net`. [`FneError::Unavailable`] says why it does
/// not exist here (pins, not a triangulation, wheels that miss null(A) or do not span it);
/// [`FneError::Setting`] for bad `settings`.
pub fn wheel_basis(net: &ForceNetwork, settings: &LocalSettings) -> Result<LocalBasis> {
    settings.validate()?;
    if !net.pins.is_empty() {
        return Err(unavailable(
            "forces are pinned to zero (implicit equalities); wheels would move them",
        ));
    }
    let ends = endpoints(net)?;
    let ws = wheels(net, &ends)?;
    let (res_b, res_s) = wheel_residuals(net, &ws, settings.residual_tol)?;
    let (dimension, balance_rank, span_check) = if net.n_forces() <= settings.dense_check_max_forces
    {
        dense_span_check(net, &ws)?
    } else {
        count_span_check(net, &ws, settings.dense_check_max_forces)?
    };
    Ok(LocalBasis {
        directions: wheel_directions(net.n_forces(), &ws),
        dimension,
        balance_rank,
        residual_balance: res_b,
        residual_scale: res_s,
        span_check,
    })
}

/// The largest relative residuals of the wheels on the balance rows and on the scale/stress
/// rows (each relative to the row's largest entry); unavailable if a wheel exceeds `tol`.
fn wheel_residuals(net: &ForceNetwork, ws: &[Vec<(usize, f64)>], tol: f64) -> Result<(f64, f64)> {
    let (mut res_b, mut res_s) = (0.0f64, 0.0f64);
    for (p, (worst, worst_s)) in residuals_each(net, ws).into_iter().enumerate() {
        if worst > tol {
            return Err(unavailable(format!("the wheel of particle {p} does not balance its particles (relative residual {worst:.2e})")));
        }
        if worst_s > tol {
            return Err(unavailable(format!("the wheel of particle {p} changes a stress/scale row (relative residual {worst_s:.2e})")));
        }
        res_b = res_b.max(worst);
        res_s = res_s.max(worst_s);
    }
    Ok((res_b, res_s))
}

/// The relative residuals of each wheel: (largest on a balance row, largest on a
/// scale/stress row), each relative to the row's largest entry.
pub(crate) fn residuals_each(net: &ForceNetwork, ws: &[Vec<(usize, f64)>]) -> Vec<(f64, f64)> {
    let n = net.n_forces();
    // Column access to the balance rows.
    let mb = net.balance.n_rows();
    let mut col_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    let mut row_max = vec![0.0f64; mb];
    for (r, rm) in row_max.iter_mut().enumerate() {
        let (cols, vals) = net.balance.row(r);
        for (&c, &v) in cols.iter().zip(vals) {
            col_rows[c].push((r, v));
            *rm = rm.max(v.abs());
        }
    }
    let ms = net.scale.n_rows();
    let mut scale_dense = vec![0.0; ms * n];
    let mut scale_max = vec![0.0f64; ms];
    for r in 0..ms {
        let (cols, vals) = net.scale.row(r);
        for (&c, &v) in cols.iter().zip(vals) {
            scale_dense[r * n + c] = v;
            scale_max[r] = scale_max[r].max(v.abs());
        }
    }
    let mut acc = vec![0.0; mb];
    let mut touched: Vec<usize> = Vec::new();
    let mut out = Vec::with_capacity(ws.len());
    for w in ws {
        for &(c, x) in w {
            for &(r, v) in &col_rows[c] {
                if acc[r] == 0.0 {
                    touched.push(r);
                }
                acc[r] += x * v; // a row may be listed twice in `touched`: harmless
            }
        }
        let mut worst = 0.0f64;
        for &r in &touched {
            worst = worst.max(acc[r].abs() / row_max[r].max(f64::MIN_POSITIVE));
            acc[r] = 0.0;
        }
        touched.clear();
        let mut worst_s = 0.0f64;
        for r in 0..ms {
            let s: f64 = w.iter().map(|&(c, x)| x * scale_dense[r * n + c]).sum();
            worst_s = worst_s.max(s.abs() / scale_max[r].max(f64::MIN_POSITIVE));
        }
        out.push((worst, worst_s));
    }
    out
}

/// Span of the wheels by dense SVD: (dimension of null(A), balance rank, the check), or
/// unavailable when the wheels span fewer dimensions than null(A) has.
fn dense_span_check(
    net: &ForceNetwork,
    ws: &[Vec<(usize, f64)>],
) -> Result<(usize, usize, SpanCheck)> {
    let (n, np) = (net.n_forces(), net.n_particles);
    let mut wm = Mat::<f64>::zeros(n, np);
    for (p, w) in ws.iter().enumerate() {
        for &(c, x) in w {
            wm[(c, p)] = x;
        }
    }
    let sv = nullspace::svd::singular_values_seq(wm.as_ref())
        .map_err(|e| unavailable(format!("SVD of the wheel matrix failed: {e:?}")))?;
    let smax = sv.iter().cloned().fold(0.0, f64::max);
    let wheel_rank = sv.iter().filter(|&&x| x > DEFAULT_RANK_RTOL * smax).count();
    let rank = nullspace::dense_rank(&net.rows(), DEFAULT_RANK_RTOL)?;
    let balance_rank = nullspace::dense_rank(&net.balance, DEFAULT_RANK_RTOL)?;
    let null_dimension = n - rank;
    if wheel_rank != null_dimension {
        return Err(unavailable(format!(
            "the {np} wheels span {wheel_rank} dimensions but null(A) has {null_dimension}"
        )));
    }
    Ok((
        null_dimension,
        balance_rank,
        SpanCheck::Dense {
            wheel_rank,
            null_dimension,
        },
    ))
}

/// Span of the wheels by the count argument of a perfect periodic 2D triangulation (module
/// docs): (N - 1, dN - d, [`SpanCheck::Count`]), or unavailable when the scene is not one.
fn count_span_check(
    net: &ForceNetwork,
    ws: &[Vec<(usize, f64)>],
    dense_check_max_forces: usize,
) -> Result<(usize, usize, SpanCheck)> {
    let (n, np, d) = (net.n_forces(), net.n_particles, net.dimension);
    if !(net.periodic && d == 2 && n == 3 * np && net.scale.n_rows() == 3) {
        return Err(unavailable(format!(
            "{n} forces is above the dense span check ({dense_check_max_forces}) and the scene is not a periodic 2D triangulation with 3 stress rows (count argument)"
        )));
    }
    let mut ring_count = vec![0u8; n];
    for w in ws {
        let spokes = w.iter().filter(|e| e.1 > 0.0).count();
        if spokes != 6 || w.len() != 12 {
            return Err(unavailable(
                "not every particle has 6 spokes and a ring of 6 contacts",
            ));
        }
        for &(c, x) in w {
            if x < 0.0 {
                ring_count[c] = ring_count[c].saturating_add(1);
            }
        }
    }
    if ring_count.iter().any(|&k| k != 2) {
        return Err(unavailable(
            "some contact is not in exactly two rings (not a triangulation)",
        ));
    }
    Ok((np - 1, d * np - d, SpanCheck::Count))
}

/// The wheels as sparse columns (one per particle, not orthonormal).
pub(crate) fn wheel_directions(n: usize, ws: &[Vec<(usize, f64)>]) -> Directions {
    let np = ws.len();
    let mut dirs = Directions {
        n_forces: n,
        col_ptr: Vec::with_capacity(np + 1),
        rows: Vec::with_capacity(12 * np),
        vals: Vec::with_capacity(12 * np),
        orthonormal: false,
        dense: false,
        n_sparse: 0,
    };
    dirs.col_ptr.push(0);
    for w in ws {
        dirs.push_sparse_column(w);
    }
    dirs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constraints::test_fixtures::hex;
    use crate::geometry::generate;
    use crate::geometry::Packing;
    use std::path::Path;

    #[test]
    fn wheels_lie_in_null_space_and_span_it() {
        for (lx, ly) in [(4, 4), (5, 6), (8, 8)] {
            let net = hex(lx, ly, 0.0);
            let np = lx * ly;
            let b = wheel_basis(&net, &LocalSettings::default()).unwrap();
            assert!(
                b.residual_balance < 1e-14,
                "{lx}x{ly}: {}",
                b.residual_balance
            );
            assert!(b.residual_scale < 1e-14, "{lx}x{ly}: {}", b.residual_scale);
            assert_eq!(
                b.span_check,
                SpanCheck::Dense {
                    wheel_rank: np - 1,
                    null_dimension: np - 1
                }
            );
            assert_eq!(b.balance_rank, 2 * np - 2);
            assert_eq!(b.directions.len(), np);
            assert_eq!(b.directions.nnz(), 12 * np);
            // the count route agrees with the dense check
            let c = wheel_basis(
                &net,
                &LocalSettings {
                    dense_check_max_forces: 0,
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(
                (c.dimension, c.balance_rank, c.span_check),
                (np - 1, 2 * np - 2, SpanCheck::Count)
            );
            // every wheel, applied to the full rows, is zero
            let rows = net.rows();
            for k in 0..np {
                let mut w = vec![0.0; net.n_forces()];
                let (r, v) = b.directions.column(k);
                for (&i, &x) in r.iter().zip(v) {
                    w[i as usize] = x;
                }
                let aw = rows.mul_vec(&w);
                assert!(aw.iter().all(|x| x.abs() < 1e-14));
            }
        }
    }

    #[test]
    fn wheels_are_rejected_where_they_do_not_exist() {
        // walls: a boxed snooker triangle
        let p = Packing::from_file(generate::snooker(3).unwrap(), Path::new("s")).unwrap();
        let net = ForceNetwork::from_packing(&p).unwrap();
        assert!(wheel_basis(&net, &LocalSettings::default()).is_err());
        // only the pressure row: null(A) has N + 1 dimensions, the wheels only N - 1
        let mut net = hex(6, 6, 0.0);
        let keep = net
            .scale_names
            .iter()
            .position(|n| n == "pressure")
            .unwrap();
        let (c, v) = net.scale.row(keep);
        let row: Vec<(usize, f64)> = c.iter().cloned().zip(v.iter().cloned()).collect();
        let mut scale = crate::constraints::SparseRows::new(net.n_forces());
        scale.push_row(row);
        net.scale_rhs = vec![net.scale_rhs[keep]];
        net.scale_names = vec!["pressure".into()];
        net.scale = scale;
        let e = wheel_basis(&net, &LocalSettings::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("span 35 dimensions but null(A) has 37"), "{e}");
        let e = wheel_basis(
            &net,
            &LocalSettings {
                dense_check_max_forces: 0,
                ..Default::default()
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("3 stress rows"), "{e}");
    }

    #[test]
    fn bad_local_settings_are_refused_with_the_field_named() {
        assert!(LocalSettings::default().validate().is_ok());
        for bad in [0.0, -1e-12, f64::NAN, 1.0] {
            let s = LocalSettings {
                residual_tol: bad,
                ..Default::default()
            };
            match s.validate() {
                Err(FneError::Setting { name, .. }) => assert_eq!(name, "local.residual_tol"),
                other => panic!("{bad}: {other:?}"),
            }
        }
    }
}
