//! SVG figures: force distributions P(f) (points with error bars, reference curves,
//! histograms as steps) and pictures of a force network drawn on its packing, plus the
//! figures of fne's own outputs ([`figures`]).
//!
//! The renderers take plain data and know nothing about the sampler. Text is laid out with an
//! embedded DejaVu Sans (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera licence, see
//! `assets/fonts/DejaVuSans-LICENSE.txt`), registered with plotters under the family name
//! `"sans-serif"`; the SVG names that family, so viewers render it with their own sans-serif.
//!
//! Robustness: non-finite values are skipped, and on a logarithmic axis so are values ≤ 0;
//! automatic ranges look only at the values that can be drawn; a figure with nothing drawable
//! gets an empty pair of axes. Invalid settings (mismatched lengths, an explicit range that is
//! empty or not positive on a log axis, a tiny canvas) are errors, never panics
//! ([`Figure::validate`], [`NetworkPicture::validate`] check them up front).
//!
//! Layout: `axis` (scales and ranges) and `ticks` (tick labels), `series` (the drawable
//! geometry of a series), `clip` (the one Liang–Barsky clipper, also used by
//! [`figures::network_picture`]), `chart` (the chart renderer) with `look` (fonts, sizes,
//! colours) and `legend`, `network` (network pictures), `font` (the embedded font) and
//! `draw_error` (why something cannot be drawn).
#![warn(missing_docs)]

mod axis;
mod chart;
pub(crate) mod clip;
mod draw_error;
mod font;
mod legend;
mod look;
mod network;
mod series;
mod ticks;

pub mod figures;

pub use axis::Scale;
pub use chart::{
    render_svg, render_svg_string, Figure, DEFAULT_FIGURE_HEIGHT, DEFAULT_FIGURE_WIDTH,
};
pub use network::{render_network_svg, render_network_svg_string, NetworkPicture, Segment};
pub use series::{Series, SeriesStyle};

#[cfg(test)]
mod tests;
