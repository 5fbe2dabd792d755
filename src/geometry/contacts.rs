//! Resolved contacts: which pairs touch (declared in the file or detected from positions),
//! their periodic images, unit directions and branch lengths, and the wall contacts. Lengths
//! are in the packing file's length unit.

use super::format::{PackingFile, WallContactSpec};
use super::validate::{self, FileErrors};
use crate::error::Result;
use std::collections::HashSet;

/// Kind of a resolved contact.
#[derive(Debug, Clone, PartialEq)]
pub enum ContactKind {
    /// Between particles `i` and `j`.
    Interparticle {
        /// Index of the first particle (the direction points away from it).
        i: usize,
        /// Index of the second particle (the direction points towards it).
        j: usize,
    },
    /// Between `particle` and the wall named `wall`.
    Wall {
        /// Index of the particle.
        particle: usize,
        /// Name of the wall.
        wall: String,
    },
}

/// A resolved contact: one unknown force magnitude f >= 0.
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    /// Which particles (or particle and wall) touch.
    pub kind: ContactKind,
    /// Unit direction (from i to j through the periodic image, or the wall normal), length d.
    pub direction: Vec<f64>,
    /// Branch length r, in the file's length unit: the centre distance of an interparticle
    /// contact, the particle radius of a wall contact.
    pub branch_length: f64,
    /// Optional user label.
    pub label: Option<String>,
}

/// An interparticle contact before its geometry is checked: declared or detected.
struct PairRequest {
    i: usize,
    j: usize,
    /// Image of `j` in box lengths; `None` means the minimum image.
    shift: Option<Vec<i64>>,
    label: Option<String>,
    /// Where it came from, for error messages (`contacts[3]`, `detected contact (0, 1)`).
    place: String,
}

/// The positions, radii and periodic box of a file, as checked by [`validate`].
pub(super) struct Particles<'a> {
    /// Spatial dimension d.
    pub d: usize,
    /// Centres, d coordinates each.
    pub positions: &'a [Vec<f64>],
    /// Radii.
    pub radii: &'a [f64],
    /// Periodic box side lengths, if periodic.
    pub lbox: Option<&'a [f64]>,
}

/// The interparticle contacts of `file`, resolved and checked: the declared list (each pair
/// within the relative `tolerance` of touching), or the detected pairs (`detect_contacts`),
/// in file order or in `(i, j)` order.
pub(super) fn interparticle(
    file: &PackingFile,
    parts: &Particles,
    tolerance: f64,
    err: FileErrors,
) -> Result<Vec<Contact>> {
    let requests = pair_requests(file, parts, err)?;
    let mut seen: HashSet<(usize, usize, Vec<i64>)> = HashSet::new();
    let mut contacts = Vec::with_capacity(requests.len() + file.walls.len());
    for request in requests {
        contacts.push(resolve_pair(request, parts, tolerance, &mut seen, err)?);
    }
    Ok(contacts)
}

/// The declared contacts, or the detected ones; both at once is an error.
fn pair_requests(
    file: &PackingFile,
    parts: &Particles,
    err: FileErrors,
) -> Result<Vec<PairRequest>> {
    match (&file.detect_contacts, file.contacts.is_empty()) {
        (Some(_), false) => Err(err.at(
            "detect_contacts",
            "give either a contact list or detect_contacts, not both",
        )),
        (Some(det), true) => {
            let tol = validate::detect_tolerance(det.tolerance, err)?;
            Ok(
                detect_contacts(parts.positions, parts.radii, parts.lbox, tol)
                    .into_iter()
                    .map(|(i, j, shift)| PairRequest {
                        i,
                        j,
                        shift: Some(shift),
                        label: None,
                        place: format!("detected contact ({i}, {j})"),
                    })
                    .collect(),
            )
        }
        (None, _) => Ok(file
            .contacts
            .iter()
            .enumerate()
            .map(|(c, spec)| PairRequest {
                i: spec.i,
                j: spec.j,
                shift: spec.shift.clone(),
                label: spec.label.clone(),
                place: format!("contacts[{c}]"),
            })
            .collect()),
    }
}

/// One interparticle contact: indices in range and distinct, a valid image, centres within
/// `tolerance` of touching, not seen before (in either order, same image).
fn resolve_pair(
    request: PairRequest,
    parts: &Particles,
    tolerance: f64,
    seen: &mut HashSet<(usize, usize, Vec<i64>)>,
    err: FileErrors,
) -> Result<Contact> {
    let PairRequest {
        i,
        j,
        shift,
        label,
        place,
    } = request;
    let (d, positions, radii) = (parts.d, parts.positions, parts.radii);
    let n = radii.len();
    for (name, idx) in [("i", i), ("j", j)] {
        if idx >= n {
            return Err(err.at(
                format!("{place}.{name}"),
                format!(
                    "particle {idx} does not exist (the file has {n} particles, indices 0..{})",
                    n - 1
                ),
            ));
        }
    }
    if i == j {
        return Err(err.at(
            place,
            format!("a particle cannot touch itself (i = j = {i})"),
        ));
    }
    let shift = image_shift(shift, i, j, parts, &place, err)?;
    let mut delta: Vec<f64> = (0..d).map(|a| positions[j][a] - positions[i][a]).collect();
    if let Some(l) = parts.lbox {
        for a in 0..d {
            delta[a] += shift[a] as f64 * l[a];
        }
    }
    let dist = delta.iter().map(|x| x * x).sum::<f64>().sqrt();
    let contact_distance = radii[i] + radii[j];
    if !(dist.is_finite() && contact_distance.is_finite()) {
        return Err(err.at(
            place,
            format!("particles {i} and {j}: the centre distance ({dist:e}) or the radii sum ({contact_distance:e}) overflows; rescale the packing"),
        ));
    }
    if contact_distance < MIN_LENGTH {
        return Err(err.at(
            place,
            format!("particles {i} and {j}: the radii sum {contact_distance:e} is below {MIN_LENGTH:e}, where squares of lengths (distances, areas, stresses) underflow; rescale the packing (e.g. to radii of order 1)"),
        ));
    }
    if (dist - contact_distance).abs() > tolerance * contact_distance {
        let what = if dist < contact_distance {
            "overlap"
        } else {
            "do not touch"
        };
        return Err(err.at(
            place,
            format!(
                "particles {i} and {j} {what}: centre distance {dist:.9} but radii sum {contact_distance:.9} (relative tolerance {tolerance:e})"
            ),
        ));
    }
    // Normalise the pair so that (i, j, shift) and (j, i, -shift) are the same contact.
    let key = if i < j {
        (i, j, shift.clone())
    } else {
        (j, i, shift.iter().map(|k| -k).collect())
    };
    if !seen.insert(key) {
        return Err(err.at(
            place,
            format!("duplicate contact between particles {i} and {j}"),
        ));
    }
    Ok(Contact {
        kind: ContactKind::Interparticle { i, j },
        direction: delta.iter().map(|x| x / dist).collect(),
        branch_length: dist,
        label,
    })
}

/// Smallest radii sum of a contact: below it, squared lengths (about 1e-300 and less) lose
/// their precision in subnormal numbers or underflow to zero.
pub const MIN_LENGTH: f64 = 1e-150;

/// The image of `j` in box lengths: the declared shift (d integers; non-zero only in a
/// periodic box), else the minimum image (zero without a box).
fn image_shift(
    shift: Option<Vec<i64>>,
    i: usize,
    j: usize,
    parts: &Particles,
    place: &str,
    err: FileErrors,
) -> Result<Vec<i64>> {
    let d = parts.d;
    match (shift, parts.lbox) {
        (Some(s), Some(_)) if s.len() != d => Err(err.at(
            format!("{place}.shift"),
            format!("needs {d} integers, found {}", s.len()),
        )),
        (Some(s), None) if s.iter().any(|&k| k != 0) => Err(err.at(
            format!("{place}.shift"),
            "a periodic shift needs a periodic_box",
        )),
        (Some(s), Some(_)) => Ok(s),
        (None, Some(l)) => Ok(min_image_shift(&parts.positions[i], &parts.positions[j], l)),
        (_, None) => Ok(vec![0; d]),
    }
}

/// The wall contacts, in file order: particle in range, a finite non-zero normal of d
/// components (normalised), one contact per particle and wall.
pub(super) fn walls(
    walls: &[WallContactSpec],
    parts: &Particles,
    err: FileErrors,
) -> Result<Vec<Contact>> {
    let (d, n) = (parts.d, parts.radii.len());
    let mut seen_walls: HashSet<(usize, String)> = HashSet::new();
    let mut contacts = Vec::with_capacity(walls.len());
    for (w, spec) in walls.iter().enumerate() {
        let place = format!("walls[{w}]");
        if spec.particle >= n {
            return Err(err.at(
                format!("{place}.particle"),
                format!(
                    "particle {} does not exist (the file has {n} particles)",
                    spec.particle
                ),
            ));
        }
        if spec.normal.len() != d {
            return Err(err.at(
                format!("{place}.normal"),
                format!("needs {d} components, found {}", spec.normal.len()),
            ));
        }
        let norm = spec.normal.iter().map(|x| x * x).sum::<f64>().sqrt();
        if !(norm.is_finite() && norm > 0.0) {
            return Err(err.at(
                format!("{place}.normal"),
                "must be a finite non-zero vector",
            ));
        }
        if !seen_walls.insert((spec.particle, spec.wall.clone())) {
            return Err(err.at(
                place,
                format!(
                    "duplicate contact between particle {} and wall \"{}\"",
                    spec.particle, spec.wall
                ),
            ));
        }
        contacts.push(Contact {
            kind: ContactKind::Wall {
                particle: spec.particle,
                wall: spec.wall.clone(),
            },
            direction: spec.normal.iter().map(|x| x / norm).collect(),
            branch_length: parts.radii[spec.particle],
            label: spec.label.clone(),
        });
    }
    Ok(contacts)
}

/// The integer image shift of `xj` that brings it closest to `xi` in a periodic box of
/// sides `l` (in box lengths, one per axis).
pub fn min_image_shift(xi: &[f64], xj: &[f64], l: &[f64]) -> Vec<i64> {
    xi.iter()
        .zip(xj)
        .zip(l)
        .map(|((a, b), len)| -((b - a) / len).round() as i64)
        .collect()
}

/// All pairs `(i, j, shift)`, `i < j`, whose centre distance is within `(1 + tol)` of the
/// radii sum, with the image shift of `j` (minimum image in the periodic box `lbox`, zeros
/// without one), sorted by `(i, j)`. O(N) with a cell list.
pub fn detect_contacts(
    positions: &[Vec<f64>],
    radii: &[f64],
    lbox: Option<&[f64]>,
    tol: f64,
) -> Vec<(usize, usize, Vec<i64>)> {
    let n = radii.len();
    if n == 0 {
        return Vec::new();
    }
    let grid = CellGrid::new(positions, radii, lbox, tol);
    // With fewer than 3 cells along a periodic axis the neighbour search would visit cells
    // twice; fall back to brute force on small systems.
    let brute = n <= 64 || grid.ncell.iter().any(|&c| c < 3);
    let mut out = Vec::new();
    let mut test = |i: usize, j: usize| {
        if let Some(shift) = touching(positions, radii, lbox, tol, i, j) {
            out.push((i, j, shift));
        }
    };
    if brute {
        for i in 0..n {
            for j in (i + 1)..n {
                test(i, j);
            }
        }
        return out;
    }
    grid.for_each_neighbour_pair(positions, lbox, test);
    out.sort_by_key(|a| (a.0, a.1));
    out
}

/// The minimum-image shift of `j` if particles `i` and `j` are within `(1 + tol)` of touching.
fn touching(
    positions: &[Vec<f64>],
    radii: &[f64],
    lbox: Option<&[f64]>,
    tol: f64,
    i: usize,
    j: usize,
) -> Option<Vec<i64>> {
    let d = positions[0].len();
    let shift = match lbox {
        Some(l) => min_image_shift(&positions[i], &positions[j], l),
        None => vec![0; d],
    };
    let mut r2 = 0.0;
    for a in 0..d {
        let mut dx = positions[j][a] - positions[i][a];
        if let Some(l) = lbox {
            dx += shift[a] as f64 * l[a];
        }
        r2 += dx * dx;
    }
    let s = (radii[i] + radii[j]) * (1.0 + tol);
    (r2 <= s * s).then_some(shift)
}

/// A cell list over the box (periodic) or the bounding box of the centres, with cells at
/// least one largest contact distance wide.
struct CellGrid {
    d: usize,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// Cells per axis.
    ncell: Vec<usize>,
}

impl CellGrid {
    fn new(positions: &[Vec<f64>], radii: &[f64], lbox: Option<&[f64]>, tol: f64) -> Self {
        let d = positions[0].len();
        let rmax = radii.iter().cloned().fold(0.0, f64::max);
        let cell = 2.0 * rmax * (1.0 + tol) * 1.000001;
        let (lo, hi): (Vec<f64>, Vec<f64>) = match lbox {
            Some(l) => (vec![0.0; d], l.to_vec()),
            None => (
                (0..d)
                    .map(|a| positions.iter().map(|p| p[a]).fold(f64::INFINITY, f64::min))
                    .collect(),
                (0..d)
                    .map(|a| {
                        positions
                            .iter()
                            .map(|p| p[a])
                            .fold(f64::NEG_INFINITY, f64::max)
                            + 1e-12
                    })
                    .collect(),
            ),
        };
        let ncell: Vec<usize> = (0..d)
            .map(|a| (((hi[a] - lo[a]) / cell).floor() as usize).clamp(1, 1 << 20))
            .collect();
        CellGrid { d, lo, hi, ncell }
    }

    /// Cell coordinates of a point (wrapped into the box if periodic).
    fn cell_of(&self, p: &[f64], lbox: Option<&[f64]>) -> Vec<usize> {
        (0..self.d)
            .map(|a| {
                let w = (self.hi[a] - self.lo[a]) / self.ncell[a] as f64;
                let mut x = p[a] - self.lo[a];
                if let Some(l) = lbox {
                    x = x.rem_euclid(l[a]);
                }
                ((x / w).floor() as isize).clamp(0, self.ncell[a] as isize - 1) as usize
            })
            .collect()
    }

    /// Row-major index of a cell.
    fn flat(&self, c: &[usize]) -> usize {
        c.iter().zip(&self.ncell).fold(0, |acc, (x, m)| acc * m + x)
    }

    /// The 3^d offsets of a cell's neighbourhood (itself included).
    fn offsets(&self) -> Vec<Vec<isize>> {
        let mut v = vec![vec![]];
        for _ in 0..self.d {
            v = v
                .into_iter()
                .flat_map(|o: Vec<isize>| (-1..=1).map(move |k| [o.clone(), vec![k]].concat()))
                .collect();
        }
        v
    }

    /// Calls `visit(i, j)` for every pair `i < j` in the same or neighbouring cells (periodic
    /// neighbours across the box), `i` in index order. Needs at least 3 cells per periodic axis.
    fn for_each_neighbour_pair(
        &self,
        positions: &[Vec<f64>],
        lbox: Option<&[f64]>,
        mut visit: impl FnMut(usize, usize),
    ) {
        let total: usize = self.ncell.iter().product();
        let mut bins: Vec<Vec<usize>> = vec![Vec::new(); total];
        let cells: Vec<Vec<usize>> = positions.iter().map(|p| self.cell_of(p, lbox)).collect();
        for (i, c) in cells.iter().enumerate() {
            bins[self.flat(c)].push(i);
        }
        let offsets = self.offsets();
        for (i, ci) in cells.iter().enumerate() {
            for off in &offsets {
                let Some(cj) = self.neighbour(ci, off, lbox.is_some()) else {
                    continue;
                };
                for &j in &bins[self.flat(&cj)] {
                    if j > i {
                        visit(i, j);
                    }
                }
            }
        }
    }

    /// The cell `ci + off`, wrapped if periodic; `None` outside a non-periodic grid.
    fn neighbour(&self, ci: &[usize], off: &[isize], periodic: bool) -> Option<Vec<usize>> {
        let mut cj = Vec::with_capacity(self.d);
        for a in 0..self.d {
            let x = ci[a] as isize + off[a];
            let m = self.ncell[a] as isize;
            if periodic {
                cj.push(x.rem_euclid(m) as usize);
            } else if x < 0 || x >= m {
                return None;
            } else {
                cj.push(x as usize);
            }
        }
        Some(cj)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::generate::{hexagonal, snooker};

    /// Every pair by brute force, the definition the cell list must reproduce.
    fn brute(
        positions: &[Vec<f64>],
        radii: &[f64],
        lbox: Option<&[f64]>,
        tol: f64,
    ) -> Vec<(usize, usize, Vec<i64>)> {
        let n = radii.len();
        let mut out = Vec::new();
        for i in 0..n {
            for j in (i + 1)..n {
                if let Some(s) = touching(positions, radii, lbox, tol, i, j) {
                    out.push((i, j, s));
                }
            }
        }
        out
    }

    fn centres(file: &PackingFile) -> (Vec<Vec<f64>>, Vec<f64>) {
        let x = file.particles.iter().map(|p| p.position.clone()).collect();
        let r = file.particles.iter().map(|p| p.radius).collect();
        (x, r)
    }

    #[test]
    fn cell_list_finds_the_brute_force_pairs() {
        // Periodic: the 16 x 16 triangular lattice (256 disks, 768 bonds).
        let hex = hexagonal(16, 16, 0.0, 1.0).unwrap();
        let (x, r) = centres(&hex);
        let lbox = hex.periodic_box.clone().unwrap();
        let found = detect_contacts(&x, &r, Some(&lbox), 1e-9);
        assert_eq!(found.len(), 768);
        assert_eq!(found, brute(&x, &r, Some(&lbox), 1e-9));
        // Open: a 12-row snooker triangle (78 disks).
        let tri = snooker(12).unwrap();
        let (x, r) = centres(&tri);
        let found = detect_contacts(&x, &r, None, 1e-9);
        assert_eq!(found.len(), tri.contacts.len());
        assert_eq!(found, brute(&x, &r, None, 1e-9));
        // Scattered disks of two sizes with a loose tolerance, open and periodic.
        let mut state = 12345u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let x: Vec<Vec<f64>> = (0..300)
            .map(|_| vec![20.0 * next(), 20.0 * next()])
            .collect();
        let r: Vec<f64> = (0..300)
            .map(|k| if k % 2 == 0 { 0.5 } else { 0.7 })
            .collect();
        for lbox in [None, Some(&[20.0, 20.0][..])] {
            let found = detect_contacts(&x, &r, lbox, 0.1);
            assert!(!found.is_empty());
            assert_eq!(found, brute(&x, &r, lbox, 0.1));
        }
    }
}
