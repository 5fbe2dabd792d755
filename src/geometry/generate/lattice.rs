//! Generators of regular packings as [`PackingFile`]s (serialise them with `serde_json`).
//!
//! Units and conventions shared by every generator:
//! - all particles are equal, radius 0.5 (diameter 1 is the unit of length);
//! - interparticle contacts follow the file convention: `(i, j)` has direction `u` from `i`
//!   to `j` (through the image `shift` of `j`, in box units, for periodic packings), and a
//!   repulsive force `f >= 0` acts as `+f u` on `j`;
//! - a wall contact's `normal` is the unit direction in which the wall pushes the particle;
//!   the contact point is at `x - 0.5 * normal`, and all contacts of one wall lie on one plane;
//! - forces are dimensionless numbers whose scale is fixed by the file's `target`;
//! - only `sqrt` and arithmetic are used (no `sin`/`cos`), so the output is bit-for-bit
//!   reproducible across platforms, and the shipped files under `geometries/` can be checked
//!   for staleness exactly.
//!
//! The orderings of particles, contacts and wall contacts are part of each generator's
//! contract (documented there), so that force indices can be compared with the thesis.

use crate::error::{FneError, Result};
use crate::geometry::{
    ContactSpec, PackingFile, ParticleSpec, TargetSpec, WallContactSpec, FORMAT_NAME,
    FORMAT_VERSION, MAX_PARTICLES,
};

/// Radius of every generated particle.
pub const RADIUS: f64 = 0.5;

/// Label given to every particle-wall contact.
pub const BOUNDARY_LABEL: &str = "boundary";

fn sqrt3() -> f64 {
    3f64.sqrt()
}

fn particle(position: Vec<f64>) -> ParticleSpec {
    ParticleSpec {
        position,
        radius: RADIUS,
    }
}

fn wall(particle: usize, normal: Vec<f64>, name: &str) -> WallContactSpec {
    WallContactSpec {
        particle,
        normal,
        wall: name.to_string(),
        label: Some(BOUNDARY_LABEL.to_string()),
    }
}

fn contact(i: usize, j: usize, shift: Option<Vec<i64>>, label: Option<&str>) -> ContactSpec {
    ContactSpec {
        i,
        j,
        shift,
        label: label.map(str::to_string),
    }
}

fn check_particle_count(name: &str, n: Option<usize>) -> Result<usize> {
    match n {
        Some(n) if n <= MAX_PARTICLES => Ok(n),
        _ => Err(FneError::setting(
            name,
            format!("the packing would exceed the limit of {MAX_PARTICLES} particles"),
        )),
    }
}

fn check_pressure(p: f64) -> Result<()> {
    if p.is_finite() && p > 0.0 {
        Ok(())
    } else {
        Err(FneError::setting(
            "pressure",
            format!("must be a positive finite number (compressive), found {p}"),
        ))
    }
}

/// Equal disks stacked in an equilateral triangular frame, like balls in a snooker (pool)
/// rack: the 3-ball triangle of Fig. 6.1 (`rows = 2`) and the 6-ball triangle of Fig. 6.5
/// (`rows = 3`) of Snoeijer's thesis, Chapter 6. `N = rows (rows + 1) / 2` disks of radius 0.5.
///
/// Geometry: the bottom wall is the line `y = 0`, the left and right walls rise at +60° and
/// -60° from the bottom-left corner `(0, 0)` and the bottom-right corner `(rows - 1 + √3, 0)`.
/// Ball `k` (from the left) of row `r` (from the bottom) has centre
/// `(√3/2 + k + r/2, 1/2 + r √3/2)`. Wall normals (the direction the wall pushes):
/// bottom `(0, 1)`, left `(√3/2, -1/2)`, right `(-√3/2, -1/2)`.
///
/// Orderings (for `rows = 2` they reproduce the force numbering of Fig. 6.1 and Eq. 6.2.4,
/// with the walls f1..f6 listed in `walls` and f7, f8, f9 in `contacts`):
/// - particles: row by row from the bottom, left to right within a row;
/// - `walls`, counter-clockwise around the frame starting at the bottom-left corner: the
///   bottom wall under the bottom row left to right, then the right wall at the rightmost
///   ball of each row bottom to top, then the left wall at the leftmost ball of each row top
///   to bottom (`2 + 2 + 2 = 6` for rows = 2, `3 rows` in general; corner balls touch two walls);
/// - `contacts`, grouped by bond direction, each group in particle order of `i`: first the
///   horizontal bonds (`i` left, `j` right, u at 0°), then the bonds from a ball to its
///   upper-left neighbour (u at 120°), then to its upper-right neighbour (u at 60°);
///   `3 rows (rows - 1) / 2` in all.
///
/// Labels: wall contacts `"boundary"`. Interparticle contacts: for `rows = 3` `"typeII"` for
/// the three bonds of the inner triangle between the three middle-of-side balls and
/// `"typeI"` for the other six (the ones closest to a boundary, Fig. 6.5); for every other
/// `rows` `"interparticle"`.
///
/// Target: the bottom wall carries a total load equal to the number of bottom balls,
/// `WallLoad { wall: "bottom", total: rows }` (for rows = 2 this is f1 + f2 = 2 as in Sec. 6.4.1).
/// The uniform solution — every wall force 1, every interparticle force √3/3 — then balances
/// every ball and meets the target for every `rows`.
///
/// Errors: `rows < 2` (one disk in a triangle has a unique, zero-dimensional solution) or a
/// packing larger than [`MAX_PARTICLES`].
pub fn snooker(rows: usize) -> Result<PackingFile> {
    if rows < 2 {
        return Err(FneError::setting(
            "rows",
            format!("a snooker triangle needs at least 2 rows, found {rows}"),
        ));
    }
    let n = check_particle_count(
        "rows",
        rows.checked_add(1)
            .and_then(|r1| rows.checked_mul(r1))
            .map(|x| x / 2),
    )?;
    let s3 = sqrt3();
    // first index of row r: sum_{s<r} (rows - s)
    let row_start = |r: usize| r * rows - r * (r.saturating_sub(1)) / 2;
    let row_len = |r: usize| rows - r;
    let idx = |r: usize, k: usize| row_start(r) + k;

    let mut particles = Vec::with_capacity(n);
    for r in 0..rows {
        for k in 0..row_len(r) {
            particles.push(particle(vec![
                0.5 * s3 + k as f64 + 0.5 * r as f64,
                0.5 + 0.5 * s3 * r as f64,
            ]));
        }
    }
    debug_assert_eq!(particles.len(), n);

    let mut walls = Vec::with_capacity(3 * rows);
    for k in 0..rows {
        walls.push(wall(idx(0, k), vec![0.0, 1.0], "bottom"));
    }
    for r in 0..rows {
        walls.push(wall(idx(r, row_len(r) - 1), vec![-0.5 * s3, -0.5], "right"));
    }
    for r in (0..rows).rev() {
        walls.push(wall(idx(r, 0), vec![0.5 * s3, -0.5], "left"));
    }

    let label = |i: usize, j: usize| -> &'static str {
        if rows == 3 {
            // middle-of-side balls: bottom middle (0,1), left middle (1,0), right middle (1,1)
            let mid = [idx(0, 1), idx(1, 0), idx(1, 1)];
            if mid.contains(&i) && mid.contains(&j) {
                "typeII"
            } else {
                "typeI"
            }
        } else {
            "interparticle"
        }
    };
    let mut contacts = Vec::with_capacity(3 * rows * (rows - 1) / 2);
    for r in 0..rows {
        for k in 0..row_len(r).saturating_sub(1) {
            let (i, j) = (idx(r, k), idx(r, k + 1));
            contacts.push(contact(i, j, None, Some(label(i, j))));
        }
    }
    for r in 0..rows - 1 {
        for k in 1..row_len(r) {
            let (i, j) = (idx(r, k), idx(r + 1, k - 1));
            contacts.push(contact(i, j, None, Some(label(i, j))));
        }
    }
    for r in 0..rows - 1 {
        for k in 0..row_len(r) - 1 {
            let (i, j) = (idx(r, k), idx(r + 1, k));
            contacts.push(contact(i, j, None, Some(label(i, j))));
        }
    }

    Ok(PackingFile {
        format: FORMAT_NAME.to_string(),
        version: FORMAT_VERSION,
        name: format!("snooker-{n}"),
        dimension: 2,
        periodic_box: None,
        contact_tolerance: None,
        particles,
        contacts,
        detect_contacts: None,
        walls,
        target: TargetSpec::WallLoad {
            wall: "bottom".to_string(),
            total: rows as f64,
        },
    })
}

/// Periodic triangular (hexagonal close-packed) lattice of equal disks, `z = 6`, with the
/// stress axes rotated by `angle_deg` from the lattice; isotropic stress of pressure
/// `pressure`. Same as [`hexagonal_with_anisotropy`] with anisotropy 0.
///
/// Note: with zero anisotropy and zero shear the target stress `p I` is invariant under
/// rotation, so `angle_deg` only records the stress axes; it changes the ensemble only when
/// an anisotropy is imposed.
pub fn hexagonal(lx: usize, ly: usize, angle_deg: f64, pressure: f64) -> Result<PackingFile> {
    hexagonal_with_anisotropy(lx, ly, angle_deg, pressure, 0.0)
}

/// Periodic triangular lattice of `N = lx * ly` equal disks (radius 0.5, so nearest
/// neighbours touch at distance 1) in the box `[lx, ly √3/2]`, every disk with 6 contacts,
/// `3N` contacts listed explicitly with their periodic `shift`.
///
/// The lattice stays axis-aligned (a bond along x) and the stress target is given in axes
/// rotated by `angle_deg` (degrees, counter-clockwise) from the packing's x axis, which is
/// equivalent to rotating the lattice by `-angle_deg` under fixed stress axes and keeps the
/// periodic box rectangular: `Stress { pressure, anisotropy, shear: 0, angle_deg }` with
/// pressure `p = (σxx + σyy)/2` and anisotropy `(σ11 - σ22)/(σ11 + σ22)` in the rotated axes.
///
/// Layout: disk `k` of row `r` (both 0-based) has index `r * lx + k` and centre
/// `(k + 0.25 + (r mod 2)/2, (r + 1/2) √3/2)`; odd rows are shifted right by half a spacing.
///
/// Contacts: for each disk `i` in index order, three bonds to forward neighbours, in this
/// order: `"bond0"` to the right neighbour (u at 0°), `"bond60"` to the upper-right neighbour
/// (u at 60°) and `"bond120"` to the upper-left neighbour (u at 120°); contact `3 i + b`.
/// `shift` is `[sx, sy]` with `sx ∈ {-1, 0, 1}`, `sy ∈ {0, 1}` for bonds that wrap around.
///
/// With all forces equal to `f`, σ = (√3 f) I, so the uniform solution of the target is
/// `f = pressure / √3` (balanced trivially by symmetry) when the anisotropy is 0.
///
/// Errors: `lx < 3`, `ly < 4` or odd `ly` (periodicity of the stacking and no duplicate
/// pairs), too many particles, non-finite `angle_deg`, `pressure <= 0` or not finite,
/// `|anisotropy| >= 1` or not finite.
pub fn hexagonal_with_anisotropy(
    lx: usize,
    ly: usize,
    angle_deg: f64,
    pressure: f64,
    anisotropy: f64,
) -> Result<PackingFile> {
    if lx < 3 {
        return Err(FneError::setting(
            "lx",
            format!("needs at least 3 disks per row, found {lx}"),
        ));
    }
    if ly < 4 || !ly.is_multiple_of(2) {
        return Err(FneError::setting(
            "ly",
            format!("needs an even number of rows, at least 4, found {ly}"),
        ));
    }
    if !angle_deg.is_finite() {
        return Err(FneError::setting(
            "angle",
            format!("must be finite, found {angle_deg}"),
        ));
    }
    check_pressure(pressure)?;
    if !(anisotropy.is_finite() && anisotropy.abs() < 1.0) {
        return Err(FneError::setting(
            "anisotropy",
            format!("must be finite with |anisotropy| < 1, found {anisotropy}"),
        ));
    }
    let n = check_particle_count("lx, ly", lx.checked_mul(ly))?;
    let h = 0.5 * sqrt3();

    let mut particles = Vec::with_capacity(n);
    for r in 0..ly {
        for k in 0..lx {
            particles.push(particle(vec![
                k as f64 + 0.25 + 0.5 * (r % 2) as f64,
                (r as f64 + 0.5) * h,
            ]));
        }
    }

    // Index and x-shift of column k + dk (dk in {-1, 0, 1}) in row r2.
    let wrap_col = |k: usize, dk: isize| -> (usize, i64) {
        let kk = k as isize + dk;
        if kk < 0 {
            (lx - 1, -1)
        } else if kk as usize >= lx {
            (0, 1)
        } else {
            (kk as usize, 0)
        }
    };
    let mut contacts = Vec::with_capacity(3 * n);
    for r in 0..ly {
        let odd = r % 2 == 1;
        let (r_up, sy) = if r + 1 == ly { (0, 1) } else { (r + 1, 0) };
        for k in 0..lx {
            let i = r * lx + k;
            let (k0, sx0) = wrap_col(k, 1);
            let (k60, sx60) = wrap_col(k, if odd { 1 } else { 0 });
            let (k120, sx120) = wrap_col(k, if odd { 0 } else { -1 });
            for (j, sx, s_y, label) in [
                (r * lx + k0, sx0, 0, "bond0"),
                (r_up * lx + k60, sx60, sy, "bond60"),
                (r_up * lx + k120, sx120, sy, "bond120"),
            ] {
                contacts.push(contact(i, j, Some(vec![sx, s_y]), Some(label)));
            }
        }
    }

    Ok(PackingFile {
        format: FORMAT_NAME.to_string(),
        version: FORMAT_VERSION,
        name: format!("hexagonal-{lx}x{ly}"),
        dimension: 2,
        periodic_box: Some(vec![lx as f64, ly as f64 * h]),
        contact_tolerance: None,
        particles,
        contacts,
        detect_contacts: None,
        walls: Vec::new(),
        target: TargetSpec::Stress {
            pressure: Some(pressure),
            anisotropy: Some(anisotropy),
            shear: Some(0.0),
            angle_deg: Some(angle_deg),
            tensor: None,
            volume: None,
        },
    })
}

/// Four equal spheres (radius 0.5) at the corners of a regular tetrahedron (each touching
/// the other three: 6 contacts) in a tetrahedral box of four walls — the 3D analogue of the
/// 3-ball snooker triangle. Each sphere sits in a corner of the box and touches the three
/// walls meeting there: 12 wall contacts, 18 forces, 12 balance rows plus the load row,
/// a 5-dimensional ensemble.
///
/// Why a tetrahedral box (and not a floor, a lid and vertical side walls): with vertical
/// side walls the three bottom spheres can be squeezed horizontally by the side walls
/// without loading the floor, so a floor load would not bound the ensemble. Here the four
/// inward wall normals sum to zero and any three are independent, so global balance forces
/// the four walls to carry equal total loads; fixing the floor load fixes them all, and with
/// no wall forces a finite cluster of repulsive contacts cannot be balanced (virial), so the
/// repulsive polytope is bounded. Every sphere's six contact directions positively span R³.
///
/// Geometry: the bottom spheres 0, 1, 2 have centres at height 0.5 on a circle of radius
/// `1/√3` about the z axis, at angles 90°, 210°, 330° (`(0, 1/√3)`, `(-1/2, -1/(2√3))`,
/// `(1/2, -1/(2√3))`); the top sphere 3 is at `(0, 0, 0.5 + √(2/3))`. The floor is `z = 0`.
///
/// Walls, one per sphere: wall `"floor"` (normal `+z`) is opposite the top sphere and
/// touches spheres 0, 1, 2; wall `"side{k}"` (k = 0, 1, 2) is opposite bottom sphere `k`,
/// touches the other three spheres, and pushes them along the unit vector from the centre
/// of the tetrahedron towards sphere `k`.
///
/// Orderings: `contacts` are the pairs (0,1), (0,2), (0,3), (1,2), (1,3), (2,3) (label
/// `"interparticle"`); `walls` are floor (spheres 0, 1, 2), side0 (1, 2, 3), side1 (0, 2, 3),
/// side2 (0, 1, 3), label `"boundary"`.
///
/// Target: `WallLoad { wall: "floor", total: 3 }`. The symmetric solution has every wall
/// force 1 and every interparticle force `1/√6`.
pub fn tetrahedral_frame() -> Result<PackingFile> {
    let s3 = sqrt3();
    let rho = 1.0 / s3;
    let z0 = RADIUS;
    let ztop = z0 + (2.0f64 / 3.0).sqrt();
    let pos = [
        [0.0, rho, z0],
        [-0.5, -0.5 * rho, z0],
        [0.5, -0.5 * rho, z0],
        [0.0, 0.0, ztop],
    ];
    let centre: Vec<f64> = (0..3)
        .map(|a| pos.iter().map(|p| p[a]).sum::<f64>() / 4.0)
        .collect();
    let particles = pos.iter().map(|p| particle(p.to_vec())).collect();

    let mut contacts = Vec::with_capacity(6);
    for i in 0..4 {
        for j in (i + 1)..4 {
            contacts.push(contact(i, j, None, Some("interparticle")));
        }
    }

    // Wall opposite sphere v: inward normal (x_v - c)/|x_v - c|, touching the other three.
    let mut walls = Vec::with_capacity(12);
    for (v, name) in [(3, "floor"), (0, "side0"), (1, "side1"), (2, "side2")] {
        let normal: Vec<f64> = if v == 3 {
            vec![0.0, 0.0, 1.0]
        } else {
            let d: Vec<f64> = (0..3).map(|a| pos[v][a] - centre[a]).collect();
            let len = d.iter().map(|x| x * x).sum::<f64>().sqrt();
            d.iter().map(|x| x / len).collect()
        };
        for p in (0..4).filter(|&p| p != v) {
            walls.push(wall(p, normal.clone(), name));
        }
    }

    Ok(PackingFile {
        format: FORMAT_NAME.to_string(),
        version: FORMAT_VERSION,
        name: "tetrahedron-3d".to_string(),
        dimension: 3,
        periodic_box: None,
        contact_tolerance: None,
        particles,
        contacts,
        detect_contacts: None,
        walls,
        target: TargetSpec::WallLoad {
            wall: "floor".to_string(),
            total: 3.0,
        },
    })
}

/// Periodic fcc crystal of `n³` cubic cells, `N = 4 n³` equal spheres (radius 0.5, nearest
/// neighbours touch at distance 1, lattice constant `a = √2`), box `[n a, n a, n a]`, `z = 12`,
/// `6 N` contacts listed explicitly with their periodic `shift`.
///
/// Layout: in half-lattice units (`a/2 = 1/√2`) the sites are the integer points
/// `(X, Y, Z) ∈ [0, 2n)³` with `X + Y + Z` even, at position `(X + 1/2, Y + 1/2, Z + 1/2) a/2`.
/// Cell `(X/2, Y/2, Z/2)` holds 4 sites; site index `4 (cx n² + cy n + cz) + b` with basis
/// `b = 0, 1, 2, 3` for parities `(0,0,0), (1,1,0), (1,0,1), (0,1,1)`.
///
/// Contacts: for each sphere `i` in index order, six bonds to the neighbours at
/// `(a/2) × (1,1,0), (1,-1,0), (1,0,1), (1,0,-1), (0,1,1), (0,1,-1)`, in this order (contact
/// `6 i + b`), unlabelled; `shift` in `{-1, 0, 1}³` for bonds that wrap around.
///
/// Target: with `six_rows = false` the 3D pressure only, `Stress { pressure: p }` (one row
/// `trace σ / 3 = p`); with `six_rows = true` the full tensor `σ = p I`,
/// `Stress { tensor: [p, p, p, 0, 0, 0] }` (six rows). With all forces equal to `f`,
/// σ = 2√2 f I, so the uniform solution is `f = p / (2√2)`.
///
/// Errors: `n < 2` (smaller boxes repeat neighbour pairs), too many particles,
/// `pressure <= 0` or not finite.
pub fn fcc(n: usize, pressure: f64, six_rows: bool) -> Result<PackingFile> {
    if n < 2 {
        return Err(FneError::setting(
            "n",
            format!("needs at least 2 cells per side, found {n}"),
        ));
    }
    check_pressure(pressure)?;
    let count = check_particle_count(
        "n",
        n.checked_mul(n)
            .and_then(|x| x.checked_mul(n))
            .and_then(|x| x.checked_mul(4)),
    )?;
    let a = 2f64.sqrt();
    let half = 0.5 * a;
    let m = 2 * n; // sites per side in half-lattice units
    const BASIS: [[usize; 3]; 4] = [[0, 0, 0], [1, 1, 0], [1, 0, 1], [0, 1, 1]];
    const DIRS: [[i64; 3]; 6] = [
        [1, 1, 0],
        [1, -1, 0],
        [1, 0, 1],
        [1, 0, -1],
        [0, 1, 1],
        [0, 1, -1],
    ];
    let index_of = |x: [usize; 3]| -> usize {
        let b = match (x[0] % 2, x[1] % 2, x[2] % 2) {
            (0, 0, 0) => 0,
            (1, 1, 0) => 1,
            (1, 0, 1) => 2,
            _ => 3, // (0, 1, 1): the only other parity with an even coordinate sum
        };
        4 * ((x[0] / 2) * n * n + (x[1] / 2) * n + x[2] / 2) + b
    };

    let mut sites = Vec::with_capacity(count);
    for cx in 0..n {
        for cy in 0..n {
            for cz in 0..n {
                for b in BASIS {
                    sites.push([2 * cx + b[0], 2 * cy + b[1], 2 * cz + b[2]]);
                }
            }
        }
    }
    debug_assert!(sites.iter().enumerate().all(|(k, &s)| index_of(s) == k));

    let particles = sites
        .iter()
        .map(|s| particle(s.iter().map(|&x| (x as f64 + 0.5) * half).collect()))
        .collect();

    let mut contacts = Vec::with_capacity(6 * count);
    for (i, s) in sites.iter().enumerate() {
        for d in DIRS {
            let mut q = [0usize; 3];
            let mut shift = vec![0i64; 3];
            for ax in 0..3 {
                let v = s[ax] as i64 + d[ax];
                let w = v.rem_euclid(m as i64);
                shift[ax] = (v - w) / m as i64;
                q[ax] = w as usize;
            }
            contacts.push(contact(i, index_of(q), Some(shift), None));
        }
    }

    let target = if six_rows {
        TargetSpec::Stress {
            pressure: None,
            anisotropy: None,
            shear: None,
            angle_deg: None,
            tensor: Some(vec![pressure, pressure, pressure, 0.0, 0.0, 0.0]),
            volume: None,
        }
    } else {
        TargetSpec::Stress {
            pressure: Some(pressure),
            anisotropy: None,
            shear: None,
            angle_deg: None,
            tensor: None,
            volume: None,
        }
    };
    let side = n as f64 * a;
    Ok(PackingFile {
        format: FORMAT_NAME.to_string(),
        version: FORMAT_VERSION,
        name: format!("fcc-{n}"),
        dimension: 3,
        periodic_box: Some(vec![side, side, side]),
        contact_tolerance: None,
        particles,
        contacts,
        detect_contacts: None,
        walls: Vec::new(),
        target,
    })
}

/// The packings shipped in `geometries/`: file name and generated content (`jammed-256.json`
/// is [`crate::geometry::generate::jammed::jammed`] with its defaults: N = 256, bidisperse 1.4, φ_J + 0.01, seed 1).
pub fn shipped_geometries() -> Result<Vec<(&'static str, PackingFile)>> {
    Ok(vec![
        ("snooker-3.json", snooker(2)?),
        ("snooker-6.json", snooker(3)?),
        ("snooker-10.json", snooker(4)?),
        ("hexagonal-16x16.json", hexagonal(16, 16, 0.0, 1.0)?),
        ("tetrahedron-3d.json", tetrahedral_frame()?),
        ("fcc-2.json", fcc(2, 1.0, true)?),
        (
            "jammed-256.json",
            crate::geometry::generate::jammed::jammed(
                &crate::geometry::generate::jammed::JammedSettings::new(256),
            )?
            .file,
        ),
    ])
}

#[cfg(test)]
mod tests;
