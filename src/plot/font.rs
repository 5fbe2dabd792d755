//! The embedded font: DejaVu Sans (`assets/fonts/DejaVuSans.ttf`, Bitstream Vera licence, see
//! `assets/fonts/DejaVuSans-LICENSE.txt`), registered with plotters to measure text.

use std::sync::OnceLock;

use plotters::style::FontStyle;

use crate::plot::draw_error::DrawError;

/// Family name under which the embedded font is registered and which all text uses; the SVG
/// names it, so viewers render the text with their own sans-serif.
pub(crate) const FONT_FAMILY: &str = "sans-serif";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// Whether registering the font worked (tried once per process).
static FONT_REGISTERED: OnceLock<bool> = OnceLock::new();

/// Registers the embedded font once per process (plotters needs it to measure text).
pub(crate) fn ensure_font() -> Result<(), DrawError> {
    let registered = *FONT_REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if registered {
        Ok(())
    } else {
        Err(DrawError::Font)
    }
}
