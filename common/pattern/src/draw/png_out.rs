//! PNG raster of a laid-out drawing: tiny-skia for the anti-aliased outlines, a bundled bitmap font for labels,
//! white background, the SVG's pixel size.

use super::layout::{Drawing, PathCmd, PANEL_FILL};
use noto_sans_mono_bitmap::{get_raster, FontWeight, RasterHeight};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// Canvas side limit: a pattern wider than this (in px) is a unit error upstream, not something to allocate.
const MAX_SIDE_PX: u32 = 16_384;

thread_local! {
    /// The canvas of the last drawing on this thread, reused: a fresh 2 MB canvas per design cost its zeroing
    /// and a page fault per 4 KiB (a twentieth of `garmentfarm sample`'s whole-process time).
    static CANVAS: std::cell::RefCell<Vec<u8>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl Drawing {
    /// RGBA8 pixels (opaque) of the drawing, or `None` if the canvas is empty or absurdly large.
    pub fn rasterise(&self) -> Option<Pixmap> {
        let mut pm = self.canvas(Vec::new())?;
        pm.fill(Color::WHITE);
        self.draw(&mut pm);
        Some(pm)
    }

    /// A canvas of the drawing's size on the memory of `buf` (its contents are left as they are).
    fn canvas(&self, mut buf: Vec<u8>) -> Option<Pixmap> {
        let (w, h) = (self.width.ceil() as u32, self.height.ceil() as u32);
        if w == 0 || h == 0 || w > MAX_SIDE_PX || h > MAX_SIDE_PX {
            return None;
        }
        buf.resize(w as usize * h as usize * 4, 0);
        Pixmap::from_vec(buf, tiny_skia::IntSize::from_wh(w, h)?)
    }

    /// The pixel boxes `[x0, y0, x1, y1)` outside which drawing leaves the white canvas untouched: each
    /// panel's outline box (a Bezier curve stays inside its control points) and each label's, widened by
    /// `INK_PAD_PX`, clipped to the canvas.
    fn ink_boxes(&self, w: u32, h: u32) -> Vec<[usize; 4]> {
        let mut boxes = Vec::with_capacity(self.panels.len() * 2);
        let mut add = |x0: f64, y0: f64, x1: f64, y1: f64| {
            let pad = INK_PAD_PX;
            let cx = |x: f64| x.clamp(0.0, w as f64) as usize;
            let cy = |y: f64| y.clamp(0.0, h as f64) as usize;
            let b = [cx((x0 - pad).floor()), cy((y0 - pad).floor()), cx((x1 + pad).ceil()), cy((y1 + pad).ceil())];
            if b[0] < b[2] && b[1] < b[3] {
                boxes.push(b);
            }
        };
        for p in &self.panels {
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            let mut take = |v: &crate::math::Vec2| {
                lo = [lo[0].min(v.x), lo[1].min(v.y)];
                hi = [hi[0].max(v.x), hi[1].max(v.y)];
            };
            for c in &p.path {
                match c {
                    PathCmd::Move(a) | PathCmd::Line(a) => take(a),
                    PathCmd::Quad(c, a) => [c, a].into_iter().for_each(&mut take),
                    PathCmd::Cubic(c, e, a) => [c, e, a].into_iter().for_each(&mut take),
                }
            }
            if lo[0].is_finite() && hi[0].is_finite() && lo[1].is_finite() && hi[1].is_finite() {
                add(lo[0], lo[1], hi[0], hi[1]);
            } else {
                // Not a finite outline: no box can bound what tiny-skia does with it.
                add(0.0, 0.0, w as f64, h as f64);
            }
            for l in &p.labels {
                let (size, _) = text_size(l.size_px);
                let line = size.val() as f64;
                let width: usize = l.text.chars().map(|ch| glyph(ch, size).map_or(0, |r| r.width())).sum();
                // `draw_text`: the glyph boxes start at the rounded pen and 0.8 of a line above the baseline.
                add(l.at.x, l.at.y - 0.8 * line, l.at.x + width as f64, l.at.y + 0.2 * line);
            }
        }
        boxes
    }

    /// Draw the panels and labels on a canvas whose ink boxes are white.
    fn draw(&self, pm: &mut Pixmap) {
        let mut fill = Paint { anti_alias: true, ..Paint::default() };
        let [r, g, b] = PANEL_FILL;
        fill.set_color_rgba8(r, g, b, 255);
        let mut ink = Paint { anti_alias: true, ..Paint::default() };
        ink.set_color_rgba8(0, 0, 0, 255);
        let stroke = Stroke { width: 1.0, ..Stroke::default() };
        for p in &self.panels {
            let mut pb = PathBuilder::new();
            for c in &p.path {
                match c {
                    PathCmd::Move(a) => pb.move_to(a.x as f32, a.y as f32),
                    PathCmd::Line(a) => pb.line_to(a.x as f32, a.y as f32),
                    PathCmd::Quad(c, a) => pb.quad_to(c.x as f32, c.y as f32, a.x as f32, a.y as f32),
                    PathCmd::Cubic(c, e, a) => {
                        pb.cubic_to(c.x as f32, c.y as f32, e.x as f32, e.y as f32, a.x as f32, a.y as f32)
                    }
                }
            }
            pb.close();
            if let Some(path) = pb.finish() {
                pm.fill_path(&path, &fill, FillRule::Winding, Transform::identity(), None);
                pm.stroke_path(&path, &ink, &stroke, Transform::identity(), None);
            }
            for l in &p.labels {
                draw_text(pm, &l.text, l.at.x, l.at.y, l.rgb, l.size_px);
            }
        }
    }

    /// PNG bytes (8-bit RGB, `Sub` filter, fdeflate): the bytes the `png` crate's `write_image_data` writes
    /// with `Compression::Fast` (tested against it), made in one pass over the canvas. Going through the crate
    /// needs the whole RGB image first, and the RGBA-to-RGB copy, the filter pass and their buffers were a
    /// fifth of `garmentfarm sample`'s whole-process time.
    ///
    /// Only the ink boxes are made white, drawn on and read back; every other pixel is white by
    /// construction. Most of a pattern's canvas is margins and gaps between panels, and filling and reading
    /// a 2 MB canvas through memory was a fifth of the whole-process time.
    pub fn to_png(&self) -> Option<Vec<u8>> {
        let canvas = CANVAS.with(|c| std::mem::take(&mut *c.borrow_mut()));
        let mut pm = self.canvas(canvas)?;
        let (w, h) = (pm.width(), pm.height());
        let boxes = self.ink_boxes(w, h);
        let stride = w as usize * 4;
        let data = pm.data_mut();
        for b in &boxes {
            for y in b[1]..b[3] {
                data[y * stride + b[0] * 4..y * stride + b[2] * 4].fill(255);
            }
        }
        self.draw(&mut pm);
        // The RGB row is white outside the boxes: only what the last row wrote is made white again.
        let mut written: Vec<(usize, usize)> = Vec::new();
        let mut first = true;
        let out = encode_png_rows(w, h, |y, rgb| {
            if std::mem::take(&mut first) || y == 0 {
                rgb.fill(255);
                written.clear();
            }
            for (a, b) in written.drain(..) {
                rgb[a * 3..b * 3].fill(255);
            }
            let row = &pm.data()[y * stride..(y + 1) * stride];
            for b in boxes.iter().filter(|b| (b[1]..b[3]).contains(&y)) {
                rgba_row_to_rgb(&row[b[0] * 4..b[2] * 4], &mut rgb[b[0] * 3..b[2] * 3]);
                written.push((b[0], b[2]));
            }
        });
        CANVAS.with(|c| *c.borrow_mut() = pm.take());
        out
    }
}

/// How far past a panel's outline box or a label's glyph boxes drawing may reach (px): the anti-aliased
/// hairline outline and fill edges reach 1 px, a miter join of the 1 px stroke at most 2 (limit 4 x half
/// the width); 4 leaves room.
const INK_PAD_PX: f64 = 4.0;

/// The bitmap font size standing in for an SVG font size, and its line height (px).
fn text_size(size_px: u32) -> (RasterHeight, f64) {
    let size = if size_px >= 24 { RasterHeight::Size24 } else { RasterHeight::Size20 };
    (size, size.val() as f64)
}

fn glyph(ch: char, size: RasterHeight) -> Option<noto_sans_mono_bitmap::RasterizedChar> {
    get_raster(ch, FontWeight::Regular, size).or_else(|| get_raster('?', FontWeight::Regular, size))
}

/// Opaque RGBA8 rows to the RGB bytes of a PNG row, `out.len() / 3` pixels. Four pixels at a time as one
/// 128-bit word: the byte shuffle a pixel-by-pixel copy does not vectorise.
fn rgba_row_to_rgb(rgba: &[u8], out: &mut [u8]) {
    let mut src = rgba.chunks_exact(16);
    let mut dst = out.chunks_exact_mut(12);
    for (s, d) in (&mut src).zip(&mut dst) {
        let v = u128::from_le_bytes(s.try_into().expect("16 bytes"));
        const M: u128 = 0xff_ffff;
        let packed = (v & M) | ((v >> 8) & (M << 24)) | ((v >> 16) & (M << 48)) | ((v >> 24) & (M << 72));
        d.copy_from_slice(&packed.to_le_bytes()[..12]);
    }
    for (s, d) in src.remainder().chunks_exact(4).zip(dst.into_remainder().chunks_exact_mut(3)) {
        d.copy_from_slice(&s[..3]);
    }
}

/// The PNG of RGB rows (`row(y, out)` writes row y; each is asked for once, or twice for the stored
/// fallback) as `png::Encoder` with `Compression::Fast` and `FilterType::Sub` writes that image: header by the
/// crate, one zlib stream from `fdeflate` fed row by row (filter byte + filtered row per call, as the crate
/// feeds it, since the stream depends on how it is fed), the crate's stored-only fallback when deflate would
/// be larger, IDAT chunks of at most 2^31 - 1 bytes.
fn encode_png_rows(width: u32, height: u32, mut row: impl FnMut(usize, &mut [u8])) -> Option<Vec<u8>> {
    let row_len = width as usize * 3;
    if row_len == 0 || height == 0 {
        return None;
    }
    let mut rgb = vec![0u8; row_len];
    let mut filtered = vec![0u8; row_len + 1];
    // Filter type 1 (Sub, SPEC PNG 9.2): each byte minus the byte 3 before it (one pixel left).
    filtered[0] = 1;
    // Sized for a mostly white drawing (about a tenth of the raw size), so it rarely grows.
    let mut deflate =
        fdeflate::Compressor::new(std::io::Cursor::new(Vec::with_capacity(row_len * height as usize / 8))).ok()?;
    for y in 0..height as usize {
        row(y, &mut rgb);
        let f = &mut filtered[1..];
        f[..3].copy_from_slice(&rgb[..3]);
        for ((o, &a), &b) in f[3..].iter_mut().zip(&rgb[3..]).zip(&rgb[..row_len - 3]) {
            *o = a.wrapping_sub(b);
        }
        deflate.write_data(&filtered).ok()?;
    }
    let mut zlib = deflate.finish().ok()?.into_inner();
    if zlib.len() > fdeflate::StoredOnlyCompressor::<()>::compressed_size((row_len + 1) * height as usize) {
        // The crate's fallback: unfiltered rows, stored.
        let mut stored = fdeflate::StoredOnlyCompressor::new(std::io::Cursor::new(Vec::new())).ok()?;
        for y in 0..height as usize {
            row(y, &mut rgb);
            stored.write_data(&[0]).ok()?;
            stored.write_data(&rgb).ok()?;
        }
        zlib = stored.finish().ok()?.into_inner();
    }
    let mut out = Vec::with_capacity(zlib.len() + 64);
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().ok()?;
        for chunk in zlib.chunks(i32::MAX as usize) {
            w.write_chunk(png::chunk::IDAT, chunk).ok()?;
        }
        w.finish().ok()?;
    }
    Some(out)
}

/// Alpha-blend a label with its baseline at y (font sizes 24 and 20 stand in for SVG's 25 and 20). Public for
/// the other pictures with text (the dataset contact sheets), so there is one bundled font and one text routine.
pub fn draw_text(pm: &mut Pixmap, text: &str, x: f64, y: f64, rgb: [u8; 3], size_px: u32) {
    let (size, h) = text_size(size_px);
    let (w, ph) = (pm.width() as i64, pm.height() as i64);
    let data = pm.data_mut();
    let mut pen = x;
    for ch in text.chars() {
        let Some(raster) = glyph(ch, size) else { continue };
        // The raster box spans the full line height; its baseline sits about 0.8 of the way down.
        let top = (y - 0.8 * h).round() as i64;
        let left = pen.round() as i64;
        for (ry, row) in raster.raster().iter().enumerate() {
            for (rx, &a) in row.iter().enumerate() {
                let (px, py) = (left + rx as i64, top + ry as i64);
                if a == 0 || px < 0 || py < 0 || px >= w || py >= ph {
                    continue;
                }
                let i = ((py * w + px) * 4) as usize;
                let a = a as u32;
                for c in 0..3 {
                    data[i + c] = ((data[i + c] as u32 * (255 - a) + rgb[c] as u32 * a) / 255) as u8;
                }
            }
        }
        pen += raster.width() as f64;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`encode_png_rows`] of opaque RGBA8 pixels.
    fn encode_rgb_png(rgba: &[u8], width: u32, height: u32) -> Option<Vec<u8>> {
        let stride = width as usize * 4;
        if rgba.len() != stride * height as usize {
            return None;
        }
        encode_png_rows(width, height, |y, rgb| rgba_row_to_rgb(&rgba[y * stride..(y + 1) * stride], rgb))
    }

    /// The bytes of the `png` crate's own encoder for the same pixels and settings.
    fn crate_png(rgba: &[u8], w: u32, h: u32) -> Vec<u8> {
        let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| p[..3].to_vec()).collect();
        let mut out = Vec::new();
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        enc.set_filter(png::FilterType::Sub);
        let mut wr = enc.write_header().unwrap();
        wr.write_image_data(&rgb).unwrap();
        wr.finish().unwrap();
        out
    }

    #[test]
    fn the_one_pass_encoder_writes_the_crates_bytes() {
        // Widths around the 4-pixel word (remainders 0-3), a drawing, and noise (the stored fallback).
        for (w, h) in [(1u32, 1u32), (2, 3), (3, 2), (4, 4), (5, 7), (37, 11), (64, 9)] {
            let mut state = 0x9e37_79b9_u32 ^ w;
            let noise: Vec<u8> = (0..w * h * 4)
                .map(|i| {
                    state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    if i % 4 == 3 {
                        255
                    } else {
                        (state >> 24) as u8
                    }
                })
                .collect();
            assert_eq!(encode_rgb_png(&noise, w, h).unwrap(), crate_png(&noise, w, h), "noise {w} x {h}");
            let flat: Vec<u8> = (0..w * h).flat_map(|i| [255, (i % 7) as u8 * 30, 200, 255]).collect();
            assert_eq!(encode_rgb_png(&flat, w, h).unwrap(), crate_png(&flat, w, h), "flat {w} x {h}");
        }
    }

    #[test]
    fn only_the_ink_boxes_matter_on_a_reused_canvas() {
        let texts = [
            include_str!("../../../../templates/tee_basic.json"),
            include_str!("../../../../templates/dress_shift.json"),
            include_str!("../../../../templates/jumpsuit_straps.json"),
            include_str!("../../../../templates/pants_wide.json"),
            include_str!("../../../../templates/skirt_flared.json"),
            include_str!("../../../../templates/skirt_pencil_4.json"),
        ];
        for text in texts {
            let (spec, _) = crate::load_spec_str(text).unwrap();
            for (scale, ids) in [(3.0, false), (3.0, true), (1.0, false)] {
                let d = Drawing::new(&spec, scale, ids);
                let full = d.rasterise().unwrap();
                let want = crate_png(full.data(), full.width(), full.height());
                // Whatever the last drawing left on the thread's canvas (here: dark grey everywhere), the
                // pixels outside the ink boxes are never read and the ones inside are made white first.
                CANVAS.with(|c| *c.borrow_mut() = vec![40u8; full.data().len() + 4096]);
                assert_eq!(d.to_png().unwrap(), want, "scale {scale}, ids {ids}");
                assert_eq!(d.to_png().unwrap(), want, "again on its own canvas");
                assert_eq!(encode_rgb_png(full.data(), full.width(), full.height()).unwrap(), want);
            }
        }
    }
}
