//! The document of `dataset stats`: headings, paragraphs, tables and plots, written once as Markdown and
//! once as HTML; and the plots themselves, drawn with `plotters` on its bitmap backend into a buffer and
//! encoded by `gf_render::RgbImage` (deterministic PNG bytes). The plots carry no text (no font is bundled
//! for plotters): their titles, axis ranges and values are in the report's text beside them.

use crate::CommandError;
use plotters::prelude::*;
use std::fmt::Write;
use std::path::Path;

#[derive(Debug, Clone)]
pub enum Block {
    Heading(String),
    Para(String),
    Table {
        header: Vec<String>,
        rows: Vec<Vec<String>>,
    },
    /// A plot file (relative to the report) and its caption.
    Image {
        file: String,
        caption: String,
    },
}

#[derive(Debug, Clone, Default)]
pub struct Report {
    pub title: String,
    pub blocks: Vec<Block>,
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn md_escape(s: &str) -> String {
    s.replace('|', "\\|").replace('_', "\\_")
}

impl Report {
    pub fn markdown(&self) -> String {
        let mut s = format!("# {}\n\n", self.title);
        for b in &self.blocks {
            match b {
                Block::Heading(h) => {
                    let _ = write!(s, "## {h}\n\n");
                }
                Block::Para(p) => {
                    let _ = write!(s, "{}\n\n", md_escape(p));
                }
                Block::Table { header, rows } => {
                    let line = |cells: &[String]| {
                        format!("| {} |\n", cells.iter().map(|c| md_escape(c)).collect::<Vec<_>>().join(" | "))
                    };
                    s.push_str(&line(header));
                    s.push_str(&format!("|{}\n", "---|".repeat(header.len())));
                    for r in rows {
                        s.push_str(&line(r));
                    }
                    s.push('\n');
                }
                Block::Image { file, caption } => {
                    let _ = write!(s, "![{}]({file})\n\n*{}*\n\n", md_escape(caption), md_escape(caption));
                }
            }
        }
        s
    }

    pub fn html(&self) -> String {
        let mut s = format!(
            "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{t}</title>\n<style>body{{font-family:sans-serif;max-width:60em;margin:auto}}table{{border-collapse:collapse}}td,th{{border:1px solid #ccc;padding:2px 8px;text-align:right}}figure{{display:inline-block;margin:8px}}</style>\n</head><body>\n<h1>{t}</h1>\n",
            t = html_escape(&self.title)
        );
        for b in &self.blocks {
            match b {
                Block::Heading(h) => {
                    let _ = writeln!(s, "<h2>{}</h2>", html_escape(h));
                }
                Block::Para(p) => {
                    let _ = writeln!(s, "<p>{}</p>", html_escape(p));
                }
                Block::Table { header, rows } => {
                    s.push_str("<table>\n<tr>");
                    for h in header {
                        let _ = write!(s, "<th>{}</th>", html_escape(h));
                    }
                    s.push_str("</tr>\n");
                    for r in rows {
                        s.push_str("<tr>");
                        for c in r {
                            let _ = write!(s, "<td>{}</td>", html_escape(c));
                        }
                        s.push_str("</tr>\n");
                    }
                    s.push_str("</table>\n");
                }
                Block::Image { file, caption } => {
                    let c = html_escape(caption);
                    let _ = writeln!(
                        s,
                        "<figure><img src=\"{}\" alt=\"{c}\"><figcaption>{c}</figcaption></figure>",
                        html_escape(file)
                    );
                }
            }
        }
        s.push_str("</body></html>\n");
        s
    }
}

/// Counts in equal bins over `[lo, hi]` (values outside are counted in the end bins), filled one value at a
/// time.
#[derive(Debug, Clone)]
pub struct Histogram {
    pub lo: f64,
    pub hi: f64,
    pub bins: Vec<u64>,
}

impl Histogram {
    pub fn new(lo: f64, hi: f64, bins: usize) -> Self {
        let hi = if hi > lo { hi } else { lo + 1.0 };
        Self { lo, hi, bins: vec![0; bins.max(1)] }
    }

    /// Over the range of `values`.
    pub fn of(values: &[f64], bins: usize) -> Self {
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut h = Self::new(if lo.is_finite() { lo } else { 0.0 }, if hi.is_finite() { hi } else { 1.0 }, bins);
        for &v in values {
            h.add(v);
        }
        h
    }

    pub fn add(&mut self, v: f64) {
        if !v.is_finite() {
            return;
        }
        let n = self.bins.len();
        let i = ((v - self.lo) / (self.hi - self.lo) * n as f64).floor();
        self.bins[(i.max(0.0) as usize).min(n - 1)] += 1;
    }

    pub fn total(&self) -> u64 {
        self.bins.iter().sum()
    }
}

/// Vertical bars of `heights`, left to right, with a base line; `w x h` px.
pub fn bars_png(path: &Path, heights: &[f64], w: u32, h: u32) -> Result<(), CommandError> {
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let plot_err = |e: String| CommandError::Other(anyhow::anyhow!("{}: plot: {e}", path.display()));
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let n = heights.len().max(1) as f64;
        let top = heights.iter().copied().fold(0.0, f64::max).max(1e-12) * 1.05;
        let mut chart = ChartBuilder::on(&root)
            .margin(6)
            .build_cartesian_2d(0.0..n, 0.0..top)
            .map_err(|e| plot_err(e.to_string()))?;
        // Grid lines first, so the bars cover them.
        let grid = RGBColor(200, 200, 200);
        for k in 1..4 {
            let y = top / 1.05 * k as f64 / 4.0;
            chart
                .draw_series(std::iter::once(PathElement::new(vec![(0.0, y), (n, y)], grid)))
                .map_err(|e| plot_err(e.to_string()))?;
        }
        chart
            .draw_series(heights.iter().enumerate().map(|(i, &v)| {
                Rectangle::new([(i as f64 + 0.08, 0.0), (i as f64 + 0.92, v)], RGBColor(70, 110, 180).filled())
            }))
            .map_err(|e| plot_err(e.to_string()))?;
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (n, 0.0)], BLACK)))
            .map_err(|e| plot_err(e.to_string()))?;
        root.present().map_err(|e| plot_err(e.to_string()))?;
    }
    let img = gf_render::RgbImage { width: w, height: h, pixels: buf };
    let bytes = img.to_png().map_err(|e| plot_err(e.to_string()))?;
    Ok(crate::dataset::atomic::write_atomic(path, &bytes, false)?)
}
