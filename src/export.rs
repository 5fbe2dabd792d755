//! Plain-format export of the repulsive force polytope for other samplers (peer
//! comparisons): `{ f : A_eq f = b_eq, f >= 0, G f <= h }` as JSON with `A_eq` in sparse
//! triplets. For a periodic packing the d balance rows of the last particle are dropped
//! (they are the negative sum of the others), so `A_eq` has full row rank when the stress
//! rows are independent, as peers that factor `A_eq A_eq^T` need.

use crate::constraints::ForceNetwork;
use crate::local;
use serde::Serialize;

/// The exported polytope. Force `i` is column `i`; units are those of the packing file.
#[derive(Debug, Clone, Serialize)]
pub struct PolytopeExport {
    pub format: &'static str,
    pub scene: String,
    pub n_forces: usize,
    /// Rows of `A_eq`.
    pub n_eq: usize,
    /// `A_eq` as triplets: `A_eq[eq_rows[k], eq_cols[k]] = eq_vals[k]`.
    pub eq_rows: Vec<usize>,
    pub eq_cols: Vec<usize>,
    pub eq_vals: Vec<f64>,
    pub b_eq: Vec<f64>,
    /// Lower bound of every force (0: repulsive).
    pub lower: f64,
    /// Extra rows `G f <= h`, dense-free: `(row, col, val)` triplets.
    pub ineq_rows: Vec<usize>,
    pub ineq_cols: Vec<usize>,
    pub ineq_vals: Vec<f64>,
    pub h: Vec<f64>,
    /// A strictly interior point when a class-uniform one exists (else absent).
    pub interior_point: Option<Vec<f64>>,
    /// Typical force (the mean force of the target).
    pub force_unit: f64,
}

/// Build the export of a constraint system.
pub fn polytope(net: &ForceNetwork) -> PolytopeExport {
    let (eq, b_eq) = local::reduced_equalities(net);
    let (mut er, mut ec, mut ev) = (Vec::new(), Vec::new(), Vec::new());
    for (r, row) in eq.iter().enumerate() {
        for &(c, v) in row {
            er.push(r);
            ec.push(c);
            ev.push(v);
        }
    }
    let (mut ir, mut ic, mut iv) = (Vec::new(), Vec::new(), Vec::new());
    for (r, g) in net.inequalities.iter().enumerate() {
        for &(c, v) in &g.coeffs {
            ir.push(r);
            ic.push(c);
            iv.push(v);
        }
    }
    PolytopeExport {
        format: "fne-polytope-v1",
        scene: net.name.clone(),
        n_forces: net.n_forces(),
        n_eq: eq.len(),
        eq_rows: er,
        eq_cols: ec,
        eq_vals: ev,
        b_eq,
        lower: 0.0,
        ineq_rows: ir,
        ineq_cols: ic,
        ineq_vals: iv,
        h: net.inequalities.iter().map(|g| g.upper).collect(),
        interior_point: local::class_uniform_point(net, 1e-10).map(|x| x.0),
        force_unit: net.force_unit,
    }
}
