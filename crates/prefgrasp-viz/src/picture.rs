//! RGB pictures for figures: a pixel buffer, rectangles, lines, discs, text
//! in a built-in bitmap font, copying one picture into another, and PNG
//! encoding (the `png` crate).
//!
//! # Text
//!
//! Labels use a built-in 5 x 7 pixel font of the printable ASCII
//! characters (`' '..='~'`), each glyph in a 6 x 8 cell (one column and one
//! row of spacing; `g`, `j`, `p`, `q`, `y` and `,` use the eighth row),
//! scaled by an integer factor. Other characters draw as `?`. The glyphs
//! follow the familiar dot-matrix LCD character shapes. A TrueType
//! rasteriser would pull a font file and a shaping stack into a robotics
//! library for a handful of ASCII labels; this stays in 100 lines.

use std::path::Path;

use crate::error::{Result, VizError};

/// An sRGB colour, 8 bits per channel (serialised as `[r, g, b]`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub struct Rgb(pub [u8; 3]);

impl From<[u8; 3]> for Rgb {
    fn from(rgb: [u8; 3]) -> Self {
        Self(rgb)
    }
}

impl Rgb {
    /// White.
    pub const WHITE: Rgb = Rgb([255, 255, 255]);
    /// Black.
    pub const BLACK: Rgb = Rgb([0, 0, 0]);

    /// A colour from its channels.
    pub const fn new(r: u8, g: u8, b: u8) -> Self {
        Self([r, g, b])
    }

    /// The colour with every channel multiplied by `f` (clamped to
    /// `[0, 255]`, rounded to the nearest integer).
    pub fn scaled(self, f: f64) -> Self {
        Self(
            self.0
                .map(|c| (c as f64 * f).round().clamp(0.0, 255.0) as u8),
        )
    }

    /// The colour `t` of the way from `self` to `other` (`t` in `[0, 1]`).
    pub fn mix(self, other: Rgb, t: f64) -> Self {
        let t = t.clamp(0.0, 1.0);
        let mut out = [0u8; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let a = self.0[k] as f64;
            let b = other.0[k] as f64;
            *o = (a + (b - a) * t).round().clamp(0.0, 255.0) as u8;
        }
        Self(out)
    }
}

/// An RGB picture, row-major, top row first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Picture {
    width: usize,
    height: usize,
    pixels: Vec<Rgb>,
}

/// The width of one character cell of [`Picture::draw_text`] at scale 1 (pixels).
pub const GLYPH_ADVANCE: usize = 6;
/// The height of one character cell at scale 1 (pixels).
pub const GLYPH_HEIGHT: usize = 8;

impl Picture {
    /// A `width` x `height` picture filled with `colour`.
    ///
    /// # Errors
    /// [`VizError::InvalidSetting`] (`picture.width` / `picture.height`)
    /// for a zero side or one above [`prefgrasp_geometry::render::MAX_IMAGE_SIDE`].
    pub fn new(width: usize, height: usize, colour: Rgb) -> Result<Self> {
        for (field, v) in [("picture.width", width), ("picture.height", height)] {
            if v == 0 || v > prefgrasp_geometry::render::MAX_IMAGE_SIDE {
                return Err(VizError::InvalidSetting {
                    field,
                    reason: format!(
                        "{v} must be in 1..={}",
                        prefgrasp_geometry::render::MAX_IMAGE_SIDE
                    ),
                });
            }
        }
        Ok(Self {
            width,
            height,
            pixels: vec![colour; width * height],
        })
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixels, row-major.
    pub fn pixels(&self) -> &[Rgb] {
        &self.pixels
    }

    /// The colour at column `x`, row `y` (`None` outside).
    pub fn get(&self, x: usize, y: usize) -> Option<Rgb> {
        (x < self.width && y < self.height).then(|| self.pixels[y * self.width + x])
    }

    /// Sets the pixel at column `x`, row `y`; outside the picture, nothing.
    pub fn set(&mut self, x: i64, y: i64, colour: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = colour;
        }
    }

    /// Fills the rectangle of top-left corner `(x, y)` and size `w` x `h`
    /// (clipped to the picture).
    pub fn fill_rect(&mut self, x: i64, y: i64, w: usize, h: usize, colour: Rgb) {
        let x0 = x.clamp(0, self.width as i64) as usize;
        let y0 = y.clamp(0, self.height as i64) as usize;
        let x1 = x.saturating_add(w as i64).clamp(0, self.width as i64) as usize;
        let y1 = y.saturating_add(h as i64).clamp(0, self.height as i64) as usize;
        if x0 >= x1 {
            return;
        }
        for yy in y0..y1 {
            self.pixels[yy * self.width + x0..yy * self.width + x1].fill(colour);
        }
    }

    /// Draws the outline of a rectangle, `thickness` pixels wide, inside
    /// the rectangle of top-left corner `(x, y)` and size `w` x `h`.
    pub fn stroke_rect(
        &mut self,
        x: i64,
        y: i64,
        w: usize,
        h: usize,
        thickness: usize,
        colour: Rgb,
    ) {
        let t = thickness.min(w).min(h);
        self.fill_rect(x, y, w, t, colour);
        self.fill_rect(x, y + (h - t) as i64, w, t, colour);
        self.fill_rect(x, y, t, h, colour);
        self.fill_rect(x + (w - t) as i64, y, t, h, colour);
    }

    /// Fills the disc of centre `(cx, cy)` (pixel coordinates) and radius `r`.
    pub fn fill_disc(&mut self, cx: f64, cy: f64, r: f64, colour: Rgb) {
        if !(cx.is_finite() && cy.is_finite() && r.is_finite() && r > 0.0) {
            return;
        }
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 - cx, y as f64 - cy);
                if dx * dx + dy * dy <= r * r {
                    self.set(x, y, colour);
                }
            }
        }
    }

    /// Draws a ring (a disc's outline `width` pixels wide) of outer radius `r`.
    pub fn stroke_disc(&mut self, cx: f64, cy: f64, r: f64, width: f64, colour: Rgb) {
        if !(cx.is_finite() && cy.is_finite() && r.is_finite() && r > 0.0) {
            return;
        }
        let inner = (r - width).max(0.0);
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 - cx, y as f64 - cy);
                let d2 = dx * dx + dy * dy;
                if d2 <= r * r && d2 >= inner * inner {
                    self.set(x, y, colour);
                }
            }
        }
    }

    /// Draws a straight line `width` pixels wide from `a` to `b` (pixel
    /// coordinates).
    pub fn draw_line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, colour: Rgb) {
        let len = (b.0 - a.0).hypot(b.1 - a.1);
        if !len.is_finite() {
            return;
        }
        let n = (len.ceil() as usize).max(1);
        for k in 0..=n {
            let t = k as f64 / n as f64;
            let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
            self.fill_disc(x, y, 0.5 * width, colour);
        }
    }

    /// Copies `src` with its top-left corner at `(x, y)` (clipped).
    pub fn blit(&mut self, src: &Picture, x: i64, y: i64) {
        for sy in 0..src.height {
            let ty = y + sy as i64;
            if ty < 0 || ty >= self.height as i64 {
                continue;
            }
            for sx in 0..src.width {
                self.set(x + sx as i64, ty, src.pixels[sy * src.width + sx]);
            }
        }
    }

    /// The width in pixels of `text` drawn at `scale` by
    /// [`Picture::draw_text`] (without the trailing spacing column).
    pub fn text_width(text: &str, scale: usize) -> usize {
        let n = text.chars().count();
        (n * GLYPH_ADVANCE).saturating_sub(1) * scale
    }

    /// Draws `text` with its top-left corner at `(x, y)`, each font pixel a
    /// `scale` x `scale` square (scale 0 draws nothing). Returns the x just
    /// after the last character cell.
    pub fn draw_text(&mut self, x: i64, y: i64, text: &str, scale: usize, colour: Rgb) -> i64 {
        let s = scale as i64;
        let mut cx = x;
        for ch in text.chars() {
            let glyph = glyph(ch);
            for (col, bits) in glyph.iter().enumerate() {
                for row in 0..GLYPH_HEIGHT {
                    if bits >> row & 1 == 1 {
                        self.fill_rect(
                            cx + col as i64 * s,
                            y + row as i64 * s,
                            scale,
                            scale,
                            colour,
                        );
                    }
                }
            }
            cx += GLYPH_ADVANCE as i64 * s;
        }
        cx
    }

    /// The picture encoded as an 8-bit RGB PNG.
    ///
    /// # Errors
    /// [`VizError::Png`] if the encoder fails (not expected for a
    /// valid picture).
    pub fn to_png(&self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.width as u32, self.height as u32);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            // figures are flat colour regions: the fast deflate compresses
            // them nearly as well at a fraction of the time
            enc.set_compression(png::Compression::Fast);
            let mut w = enc.write_header().map_err(|e| VizError::Png {
                message: e.to_string(),
            })?;
            let data: Vec<u8> = self.pixels.iter().flat_map(|p| p.0).collect();
            w.write_image_data(&data).map_err(|e| VizError::Png {
                message: e.to_string(),
            })?;
            w.finish().map_err(|e| VizError::Png {
                message: e.to_string(),
            })?;
        }
        Ok(out)
    }

    /// Writes the picture to `path` as a PNG.
    ///
    /// # Errors
    /// [`VizError::Png`] from the encoder, [`VizError::Io`]
    /// naming the path when the file cannot be written.
    pub fn write_png(&self, path: impl AsRef<Path>) -> Result<()> {
        let bytes = self.to_png()?;
        std::fs::write(path.as_ref(), bytes).map_err(|e| VizError::Io {
            path: path.as_ref().display().to_string(),
            message: e.to_string(),
        })
    }
}

/// The glyph of `ch`: five columns, bit 0 the top row.
fn glyph(ch: char) -> [u8; 5] {
    let c = ch as u32;
    let i = if (0x20..=0x7e).contains(&c) {
        (c - 0x20) as usize
    } else {
        ('?' as u32 - 0x20) as usize
    };
    FONT[i]
}

/// Printable ASCII `' '..='~'`, five columns each, bit 0 the top row.
const FONT: [[u8; 5]; 95] = [
    [0x00, 0x00, 0x00, 0x00, 0x00], // ' '
    [0x00, 0x00, 0x5F, 0x00, 0x00], // !
    [0x00, 0x07, 0x00, 0x07, 0x00], // "
    [0x14, 0x7F, 0x14, 0x7F, 0x14], // #
    [0x24, 0x2A, 0x7F, 0x2A, 0x12], // $
    [0x23, 0x13, 0x08, 0x64, 0x62], // %
    [0x36, 0x49, 0x56, 0x20, 0x50], // &
    [0x00, 0x00, 0x07, 0x00, 0x00], // '
    [0x00, 0x1C, 0x22, 0x41, 0x00], // (
    [0x00, 0x41, 0x22, 0x1C, 0x00], // )
    [0x2A, 0x1C, 0x7F, 0x1C, 0x2A], // *
    [0x08, 0x08, 0x3E, 0x08, 0x08], // +
    [0x00, 0x80, 0x60, 0x00, 0x00], // ,
    [0x08, 0x08, 0x08, 0x08, 0x08], // -
    [0x00, 0x60, 0x60, 0x00, 0x00], // .
    [0x20, 0x10, 0x08, 0x04, 0x02], // /
    [0x3E, 0x51, 0x49, 0x45, 0x3E], // 0
    [0x00, 0x42, 0x7F, 0x40, 0x00], // 1
    [0x62, 0x51, 0x49, 0x49, 0x46], // 2
    [0x22, 0x41, 0x49, 0x49, 0x36], // 3
    [0x18, 0x14, 0x12, 0x7F, 0x10], // 4
    [0x27, 0x45, 0x45, 0x45, 0x39], // 5
    [0x3C, 0x4A, 0x49, 0x49, 0x30], // 6
    [0x01, 0x71, 0x09, 0x05, 0x03], // 7
    [0x36, 0x49, 0x49, 0x49, 0x36], // 8
    [0x06, 0x49, 0x49, 0x29, 0x1E], // 9
    [0x00, 0x36, 0x36, 0x00, 0x00], // :
    [0x00, 0x56, 0x36, 0x00, 0x00], // ;
    [0x08, 0x14, 0x22, 0x41, 0x00], // <
    [0x14, 0x14, 0x14, 0x14, 0x14], // =
    [0x00, 0x41, 0x22, 0x14, 0x08], // >
    [0x02, 0x01, 0x51, 0x09, 0x06], // ?
    [0x3E, 0x41, 0x5D, 0x55, 0x1E], // @
    [0x7E, 0x11, 0x11, 0x11, 0x7E], // A
    [0x7F, 0x49, 0x49, 0x49, 0x36], // B
    [0x3E, 0x41, 0x41, 0x41, 0x22], // C
    [0x7F, 0x41, 0x41, 0x22, 0x1C], // D
    [0x7F, 0x49, 0x49, 0x49, 0x41], // E
    [0x7F, 0x09, 0x09, 0x09, 0x01], // F
    [0x3E, 0x41, 0x49, 0x49, 0x7A], // G
    [0x7F, 0x08, 0x08, 0x08, 0x7F], // H
    [0x00, 0x41, 0x7F, 0x41, 0x00], // I
    [0x20, 0x40, 0x41, 0x3F, 0x01], // J
    [0x7F, 0x08, 0x14, 0x22, 0x41], // K
    [0x7F, 0x40, 0x40, 0x40, 0x40], // L
    [0x7F, 0x02, 0x0C, 0x02, 0x7F], // M
    [0x7F, 0x04, 0x08, 0x10, 0x7F], // N
    [0x3E, 0x41, 0x41, 0x41, 0x3E], // O
    [0x7F, 0x09, 0x09, 0x09, 0x06], // P
    [0x3E, 0x41, 0x51, 0x21, 0x5E], // Q
    [0x7F, 0x09, 0x19, 0x29, 0x46], // R
    [0x46, 0x49, 0x49, 0x49, 0x31], // S
    [0x01, 0x01, 0x7F, 0x01, 0x01], // T
    [0x3F, 0x40, 0x40, 0x40, 0x3F], // U
    [0x1F, 0x20, 0x40, 0x20, 0x1F], // V
    [0x3F, 0x40, 0x38, 0x40, 0x3F], // W
    [0x63, 0x14, 0x08, 0x14, 0x63], // X
    [0x07, 0x08, 0x70, 0x08, 0x07], // Y
    [0x61, 0x51, 0x49, 0x45, 0x43], // Z
    [0x00, 0x7F, 0x41, 0x41, 0x00], // [
    [0x02, 0x04, 0x08, 0x10, 0x20], // backslash
    [0x00, 0x41, 0x41, 0x7F, 0x00], // ]
    [0x04, 0x02, 0x01, 0x02, 0x04], // ^
    [0x40, 0x40, 0x40, 0x40, 0x40], // _
    [0x00, 0x01, 0x02, 0x04, 0x00], // `
    [0x20, 0x54, 0x54, 0x54, 0x78], // a
    [0x7F, 0x48, 0x44, 0x44, 0x38], // b
    [0x38, 0x44, 0x44, 0x44, 0x20], // c
    [0x38, 0x44, 0x44, 0x48, 0x7F], // d
    [0x38, 0x54, 0x54, 0x54, 0x18], // e
    [0x08, 0x7E, 0x09, 0x01, 0x02], // f
    [0x18, 0xA4, 0xA4, 0xA4, 0x7C], // g
    [0x7F, 0x08, 0x04, 0x04, 0x78], // h
    [0x00, 0x44, 0x7D, 0x40, 0x00], // i
    [0x40, 0x80, 0x84, 0x7D, 0x00], // j
    [0x7F, 0x10, 0x28, 0x44, 0x00], // k
    [0x00, 0x41, 0x7F, 0x40, 0x00], // l
    [0x7C, 0x04, 0x18, 0x04, 0x78], // m
    [0x7C, 0x08, 0x04, 0x04, 0x78], // n
    [0x38, 0x44, 0x44, 0x44, 0x38], // o
    [0xFC, 0x24, 0x24, 0x24, 0x18], // p
    [0x18, 0x24, 0x24, 0x24, 0xFC], // q
    [0x7C, 0x08, 0x04, 0x04, 0x08], // r
    [0x48, 0x54, 0x54, 0x54, 0x20], // s
    [0x04, 0x3F, 0x44, 0x40, 0x20], // t
    [0x3C, 0x40, 0x40, 0x20, 0x7C], // u
    [0x1C, 0x20, 0x40, 0x20, 0x1C], // v
    [0x3C, 0x40, 0x30, 0x40, 0x3C], // w
    [0x44, 0x28, 0x10, 0x28, 0x44], // x
    [0x1C, 0xA0, 0xA0, 0xA0, 0x7C], // y
    [0x44, 0x64, 0x54, 0x4C, 0x44], // z
    [0x00, 0x08, 0x36, 0x41, 0x00], // {
    [0x00, 0x00, 0x7F, 0x00, 0x00], // |
    [0x00, 0x41, 0x36, 0x08, 0x00], // }
    [0x08, 0x04, 0x08, 0x10, 0x08], // ~
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_sets_the_glyph_pixels_and_nothing_else() {
        let mut p = Picture::new(40, 12, Rgb::WHITE).expect("picture");
        let end = p.draw_text(1, 1, "I-", 1, Rgb::BLACK);
        assert_eq!(end, 1 + 2 * GLYPH_ADVANCE as i64);
        // `I`: its middle column (x = 1 + 2) is set on rows 0..7
        for row in 0..7 {
            assert_eq!(p.get(3, 1 + row), Some(Rgb::BLACK), "row {row}");
        }
        assert_eq!(p.get(3, 8), Some(Rgb::WHITE));
        // `-`: row 3 of the second cell
        assert_eq!(p.get(7, 4), Some(Rgb::BLACK));
        assert_eq!(p.get(7, 3), Some(Rgb::WHITE));
        assert_eq!(Picture::text_width("I-", 2), 22);
    }

    #[test]
    fn png_round_trips_through_the_decoder() {
        let mut p = Picture::new(7, 5, Rgb::new(10, 20, 30)).expect("picture");
        p.set(6, 4, Rgb::new(200, 100, 50));
        let bytes = p.to_png().expect("png");
        let dec = png::Decoder::new(std::io::Cursor::new(bytes));
        let mut r = dec.read_info().expect("info");
        let mut buf = vec![0; r.output_buffer_size().expect("size")];
        let info = r.next_frame(&mut buf).expect("frame");
        assert_eq!((info.width, info.height), (7, 5));
        assert_eq!(&buf[0..3], &[10, 20, 30]);
        let last = (4 * 7 + 6) * 3;
        assert_eq!(&buf[last..last + 3], &[200, 100, 50]);
    }

    #[test]
    fn drawing_outside_is_clipped() {
        let mut p = Picture::new(10, 6, Rgb::WHITE).expect("picture");
        p.fill_rect(12, 2, 5, 5, Rgb::BLACK);
        p.fill_rect(-20, -20, 5, 5, Rgb::BLACK);
        p.draw_text(8, 0, "long text off the edge", 3, Rgb::BLACK);
        p.fill_disc(-100.0, 3.0, 4.0, Rgb::BLACK);
        p.fill_rect(-2, -2, 4, 4, Rgb::BLACK);
        assert_eq!(p.get(1, 1), Some(Rgb::BLACK));
        assert_eq!(p.get(2, 2), Some(Rgb::WHITE));
        assert_eq!(p.get(5, 5), Some(Rgb::WHITE));
    }

    #[test]
    fn zero_size_pictures_are_named_errors() {
        let e = Picture::new(0, 4, Rgb::WHITE).expect_err("zero width");
        assert!(e.to_string().contains("picture.width"), "{e}");
    }
}
