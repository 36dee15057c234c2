//! PNG raster of a laid-out drawing: tiny-skia for the anti-aliased outlines, a bundled bitmap font for labels,
//! white background, the SVG's pixel size.

use super::layout::{Drawing, PathCmd, PANEL_FILL};
use noto_sans_mono_bitmap::{get_raster, FontWeight, RasterHeight};
use tiny_skia::{Color, FillRule, Paint, PathBuilder, Pixmap, Stroke, Transform};

/// Canvas side limit: a pattern wider than this (in px) is a unit error upstream, not something to allocate.
const MAX_SIDE_PX: u32 = 16_384;

impl Drawing {
    /// RGBA8 pixels (opaque) of the drawing, or `None` if the canvas is empty or absurdly large.
    pub fn rasterise(&self) -> Option<Pixmap> {
        let (w, h) = (self.width.ceil() as u32, self.height.ceil() as u32);
        if w == 0 || h == 0 || w > MAX_SIDE_PX || h > MAX_SIDE_PX {
            return None;
        }
        let mut pm = Pixmap::new(w, h)?;
        pm.fill(Color::WHITE);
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
                draw_text(&mut pm, &l.text, l.at.x, l.at.y, l.rgb, l.size_px);
            }
        }
        Some(pm)
    }

    /// PNG bytes (8-bit RGB, fast deflate).
    pub fn to_png(&self) -> Option<Vec<u8>> {
        let pm = self.rasterise()?;
        // RGBA to RGB by fixed-size copies: collecting a `flat_map` of pixels was a fifth of `garmentfarm
        // sample`'s whole-process time.
        let mut rgb = vec![0u8; pm.data().len() / 4 * 3];
        for (o, px) in rgb.chunks_exact_mut(3).zip(pm.data().chunks_exact(4)) {
            o.copy_from_slice(&px[..3]);
        }
        let mut out = Vec::with_capacity(rgb.len() / 8);
        {
            let mut enc = png::Encoder::new(&mut out, pm.width(), pm.height());
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::Fast);
            enc.set_filter(png::FilterType::Sub);
            let mut w = enc.write_header().ok()?;
            w.write_image_data(&rgb).ok()?;
        }
        Some(out)
    }
}

/// Alpha-blend a label with its baseline at y (font sizes 24 and 20 stand in for SVG's 25 and 20). Public for
/// the other pictures with text (the dataset contact sheets), so there is one bundled font and one text routine.
pub fn draw_text(pm: &mut Pixmap, text: &str, x: f64, y: f64, rgb: [u8; 3], size_px: u32) {
    let size = if size_px >= 24 { RasterHeight::Size24 } else { RasterHeight::Size20 };
    let h = size.val() as f64;
    let (w, ph) = (pm.width() as i64, pm.height() as i64);
    let data = pm.data_mut();
    let mut pen = x;
    for ch in text.chars() {
        let raster = get_raster(ch, FontWeight::Regular, size).or_else(|| get_raster('?', FontWeight::Regular, size));
        let Some(raster) = raster else { continue };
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
