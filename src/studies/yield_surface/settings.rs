//! Settings of the yield surface and the loading-angle grid.

use crate::error::{FneError, Result};
use serde::Serialize;

/// Default [`YieldSettings::lp_tolerance`].
pub const DEFAULT_LP_TOLERANCE: f64 = 1e-12;
/// Loosest tolerance a support LP that is not `Solved` at [`YieldSettings::lp_tolerance`]
/// is repeated at (the threshold LPs' tolerance).
pub const RETRY_LP_TOLERANCE: f64 = 1e-10;
/// Default [`YieldSettings::rank_rtol`].
pub const DEFAULT_RANK_RTOL: f64 = 1e-10;
/// Default [`YieldSettings::edge_tol`].
pub const DEFAULT_EDGE_TOL: f64 = 1e-11;
/// Default [`YieldSettings::initial_directions`].
pub const DEFAULT_INITIAL_DIRECTIONS: usize = 8;
/// Default [`YieldSettings::max_lps`].
pub const DEFAULT_MAX_LPS: usize = 5000;
/// Default [`YieldSettings::min_gap_deg`].
pub const DEFAULT_MIN_GAP_DEG: f64 = 1e-6;

/// Settings of [`yield_surface`].
#[derive(Debug, Clone, Copy, Serialize)]
pub struct YieldSettings {
    /// Gap and feasibility tolerance of each support LP (clarabel), in (0, 1e-3]. Default
    /// [`DEFAULT_LP_TOLERANCE`].
    pub lp_tolerance: f64,
    /// Relative rank tolerance for choosing independent equality rows, in (0, 1). Default
    /// [`DEFAULT_RANK_RTOL`].
    pub rank_rtol: f64,
    /// A segment between two support points is an edge of the polygon when the support LP
    /// along its normal finds no point farther than this beyond it (dimensionless, units of
    /// X, Y), in (0, 1e-3]. Default [`DEFAULT_EDGE_TOL`].
    pub edge_tol: f64,
    /// Number of equally spaced support normals the recursion starts from, in [3, 3600].
    /// Default [`DEFAULT_INITIAL_DIRECTIONS`].
    pub initial_directions: usize,
    /// At most this many support LPs; more is [`FneError::Numerical`] (> 0). Default
    /// [`DEFAULT_MAX_LPS`].
    pub max_lps: usize,
    /// Stop splitting a segment whose two normals are closer than this, in degrees, in
    /// (0, 1). Default [`DEFAULT_MIN_GAP_DEG`].
    pub min_gap_deg: f64,
}

impl Default for YieldSettings {
    fn default() -> Self {
        YieldSettings {
            lp_tolerance: DEFAULT_LP_TOLERANCE,
            rank_rtol: DEFAULT_RANK_RTOL,
            edge_tol: DEFAULT_EDGE_TOL,
            initial_directions: DEFAULT_INITIAL_DIRECTIONS,
            max_lps: DEFAULT_MAX_LPS,
            min_gap_deg: DEFAULT_MIN_GAP_DEG,
        }
    }
}

impl YieldSettings {
    /// [`FneError::Setting`] naming the first field out of its range (see the field docs).
    pub fn validate(&self) -> Result<()> {
        let in_range = |x: f64, lo: f64, hi: f64| x.is_finite() && x > lo && x <= hi;
        if !in_range(self.lp_tolerance, 0.0, 1e-3) {
            return Err(FneError::setting(
                "lp_tolerance",
                format!("must be in (0, 1e-3], found {}", self.lp_tolerance),
            ));
        }
        if !(self.rank_rtol > 0.0 && self.rank_rtol < 1.0) {
            return Err(FneError::setting(
                "rank_rtol",
                format!("must be in (0, 1), found {}", self.rank_rtol),
            ));
        }
        if !in_range(self.edge_tol, 0.0, 1e-3) {
            return Err(FneError::setting(
                "edge_tol",
                format!("must be in (0, 1e-3], found {}", self.edge_tol),
            ));
        }
        if !(3..=3600).contains(&self.initial_directions) {
            return Err(FneError::setting(
                "initial_directions",
                format!("must be in [3, 3600], found {}", self.initial_directions),
            ));
        }
        if self.max_lps == 0 {
            return Err(FneError::setting("max_lps", "must be > 0"));
        }
        if !(self.min_gap_deg > 0.0 && self.min_gap_deg < 1.0) {
            return Err(FneError::setting(
                "min_gap_deg",
                format!("must be in (0, 1), found {}", self.min_gap_deg),
            ));
        }
        Ok(())
    }
}

/// Loading angles `from, from + step, …, to` in degrees (`to` included when it is on the
/// grid, to 1e-9 steps).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct AngleRange {
    /// First angle, degrees.
    pub from: f64,
    /// Last angle (inclusive), degrees, ≥ `from`.
    pub to: f64,
    /// Spacing, degrees, > 0.
    pub step: f64,
}

impl AngleRange {
    /// Parse `FROM:TO:STEP` (or `FROM:TO`, step 1, or one angle `A`). Errors name `--angles`.
    pub fn parse(s: &str) -> Result<AngleRange> {
        let bad = |why: String| FneError::setting("--angles", format!("{s:?}: {why}"));
        let parts: Vec<&str> = s.split(':').collect();
        let num = |t: &str| -> Result<f64> {
            t.trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("{t:?} is not a number")))
        };
        let r = match parts.as_slice() {
            [a] => AngleRange {
                from: num(a)?,
                to: num(a)?,
                step: 1.0,
            },
            [a, b] => AngleRange {
                from: num(a)?,
                to: num(b)?,
                step: 1.0,
            },
            [a, b, c] => AngleRange {
                from: num(a)?,
                to: num(b)?,
                step: num(c)?,
            },
            _ => return Err(bad("expected FROM:TO:STEP".into())),
        };
        r.validate()?;
        Ok(r)
    }

    /// Refuse non-finite values, `to < from` (an empty range), `step <= 0` and more than
    /// 10⁶ angles.
    pub fn validate(&self) -> Result<()> {
        let s = format!("{}:{}:{}", self.from, self.to, self.step);
        if !(self.from.is_finite() && self.to.is_finite() && self.step.is_finite()) {
            return Err(FneError::setting(
                "--angles",
                format!("{s}: the angles must be finite"),
            ));
        }
        if self.to < self.from {
            return Err(FneError::setting(
                "--angles",
                format!("{s}: the range is empty (TO < FROM)"),
            ));
        }
        if self.step <= 0.0 {
            return Err(FneError::setting(
                "--angles",
                format!("{s}: the step must be > 0"),
            ));
        }
        if (self.to - self.from) / self.step > 1e6 {
            return Err(FneError::setting(
                "--angles",
                format!("{s}: more than 10^6 angles"),
            ));
        }
        Ok(())
    }

    /// The angles, in degrees.
    pub fn angles(&self) -> Vec<f64> {
        let n = ((self.to - self.from) / self.step + 1e-9).floor() as usize;
        (0..=n).map(|k| self.from + k as f64 * self.step).collect()
    }
}
