//! Shared parsing of text tables: numbers with the line they are on, and column lookup by
//! name, so that every reader reports `FILE: line L: PROBLEM`.

use crate::error::{FneError, Result};
use std::path::Path;

/// The error `FILE: line L: PROBLEM`.
pub(super) fn at_line(path: &Path, line: usize, problem: impl Into<String>) -> FneError {
    FneError::geometry(path, format!("line {line}"), problem)
}

/// Parse a number of column `name` on line `line`.
pub(super) fn number(path: &Path, line: usize, name: &str, text: &str) -> Result<f64> {
    let v: f64 = text.trim().parse().map_err(|_| {
        at_line(
            path,
            line,
            format!("column '{name}': '{text}' is not a number"),
        )
    })?;
    if !v.is_finite() {
        return Err(at_line(
            path,
            line,
            format!("column '{name}': {text} is not finite"),
        ));
    }
    Ok(v)
}

/// Index of the first of `names` among `columns`.
pub(super) fn find(columns: &[String], names: &[&str]) -> Option<usize> {
    names
        .iter()
        .find_map(|n| columns.iter().position(|c| c.eq_ignore_ascii_case(n)))
}

/// Read a file as text.
pub(super) fn read(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|source| FneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    String::from_utf8(bytes).map_err(|_| FneError::geometry(path, "file", "not UTF-8 text"))
}

/// How radii are given: the column named by the user, else `radius`, else `diameter`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct RadiusColumn {
    /// Column index.
    pub index: usize,
    /// Whether the column holds diameters (halved).
    pub diameter: bool,
}

/// Find the radius column among `columns`: `radius` (a column name to use, read as radii),
/// `diameter` (read as diameters), else `radius`/`r`, else `diameter`/`d`. `line` is where
/// the column names are, for the error.
pub(super) fn radius_column(
    path: &Path,
    line: usize,
    columns: &[String],
    radius: Option<&str>,
    diameter: Option<&str>,
) -> Result<RadiusColumn> {
    let missing = |what: &str| {
        at_line(
            path,
            line,
            format!(
                "no column '{what}' (columns: {}); name the radius column with --radius-column or the diameter column with --diameter-column",
                columns.join(" ")
            ),
        )
    };
    if let Some(r) = radius {
        return find(columns, &[r])
            .map(|index| RadiusColumn {
                index,
                diameter: false,
            })
            .ok_or_else(|| missing(r));
    }
    if let Some(dm) = diameter {
        return find(columns, &[dm])
            .map(|index| RadiusColumn {
                index,
                diameter: true,
            })
            .ok_or_else(|| missing(dm));
    }
    if let Some(index) = find(columns, &["radius", "r"]) {
        return Ok(RadiusColumn {
            index,
            diameter: false,
        });
    }
    find(columns, &["diameter", "d"])
        .map(|index| RadiusColumn {
            index,
            diameter: true,
        })
        .ok_or_else(|| missing("radius"))
}

/// Parse comma-separated side lengths `L1,L2[,L3]` of `--box`.
pub fn parse_box(text: &str) -> Result<Vec<f64>> {
    let v: std::result::Result<Vec<f64>, _> =
        text.split(',').map(|s| s.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if (2..=3).contains(&v.len()) && v.iter().all(|x| x.is_finite() && *x > 0.0) => Ok(v),
        _ => Err(FneError::setting(
            "box",
            format!("'{text}' is not two or three positive side lengths L1,L2[,L3]"),
        )),
    }
}
