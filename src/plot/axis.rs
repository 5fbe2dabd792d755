//! Axes of a chart: the scale, which values can be drawn, and the range, checked when given
//! and chosen from the data otherwise. Ranges are worked out in "transformed" coordinates:
//! t = v on a linear axis, t = log10 v on a logarithmic one.

use crate::plot::draw_error::DrawError;

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear; every finite value is drawn.
    #[default]
    Linear,
    /// Base-10 logarithmic; values ≤ 0 are not drawn.
    Log,
}

/// The range `lo..hi` (data coordinates, lo < hi, both > 0 on a log axis) of one axis.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Axis {
    /// Scale of the axis.
    pub(crate) scale: Scale,
    /// Lower end, in data coordinates.
    pub(crate) lo: f64,
    /// Upper end, in data coordinates.
    pub(crate) hi: f64,
}

/// Whether `v` can be drawn on an axis of `scale` (finite, and > 0 on a log axis).
pub(crate) fn drawable(scale: Scale, v: f64) -> bool {
    v.is_finite() && (scale == Scale::Linear || v > 0.0)
}

/// Data value -> transformed coordinate.
pub(crate) fn fwd(scale: Scale, v: f64) -> f64 {
    match scale {
        Scale::Linear => v,
        Scale::Log => v.log10(),
    }
}

/// Transformed coordinate -> data value.
pub(crate) fn inv(scale: Scale, t: f64) -> f64 {
    match scale {
        Scale::Linear => t,
        Scale::Log => 10f64.powf(t),
    }
}

impl Axis {
    /// Lower end in transformed coordinates.
    pub(crate) fn t_lo(&self) -> f64 {
        fwd(self.scale, self.lo)
    }

    /// Upper end in transformed coordinates.
    pub(crate) fn t_hi(&self) -> f64 {
        fwd(self.scale, self.hi)
    }

    /// Whether `v` is drawable and inside the range (up to 1e-9 of its span).
    pub(crate) fn contains(&self, v: f64) -> bool {
        if !drawable(self.scale, v) {
            return false;
        }
        let (a, b) = (self.t_lo(), self.t_hi());
        let tol = 1e-9 * (b - a);
        let t = fwd(self.scale, v);
        t >= a - tol && t <= b + tol
    }
}

/// Checks an explicit range `(lo, hi)` of the axis `name` ("x" or "y"): finite, lo < hi,
/// positive on a log axis, wide enough for tick marks and at most 300 decades.
pub(crate) fn check_range(
    name: &'static str,
    scale: Scale,
    lo: f64,
    hi: f64,
) -> Result<(), DrawError> {
    let refuse = |problem: &'static str| {
        Err(DrawError::Range {
            axis: name,
            lo,
            hi,
            problem,
        })
    };
    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
        return refuse("must be finite with min < max");
    }
    if scale == Scale::Log && lo <= 0.0 {
        return refuse("must be positive on a log axis");
    }
    // Narrower ranges cannot get tick marks in f64 (and make plotters loop forever).
    let narrow = match scale {
        Scale::Linear => hi - lo < 1e-9 * lo.abs().max(hi.abs()),
        Scale::Log => hi / lo < 1.0 + 1e-9,
    };
    if narrow {
        return refuse("is too narrow for its magnitude");
    }
    // plotters' log ticks need max/min to be finite.
    if scale == Scale::Log && hi / lo > 1e300 {
        return refuse("spans more than 300 decades");
    }
    Ok(())
}

/// Checks an explicit range, or picks one from the drawable `values` (see [`automatic_range`]).
pub(crate) fn choose_range(
    name: &'static str,
    scale: Scale,
    explicit: Option<(f64, f64)>,
    values: &[f64],
) -> Result<Axis, DrawError> {
    match explicit {
        Some((lo, hi)) => {
            check_range(name, scale, lo, hi)?;
            Ok(Axis { scale, lo, hi })
        }
        None => Ok(automatic_range(scale, values)),
    }
}

/// The range of the drawable `values`: 5% padding in transformed space; a log axis spanning
/// less than two decade marks is widened to whole decades so that it gets labelled ticks;
/// nothing drawable gives [0, 1] (linear) or [1, 10] (log).
fn automatic_range(scale: Scale, values: &[f64]) -> Axis {
    let mut tmin = f64::INFINITY;
    let mut tmax = f64::NEG_INFINITY;
    for &v in values {
        if drawable(scale, v) {
            let t = fwd(scale, v);
            if t.is_finite() {
                tmin = tmin.min(t);
                tmax = tmax.max(t);
            }
        }
    }
    let (mut a, mut b) = if tmin > tmax {
        // Nothing drawable: an empty, but valid, axis.
        (0.0, 1.0) // [0, 1] or [1, 10]
    } else if scale == Scale::Linear && tmax - tmin < 1e-9 * tmin.abs().max(tmax.abs()) {
        // (Nearly) a single value: a range of ±10% around it (±1 around 0).
        let c = 0.5 * (tmin + tmax);
        let pad = if c == 0.0 { 1.0 } else { 0.1 * c.abs() };
        (c - pad, c + pad)
    } else if tmin == tmax {
        (tmin - 0.5, tmax + 0.5) // log axis
    } else {
        let pad = 0.05 * (tmax - tmin);
        (tmin - pad, tmax + pad)
    };
    if scale == Scale::Log {
        // Keep within the range of f64 and give at least two labelled decades.
        // (plotters' log ticks need max/min finite: keep the upper 300 decades at most.)
        b = b.clamp(-299.0, 300.0);
        a = a.clamp((b - 300.0).max(-300.0), b - 1e-6);
        if b.floor() - a.ceil() < 1.0 {
            a = a.floor();
            b = b.ceil();
            if b - a < 1.0 {
                b = a + 1.0;
            }
        }
    } else if !(b - a > 0.0 && (b - a).is_finite()) {
        // Overflowing or degenerate spans (e.g. values near ±f64::MAX).
        a = a.max(-f64::MAX / 4.0);
        b = b.min(f64::MAX / 4.0);
        if b <= a || b.is_nan() {
            b = a + 1.0;
        }
    }
    Axis {
        scale,
        lo: inv(scale, a),
        hi: inv(scale, b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explicit_ranges_are_checked() {
        assert!(check_range("x", Scale::Linear, 0.0, 1.0).is_ok());
        assert!(check_range("x", Scale::Log, 0.0, 1.0).is_err());
        assert!(check_range("x", Scale::Linear, 2.0, 1.0).is_err());
        assert!(check_range("x", Scale::Linear, 1.0, 1.0 + 1e-15).is_err());
        let e = check_range("y", Scale::Log, 1e-200, 1e200).unwrap_err();
        assert!(e.to_string().starts_with("y range (0.0000"), "{e}");
        assert!(
            e.to_string().ends_with(") spans more than 300 decades"),
            "{e}"
        );
    }

    #[test]
    fn automatic_ranges() {
        let a = choose_range("x", Scale::Linear, None, &[f64::NAN]).unwrap();
        assert_eq!((a.lo, a.hi), (0.0, 1.0));
        let a = choose_range("x", Scale::Log, None, &[2.0, 3.0]).unwrap();
        assert_eq!((a.lo, a.hi), (1.0, 10.0));
        assert!(a.contains(2.0) && !a.contains(-1.0) && !a.contains(11.0));
    }
}
