//! Mixed route: the verified wheels plus a dense orthonormal complement
//! ([`crate::nullspace::mixed`]), built on the parts of a dense route (the SVD's basis, or the
//! one the projector builds): same start point, pins and counts, other directions.
use crate::error::{FneError, Result};
use crate::nullspace::basis::dense_columns;
use crate::nullspace::patches::{patch_self_stresses, PatchSettings};
use crate::nullspace::wheels::{self, LocalSettings};
use crate::nullspace::{localize, mixed};
use crate::run::setup::types::Parts;
use crate::run::BasisRoute;
use crate::run::{
    AUTO_MIXED_MAX_DIMENSION, AUTO_MIXED_MIN_WHEEL_FRACTION, AUTO_PATCHES_MAX_WHEEL_FRACTION,
    AUTO_PATCHES_MIN_FORCES,
};
use crate::sample::Polytope;

/// Replace the dense orthonormal directions of `parts` by the mixed basis built from them;
/// `note` says why the route was chosen. [`FneError::Unavailable`] when `parts` has no dense
/// orthonormal basis (the projector's route kept no basis) or the mixed basis does not exist.
pub(super) fn prepare_mixed(
    parts: Parts,
    note: String,
    lsettings: &LocalSettings,
    patches: Option<&PatchSettings>,
) -> Result<Parts> {
    let (m, n_local) = build(&parts, lsettings, patches)?;
    let what = match patches {
        None => Columns::Wheels,
        Some(p) => Columns::patches(p, n_local),
    };
    Ok(install(parts, m, note, what))
}

/// `--basis auto` on the dense basis from the projector: the mixed basis where the verified
/// wheels number at least [`AUTO_MIXED_MIN_WHEEL_FRACTION`] of the dimension, the dimension
/// is at most [`AUTO_MIXED_MAX_DIMENSION`] and it passes its span check, else `parts`
/// unchanged.
pub(super) fn auto_mixed(
    parts: Parts,
    lsettings: &LocalSettings,
    patches: &PatchSettings,
) -> Result<Parts> {
    let d = parts.nullspace.dimension;
    let k = match wheels::verified_wheels(&parts.net, lsettings) {
        Ok(w) => w.wheels.len(),
        Err(FneError::Unavailable { .. }) => 0,
        Err(e) => return Err(e),
    };
    if d == 0
        || d > AUTO_MIXED_MAX_DIMENSION
        || (k as f64) < AUTO_MIXED_MIN_WHEEL_FRACTION * d as f64
    {
        return auto_patches(parts, k, lsettings, patches);
    }
    match build(&parts, lsettings, None) {
        Ok((m, _)) => {
            let note = format!(
                "mixed: auto, {k} verified wheels >= {AUTO_MIXED_MIN_WHEEL_FRACTION} x dimension {d}"
            );
            Ok(install(parts, m, note, Columns::Wheels))
        }
        Err(FneError::Unavailable { .. }) => Ok(parts),
        Err(e) => Err(e),
    }
}

/// `--basis auto` where the wheels are too few for the mixed basis: the patch route on 2D
/// packings of at least [`AUTO_PATCHES_MIN_FORCES`] forces with `wheels` below
/// [`AUTO_PATCHES_MAX_WHEEL_FRACTION`] of the dimension (jammed packings, not diluted
/// lattices), when it finds patch self-stresses and passes its span check; else `parts`
/// unchanged.
fn auto_patches(
    parts: Parts,
    wheels: usize,
    lsettings: &LocalSettings,
    patches: &PatchSettings,
) -> Result<Parts> {
    let n = parts.net.n_forces();
    let d = parts.nullspace.dimension;
    if parts.net.dimension != 2
        || n < AUTO_PATCHES_MIN_FORCES
        || d == 0
        || wheels as f64 >= AUTO_PATCHES_MAX_WHEEL_FRACTION * d as f64
    {
        return Ok(parts);
    }
    match build(&parts, lsettings, Some(patches)) {
        Ok((m, n_local)) => {
            let note = format!(
                "patches: auto, a 2D packing of {n} >= {AUTO_PATCHES_MIN_FORCES} forces with {wheels} verified wheels < {AUTO_PATCHES_MAX_WHEEL_FRACTION} x dimension {d}"
            );
            Ok(install(parts, m, note, Columns::patches(patches, n_local)))
        }
        Err(FneError::Unavailable { .. }) => Ok(parts),
        Err(e) => Err(e),
    }
}

/// The mixed basis on the dense orthonormal basis of `parts`, and how many of its local
/// columns localise the patch route's complement ([`localize`]).
fn build(
    parts: &Parts,
    lsettings: &LocalSettings,
    patches: Option<&PatchSettings>,
) -> Result<(mixed::MixedBasis, usize)> {
    let nullspace = &parts.nullspace;
    if !matches!(
        nullspace.route,
        BasisRoute::DenseSvd(_) | BasisRoute::DenseFromProjector
    ) {
        return Err(FneError::Unavailable {
            method: "mixed basis (wheels + complement)".into(),
            reason: format!(
                "it needs a dense orthonormal basis of null(A), and this scene got none ({})",
                nullspace.basis_note
            ),
        });
    }
    let dirs = parts
        .polytope
        .columns()
        .filter(|d| d.orthonormal)
        .ok_or_else(|| {
            FneError::State("mixed route: the dense route stored no orthonormal basis".into())
        })?;
    let v = dense_columns(dirs);
    if let Some(psettings) = patches {
        let p = patch_self_stresses(&parts.net, psettings, lsettings)?;
        if p.columns.is_empty() {
            return Err(FneError::Unavailable {
                method: "patch basis (self-stresses + complement)".into(),
                reason: format!("none of the {} patches holds a self-stress", p.patches),
            });
        }
        let residual = p.residual_balance.max(p.residual_scale);
        if psettings.complement_radius == 0 {
            let m = mixed::mixed_basis_from(
                &parts.net,
                v.as_ref(),
                p.seeds,
                p.columns,
                residual,
                psettings.min_coverage,
            )?;
            return Ok((m, 0));
        }
        let first = mixed::mixed_basis_from(
            &parts.net,
            v.as_ref(),
            p.seeds.clone(),
            p.columns.clone(),
            residual,
            psettings.min_coverage,
        )?;
        if first.complement == 0 {
            return Ok((first, 0));
        }
        // Localise the dense complement: local columns for it, then the (smaller) dense
        // complement of what all local columns cover.
        let dirs = &first.directions;
        let comp = &dirs.vals[dirs.col_ptr[dirs.n_sparse]..];
        let loc = localize::localized_complement(&parts.net, comp, psettings.complement_radius)?;
        let (lp, lw): (Vec<usize>, Vec<_>) = loc.into_iter().unzip();
        let kept = wheels::keep_verified(&parts.net, lp, lw, lsettings.residual_tol);
        if kept.wheels.is_empty() {
            return Ok((first, 0));
        }
        let n_local = kept.wheels.len();
        let (mut seeds, mut cols) = (p.seeds, p.columns);
        seeds.extend(kept.particles);
        cols.extend(kept.wheels);
        let basis = mixed::mixed_basis_from(
            &parts.net,
            v.as_ref(),
            seeds,
            cols,
            residual.max(kept.residual_balance).max(kept.residual_scale),
            psettings.min_coverage,
        )?;
        Ok((basis, n_local))
    } else {
        Ok((mixed::mixed_basis(&parts.net, v.as_ref(), lsettings)?, 0))
    }
}

impl Columns {
    /// The patch route's columns under `p`, `local_complement` of them localising the
    /// complement.
    fn patches(p: &PatchSettings, local_complement: usize) -> Columns {
        Columns::Patches {
            local_complement,
            radius: p.complement_radius,
            coverage: p.min_coverage,
        }
    }
}

/// `parts` with the mixed basis `m` as its directions.
/// What the local columns of a mixed basis are.
enum Columns {
    Wheels,
    /// Patch self-stresses, the last `local_complement` of them localising the complement
    /// in regions of `radius` hops; `coverage`: the coverage threshold.
    Patches {
        local_complement: usize,
        radius: usize,
        coverage: f64,
    },
}

/// `parts` with the mixed basis `m` as its directions.
fn install(parts: Parts, m: mixed::MixedBasis, note: String, columns: Columns) -> Parts {
    let patches = matches!(columns, Columns::Patches { .. });
    let Parts {
        net,
        mut nullspace,
        interior,
        implicit_zeros,
        polytope,
    } = parts;
    let from = match &nullspace.route {
        BasisRoute::DenseSvd(f) => Some(*f),
        _ => None,
    };
    let k = m.wheel_particles.len();
    let local = match columns {
        Columns::Patches {
            local_complement,
            radius,
            ..
        } if local_complement > 0 => format!(
            ", of them {local_complement} localising the complement (regions of {radius} hops)"
        ),
        _ => String::new(),
    };
    let what = if patches {
        "patch self-stresses"
    } else {
        "wheels"
    };
    let perp = if let Columns::Patches { coverage, .. } = columns {
        format!("orthonormal, ⟂ the span the {what} cover with singular value >= {coverage}")
    } else {
        format!("orthonormal, ⟂ the {what}")
    };
    nullspace.basis_note = format!(
        "{note}: {k} verified {what}{local} (rank {}) + {} dense complement columns ({perp}); span check: rank {} = dimension {}, |wᵀc|/|w| {:.1e}, distance from null(A) {:.1e}, wheel residual {:.1e}; built from: {}",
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
        patches,
    };
    let offset = polytope.offset;
    let polytope = Polytope::new(
        offset,
        m.directions,
        net.inequalities.clone(),
        net.force_unit,
    );
    Parts {
        net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
    }
}
