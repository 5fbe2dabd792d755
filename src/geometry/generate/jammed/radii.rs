//! Distributions of the disk radii of a jammed packing, and the platform-independent uniform
//! numbers they (and the initial positions) are drawn from.

use crate::error::{FneError, Result};
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::fmt;

/// Radius of the small disks (bidisperse) or mean radius (continuous laws), in the packing's
/// length unit (the small diameter is 1).
pub const BASE_RADIUS: f64 = 0.5;
/// Size ratio of `bidisperse` without a ratio (the usual glass former).
pub const DEFAULT_BIDISPERSE_RATIO: f64 = 1.4;

/// Distribution of the disk radii.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RadiusLaw {
    /// 50:50 mixture: the first `N/2` disks radius 0.5, the others `0.5 · ratio`.
    Bidisperse {
        /// Large over small radius, in [1, 10].
        ratio: f64,
    },
    /// Uniform with mean 0.5 and standard deviation `0.5 · polydispersity`.
    Uniform {
        /// Standard deviation / mean of the radii, in (0, 1/√3) (radii stay positive).
        polydispersity: f64,
    },
    /// Log-normal with mean 0.5 and standard deviation `0.5 · polydispersity`.
    LogNormal {
        /// Standard deviation / mean of the radii, in (0, 1].
        polydispersity: f64,
    },
}

impl RadiusLaw {
    /// The glass-former default: bidisperse 50:50 with size ratio
    /// [`DEFAULT_BIDISPERSE_RATIO`] (1.4).
    pub const DEFAULT: RadiusLaw = RadiusLaw::Bidisperse {
        ratio: DEFAULT_BIDISPERSE_RATIO,
    };

    /// Parse `bidisperse`, `bidisperse:RATIO`, `uniform:POLYDISPERSITY` or
    /// `lognormal:POLYDISPERSITY` (polydispersity = standard deviation / mean of the radii).
    pub fn parse(s: &str) -> Result<RadiusLaw> {
        let bad = |problem: String| FneError::setting("radii", problem);
        let (kind, value) = match s.split_once(':') {
            Some((k, v)) => (k.trim(), Some(v.trim())),
            None => (s.trim(), None),
        };
        let number = |v: Option<&str>| -> Result<f64> {
            let v = v.ok_or_else(|| {
                bad(format!(
                    "'{kind}' needs a polydispersity, e.g. '{kind}:0.2' (std/mean of the radii)"
                ))
            })?;
            v.parse::<f64>()
                .map_err(|_| bad(format!("'{v}' in '{s}' is not a number")))
        };
        let law = match kind {
            "bidisperse" => RadiusLaw::Bidisperse {
                ratio: match value {
                    None => DEFAULT_BIDISPERSE_RATIO,
                    Some(_) => number(value)?,
                },
            },
            "uniform" => RadiusLaw::Uniform {
                polydispersity: number(value)?,
            },
            "lognormal" => RadiusLaw::LogNormal {
                polydispersity: number(value)?,
            },
            _ => {
                return Err(bad(format!(
                    "unknown law '{s}': use bidisperse, bidisperse:RATIO, uniform:P or lognormal:P"
                )))
            }
        };
        law.validate()?;
        Ok(law)
    }

    /// Reject parameters outside the documented ranges (`FneError::Setting` named `radii`).
    pub fn validate(&self) -> Result<()> {
        let bad = |problem: String| Err(FneError::setting("radii", problem));
        match *self {
            RadiusLaw::Bidisperse { ratio } if !(ratio.is_finite() && (1.0..=10.0).contains(&ratio)) => {
                bad(format!("the bidisperse size ratio must be in [1, 10], found {ratio}"))
            }
            RadiusLaw::Uniform { polydispersity: p }
                if !(p.is_finite() && p > 0.0 && p < 1.0 / 3f64.sqrt()) =>
            {
                bad(format!(
                    "the uniform polydispersity must be in (0, 1/√3 ≈ 0.577) so that radii stay positive, found {p}"
                ))
            }
            RadiusLaw::LogNormal { polydispersity: p } if !(p.is_finite() && p > 0.0 && p <= 1.0) => {
                bad(format!("the log-normal polydispersity must be in (0, 1], found {p}"))
            }
            _ => Ok(()),
        }
    }

    /// Whether the law has two species (contacts are then labelled by species pair).
    pub fn is_bidisperse(&self) -> bool {
        matches!(self, RadiusLaw::Bidisperse { .. })
    }

    /// The `N` radii; the continuous laws draw from `rng` (one or two `next_u64` per disk).
    pub(super) fn radii(&self, n: usize, rng: &mut Xoshiro256PlusPlus) -> Vec<f64> {
        match *self {
            RadiusLaw::Bidisperse { ratio } => (0..n)
                .map(|k| {
                    if k < n / 2 {
                        BASE_RADIUS
                    } else {
                        BASE_RADIUS * ratio
                    }
                })
                .collect(),
            RadiusLaw::Uniform { polydispersity } => {
                let w = 3f64.sqrt() * polydispersity;
                (0..n)
                    .map(|_| BASE_RADIUS * (1.0 + w * (2.0 * unit(rng) - 1.0)))
                    .collect()
            }
            RadiusLaw::LogNormal { polydispersity } => {
                let s2 = (1.0 + polydispersity * polydispersity).ln();
                let s = s2.sqrt();
                (0..n)
                    .map(|_| {
                        // Box–Muller; u1 in (0, 1].
                        let u1 = 1.0 - unit(rng);
                        let u2 = unit(rng);
                        let g = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                        BASE_RADIUS * (s * g - 0.5 * s2).exp()
                    })
                    .collect()
            }
        }
    }
}

impl fmt::Display for RadiusLaw {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RadiusLaw::Bidisperse { ratio } => write!(f, "bidisperse:{ratio}"),
            RadiusLaw::Uniform { polydispersity } => write!(f, "uniform:{polydispersity}"),
            RadiusLaw::LogNormal { polydispersity } => write!(f, "lognormal:{polydispersity}"),
        }
    }
}

/// Uniform in [0, 1) from the top 53 bits of one `next_u64` (exact, platform independent).
pub(super) fn unit(rng: &mut Xoshiro256PlusPlus) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}
