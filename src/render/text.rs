//! Text on a pixmap from the public-domain 8x8 bitmap font of the `font8x8` crate: each set bit
//! becomes a filled square of `scale` pixels.

use font8x8::{UnicodeFonts, BASIC_FONTS};
use tiny_skia::{Color, Paint, Pixmap, Rect, Transform};

/// Width in pixels of `text` drawn at `scale`.
pub fn text_width(text: &str, scale: f32) -> f32 {
    8.0 * scale * text.chars().count() as f32
}

/// Draws `text` with its top-left corner at (x, y); characters outside the font show as blanks.
pub fn draw_text(pixmap: &mut Pixmap, x: f32, y: f32, scale: f32, text: &str, color: Color) {
    let mut paint = Paint::default();
    paint.set_color(color);
    paint.anti_alias = false;
    for (k, c) in text.chars().enumerate() {
        let Some(rows) = BASIC_FONTS.get(c) else {
            continue;
        };
        let x0 = x + 8.0 * scale * k as f32;
        for (row, bits) in rows.iter().enumerate() {
            for col in 0..8 {
                // bit 0 is the leftmost pixel
                if bits & (1 << col) != 0 {
                    let px = x0 + col as f32 * scale;
                    let py = y + row as f32 * scale;
                    if let Some(r) = Rect::from_xywh(px, py, scale, scale) {
                        pixmap.fill_rect(r, &paint, Transform::identity(), None);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The glyph '1' of font8x8 has its stem in columns 2-3: drawn at scale 1 those pixels are
    /// set and a pixel of an empty column is not.
    #[test]
    fn draws_the_glyph_bits() {
        let mut p = Pixmap::new(16, 8).unwrap();
        draw_text(&mut p, 0.0, 0.0, 1.0, "1", Color::BLACK);
        let alpha = |x: u32, y: u32| p.pixel(x, y).unwrap().alpha();
        let rows = BASIC_FONTS.get('1').unwrap();
        for (y, bits) in rows.iter().enumerate() {
            for x in 0..8 {
                assert_eq!(alpha(x, y as u32) > 0, bits & (1 << x) != 0, "({x}, {y})");
            }
        }
        assert_eq!(text_width("abc", 2.0), 48.0);
    }
}
