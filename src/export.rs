//! Plain-format export of the repulsive force polytope for other samplers (peer
//! comparisons): `{ f : A_eq f = b_eq, f >= 0, G f <= h }` as JSON with `A_eq` in sparse
//! triplets. For a periodic packing the d balance rows of the last particle are dropped
//! (they are the negative sum of the others), so `A_eq` has full row rank when the stress
//! rows are independent, as peers that factor `A_eq A_eq^T` need.
#![warn(missing_docs)]

use crate::constraints::ForceNetwork;
use crate::nullspace::wheels;
use serde::Serialize;

/// The exported polytope. Force `i` is column `i`; units are those of the packing file.
#[derive(Debug, Clone, Serialize)]
pub struct PolytopeExport {
    /// Format tag, [`POLYTOPE_FORMAT`].
    pub format: &'static str,
    /// Scene name (the packing's name).
    pub scene: String,
    /// Number of forces (columns).
    pub n_forces: usize,
    /// Rows of `A_eq`.
    pub n_eq: usize,
    /// Row index of each `A_eq` triplet: `A_eq[eq_rows[k], eq_cols[k]] = eq_vals[k]`.
    pub eq_rows: Vec<usize>,
    /// Column (force) index of each `A_eq` triplet.
    pub eq_cols: Vec<usize>,
    /// Value of each `A_eq` triplet (dimensionless for balance rows, 1/length^(d-1) for stress rows).
    pub eq_vals: Vec<f64>,
    /// Right-hand side of each `A_eq` row (0 for balance rows; force units or stress units).
    pub b_eq: Vec<f64>,
    /// Lower bound of every force, in force units (0: repulsive).
    pub lower: f64,
    /// Row index of each `G` triplet (extra rows `G f <= h`, sparse).
    pub ineq_rows: Vec<usize>,
    /// Column (force) index of each `G` triplet.
    pub ineq_cols: Vec<usize>,
    /// Value of each `G` triplet.
    pub ineq_vals: Vec<f64>,
    /// Upper bound of each `G` row, in the units of `G f`.
    pub h: Vec<f64>,
    /// A strictly interior point, in force units, when a class-uniform one exists (else absent).
    pub interior_point: Option<Vec<f64>>,
    /// Typical force (the mean force of the target), in force units.
    pub force_unit: f64,
}

/// Format tag of [`PolytopeExport`].
pub const POLYTOPE_FORMAT: &str = "fne-polytope-v1";
/// Format tag of [`BasisExport`].
pub const BASIS_FORMAT: &str = "fne-basis-v1";
/// Relative backward error per row allowed for the class-uniform interior point of an export.
const INTERIOR_POINT_TOL: f64 = 1e-10;
/// Singular values below this fraction of the largest count as zero in the rank check of an
/// exported wheel basis.
const RANK_TOL: f64 = 1e-10;

/// Build the export of a constraint system.
pub fn polytope(net: &ForceNetwork) -> PolytopeExport {
    let (eq, b_eq) = crate::lp::start::reduced_equalities(net);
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
        format: POLYTOPE_FORMAT,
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
        interior_point: crate::lp::start::class_uniform_point(net, INTERIOR_POINT_TOL).map(|x| x.0),
        force_unit: net.force_unit,
    }
}

/// A basis of null(A) from the local wheel construction, for peers that sample the reduced
/// polytope `{ z : -W z <= x0 }` (`f = x0 + W z`, dimensionless coefficients `z`, forces in
/// the units of the packing file). `W` is `n_forces x n_directions`, stored as triplets
/// `W[rows[k], cols[k]] = vals[k]` (entries are +-1: the spokes and the ring of a wheel).
/// Invariant: `n_directions == dimension` (the columns are linearly independent and span
/// null(A)); when the wheels are one more than the dimension, the wheel `dropped` is left
/// out (on a periodic triangulation the wheels sum to zero, so any one can go).
#[derive(Debug, Clone, Serialize)]
pub struct BasisExport {
    /// Format tag, [`BASIS_FORMAT`].
    pub format: &'static str,
    /// Scene name (the packing's name).
    pub scene: String,
    /// Number of forces (rows of `W`).
    pub n_forces: usize,
    /// Number of basis directions (columns of `W`).
    pub n_directions: usize,
    /// Dimension of null(A).
    pub dimension: usize,
    /// Index of the wheel (particle) left out, if any.
    pub dropped: Option<usize>,
    /// Row (force) index of each `W` triplet: `W[rows[k], cols[k]] = vals[k]`.
    pub rows: Vec<usize>,
    /// Column (direction) index of each `W` triplet.
    pub cols: Vec<usize>,
    /// Value of each `W` triplet (+-1, dimensionless).
    pub vals: Vec<f64>,
}

/// The wheel basis of `net` with linearly dependent wheels removed, or why it is unavailable
/// (`FneError::Setting { name: "basis-out" }`: no wheel basis, or more than one dependent
/// wheel).
pub fn wheel_basis(net: &ForceNetwork) -> crate::Result<BasisExport> {
    let unavailable = |problem: String| crate::error::FneError::Setting {
        name: "basis-out".into(),
        problem,
    };
    let lb = wheels::wheel_basis(net, &wheels::LocalSettings::default())
        .map_err(|r| unavailable(format!("no local wheel basis: {r}")))?;
    let dirs = &lb.directions;
    let n_wheels = dirs.col_ptr.len() - 1;
    let keep = match n_wheels.checked_sub(lb.dimension) {
        Some(0) => n_wheels,
        Some(1) => n_wheels - 1,
        _ => {
            return Err(unavailable(format!(
                "{n_wheels} wheels for a {}-dimensional null space",
                lb.dimension
            )))
        }
    };
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..keep {
        for k in dirs.col_ptr[c]..dirs.col_ptr[c + 1] {
            rows.push(dirs.rows[k] as usize);
            cols.push(c);
            vals.push(dirs.vals[k]);
        }
    }
    if keep < n_wheels {
        if let wheels::SpanCheck::Dense { .. } = lb.span_check {
            // the dependency is not known in closed form: check the kept columns' rank
            let mut wm = faer::Mat::<f64>::zeros(net.n_forces(), keep);
            for ((&r, &c), &v) in rows.iter().zip(&cols).zip(&vals) {
                wm[(r, c)] = v;
            }
            let sv = crate::nullspace::svd::singular_values_seq(wm.as_ref()).map_err(|e| {
                crate::error::FneError::Numerical {
                    stage: "rank of the exported wheel basis".into(),
                    detail: format!("{e:?}"),
                }
            })?;
            let smax = sv.iter().cloned().fold(0.0, f64::max);
            let rank = sv.iter().filter(|&&x| x > RANK_TOL * smax).count();
            if rank != lb.dimension {
                return Err(unavailable(format!(
                    "dropping the last wheel leaves rank {rank} < {}",
                    lb.dimension
                )));
            }
        }
    }
    Ok(BasisExport {
        format: BASIS_FORMAT,
        scene: net.name.clone(),
        n_forces: net.n_forces(),
        n_directions: keep,
        dimension: lb.dimension,
        dropped: (keep < n_wheels).then_some(n_wheels - 1),
        rows,
        cols,
        vals,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::generate;

    /// The exported basis is independent, spans null(A) (rank = dimension) and every column
    /// is in null(A); a dense SVD rank check on a small lattice.
    #[test]
    fn wheel_basis_is_a_basis_of_the_null_space() {
        let file = generate::hexagonal(4, 4, 0.0, 1.0).expect("hexagonal 4x4");
        let packing = crate::geometry::Packing::from_file(file, std::path::Path::new("hex"))
            .expect("packing");
        let net = ForceNetwork::from_packing(&packing).expect("network");
        let b = wheel_basis(&net).expect("wheel basis");
        assert_eq!(b.n_directions, b.dimension);
        assert_eq!(b.dropped, Some(15));
        let mut wm = faer::Mat::<f64>::zeros(b.n_forces, b.n_directions);
        for ((&r, &c), &v) in b.rows.iter().zip(&b.cols).zip(&b.vals) {
            wm[(r, c)] = v;
        }
        let sv = wm.singular_values().expect("svd");
        let smax = sv.iter().cloned().fold(0.0, f64::max);
        assert_eq!(
            sv.iter().filter(|&&x| x > 1e-10 * smax).count(),
            b.dimension
        );
        let rows = net.rows();
        for c in 0..b.n_directions {
            for r in 0..rows.n_rows() {
                let (cols, vals) = rows.row(r);
                let s: f64 = cols.iter().zip(vals).map(|(&k, &v)| v * wm[(k, c)]).sum();
                assert!(s.abs() < 1e-12, "column {c} row {r}: {s}");
            }
        }
    }
}
