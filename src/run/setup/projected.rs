//! Projected route: the sparse Cholesky projector onto null(A), or the dense orthonormal
//! basis built from it.
use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::lp::interior;
use crate::nullspace::basis::Directions;
use crate::nullspace::projector::ProjectionWork;
use crate::nullspace::projector::Projector;
use crate::run::setup::start::centre_point;
use crate::run::setup::start::class_uniform_interior;
use crate::run::setup::start::interior_summary;
use crate::run::setup::start::pinned_interior_point;
use crate::run::setup::start::Face;
use crate::run::setup::types::NullSpaceSummary;
use crate::run::setup::types::Parts;
use crate::run::BasisRoute;
use crate::run::NumericsSettings;
use crate::sample::Polytope;
use rand::RngExt;
use rand::SeedableRng;
use std::sync::Arc;

/// The projector's basis is used only when `max |A Q|` (relative to the largest entry of A)
/// is at most this; else the projected route is kept.
const DENSE_FROM_PROJECTOR_MAX_RESIDUAL: f64 = 1e-10;

/// Projected route: sparse Cholesky projector, interior point from a class-uniform solution
/// or the LP on the projector's independent rows (implicit zeros pinned, the projector then
/// rebuilt without the pinned columns), projected onto `A f = b`.
pub(super) fn prepare_projected(
    mut net: ForceNetwork,
    note: String,
    numerics: &NumericsSettings,
    dense_budget: Option<usize>,
) -> Result<Parts> {
    let psettings = numerics.projector;
    let isettings = &numerics.interior;
    let mut proj = Projector::new(&net, &psettings)?;
    // The balance rank is reported for the network as given (as on the dense route), before
    // implicit zeros are removed as columns.
    let balance_rank = proj.balance_rank();
    let mut work = ProjectionWork::default();
    // Consistency first, as on the dense route: the LPs see only independent rows.
    let (least_norm, _) = proj.least_norm_solution(&mut work)?;
    let miss = net.rows().relative_residual(&least_norm, &net.rhs());
    if miss.is_nan() || miss > 1e-8 {
        return Err(FneError::Inconsistent(format!(
            "the closest solution of A f = b misses by {miss:.3e} (relative): the stress/scale rows contradict force balance"
        )));
    }
    // Boundedness: a positive row, or a positive combination of the rows from one solve,
    // proves it; else the LP.
    if !proj.ones_certify_bounded(&mut work)? {
        interior::check_bounded_with(&net, proj.lp_equalities(&net).0)?;
    }
    let (start, interior, implicit_zeros) = match class_uniform_interior(&net) {
        Some((f, s)) => (f, s, Vec::new()),
        None => {
            let (ip, margin_full, zeros) = pinned_interior_point(&mut net, isettings, |nw| {
                if proj.pins() != nw.pins.as_slice() {
                    proj = Projector::new(nw, &psettings)?;
                }
                let (eq, rhs) = proj.lp_equalities(nw);
                let start = Some(centre_point(nw, &proj, &mut work, &numerics.centre));
                Ok(Face { eq, rhs, start })
            })?;
            let s = interior_summary(&ip, margin_full, net.force_unit);
            (ip.forces, s, zeros)
        }
    };
    let mut offset = start;
    proj.correct(&mut offset, &mut work)?;
    // One batch of directions from a fixed stream, to report the projector's accuracy.
    let n = net.n_forces();
    let b = proj.batch_size();
    let mut test_rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0x9e37_79b9_7f4a_7c15);
    let mut dirs: Vec<f64> = (0..n * b)
        .map(|_| test_rng.sample::<f64, _>(rand_distr::StandardNormal))
        .collect();
    let test = proj.project(&mut dirs, b, &mut work)?;
    let rows = net.rows();
    let r = &proj.report;
    let basis_note = format!(
        "{note}; sparse Cholesky of A Aᵀ ({} rows, AMD on the balance block, scale rows last, {}{}): nnz(A Aᵀ) {}, nnz(L) {}, {} dependent rows ({} balance), smallest kept pivot {:.2e} (tolerance {:.0e}); batches of {b}: {} solve(s) per projection, max |A p|/|p| {:.1e}",
        r.n_rows,
        if r.supernodal { "supernodal" } else { "simplicial" },
        if r.detection_pass { ", after a simplicial pass found the dependent rows" } else { "" },
        r.nnz_aat,
        r.nnz_l,
        r.dependent_rows,
        r.dependent_balance_rows,
        r.smallest_kept_pivot,
        psettings.pivot_tol,
        test.solves,
        test.residual,
    );
    let mut nullspace = NullSpaceSummary::new(
        BasisRoute::Projected,
        basis_note,
        &net,
        proj.rank(),
        balance_rank,
    );
    nullspace.dimension = proj.dimension();
    nullspace.residual_basis = test.residual;
    nullspace.residual_particular = rows.relative_residual(&offset, &net.rhs());
    let d = proj.dimension();
    if let Some(budget) = dense_budget.filter(|&b| d > 0 && n.saturating_mul(d) <= b) {
        let (q, residual) = proj.dense_null_basis(&net, &mut work)?;
        if residual <= DENSE_FROM_PROJECTOR_MAX_RESIDUAL {
            let directions = Directions::from_dense(n, &q, 1e-14, &net.pins, true);
            let polytope =
                Polytope::new(offset, directions, net.inequalities.clone(), net.force_unit);
            let mut nullspace = nullspace;
            nullspace.route = BasisRoute::DenseFromProjector;
            nullspace.basis_note = format!(
                "dense: auto, an orthonormal basis of null(A) from the sparse projector ({n} x {d} = {} MB <= {} MB: {d} projected Gaussian directions orthonormalised, projected and orthonormalised again (Cholesky QR, Householder where it fails), |A Q| {residual:.1e}; no SVD), instead of {}",
                n * d * 16 / 1_000_000,
                budget * 16 / 1_000_000,
                nullspace.basis_note
            );
            nullspace.residual_basis = residual;
            return Ok(Parts {
                net,
                nullspace,
                interior,
                implicit_zeros,
                polytope,
            });
        }
    }
    let polytope = Polytope::projected(
        offset,
        Arc::new(proj),
        net.inequalities.clone(),
        net.force_unit,
    );
    Ok(Parts {
        net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
    })
}
