//! Mixed route: the verified wheels plus a dense orthonormal complement
//! ([`crate::nullspace::mixed`]), built on the parts of a dense route (the SVD's basis, or the
//! one the projector builds): same start point, pins and counts, other directions.
use crate::error::{FneError, Result};
use crate::nullspace::basis::dense_columns;
use crate::nullspace::mixed;
use crate::nullspace::wheels::LocalSettings;
use crate::run::setup::types::Parts;
use crate::run::BasisRoute;
use crate::sample::Polytope;

/// Replace the dense orthonormal directions of `parts` by the mixed basis built from them;
/// `note` says why the route was chosen. [`FneError::Unavailable`] when `parts` has no dense
/// orthonormal basis (the projector's route kept no basis) or the mixed basis does not exist.
pub(super) fn prepare_mixed(
    parts: Parts,
    note: String,
    lsettings: &LocalSettings,
) -> Result<Parts> {
    let Parts {
        net,
        mut nullspace,
        interior,
        implicit_zeros,
        polytope,
    } = parts;
    let from = match &nullspace.route {
        BasisRoute::DenseSvd(f) => Some(*f),
        BasisRoute::DenseFromProjector => None,
        _ => {
            return Err(FneError::Unavailable {
                method: "mixed basis (wheels + complement)".into(),
                reason: format!(
                    "it needs a dense orthonormal basis of null(A), and this scene got none ({})",
                    nullspace.basis_note
                ),
            })
        }
    };
    let dirs = polytope
        .columns()
        .filter(|d| d.orthonormal)
        .ok_or_else(|| {
            FneError::State("mixed route: the dense route stored no orthonormal basis".into())
        })?;
    let v = dense_columns(dirs);
    let m = mixed::mixed_basis(&net, v.as_ref(), lsettings)?;
    let k = m.wheel_particles.len();
    nullspace.basis_note = format!(
        "{note}: {k} verified wheels (rank {}) + {} dense complement columns (orthonormal, ⟂ the wheels); span check: rank {} = dimension {}, |wᵀc|/|w| {:.1e}, distance from null(A) {:.1e}, wheel residual {:.1e}; built from: {}",
        m.wheel_rank,
        m.complement,
        m.span.rank,
        m.span.null_dimension,
        m.span.orthogonality,
        m.span.outside,
        m.residual_wheels,
        nullspace.basis_note
    );
    nullspace.route = BasisRoute::Mixed {
        wheels: k,
        wheel_rank: m.wheel_rank,
        complement: m.complement,
        span: m.span,
        from,
    };
    let offset = polytope.offset;
    let polytope = Polytope::new(
        offset,
        m.directions,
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
