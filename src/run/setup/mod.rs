//! The setup of a run: everything computed before the chains start. [`prepare`] chooses the
//! null-space route ([`BasisKind`]), finds a strictly interior start (implicit zeros pinned),
//! builds the polytope and the chain settings. One file per route: [`dense`] (SVD),
//! [`local`] (wheels), [`mixed`] (wheels + a dense complement), [`projected`] (sparse projector, or the dense basis built from it);
//! [`start`] holds the interior-point steps they share.
use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::lp::interior;
use crate::lp::interior::InteriorSettings;
use crate::nullspace;
use crate::nullspace::wheels;
use crate::nullspace::wheels::LocalBasis;
use crate::run::setup::dense::prepare_dense;
use crate::run::setup::local::prepare_local;
use crate::run::setup::mixed::{auto_mixed, prepare_mixed};
use crate::run::setup::projected::prepare_projected;
use crate::run::BasisKind;
use crate::run::RowMoves;
use crate::run::SampleSettings;
use crate::run::AUTO_DENSE_FROM_PROJECTOR_MAX_ENTRIES;
use crate::run::AUTO_DENSE_MAX_FORCES;
use crate::run::AUTO_PROJECTED_MIN_FORCES;
use crate::run::ISOTROPIC_MAX_DIMENSION;
use crate::run::PROJECTED_RESYNC_EVERY;
use crate::sample::rounding;
use crate::sample::ChainSettings;
use crate::sample::DirectionSource;
use crate::sample::MoveKind;
use std::time::Instant;

mod dense;
mod local;
mod mixed;
mod projected;
mod start;
mod types;

pub(crate) use types::Parts;
pub use types::{BasisRoute, InteriorSummary, NullSpaceSummary, Setup, SvdFacts};

/// Prepare a network for sampling: choose the null-space route ([`BasisKind`]), find an
/// interior point, build the polytope.
pub fn prepare(net: ForceNetwork, settings: &SampleSettings) -> Result<Setup> {
    settings.validate()?;
    settings.check_size(net.n_forces(), net.classes().len())?;
    let t0 = Instant::now();
    let numerics = &settings.numerics;
    let isettings = numerics.interior;
    let n = net.n_forces();
    let lsettings = numerics.local;
    let route = match settings.basis {
        BasisKind::Dense => Route::Dense("dense: requested".to_string()),
        BasisKind::Projected => Route::Projected("projected: requested".to_string()),
        BasisKind::Local => match wheels::wheel_basis(&net, &lsettings) {
            Ok(b) => Route::Local(b, "local: requested".to_string()),
            Err(reason) => {
                return Err(FneError::setting(
                    "basis",
                    format!("the local (wheel) basis is not available: {reason}"),
                ))
            }
        },
        BasisKind::Mixed => Route::Mixed(
            n <= AUTO_DENSE_MAX_FORCES,
            false,
            "mixed: requested".to_string(),
        ),
        BasisKind::Patches => Route::Mixed(
            n <= AUTO_DENSE_MAX_FORCES,
            true,
            "patches: requested".to_string(),
        ),
        BasisKind::Auto if n <= AUTO_DENSE_MAX_FORCES => {
            Route::Dense(format!("dense: auto, {n} <= {AUTO_DENSE_MAX_FORCES} forces"))
        }
        BasisKind::Auto => match wheels::wheel_basis(&net, &lsettings) {
            Ok(b) => Route::Local(
                b,
                format!(
                    "local: auto, {n} > {AUTO_DENSE_MAX_FORCES} forces and the wheels span null(A)"
                ),
            ),
            Err(reason) if n > AUTO_PROJECTED_MIN_FORCES => Route::Projected(format!(
                "projected: auto, the local basis is not available ({reason}) and {n} > {AUTO_PROJECTED_MIN_FORCES} forces"
            )),
            Err(reason) => Route::Dense(format!(
                "dense: auto, the local basis is not available ({reason})"
            )),
        },
    };
    if settings.row_moves == RowMoves::On && !matches!(route, Route::Local(..)) {
        return Err(FneError::setting(
            "row-moves",
            "row moves are directions of the local (wheel) route, and this run uses another route: use --basis local, or drop --row-moves on",
        ));
    }
    let requested = settings.basis != BasisKind::Auto;
    let parts = match route {
        Route::Mixed(via_svd, patches, note) => {
            let base = if via_svd {
                dense_parts(net, "dense basis by SVD".into(), settings)?
            } else {
                prepare_projected(
                    net,
                    "dense basis from the projector".into(),
                    numerics,
                    Some(AUTO_DENSE_FROM_PROJECTOR_MAX_ENTRIES),
                )?
            };
            let psettings = patches.then_some(&numerics.patches);
            prepare_mixed(base, note, &lsettings, psettings).map_err(|e| match e {
                FneError::Unavailable { reason, .. } if requested => FneError::setting(
                    "basis",
                    format!(
                        "the {} is not available: {reason}",
                        if patches {
                            "patch basis (self-stresses + complement)"
                        } else {
                            "mixed basis (wheels + complement)"
                        }
                    ),
                ),
                e => e,
            })?
        }
        Route::Local(b, note) => {
            interior::check_bounded(&net, &isettings)?;
            prepare_local(
                net,
                b,
                note,
                &isettings,
                &lsettings,
                settings.coarse_levels,
                settings.row_moves,
            )?
        }
        Route::Dense(note) => dense_parts(net, note, settings)?,
        Route::Projected(note) => {
            let auto = settings.basis == BasisKind::Auto;
            let budget = auto.then_some(AUTO_DENSE_FROM_PROJECTOR_MAX_ENTRIES);
            let parts = prepare_projected(net, note, numerics, budget)?;
            if auto && parts.nullspace.route == BasisRoute::DenseFromProjector {
                auto_mixed(parts, &lsettings, &numerics.patches)?
            } else {
                parts
            }
        }
    };
    finish(parts, settings, &isettings, t0)
}

/// The dense route's parts (SVD basis).
fn dense_parts(net: ForceNetwork, note: String, settings: &SampleSettings) -> Result<Parts> {
    let numerics = &settings.numerics;
    // The null space first: it reports an inconsistent A f = b (e.g. a load on a cluster
    // that no wall holds) as such. The LPs see only independent rows and would misreport it.
    let ns = nullspace::dense(&net, &numerics.nullspace)?;
    interior::check_bounded(&net, &numerics.interior)?;
    prepare_dense(net, note, &numerics.interior, &numerics.nullspace, ns)
}

/// The null-space route chosen, with the reason.
enum Route {
    Dense(String),
    /// Wheels (or patch self-stresses: the second flag) + complement, on the SVD's basis
    /// (true) or the projector's.
    Mixed(bool, bool, String),
    Local(LocalBasis, String),
    Projected(String),
}

/// Common tail: move kind, chain settings, exact force maxima.
fn finish(
    parts: Parts,
    settings: &SampleSettings,
    isettings: &InteriorSettings,
    t0: Instant,
) -> Result<Setup> {
    let Parts {
        net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
    } = parts;
    let n = net.n_forces();
    let dimension = nullspace.dimension;
    let isettings = *isettings;
    // Isotropic moves cost O(n D) each, coordinate moves O(nnz of one column): isotropic for
    // low-dimensional polytopes (as in the thesis's construction), coordinate above.
    // The projected route has only isotropic moves.
    let default_moves = match &polytope.source {
        DirectionSource::Projected(_) => MoveKind::Isotropic,
        DirectionSource::Columns(d) if d.orthonormal && dimension <= ISOTROPIC_MAX_DIMENSION => {
            MoveKind::Isotropic
        }
        DirectionSource::Columns(_) => MoveKind::Coordinate,
    };
    let moves = settings.moves.unwrap_or(default_moves);
    let reflect = settings.reflect.resolve(moves)?;
    if moves == MoveKind::Isotropic && !polytope.isotropic_available() {
        return Err(FneError::setting(
            "moves",
            "isotropic moves need an orthonormal basis",
        ));
    }
    if moves == MoveKind::Coordinate && polytope.columns().is_none() {
        return Err(FneError::setting(
            "moves",
            "the projected route stores no directions: use isotropic moves",
        ));
    }
    let k = polytope.n_directions().max(1) as u64;
    let resync_every = match &polytope.source {
        DirectionSource::Projected(_) => PROJECTED_RESYNC_EVERY,
        DirectionSource::Columns(_) => crate::sample::resync_every_for(k),
    };
    let chain = ChainSettings {
        moves,
        resync_every,
        reflect,
    };
    // Moves were chosen for the orthonormal basis; rounding keeps them (isotropic: W' g).
    let dense = nullspace.basis() == BasisKind::Dense;
    let (polytope, rounded) = rounding::apply(polytope, settings.rounding, dense, settings.seed)?;
    let force_max = if n <= settings.exact_fmax_limit && dimension > 0 {
        let mut fm = vec![0.0; n];
        let mut pinned = vec![false; n];
        for &p in &net.pins {
            pinned[p] = true;
        }
        for i in 0..n {
            if !pinned[i] {
                let sol = interior::maximise(&net, &[(i, 1.0)], &isettings)?;
                fm[i] = sol.x[i].max(0.0);
            }
        }
        Some(fm)
    } else {
        None
    };
    Ok(Setup {
        classes: net.classes(),
        network: net,
        nullspace,
        interior,
        implicit_zeros,
        polytope,
        chain,
        force_max,
        rounding: rounded.summary,
        rounding_seconds: rounded.seconds,
        setup_seconds: t0.elapsed().as_secs_f64(),
    })
}
