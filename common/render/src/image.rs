//! The rendered picture: 8-bit sRGB pixels, and its PNG bytes.

use crate::error::RenderError;

/// Row-major 8-bit RGB pixels, top row first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    /// `3 * width * height` bytes.
    pub pixels: Vec<u8>,
}

impl RgbImage {
    /// The pixel at column `x`, row `y` (0 = top).
    pub fn pixel(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y as usize * self.width as usize + x as usize);
        [self.pixels[i], self.pixels[i + 1], self.pixels[i + 2]]
    }

    /// The PNG file bytes: 8-bit RGB, fast (fdeflate) compression, the Paeth filter on every row (adaptive
    /// filtering tries all five per row and made a third of the encoding time for 2 % smaller files), no
    /// metadata: the same pixels always give the same bytes.
    pub fn to_png(&self) -> Result<Vec<u8>, RenderError> {
        let mut out = Vec::with_capacity(self.pixels.len() / 4);
        let err = |e: png::EncodingError| RenderError::Png(e.to_string());
        {
            let mut enc = png::Encoder::new(&mut out, self.width, self.height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            enc.set_filter(png::FilterType::Paeth);
            enc.set_adaptive_filter(png::AdaptiveFilterType::NonAdaptive);
            let mut w = enc.write_header().map_err(err)?;
            w.write_image_data(&self.pixels).map_err(err)?;
            w.finish().map_err(err)?;
        }
        Ok(out)
    }
}
