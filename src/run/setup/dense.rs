//! Dense route: LP interior point (implicit zeros pinned), SVD basis.
use crate::constraints::ForceNetwork;
use crate::error::Result;
use crate::lp::interior;
use crate::lp::interior::InteriorSettings;
use crate::nullspace;
use crate::nullspace::basis::Directions;
use crate::nullspace::NullSpaceSettings;
use crate::run::setup::start::interior_summary;
use crate::run::setup::start::pinned_interior_point;
use crate::run::setup::start::Face;
use crate::run::setup::types::NullSpaceSummary;
use crate::run::setup::types::Parts;
use crate::run::BasisRoute;
use crate::run::SvdFacts;
use crate::sample::Polytope;

/// Dense route: LP interior point (implicit zeros pinned), SVD basis.
pub(super) fn prepare_dense(
    mut net: ForceNetwork,
    note: String,
    isettings: &InteriorSettings,
    nsettings: &NullSpaceSettings,
    ns_before_pins: nullspace::NullSpace,
) -> Result<Parts> {
    let isettings = *isettings;
    let (ip, margin_full, implicit_zeros) = pinned_interior_point(&mut net, &isettings, |n| {
        let (eq, rhs) = interior::lp_equalities(n, isettings.rank_rtol)?;
        Ok(Face {
            eq,
            rhs,
            start: None,
        })
    })?;
    let ns = if implicit_zeros.is_empty() {
        ns_before_pins
    } else {
        nullspace::dense(&net, nsettings)?
    };
    let n = net.n_forces();
    // Project the LP point onto A f = b exactly: f = f0 + V V^T (f_lp - f0).
    let mut offset = ns.particular.clone();
    let diff: Vec<f64> = ip
        .forces
        .iter()
        .zip(&ns.particular)
        .map(|(a, b)| a - b)
        .collect();
    for k in 0..ns.dimension {
        let col = ns.column(k);
        let c: f64 = col.iter().zip(&diff).map(|(a, b)| a * b).sum();
        for i in 0..n {
            offset[i] += c * col[i];
        }
    }
    for &p in &net.pins {
        offset[p] = 0.0;
    }
    let directions = Directions::from_dense(n, &ns.basis, 1e-14, &net.pins, true);
    let polytope = Polytope::new(offset, directions, net.inequalities.clone(), net.force_unit);
    let svd = SvdFacts {
        sigma_max: ns.sigma_max,
        rank_tol: ns.rank_tol,
        smallest_kept_sigma: ns.smallest_kept_sigma,
        largest_dropped_sigma: ns.largest_dropped_sigma,
    };
    let mut nullspace = NullSpaceSummary::new(
        BasisRoute::DenseSvd(svd),
        note,
        &net,
        ns.rank,
        ns.balance_rank,
    );
    // The SVD's own counts (its matrix may hold rows the network does not list separately).
    nullspace.n_equations = ns.n_rows;
    nullspace.dimension = ns.dimension;
    nullspace.residual_basis = ns.residual_basis;
    nullspace.residual_particular = ns.residual_particular;
    let interior = interior_summary(&ip, margin_full, net.force_unit);
    Ok(Parts {
        net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
    })
}
