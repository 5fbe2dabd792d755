//! The types of a setup: [`Setup`] and the summaries of its null space and interior point.
use crate::constraints::ForceClasses;
use crate::constraints::ForceNetwork;
use crate::nullspace::mixed::MixedSpanCheck;
use crate::nullspace::multiscale::LevelSummary;
use crate::nullspace::rows::RowSummary;
use crate::run::BasisKind;
use crate::sample::rounding::RoundingSummary;
use crate::sample::ChainSettings;
use crate::sample::Polytope;

use serde::Serialize;

/// Everything computed before the chains start.
#[derive(Debug, Clone)]
pub struct Setup {
    /// The constraint system with implicit zeros pinned.
    pub network: ForceNetwork,
    /// Force classes: the contacts of each label, and `all`.
    pub classes: ForceClasses,
    /// Counts, ranks and route of the null space.
    pub nullspace: NullSpaceSummary,
    /// The interior start point and how it was found.
    pub interior: InteriorSummary,
    /// Forces zero in every solution, pinned before sampling.
    pub implicit_zeros: Vec<usize>,
    /// The polytope the chains sample.
    pub polytope: Polytope,
    /// Move kind, resync interval and reflection of the chains.
    pub chain: ChainSettings,
    /// Exact maximum of each force (LP), when computed.
    pub force_max: Option<Vec<f64>>,
    /// What rounding did ([`crate::sample::rounding`]).
    pub rounding: RoundingSummary,
    /// Seconds of rounding (QR, pilots, products), included in `setup_seconds`.
    pub rounding_seconds: f64,
    /// Seconds of the whole setup (null space, LPs, rounding, force maxima).
    pub setup_seconds: f64,
}

/// The null-space route a setup took, with the facts only that route has.
#[derive(Debug, Clone, PartialEq)]
pub enum BasisRoute {
    /// Dense orthonormal basis from the SVD of the constraint matrix.
    DenseSvd(SvdFacts),
    /// Dense orthonormal basis built from the sparse projector (projected Gaussian
    /// directions + Householder QR, no SVD).
    DenseFromProjector,
    /// Wheel basis of a triangulated packing plus coarse hat levels.
    Local {
        /// The wheels and the coarse hat levels appended to them
        /// ([`crate::nullspace::multiscale`]).
        levels: Vec<LevelSummary>,
    },
    /// No stored basis: directions projected onto null(A) with a sparse Cholesky factor.
    Projected,
    /// The verified wheels plus a dense orthonormal complement in null(A)
    /// ([`crate::nullspace::mixed`]), built from the dense basis of `from`.
    Mixed {
        /// Wheel columns.
        wheels: usize,
        /// Their rank.
        wheel_rank: usize,
        /// Complement columns.
        complement: usize,
        /// The span check.
        span: MixedSpanCheck,
        /// The dense basis the complement was built from (SVD facts, or none: projector).
        from: Option<SvdFacts>,
        /// Whether the local columns are patch self-stresses (else wheels).
        patches: bool,
    },
}

impl BasisRoute {
    /// The basis kind this route stores (never [`BasisKind::Auto`]): the dense basis from
    /// the projector is a dense basis.
    pub fn kind(&self) -> BasisKind {
        match self {
            BasisRoute::DenseSvd(_) | BasisRoute::DenseFromProjector => BasisKind::Dense,
            BasisRoute::Local { .. } => BasisKind::Local,
            BasisRoute::Projected => BasisKind::Projected,
            BasisRoute::Mixed { patches: false, .. } => BasisKind::Mixed,
            BasisRoute::Mixed { patches: true, .. } => BasisKind::Patches,
        }
    }
}

/// Rank facts of the SVD route (the other routes decide the rank structurally).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SvdFacts {
    /// Largest singular value of the constraint matrix (its units: those of its entries).
    pub sigma_max: f64,
    /// Singular values at or below this count as zero (`rank_rtol * sigma_max`).
    pub rank_tol: f64,
    /// Smallest singular value kept in the rank.
    pub smallest_kept_sigma: f64,
    /// Largest singular value dropped from the rank (0 when none).
    pub largest_dropped_sigma: f64,
}

/// Null-space facts reported in summaries (the `counts` object of summary.json).
#[derive(Debug, Clone)]
pub struct NullSpaceSummary {
    /// The route used, with its own facts.
    pub route: BasisRoute,
    /// Why this route was chosen, and how the basis was checked (projected: the
    /// factorisation, nnz(L), refinement solves and achieved |A p|/|p|).
    pub basis_note: String,
    /// Number of contact forces (unknowns).
    pub n_forces: usize,
    /// Equality rows: balance, scale/stress and pins (dense route: rows of its matrix).
    pub n_equations: usize,
    /// Force-balance rows (d per particle).
    pub balance_rows: usize,
    /// Scale or stress rows (1 for a boxed scene's wall load, 3 or 6 for a stress target).
    pub scale_rows: usize,
    /// Pinned forces (implicit zeros), one row each.
    pub pinned_rows: usize,
    /// Rank of all equality rows.
    pub rank: usize,
    /// Rank of the balance block alone.
    pub balance_rank: usize,
    /// Dimension of the polytope: forces minus rank.
    pub dimension: usize,
    /// max |A w| over the basis columns (relative), or the projector's max |A p|/|p|.
    pub residual_basis: f64,
    /// |A f0 - b| / |b| of the start point.
    pub residual_particular: f64,
    /// Local route with row moves: the row-difference columns appended
    /// ([`crate::nullspace::rows`]); None otherwise (and then absent from summaries).
    pub row_moves: Option<RowSummary>,
}

impl NullSpaceSummary {
    /// The facts every route shares; `n_equations` is the network's row count.
    pub fn new(
        route: BasisRoute,
        basis_note: String,
        net: &ForceNetwork,
        rank: usize,
        balance_rank: usize,
    ) -> NullSpaceSummary {
        NullSpaceSummary {
            route,
            basis_note,
            n_forces: net.n_forces(),
            n_equations: net.rows().n_rows(),
            balance_rows: net.balance.n_rows(),
            scale_rows: net.scale.n_rows(),
            pinned_rows: net.pins.len(),
            rank,
            balance_rank,
            dimension: net.n_forces() - rank,
            residual_basis: 0.0,
            residual_particular: 0.0,
            row_moves: None,
        }
    }

    /// The basis kind stored (dense, local or projected).
    pub fn basis(&self) -> BasisKind {
        self.route.kind()
    }

    /// Local route: the wheels and the coarse levels; empty on the other routes.
    pub fn levels(&self) -> &[LevelSummary] {
        match &self.route {
            BasisRoute::Local { levels } => levels,
            _ => &[],
        }
    }
}

/// summary.json's `counts` object: the SVD facts are 0 and `levels` is empty on the routes
/// that do not have them (the format predates [`BasisRoute`]).
impl Serialize for NullSpaceSummary {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        #[derive(Serialize)]
        struct Counts<'a> {
            basis: BasisKind,
            basis_note: &'a str,
            n_forces: usize,
            n_equations: usize,
            balance_rows: usize,
            scale_rows: usize,
            pinned_rows: usize,
            rank: usize,
            balance_rank: usize,
            dimension: usize,
            sigma_max: f64,
            rank_tol: f64,
            smallest_kept_sigma: f64,
            largest_dropped_sigma: f64,
            residual_basis: f64,
            residual_particular: f64,
            levels: &'a [LevelSummary],
            #[serde(skip_serializing_if = "Option::is_none")]
            row_moves: Option<&'a RowSummary>,
        }
        let svd = match &self.route {
            BasisRoute::DenseSvd(f) | BasisRoute::Mixed { from: Some(f), .. } => *f,
            _ => SvdFacts {
                sigma_max: 0.0,
                rank_tol: 0.0,
                smallest_kept_sigma: 0.0,
                largest_dropped_sigma: 0.0,
            },
        };
        let levels = self.levels();
        Counts {
            basis: self.basis(),
            basis_note: &self.basis_note,
            n_forces: self.n_forces,
            n_equations: self.n_equations,
            balance_rows: self.balance_rows,
            scale_rows: self.scale_rows,
            pinned_rows: self.pinned_rows,
            rank: self.rank,
            balance_rank: self.balance_rank,
            dimension: self.dimension,
            sigma_max: svd.sigma_max,
            rank_tol: svd.rank_tol,
            smallest_kept_sigma: svd.smallest_kept_sigma,
            largest_dropped_sigma: svd.largest_dropped_sigma,
            residual_basis: self.residual_basis,
            residual_particular: self.residual_particular,
            levels,
            row_moves: self.row_moves.as_ref(),
        }
        .serialize(s)
    }
}

/// Interior-point facts reported in summaries.
#[derive(Debug, Clone, Serialize)]
pub struct InteriorSummary {
    /// Smallest force (and distance `(h − g.f)/|g|` to an inequality row) at the start on the
    /// sampled face: the LP's max-min force t, or the start's own where no LP was needed
    /// (class-uniform solution, analytic centre).
    pub margin: f64,
    /// margin / force_unit.
    pub margin_relative: f64,
    /// Margin before implicit zeros were pinned (0 when there are any).
    pub margin_full: f64,
    /// How the start was found: the LP status, or "not needed: ..." for the starts without an LP.
    pub lp_status: String,
    /// |A f - b| of the LP (or of the start without an LP).
    pub primal_residual: f64,
    /// The LP's dual residual (the analytic centre's Newton decrement).
    pub dual_residual: f64,
    /// Iterations of the LP or of Newton.
    pub iterations: u32,
}

/// What the routes hand to [`finish`].
pub(crate) struct Parts {
    pub(crate) net: ForceNetwork,
    pub(crate) nullspace: NullSpaceSummary,
    pub(crate) interior: InteriorSummary,
    pub(crate) implicit_zeros: Vec<usize>,
    pub(crate) polytope: Polytope,
}
