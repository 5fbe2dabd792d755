//! The chart renderer: a [`Figure`] of [`Series`] on linear or logarithmic axes, drawn by
//! plotters as SVG. Steps: check and prepare the data ([`prepare`]), then draw the axes and
//! grid, each series, the closing frame and the legend ([`draw_chart`]).

use std::path::Path;

use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plot::axis::{check_range, choose_range, drawable, fwd, inv, Axis, Scale};
use crate::plot::clip::clip_polylines;
use crate::plot::draw_error::{DrawError, IN_MEMORY, MAX_SIDE, MIN_FIGURE_SIDE};
use crate::plot::font::ensure_font;
use crate::plot::legend::draw_legend;
use crate::plot::look::{marker_shape, Look, PALETTE};
use crate::plot::series::{series_geometry, Geometry, PointDatum, Series, SeriesStyle};
use crate::plot::ticks::{ticks, AxisFormat};

/// Width of a [`Figure`] unless set, in pixels.
pub const DEFAULT_FIGURE_WIDTH: u32 = 800;
/// Height of a [`Figure`] unless set, in pixels.
pub const DEFAULT_FIGURE_HEIGHT: u32 = 600;

/// A 2D chart. Ranges are automatic unless given; `width`/`height` are in pixels
/// (120..=20000 each). Series are drawn in order, each with its own colour.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Caption above the chart (empty: none).
    pub title: String,
    /// Description of the x axis (empty: none).
    pub x_label: String,
    /// Description of the y axis (empty: none).
    pub y_label: String,
    /// Scale of the x axis.
    pub x_scale: Scale,
    /// Scale of the y axis.
    pub y_scale: Scale,
    /// The data, drawn in this order.
    pub series: Vec<Series>,
    /// Width in pixels, 120..=20000 (default [`DEFAULT_FIGURE_WIDTH`]).
    pub width: u32,
    /// Height in pixels, 120..=20000 (default [`DEFAULT_FIGURE_HEIGHT`]).
    pub height: u32,
    /// Explicit x range (min, max) in data units; `None`: fitted to the drawable data.
    pub x_range: Option<(f64, f64)>,
    /// Explicit y range (min, max) in data units; `None`: fitted to the drawable data inside
    /// the x range, error bars included.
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
            width: DEFAULT_FIGURE_WIDTH,
            height: DEFAULT_FIGURE_HEIGHT,
            x_range: None,
            y_range: None,
        }
    }
}

impl Figure {
    /// A figure of the default size with linear axes, automatic ranges and no series yet.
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

    /// Checks what the render functions refuse: a side outside 120..=20000 pixels
    /// (`width`, `height`), a series whose `x` or `yerr` length differs from that of `y`
    /// (`series`), an explicit range that is not finite with min < max, not positive on a
    /// log axis, too narrow for its magnitude or wider than 300 decades (`x_range`,
    /// `y_range`). The render functions make the same checks and report them as
    /// [`FneError::Write`](crate::FneError::Write) of the destination.
    pub fn validate(&self) -> crate::Result<()> {
        self.check().map_err(DrawError::into_setting)
    }

    /// The checks of [`validate`](Self::validate), in the order rendering makes them.
    fn check(&self) -> Result<(), DrawError> {
        self.check_size()?;
        for s in &self.series {
            s.check_lengths()?;
        }
        if let Some((lo, hi)) = self.x_range {
            check_range("x", self.x_scale, lo, hi)?;
        }
        if let Some((lo, hi)) = self.y_range {
            check_range("y", self.y_scale, lo, hi)?;
        }
        Ok(())
    }

    /// Both sides within `MIN_FIGURE_SIDE..=MAX_SIDE` pixels.
    fn check_size(&self) -> Result<(), DrawError> {
        let sides = MIN_FIGURE_SIDE..=MAX_SIDE;
        if sides.contains(&self.width) && sides.contains(&self.height) {
            Ok(())
        } else {
            Err(DrawError::FigureSize {
                width: self.width,
                height: self.height,
            })
        }
    }
}

/// Renders `fig` and writes it atomically to `path` (via `path.with_extension("svg.tmp")`).
/// A figure that cannot be drawn (see [`Figure::validate`]) is a
/// [`FneError::Write`](crate::FneError::Write) of `path`.
pub fn render_svg(fig: &Figure, path: &Path) -> crate::Result<()> {
    let svg = render_figure(fig).map_err(|e| e.at(path))?;
    crate::io::write_atomic(path, svg.as_bytes())
}

/// Renders `fig` to an SVG document in memory.
pub fn render_svg_string(fig: &Figure) -> crate::Result<String> {
    render_figure(fig).map_err(|e| e.at(Path::new(IN_MEMORY)))
}

// ---------------------------------------------------------------------------------------------
// Preparing: geometry of the series and the axis ranges.

/// A figure ready to draw.
struct Prepared<'f> {
    /// The figure.
    fig: &'f Figure,
    /// Drawable part of each series, in the order of `fig.series`.
    geoms: Vec<Geometry>,
    /// Range of the x axis.
    xa: Axis,
    /// Range of the y axis.
    ya: Axis,
    /// Fonts and sizes, scaled with the figure.
    look: Look,
}

/// Checks `fig`, takes the drawable part of each series and chooses the ranges.
fn prepare(fig: &Figure) -> Result<Prepared<'_>, DrawError> {
    fig.check_size()?;
    ensure_font()?;
    let geoms = fig
        .series
        .iter()
        .map(|s| series_geometry(s, fig.x_scale, fig.y_scale))
        .collect::<Result<Vec<_>, _>>()?;
    let xa = choose_range("x", fig.x_scale, fig.x_range, &x_values(&geoms))?;
    let ya = choose_range("y", fig.y_scale, fig.y_range, &y_values(&geoms, &xa))?;
    let font_scale = (f64::from(fig.width.min(fig.height)) / 600.0).clamp(0.7, 2.5);
    Ok(Prepared {
        fig,
        geoms,
        xa,
        ya,
        look: Look::new(font_scale),
    })
}

/// Every abscissa of the drawable data.
fn x_values(geoms: &[Geometry]) -> Vec<f64> {
    let mut xs = Vec::new();
    for g in geoms {
        match g {
            Geometry::Points(p) => xs.extend(p.iter().map(|d| d.x)),
            Geometry::Lines(l) => xs.extend(l.iter().flatten().map(|p| p.0)),
        }
    }
    xs
}

/// The ordinates that lie inside the x range `xa`, ends of error bars included.
fn y_values(geoms: &[Geometry], xa: &Axis) -> Vec<f64> {
    let mut ys = Vec::new();
    for g in geoms {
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
    ys
}

/// Draws `fig` as an SVG document (plotters panics are caught and reported).
fn render_figure(fig: &Figure) -> Result<String, DrawError> {
    let prep = prepare(fig)?;
    let (xa, ya) = (prep.xa, prep.ya);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (fig.width, fig.height)).into_drawing_area();
        root.fill(&WHITE).map_err(DrawError::backend)?;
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
            Err(_) => return Err(DrawError::Panicked),
        }
        root.present().map_err(DrawError::backend)?;
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Drawing.

/// The chart of plotters on an SVG drawing area.
type Chart<'a, 'b, X, Y> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>;

/// Draws the prepared figure on `root`: axes and grid, the series in order, the frame and
/// the legend. `xspec`/`yspec` are the plotters coordinates of the two axes.
fn draw_chart<X, Y>(
    root: &DrawingArea<SVGBackend, Shift>,
    prep: &Prepared,
    xspec: X,
    yspec: Y,
) -> Result<(), DrawError>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let mut chart = draw_axes(root, prep, xspec, yspec)?;
    // Where data was drawn (data coordinates), for placing the legend.
    let mut legend_samples: Vec<(f64, f64)> = Vec::new();
    let mut n_points_series = 0usize;
    for (i, (series, geom)) in prep.fig.series.iter().zip(&prep.geoms).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        match geom {
            Geometry::Lines(lines) => {
                draw_lines(&mut chart, prep, series, lines, color, &mut legend_samples)?
            }
            Geometry::Points(pts) => {
                let shape = marker_shape(n_points_series, prep.look.marker_r);
                n_points_series += 1;
                draw_points(
                    &mut chart,
                    prep,
                    series,
                    pts,
                    color,
                    shape,
                    &mut legend_samples,
                )?;
            }
        }
    }
    close_frame(root, &chart, &prep.xa, &prep.ya)?;
    draw_legend(&mut chart, &prep.fig.series, &prep.look, &legend_samples)
}

/// Tick counts and tick-label formats of both axes.
struct TickPlan {
    /// Number of x ticks plotters aims at.
    n_x: usize,
    /// Number of y ticks plotters aims at.
    n_y: usize,
    /// Tick positions of the y axis (their labels decide its width).
    y_ticks: Vec<f64>,
    /// Label of an x tick.
    x_tick_label: Box<dyn Fn(&f64) -> String>,
    /// Label of a y tick.
    y_tick_label: Box<dyn Fn(&f64) -> String>,
}

impl TickPlan {
    /// About one x tick per 100 and one y tick per 70 scaled pixels, 3 to 12 each.
    fn new(prep: &Prepared) -> Self {
        let (fig, s) = (prep.fig, prep.look.s);
        let n_x = ((f64::from(fig.width) / (100.0 * s)) as usize).clamp(3, 12);
        let n_y = ((f64::from(fig.height) / (70.0 * s)) as usize).clamp(3, 12);
        TickPlan {
            n_x,
            n_y,
            y_ticks: ticks(&prep.ya, n_y),
            x_tick_label: AxisFormat::new(&prep.xa, n_x).label(),
            y_tick_label: AxisFormat::new(&prep.ya, n_y).label(),
        }
    }
}

/// Room (pixels) below the plot for the x axis and left of it for the y axis: tick labels,
/// tick marks and the axis descriptions.
fn label_areas(
    root: &DrawingArea<SVGBackend, Shift>,
    prep: &Prepared,
    plan: &TickPlan,
) -> (u32, u32) {
    let (fig, look) = (prep.fig, &prep.look);
    let widest = plan
        .y_ticks
        .iter()
        .map(|v| {
            root.estimate_text_size(&(plan.y_tick_label)(v), &look.tick_font)
                .map(|d| d.0)
                .unwrap_or(0)
        })
        .max()
        .unwrap_or(0);
    let desc_h = root
        .estimate_text_size("Ag", &look.desc_font)
        .map(|d| d.1)
        .unwrap_or(20);
    let tick_h = root
        .estimate_text_size("0", &look.tick_font)
        .map(|d| d.1)
        .unwrap_or(16);
    let y_area = widest
        + look.tick_len
        + look.px(10.0)
        + if fig.y_label.is_empty() {
            0
        } else {
            desc_h + look.px(8.0)
        };
    let x_area = tick_h
        + look.tick_len
        + look.px(12.0)
        + if fig.x_label.is_empty() {
            0
        } else {
            desc_h + look.px(10.0)
        };
    (x_area, y_area)
}

/// Builds the chart (margins, caption, label areas) and draws its axes, ticks, labels and
/// the light grid of major ticks.
fn draw_axes<'a, 'b, X, Y>(
    root: &'a DrawingArea<SVGBackend<'b>, Shift>,
    prep: &Prepared,
    xspec: X,
    yspec: Y,
) -> Result<Chart<'a, 'b, X, Y>, DrawError>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (fig, look) = (prep.fig, &prep.look);
    let plan = TickPlan::new(prep);
    let (x_area, y_area) = label_areas(root, prep, &plan);
    let mut builder = ChartBuilder::on(root);
    builder
        .margin_top(look.px(12.0))
        .margin_right(look.px(24.0))
        .margin_left(look.px(8.0))
        .margin_bottom(look.px(6.0))
        .x_label_area_size(x_area)
        .y_label_area_size(y_area);
    if !fig.title.is_empty() {
        builder.caption(&fig.title, look.title_font.clone());
    }
    let mut chart = builder
        .build_cartesian_2d(xspec, yspec)
        .map_err(DrawError::backend)?;
    chart
        .configure_mesh()
        .x_labels(plan.n_x)
        .y_labels(plan.n_y)
        .x_label_formatter(&plan.x_tick_label)
        .y_label_formatter(&plan.y_tick_label)
        .x_desc(fig.x_label.as_str())
        .y_desc(fig.y_label.as_str())
        .label_style(look.tick_font.clone())
        .axis_desc_style(look.desc_font.clone())
        .bold_line_style(BLACK.mix(0.07))
        .light_line_style(TRANSPARENT)
        .axis_style(BLACK.stroke_width(1))
        .set_all_tick_mark_size(look.tick_len)
        .draw()
        .map_err(DrawError::backend)?;
    Ok(chart)
}

/// Draws the polylines of a line, dashed or step series, clipped to the axes, and its legend
/// entry; adds the drawn points (and 7 points along each segment) to `legend_samples`.
fn draw_lines<'a, 'b: 'a, X, Y>(
    chart: &mut Chart<'a, 'b, X, Y>,
    prep: &Prepared,
    series: &Series,
    lines: &[Vec<(f64, f64)>],
    color: RGBColor,
    legend_samples: &mut Vec<(f64, f64)>,
) -> Result<(), DrawError>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let (xa, ya, look) = (&prep.xa, &prep.ya, &prep.look);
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
    let style = color.stroke_width(look.line_w);
    let dashed = series.style == SeriesStyle::Dashed;
    let (dash, gap) = (look.px(9.0), look.px(6.0));
    for p in pieces {
        if dashed {
            chart
                .draw_series(DashedLineSeries::new(p, dash, gap, style))
                .map_err(DrawError::backend)?;
        } else {
            chart
                .draw_series(LineSeries::new(p, style))
                .map_err(DrawError::backend)?;
        }
    }
    if !series.label.is_empty() {
        // An empty series carries the legend entry (also when nothing is visible).
        let a = chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(DrawError::backend)?;
        let l = look.px(22.0) as i32;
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
    Ok(())
}

/// Draws the markers (outline `shape`) of a points series inside the axes, with error bars
/// cut at the axes and caps where a bar ends inside, and its legend entry; adds the markers
/// and bar ends to `legend_samples`.
fn draw_points<'a, 'b: 'a, X, Y>(
    chart: &mut Chart<'a, 'b, X, Y>,
    prep: &Prepared,
    series: &Series,
    pts: &[PointDatum],
    color: RGBColor,
    shape: Vec<(i32, i32)>,
    legend_samples: &mut Vec<(f64, f64)>,
) -> Result<(), DrawError>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let (xa, ya, look) = (&prep.xa, &prep.ya, &prep.look);
    let (cap, marker_r) = (look.cap, look.marker_r);
    let bar = color.stroke_width(look.px(1.3));
    let mut bars: Vec<PathElement<(f64, f64)>> = Vec::new();
    let mut caps: Vec<(f64, f64)> = Vec::new();
    let mut marks: Vec<(f64, f64)> = Vec::new();
    for d in pts.iter().filter(|d| xa.contains(d.x) && ya.contains(d.y)) {
        marks.push((d.x, d.y));
        legend_samples.push((d.x, d.y));
        if let Some(e) = d.err {
            let up = d.y + e;
            let dn = d.y - e;
            let top = if up.is_finite() { up.min(ya.hi) } else { ya.hi };
            let bot = if drawable(ya.scale, dn) {
                dn.max(ya.lo)
            } else {
                ya.lo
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
    chart.draw_series(bars).map_err(DrawError::backend)?;
    chart
        .draw_series(
            caps.into_iter()
                .map(|c| EmptyElement::at(c) + PathElement::new(vec![(-cap, 0), (cap, 0)], bar)),
        )
        .map_err(DrawError::backend)?;
    let a = chart
        .draw_series(
            marks
                .into_iter()
                .map(|c| EmptyElement::at(c) + Polygon::new(shape.clone(), color.filled())),
        )
        .map_err(DrawError::backend)?;
    if !series.label.is_empty() {
        let l = look.px(22.0) as i32;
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
    Ok(())
}

/// Closes the frame: top and right edges, meeting the mesh's left (one pixel left of the
/// plotting area) and bottom (one pixel below) axis lines.
fn close_frame<X, Y>(
    root: &DrawingArea<SVGBackend, Shift>,
    chart: &Chart<'_, '_, X, Y>,
    xa: &Axis,
    ya: &Axis,
) -> Result<(), DrawError>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let lo = chart.backend_coord(&(xa.lo, ya.lo));
    let hi = chart.backend_coord(&(xa.hi, ya.hi));
    root.draw(&PathElement::new(
        vec![(lo.0 - 1, hi.1), (hi.0, hi.1), (hi.0, lo.1 + 1)],
        BLACK.stroke_width(1),
    ))
    .map_err(DrawError::backend)
}
