//! Pictures for people: 8-bit RGB canvases with text in the embedded font
//! ([`crate::oracle::font`], laid out glyph by glyph with ab_glyph), a heatmap's colour bar with
//! its values, and the titled panel of tiles with caption lines that `brume demo` and
//! `brume diff --heatmap` show. The figures composed from them:
//! [`comparison`](mod@comparison) (exact | as stated | difference heatmap of two renders) and
//! [`pyramid`] (a wavelet pyramid, layer by layer).

use super::heatmap::ramp;
use super::sweep::tick_label;
use crate::error::{Error, Result};
use std::path::Path;

pub mod comparison;
pub mod pyramid;

pub use comparison::{
    comparison, fog_comparison, radiance_difference, rgb_values, smoke_comparison,
};
pub use pyramid::{grey_tile, pyramid_figure};

/// An 8-bit RGB picture, row 0 at the top, `rgb[(y·width + x)·3 + c]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Picture {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

/// The panels' background and text colours.
pub const WHITE: [u8; 3] = [255, 255, 255];
pub const BLACK: [u8; 3] = [0, 0, 0];

impl Picture {
    /// A `width × height` picture filled with `colour`.
    pub fn filled(width: usize, height: usize, colour: [u8; 3]) -> Picture {
        Picture {
            width,
            height,
            rgb: colour.repeat(width * height),
        }
    }

    /// A picture of the given RGB bytes.
    ///
    /// # Errors
    /// [`Error::Shape`] when `rgb.len()` is not `3·width·height`.
    pub fn from_rgb(width: usize, height: usize, rgb: Vec<u8>) -> Result<Picture> {
        if rgb.len() != 3 * width * height {
            return Err(Error::Shape {
                what: "picture bytes".into(),
                got: vec![rgb.len()],
                expected: format!("3·{width}·{height}"),
            });
        }
        Ok(Picture { width, height, rgb })
    }

    /// The picture magnified by the whole factor `k ≥ 1`, each pixel a `k × k` block (nearest
    /// neighbour: differences stay pixel-sharp).
    pub fn magnified(&self, k: usize) -> Picture {
        let k = k.max(1);
        let (w, h) = (self.width * k, self.height * k);
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let i = ((y / k) * self.width + x / k) * 3;
                rgb.extend_from_slice(&self.rgb[i..i + 3]);
            }
        }
        Picture {
            width: w,
            height: h,
            rgb,
        }
    }

    /// Copies `p` with its top-left corner at `(x, y)`, clipped to this picture.
    pub fn blit(&mut self, x: usize, y: usize, p: &Picture) {
        for row in 0..p.height {
            let ty = y + row;
            if ty >= self.height {
                break;
            }
            let n = p.width.min(self.width.saturating_sub(x));
            if n == 0 {
                return;
            }
            let src = row * p.width * 3;
            let dst = (ty * self.width + x) * 3;
            self.rgb[dst..dst + n * 3].copy_from_slice(&p.rgb[src..src + n * 3]);
        }
    }

    /// Fills the rectangle `[x, x + w) × [y, y + h)` (clipped) with `colour`.
    pub fn fill_rect(&mut self, x: usize, y: usize, w: usize, h: usize, colour: [u8; 3]) {
        for ty in y..(y + h).min(self.height) {
            for tx in x..(x + w).min(self.width) {
                let i = (ty * self.width + tx) * 3;
                self.rgb[i..i + 3].copy_from_slice(&colour);
            }
        }
    }

    /// Draws `text` with its top-left corner at `(x, y)`, `size` pixels high (the font's
    /// ascent + descent), anti-aliased over what is there, clipped to the picture.
    pub fn text(&mut self, x: i32, y: i32, text: &str, size: f64, colour: [u8; 3]) {
        use ab_glyph::{Font, ScaleFont};
        let Some(font) = super::font::font() else {
            return;
        };
        let scaled = font.as_scaled(size as f32);
        let baseline = y as f32 + scaled.ascent();
        let (glyphs, _) = pen_positions(&scaled, text, x as f32);
        for (id, pen) in glyphs {
            let glyph = id.with_scale_and_position(size as f32, ab_glyph::point(pen, baseline));
            let Some(outline) = font.outline_glyph(glyph) else {
                continue;
            };
            let b = outline.px_bounds();
            let (w, h) = (self.width as i64, self.height as i64);
            outline.draw(|gx, gy, cov| {
                let (px, py) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
                if px < 0 || py < 0 || px >= w || py >= h {
                    return;
                }
                let i = ((py * w + px) * 3) as usize;
                let a = cov.clamp(0.0, 1.0);
                for k in 0..3 {
                    let old = self.rgb[i + k] as f32;
                    self.rgb[i + k] = (old + (colour[k] as f32 - old) * a).round() as u8;
                }
            });
        }
    }

    /// Draws `text` centred horizontally on `cx`, top at `y`.
    pub fn text_centred(&mut self, cx: i32, y: i32, text: &str, size: f64, colour: [u8; 3]) {
        let w = text_width(text, size) as i32;
        self.text(cx - w / 2, y, text, size, colour);
    }

    /// Writes the picture as an 8-bit RGB PNG, atomically.
    ///
    /// # Errors
    /// Those of [`crate::io::write_png_rgb8`].
    pub fn write_png(&self, path: &Path) -> Result<()> {
        crate::io::write_png_rgb8(path, self.width, self.height, self.rgb.clone())
    }
}

/// Width in pixels of `text` set `size` pixels high in the embedded font: the sum of its
/// advances and kerning (0 when the font cannot be read).
pub fn text_width(text: &str, size: f64) -> usize {
    use ab_glyph::Font;
    let Some(font) = super::font::font() else {
        return 0;
    };
    let (_, w) = pen_positions(&font.as_scaled(size as f32), text, 0.0);
    w.ceil() as usize
}

/// Each glyph of `text` with the pen's x where it is drawn, starting at `start` (kerning before
/// a glyph, its advance after), and the pen's x after the last glyph.
fn pen_positions<F: ab_glyph::Font, S: ab_glyph::ScaleFont<F>>(
    scaled: &S,
    text: &str,
    start: f32,
) -> (Vec<(ab_glyph::GlyphId, f32)>, f32) {
    let mut pen = start;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            pen += scaled.kern(p, id);
        }
        prev = Some(id);
        glyphs.push((id, pen));
        pen += scaled.h_advance(id);
    }
    (glyphs, pen)
}

/// A horizontal colour bar `width` pixels wide for a heatmap whose white is `max`: the ramp
/// from 0 to `max` with five ticks and their values ([`tick_label`]), and `label` beneath.
pub fn colour_bar(width: usize, max: f64, label: &str) -> Picture {
    let (bar_h, margin) = (18usize, 40usize);
    let mut p = Picture::filled(width, bar_h + 58, WHITE);
    let inner = width.saturating_sub(2 * margin).max(2);
    for x in 0..inner {
        let c = ramp(x as f64 / (inner - 1) as f64);
        p.fill_rect(margin + x, 4, 1, bar_h, c);
    }
    for k in 0..=4 {
        let x = margin + (inner - 1) * k / 4;
        p.fill_rect(x, 4 + bar_h, 1, 5, BLACK);
        let v = if max > 0.0 { max * k as f64 / 4.0 } else { 0.0 };
        p.text_centred(x as i32, (bar_h + 10) as i32, &tick_label(v), 14.0, BLACK);
    }
    p.text_centred((width / 2) as i32, (bar_h + 30) as i32, label, 15.0, BLACK);
    p
}

/// Longest side [`with_legend`] magnifies a heatmap to: a tall, narrow one (a 5000 × 1 array)
/// is magnified less, down to not at all, rather than to 480 pixels wide.
pub const MAX_LEGEND_SIDE: usize = 8192;

/// A heatmap picture with its colour bar beneath (`max` its scale, `label` what it shows),
/// magnified to at least 480 pixels wide (whole factors, nearest neighbour) unless that would
/// take a side past [`MAX_LEGEND_SIDE`] (then by the largest factor that does not, or 1).
///
/// # Errors
/// [`Error::Unsupported`] when the picture, its magnified copy and the figure would exceed the
/// memory budget ([`crate::io::limits`]).
pub fn with_legend(heat: &Picture, max: f64, label: &str) -> Result<Picture> {
    let longest = heat.width.max(heat.height).max(1);
    let k = 480usize
        .div_ceil(heat.width.max(1))
        .min(MAX_LEGEND_SIDE / longest)
        .max(1);
    let (w, h) = (heat.width as u64 * k as u64, heat.height as u64 * k as u64);
    // legend_below's figure: at least 360 wide, the bar (76 rows) and a gap of 8 beneath
    let figure = w.max(360).checked_mul(h + 84);
    crate::io::check_allocation(
        &format!("a heatmap figure of {}x{} pixels", heat.width, heat.height),
        figure.and_then(|f| f.checked_add(w * h)?.checked_mul(3)),
    )?;
    Ok(legend_below(&heat.magnified(k), max, label))
}

/// `heat` as it is with its colour bar beneath (at least 360 pixels wide).
pub fn legend_below(heat: &Picture, max: f64, label: &str) -> Picture {
    let bar = colour_bar(heat.width.max(360), max, label);
    let w = heat.width.max(bar.width);
    let mut p = Picture::filled(w, heat.height + bar.height + 8, WHITE);
    p.blit((w - heat.width) / 2, 0, heat);
    p.blit((w - bar.width) / 2, heat.height + 8, &bar);
    p
}

/// A comparison panel: the `tiles` side by side, each under its title, then the `caption`
/// lines beneath, on white; wide enough for the tiles, the title and every caption line.
pub fn panel(title: &str, tiles: &[(&str, &Picture)], caption: &[String]) -> Picture {
    let gap = 16usize;
    let title_h = if title.is_empty() { 4 } else { 34 };
    let tile_title_h = if tiles.is_empty() { 0 } else { 26 };
    let line_h = 20usize;
    let text_w = caption
        .iter()
        .map(|l| text_width(l, 15.0))
        .chain(std::iter::once(text_width(title, 20.0)))
        .max()
        .unwrap_or(0)
        + 2 * gap;
    let w = (tiles.iter().map(|t| t.1.width).sum::<usize>() + gap * (tiles.len() + 1)).max(text_w);
    let tile_h = tiles.iter().map(|t| t.1.height).max().unwrap_or(0);
    let caption_h = if caption.is_empty() {
        0
    } else {
        caption.len() * line_h + gap
    };
    let h = title_h + tile_title_h + tile_h + gap + caption_h;
    let mut p = Picture::filled(w, h, WHITE);
    p.text(gap as i32, 8, title, 20.0, BLACK);
    let mut x = gap;
    for (name, t) in tiles {
        p.text_centred(
            (x + t.width / 2) as i32,
            (title_h + 2) as i32,
            name,
            16.0,
            BLACK,
        );
        p.blit(x, title_h + tile_title_h, t);
        x += t.width + gap;
    }
    let mut y = title_h + tile_title_h + tile_h + gap;
    for line in caption {
        p.text(gap as i32, y as i32, line, 15.0, BLACK);
        y += line_h;
    }
    p
}

/// Pictures one under the other, left-aligned on white.
pub fn stack(pics: &[Picture]) -> Picture {
    let w = pics.iter().map(|p| p.width).max().unwrap_or(0);
    let h = pics.iter().map(|p| p.height).sum();
    let mut out = Picture::filled(w, h, WHITE);
    let mut y = 0;
    for p in pics {
        out.blit(0, y, p);
        y += p.height;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blit_magnify_and_text_touch_the_right_pixels() {
        let src = Picture::from_rgb(2, 1, vec![1, 2, 3, 4, 5, 6]).unwrap();
        let big = src.magnified(2);
        assert_eq!((big.width, big.height), (4, 2));
        assert_eq!(&big.rgb[3..6], &[1, 2, 3]);
        assert_eq!(&big.rgb[(4 + 2) * 3..(4 + 2) * 3 + 3], &[4, 5, 6]);
        let mut p = Picture::filled(5, 3, WHITE);
        p.blit(4, 2, &big); // clipped to one pixel
        assert_eq!(&p.rgb[(2 * 5 + 4) * 3..], &[1, 2, 3]);
        assert!(Picture::from_rgb(2, 2, vec![0; 3]).is_err());
        // text in the embedded font: some pixels turn dark, none outside the text's box
        let mut t = Picture::filled(120, 40, WHITE);
        t.text(4, 4, "0.25", 20.0, BLACK);
        let dark = t.rgb.chunks(3).filter(|c| c[0] < 128).count();
        assert!(dark > 20, "{dark} dark pixels");
        let w = text_width("0.25", 20.0);
        assert!((20..80).contains(&w), "{w}");
        for y in 0..40 {
            for x in (4 + w + 4)..120 {
                assert_eq!(t.rgb[(y * 120 + x) * 3], 255, "ink at ({x}, {y})");
            }
        }
    }

    #[test]
    fn colour_bar_runs_black_to_white() {
        let bar = colour_bar(400, 2.0, "|a − b|");
        let px = |x: usize| &bar.rgb[(10 * bar.width + x) * 3..(10 * bar.width + x) * 3 + 3];
        assert_eq!(px(40), &[0, 0, 0]);
        assert_eq!(px(400 - 41), &[255, 255, 255]);
        let l = with_legend(&Picture::filled(10, 5, BLACK), 1.0, "x").unwrap();
        assert!(l.width >= 480);
    }

    /// Reference: the sizes by the rule (magnified to 480 wide unless a side would pass
    /// `MAX_LEGEND_SIDE`) and `legend_below`'s layout (at least 360 wide; a gap of 8 and the
    /// bar's 76 rows beneath).
    #[test]
    fn tall_heatmaps_are_magnified_within_the_side_limit() {
        let size = |w, h| {
            let l = with_legend(&Picture::filled(w, h, BLACK), 1.0, "x").unwrap();
            (l.width, l.height)
        };
        assert_eq!(size(16, 16), (480, 16 * 30 + 84));
        assert_eq!(size(2, 1000), (360, 1000 * 8 + 84)); // 8192 / 1000 = 8, not 240
        assert_eq!(size(1, 5000), (360, 5000 + 84)); // not 480 × 2 400 000
        assert_eq!(size(5000, 1), (5000, 1 + 84));
    }
}
