//! CSV particle lists: a header row naming the columns (`x, y[, z], radius` or `diameter`,
//! any order, other columns ignored; `#` lines are comments), one particle per row. The box
//! is given separately (`--box L1,L2[,L3]`: periodic, origin 0); without it the particles
//! form a free cluster.

use super::table::{at_line, find, number, radius_column};
use super::{Boundary, RawParticles};
use crate::error::Result;
use std::path::Path;

/// How to read a CSV file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CsvSettings {
    /// Name of the radius column (default `radius`, else `r`, else the diameter column).
    pub radius_column: Option<String>,
    /// Name of the diameter column.
    pub diameter_column: Option<String>,
    /// Periodic box sides (origin 0); absent: no box.
    pub periodic_box: Option<Vec<f64>>,
}

/// Read a CSV particle list.
pub fn read(path: &Path, s: &CsvSettings) -> Result<RawParticles> {
    let text = super::table::read(path)?;
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hl, header) = rows
        .next()
        .ok_or_else(|| at_line(path, 1, "empty file: expected a header row (x,y,radius)"))?;
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    let mut axes = Vec::new();
    for a in ["x", "y", "z"] {
        if let Some(c) = find(&cols, &[a]) {
            axes.push(c);
        }
    }
    if axes.len() < 2 || find(&cols, &["x"]).is_none() || find(&cols, &["y"]).is_none() {
        return Err(at_line(
            path,
            hl,
            format!("the header needs columns x and y (and z in 3D), found: {header}"),
        ));
    }
    let d = axes.len();
    let rc = radius_column(
        path,
        hl,
        &cols,
        s.radius_column.as_deref(),
        s.diameter_column.as_deref(),
    )?;
    let (mut positions, mut radii, mut lines) = (Vec::new(), Vec::new(), Vec::new());
    for (ln, row) in rows {
        let v: Vec<&str> = row.split(',').collect();
        if v.len() != cols.len() {
            return Err(at_line(
                path,
                ln,
                format!("{} values, the header has {} columns", v.len(), cols.len()),
            ));
        }
        let x: Vec<f64> = axes
            .iter()
            .map(|&c| number(path, ln, &cols[c], v[c]))
            .collect::<Result<_>>()?;
        let r = number(path, ln, &cols[rc.index], v[rc.index])?;
        positions.push(x);
        radii.push(if rc.diameter { 0.5 * r } else { r });
        lines.push(ln);
    }
    let boundary = match &s.periodic_box {
        Some(l) => Boundary::Periodic(l.clone()),
        None => Boundary::Free,
    };
    Ok(RawParticles {
        dimension: d,
        positions,
        radii,
        boundary,
        lines,
        box_line: 0,
        source: format!(
            "{} (CSV)",
            path.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        ),
    })
}
