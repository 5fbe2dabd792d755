//! Figures as SVG files: force distributions P(f) (points with error bars, reference curves,
//! histograms as steps) and pictures of a force network drawn on its packing.
//!
//! The module takes plain data and knows nothing about the sampler. Text is laid out with an
//! embedded DejaVu Sans (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera licence, see
//! `assets/fonts/DejaVuSans-LICENSE.txt`), registered with plotters under the family name
//! `"sans-serif"`; the SVG names that family, so viewers render it with their own sans-serif.
//!
//! Robustness: non-finite values are skipped, and on a logarithmic axis so are values ≤ 0;
//! automatic ranges look only at the values that can be drawn; a figure with nothing drawable
//! gets an empty pair of axes. Invalid settings (mismatched lengths, an explicit range that is
//! empty or not positive on a log axis, a tiny canvas) are errors, never panics.

use std::fmt::Write as _;
use std::io;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::FneError;

/// Family name under which the embedded font is registered and which all text uses.
const FONT_FAMILY: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
static FONT_REGISTERED: OnceLock<std::result::Result<(), String>> = OnceLock::new();

/// Registers the embedded font once per process (plotters needs it to measure text).
fn ensure_font() -> std::result::Result<(), String> {
    FONT_REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES)
                .map_err(|_| "the embedded font DejaVuSans.ttf could not be parsed".to_string())
        })
        .clone()
}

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

/// Axis scale.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    #[default]
    Linear,
    /// Base-10 logarithmic; values ≤ 0 are not drawn.
    Log,
}

/// One data series. `x`, `y` (and `yerr` if given) must have the same length.
/// Non-finite values (and values ≤ 0 on a log axis) are skipped; for lines they break the line.
/// An empty `label` keeps the series out of the legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Symmetric one-sigma errors of `y` (only drawn for `Points`); negative or non-finite
    /// entries mean "no error bar" for that point.
    pub yerr: Option<Vec<f64>>,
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
}

/// A 2D figure. Ranges are automatic unless given; `width`/`height` are in pixels
/// (at least 120 each). Series are drawn in order, each with its own colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_scale: Scale,
    pub y_scale: Scale,
    pub series: Vec<Series>,
    pub width: u32,
    pub height: u32,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
}

impl Default for Figure {
    fn default() -> Self {
        Figure {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            x_scale: Scale::Linear,
            y_scale: Scale::Linear,
            series: Vec::new(),
            width: 800,
            height: 600,
            x_range: None,
            y_range: None,
        }
    }
}

impl Figure {
    /// An 800×600 figure with linear axes, automatic ranges and no series yet.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Figure::default()
        }
    }
}

/// One contact of a force network: a segment from `a` to `b` (usually the two particle
/// centres) carrying the force `force`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub force: f64,
}

/// A force network drawn on its packing: `disks` are (centre, radius); the longer side of the
/// picture is `size` pixels (at least 50).
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkPicture {
    pub title: String,
    pub disks: Vec<([f64; 2], f64)>,
    pub segments: Vec<Segment>,
    pub size: u32,
}

/// Renders `fig` and writes it atomically to `path` (via `path.with_extension("svg.tmp")`).
pub fn render_svg(fig: &Figure, path: &Path) -> crate::Result<()> {
    let svg = render_figure(fig).map_err(|msg| write_error(path, msg))?;
    crate::io::write_atomic(path, svg.as_bytes())
}

/// Renders `fig` to an SVG document in memory.
pub fn render_svg_string(fig: &Figure) -> crate::Result<String> {
    render_figure(fig).map_err(|msg| write_error(Path::new("<svg in memory>"), msg))
}

/// Draws the force network on its packing and writes it atomically to `path`.
pub fn render_network_svg(pic: &NetworkPicture, path: &Path) -> crate::Result<()> {
    let svg = network_svg(pic).map_err(|msg| write_error(path, msg))?;
    crate::io::write_atomic(path, svg.as_bytes())
}

/// Draws the force network on its packing as an SVG document in memory.
///
/// Disks are grey circle outlines; each contact is a line whose stroke width is proportional
/// to |force| / max |force|, the largest being 0.6 × the smallest disk radius (in pixels).
/// Contacts with negative (attractive) forces are drawn in blue; zero or non-finite ones not
/// at all. The frame is fitted to the disks (to the segments if there are no disks) with
/// equal scales on both axes and y pointing up.
pub fn render_network_svg_string(pic: &NetworkPicture) -> crate::Result<String> {
    network_svg(pic).map_err(|msg| write_error(Path::new("<svg in memory>"), msg))
}

fn write_error(path: &Path, msg: String) -> FneError {
    FneError::Write {
        path: path.to_path_buf(),
        source: io::Error::other(msg),
    }
}

// ---------------------------------------------------------------------------------------------
// Axes: validity, automatic ranges, clipping (all in "transformed" space: v or log10 v).

#[derive(Debug, Clone, Copy)]
struct Axis {
    scale: Scale,
    lo: f64,
    hi: f64,
}

fn drawable(scale: Scale, v: f64) -> bool {
    v.is_finite() && (scale == Scale::Linear || v > 0.0)
}

fn fwd(scale: Scale, v: f64) -> f64 {
    match scale {
        Scale::Linear => v,
        Scale::Log => v.log10(),
    }
}

fn inv(scale: Scale, t: f64) -> f64 {
    match scale {
        Scale::Linear => t,
        Scale::Log => 10f64.powf(t),
    }
}

impl Axis {
    fn t_lo(&self) -> f64 {
        fwd(self.scale, self.lo)
    }
    fn t_hi(&self) -> f64 {
        fwd(self.scale, self.hi)
    }
    fn contains(&self, v: f64) -> bool {
        if !drawable(self.scale, v) {
            return false;
        }
        let (a, b) = (self.t_lo(), self.t_hi());
        let tol = 1e-9 * (b - a);
        let t = fwd(self.scale, v);
        t >= a - tol && t <= b + tol
    }
}

/// Checks an explicit range, or picks one from the drawable `values` (5% padding in
/// transformed space; a log axis spanning less than two decade marks is widened to whole
/// decades so that it gets labelled ticks).
fn choose_range(
    name: &str,
    scale: Scale,
    explicit: Option<(f64, f64)>,
    values: &[f64],
) -> std::result::Result<Axis, String> {
    if let Some((lo, hi)) = explicit {
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(format!(
                "{name} range ({lo}, {hi}) must be finite with min < max"
            ));
        }
        if scale == Scale::Log && lo <= 0.0 {
            return Err(format!(
                "{name} range ({lo}, {hi}) must be positive on a log axis"
            ));
        }
        // Narrower ranges cannot get tick marks in f64 (and make plotters loop forever).
        let narrow = match scale {
            Scale::Linear => hi - lo < 1e-9 * lo.abs().max(hi.abs()),
            Scale::Log => hi / lo < 1.0 + 1e-9,
        };
        if narrow {
            return Err(format!(
                "{name} range ({lo}, {hi}) is too narrow for its magnitude"
            ));
        }
        // plotters' log ticks need max/min to be finite.
        if scale == Scale::Log && hi / lo > 1e300 {
            return Err(format!(
                "{name} range ({lo}, {hi}) spans more than 300 decades"
            ));
        }
        return Ok(Axis { scale, lo, hi });
    }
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
    Ok(Axis {
        scale,
        lo: inv(scale, a),
        hi: inv(scale, b),
    })
}

/// Liang–Barsky clipping of the segment p→q (transformed coordinates) to the box.
fn clip_segment(p: (f64, f64), q: (f64, f64), bx: [f64; 4]) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let mut t0 = 0.0f64;
    let mut t1 = 1.0f64;
    for (pk, qk) in [
        (-dx, p.0 - bx[0]),
        (dx, bx[1] - p.0),
        (-dy, p.1 - bx[2]),
        (dy, bx[3] - p.1),
    ] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    Some((
        (p.0 + t0 * dx, p.1 + t0 * dy),
        (p.0 + t1 * dx, p.1 + t1 * dy),
    ))
}

/// Clips polylines (data coordinates) to the axes' box; returns pieces in data coordinates.
fn clip_polylines(lines: &[Vec<(f64, f64)>], xa: &Axis, ya: &Axis) -> Vec<Vec<(f64, f64)>> {
    let bx = [xa.t_lo(), xa.t_hi(), ya.t_lo(), ya.t_hi()];
    let to_t = |p: (f64, f64)| (fwd(xa.scale, p.0), fwd(ya.scale, p.1));
    let to_d = |p: (f64, f64)| (inv(xa.scale, p.0), inv(ya.scale, p.1));
    let mut out = Vec::new();
    let mut flush = |cur: &mut Vec<(f64, f64)>| {
        if cur.len() >= 2 {
            out.push(cur.iter().map(|&p| to_d(p)).collect::<Vec<_>>());
        }
        cur.clear();
    };
    for line in lines {
        // Pieces are built in transformed coordinates; an unclipped start point is exactly
        // the previous end point, so continuity can be tested with ==.
        let mut cur: Vec<(f64, f64)> = Vec::new();
        for w in line.windows(2) {
            let (p, q) = (to_t(w[0]), to_t(w[1]));
            match clip_segment(p, q, bx) {
                Some((c0, c1)) => {
                    if cur.last() != Some(&c0) {
                        flush(&mut cur);
                        cur.push(c0);
                    }
                    cur.push(c1);
                    if c1 != q {
                        flush(&mut cur);
                    }
                }
                None => flush(&mut cur),
            }
        }
        // A single drawable point of a line is not drawn (a line needs two points).
        flush(&mut cur);
    }
    out
}

// ---------------------------------------------------------------------------------------------
// Series geometry before ranges are known.

struct PointDatum {
    x: f64,
    y: f64,
    err: Option<f64>,
}

enum Geometry {
    Points(Vec<PointDatum>),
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

fn series_geometry(s: &Series, xs: Scale, ys: Scale) -> std::result::Result<Geometry, String> {
    if s.x.len() != s.y.len() {
        return Err(format!(
            "series '{}': x has {} values but y has {}",
            s.label,
            s.x.len(),
            s.y.len()
        ));
    }
    if let Some(e) = &s.yerr {
        if e.len() != s.y.len() {
            return Err(format!(
                "series '{}': yerr has {} values but y has {}",
                s.label,
                e.len(),
                s.y.len()
            ));
        }
    }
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

// ---------------------------------------------------------------------------------------------
// Tick labels.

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

/// Formatter for a linear axis whose ticks are spaced by `step`.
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

enum AxisFormat {
    Linear(Vec<f64>),
    Log,
}

impl AxisFormat {
    fn label(&self) -> Box<dyn Fn(&f64) -> String> {
        match self {
            AxisFormat::Linear(t) => Box::new(linear_formatter(t)),
            AxisFormat::Log => Box::new(log_label),
        }
    }
}

fn ticks(axis: &Axis, n: usize) -> Vec<f64> {
    match axis.scale {
        Scale::Linear => RangedCoordf64::from(axis.lo..axis.hi).key_points(n),
        Scale::Log => LogCoord::from((axis.lo..axis.hi).log_scale()).key_points(n),
    }
}

// ---------------------------------------------------------------------------------------------
// The figure.

/// Colour-blind friendly, distinct colours (Okabe–Ito, then a few more).
const PALETTE: [RGBColor; 10] = [
    RGBColor(0, 114, 178),   // blue
    RGBColor(213, 94, 0),    // vermillion
    RGBColor(0, 158, 115),   // bluish green
    RGBColor(204, 121, 167), // reddish purple
    RGBColor(230, 159, 0),   // orange
    RGBColor(86, 180, 233),  // sky blue
    RGBColor(0, 0, 0),       // black
    RGBColor(240, 228, 66),  // yellow
    RGBColor(120, 80, 40),   // brown
    RGBColor(128, 128, 128), // grey
];

struct Prepared<'f> {
    fig: &'f Figure,
    geoms: Vec<Geometry>,
    xa: Axis,
    ya: Axis,
    font_scale: f64,
}

fn render_figure(fig: &Figure) -> std::result::Result<String, String> {
    if fig.width < 120 || fig.height < 120 || fig.width > 20_000 || fig.height > 20_000 {
        return Err(format!(
            "figure size {}×{} pixels is outside 120..=20000 on a side",
            fig.width, fig.height
        ));
    }
    ensure_font()?;
    let geoms = fig
        .series
        .iter()
        .map(|s| series_geometry(s, fig.x_scale, fig.y_scale))
        .collect::<std::result::Result<Vec<_>, _>>()?;

    let mut xs = Vec::new();
    for g in &geoms {
        match g {
            Geometry::Points(p) => xs.extend(p.iter().map(|d| d.x)),
            Geometry::Lines(l) => xs.extend(l.iter().flatten().map(|p| p.0)),
        }
    }
    let xa = choose_range("x", fig.x_scale, fig.x_range, &xs)?;
    // The y range only looks at what lies inside the x range, error bars included.
    let mut ys = Vec::new();
    for g in &geoms {
        match g {
            Geometry::Points(p) => {
                for d in p.iter().filter(|d| xa.contains(d.x)) {
                    ys.push(d.y);
                    if let Some(e) = d.err {
                        ys.push(d.y + e);
                        ys.push(d.y - e);
                    }
                }
            }
            Geometry::Lines(l) => {
                ys.extend(l.iter().flatten().filter(|p| xa.contains(p.0)).map(|p| p.1))
            }
        }
    }
    let ya = choose_range("y", fig.y_scale, fig.y_range, &ys)?;

    let font_scale = (f64::from(fig.width.min(fig.height)) / 600.0).clamp(0.7, 2.5);
    let prep = Prepared {
        fig,
        geoms,
        xa,
        ya,
        font_scale,
    };

    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (fig.width, fig.height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let lin = |a: &Axis| RangedCoordf64::from(a.lo..a.hi);
        let log = |a: &Axis| LogCoord::from((a.lo..a.hi).log_scale());
        // Plotters could panic on inputs we have not foreseen; never let that escape.
        let res = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            match (fig.x_scale, fig.y_scale) {
                (Scale::Linear, Scale::Linear) => draw_chart(&root, &prep, lin(&xa), lin(&ya)),
                (Scale::Linear, Scale::Log) => draw_chart(&root, &prep, lin(&xa), log(&ya)),
                (Scale::Log, Scale::Linear) => draw_chart(&root, &prep, log(&xa), lin(&ya)),
                (Scale::Log, Scale::Log) => draw_chart(&root, &prep, log(&xa), log(&ya)),
            }
        }));
        match res {
            Ok(r) => r?,
            Err(_) => return Err("the plotting library panicked while drawing the figure".into()),
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Outline of marker shape `kind` (circle, square, triangle, diamond) of radius `r` pixels.
fn marker_shape(kind: usize, r: i32) -> Vec<(i32, i32)> {
    let rf = f64::from(r);
    let poly = |n: usize, rr: f64, phase: f64| -> Vec<(i32, i32)> {
        (0..n)
            .map(|k| {
                let a = phase + std::f64::consts::TAU * k as f64 / n as f64;
                ((rr * a.cos()).round() as i32, (rr * a.sin()).round() as i32)
            })
            .collect()
    };
    match kind % 4 {
        0 => poly(16, rf, 0.0),
        1 => vec![(-r, -r), (r, -r), (r, r), (-r, r)],
        2 => poly(3, rf * 1.3, -std::f64::consts::FRAC_PI_2),
        _ => poly(4, rf * 1.3, 0.0),
    }
}
fn draw_chart<X, Y>(
    root: &DrawingArea<SVGBackend, Shift>,
    prep: &Prepared,
    xspec: X,
    yspec: Y,
) -> std::result::Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let fig = prep.fig;
    let (xa, ya) = (&prep.xa, &prep.ya);
    let s = prep.font_scale;
    let px = |v: f64| (v * s).round().max(1.0) as u32;
    let title_font = TextStyle::from((FONT_FAMILY, 21.0 * s).into_font());
    let desc_font = TextStyle::from((FONT_FAMILY, 19.0 * s).into_font());
    let tick_font = TextStyle::from((FONT_FAMILY, 16.0 * s).into_font());
    let legend_font = TextStyle::from((FONT_FAMILY, 16.0 * s).into_font());
    let de = |e: DrawingAreaErrorKind<_>| e.to_string();

    let n_xticks = ((f64::from(fig.width) / (100.0 * s)) as usize).clamp(3, 12);
    let n_yticks = ((f64::from(fig.height) / (70.0 * s)) as usize).clamp(3, 12);
    let xfmt = match xa.scale {
        Scale::Linear => AxisFormat::Linear(ticks(xa, n_xticks)),
        Scale::Log => AxisFormat::Log,
    };
    let yticks = ticks(ya, n_yticks);
    let yfmt = match ya.scale {
        Scale::Linear => AxisFormat::Linear(yticks.clone()),
        Scale::Log => AxisFormat::Log,
    };
    let (xlab, ylab) = (xfmt.label(), yfmt.label());

    // Room for the widest y tick label, the tick marks and the rotated y description.
    let tick_len = px(6.0);
    let widest = yticks
        .iter()
        .map(|v| {
            root.estimate_text_size(&ylab(v), &tick_font)
                .map(|d| d.0)
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(0);
    let desc_h = root
        .estimate_text_size("Ag", &desc_font)
        .map(|d| d.1)
        .unwrap_or(20);
    let tick_h = root
        .estimate_text_size("0", &tick_font)
        .map(|d| d.1)
        .unwrap_or(16);
    let y_area = widest
        + tick_len
        + px(10.0)
        + if fig.y_label.is_empty() {
            0
        } else {
            desc_h + px(8.0)
        };
    let x_area = tick_h
        + tick_len
        + px(12.0)
        + if fig.x_label.is_empty() {
            0
        } else {
            desc_h + px(10.0)
        };

    let mut builder = ChartBuilder::on(root);
    builder
        .margin_top(px(12.0))
        .margin_right(px(24.0))
        .margin_left(px(8.0))
        .margin_bottom(px(6.0))
        .x_label_area_size(x_area)
        .y_label_area_size(y_area);
    if !fig.title.is_empty() {
        builder.caption(&fig.title, title_font);
    }
    let mut chart = builder.build_cartesian_2d(xspec, yspec).map_err(de)?;

    chart
        .configure_mesh()
        .x_labels(n_xticks)
        .y_labels(n_yticks)
        .x_label_formatter(&xlab)
        .y_label_formatter(&ylab)
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        .label_style(tick_font.clone())
        .axis_desc_style(desc_font.clone())
        .bold_line_style(BLACK.mix(0.07))
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK.stroke_width(1))
        .set_all_tick_mark_size(tick_len)
        .draw()
        .map_err(de)?;

    let line_w = px(2.0);
    let marker_r = (4.0 * s).round().max(2.0) as i32;
    let cap = (4.0 * s).round().max(2.0) as i32;
    let mut n_points_series = 0usize;
    let mut legend_samples: Vec<(f64, f64)> = Vec::new();

    for (i, (series, geom)) in fig.series.iter().zip(&prep.geoms).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        match geom {
            Geometry::Lines(lines) => {
                let pieces = clip_polylines(lines, xa, ya);
                for p in &pieces {
                    legend_samples.extend(p.iter().copied());
                    // Sample along segments too, so a line crossing a corner counts there.
                    for w in p.windows(2) {
                        for k in 1..8 {
                            let f = f64::from(k) / 8.0;
                            let t0 = (fwd(xa.scale, w[0].0), fwd(ya.scale, w[0].1));
                            let t1 = (fwd(xa.scale, w[1].0), fwd(ya.scale, w[1].1));
                            legend_samples.push((
                                inv(xa.scale, t0.0 + f * (t1.0 - t0.0)),
                                inv(ya.scale, t0.1 + f * (t1.1 - t0.1)),
                            ));
                        }
                    }
                }
                let style = color.stroke_width(line_w);
                let dashed = series.style == SeriesStyle::Dashed;
                let (dash, gap) = (px(9.0), px(6.0));
                for p in pieces {
                    if dashed {
                        chart
                            .draw_series(DashedLineSeries::new(p, dash, gap, style))
                            .map_err(de)?;
                    } else {
                        chart.draw_series(LineSeries::new(p, style)).map_err(de)?;
                    }
                }
                if !series.label.is_empty() {
                    // An empty series carries the legend entry (also when nothing is visible).
                    let a = chart
                        .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                        .map_err(de)?;
                    let l = px(22.0) as i32;
                    a.label(series.label.clone()).legend(move |(x, y)| {
                        if dashed {
                            let d = l / 3;
                            EmptyElement::at((x, y))
                                + PathElement::new(vec![(0, 0), (d, 0)], style)
                                + PathElement::new(vec![(2 * d, 0), (l, 0)], style)
                        } else {
                            EmptyElement::at((x, y))
                                + PathElement::new(vec![(0, 0), (l / 2, 0)], style)
                                + PathElement::new(vec![(l / 2, 0), (l, 0)], style)
                        }
                    });
                }
            }
            Geometry::Points(pts) => {
                let shape = marker_shape(n_points_series, marker_r);
                n_points_series += 1;
                let bar = color.stroke_width(px(1.3));
                let y_lo = ya.lo;
                let y_hi = ya.hi;
                let mut bars: Vec<PathElement<(f64, f64)>> = Vec::new();
                let mut caps: Vec<(f64, f64)> = Vec::new();
                let mut marks: Vec<(f64, f64)> = Vec::new();
                for d in pts.iter().filter(|d| xa.contains(d.x) && ya.contains(d.y)) {
                    marks.push((d.x, d.y));
                    legend_samples.push((d.x, d.y));
                    if let Some(e) = d.err {
                        let up = d.y + e;
                        let dn = d.y - e;
                        let top = if up.is_finite() { up.min(y_hi) } else { y_hi };
                        let bot = if drawable(ya.scale, dn) {
                            dn.max(y_lo)
                        } else {
                            y_lo
                        };
                        bars.push(PathElement::new(vec![(d.x, bot), (d.x, top)], bar));
                        legend_samples.push((d.x, top));
                        legend_samples.push((d.x, bot));
                        for end in [up, dn] {
                            if ya.contains(end) {
                                caps.push((d.x, end));
                            }
                        }
                    }
                }
                chart.draw_series(bars).map_err(de)?;
                chart
                    .draw_series(caps.into_iter().map(|c| {
                        EmptyElement::at(c) + PathElement::new(vec![(-cap, 0), (cap, 0)], bar)
                    }))
                    .map_err(de)?;
                let a =
                    chart
                        .draw_series(marks.into_iter().map(|c| {
                            EmptyElement::at(c) + Polygon::new(shape.clone(), color.filled())
                        }))
                        .map_err(de)?;
                if !series.label.is_empty() {
                    let l = px(22.0) as i32;
                    let with_bar = series.yerr.is_some();
                    a.label(series.label.clone()).legend(move |(x, y)| {
                        let h = if with_bar { cap + marker_r } else { 0 };
                        let bs: ShapeStyle = if with_bar { bar } else { TRANSPARENT.into() };
                        EmptyElement::at((x + l / 2, y))
                            + PathElement::new(vec![(0, -h), (0, h)], bs)
                            + PathElement::new(vec![(-cap, -h), (cap, -h)], bs)
                            + PathElement::new(vec![(-cap, h), (cap, h)], bs)
                            + Polygon::new(shape.clone(), color.filled())
                    });
                }
            }
        }
    }

    // Close the frame: top and right edges, meeting the mesh's left (one pixel left of the
    // plotting area) and bottom (one pixel below) axis lines.
    let lo = chart.backend_coord(&(xa.lo, ya.lo));
    let hi = chart.backend_coord(&(xa.hi, ya.hi));
    root.draw(&PathElement::new(
        vec![(lo.0 - 1, hi.1), (hi.0, hi.1), (hi.0, lo.1 + 1)],
        BLACK.stroke_width(1),
    ))
    .map_err(de)?;

    // Legend, in the corner of the plot where it hides the least data.
    let labels: Vec<&str> = fig
        .series
        .iter()
        .map(|s| s.label.as_str())
        .filter(|l| !l.is_empty())
        .collect();
    if !labels.is_empty() {
        let legend_area = px(34.0);
        let margin = px(8.0);
        let legend_style = legend_font.clone();
        let mut text = MultiLineText::<_, &str>::new((0, 0), &legend_style);
        for l in &labels {
            text.push_line(*l);
        }
        let (tw, th) = text.estimate_dimension().map_err(|e| e.to_string())?;
        let (w, h) = (
            tw + (legend_area + 2 * margin) as i32,
            th + 2 * margin as i32,
        );
        let area = chart.plotting_area();
        let (aw, ah) = area.dim_in_pixel();
        let (aw, ah) = (aw as i32, ah as i32);
        let base = area.get_base_pixel();
        let inset = px(8.0) as i32;
        let pixels: Vec<(i32, i32)> = legend_samples
            .iter()
            .map(|p| {
                let q = chart.backend_coord(p);
                (q.0 - base.0, q.1 - base.1)
            })
            .collect();
        let corners = [
            (aw - w - inset, inset),          // upper right
            (inset, inset),                   // upper left
            (aw - w - inset, ah - h - inset), // lower right
            (inset, ah - h - inset),          // lower left
            ((aw - w) / 2, inset),            // upper middle
        ];
        let pad = marker_r + 2;
        let best = corners
            .iter()
            .copied()
            .min_by_key(|&(cx, cy)| {
                pixels
                    .iter()
                    .filter(|p| {
                        p.0 >= cx - pad
                            && p.0 <= cx + w + pad
                            && p.1 >= cy - pad
                            && p.1 <= cy + h + pad
                    })
                    .count()
            })
            .unwrap_or(corners[0]);
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::Coordinate(
                best.0.max(0),
                best.1.max(0),
            ))
            .legend_area_size(legend_area)
            .margin(margin)
            .label_font(legend_style.clone())
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()
            .map_err(de)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// The force network picture (written directly: it needs fractional stroke widths).

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => {}
            c => out.push(c),
        }
    }
    out
}

fn network_svg(pic: &NetworkPicture) -> std::result::Result<String, String> {
    if pic.size < 50 || pic.size > 20_000 {
        return Err(format!(
            "picture size {} pixels is outside 50..=20000",
            pic.size
        ));
    }
    let finite2 = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let disks: Vec<([f64; 2], f64)> = pic
        .disks
        .iter()
        .copied()
        .filter(|(c, r)| finite2(c) && r.is_finite() && *r > 0.0)
        .collect();
    let segs: Vec<Segment> = pic
        .segments
        .iter()
        .copied()
        .filter(|s| finite2(&s.a) && finite2(&s.b) && s.force.is_finite() && s.force != 0.0)
        .collect();

    // Bounding box of the disks (or of the segments, or the unit square).
    let mut bb = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut grow = |x: f64, y: f64| {
        bb[0] = bb[0].min(x);
        bb[1] = bb[1].max(x);
        bb[2] = bb[2].min(y);
        bb[3] = bb[3].max(y);
    };
    if !disks.is_empty() {
        for (c, r) in &disks {
            grow(c[0] - r, c[1] - r);
            grow(c[0] + r, c[1] + r);
        }
    } else if !segs.is_empty() {
        for s in &segs {
            grow(s.a[0], s.a[1]);
            grow(s.b[0], s.b[1]);
        }
    } else {
        grow(0.0, 0.0);
        grow(1.0, 1.0);
    }
    let mut w = bb[1] - bb[0];
    let mut h = bb[3] - bb[2];
    if !(w.is_finite() && h.is_finite()) {
        return Err("the packing's coordinates are too large to draw".into());
    }
    if w <= 0.0 && h <= 0.0 {
        w = 1.0;
        h = 1.0;
        bb[0] -= 0.5;
        bb[2] -= 0.5;
    } else if w <= 0.0 {
        bb[0] -= 0.5 * h;
        w = h;
    } else if h <= 0.0 {
        bb[2] -= 0.5 * w;
        h = w;
    }

    let size = f64::from(pic.size);
    let r_min = disks.iter().map(|d| d.1).fold(f64::INFINITY, f64::min);
    // The widest stroke is 0.6 of the smallest disk radius; the margin holds half of it (round
    // caps reach w/2 past a segment's end), so strokes ending on the bounding box stay inside.
    let mut margin = (0.03 * size).max(4.0);
    let mut scale = (size - 2.0 * margin) / w.max(h);
    if r_min.is_finite() && 0.3 * r_min * scale + 2.0 > margin {
        margin = (0.3 * r_min * scale + 2.0).min(0.25 * size);
        scale = (size - 2.0 * margin) / w.max(h);
    }
    let title_h = if pic.title.is_empty() {
        0.0
    } else {
        (0.045 * size).clamp(14.0, 40.0) * 1.6
    };
    let f_max = segs.iter().map(|s| s.force.abs()).fold(0.0f64, f64::max);
    // A caption under the picture gives the force of the widest line.
    let caption_h = if f_max > 0.0 {
        (0.03 * size).clamp(10.0, 28.0) * 1.6
    } else {
        0.0
    };
    let cw = w * scale + 2.0 * margin;
    let ch = h * scale + 2.0 * margin + title_h + caption_h;
    let tx = |x: f64| margin + (x - bb[0]) * scale;
    let ty = |y: f64| title_h + margin + (bb[3] - y) * scale;

    let r_min_px = r_min * scale;
    let r_min_px = if r_min_px.is_finite() {
        r_min_px
    } else {
        0.01 * size / 0.6
    };
    let w_max = 0.6 * r_min_px;
    let outline = (0.06 * r_min_px).clamp(0.3, 1.5);

    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg width="{}" height="{}" viewBox="0 0 {cw:.2} {ch:.2}" xmlns="http://www.w3.org/2000/svg">"#,
        cw.ceil() as u64,
        ch.ceil() as u64
    );
    let _ = writeln!(
        svg,
        r#"<rect x="0" y="0" width="{cw:.2}" height="{ch:.2}" fill="white"/>"#
    );
    // DejaVu Sans averages about 0.6 em per character: shrink a long title or caption to fit.
    let fit = |fs: f64, text: &str| fs.min(0.95 * cw / (0.6 * text.chars().count().max(1) as f64));
    if !pic.title.is_empty() {
        let fs = fit(title_h / 1.6, &pic.title);
        let _ = writeln!(
            svg,
            r#"<text x="{:.2}" y="{:.2}" text-anchor="middle" font-family="{FONT_FAMILY}" font-size="{fs:.1}" fill="black">{}</text>"#,
            cw / 2.0,
            margin + 0.75 * title_h,
            xml_escape(&pic.title)
        );
    }
    let _ = writeln!(
        svg,
        r##"<g fill="none" stroke="#8c8c8c" stroke-width="{outline:.3}">"##
    );
    for (c, r) in &disks {
        let _ = writeln!(
            svg,
            r#"<circle cx="{:.3}" cy="{:.3}" r="{:.3}"/>"#,
            tx(c[0]),
            ty(c[1]),
            r * scale
        );
    }
    let _ = writeln!(svg, "</g>");
    if caption_h > 0.0 {
        let caption = format!("line width proportional to force; widest line: f = {f_max:.4}");
        let fs = fit(caption_h / 1.6, &caption);
        let _ = writeln!(
            svg,
            r#"<text x="{:.2}" y="{:.2}" text-anchor="middle" font-family="{FONT_FAMILY}" font-size="{fs:.1}" fill="black">{}</text>"#,
            cw / 2.0,
            ch - 0.45 * caption_h,
            xml_escape(&caption)
        );
    }
    // Nothing drawn below may cover the title or the caption.
    let _ = writeln!(
        svg,
        r#"<clipPath id="fne-network-area"><rect x="0" y="{title_h:.2}" width="{cw:.2}" height="{:.2}"/></clipPath>"#,
        ch - title_h - caption_h
    );
    let _ = writeln!(
        svg,
        r#"<g stroke-linecap="round" clip-path="url(#fne-network-area)">"#
    );
    if f_max > 0.0 {
        for s in &segs {
            let width = w_max * s.force.abs() / f_max;
            let colour = if s.force > 0.0 { "#000000" } else { "#1f5fbf" };
            let _ = writeln!(
                svg,
                r#"<line x1="{:.3}" y1="{:.3}" x2="{:.3}" y2="{:.3}" stroke="{colour}" stroke-width="{width:.5}"/>"#,
                tx(s.a[0]),
                ty(s.a[1]),
                tx(s.b[0]),
                ty(s.b[1])
            );
        }
    }
    let _ = writeln!(svg, "</g>");
    let _ = writeln!(svg, "</svg>");
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn example_figure() -> Figure {
        let x: Vec<f64> = (0..30).map(|i| 0.1 + 0.2 * f64::from(i)).collect();
        let exact: Vec<f64> = x.iter().map(|f| (-f).exp()).collect();
        let noisy: Vec<f64> = exact
            .iter()
            .enumerate()
            .map(|(i, p)| p * (1.0 + 0.1 * ((i as f64) * 1.7).sin()))
            .collect();
        let err: Vec<f64> = noisy.iter().map(|p| 0.15 * p + 1e-4).collect();
        let mut fig = Figure::new("P(f) test", "f / <f>", "P(f)");
        fig.y_scale = Scale::Log;
        fig.series
            .push(Series::points("sampled", x.clone(), noisy, Some(err)));
        fig.series.push(Series::line("exp(-f)", x, exact));
        fig
    }

    #[test]
    fn figure_with_points_line_and_log_axis() {
        let svg = render_svg_string(&example_figure()).unwrap();
        assert!(svg.contains("<svg"));
        assert!(svg.contains("P(f) test"));
        assert!(svg.contains("sampled"));
        assert!(svg.contains("exp(-f)"));
        assert!(svg.contains("f / &lt;f&gt;"));
    }

    #[test]
    fn empty_and_nan_series_do_not_panic() {
        let mut fig = Figure::new("empty", "x", "y");
        fig.series
            .push(Series::points("none", vec![], vec![], Some(vec![])));
        fig.series.push(Series::line("", vec![], vec![]));
        assert!(render_svg_string(&fig).unwrap().contains("<svg"));

        for xs in [Scale::Linear, Scale::Log] {
            for ys in [Scale::Linear, Scale::Log] {
                let mut fig = Figure::new("nan", "x", "y");
                fig.x_scale = xs;
                fig.y_scale = ys;
                let nan = vec![f64::NAN; 5];
                fig.series.push(Series::points(
                    "p",
                    nan.clone(),
                    nan.clone(),
                    Some(nan.clone()),
                ));
                fig.series.push(Series::line("l", nan.clone(), nan.clone()));
                fig.series
                    .push(Series::dashed("d", nan.clone(), nan.clone()));
                fig.series.push(Series::step("s", nan.clone(), nan.clone()));
                // Nothing is drawable: an empty pair of axes.
                let svg = render_svg_string(&fig).unwrap();
                assert!(svg.contains("<svg") && !svg.contains("NaN"));
            }
        }
    }

    #[test]
    fn odd_data_does_not_panic() {
        let cases: Vec<(Vec<f64>, Vec<f64>)> = vec![
            (vec![1.0], vec![1.0]),
            (vec![0.0, 0.0], vec![0.0, 0.0]),
            (vec![-1.0, 2.0, f64::INFINITY], vec![0.0, -3.0, 1.0]),
            (vec![1e-300, 1e300], vec![1e300, 1e-300]),
            (vec![5e-324, 1e-320], vec![1e308, f64::MAX]),
            (vec![-f64::MAX, f64::MAX], vec![f64::MAX, -f64::MAX]),
            (vec![1.0, 1.0 + 1e-15], vec![5.0, 5.0]),
        ];
        for (x, y) in cases {
            for style in [
                SeriesStyle::Points,
                SeriesStyle::Line,
                SeriesStyle::Dashed,
                SeriesStyle::Step,
            ] {
                for xs in [Scale::Linear, Scale::Log] {
                    for ys in [Scale::Linear, Scale::Log] {
                        let fig = Figure {
                            x_scale: xs,
                            y_scale: ys,
                            series: vec![Series {
                                label: "s".into(),
                                x: x.clone(),
                                y: y.clone(),
                                yerr: Some(vec![0.5; x.len()]),
                                style,
                            }],
                            ..Figure::default()
                        };
                        let svg = render_svg_string(&fig)
                            .unwrap_or_else(|e| panic!("{x:?} {y:?} {style:?} {xs:?} {ys:?}: {e}"));
                        assert!(
                            !svg.contains("NaN") && !svg.contains("inf"),
                            "{x:?} {y:?} {style:?} {xs:?} {ys:?} {}",
                            svg.lines()
                                .filter(|l| l.contains("NaN") || l.contains("inf"))
                                .take(3)
                                .collect::<Vec<_>>()
                                .join("\n")
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn invalid_settings_are_errors() {
        let mut fig = example_figure();
        fig.series[0].y.pop();
        assert!(render_svg_string(&fig).is_err());
        let mut fig = example_figure();
        fig.y_range = Some((0.0, 1.0)); // log axis
        assert!(render_svg_string(&fig).is_err());
        let mut fig = example_figure();
        fig.x_range = Some((2.0, 1.0));
        assert!(render_svg_string(&fig).is_err());
        let mut fig = example_figure();
        fig.x_range = Some((1.0, 1.0 + 1e-15));
        assert!(render_svg_string(&fig).is_err());
        let mut fig = example_figure();
        fig.width = 10;
        assert!(render_svg_string(&fig).is_err());
    }

    #[test]
    fn explicit_ranges_clip_data() {
        let mut fig = example_figure();
        fig.x_range = Some((1.0, 3.0));
        fig.y_range = Some((0.1, 0.5));
        fig.series.push(Series::step(
            "hist",
            vec![0.5, 1.5, 2.5, 3.5],
            vec![0.3, 0.2, 0.0, 0.05],
        ));
        fig.series
            .push(Series::dashed("guide", vec![0.0, 5.0], vec![1.0, 1e-3]));
        let svg = render_svg_string(&fig).unwrap();
        assert!(svg.contains("hist") && svg.contains("guide"));
    }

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

    #[test]
    fn writes_file_atomically() {
        let dir = std::env::temp_dir().join(format!("fne-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("fig.svg");
        render_svg(&example_figure(), &path).unwrap();
        assert!(std::fs::read_to_string(&path).unwrap().starts_with("<svg"));
        assert!(!path.with_extension("svg.tmp").exists());
        let bad = dir.join("no-such-dir").join("fig.svg");
        assert!(matches!(
            render_svg(&example_figure(), &bad),
            Err(FneError::Write { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn stroke_widths(svg: &str) -> Vec<f64> {
        svg.lines()
            .filter(|l| l.starts_with("<line"))
            .map(|l| {
                let i = l.find("stroke-width=\"").unwrap() + "stroke-width=\"".len();
                let j = l[i..].find('"').unwrap();
                l[i..i + j].parse().unwrap()
            })
            .collect()
    }

    #[test]
    fn network_widths_scale_with_force() {
        let pic = NetworkPicture {
            title: "three disks".into(),
            disks: vec![([0.0, 0.0], 1.0), ([2.0, 0.0], 1.0), ([1.0, 1.732], 1.0)],
            segments: vec![
                Segment {
                    a: [0.0, 0.0],
                    b: [2.0, 0.0],
                    force: 1.0,
                },
                Segment {
                    a: [2.0, 0.0],
                    b: [1.0, 1.732],
                    force: 2.0,
                },
                Segment {
                    a: [1.0, 1.732],
                    b: [0.0, 0.0],
                    force: 4.0,
                },
            ],
            size: 400,
        };
        let svg = render_network_svg_string(&pic).unwrap();
        assert!(svg.contains("<svg") && svg.contains("three disks"));
        assert_eq!(svg.matches("<circle").count(), 3);
        let w = stroke_widths(&svg);
        assert_eq!(w.len(), 3);
        assert!((w[1] / w[0] - 2.0).abs() < 1e-3, "{w:?}");
        assert!((w[2] / w[0] - 4.0).abs() < 1e-3, "{w:?}");
        // Largest width is 0.6 × the smallest radius in pixels (read from the circles).
        let radii: Vec<f64> = svg
            .match_indices(" r=\"")
            .map(|(i, m)| {
                let rest = &svg[i + m.len()..];
                rest[..rest.find('"').unwrap()].parse::<f64>().unwrap()
            })
            .collect();
        assert_eq!(radii.len(), 3);
        let rmin = radii.iter().cloned().fold(f64::INFINITY, f64::min);
        assert!((w[2] - 0.6 * rmin).abs() < 1e-2, "{w:?} vs radius {rmin}");
    }

    #[test]
    fn network_degenerate_inputs() {
        for pic in [
            NetworkPicture {
                title: String::new(),
                disks: vec![],
                segments: vec![],
                size: 100,
            },
            NetworkPicture {
                title: "<&>".into(),
                disks: vec![([f64::NAN, 0.0], 1.0), ([0.0, 0.0], -1.0)],
                segments: vec![Segment {
                    a: [0.0, 0.0],
                    b: [1.0, 0.0],
                    force: f64::NAN,
                }],
                size: 100,
            },
            NetworkPicture {
                title: String::new(),
                disks: vec![([0.0, 0.0], 1.0)],
                segments: vec![Segment {
                    a: [0.0, 0.0],
                    b: [0.0, 0.0],
                    force: 0.0,
                }],
                size: 100,
            },
        ] {
            let svg = render_network_svg_string(&pic).unwrap();
            assert!(svg.contains("<svg"));
            assert!(!svg.contains("NaN"));
        }
        let pic = NetworkPicture {
            title: String::new(),
            disks: vec![],
            segments: vec![],
            size: 1,
        };
        assert!(render_network_svg_string(&pic).is_err());
    }

    /// Renders example figures to /tmp for a visual check: `cargo test --release -- --ignored`.
    #[test]
    #[ignore]
    fn example_files() {
        let mut fig = example_figure();
        fig.title = "Force distribution, triangular packing (N = 1024)".into();
        fig.x_label = "f / ⟨f⟩".into();
        let x: Vec<f64> = (0..24).map(|i| 0.125 + 0.25 * f64::from(i)).collect();
        let h: Vec<f64> = x
            .iter()
            .map(|f| 1.2 * f * (-1.1 * f * f).exp() + 0.02 * (-f).exp())
            .collect();
        fig.series.push(Series::step("histogram", x.clone(), h));
        let g: Vec<f64> = x.iter().map(|f| 0.5 * (-0.5 * f).exp()).collect();
        fig.series.push(Series::dashed("exp(−f/2)/2", x, g));
        render_svg(&fig, Path::new("/tmp/plot-example.svg")).unwrap();

        let mut lin = example_figure();
        lin.y_scale = Scale::Linear;
        lin.title = "Linear axes".into();
        render_svg(&lin, Path::new("/tmp/plot-example-linear.svg")).unwrap();

        let x: Vec<f64> = (1..40).map(|i| 1.3f64.powi(i)).collect();
        let mut ll = Figure::new("Log–log, rising", "N", "time (s)");
        ll.x_scale = Scale::Log;
        ll.y_scale = Scale::Log;
        ll.width = 500;
        ll.height = 360;
        ll.series.push(Series::points(
            "measured",
            x.clone(),
            x.iter().map(|n| 1e-3 * n.powf(1.5)).collect(),
            None,
        ));
        ll.series.push(Series::line(
            "N^1.5",
            x.clone(),
            x.iter().map(|n| 1e-3 * n.powf(1.5)).collect(),
        ));
        ll.series.push(Series::points(
            "other",
            x.clone(),
            x.iter().map(|n| 2e-3 * n).collect(),
            None,
        ));
        render_svg(&ll, Path::new("/tmp/plot-example-loglog.svg")).unwrap();

        // A small triangular patch with pseudo-random forces.
        let mut disks = Vec::new();
        for j in 0..6 {
            for i in 0..7 {
                let x = f64::from(i) * 2.0 + if j % 2 == 1 { 1.0 } else { 0.0 };
                let y = f64::from(j) * 3f64.sqrt();
                disks.push(([x, y], 1.0 - 0.15 * f64::from((i * 7 + j * 3) % 3) / 2.0));
            }
        }
        let mut segments = Vec::new();
        for (k, (a, ra)) in disks.iter().enumerate() {
            for (b, rb) in disks.iter().skip(k + 1) {
                let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                if d < ra + rb + 0.3 {
                    let f = (((k as f64) * 12.9898 + b[0] * 78.233).sin() * 43758.5453)
                        .fract()
                        .abs();
                    segments.push(Segment {
                        a: *a,
                        b: *b,
                        force: -f.ln(),
                    });
                }
            }
        }
        let pic = NetworkPicture {
            title: "Force network".into(),
            disks,
            segments,
            size: 600,
        };
        render_network_svg(&pic, Path::new("/tmp/network-example.svg")).unwrap();
    }
}
