//! The legend of a chart, placed in the corner of the plotting area where it hides the
//! least data.

use plotters::prelude::*;

use crate::plot::draw_error::DrawError;
use crate::plot::look::Look;
use crate::plot::series::Series;

/// Draws the legend of the labelled `series` (none if no series has a label). Of the upper
/// right, upper left, lower right, lower left and upper middle positions (in this order of
/// preference) it takes the one whose box covers the fewest `samples` (data coordinates of
/// what was drawn).
pub(crate) fn draw_legend<'a, 'b: 'a, X, Y>(
    chart: &mut ChartContext<'a, SVGBackend<'b>, Cartesian2d<X, Y>>,
    series: &[Series],
    look: &Look,
    samples: &[(f64, f64)],
) -> Result<(), DrawError>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let labels: Vec<&str> = series
        .iter()
        .map(|s| s.label.as_str())
        .filter(|l| !l.is_empty())
        .collect();
    if labels.is_empty() {
        return Ok(());
    }
    let legend_area = look.px(34.0);
    let margin = look.px(8.0);
    let size = legend_size(&labels, look, legend_area, margin)?;
    let best = best_corner(chart, size, samples, look);
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::Coordinate(
            best.0.max(0),
            best.1.max(0),
        ))
        .legend_area_size(legend_area)
        .margin(margin)
        .label_font(look.legend_font.clone())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .draw()
        .map_err(DrawError::backend)
}

/// Width and height (pixels) of the legend box: the labels' text, the sample area of
/// `legend_area` pixels and `margin` pixels all round.
fn legend_size(
    labels: &[&str],
    look: &Look,
    legend_area: u32,
    margin: u32,
) -> Result<(i32, i32), DrawError> {
    let mut text = MultiLineText::<_, &str>::new((0, 0), &look.legend_font);
    for l in labels {
        text.push_line(*l);
    }
    let (tw, th) = text.estimate_dimension().map_err(DrawError::backend)?;
    Ok((
        tw + (legend_area + 2 * margin) as i32,
        th + 2 * margin as i32,
    ))
}

/// Top-left corner (pixels, relative to the plotting area) of the candidate legend position
/// whose box of `size` (grown by a marker radius) covers the fewest `samples`.
fn best_corner<X, Y>(
    chart: &ChartContext<'_, SVGBackend<'_>, Cartesian2d<X, Y>>,
    (w, h): (i32, i32),
    samples: &[(f64, f64)],
    look: &Look,
) -> (i32, i32)
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
{
    let area = chart.plotting_area();
    let (aw, ah) = area.dim_in_pixel();
    let (aw, ah) = (aw as i32, ah as i32);
    let base = area.get_base_pixel();
    let inset = look.px(8.0) as i32;
    let pixels: Vec<(i32, i32)> = samples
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
    let pad = look.marker_r + 2;
    corners
        .iter()
        .copied()
        .min_by_key(|&(cx, cy)| {
            pixels
                .iter()
                .filter(|p| {
                    p.0 >= cx - pad && p.0 <= cx + w + pad && p.1 >= cy - pad && p.1 <= cy + h + pad
                })
                .count()
        })
        .unwrap_or(corners[0])
}
