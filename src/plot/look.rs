//! The look of a chart: fonts, line widths, marker sizes and colours, all scaled with the
//! size of the figure.

use plotters::prelude::{IntoFont, RGBColor, TextStyle};

use crate::plot::font::FONT_FAMILY;

/// Colour-blind friendly, distinct colours (Okabe–Ito, then a few more); series i gets
/// colour i modulo 10.
pub(crate) const PALETTE: [RGBColor; 10] = [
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

/// Fonts and sizes of one chart. Sizes are given for a 600-pixel figure and multiplied by
/// the font scale `s` (the smaller side / 600, clamped to 0.7..=2.5).
pub(crate) struct Look {
    /// Font scale.
    pub(crate) s: f64,
    /// Font of the caption.
    pub(crate) title_font: TextStyle<'static>,
    /// Font of the axis descriptions.
    pub(crate) desc_font: TextStyle<'static>,
    /// Font of the tick labels.
    pub(crate) tick_font: TextStyle<'static>,
    /// Font of the legend.
    pub(crate) legend_font: TextStyle<'static>,
    /// Length of a tick mark, in pixels.
    pub(crate) tick_len: u32,
    /// Stroke width of lines, in pixels.
    pub(crate) line_w: u32,
    /// Radius of a marker, in pixels.
    pub(crate) marker_r: i32,
    /// Half width of an error-bar cap, in pixels.
    pub(crate) cap: i32,
}

impl Look {
    /// The look at font scale `s`.
    pub(crate) fn new(s: f64) -> Self {
        let font = |size: f64| TextStyle::from((FONT_FAMILY, size * s).into_font());
        Look {
            s,
            title_font: font(21.0),
            desc_font: font(19.0),
            tick_font: font(16.0),
            legend_font: font(16.0),
            tick_len: scaled_px(s, 6.0),
            line_w: scaled_px(s, 2.0),
            marker_r: (4.0 * s).round().max(2.0) as i32,
            cap: (4.0 * s).round().max(2.0) as i32,
        }
    }

    /// `v` pixels of a 600-pixel figure, scaled: at least one pixel.
    pub(crate) fn px(&self, v: f64) -> u32 {
        scaled_px(self.s, v)
    }
}

/// `v` pixels of a 600-pixel figure at font scale `s`: at least one pixel.
fn scaled_px(s: f64, v: f64) -> u32 {
    (v * s).round().max(1.0) as u32
}

/// Outline of marker shape `kind` (circle, square, triangle, diamond, repeating) of radius
/// `r` pixels.
pub(crate) fn marker_shape(kind: usize, r: i32) -> Vec<(i32, i32)> {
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
