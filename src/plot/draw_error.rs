//! Why a figure or a network picture cannot be drawn.
//!
//! The drawing code does not know where its SVG goes, so it reports a [`DrawError`]; the
//! public render functions turn it into [`FneError::Write`] of the destination (the error's
//! text is the cause), and the `validate()` methods into [`FneError::Setting`] of the field
//! at fault.

use std::io;
use std::path::Path;

use crate::error::FneError;

/// Smallest side of a chart, in pixels.
pub(crate) const MIN_FIGURE_SIDE: u32 = 120;
/// Smallest side of a network picture, in pixels.
pub(crate) const MIN_PICTURE_SIZE: u32 = 50;
/// Largest side of a chart or a network picture, in pixels.
pub(crate) const MAX_SIDE: u32 = 20_000;

/// Destination named in the errors of the in-memory render functions.
pub(crate) const IN_MEMORY: &str = "<svg in memory>";

/// Why a figure or a picture cannot be drawn (the text is what the user reads).
#[derive(Debug, Clone, thiserror::Error)]
pub(crate) enum DrawError {
    /// A chart side outside `MIN_FIGURE_SIDE..=MAX_SIDE` pixels.
    #[error(
        "figure size {width}×{height} pixels is outside {}..={} on a side",
        MIN_FIGURE_SIDE,
        MAX_SIDE
    )]
    FigureSize { width: u32, height: u32 },
    /// A network picture side outside `MIN_PICTURE_SIZE..=MAX_SIDE` pixels.
    #[error(
        "picture size {size} pixels is outside {}..={}",
        MIN_PICTURE_SIZE,
        MAX_SIDE
    )]
    PictureSize { size: u32 },
    /// An explicit axis range that cannot be drawn; `problem` completes the sentence.
    #[error("{axis} range ({lo}, {hi}) {problem}")]
    Range {
        axis: &'static str,
        lo: f64,
        hi: f64,
        problem: &'static str,
    },
    /// A column (`x` or `yerr`) of a series whose length differs from that of `y`.
    #[error("series '{label}': {column} has {len} values but y has {y_len}")]
    SeriesLength {
        label: String,
        column: &'static str,
        len: usize,
        y_len: usize,
    },
    /// The embedded font could not be registered.
    #[error("the embedded font DejaVuSans.ttf could not be parsed")]
    Font,
    /// The bounding box of a network picture overflows f64.
    #[error("the packing's coordinates are too large to draw")]
    CoordinatesTooLarge,
    /// plotters panicked (caught, never passed on).
    #[error("the plotting library panicked while drawing the figure")]
    Panicked,
    /// plotters reported an error; its text.
    #[error("{0}")]
    Backend(String),
}

impl DrawError {
    /// An error reported by plotters.
    pub(crate) fn backend(e: impl std::fmt::Display) -> Self {
        DrawError::Backend(e.to_string())
    }

    /// The error of writing the SVG to `path`: [`FneError::Write`] with this as its cause.
    pub(crate) fn at(self, path: &Path) -> FneError {
        FneError::Write {
            path: path.to_path_buf(),
            source: io::Error::other(self),
        }
    }

    /// The same problem as a settings error of the field at fault (for `validate()`).
    pub(crate) fn into_setting(self) -> FneError {
        let name = match &self {
            DrawError::FigureSize { width, .. } => {
                if (MIN_FIGURE_SIDE..=MAX_SIDE).contains(width) {
                    "height"
                } else {
                    "width"
                }
            }
            DrawError::PictureSize { .. } => "size",
            DrawError::Range { axis: "x", .. } => "x_range",
            DrawError::Range { .. } => "y_range",
            DrawError::SeriesLength { .. } => "series",
            DrawError::CoordinatesTooLarge => "disks",
            DrawError::Font | DrawError::Panicked | DrawError::Backend(_) => "figure",
        };
        FneError::setting(name, self.to_string())
    }
}
