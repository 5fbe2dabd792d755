//! XYZ files, plain and extended. A frame is a line with the particle count N, a comment
//! line, and N particle lines. Plain XYZ: `species x y z radius` (or `species x y radius`
//! in 2D). Extended XYZ: the comment line's `Properties=species:S:1:pos:R:3:radius:R:1`
//! (any order; `radius` or `diameter`, or the column named with `--radius-column`) and
//! `Lattice="Lx 0 0 0 Ly 0 0 0 Lz"` (orthogonal, periodic, origin 0). Several frames: the
//! last is read unless one is chosen.

use super::table::{at_line, number};
use super::{Boundary, RawParticles};
use crate::error::{FneError, Result};
use std::path::Path;

/// How to read an XYZ file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct XyzSettings {
    /// Name of the radius property (extended XYZ; default `radius`, else `diameter`).
    pub radius_column: Option<String>,
    /// Name of the diameter property (extended XYZ).
    pub diameter_column: Option<String>,
    /// Frame to read, 0-based (default: the last).
    pub frame: Option<usize>,
    /// Dimension (default: 3 when the z coordinates differ, else 2).
    pub dimension: Option<usize>,
    /// Periodic box sides (origin 0); overrides a `Lattice`.
    pub periodic_box: Option<Vec<f64>>,
}

/// One frame: the line of its count and its comment.
struct Frame {
    start: usize,
    n: usize,
}

/// Read the chosen frame of an XYZ file; also returns the number of frames.
pub fn read(path: &Path, s: &XyzSettings) -> Result<(RawParticles, usize)> {
    let text = super::table::read(path)?;
    let lines: Vec<&str> = text.lines().collect();
    let mut frames = Vec::new();
    let mut k = 0;
    while k < lines.len() {
        if lines[k].trim().is_empty() {
            k += 1;
            continue;
        }
        let n: usize = lines[k].trim().parse().map_err(|_| {
            at_line(
                path,
                k + 1,
                format!(
                    "expected the particle count of a frame, found '{}'",
                    lines[k].trim()
                ),
            )
        })?;
        if k + 2 + n > lines.len() {
            return Err(at_line(
                path,
                lines.len(),
                format!(
                    "the frame at line {} announces {n} particles, the file ends first",
                    k + 1
                ),
            ));
        }
        frames.push(Frame { start: k, n });
        k += 2 + n;
    }
    let count = frames.len();
    let f = match s.frame {
        None => frames.last(),
        Some(i) => frames.get(i),
    }
    .ok_or_else(|| {
        FneError::setting(
            "frame",
            format!(
                "the file has {count} frames (0-based), asked for {:?}",
                s.frame
            ),
        )
    })?;
    let comment = lines[f.start + 1];
    let (names, widths) = properties(path, f.start + 2, comment, lines[f.start + 2])?;
    let col = |name: &str| names.iter().position(|p| p.eq_ignore_ascii_case(name));
    let pos = col("pos").ok_or_else(|| at_line(path, f.start + 2, "Properties has no 'pos'"))?;
    let (rname, diameter) = match (&s.radius_column, &s.diameter_column) {
        (Some(r), _) => (r.clone(), false),
        (None, Some(d)) => (d.clone(), true),
        (None, None) => match col("radius") {
            Some(_) => ("radius".into(), false),
            None => ("diameter".into(), true),
        },
    };
    let rc = col(&rname).ok_or_else(|| {
        at_line(
            path,
            f.start + 2,
            format!("no '{rname}' property (properties: {}); name it with --radius-column or --diameter-column", names.join(" ")),
        )
    })?;
    let offset = |c: usize| widths[..c].iter().sum::<usize>();
    let total: usize = widths.iter().sum();
    let mut positions = Vec::with_capacity(f.n);
    let mut radii = Vec::with_capacity(f.n);
    let mut line_of = Vec::with_capacity(f.n);
    for (a, line) in lines[f.start + 2..f.start + 2 + f.n].iter().enumerate() {
        let ln = f.start + 3 + a;
        let v: Vec<&str> = line.split_whitespace().collect();
        if v.len() != total {
            return Err(at_line(
                path,
                ln,
                format!("{} values, expected {total}", v.len()),
            ));
        }
        let mut x = Vec::new();
        for c in 0..widths[pos] {
            x.push(number(path, ln, "pos", v[offset(pos) + c])?);
        }
        while x.len() < 3 {
            x.push(0.0);
        }
        let r = number(path, ln, &rname, v[offset(rc)])?;
        positions.push(x);
        radii.push(if diameter { 0.5 * r } else { r });
        line_of.push(ln);
    }
    let d = s.dimension.unwrap_or_else(|| {
        if widths[pos] == 3 && positions.iter().any(|x| x[2] != positions[0][2]) {
            3
        } else {
            2
        }
    });
    for x in &mut positions {
        x.truncate(d);
    }
    let boundary = match (&s.periodic_box, lattice(path, f.start + 2, comment)?) {
        (Some(l), _) => Boundary::Periodic(l.clone()),
        (None, Some(l)) => Boundary::Periodic(l[..d].to_vec()),
        (None, None) => Boundary::Free,
    };
    Ok((
        RawParticles {
            dimension: d,
            positions,
            radii,
            boundary,
            lines: line_of,
            box_line: f.start + 2,
            source: format!(
                "{} (XYZ, frame {} of {count})",
                path.file_name()
                    .map_or_else(String::new, |n| n.to_string_lossy().into_owned()),
                s.frame.unwrap_or(count - 1)
            ),
        },
        count,
    ))
}

/// The value of `key=` in an extended-XYZ comment (quoted or not).
fn value<'a>(comment: &'a str, key: &str) -> Option<&'a str> {
    let lower = comment.to_ascii_lowercase();
    let k = lower.find(&format!("{}=", key.to_ascii_lowercase()))?;
    let rest = &comment[k + key.len() + 1..];
    if let Some(q) = rest.strip_prefix('"') {
        q.find('"').map(|e| &q[..e])
    } else {
        Some(rest.split_whitespace().next().unwrap_or(""))
    }
}

/// Property names and widths: from `Properties=`, else plain XYZ from the first line's
/// column count (5: species x y z radius; 4: species x y radius).
fn properties(
    path: &Path,
    line: usize,
    comment: &str,
    first: &str,
) -> Result<(Vec<String>, Vec<usize>)> {
    if let Some(p) = value(comment, "Properties") {
        let parts: Vec<&str> = p.split(':').collect();
        if !parts.len().is_multiple_of(3) {
            return Err(at_line(
                path,
                line,
                format!("Properties='{p}' is not name:type:count triples"),
            ));
        }
        let mut names = Vec::new();
        let mut widths = Vec::new();
        for t in parts.chunks(3) {
            let w: usize = t[2].parse().map_err(|_| {
                at_line(
                    path,
                    line,
                    format!(
                        "Properties: count '{}' of '{}' is not an integer",
                        t[2], t[0]
                    ),
                )
            })?;
            names.push(t[0].to_string());
            widths.push(w);
        }
        return Ok((names, widths));
    }
    let n = first.split_whitespace().count();
    match n {
        5 => Ok((
            vec!["species".into(), "pos".into(), "radius".into()],
            vec![1, 3, 1],
        )),
        4 => Ok((
            vec!["species".into(), "pos".into(), "radius".into()],
            vec![1, 2, 1],
        )),
        _ => Err(at_line(
            path,
            line + 1,
            format!("plain XYZ lines are 'species x y z radius' (or 'species x y radius'), found {n} values; or give Properties= in the comment line"),
        )),
    }
}

/// The sides of an orthogonal `Lattice="..."`, if given.
fn lattice(path: &Path, line: usize, comment: &str) -> Result<Option<Vec<f64>>> {
    let Some(l) = value(comment, "Lattice") else {
        return Ok(None);
    };
    let v: Vec<f64> = l
        .split_whitespace()
        .map(|x| number(path, line, "Lattice", x))
        .collect::<Result<_>>()?;
    let (n, diag): (usize, Vec<usize>) = match v.len() {
        9 => (3, vec![0, 4, 8]),
        4 => (2, vec![0, 3]),
        k => {
            return Err(at_line(
                path,
                line,
                format!("Lattice has {k} numbers, expected 9 (or 4 in 2D)"),
            ))
        }
    };
    for (i, x) in v.iter().enumerate() {
        if !diag.contains(&i) && *x != 0.0 {
            return Err(at_line(path, line, "Lattice is not orthogonal (off-diagonal entries): fne's periodic box is orthogonal"));
        }
    }
    let sides: Vec<f64> = diag.iter().map(|&i| v[i]).collect();
    if sides.iter().any(|&s| s <= 0.0) || n == 0 {
        return Err(at_line(path, line, "Lattice sides must be positive"));
    }
    Ok(Some(sides))
}
