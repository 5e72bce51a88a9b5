//! The charts' typeface: DejaVu Sans, embedded in the binary (`lab/assets/`, licence
//! beside it), so no system font is needed. [`crate::plot`]'s figures and the bench
//! crate's speed-against-error chart (`viscera_bench::chart`) both set their text in it.

use std::sync::OnceLock;

use plotters::style::FontStyle;

/// DejaVu Sans (Bitstream Vera licence, see `lab/assets/LICENSE`).
static FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// The font family name the charts register and use.
pub const FAMILY: &str = "sans-serif";

/// Registers the embedded font once.
///
/// # Errors
/// If the embedded font does not load.
pub fn font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| "the embedded DejaVu Sans font does not load".to_string())
    })
    .clone()
}
