//! `garmentfarm dataset sheet`: contact sheets of the front renders with their names, for eyeballing many
//! drapes at once. Garments in name order (optionally one template's, or those with one failure flag), a
//! page of `per_page` cells: each render shrunk by a box filter to fit its cell, the name under it with the
//! bundled font of the pattern drawings (`gf_pattern::draw::draw_text`), a grey cell where a garment has no
//! front render. One render is decoded at a time; the same dataset gives the same bytes.

use crate::dataset::index::DatasetIndex;
use crate::CommandError;
use std::path::{Path, PathBuf};
use tiny_skia::Pixmap;

#[derive(Debug, Clone)]
pub struct SheetOptions {
    pub template: Option<String>,
    pub flag: Option<String>,
    pub per_page: usize,
    /// Width and height of a picture in its cell (px).
    pub thumb: u32,
}

#[derive(Debug, Clone)]
pub struct SheetReport {
    pub garments: usize,
    pub pages: Vec<PathBuf>,
}

/// Columns of a page.
const COLUMNS: usize = 8;
/// Room under a picture for its name (px).
const LABEL_PX: u32 = 26;
const GAP_PX: u32 = 6;

/// The file of page `i` (0-based): `SHEET.png`, then `SHEET_2.png`, `SHEET_3.png`, ...
pub fn page_path(output: &Path, i: usize) -> PathBuf {
    if i == 0 {
        return output.to_owned();
    }
    let stem = output.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "sheet".into());
    let ext = output.extension().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "png".into());
    output.with_file_name(format!("{stem}_{}.{ext}", i + 1))
}

/// Decode a PNG to 8-bit RGB.
pub fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<u8>), String> {
    let file = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info().map_err(|e| e.to_string())?;
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    let px = &buf[..info.buffer_size()];
    let rgb: Vec<u8> = match info.color_type {
        png::ColorType::Rgb => px.to_vec(),
        png::ColorType::Rgba => px.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
        png::ColorType::Grayscale => px.iter().flat_map(|&g| [g, g, g]).collect(),
        png::ColorType::GrayscaleAlpha => px.chunks_exact(2).flat_map(|p| [p[0], p[0], p[0]]).collect(),
        png::ColorType::Indexed => return Err("indexed colours were not expanded".into()),
    };
    Ok((info.width, info.height, rgb))
}

/// Box-filter `src` into the `t x t` square at (`x0`, `y0`) of `pm`, keeping its aspect, centred.
fn blit(pm: &mut Pixmap, (w, h, src): &(u32, u32, Vec<u8>), x0: u32, y0: u32, t: u32) {
    let scale = (t as f64 / *w as f64).min(t as f64 / *h as f64);
    let (tw, th) = (((*w as f64 * scale).round() as u32).max(1), ((*h as f64 * scale).round() as u32).max(1));
    let (ox, oy) = (x0 + (t - tw.min(t)) / 2, y0 + (t - th.min(t)) / 2);
    let width = pm.width() as usize;
    let data = pm.data_mut();
    for ty in 0..th {
        let (sy0, sy1) =
            ((ty as u64 * *h as u64 / th as u64) as u32, (((ty + 1) as u64 * *h as u64).div_ceil(th as u64)) as u32);
        for tx in 0..tw {
            let (sx0, sx1) = (
                (tx as u64 * *w as u64 / tw as u64) as u32,
                (((tx + 1) as u64 * *w as u64).div_ceil(tw as u64)) as u32,
            );
            let mut sum = [0u32; 3];
            let mut n = 0u32;
            for sy in sy0..sy1.max(sy0 + 1).min(*h) {
                for sx in sx0..sx1.max(sx0 + 1).min(*w) {
                    let i = 3 * (sy as usize * *w as usize + sx as usize);
                    for c in 0..3 {
                        sum[c] += src[i + c] as u32;
                    }
                    n += 1;
                }
            }
            let o = 4 * ((oy + ty) as usize * width + (ox + tx) as usize);
            for c in 0..3 {
                data[o + c] = (sum[c] / n.max(1)) as u8;
            }
        }
    }
}

fn fill(pm: &mut Pixmap, x0: u32, y0: u32, w: u32, h: u32, rgb: [u8; 3]) {
    let width = pm.width() as usize;
    let data = pm.data_mut();
    for y in y0..y0 + h {
        for x in x0..x0 + w {
            let o = 4 * (y as usize * width + x as usize);
            data[o..o + 3].copy_from_slice(&rgb);
        }
    }
}

/// Make the sheets of `dir` as `output` (and `output_2.png`, ... for more pages).
pub fn sheet(dir: &Path, opts: &SheetOptions, output: &Path) -> Result<SheetReport, CommandError> {
    if opts.per_page == 0 || opts.thumb < 16 {
        return Err(CommandError::input("--per-page must be at least 1 and --thumb at least 16 px"));
    }
    let ix = DatasetIndex::open(dir)?;
    if let Some(t) = &opts.template {
        if !ix.templates.contains(t) {
            let ts = ix.templates.join("`, `");
            return Err(CommandError::input(format!("--template {t}: the dataset's templates are `{ts}`")));
        }
    }
    let failures = ix.failures();
    let names: Vec<&str> = ix
        .datapoints()
        .filter(|n| opts.template.as_deref().is_none_or(|t| ix.template_of(n) == Some(t)))
        .filter(|n| opts.flag.as_deref().is_none_or(|f| failures.get(n).is_some_and(|fl| fl.contains(f))))
        .collect();
    if names.is_empty() {
        return Err(CommandError::input(format!("{}: no garments match the filters", dir.display())));
    }
    let t = opts.thumb;
    let (cell_w, cell_h) = (t.max(270) + GAP_PX, t + LABEL_PX + GAP_PX);
    let mut pages = Vec::new();
    for (i, chunk) in names.chunks(opts.per_page).enumerate() {
        let cols = chunk.len().min(COLUMNS) as u32;
        let rows = chunk.len().div_ceil(COLUMNS) as u32;
        let mut pm = Pixmap::new(cols * cell_w + GAP_PX, rows * cell_h + GAP_PX)
            .ok_or_else(|| CommandError::input("the sheet is too large: use a smaller --per-page or --thumb"))?;
        pm.fill(tiny_skia::Color::WHITE);
        for (k, name) in chunk.iter().enumerate() {
            let (x, y) = (GAP_PX + (k % COLUMNS) as u32 * cell_w, GAP_PX + (k / COLUMNS) as u32 * cell_h);
            let x_pic = x + (cell_w - GAP_PX - t) / 2;
            let folder = ix.root.join(name);
            let front = [format!("{name}_camera_front.png"), format!("{name}_camera1.png")]
                .into_iter()
                .map(|f| folder.join(f))
                .find(|p| p.is_file());
            match front.map(|p| read_rgb(&p).map_err(|e| (p, e))) {
                Some(Ok(img)) => blit(&mut pm, &img, x_pic, y, t),
                Some(Err((p, e))) => {
                    tracing::warn!(file = %p.display(), "{e}");
                    fill(&mut pm, x_pic, y, t, t, [200, 120, 120]);
                }
                None => fill(&mut pm, x_pic, y, t, t, [210, 210, 210]),
            }
            let colour = if failures.contains_key(name) { [190, 20, 20] } else { [20, 20, 20] };
            gf_pattern::draw::draw_text(&mut pm, name, x as f64, (y + t + LABEL_PX - 6) as f64, colour, 20);
        }
        let mut rgb = vec![0u8; pm.data().len() / 4 * 3];
        for (o, px) in rgb.chunks_exact_mut(3).zip(pm.data().chunks_exact(4)) {
            o.copy_from_slice(&px[..3]);
        }
        let img = gf_render::RgbImage { width: pm.width(), height: pm.height(), pixels: rgb };
        let bytes = img.to_png().map_err(|e| CommandError::Other(anyhow::anyhow!("{e}")))?;
        let path = page_path(output, i);
        crate::dataset::atomic::write_atomic(&path, &bytes, false)?;
        pages.push(path);
    }
    Ok(SheetReport { garments: names.len(), pages })
}
