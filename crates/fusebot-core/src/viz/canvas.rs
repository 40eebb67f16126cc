//! An RGB drawing surface with rectangles and text.

use super::font;
use crate::image::RgbImage;

/// An RGB image being drawn; (x, y) = (column, row) from the top left.
#[derive(Debug, Clone)]
pub struct Canvas {
    image: RgbImage,
}

impl Canvas {
    /// A canvas filled with `background`.
    pub fn new(width: usize, height: usize, background: [u8; 3]) -> Self {
        let mut image = RgbImage::black(width, height);
        for y in 0..height {
            for x in 0..width {
                image.set(x, y, background);
            }
        }
        Self { image }
    }

    /// Sets one pixel; outside the canvas is ignored.
    pub fn put(&mut self, x: usize, y: usize, rgb: [u8; 3]) {
        if x < self.image.width() && y < self.image.height() {
            self.image.set(x, y, rgb);
        }
    }

    /// Fills a rectangle (clipped to the canvas).
    pub fn fill(&mut self, x: usize, y: usize, w: usize, h: usize, rgb: [u8; 3]) {
        for yy in y..y + h {
            for xx in x..x + w {
                self.put(xx, yy, rgb);
            }
        }
    }

    /// Draws a one-pixel rectangle outline.
    pub fn outline(&mut self, x: usize, y: usize, w: usize, h: usize, rgb: [u8; 3]) {
        if w == 0 || h == 0 {
            return;
        }
        self.fill(x, y, w, 1, rgb);
        self.fill(x, y + h - 1, w, 1, rgb);
        self.fill(x, y, 1, h, rgb);
        self.fill(x + w - 1, y, 1, h, rgb);
    }

    /// Writes text with its top-left corner at (x, y), each font cell `scale` pixels.
    pub fn text(&mut self, x: usize, y: usize, text: &str, scale: usize, rgb: [u8; 3]) {
        font::layout(text, |cx, cy| {
            self.fill(x + cx * scale, y + cy * scale, scale, scale, rgb)
        });
    }

    /// Width in pixels of `text` at `scale`.
    pub fn text_width(text: &str, scale: usize) -> usize {
        font::width(text) * scale
    }

    /// The finished image.
    pub fn into_image(self) -> RgbImage {
        self.image
    }
}
