//! Settings of the jammed generator, with their defaults and ranges.

use super::radii::RadiusLaw;
use crate::error::{FneError, Result};
use crate::geometry::MAX_PARTICLES;

/// Fewest disks [`super::jammed`] accepts.
pub const MIN_DISKS: usize = 16;
/// Compression above the jamming point of [`Density::DEFAULT`].
pub const DEFAULT_DPHI: f64 = 0.01;
/// Largest compression above the jamming point (exclusive).
pub const MAX_DPHI: f64 = 0.15;
/// Seed of [`JammedSettings::new`].
pub const DEFAULT_SEED: u64 = 1;
/// Final FIRE tolerance of [`JammedSettings::new`] (relative to the mean contact force).
pub const DEFAULT_FORCE_TOL: f64 = 1e-12;
/// Largest final FIRE tolerance (exclusive): the jamming bisection already stops at 1e-3.
pub const MAX_FORCE_TOL: f64 = 1e-3;
/// FIRE steps per minimisation of [`JammedSettings::new`].
pub const DEFAULT_MAX_STEPS: usize = 2_000_000;
/// Dimension of [`JammedSettings::new`] (disks).
pub const DEFAULT_DIM: usize = 2;

/// How the packing fraction is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Density {
    /// Quench once at this packing fraction (area of the disks / box area; in 3D volume of
    /// the spheres / box volume), in (0, 1).
    Phi(f64),
    /// Find this configuration's jamming point φ_J, then compress to φ_J + dphi,
    /// dphi in (0, [`MAX_DPHI`]).
    AboveJamming(f64),
}

impl Density {
    /// φ_J + [`DEFAULT_DPHI`].
    pub const DEFAULT: Density = Density::AboveJamming(DEFAULT_DPHI);

    /// Reject a packing fraction outside (0, 1) (`FneError::Setting` named `phi`) or a
    /// compression outside (0, [`MAX_DPHI`]) (named `dphi`).
    pub fn validate(&self) -> Result<()> {
        match *self {
            Density::Phi(phi) if !(phi.is_finite() && phi > 0.0 && phi < 1.0) => Err(
                FneError::setting("phi", format!("must be in (0, 1), found {phi}")),
            ),
            Density::AboveJamming(d) if !(d.is_finite() && d > 0.0 && d < MAX_DPHI) => Err(
                FneError::setting("dphi", format!("must be in (0, {MAX_DPHI}), found {d}")),
            ),
            _ => Ok(()),
        }
    }

    /// Name of the setting that chose the density (`phi` or `dphi`), for error messages.
    pub fn setting_name(&self) -> &'static str {
        match self {
            Density::Phi(_) => "phi",
            Density::AboveJamming(_) => "dphi",
        }
    }
}

/// Which stress target the file gets (all with pressure 1, stress axes = box axes). In 3D
/// the anisotropic targets are the full tensor `[xx, yy, zz, xy, xz, yz]` (six rows).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum StressChoice {
    /// Pressure 1 with the anisotropy and shear of the soft forces (3D: the soft forces'
    /// tensor scaled to trace 3): the soft forces (rescaled) satisfy every row, so the
    /// ensemble is never empty.
    Measured,
    /// Pressure 1 only (one row, anisotropy and shear free).
    Pressure,
    /// Pressure 1, anisotropy 0, shear 0 (the hexagonal generator's target; 3D: the tensor
    /// `[1, 1, 1, 0, 0, 0]`, the six-row fcc target); the soft forces
    /// miss it by their O(N^-1/2) anisotropy, so the ensemble may be empty for small N.
    Isotropic,
}

impl StressChoice {
    /// Number of stress rows of the target in dimension `dim`: 1 for `Pressure`, else 3
    /// (2D) or 6 (3D).
    pub fn n_rows(&self, dim: usize) -> usize {
        match self {
            StressChoice::Pressure => 1,
            _ => dim * (dim + 1) / 2,
        }
    }
}

/// Settings of [`super::jammed`].
#[derive(Debug, Clone, PartialEq)]
pub struct JammedSettings {
    /// Number of disks (spheres in 3D) N, [`MIN_DISKS`] to [`MAX_PARTICLES`].
    pub n: usize,
    /// Dimension: 2 (disks in a square box) or 3 (spheres in a cubic box); default
    /// [`DEFAULT_DIM`].
    pub dim: usize,
    /// Distribution of the radii (default [`RadiusLaw::DEFAULT`]).
    pub radii: RadiusLaw,
    /// Packing fraction, fixed or relative to jamming (default [`Density::DEFAULT`]).
    pub density: Density,
    /// Seed of the Xoshiro256++ stream of radii and positions (default [`DEFAULT_SEED`]).
    pub seed: u64,
    /// Stress target of the file (default [`StressChoice::Measured`]).
    pub stress: StressChoice,
    /// Final FIRE tolerance: largest net force on a disk ≤ `force_tol` × mean contact force
    /// (or a floor of a few rounding units of the positions, whichever is larger); in
    /// (0, [`MAX_FORCE_TOL`]), default [`DEFAULT_FORCE_TOL`].
    pub force_tol: f64,
    /// FIRE steps allowed per minimisation, at least 1 (default [`DEFAULT_MAX_STEPS`]).
    pub max_steps: usize,
}

impl JammedSettings {
    /// `n` disks with the defaults: 2D, bidisperse 1.4, φ_J + 0.01, measured stress, seed 1.
    pub fn new(n: usize) -> Self {
        JammedSettings {
            n,
            dim: DEFAULT_DIM,
            radii: RadiusLaw::DEFAULT,
            density: Density::DEFAULT,
            seed: DEFAULT_SEED,
            stress: StressChoice::Measured,
            force_tol: DEFAULT_FORCE_TOL,
            max_steps: DEFAULT_MAX_STEPS,
        }
    }

    /// Reject settings outside their documented ranges (`FneError::Setting` naming the
    /// field: `dim`, `n`, `radii`, `phi`, `dphi`, `force_tol` or `max_steps`).
    pub fn validate(&self) -> Result<()> {
        if !(self.dim == 2 || self.dim == 3) {
            return Err(FneError::setting(
                "dim",
                format!("must be 2 (disks) or 3 (spheres), found {}", self.dim),
            ));
        }
        if self.n < MIN_DISKS || self.n > MAX_PARTICLES {
            return Err(FneError::setting(
                "n",
                format!(
                    "needs {MIN_DISKS} to {MAX_PARTICLES} disks, found {}",
                    self.n
                ),
            ));
        }
        self.radii.validate()?;
        self.density.validate()?;
        if !(self.force_tol.is_finite() && self.force_tol > 0.0 && self.force_tol < MAX_FORCE_TOL) {
            return Err(FneError::setting(
                "force_tol",
                format!(
                    "must be in (0, {MAX_FORCE_TOL:e}), found {}",
                    self.force_tol
                ),
            ));
        }
        if self.max_steps == 0 {
            return Err(FneError::setting(
                "max_steps",
                "needs at least 1 FIRE step per minimisation, found 0",
            ));
        }
        Ok(())
    }
}
