//! A small RGB raster: pixels, lines, rectangles and a 5×7 bitmap font for labels, saved as PNG.
use super::font;
use anyhow::{Context, Result};
use std::path::Path;

pub type Rgb = [u8; 3];
/// Distinct line colours for plots with several series, in the order they are used.
pub const PALETTE: [Rgb; 6] = [[40, 110, 200], [210, 50, 40], [60, 160, 80], [150, 80, 190], [230, 140, 20], [90, 90, 90]];

pub struct Canvas {
    pub w: usize,
    pub h: usize,
    px: Vec<u8>,
}

impl Canvas {
    pub fn new(w: usize, h: usize, bg: Rgb) -> Self {
        Self { w, h, px: bg.iter().copied().cycle().take(w * h * 3).collect() }
    }

    pub fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = (y as usize * self.w + x as usize) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    pub fn fill_rect(&mut self, x0: i64, y0: i64, x1: i64, y1: i64, c: Rgb) {
        for y in y0.min(y1)..=y0.max(y1) {
            for x in x0.min(x1)..=x0.max(x1) {
                self.set(x, y, c);
            }
        }
    }

    /// A line `width` pixels thick (Bresenham, stamped with a square brush).
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), width: i64, c: Rgb) {
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()).ceil() as i64).max(1);
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = ((x0 + t * (x1 - x0)).round() as i64, (y0 + t * (y1 - y0)).round() as i64);
            self.fill_rect(x - width / 2, y - width / 2, x + (width - 1) / 2, y + (width - 1) / 2, c);
        }
    }

    /// Text in the 5×7 font (`report::font`), `scale` pixels per font pixel, left to right from
    /// its top-left corner (x, y); a character the font lacks draws a hollow box.
    pub fn text(&mut self, x: i64, y: i64, s: &str, scale: i64, c: Rgb) {
        self.glyphs(s, scale, c, |k, col, row| (x + (k * 6 + col) * scale, y + row * scale));
    }

    /// Text turned a quarter left (read bottom to top), its first character's bottom-left
    /// corner at (x, y): a y-axis label.
    pub fn text_up(&mut self, x: i64, y: i64, s: &str, scale: i64, c: Rgb) {
        self.glyphs(s, scale, c, |k, col, row| (x + row * scale, y - (k * 6 + col + 1) * scale));
    }

    /// Draws each set font pixel (character k, column, row) where `at` puts it.
    fn glyphs(&mut self, s: &str, scale: i64, c: Rgb, at: impl Fn(i64, i64, i64) -> (i64, i64)) {
        for (k, ch) in s.chars().enumerate() {
            let rows = font::glyph(ch).unwrap_or(font::MISSING);
            for (r, bits) in rows.iter().enumerate() {
                for col in 0..5 {
                    if bits >> (4 - col) & 1 == 1 {
                        let (px, py) = at(k as i64, col, r as i64);
                        self.fill_rect(px, py, px + scale - 1, py + scale - 1, c);
                    }
                }
            }
        }
    }

    pub fn text_width(s: &str, scale: i64) -> i64 {
        s.chars().count() as i64 * 6 * scale
    }

    pub fn save_png(&self, path: &Path) -> Result<()> {
        write_rgb_png(&self.px, self.w, self.h, path)
    }
}

pub fn write_rgb_png(rgb: &[u8], w: usize, h: usize, path: &Path) -> Result<()> {
    let file = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().context("writing PNG header")?;
    writer.write_image_data(rgb).context("writing PNG data")?;
    Ok(())
}
