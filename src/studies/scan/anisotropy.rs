//! The anisotropy tau as a linear function of the forces of a 2D packing at fixed pressure.

use crate::constraints::{ForceNetwork, Inequality, StressComponent, StressRows};
use crate::error::{FneError, Result};
use crate::geometry::{Packing, TargetSpec};
use crate::lp::interior::{self, InteriorSettings};

/// The anisotropy as a linear function of the forces at fixed pressure.
#[derive(Debug, Clone)]
pub struct Anisotropy {
    /// The constraint system with every stress row but the anisotropy row.
    pub free: ForceNetwork,
    /// `tau(f) = sum coeffs_i f_i`: (force index, coefficient in 1 / force units) pairs.
    pub coeffs: Vec<(usize, f64)>,
    /// The fixed pressure p = (sxx + syy)/2 of the target, in stress units.
    pub pressure: f64,
}

impl Anisotropy {
    /// Build from a 2D packing with a stress target (its pressure, shear and angle are kept;
    /// its anisotropy, if any, is dropped).
    pub fn of(packing: &Packing) -> Result<Anisotropy> {
        let TargetSpec::Stress {
            pressure,
            angle_deg,
            volume,
            ..
        } = &packing.target
        else {
            return Err(FneError::setting(
                "target",
                "a biaxial scan needs a stress target (pressure, anisotropy, shear)",
            ));
        };
        if packing.dimension != 2 {
            return Err(FneError::setting(
                "dimension",
                "biaxial scans are implemented for 2D packings",
            ));
        }
        let p = pressure.ok_or_else(|| {
            FneError::setting("target.pressure", "a scan needs the pressure fixed")
        })?;
        let mut net = ForceNetwork::from_packing(packing)?;
        let name = StressComponent::Anisotropy.name();
        if let Some(r) = net.scale_names.iter().position(|n| *n == name) {
            let mut scale = crate::constraints::SparseRows::new(net.n_forces());
            for k in 0..net.scale.n_rows() {
                if k != r {
                    let (c, v) = net.scale.row(k);
                    scale.push_row(c.iter().cloned().zip(v.iter().cloned()).collect());
                }
            }
            net.scale = scale;
            net.scale_names.remove(r);
            net.scale_rhs.remove(r);
        }
        let v = volume
            .or(packing.box_volume())
            .ok_or_else(|| FneError::setting("target.volume", "missing"))?;
        let rows = StressRows::new(2, v, angle_deg.unwrap_or(0.0));
        let coeffs = rows
            .coefficients(StressComponent::Anisotropy, packing)
            .into_iter()
            .map(|(i, c)| (i, c / p))
            .collect();
        Ok(Anisotropy {
            free: net,
            coeffs,
            pressure: p,
        })
    }

    /// tau(f), dimensionless; `f` holds the forces of [`Anisotropy::free`].
    pub fn eval(&self, f: &[f64]) -> f64 {
        self.coeffs.iter().map(|&(i, c)| c * f[i]).sum()
    }

    /// The ensemble at fixed tau: the free network with the anisotropy row `tau(f) = tau`.
    pub fn at(&self, tau: f64) -> ForceNetwork {
        let mut net = self.free.clone();
        net.scale.push_row(self.coeffs.clone());
        net.scale_names.push("anisotropy".into());
        net.scale_rhs.push(tau);
        net.name = format!("{} at tau = {tau}", self.free.name);
        net
    }

    /// The free polytope restricted to lo <= tau <= hi (two inequality rows): one umbrella
    /// window.
    pub fn window(&self, lo: f64, hi: f64) -> ForceNetwork {
        let mut net = self.free.clone();
        net.inequalities.push(Inequality {
            name: "tau <= hi".into(),
            coeffs: self.coeffs.clone(),
            upper: hi,
        });
        net.inequalities.push(Inequality {
            name: "tau >= lo".into(),
            coeffs: self.coeffs.iter().map(|&(i, c)| (i, -c)).collect(),
            upper: -lo,
        });
        net
    }

    /// The exact range [tau_min, tau_max] over which repulsive networks exist (two LPs with
    /// the default [`InteriorSettings`]).
    pub fn range(&self) -> Result<(f64, f64)> {
        let s = InteriorSettings::default();
        let hi = interior::maximise(&self.free, &self.coeffs, &s)?;
        let neg: Vec<(usize, f64)> = self.coeffs.iter().map(|&(i, c)| (i, -c)).collect();
        let lo = interior::maximise(&self.free, &neg, &s)?;
        Ok((self.eval(&lo.x), self.eval(&hi.x)))
    }
}
