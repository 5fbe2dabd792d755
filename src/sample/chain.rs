//! Hit-and-run on the repulsive force polytope
//! `P = { f = f0 + W a : f >= 0, g.f <= h }`, uniform in `f` (Eq. 6.2.14).
//!
//! The directions come from a [`DirectionSource`]:
//! - stored columns `W` spanning null(A): a dense orthonormal basis (small scenes), or a local
//!   basis with O(1) non-zeros per column (lattices). Since `a -> f` is affine, uniform in `a`
//!   is uniform in `f`, and a move along any column is a valid hit-and-run step (the
//!   uniform-on-chord kernel is symmetric), so mixing over the columns leaves the uniform
//!   measure invariant;
//! - a [`Projector`] onto null(A): isotropic directions `P g`, `g ~ N(0, I)`, projected in
//!   batches of B; there is no coefficient vector, `f` itself is the state.
//!
//! Invariants of a [`ChainState`]: `A f = b` up to round-off that is removed every
//! `resync_every` moves (columns: `f` recomputed from `a`; projector: `f` re-projected onto
//! `A f = b`), and the slacks `h - g.f` recomputed; the ratio test treats tiny negative
//! round-off as 0, so a chord always contains the current point and the chain never leaves
//! the polytope by more than round-off.
//!
//! Reproducibility of the projected moves: the Gaussian vectors of a batch are drawn from the
//! chain's direction stream at the batch start (`ChainState::direction_rng`, advanced once per
//! completed batch), the chord positions from the chain stream. A chain interrupted inside a
//! batch regenerates that batch from the stored stream state, so checkpoints may fall anywhere.

use crate::constraints::Inequality;
use crate::error::{FneError, Result};
use crate::nullspace::basis::{Column, Directions};
use crate::nullspace::projector::{ProjectionWork, Projector};
use crate::sample::chord::{dense_chord, dense_update, sparse_chord};
use rand::{RngExt, SeedableRng};
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// How the chain picks a direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum MoveKind {
    /// A uniformly random isotropic direction in null(A) (needs orthonormal columns: O(nnz W);
    /// or the projector: O(nnz A + nnz L) amortised over a batch, plus O(n)).
    Isotropic,
    /// A uniformly random column of W: O(nnz of one column).
    Coordinate,
}

/// Where the moves' directions come from.
#[derive(Debug, Clone)]
pub enum DirectionSource {
    /// Stored sparse columns spanning null(A) (dense or local basis).
    Columns(Directions),
    /// Isotropic directions `P g` projected onto null(A) on demand, in batches
    /// ([`crate::nullspace::projector`]).
    Projected(Arc<Projector>),
}

/// The polytope a chain samples: offset, directions, extra inequality rows.
#[derive(Debug, Clone)]
pub struct Polytope {
    /// `f0`, a point with `A f0 = b`, in force units (chains start here, so it should be
    /// interior).
    pub offset: Vec<f64>,
    /// Where the moves' directions come from.
    pub source: DirectionSource,
    /// Extra rows `g.f <= h` besides `f >= 0`.
    pub inequalities: Vec<Inequality>,
    /// `g_r . w_k`, stored per column: index `k * m + r` (columns only).
    ineq_dir: Vec<f64>,
    /// `1 / w` for every stored value of the directions (same layout as `directions.vals`;
    /// 0 for the zeros of dense columns).
    inv_vals: Vec<f64>,
    /// Typical force, the unit of tolerances (the target's mean force = 1 in the usual
    /// scaling).
    pub force_unit: f64,
}

impl Polytope {
    /// A polytope whose directions are the stored columns `directions`.
    pub fn new(
        offset: Vec<f64>,
        directions: Directions,
        inequalities: Vec<Inequality>,
        force_unit: f64,
    ) -> Polytope {
        let m = inequalities.len();
        let n = offset.len();
        let k = directions.len();
        let mut ineq_dir = vec![0.0; k * m];
        if m > 0 {
            let mut dense = vec![0.0; n];
            for (r, g) in inequalities.iter().enumerate() {
                for &(i, c) in &g.coeffs {
                    dense[i] += c;
                }
                for c in 0..k {
                    ineq_dir[c * m + r] =
                        directions.col(c).entries().map(|(i, v)| dense[i] * v).sum();
                }
                for &(i, _) in &g.coeffs {
                    dense[i] = 0.0;
                }
            }
        }
        let inv_vals = directions
            .vals
            .iter()
            .map(|&v| if v != 0.0 { 1.0 / v } else { 0.0 })
            .collect();
        Polytope {
            offset,
            source: DirectionSource::Columns(directions),
            inequalities,
            ineq_dir,
            inv_vals,
            force_unit,
        }
    }

    /// A polytope sampled with isotropic directions projected by `projector`; `offset`
    /// must satisfy `A f0 = b` with the projector's pins at 0.
    pub fn projected(
        offset: Vec<f64>,
        projector: Arc<Projector>,
        inequalities: Vec<Inequality>,
        force_unit: f64,
    ) -> Polytope {
        Polytope {
            offset,
            source: DirectionSource::Projected(projector),
            inequalities,
            ineq_dir: Vec::new(),
            inv_vals: Vec::new(),
            force_unit,
        }
    }

    /// Number of forces n.
    pub fn n_forces(&self) -> usize {
        self.offset.len()
    }

    /// Number of directions K (moves per sweep): the stored columns, or for the projector
    /// the dimension of the polytope.
    pub fn n_directions(&self) -> usize {
        match &self.source {
            DirectionSource::Columns(d) => d.len(),
            DirectionSource::Projected(p) => p.dimension(),
        }
    }

    /// `1 / w` of the entries of stored column `k` (in the order of [`Directions::column`]).
    #[inline]
    pub fn inverse_column(&self, k: usize) -> &[f64] {
        match &self.source {
            DirectionSource::Columns(d) => &self.inv_vals[d.col_ptr[k]..d.col_ptr[k + 1]],
            DirectionSource::Projected(_) => &[],
        }
    }

    /// The stored columns, if the directions are stored.
    pub fn columns(&self) -> Option<&Directions> {
        match &self.source {
            DirectionSource::Columns(d) => Some(d),
            DirectionSource::Projected(_) => None,
        }
    }

    /// Whether isotropic moves are available (orthonormal columns, or the projector).
    pub fn isotropic_available(&self) -> bool {
        match &self.source {
            DirectionSource::Columns(d) => d.orthonormal,
            DirectionSource::Projected(_) => true,
        }
    }

    /// `f = f0 + W a` (the offset itself for the projector, which has no coefficients).
    pub fn forces_of(&self, a: &[f64]) -> Vec<f64> {
        let mut f = self.offset.clone();
        if let DirectionSource::Columns(d) = &self.source {
            d.add_mul(a, 1.0, &mut f);
        }
        f
    }

    /// Slacks `h - g.f` of the extra rows.
    pub fn slacks_of(&self, f: &[f64]) -> Vec<f64> {
        self.inequalities
            .iter()
            .map(|g| g.upper - g.eval(f))
            .collect()
    }

    /// A fresh chain at `f0` (`a = 0`) with its own random stream. On the projected route
    /// the direction stream is seeded from the first 256 bits of the chain stream.
    pub fn start_chain(&self, mut rng: Xoshiro256PlusPlus) -> ChainState {
        let (a, direction_rng) = match &self.source {
            DirectionSource::Columns(d) => (vec![0.0; d.len()], None),
            DirectionSource::Projected(_) => {
                (Vec::new(), Some(Xoshiro256PlusPlus::from_rng(&mut rng)))
            }
        };
        let f = self.forces_of(&a);
        let slack = self.slacks_of(&f);
        ChainState {
            a,
            f,
            slack,
            rng,
            moves: 0,
            zero_chords: 0,
            max_drift: 0.0,
            direction_rng,
        }
    }
}

/// The random stream of chain `c` of a run with seed `seed`: chain c is `c` jumps (2^128 draws
/// each) past the seeded stream, so chains never overlap.
pub fn chain_rng(seed: u64, c: usize) -> Xoshiro256PlusPlus {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..c {
        rng.jump();
    }
    rng
}

/// State of one chain; serialisable bit-exactly for checkpoints.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct ChainState {
    /// Coefficients of the stored directions, `f = f0 + W a` (empty on the projected route).
    #[serde(with = "crate::io::bits::vec")]
    pub a: Vec<f64>,
    /// The current forces, in force units.
    #[serde(with = "crate::io::bits::vec")]
    pub f: Vec<f64>,
    /// Slacks `h - g.f` of the extra rows at `f`.
    #[serde(with = "crate::io::bits::vec")]
    pub slack: Vec<f64>,
    /// The chain's random stream (directions of coordinate moves, chord positions).
    pub rng: Xoshiro256PlusPlus,
    /// Moves made so far.
    pub moves: u64,
    /// Moves whose chord had zero length (the chain stayed put).
    pub zero_chords: u64,
    /// Largest |f_incremental - f_recomputed| / force_unit seen at a resync.
    #[serde(with = "crate::io::bits::scalar")]
    pub max_drift: f64,
    /// Projected route: the direction stream at the start of the current batch (batch
    /// `moves / B`); None on the column routes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction_rng: Option<Xoshiro256PlusPlus>,
}

/// Sweeps between resyncs on the column routes ([`resync_every_for`]).
pub const RESYNC_SWEEPS: u64 = 64;
/// Fewest moves between resyncs on the column routes ([`resync_every_for`]).
pub const MIN_RESYNC_EVERY: u64 = 1000;

/// The usual [`ChainSettings::resync_every`] for `directions` stored columns: 64 sweeps'
/// worth of moves ([`RESYNC_SWEEPS`]), at least [`MIN_RESYNC_EVERY`].
pub fn resync_every_for(directions: u64) -> u64 {
    (RESYNC_SWEEPS * directions).max(MIN_RESYNC_EVERY)
}

/// Settings of the Markov chain.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct ChainSettings {
    /// How a move picks its direction.
    pub moves: MoveKind,
    /// Recompute f from a (or re-project it) every this many moves; at least 1. Usually
    /// [`resync_every_for`] the number of columns.
    pub resync_every: u64,
    /// Probability that a coordinate move reflects the point through the chord's midpoint
    /// (lambda = lo + hi: an involution of the chord that preserves length, so the uniform
    /// measure stays invariant) instead of drawing uniformly on the chord (over-relaxation);
    /// in [0, 1). 0 (the default for checkpoints without the field) draws no extra random
    /// number.
    #[serde(default)]
    pub reflect: f64,
}

impl ChainSettings {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        if self.resync_every == 0 {
            return Err(FneError::setting(
                "chain.resync_every",
                "must be at least 1 move",
            ));
        }
        if !(0.0..1.0).contains(&self.reflect) {
            return Err(FneError::setting(
                "chain.reflect",
                format!("{} is not a probability in [0, 1)", self.reflect),
            ));
        }
        Ok(())
    }
}

/// Scratch space for isotropic moves (one per chain; a batch cached here is only used by
/// the chain whose direction stream made it).
#[derive(Debug, Default)]
pub struct Scratch {
    d: Vec<f64>,
    w: Vec<f64>,
    gw: Vec<f64>,
    batch: Batch,
}

/// A batch of projected directions.
#[derive(Debug, Default)]
struct Batch {
    /// Direction stream at the batch start (identifies the batch) and after it.
    tag: Option<Xoshiro256PlusPlus>,
    next: Option<Xoshiro256PlusPlus>,
    /// B directions, n x B column-major.
    dirs: Vec<f64>,
    /// `g_r . d_k` at index `k * m + r`.
    gw: Vec<f64>,
    work: ProjectionWork,
}

impl ChainState {
    /// Remove round-off drift: recompute f from a (columns) or re-project f onto `A f = b`
    /// (projector), recompute the slacks, and record the drift.
    pub fn resync(&mut self, p: &Polytope, scratch: &mut Scratch) -> Result<()> {
        let f = match &p.source {
            DirectionSource::Columns(_) => p.forces_of(&self.a),
            DirectionSource::Projected(pr) => {
                let mut f = self.f.clone();
                pr.correct(&mut f, &mut scratch.batch.work)?;
                f
            }
        };
        let drift = f
            .iter()
            .zip(&self.f)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
            / p.force_unit;
        self.max_drift = self.max_drift.max(drift);
        self.f = f;
        self.slack = p.slacks_of(&self.f);
        Ok(())
    }

    /// Make `n` hit-and-run moves ([`FneError::Setting`] for bad `settings`).
    // The hot loop stays as measured (docs/benchmarks.md): `%` rather than
    // `is_multiple_of` (whose zero check would add a branch per move).
    #[allow(clippy::manual_is_multiple_of)]
    pub fn advance(
        &mut self,
        p: &Polytope,
        settings: &ChainSettings,
        n: u64,
        scratch: &mut Scratch,
    ) -> Result<()> {
        settings.validate()?;
        if p.n_directions() == 0 {
            // A zero-dimensional polytope (a single force network): nothing moves.
            self.moves += n;
            return Ok(());
        }
        for _ in 0..n {
            match (&p.source, settings.moves) {
                (DirectionSource::Columns(_), MoveKind::Coordinate) => {
                    self.coordinate_move(p, settings.reflect)?
                }
                (DirectionSource::Columns(_), MoveKind::Isotropic) => {
                    self.isotropic_move(p, scratch)?
                }
                (DirectionSource::Projected(pr), MoveKind::Isotropic) => {
                    self.projected_move(p, pr, scratch)?
                }
                (DirectionSource::Projected(_), MoveKind::Coordinate) => {
                    return Err(FneError::setting(
                        "moves",
                        "the projected route stores no directions: only isotropic moves",
                    ))
                }
            }
            self.moves += 1;
            if self.moves % settings.resync_every == 0 {
                self.resync(p, scratch)?;
            }
        }
        Ok(())
    }

    /// Narrow the chord `[lo, hi]` by the row `value + lambda * rate >= 0` (value clamped at 0
    /// against round-off), given `inv_rate = 1 / rate`. Branch-free: the sign of `rate`
    /// selects which end a row bounds.
    #[inline(always)]
    fn chord_end(lo: &mut f64, hi: &mut f64, value: f64, rate: f64, inv_rate: f64) {
        let t = -value.max(0.0) * inv_rate;
        *lo = lo.max(if rate > 0.0 { t } else { f64::NEG_INFINITY });
        *hi = hi.min(if rate < 0.0 { t } else { f64::INFINITY });
    }

    fn pick(&mut self, lo: f64, hi: f64) -> Result<Option<f64>> {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(FneError::Unbounded(
                "a hit-and-run chord is infinite: the polytope is unbounded along a null-space direction".into(),
            ));
        }
        if hi <= lo {
            self.zero_chords += 1;
            return Ok(None);
        }
        let u: f64 = self.rng.random();
        Ok(Some(lo + (hi - lo) * u))
    }

    /// The mirror image of the current point (lambda = 0) in the chord `[lo, hi]`.
    fn reflection(&mut self, lo: f64, hi: f64) -> Result<Option<f64>> {
        if !(lo.is_finite() && hi.is_finite()) {
            return self.pick(lo, hi);
        }
        if hi <= lo {
            self.zero_chords += 1;
            return Ok(None);
        }
        Ok(Some(lo + hi))
    }

    // Index loops over the extra rows kept as measured (hot loop).
    #[allow(clippy::needless_range_loop)]
    fn coordinate_move(&mut self, p: &Polytope, reflect: f64) -> Result<()> {
        let Some(dirs) = p.columns() else {
            return Err(FneError::setting(
                "moves",
                "coordinate moves need stored directions",
            ));
        };
        let c = self.rng.random_range(0..dirs.len());
        let column = dirs.col(c);
        let inv = p.inverse_column(c);
        let (mut lo, mut hi) = match column {
            // The same chord as the per-entry loop, bit for bit (crate::sample::chord).
            Column::Dense(w) => dense_chord(&self.f, w, inv),
            Column::Sparse(rows, vals) => sparse_chord(&self.f, rows, vals, inv),
        };
        let m = p.inequalities.len();
        let gw = &p.ineq_dir[c * m..(c + 1) * m];
        for r in 0..m {
            // slack - lambda * gw >= 0
            Self::chord_end(&mut lo, &mut hi, self.slack[r], -gw[r], -1.0 / gw[r]);
        }
        let lambda = if reflect > 0.0 && self.rng.random::<f64>() < reflect {
            self.reflection(lo, hi)?
        } else {
            self.pick(lo, hi)?
        };
        if let Some(lambda) = lambda {
            match column {
                Column::Dense(w) => dense_update(&mut self.f, w, lambda),
                Column::Sparse(rows, vals) => {
                    for (&i, &w) in rows.iter().zip(vals) {
                        self.f[i as usize] += lambda * w;
                    }
                }
            }
            for r in 0..m {
                self.slack[r] -= lambda * gw[r];
            }
            self.a[c] += lambda;
        }
        Ok(())
    }

    // Index loops kept as measured (hot loop).
    #[allow(clippy::needless_range_loop)]
    fn isotropic_move(&mut self, p: &Polytope, s: &mut Scratch) -> Result<()> {
        let Some(dirs) = p.columns() else {
            return Err(FneError::setting(
                "moves",
                "isotropic column moves need stored directions",
            ));
        };
        let k = dirs.len();
        let n = p.n_forces();
        let m = p.inequalities.len();
        s.d.resize(k, 0.0);
        s.w.clear();
        s.w.resize(n, 0.0);
        s.gw.clear();
        s.gw.resize(m, 0.0);
        for j in 0..k {
            s.d[j] = self.rng.sample(StandardNormal);
        }
        dirs.add_mul(&s.d, 1.0, &mut s.w);
        for j in 0..k {
            let gwj = &p.ineq_dir[j * m..(j + 1) * m];
            for r in 0..m {
                s.gw[r] += s.d[j] * gwj[r];
            }
        }
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for i in 0..n {
            Self::chord_end(&mut lo, &mut hi, self.f[i], s.w[i], 1.0 / s.w[i]);
        }
        for r in 0..m {
            Self::chord_end(&mut lo, &mut hi, self.slack[r], -s.gw[r], -1.0 / s.gw[r]);
        }
        if let Some(lambda) = self.pick(lo, hi)? {
            for i in 0..n {
                self.f[i] += lambda * s.w[i];
            }
            for r in 0..m {
                self.slack[r] -= lambda * s.gw[r];
            }
            for j in 0..k {
                self.a[j] += lambda * s.d[j];
            }
        }
        Ok(())
    }

    /// One isotropic move along the next direction of the current projected batch.
    fn projected_move(&mut self, p: &Polytope, pr: &Projector, s: &mut Scratch) -> Result<()> {
        let n = p.n_forces();
        let m = p.inequalities.len();
        let b = pr.batch_size();
        let j = (self.moves % b as u64) as usize;
        let tag = self.direction_rng.as_ref().ok_or_else(|| {
            FneError::setting(
                "run",
                "the chain has no direction stream: it was started on another null-space route",
            )
        })?;
        if s.batch.tag.as_ref() != Some(tag) {
            let mut rng = tag.clone();
            s.batch.dirs.clear();
            s.batch.dirs.resize(n * b, 0.0);
            for x in s.batch.dirs.iter_mut() {
                *x = rng.sample(StandardNormal);
            }
            pr.project(&mut s.batch.dirs, b, &mut s.batch.work)?;
            s.batch.gw.clear();
            s.batch.gw.resize(m * b, 0.0);
            for k in 0..b {
                let d = &s.batch.dirs[k * n..(k + 1) * n];
                for (r, g) in p.inequalities.iter().enumerate() {
                    s.batch.gw[k * m + r] = g.coeffs.iter().map(|&(i, c)| c * d[i]).sum();
                }
            }
            s.batch.tag = Some(tag.clone());
            s.batch.next = Some(rng);
        }
        let d = &s.batch.dirs[j * n..(j + 1) * n];
        let gw = &s.batch.gw[j * m..(j + 1) * m];
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for (&f, &di) in self.f.iter().zip(d) {
            Self::chord_end(&mut lo, &mut hi, f, di, 1.0 / di);
        }
        for (&sl, &g) in self.slack.iter().zip(gw) {
            Self::chord_end(&mut lo, &mut hi, sl, -g, -1.0 / g);
        }
        if let Some(lambda) = self.pick(lo, hi)? {
            for (f, &di) in self.f.iter_mut().zip(d) {
                *f += lambda * di;
            }
            for (sl, &g) in self.slack.iter_mut().zip(gw) {
                *sl -= lambda * g;
            }
        }
        if j + 1 == b {
            self.direction_rng = s.batch.next.clone();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_chain_settings_are_refused_with_the_field_named() {
        let ok = ChainSettings {
            moves: MoveKind::Coordinate,
            resync_every: resync_every_for(10),
            reflect: 0.0,
        };
        assert!(ok.validate().is_ok());
        assert_eq!(ok.resync_every, 1000);
        assert_eq!(resync_every_for(100), 6400);
        for (s, field) in [
            (
                ChainSettings {
                    resync_every: 0,
                    ..ok
                },
                "chain.resync_every",
            ),
            (ChainSettings { reflect: 1.0, ..ok }, "chain.reflect"),
            (
                ChainSettings {
                    reflect: f64::NAN,
                    ..ok
                },
                "chain.reflect",
            ),
        ] {
            match s.validate() {
                Err(FneError::Setting { name, .. }) => assert_eq!(name, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }
}
