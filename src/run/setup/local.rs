//! Local route: the wheel basis of a triangulated packing with coarse hat levels.
use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::lp::interior;
use crate::lp::interior::InteriorSettings;
use crate::nullspace::multiscale;
use crate::nullspace::rows;
use crate::nullspace::wheels;
use crate::nullspace::wheels::LocalBasis;
use crate::nullspace::wheels::LocalSettings;
use crate::run::setup::start::class_uniform_interior;
use crate::run::setup::start::interior_summary;
use crate::run::setup::types::NullSpaceSummary;
use crate::run::setup::types::Parts;
use crate::run::BasisRoute;
use crate::run::RowMoves;
use crate::run::AUTO_ROW_MOVES_MIN_ANISOTROPY;
use crate::sample::Polytope;

/// Local route: wheel basis, interior point without dense linear algebra (a class-uniform
/// solution when it is strictly positive, else the LP on the sparse reduced rows).
pub(super) fn prepare_local(
    net: ForceNetwork,
    basis: LocalBasis,
    note: String,
    isettings: &InteriorSettings,
    lsettings: &LocalSettings,
    coarse_levels: usize,
    row_moves: RowMoves,
) -> Result<Parts> {
    let n = net.n_forces();
    let rows = net.rows();
    let b = net.rhs();
    let (offset, interior) = match class_uniform_interior(&net) {
        Some(x) => x,
        None => {
            let (eq, rhs) = crate::lp::start::reduced_equalities(&net);
            let ip = interior::max_min_force_with(&net, eq, rhs)?;
            if ip.margin <= isettings.margin_rtol * net.force_unit {
                return Err(FneError::setting(
                    "basis",
                    "the polytope has implicit zeros (max-min force 0), which the local route does not handle; use --basis dense",
                ));
            }
            let interior = interior_summary(&ip, ip.margin, net.force_unit);
            (ip.forces, interior)
        }
    };
    let residual_particular = rows.relative_residual(&offset, &b);
    let note = format!("{note}; span check {:?}", basis.span_check);
    let ends = wheels::endpoints(&net).map_err(|e| FneError::setting("basis", e.to_string()))?;
    let (directions, levels) =
        multiscale::add_coarse_levels(basis.directions, &ends, coarse_levels);
    // `on` refuses a packing without rows; `auto` goes on without them.
    let rows = if use_rows(&net, row_moves) {
        match rows::row_differences(&net, &ends, lsettings, &offset) {
            Ok(r) => Some(r),
            Err(FneError::Unavailable { .. }) if row_moves == RowMoves::Auto => None,
            Err(FneError::Unavailable { reason, .. }) => {
                return Err(FneError::setting(
                    "row-moves",
                    format!("the row directions are not available: {reason}"),
                ))
            }
            Err(e) => return Err(e),
        }
    } else {
        None
    };
    let directions = match &rows {
        Some(r) => rows::append_rows(directions, r),
        None => directions,
    };

    let mut nullspace = NullSpaceSummary::new(
        BasisRoute::Local { levels },
        note,
        &net,
        n - basis.dimension,
        basis.balance_rank,
    );
    nullspace.residual_basis = basis.residual_balance.max(basis.residual_scale);
    nullspace.residual_particular = residual_particular;
    nullspace.row_moves = rows.map(|r| r.summary);
    let polytope = Polytope::new(offset, directions, net.inequalities.clone(), net.force_unit);
    Ok(Parts {
        net,
        nullspace,
        interior,
        implicit_zeros: Vec::new(),
        polytope,
    })
}

/// Whether the local route adds the row directions: always with `on`, never with `off`;
/// `auto` for stress targets whose deviatoric part (anisotropy and shear rows) is at least
/// [`AUTO_ROW_MOVES_MIN_ANISOTROPY`] of the pressure.
pub(super) fn use_rows(net: &ForceNetwork, row_moves: RowMoves) -> bool {
    match row_moves {
        RowMoves::Off => false,
        RowMoves::On => true,
        RowMoves::Auto => {
            let value = |name: &str| {
                net.scale_names
                    .iter()
                    .position(|n| n == name)
                    .map(|k| net.scale_rhs[k])
            };
            match value("pressure") {
                Some(p) if p != 0.0 => {
                    let a = value("anisotropy*pressure").unwrap_or(0.0);
                    let s = value("shear").unwrap_or(0.0);
                    a.hypot(s) >= AUTO_ROW_MOVES_MIN_ANISOTROPY * p.abs()
                }
                _ => false,
            }
        }
    }
}
