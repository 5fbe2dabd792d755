//! One extremal anisotropy: the interior-point LP over the optimal face and the crossover to
//! a vertex of that face, with the checks that decide which of the two gives τ.

use super::{Extremum, LpRecord};
use crate::constraints::ForceNetwork;
use crate::error::{FneError, Result};
use crate::lp::vertex::{purify, VertexSettings};
use crate::lp::{LinearProgram, LpOutcome};

pub(super) fn extremum(
    net: &ForceNetwork,
    tolerance: f64,
    eq: &[Vec<(usize, f64)>],
    eq_rhs: &[f64],
    tau_coeffs: &[(usize, f64)],
    sign: f64,
    what: &str,
) -> Result<Extremum> {
    let n = net.n_forces();
    let mut lp = LinearProgram::new(n);
    lp.tolerance = Some(tolerance);
    for (row, r) in eq.iter().zip(eq_rhs) {
        lp.add_eq(row.clone(), *r);
    }
    for i in 0..n {
        lp.add_le(vec![(i, -1.0)], 0.0);
    }
    for g in &net.inequalities {
        lp.add_le(g.coeffs.clone(), g.upper);
    }
    // minimise -sign * tau
    for &(c, g) in tau_coeffs {
        lp.objective[c] -= sign * g;
    }
    let sol = lp.solve()?;
    match sol.outcome() {
        LpOutcome::Optimal => {}
        LpOutcome::Infeasible => {
            return Err(FneError::Infeasible(format!(
                "LP {what}: no repulsive force network carries the pressure (and shear) on this packing at any anisotropy"
            )))
        }
        LpOutcome::Unbounded => {
            return Err(FneError::Unbounded(format!("LP {what} is unbounded: the pressure row does not fix the force scale")))
        }
        LpOutcome::Failed => {
            return Err(FneError::Solver {
                problem: format!("biaxial threshold ({what})"),
                status: sol.status.to_string(),
            })
        }
    }
    let f = sol.x.clone();
    let tau: f64 = tau_coeffs.iter().map(|&(c, g)| g * f[c]).sum();
    let rows = net.rows();
    let rhs = net.rhs();
    let af = rows.mul_vec(&f);
    let unit = net.force_unit;
    let equality_residual = af
        .iter()
        .zip(&rhs)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / unit;
    let min_force_relative = f.iter().cloned().fold(f64::INFINITY, f64::min) / unit;
    let n_loaded = f.iter().filter(|&&x| x > 1e-7 * unit).count();
    let (vertex, vertex_error) = match purify(net, tau_coeffs, tau, &f, &VertexSettings::default())
    {
        Ok(v) => {
            let why = if !v.is_vertex {
                Some(format!(
                    "rank condition violated: {} loaded forces, reduced system of rank {}",
                    v.n_loaded, v.rank_support
                ))
            } else if v.min_force_relative < -1e-9 || v.inequality_violation > 1e-9 {
                Some(format!(
                    "the purified point is infeasible (min force {:.3e} force_unit, extra-row violation {:.3e})",
                    v.min_force_relative, v.inequality_violation
                ))
            } else if v.equality_residual > 1e-9 {
                Some(format!(
                    "the purified point misses A f = b by {:.3e} force_unit",
                    v.equality_residual
                ))
            } else if (v.value - tau).abs() > 1e-6 {
                Some(format!(
                    "the vertex has tau = {} but the LP optimum is {tau}",
                    v.value
                ))
            } else {
                None
            };
            (Some(v), why)
        }
        Err(e) => (None, Some(format!("vertex walk failed: {e}"))),
    };
    let best = match (&vertex, &vertex_error) {
        (Some(v), None) => v.value,
        _ => tau,
    };
    Ok(Extremum {
        tau: best,
        tau_centre: tau,
        vertex,
        vertex_error,
        lp: LpRecord::from(&sol),
        equality_residual,
        min_force_relative,
        n_loaded,
        forces: f,
    })
}
