//! Data series of a chart and their geometry: which points and polylines are drawable,
//! before the axis ranges are known.

use crate::plot::axis::{drawable, fwd, inv, Scale};
use crate::plot::draw_error::DrawError;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeriesStyle {
    /// Markers, with vertical error bars (with caps) when `yerr` is given.
    Points,
    /// A solid line through the points in the given order (exact or reference curves).
    Line,
    /// A dashed line through the points in the given order.
    Dashed,
    /// A histogram outline: `x` are bin centres (sorted internally); bin edges are the
    /// midpoints between neighbouring centres (geometric midpoints on a log x axis) and the
    /// outer bins are as wide as their neighbours.
    Step,
}

/// One data series. `x`, `y` (and `yerr` if given) must have the same length.
/// Non-finite values (and values ≤ 0 on a log axis) are skipped; for lines they break the line.
/// An empty `label` keeps the series out of the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry (empty: none).
    pub label: String,
    /// Abscissae, in the units of the x axis.
    pub x: Vec<f64>,
    /// Ordinates, in the units of the y axis; as many as `x`.
    pub y: Vec<f64>,
    /// Symmetric one-sigma errors of `y` (only drawn for `Points`); negative or non-finite
    /// entries mean "no error bar" for that point.
    pub yerr: Option<Vec<f64>>,
    /// How the series is drawn.
    pub style: SeriesStyle,
}

impl Series {
    /// Markers with optional error bars.
    pub fn points(
        label: impl Into<String>,
        x: Vec<f64>,
        y: Vec<f64>,
        yerr: Option<Vec<f64>>,
    ) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            yerr,
            style: SeriesStyle::Points,
        }
    }

    /// A solid line.
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            yerr: None,
            style: SeriesStyle::Line,
        }
    }

    /// A dashed line.
    pub fn dashed(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            yerr: None,
            style: SeriesStyle::Dashed,
        }
    }

    /// A histogram outline over bin centres `x`.
    pub fn step(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            x,
            y,
            yerr: None,
            style: SeriesStyle::Step,
        }
    }

    /// Checks that `y` (and `yerr`, if given) have as many values as `x`.
    pub(crate) fn check_lengths(&self) -> Result<(), DrawError> {
        let mismatch = |column: &'static str, len: usize| DrawError::SeriesLength {
            label: self.label.clone(),
            column,
            len,
            y_len: self.y.len(),
        };
        if self.x.len() != self.y.len() {
            return Err(mismatch("x", self.x.len()));
        }
        if let Some(e) = &self.yerr {
            if e.len() != self.y.len() {
                return Err(mismatch("yerr", e.len()));
            }
        }
        Ok(())
    }
}

/// One drawable marker.
pub(crate) struct PointDatum {
    /// Abscissa (data coordinates).
    pub(crate) x: f64,
    /// Ordinate (data coordinates).
    pub(crate) y: f64,
    /// One-sigma error of `y`, if positive and finite.
    pub(crate) err: Option<f64>,
}

/// The drawable part of a series, in data coordinates.
pub(crate) enum Geometry {
    /// Markers (style `Points`).
    Points(Vec<PointDatum>),
    /// Polylines (the other styles), each of at least one point.
    Lines(Vec<Vec<(f64, f64)>>),
}

/// Splits a sequence into runs of drawable points.
fn polyline_runs(x: &[f64], y: &[f64], xs: Scale, ys: Scale) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if drawable(xs, a) && drawable(ys, b) {
            cur.push((a, b));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Histogram outline over bin centres (see [`SeriesStyle::Step`]).
fn step_runs(x: &[f64], y: &[f64], xs: Scale, ys: Scale) -> Vec<Vec<(f64, f64)>> {
    let mut bins: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, _)| drawable(xs, **a))
        .map(|(&a, &b)| (fwd(xs, a), b))
        .filter(|(t, _)| t.is_finite())
        .collect();
    bins.sort_by(|p, q| p.0.total_cmp(&q.0));
    let n = bins.len();
    if n == 0 {
        return Vec::new();
    }
    let mut edges = Vec::with_capacity(n + 1);
    if n == 1 {
        let c = bins[0].0;
        let half = match xs {
            Scale::Log => 0.5,
            Scale::Linear if c == 0.0 => 0.5,
            Scale::Linear => 0.05 * c.abs(),
        };
        edges.push(c - half);
        edges.push(c + half);
    } else {
        edges.push(bins[0].0 - 0.5 * (bins[1].0 - bins[0].0));
        for w in bins.windows(2) {
            edges.push(0.5 * (w[0].0 + w[1].0));
        }
        edges.push(bins[n - 1].0 + 0.5 * (bins[n - 1].0 - bins[n - 2].0));
    }
    let edges: Vec<f64> = edges.into_iter().map(|t| inv(xs, t)).collect();
    let mut runs = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let mut prev_ok = false;
    for (i, &(_, b)) in bins.iter().enumerate() {
        let ok = drawable(ys, b) && edges[i].is_finite() && edges[i + 1].is_finite();
        if ok {
            if !prev_ok {
                if cur.len() >= 2 {
                    runs.push(std::mem::take(&mut cur));
                }
                cur.clear();
            }
            cur.push((edges[i], b));
            cur.push((edges[i + 1], b));
        }
        prev_ok = ok;
    }
    if cur.len() >= 2 {
        runs.push(cur);
    }
    runs
}

/// The drawable part of `s` on axes of scales `xs`, `ys` (after checking its lengths).
pub(crate) fn series_geometry(s: &Series, xs: Scale, ys: Scale) -> Result<Geometry, DrawError> {
    s.check_lengths()?;
    Ok(match s.style {
        SeriesStyle::Points => Geometry::Points(
            (0..s.x.len())
                .filter(|&i| drawable(xs, s.x[i]) && drawable(ys, s.y[i]))
                .map(|i| PointDatum {
                    x: s.x[i],
                    y: s.y[i],
                    err: s
                        .yerr
                        .as_ref()
                        .map(|e| e[i])
                        .filter(|e| e.is_finite() && *e > 0.0),
                })
                .collect(),
        ),
        SeriesStyle::Line | SeriesStyle::Dashed => {
            Geometry::Lines(polyline_runs(&s.x, &s.y, xs, ys))
        }
        SeriesStyle::Step => Geometry::Lines(step_runs(&s.x, &s.y, xs, ys)),
    })
}
