//! Tick marks of an axis and their labels (Unicode superscripts, `m×10ⁿ`, minus signs).

use plotters::coord::types::RangedCoordf64;
use plotters::prelude::{IntoLogRange, LogCoord, Ranged};

use crate::plot::axis::{Axis, Scale};

/// The digits of `n` as Unicode superscripts (for exponents of 10).
fn superscript(n: i64) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

/// `m×10ⁿ` with `decimals` digits in the mantissa (or `10ⁿ` when m = 1).
fn sci(v: f64, decimals: usize) -> String {
    if v == 0.0 || !v.is_finite() {
        return if v == 0.0 { "0".into() } else { String::new() };
    }
    // Rust's own exponent formatting rounds correctly, also for subnormal numbers.
    let f = format!("{v:.decimals$e}");
    let (m, e) = f.split_once('e').unwrap_or((f.as_str(), "0"));
    let e: i64 = e.parse().unwrap_or(0);
    let unit = m
        .trim_start_matches('-')
        .trim_end_matches('0')
        .trim_end_matches('.')
        == "1";
    match (unit, m.starts_with('-')) {
        (true, false) => format!("10{}", superscript(e)),
        (true, true) => format!("−10{}", superscript(e)),
        _ => format!("{}×10{}", m.replace('-', "−"), superscript(e)),
    }
}

/// Formatter for a linear axis with the tick positions `ticks`: as many decimals as their
/// spacing needs, scientific notation for magnitudes ≥ 1e5 or < 1e-3.
fn linear_formatter(ticks: &[f64]) -> impl Fn(&f64) -> String {
    let step = ticks
        .windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(f64::INFINITY, f64::min);
    let step = if step.is_finite() && step > 0.0 {
        step
    } else {
        ticks
            .first()
            .map_or(1.0, |t| if *t == 0.0 { 1.0 } else { t.abs() })
    };
    let big = ticks.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    let use_sci = big >= 1e5 || (big > 0.0 && big < 1e-3);
    move |v: &f64| {
        let v = if v.abs() < 1e-9 * step { 0.0 } else { *v };
        if use_sci {
            let e = if v == 0.0 {
                0.0
            } else {
                v.abs().log10().floor()
            };
            let d = (e - step.log10().floor()).clamp(0.0, 6.0) as usize;
            sci(v, d)
        } else {
            let d = (-step.log10() - 1e-9).ceil().clamp(0.0, 10.0) as usize;
            format!("{v:.d$}").replace('-', "−")
        }
    }
}

/// Label of a tick on a log axis: `10ⁿ` at powers of ten, else a short decimal or `m×10ⁿ`.
fn log_label(v: &f64) -> String {
    let v = *v;
    if v.is_nan() || v <= 0.0 {
        return String::new();
    }
    let e = v.log10();
    if (e - e.round()).abs() < 1e-9 {
        return format!("10{}", superscript(e.round() as i64));
    }
    if (1e-3..1e4).contains(&v) {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        return s.to_string();
    }
    sci(v, 1)
}

/// How the tick labels of an axis are written.
pub(crate) enum AxisFormat {
    /// Linear axis with these tick positions (data coordinates).
    Linear(Vec<f64>),
    /// Log axis.
    Log,
}

impl AxisFormat {
    /// The format of `axis` with about `n` ticks.
    pub(crate) fn new(axis: &Axis, n: usize) -> Self {
        match axis.scale {
            Scale::Linear => AxisFormat::Linear(ticks(axis, n)),
            Scale::Log => AxisFormat::Log,
        }
    }

    /// The label function.
    pub(crate) fn label(&self) -> Box<dyn Fn(&f64) -> String> {
        match self {
            AxisFormat::Linear(t) => Box::new(linear_formatter(t)),
            AxisFormat::Log => Box::new(log_label),
        }
    }
}

/// Positions of about `n` ticks on `axis` (data coordinates), as plotters places them.
pub(crate) fn ticks(axis: &Axis, n: usize) -> Vec<f64> {
    match axis.scale {
        Scale::Linear => RangedCoordf64::from(axis.lo..axis.hi).key_points(n),
        Scale::Log => LogCoord::from((axis.lo..axis.hi).log_scale()).key_points(n),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels() {
        assert_eq!(log_label(&1e-3), "10⁻³");
        assert_eq!(log_label(&1.0), "10⁰");
        assert_eq!(log_label(&20.0), "20");
        let f = linear_formatter(&[0.0, 0.5, 1.0]);
        assert_eq!(f(&0.5), "0.5");
        assert_eq!(f(&1.0), "1.0");
        assert_eq!(f(&-1e-17), "0.0");
        let f = linear_formatter(&[0.0, 2e-5, 4e-5]);
        assert_eq!(f(&2e-5), "2×10⁻⁵");
        assert_eq!(sci(1e5, 0), "10⁵");
        assert_eq!(sci(5e-324, 0), "5×10⁻³²⁴");
        assert_eq!(sci(-2.5e7, 1), "−2.5×10⁷");
        assert_eq!(sci(9.99e3, 1), "10⁴");
    }
}
