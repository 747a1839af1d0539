//! The one typeface of brume's pictures: DejaVu Sans, embedded in the library
//! (`src/oracle/fonts/DejaVuSans.ttf`, the Bitstream Vera licence beside it in
//! `src/oracle/fonts/LICENSE`), so plots and figures have the same labels on every machine.

/// The family name the embedded font is registered under with plotters.
pub const FAMILY: &str = "sans-serif";

static TTF: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// The embedded font for direct glyph layout ([`crate::oracle::figure`]).
pub fn font() -> Option<&'static ab_glyph::FontRef<'static>> {
    static FONT: std::sync::OnceLock<Option<ab_glyph::FontRef<'static>>> =
        std::sync::OnceLock::new();
    FONT.get_or_init(|| ab_glyph::FontRef::try_from_slice(TTF).ok())
        .as_ref()
}

/// Registers the embedded font with plotters (once per process) and returns its family name.
/// Registration parses the embedded file, which is known good; should it ever fail, plotters
/// draws no text and the pictures keep their data.
pub fn family() -> &'static str {
    static DONE: std::sync::Once = std::sync::Once::new();
    DONE.call_once(|| {
        let _ = plotters::style::register_font(FAMILY, plotters::style::FontStyle::Normal, TTF);
    });
    FAMILY
}
