//! Local route: the wheel basis of a triangulated packing with coarse hat levels.
use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::lp::interior;
use crate::lp::interior::InteriorSettings;
use crate::nullspace::multiscale;
use crate::nullspace::wheels;
use crate::nullspace::wheels::LocalBasis;
use crate::run::setup::start::class_uniform_interior;
use crate::run::setup::start::interior_summary;
use crate::run::setup::types::NullSpaceSummary;
use crate::run::setup::types::Parts;
use crate::run::BasisRoute;
use crate::sample::Polytope;

/// Local route: wheel basis, interior point without dense linear algebra (a class-uniform
/// solution when it is strictly positive, else the LP on the sparse reduced rows).
pub(super) fn prepare_local(
    net: ForceNetwork,
    basis: LocalBasis,
    note: String,
    isettings: &InteriorSettings,
    coarse_levels: usize,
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

    let mut nullspace = NullSpaceSummary::new(
        BasisRoute::Local { levels },
        note,
        &net,
        n - basis.dimension,
        basis.balance_rank,
    );
    nullspace.residual_basis = basis.residual_balance.max(basis.residual_scale);
    nullspace.residual_particular = residual_particular;
    let polytope = Polytope::new(offset, directions, net.inequalities.clone(), net.force_unit);
    Ok(Parts {
        net,
        nullspace,
        interior,
        implicit_zeros: Vec::new(),
        polytope,
    })
}
