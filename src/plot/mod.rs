//! SVG figures: the chart and network renderers (re-exported here) and the figures of fne's
//! outputs ([`figures`]).

mod render;
pub use render::*;

pub mod figures;
