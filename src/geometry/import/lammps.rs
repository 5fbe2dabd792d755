//! LAMMPS text dumps (`dump ID all custom N FILE id type x y z radius ...`, atom styles
//! sphere and granular): `ITEM:` headers, several timesteps (one is chosen; default the
//! last), any column order, coordinates `x y [z]`, scaled `xs ys [zs]` or unwrapped `xu yu
//! [zu]`, a radius or diameter column, and the box bounds with their boundary flags (`pp`
//! periodic; `f` and `m` bounds become walls, `s` bounds are open). Orthogonal boxes only.
//! Particles are ordered by `id` when the dump has one.

use super::table::{at_line, find, number, radius_column};
use super::{Boundary, RawParticles};
use crate::error::{FneError, Result};
use std::path::Path;

/// How to read a dump.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LammpsSettings {
    /// Name of the radius column (default `radius`, else the diameter column).
    pub radius_column: Option<String>,
    /// Name of the diameter column (default `diameter` when there is no radius column).
    pub diameter_column: Option<String>,
    /// Timestep to read (default: the last in the file).
    pub timestep: Option<u64>,
    /// Dimension (default: 3 when the dump has a z column whose values differ, else 2).
    pub dimension: Option<usize>,
    /// Replace the dump's box by a periodic box of these sides (origin at the dump's lower
    /// bounds).
    pub periodic_box: Option<Vec<f64>>,
}

/// Which frame was read.
#[derive(Debug, Clone, PartialEq)]
pub struct LammpsFrameInfo {
    /// The timestep read.
    pub timestep: u64,
    /// Every timestep in the file, in file order.
    pub timesteps: Vec<u64>,
}

/// A `BOX BOUNDS` header: flags (e.g. `pp`), lower and upper bounds, and its line.
type BoxBounds = (Vec<String>, Vec<f64>, Vec<f64>, usize);

/// One frame's headers.
#[derive(Debug, Default)]
struct Frame {
    timestep: u64,
    natoms: Option<usize>,
    /// Flags (e.g. `pp`), lower and upper bounds, and the line of the `BOX BOUNDS` header.
    bounds: Option<BoxBounds>,
    columns: Vec<String>,
    /// Line index (0-based) of the `ITEM: ATOMS` header.
    atoms_header: Option<usize>,
}

/// Read the chosen frame of a LAMMPS dump.
pub fn read(path: &Path, s: &LammpsSettings) -> Result<(RawParticles, LammpsFrameInfo)> {
    let text = super::table::read(path)?;
    let lines: Vec<&str> = text.lines().collect();
    let frames = headers(path, &lines)?;
    let timesteps: Vec<u64> = frames.iter().map(|f| f.timestep).collect();
    let frame = match s.timestep {
        None => frames.last(),
        Some(t) => frames.iter().rev().find(|f| f.timestep == t),
    }
    .ok_or_else(|| {
        FneError::setting(
            "timestep",
            format!(
                "the dump has no timestep {} (it has {})",
                s.timestep.unwrap_or(0),
                list(&timesteps)
            ),
        )
    })?;
    let raw = atoms(path, &lines, frame, s)?;
    Ok((
        raw,
        LammpsFrameInfo {
            timestep: frame.timestep,
            timesteps,
        },
    ))
}

fn list(t: &[u64]) -> String {
    if t.len() <= 6 {
        t.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    } else {
        format!("{} timesteps, {} to {}", t.len(), t[0], t[t.len() - 1])
    }
}

/// The headers of every frame. Atom lines are counted, not parsed.
fn headers(path: &Path, lines: &[&str]) -> Result<Vec<Frame>> {
    let mut frames: Vec<Frame> = Vec::new();
    let mut k = 0;
    let next = |k: usize, what: &str| -> Result<&str> {
        lines
            .get(k)
            .copied()
            .ok_or_else(|| at_line(path, k, format!("the file ends where {what} should follow")))
    };
    while k < lines.len() {
        let line = lines[k].trim();
        if line.is_empty() {
            k += 1;
            continue;
        }
        let Some(item) = line.strip_prefix("ITEM:") else {
            return Err(at_line(
                path,
                k + 1,
                format!("expected an 'ITEM:' header, found '{}'", short(line)),
            ));
        };
        let item = item.trim();
        if item == "TIMESTEP" {
            let v = next(k + 1, "the timestep")?;
            let t = v.trim().parse::<u64>().map_err(|_| {
                at_line(
                    path,
                    k + 2,
                    format!("timestep '{}' is not an integer", short(v)),
                )
            })?;
            frames.push(Frame {
                timestep: t,
                ..Frame::default()
            });
            k += 2;
            continue;
        }
        let frame_item = item == "NUMBER OF ATOMS"
            || item.starts_with("BOX BOUNDS")
            || item.starts_with("ATOMS");
        if !frame_item {
            // Other items (UNITS, TIME, ...), also before the first timestep: skip them.
            k += 1;
            while k < lines.len() && !lines[k].trim_start().starts_with("ITEM:") {
                k += 1;
            }
            continue;
        }
        let Some(f) = frames.last_mut() else {
            return Err(at_line(
                path,
                k + 1,
                "the dump must start with 'ITEM: TIMESTEP'",
            ));
        };
        if item == "NUMBER OF ATOMS" {
            let v = next(k + 1, "the number of atoms")?;
            f.natoms = Some(v.trim().parse::<usize>().map_err(|_| {
                at_line(
                    path,
                    k + 2,
                    format!("number of atoms '{}' is not an integer", short(v)),
                )
            })?);
            k += 2;
        } else if let Some(rest) = item.strip_prefix("BOX BOUNDS") {
            let words: Vec<String> = rest.split_whitespace().map(str::to_string).collect();
            if words.iter().any(|w| w == "xy" || w == "xz" || w == "yz") {
                return Err(at_line(
                    path,
                    k + 1,
                    "triclinic boxes (xy xz yz tilt factors) are not supported: fne's periodic box is orthogonal",
                ));
            }
            let flags = if words.is_empty() {
                vec!["pp".to_string(); 3]
            } else {
                words
            };
            if flags.len() != 3
                || flags
                    .iter()
                    .any(|w| w.len() != 2 || !w.chars().all(|c| "pfsm".contains(c)))
            {
                return Err(at_line(
                    path,
                    k + 1,
                    format!("box flags '{}' are not three of pp, ff, fm, ss, ... (p periodic, f fixed, s shrink-wrapped, m shrink-wrapped with a minimum)", rest.trim()),
                ));
            }
            let (mut lo, mut hi) = (Vec::new(), Vec::new());
            for a in 0..3 {
                let l = next(k + 1 + a, "a box bound line")?;
                let v: Vec<&str> = l.split_whitespace().collect();
                if v.len() != 2 {
                    return Err(at_line(
                        path,
                        k + 2 + a,
                        format!(
                            "a box bound line has two numbers (lo hi), found '{}'",
                            short(l)
                        ),
                    ));
                }
                lo.push(number(path, k + 2 + a, "box lo", v[0])?);
                hi.push(number(path, k + 2 + a, "box hi", v[1])?);
            }
            f.bounds = Some((flags, lo, hi, k + 1));
            k += 4;
        } else if let Some(rest) = item.strip_prefix("ATOMS") {
            let n = f.natoms.ok_or_else(|| {
                at_line(path, k + 1, "'ITEM: ATOMS' before 'ITEM: NUMBER OF ATOMS'")
            })?;
            f.columns = rest.split_whitespace().map(str::to_string).collect();
            f.atoms_header = Some(k);
            let mut found = 0;
            let mut j = k + 1;
            while j < lines.len() && found < n && !lines[j].trim_start().starts_with("ITEM:") {
                if !lines[j].trim().is_empty() {
                    found += 1;
                }
                j += 1;
            }
            if found < n {
                return Err(at_line(
                    path,
                    j.min(lines.len()),
                    format!(
                        "timestep {}: {n} atoms announced, {found} atom lines found",
                        f.timestep
                    ),
                ));
            }
            k = j;
        } else {
            // Other items (UNITS, TIME, ...): skip to the next header.
            k += 1;
            while k < lines.len() && !lines[k].trim_start().starts_with("ITEM:") {
                k += 1;
            }
        }
    }
    if frames.is_empty() {
        return Err(at_line(
            path,
            1,
            "no 'ITEM: TIMESTEP' in the file: not a LAMMPS dump",
        ));
    }
    Ok(frames)
}

fn short(s: &str) -> String {
    let s = s.trim();
    if s.chars().count() > 60 {
        format!("{}...", s.chars().take(60).collect::<String>())
    } else {
        s.to_string()
    }
}

/// The atoms of one frame.
fn atoms(path: &Path, lines: &[&str], f: &Frame, s: &LammpsSettings) -> Result<RawParticles> {
    let t = f.timestep;
    let header = f.atoms_header.ok_or_else(|| {
        FneError::geometry(
            path,
            "file",
            format!("timestep {t} has no 'ITEM: ATOMS' section"),
        )
    })?;
    let hl = header + 1;
    let (flags, lo, hi, box_line) = f.bounds.clone().ok_or_else(|| {
        at_line(
            path,
            hl,
            format!("timestep {t} has no 'ITEM: BOX BOUNDS' before its atoms"),
        )
    })?;
    let cols = &f.columns;
    let coord = |axis: &str| -> Option<(usize, bool)> {
        find(cols, &[axis])
            .map(|i| (i, false))
            .or_else(|| find(cols, &[&format!("{axis}u")]).map(|i| (i, false)))
            .or_else(|| find(cols, &[&format!("{axis}s")]).map(|i| (i, true)))
            .or_else(|| find(cols, &[&format!("{axis}su")]).map(|i| (i, true)))
    };
    let mut xyz = Vec::new();
    for axis in ["x", "y"] {
        xyz.push(coord(axis).ok_or_else(|| {
            at_line(
                path,
                hl,
                format!(
                    "no '{axis}' column (nor {axis}u, {axis}s): columns are {}",
                    cols.join(" ")
                ),
            )
        })?);
    }
    let zcol = coord("z");
    let rcol = radius_column(
        path,
        hl,
        cols,
        s.radius_column.as_deref(),
        s.diameter_column.as_deref(),
    )?;
    let idcol = find(cols, &["id"]);
    let n = f.natoms.unwrap_or(0);
    let mut rows: Vec<(i64, usize, [f64; 3], f64)> = Vec::with_capacity(n);
    let mut j = header + 1;
    while rows.len() < n {
        let line = lines[j];
        j += 1;
        if line.trim().is_empty() {
            continue;
        }
        let v: Vec<&str> = line.split_whitespace().collect();
        if v.len() != cols.len() {
            return Err(at_line(
                path,
                j,
                format!(
                    "{} values, the ATOMS header names {} columns",
                    v.len(),
                    cols.len()
                ),
            ));
        }
        let mut x = [0.0; 3];
        for (a, &(c, scaled)) in xyz.iter().chain(zcol.iter()).enumerate() {
            let val = number(path, j, &cols[c], v[c])?;
            x[a] = if scaled {
                lo[a] + val * (hi[a] - lo[a])
            } else {
                val
            };
        }
        let r = number(path, j, &cols[rcol.index], v[rcol.index])?;
        let r = if rcol.diameter { 0.5 * r } else { r };
        if r <= 0.0 {
            return Err(at_line(
                path,
                j,
                format!(
                    "column '{}': {} is not positive",
                    cols[rcol.index], v[rcol.index]
                ),
            ));
        }
        let id = match idcol {
            Some(c) => v[c].parse::<i64>().map_err(|_| {
                at_line(
                    path,
                    j,
                    format!("column 'id': '{}' is not an integer", v[c]),
                )
            })?,
            None => rows.len() as i64,
        };
        rows.push((id, j, x, r));
    }
    rows.sort_by_key(|r| r.0);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(at_line(
            path,
            w[1].1,
            format!("atom id {} appears twice (also on line {})", w[1].0, w[0].1),
        ));
    }
    let d = match s.dimension {
        Some(d) => d,
        None => {
            let varies = zcol.is_some() && rows.iter().any(|r| r.2[2] != rows[0].2[2]);
            if varies {
                3
            } else {
                2
            }
        }
    };
    if d == 3 && zcol.is_none() {
        return Err(at_line(
            path,
            hl,
            "dimension 3 needs a 'z' column (or zu, zs)",
        ));
    }
    if d != 2 && d != 3 {
        return Err(FneError::setting(
            "dimension",
            format!("must be 2 or 3, found {d}"),
        ));
    }
    let boundary = match &s.periodic_box {
        Some(l) => {
            if l.len() != d {
                return Err(FneError::setting(
                    "box",
                    format!("{} side lengths for a {d}D dump", l.len()),
                ));
            }
            Boundary::Periodic(l.clone())
        }
        None => {
            let periodic: Vec<bool> = flags[..d].iter().map(|f| f == "pp").collect();
            if periodic.iter().all(|&p| p) {
                Boundary::Periodic((0..d).map(|a| hi[a] - lo[a]).collect())
            } else if periodic.iter().any(|&p| p) {
                return Err(at_line(
                    path,
                    box_line,
                    format!(
                        "the box is periodic in some axes and not in others ({}): fne's packing format is periodic in every axis or in none; give --box L1,L2[,L3] to read it as fully periodic",
                        flags[..d].join(" ")
                    ),
                ));
            } else {
                let wall = |c: char| c == 'f' || c == 'm';
                Boundary::Box {
                    lo: lo[..d].to_vec(),
                    hi: hi[..d].to_vec(),
                    walls: flags[..d]
                        .iter()
                        .map(|f| {
                            let c: Vec<char> = f.chars().collect();
                            (wall(c[0]), wall(c[1]))
                        })
                        .collect(),
                }
            }
        }
    };
    // The origin of a periodic box is at 0: shift by the lower bounds.
    let shift: Vec<f64> = match boundary {
        Boundary::Periodic(_) => lo[..d].to_vec(),
        _ => vec![0.0; d],
    };
    Ok(RawParticles {
        dimension: d,
        positions: rows
            .iter()
            .map(|r| (0..d).map(|a| r.2[a] - shift[a]).collect())
            .collect(),
        radii: rows.iter().map(|r| r.3).collect(),
        boundary,
        lines: rows.iter().map(|r| r.1).collect(),
        box_line,
        source: format!(
            "{} (LAMMPS dump, timestep {t})",
            path.file_name()
                .map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        ),
    })
}
