//! A disordered packing whose contacts touch exactly: the bond-diluted periodic triangular
//! lattice.
//!
//! Construction ([`disordered`]): start from [`crate::geometry::generate::hexagonal`]`(n, n, 0, 1)`
//! (equal disks of radius 0.5, `3 n²` bonds at 0°, 60°, 120°), visit the bonds in a random
//! order (a Fisher–Yates shuffle driven by Xoshiro256++ seeded with `seed`, using only
//! `next_u64`, so the output is reproducible across platforms and rand versions) and remove a
//! bond when both of its disks keep
//! - at least 3 contacts, and
//! - contact directions that positively span the plane (no angular gap of 180° or more
//!   between consecutive directions — on the 60° grid: no gap larger than 120°),
//!
//! until `round(dilution · 3 n²)` bonds are removed or every bond has been visited (then the
//! requested dilution is not reachable with these rules: [`FneError::Setting`]). Positions
//! and radii are those of the lattice, so every remaining contact touches exactly; the
//! disorder is in the contact network only (there is no polydispersity).
//!
//! The remaining network has mean coordination `z = 6 (1 − dilution)`; the ensemble has
//! dimension `z n²/2 − (2 n² − 2) − (stress rows)`, so `dilution < 1/3` is required (z > 4).
//!
//! The removed bonds are exactly the lattice's forces pinned to zero, so the diluted
//! packing's repulsive polytope (at any stress) embeds into the lattice's: its biaxial
//! thresholds lie inside the lattice's, `[τ_min, τ_max]_diluted ⊆ [τ_min, τ_max]_lattice`.
//!
//! Target: `Stress { pressure: 1, anisotropy: 0, shear: 0, angle_deg: 0 }`.

use crate::error::{FneError, Result};
use crate::geometry::generate::hexagonal;
use crate::geometry::{PackingFile, TargetSpec};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Direction index (0..6, in units of 60°) of bond label `b` (0: 0°, 1: 60°, 2: 120°) seen
/// from its first disk; the second disk sees the opposite direction (index + 3).
fn bond_direction(label: Option<&str>) -> Result<usize> {
    match label {
        Some("bond0") => Ok(0),
        Some("bond60") => Ok(1),
        Some("bond120") => Ok(2),
        other => Err(FneError::Numerical {
            stage: "dilution".into(),
            detail: format!("unexpected bond label {other:?}"),
        }),
    }
}

/// Whether the set of 60° directions `mask` (bit d = direction 60° d) positively spans the
/// plane: at least 3 directions and no gap of more than two steps (120°) between
/// consecutive ones.
fn spans(mask: u8) -> bool {
    if mask.count_ones() < 3 {
        return false;
    }
    let dirs: Vec<usize> = (0..6).filter(|d| mask & (1 << d) != 0).collect();
    (0..dirs.len()).all(|k| {
        let a = dirs[k];
        let b = dirs[(k + 1) % dirs.len()];
        let gap = (b + 6 - a) % 6;
        let gap = if gap == 0 { 6 } else { gap };
        gap <= 2
    })
}

/// Bond-diluted periodic triangular lattice of `n × n` equal disks (see the module docs):
/// `n` even and at least 4, `0 <= dilution < 1/3` the fraction of the `3 n²` bonds removed.
///
/// Contact order: the surviving bonds in the lattice's order (disk `i`, then 0°, 60°, 120°),
/// labels `"bond0"`, `"bond60"`, `"bond120"` kept. Name `diluted-{n}x{n}-s{seed}-d{dilution}`.
pub fn disordered(n: usize, seed: u64, dilution: f64) -> Result<PackingFile> {
    if !(dilution.is_finite() && (0.0..1.0 / 3.0).contains(&dilution)) {
        return Err(FneError::setting(
            "dilution",
            format!(
                "must be in [0, 1/3) so that the mean coordination stays above 4, found {dilution}"
            ),
        ));
    }
    let mut file = hexagonal(n, n, 0.0, 1.0)?;
    let m = file.contacts.len();
    let target = (dilution * m as f64).round() as usize;
    let mut masks = vec![0u8; file.particles.len()];
    let mut dirs = Vec::with_capacity(m);
    for c in &file.contacts {
        let d = bond_direction(c.label.as_deref())?;
        masks[c.i] |= 1 << d;
        masks[c.j] |= 1 << (d + 3);
        dirs.push(d);
    }
    let mut order: Vec<usize> = (0..m).collect();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for k in (1..m).rev() {
        let r = (rng.next_u64() % (k as u64 + 1)) as usize;
        order.swap(k, r);
    }
    let mut removed = vec![false; m];
    let mut n_removed = 0;
    for &b in &order {
        if n_removed == target {
            break;
        }
        let c = &file.contacts[b];
        let d = dirs[b];
        let (mi, mj) = (masks[c.i] & !(1 << d), masks[c.j] & !(1 << (d + 3)));
        if spans(mi) && spans(mj) {
            masks[c.i] = mi;
            masks[c.j] = mj;
            removed[b] = true;
            n_removed += 1;
        }
    }
    if n_removed < target {
        return Err(FneError::setting(
            "dilution",
            format!("only {n_removed} of the requested {target} bonds could be removed keeping every disk's contacts positively spanning"),
        ));
    }
    let contacts = std::mem::take(&mut file.contacts);
    file.contacts = contacts
        .into_iter()
        .zip(&removed)
        .filter(|(_, &r)| !r)
        .map(|(c, _)| c)
        .collect();
    file.name = format!("diluted-{n}x{n}-s{seed}-d{dilution}");
    file.target = TargetSpec::isotropic(1.0);
    Ok(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spanning_rule() {
        assert!(spans(0b111111));
        assert!(spans(0b010101)); // 0°, 120°, 240°
        assert!(!spans(0b000111)); // 0°, 60°, 120°: a 240° gap
        assert!(!spans(0b001011)); // 0°, 60°, 180°: a 180° gap
        assert!(!spans(0b001001));
    }

    #[test]
    fn dilution_is_reproducible_and_local_rules_hold() {
        let a = disordered(8, 3, 0.2).unwrap();
        let b = disordered(8, 3, 0.2).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.contacts.len(), 3 * 64 - (0.2f64 * 192.0).round() as usize);
        let mut masks = [0u8; 64];
        for c in &a.contacts {
            let d = bond_direction(c.label.as_deref()).unwrap();
            masks[c.i] |= 1 << d;
            masks[c.j] |= 1 << (d + 3);
        }
        assert!(masks.iter().all(|&m| spans(m)));
        assert_ne!(a.contacts, disordered(8, 4, 0.2).unwrap().contacts);
    }

    #[test]
    fn bad_dilution_is_rejected() {
        assert!(disordered(8, 1, 0.34).is_err());
        assert!(disordered(8, 1, f64::NAN).is_err());
    }
}
