//! Interior points shared by the routes: a class-uniform solution, the analytic centre,
//! and the max-min-force LP with implicit zeros pinned.
use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::lp::centre;
use crate::lp::centre::CentreSettings;
use crate::lp::interior;
use crate::lp::interior::InteriorSettings;
use crate::nullspace::projector::ProjectionWork;
use crate::nullspace::projector::Projector;
use crate::run::setup::types::InteriorSummary;
use std::time::Instant;

/// A class-uniform solution of `A f = b` ([`crate::lp::start::class_uniform_point`]) as an interior
/// point, when there is one and it satisfies every inequality row strictly: no LP needed.
/// The margin is the smallest force or distance `(h − g.f)/|g|` to an inequality row.
pub(super) fn class_uniform_interior(net: &ForceNetwork) -> Option<(Vec<f64>, InteriorSummary)> {
    let (f, res) = crate::lp::start::class_uniform_point(net, 1e-10)?;
    let mut margin = f.iter().cloned().fold(f64::INFINITY, f64::min);
    for g in &net.inequalities {
        margin = margin.min((g.upper - g.eval(&f)) / g.norm());
    }
    if margin.is_nan() || margin <= 0.0 {
        return None;
    }
    let interior = InteriorSummary {
        margin,
        margin_relative: margin / net.force_unit,
        margin_full: margin,
        lp_status: "not needed: class-uniform solution".into(),
        primal_residual: res,
        dual_residual: 0.0,
        iterations: 0,
    };
    Some((f, interior))
}

/// Summary of an LP interior point; `margin_full` is the margin before pinning.
pub(super) fn interior_summary(
    ip: &interior::InteriorPoint,
    margin_full: f64,
    force_unit: f64,
) -> InteriorSummary {
    InteriorSummary {
        margin: ip.margin,
        margin_relative: ip.margin / force_unit,
        margin_full,
        lp_status: ip.lp.status.clone(),
        primal_residual: ip.lp.primal_residual,
        dual_residual: ip.lp.dual_residual,
        iterations: ip.lp.iterations,
    }
}

/// What [`pinned_interior_point`] needs of a network with its current pins: independent
/// equality rows for the LPs and, where the route has one, an interior point found without
/// an LP (or why the attempt gave up).
pub(super) struct Face {
    pub(super) eq: Vec<Vec<(usize, f64)>>,
    pub(super) rhs: Vec<f64>,
    pub(super) start: Option<Result<interior::InteriorPoint>>,
}

/// An interior point with implicit zeros pinned into `net` (dense and projected routes).
/// `face` gives the [`Face`] of a network with its current pins. A point from `face` with
/// margin above `margin_rtol * force_unit` is taken as it is: a strictly positive solution
/// proves that no force vanishes identically. Otherwise the max-min-force LP decides
/// (infeasible, implicit zeros, or its point). Returns the point, the margin before pinning
/// and the implicit zeros.
pub(super) fn pinned_interior_point(
    net: &mut ForceNetwork,
    isettings: &InteriorSettings,
    mut face: impl FnMut(&ForceNetwork) -> Result<Face>,
) -> Result<(interior::InteriorPoint, f64, Vec<usize>)> {
    let thin = isettings.margin_rtol * net.force_unit;
    // The given point if it is clearly interior, else the LP (with the reason appended).
    let point = |net: &ForceNetwork, f: Face| -> Result<interior::InteriorPoint> {
        let note = match f.start {
            Some(Ok(ip)) if ip.margin > thin => return Ok(ip),
            Some(Ok(ip)) => Some(format!(
                "analytic centre margin {:.1e} not above {:.0e} of the force unit",
                ip.margin / net.force_unit,
                isettings.margin_rtol
            )),
            Some(Err(reason)) => Some(reason.to_string()),
            None => None,
        };
        let mut ip = interior::max_min_force_with(net, f.eq, f.rhs)?;
        if let Some(note) = note {
            ip.lp.status = format!("{} (analytic centre not used: {note})", ip.lp.status);
        }
        Ok(ip)
    };
    let f = face(net)?;
    let (eq, rhs) = (f.eq.clone(), f.rhs.clone());
    let mut ip = point(net, f)?;
    let margin_full = ip.margin;
    let mut implicit_zeros = Vec::new();
    if ip.margin <= thin {
        implicit_zeros = interior::implicit_zeros_with(net, eq, rhs, isettings)?;
        net.pins.extend(implicit_zeros.iter().cloned());
        net.pins.sort_unstable();
        net.pins.dedup();
        let f = face(net)?;
        ip = point(net, f)?;
        if ip.margin <= thin && net.pins.len() < net.n_forces() {
            return Err(FneError::Numerical {
                stage: "interior point".into(),
                detail: format!(
                    "after pinning {} implicit zeros the smallest free force is still {:.3e} (relative {:.3e}); the polytope is too thin to sample",
                    implicit_zeros.len(),
                    ip.margin,
                    ip.margin / net.force_unit
                ),
            });
        }
    }
    Ok((ip, margin_full, implicit_zeros))
}

/// The analytic centre ([`centre::analytic_centre`]) on the projector's independent rows,
/// corrected onto `A f = b`, as an interior point (the LP record says how it was found).
pub(super) fn centre_point(
    net: &ForceNetwork,
    proj: &Projector,
    work: &mut ProjectionWork,
    csettings: &CentreSettings,
) -> Result<interior::InteriorPoint> {
    let t0 = Instant::now();
    let (rows, rhs, n_balance) = proj.independent_rows(net);
    let c = centre::analytic_centre(net, &rows, &rhs, n_balance, csettings)?;
    let mut f = c.forces;
    proj.correct(&mut f, work)?;
    let mut margin = f64::INFINITY;
    for (i, &x) in f.iter().enumerate() {
        if !proj.is_pinned(i) {
            margin = margin.min(x);
        }
    }
    for g in &net.inequalities {
        margin = margin.min((g.upper - g.eval(&f)) / g.norm());
    }
    let residual = net.rows().relative_residual(&f, &net.rhs());
    Ok(interior::InteriorPoint {
        forces: f,
        margin,
        lp: crate::lp::LpSolution {
            status: format!(
                "not needed: analytic centre (Newton, {} iterations, decrement {:.2})",
                c.iterations, c.decrement
            ),
            x: Vec::new(),
            objective: -margin,
            objective_dual: f64::NAN,
            primal_residual: residual,
            dual_residual: c.decrement,
            iterations: c.iterations as u32,
            solve_time_s: t0.elapsed().as_secs_f64(),
        },
    })
}
