//! Text labels on rendered sheets, drawn with the DejaVu Sans font through ab_glyph.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use glam::Vec4;

/// Height of a label strip in pixels.
pub const LABEL_HEIGHT: usize = 22;
/// Text size in pixels.
const TEXT_PX: f32 = 15.0;

/// Draws `text` in white into strips of [`LABEL_HEIGHT`] pixels starting at (x0, y0) of an
/// opaque RGBA buffer `width` pixels wide, one strip per line (`\n` starts the next).
/// Glyphs are anti-aliased by coverage.
pub fn draw_label(pixels: &mut [Vec4], width: usize, x0: usize, y0: usize, text: &str) {
    for (n, line) in text.lines().enumerate() {
        draw_line(pixels, width, x0, y0 + n * LABEL_HEIGHT, line);
    }
}

/// One line of [`draw_label`].
fn draw_line(pixels: &mut [Vec4], width: usize, x0: usize, y0: usize, text: &str) {
    let font = FontRef::try_from_slice(dejavu::sans::regular()).expect("the bundled font parses");
    let scaled = font.as_scaled(PxScale::from(TEXT_PX));
    let height = pixels.len() / width;
    let baseline = y0 as f32 + (LABEL_HEIGHT as f32 + scaled.ascent() + scaled.descent()) * 0.5;
    let mut caret = x0 as f32;
    let mut previous = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = previous {
            caret += scaled.kern(p, id);
        }
        let glyph = id.with_scale_and_position(TEXT_PX, ab_glyph::point(caret, baseline));
        caret += scaled.h_advance(id);
        previous = Some(id);
        let Some(outline) = font.outline_glyph(glyph) else { continue };
        let bounds = outline.px_bounds();
        outline.draw(|gx, gy, coverage| {
            let x = bounds.min.x as i64 + gx as i64;
            let y = bounds.min.y as i64 + gy as i64;
            if x < 0 || y < 0 || x as usize >= width || y as usize >= height {
                return;
            }
            let p = &mut pixels[y as usize * width + x as usize];
            let c = coverage.clamp(0.0, 1.0);
            *p = (p.truncate() * (1.0 - c) + glam::Vec3::ONE * c).extend(1.0);
        });
    }
}
