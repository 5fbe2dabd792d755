//! The constraint matrix of a force network (Sec. 6.2.1–6.2.2): d force-balance rows per
//! particle (direction cosines, Eq. 6.2.2) plus only the scale or stress rows the target needs
//! (Eq. 6.2.8 with branch lengths, Eq. 6.2.7), and optional pins `f_i = 0` for forces found to
//! vanish in every solution.
//!
//! Invariant: every row is stored sparse; `rhs` has one entry per row of [`ForceNetwork::rows`]
//! (balance rows have right-hand side 0).
#![warn(missing_docs)]

use crate::error::{FneError, Result};
use crate::geometry::{ContactKind, Packing, TargetSpec};

/// A sparse row-major matrix (CSR). Column indices within a row are unique.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SparseRows {
    /// Number of columns (forces).
    pub n_cols: usize,
    /// Row `r` is entries `row_ptr[r]..row_ptr[r + 1]` of `cols` and `vals`; starts with 0.
    pub row_ptr: Vec<usize>,
    /// Column index of each entry, increasing within a row.
    pub cols: Vec<usize>,
    /// Value of each entry, non-zero (units of the row: dimensionless for balance rows).
    pub vals: Vec<f64>,
}

impl SparseRows {
    /// An empty matrix with `n_cols` columns and no rows.
    pub fn new(n_cols: usize) -> Self {
        SparseRows {
            n_cols,
            row_ptr: vec![0],
            cols: Vec::new(),
            vals: Vec::new(),
        }
    }

    /// Number of rows.
    pub fn n_rows(&self) -> usize {
        self.row_ptr.len() - 1
    }

    /// Append a row given as (column, value) pairs; duplicate columns are summed and exact
    /// zeros dropped.
    pub fn push_row(&mut self, mut entries: Vec<(usize, f64)>) {
        entries.sort_by_key(|e| e.0);
        let mut last: Option<usize> = None;
        for (c, v) in entries {
            debug_assert!(c < self.n_cols);
            if last == Some(c) {
                *self.vals.last_mut().expect("row has an entry") += v;
            } else {
                self.cols.push(c);
                self.vals.push(v);
                last = Some(c);
            }
        }
        // drop exact zeros produced by cancellation
        let start = self.row_ptr[self.row_ptr.len() - 1];
        let mut w = start;
        for r in start..self.cols.len() {
            if self.vals[r] != 0.0 {
                self.cols[w] = self.cols[r];
                self.vals[w] = self.vals[r];
                w += 1;
            }
        }
        self.cols.truncate(w);
        self.vals.truncate(w);
        self.row_ptr.push(w);
    }

    /// Row `r` as (columns, values).
    pub fn row(&self, r: usize) -> (&[usize], &[f64]) {
        let (a, b) = (self.row_ptr[r], self.row_ptr[r + 1]);
        (&self.cols[a..b], &self.vals[a..b])
    }

    /// y = M x.
    pub fn mul_vec(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n_rows())
            .map(|r| {
                let (c, v) = self.row(r);
                c.iter().zip(v).map(|(&j, &a)| a * x[j]).sum()
            })
            .collect()
    }

    /// Relative residual |M x - b| / |b| (Euclidean; |b| floored at the smallest positive
    /// f64 so that b = 0 gives the absolute residual scaled up rather than NaN).
    pub fn relative_residual(&self, x: &[f64], b: &[f64]) -> f64 {
        let bnorm = b
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
            .max(f64::MIN_POSITIVE);
        let r: f64 = self
            .mul_vec(x)
            .iter()
            .zip(b)
            .map(|(m, v)| (m - v).powi(2))
            .sum();
        r.sqrt() / bnorm
    }

    /// Stack `other` below `self`.
    pub fn append(&mut self, other: &SparseRows) {
        assert_eq!(self.n_cols, other.n_cols);
        let off = self.cols.len();
        self.cols.extend_from_slice(&other.cols);
        self.vals.extend_from_slice(&other.vals);
        self.row_ptr
            .extend(other.row_ptr[1..].iter().map(|p| p + off));
    }

    /// Largest absolute entry (0 for an empty matrix).
    pub fn max_abs(&self) -> f64 {
        self.vals.iter().fold(0.0, |m, v| m.max(v.abs()))
    }
}

/// An extra inequality row `coeffs . f <= upper` of the force polytope.
#[derive(Debug, Clone, PartialEq)]
pub struct Inequality {
    /// Name shown in summaries (e.g. the bound it imposes).
    pub name: String,
    /// Sparse coefficients `(force index, coefficient)` of the row.
    pub coeffs: Vec<(usize, f64)>,
    /// Upper bound of `coeffs . f`, in the units of `coeffs . f` (force units times the
    /// coefficients' units).
    pub upper: f64,
}

impl Inequality {
    /// `coeffs . f`.
    pub fn eval(&self, f: &[f64]) -> f64 {
        self.coeffs.iter().map(|&(i, c)| c * f[i]).sum()
    }

    /// Euclidean norm of the coefficient vector.
    pub fn norm(&self) -> f64 {
        self.coeffs.iter().map(|c| c.1 * c.1).sum::<f64>().sqrt()
    }
}

/// Kind of a force (a contact).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceKind {
    /// A contact between two particles.
    Interparticle,
    /// A contact between a particle and a wall.
    Wall,
}

/// Named groups of forces for which P(f) is reported. Always contains "all", then "wall" and
/// "interparticle" where non-empty, then each user label in order of first appearance.
#[derive(Debug, Clone, PartialEq)]
pub struct ForceClasses {
    /// Class names, "all" first.
    pub names: Vec<String>,
    /// Force indices of each class (parallel to `names`), increasing.
    pub members: Vec<Vec<usize>>,
}

impl ForceClasses {
    /// Build from the kinds and optional labels of the forces.
    pub fn from_kinds_labels(kinds: &[ForceKind], labels: &[Option<String>]) -> ForceClasses {
        let mut names = vec!["all".to_string()];
        let mut members = vec![(0..kinds.len()).collect::<Vec<_>>()];
        for (name, kind) in [
            ("wall", ForceKind::Wall),
            ("interparticle", ForceKind::Interparticle),
        ] {
            let m: Vec<usize> = (0..kinds.len()).filter(|&i| kinds[i] == kind).collect();
            if !m.is_empty() && m.len() < kinds.len() {
                names.push(name.to_string());
                members.push(m);
            }
        }
        let n_builtin = names.len();
        for (i, l) in labels.iter().enumerate() {
            if let Some(l) = l {
                // A label that repeats the force's own kind adds nothing; any other label never
                // merges into a built-in class. Packing files cannot hold the label "all" or
                // labels starting with "label:" (geometry validation), so the escaped name
                // below is never a label of its own.
                let own = match kinds[i] {
                    ForceKind::Wall => "wall",
                    ForceKind::Interparticle => "interparticle",
                };
                if l == own || l == "all" {
                    continue;
                }
                let name = if names[..n_builtin].contains(l) {
                    format!("{}{l}", crate::geometry::RESERVED_LABEL_PREFIX)
                } else {
                    l.clone()
                };
                match names[n_builtin..].iter().position(|n| *n == name) {
                    Some(k) => members[n_builtin + k].push(i),
                    None => {
                        names.push(name);
                        members.push(vec![i]);
                    }
                }
            }
        }
        ForceClasses { names, members }
    }

    /// Number of classes.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Always false: "all" exists.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// The linear constraint system of the force network ensemble: `rows() f = rhs(), f >= 0`.
#[derive(Debug, Clone)]
pub struct ForceNetwork {
    /// Scene name for summaries.
    pub name: String,
    /// Spatial dimension (0 for a system without geometry, e.g. Sec. 6.3).
    pub dimension: usize,
    /// Number of particles (0 without geometry).
    pub n_particles: usize,
    /// Kind of each force.
    pub kinds: Vec<ForceKind>,
    /// Optional user label of each force.
    pub labels: Vec<Option<String>>,
    /// Force-balance rows, d per particle, row `p d + alpha` is component alpha on particle p.
    pub balance: SparseRows,
    /// Scale or stress rows (wall load, total force, or stress components).
    pub scale: SparseRows,
    /// Name of each scale row (`wall_load:NAME`, `total_force`, `pressure`, `sigma_xy`, ...).
    pub scale_names: Vec<String>,
    /// Right-hand side of each scale row: a force sum in force units, or a stress component
    /// in force per length^(d-1).
    pub scale_rhs: Vec<f64>,
    /// Forces pinned to zero (implicit equalities).
    pub pins: Vec<usize>,
    /// Extra inequality rows `g . f <= h` (e.g. an anisotropy window); part of the polytope.
    pub inequalities: Vec<Inequality>,
    /// Typical force magnitude implied by the target (mean force when all forces share the
    /// load), in force units: the unit for tolerances such as "no force below -eps * force_unit".
    pub force_unit: f64,
    /// Whether the balance rows have d known dependencies (periodic packing).
    pub periodic: bool,
}

impl ForceNetwork {
    /// Number of unknown force magnitudes.
    pub fn n_forces(&self) -> usize {
        self.kinds.len()
    }

    /// Force classes for reporting.
    pub fn classes(&self) -> ForceClasses {
        ForceClasses::from_kinds_labels(&self.kinds, &self.labels)
    }

    /// All equality rows: balance, then scale/stress, then pins.
    pub fn rows(&self) -> SparseRows {
        let mut m = self.balance.clone();
        m.append(&self.scale);
        for &p in &self.pins {
            m.push_row(vec![(p, 1.0)]);
        }
        m
    }

    /// Right-hand side matching [`ForceNetwork::rows`].
    pub fn rhs(&self) -> Vec<f64> {
        let mut b = vec![0.0; self.balance.n_rows()];
        b.extend_from_slice(&self.scale_rhs);
        b.extend(std::iter::repeat_n(0.0, self.pins.len()));
        b
    }

    /// The pure stress-constraint ensemble of Sec. 6.3: `n` forces, no balance rows,
    /// `sum f = total`.
    pub fn stress_only(n: usize, total: f64) -> Result<ForceNetwork> {
        if n < 2 {
            return Err(FneError::setting("n", "needs at least 2 forces"));
        }
        if !(total.is_finite() && total > 0.0) {
            return Err(FneError::setting("total", "must be positive and finite"));
        }
        let mut scale = SparseRows::new(n);
        scale.push_row((0..n).map(|i| (i, 1.0)).collect());
        Ok(ForceNetwork {
            name: format!("stress-only n={n}"),
            dimension: 0,
            n_particles: 0,
            kinds: vec![ForceKind::Interparticle; n],
            labels: vec![None; n],
            balance: SparseRows::new(n),
            scale,
            scale_names: vec!["total_force".into()],
            scale_rhs: vec![total],
            pins: Vec::new(),
            inequalities: Vec::new(),
            force_unit: total / n as f64,
            periodic: false,
        })
    }

    /// Assemble the constraint system of a validated packing.
    pub fn from_packing(p: &Packing) -> Result<ForceNetwork> {
        let d = p.dimension;
        let n = p.contacts.len();
        let np = p.n_particles();
        let mut balance_entries: Vec<Vec<(usize, f64)>> = vec![Vec::new(); d * np];
        let mut kinds = Vec::with_capacity(n);
        let mut labels = Vec::with_capacity(n);
        for (c, contact) in p.contacts.iter().enumerate() {
            let u = &contact.direction;
            match &contact.kind {
                ContactKind::Interparticle { i, j } => {
                    for a in 0..d {
                        balance_entries[j * d + a].push((c, u[a]));
                        balance_entries[i * d + a].push((c, -u[a]));
                    }
                    kinds.push(ForceKind::Interparticle);
                }
                ContactKind::Wall { particle, .. } => {
                    for a in 0..d {
                        balance_entries[particle * d + a].push((c, u[a]));
                    }
                    kinds.push(ForceKind::Wall);
                }
            }
            labels.push(contact.label.clone());
        }
        let mut balance = SparseRows::new(n);
        for row in balance_entries {
            balance.push_row(row);
        }

        let mut scale = SparseRows::new(n);
        let mut scale_names = Vec::new();
        let mut scale_rhs = Vec::new();
        let force_unit;
        match &p.target {
            TargetSpec::WallLoad { wall, total } => {
                let members: Vec<usize> = p
                    .contacts
                    .iter()
                    .enumerate()
                    .filter(
                        |(_, c)| matches!(&c.kind, ContactKind::Wall { wall: w, .. } if w == wall),
                    )
                    .map(|(k, _)| k)
                    .collect();
                force_unit = total / members.len() as f64;
                scale.push_row(members.iter().map(|&k| (k, 1.0)).collect());
                scale_names.push(format!("wall_load:{wall}"));
                scale_rhs.push(*total);
            }
            TargetSpec::TotalForce { total } => {
                scale.push_row((0..n).map(|k| (k, 1.0)).collect());
                scale_names.push("total_force".into());
                scale_rhs.push(*total);
                force_unit = total / n as f64;
            }
            TargetSpec::Stress {
                pressure,
                anisotropy,
                shear,
                angle_deg,
                tensor,
                volume,
            } => {
                let v = volume.or(p.box_volume()).ok_or_else(|| {
                    FneError::setting(
                        "target.volume",
                        "a stress target needs a volume or a periodic box",
                    )
                })?;
                let rsum: f64 = p.contacts.iter().map(|c| c.branch_length).sum();
                let stress = StressRows::new(d, v, angle_deg.unwrap_or(0.0));
                let comps: Vec<(StressComponent, f64)> = match (d, tensor) {
                    (3, Some(t)) => vec![
                        (StressComponent::Tensor(0, 0), t[0]),
                        (StressComponent::Tensor(1, 1), t[1]),
                        (StressComponent::Tensor(2, 2), t[2]),
                        (StressComponent::Tensor(0, 1), t[3]),
                        (StressComponent::Tensor(0, 2), t[4]),
                        (StressComponent::Tensor(1, 2), t[5]),
                    ],
                    _ => {
                        let pr = pressure
                            .ok_or_else(|| FneError::setting("target.pressure", "missing"))?;
                        let mut v = vec![(StressComponent::Pressure, pr)];
                        if let Some(a) = anisotropy {
                            v.push((StressComponent::Anisotropy, a * pr));
                        }
                        if let Some(s) = shear {
                            v.push((StressComponent::Shear, *s));
                        }
                        v
                    }
                };
                let trace: f64 = match (d, tensor) {
                    (3, Some(t)) => t[0] + t[1] + t[2],
                    _ => pressure.unwrap_or(0.0) * d as f64,
                };
                force_unit = v * trace / rsum;
                for (comp, value) in comps {
                    scale.push_row(stress.coefficients(comp, p));
                    scale_names.push(comp.name());
                    scale_rhs.push(value);
                }
            }
        }
        Ok(ForceNetwork {
            name: p.name.clone(),
            dimension: d,
            n_particles: np,
            kinds,
            labels,
            balance,
            scale,
            scale_names,
            scale_rhs,
            pins: Vec::new(),
            inequalities: Vec::new(),
            force_unit,
            periodic: p.periodic_box.is_some(),
        })
    }
}

/// A linear stress functional of the forces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StressComponent {
    /// p = trace(sigma)/d.
    Pressure,
    /// 2D: (sxx - syy)/2 in the rotated axes (the row value is anisotropy * p).
    Anisotropy,
    /// 2D: sxy in the rotated axes.
    Shear,
    /// 3D (or 2D): sigma_ab.
    Tensor(usize, usize),
}

impl StressComponent {
    /// Row name used in summaries.
    pub fn name(&self) -> String {
        match self {
            StressComponent::Pressure => "pressure".into(),
            StressComponent::Anisotropy => "anisotropy*pressure".into(),
            StressComponent::Shear => "shear".into(),
            StressComponent::Tensor(a, b) => {
                format!("sigma_{}{}", ["x", "y", "z"][*a], ["x", "y", "z"][*b])
            }
        }
    }
}

/// Builds stress rows sigma_ab = (1/V) sum_c f_c r_c u_a u_b, with 2D components taken in axes
/// rotated by `angle_deg` from the packing's x axis.
#[derive(Debug, Clone, Copy)]
pub struct StressRows {
    /// Spatial dimension d.
    pub dimension: usize,
    /// Volume V (area in 2D) the stress is averaged over, in length^d.
    pub volume: f64,
    /// Rotation of the 2D stress axes from the packing's x axis, in degrees.
    pub angle_deg: f64,
}

impl StressRows {
    /// Stress rows in dimension `dimension` over volume `volume` (length^d), 2D axes rotated
    /// by `angle_deg` degrees.
    pub fn new(dimension: usize, volume: f64, angle_deg: f64) -> Self {
        StressRows {
            dimension,
            volume,
            angle_deg,
        }
    }

    /// Coefficient of a force with unit direction `u` and branch length `r` (in the
    /// packing's length unit) in the given component, in 1/length^(d-1).
    pub fn coefficient(&self, comp: StressComponent, u: &[f64], r: f64) -> f64 {
        let d = self.dimension;
        let (c, s) = (
            self.angle_deg.to_radians().cos(),
            self.angle_deg.to_radians().sin(),
        );
        let rot = |u: &[f64]| -> (f64, f64) { (c * u[0] + s * u[1], -s * u[0] + c * u[1]) };
        let w = r / self.volume;
        match comp {
            StressComponent::Pressure => w * u.iter().map(|x| x * x).sum::<f64>() / d as f64,
            StressComponent::Anisotropy => {
                let (x, y) = rot(u);
                w * (x * x - y * y) / 2.0
            }
            StressComponent::Shear => {
                let (x, y) = rot(u);
                w * x * y
            }
            StressComponent::Tensor(a, b) => w * u[a] * u[b],
        }
    }

    /// The row over all contacts of a packing.
    pub fn coefficients(&self, comp: StressComponent, p: &Packing) -> Vec<(usize, f64)> {
        p.contacts
            .iter()
            .enumerate()
            .map(|(k, c)| (k, self.coefficient(comp, &c.direction, c.branch_length)))
            .collect()
    }
}

/// The rows `sel` of `rows` as (column, value) lists, the form LPs take.
pub fn selected_rows(rows: &SparseRows, sel: &[usize]) -> Vec<Vec<(usize, f64)>> {
    sel.iter()
        .map(|&r| {
            let (c, v) = rows.row(r);
            c.iter().cloned().zip(v.iter().cloned()).collect()
        })
        .collect()
}

/// Networks the unit tests of later stages share.
#[cfg(test)]
pub(crate) mod test_fixtures {
    use super::ForceNetwork;
    use crate::geometry::{generate, Packing};
    use std::path::Path;

    /// The periodic triangular lattice of lx x ly disks at the given anisotropy (stress axes
    /// at 17 degrees, pressure 1).
    pub(crate) fn hex(lx: usize, ly: usize, anisotropy: f64) -> ForceNetwork {
        let file = generate::hexagonal_with_anisotropy(lx, ly, 17.0, 1.0, anisotropy).unwrap();
        let p = Packing::from_file(file, Path::new("hex")).unwrap();
        ForceNetwork::from_packing(&p).unwrap()
    }
}
