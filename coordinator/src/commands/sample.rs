//! `garmentfarm sample`: a dataset of designs in the 2021 layout (SPEC B.11.1), built in a scratch folder
//! beside the target and renamed into place, so an interrupted run never leaves a half dataset.

use crate::dataset::atomic::write_atomic;
use crate::dataset::{layout, properties};
use crate::templates::Template;
use crate::CommandError;
use gf_pattern::draw::Drawing;
use gf_pattern::sample::{sample_design, sample_seed};
use gf_pattern::{IntersectionTest, Spec};
use rayon::prelude::*;
use serde_json::json;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone)]
pub struct SampleOptions {
    pub count: u64,
    pub seed: u64,
    pub test: IntersectionTest,
    pub max_attempts: u32,
    /// Dataset name (default: the folder name).
    pub name: Option<String>,
    pub progress: bool,
}

#[derive(Debug)]
pub struct SampleReport {
    pub output: PathBuf,
    /// Datapoints written.
    pub written: usize,
    /// Names of samples whose every attempt self-intersected (no folder written).
    pub failures: Vec<String>,
    pub seconds: f64,
}

/// A file of the scratch folder: written in place, since the folder as a whole is renamed into place only
/// when complete (a temporary name and a rename per file were 6,000 extra renames per 2,000 designs).
fn write_scratch(path: &Path, bytes: &[u8]) -> Result<(), CommandError> {
    std::fs::write(path, bytes).map_err(|e| CommandError::io(path, e))
}

/// The files of one datapoint in the scratch folder: `specification.json`, `<name>_pattern.svg`,
/// `<name>_pattern.png`.
pub fn write_datapoint(dir: &Path, name: &str, spec: &Spec, scale: f64) -> Result<(), CommandError> {
    std::fs::create_dir(dir).map_err(|e| CommandError::io(dir, e))?;
    write_scratch(&dir.join(layout::SPEC_FILE), spec.to_json_string().as_bytes())?;
    write_drawing(dir, &layout::pattern_svg(name), &layout::pattern_png(name), spec, scale, false)
}

/// SVG + PNG of a spec into the scratch folder; `with_ids` for template copies.
pub fn write_drawing(
    dir: &Path,
    svg: &str,
    png: &str,
    spec: &Spec,
    scale: f64,
    with_ids: bool,
) -> Result<(), CommandError> {
    let drawing = Drawing::new(spec, scale, with_ids);
    write_scratch(&dir.join(svg), drawing.to_svg().as_bytes())?;
    let bytes = drawing.to_png().ok_or_else(|| {
        CommandError::input(format!(
            "{}: pattern drawing of {:.0} x {:.0} px is too large to rasterise",
            dir.join(png).display(),
            drawing.width,
            drawing.height
        ))
    })?;
    write_scratch(&dir.join(png), &bytes)
}

struct Outcome {
    name: String,
    ok: bool,
}

/// Sample `opts.count` designs per template into `output`.
pub fn sample_dataset(
    templates: &[Template],
    opts: &SampleOptions,
    output: &Path,
) -> Result<SampleReport, CommandError> {
    let start = Instant::now();
    let outcomes = crate::dataset::scratch::build_in_place(output, |scratch, folder| {
        build(templates, opts, scratch, folder, start)
    })?;
    let failures: Vec<String> = outcomes.iter().filter(|o| !o.ok).map(|o| o.name.clone()).collect();
    Ok(SampleReport {
        output: output.to_owned(),
        written: outcomes.len() - failures.len(),
        failures,
        seconds: start.elapsed().as_secs_f64(),
    })
}

fn build(
    templates: &[Template],
    opts: &SampleOptions,
    dir: &Path,
    folder: &str,
    start: Instant,
) -> Result<Vec<Outcome>, CommandError> {
    std::fs::create_dir_all(dir).map_err(|e| CommandError::io(dir, e))?;
    for t in templates {
        write_scratch(&dir.join(layout::template_spec(&t.name)), t.spec.to_json_string().as_bytes())?;
        write_drawing(dir, &layout::template_svg(&t.name), &layout::template_png(&t.name), &t.spec, t.svg_scale, true)?;
    }
    let jobs: Vec<(usize, u64)> = (0..templates.len()).flat_map(|t| (0..opts.count).map(move |i| (t, i))).collect();
    let bar = if opts.progress && std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        indicatif::ProgressBar::new(jobs.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} designs ({per_sec}, eta {eta})",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    let outcomes = jobs
        .par_iter()
        .map(|&(ti, i)| {
            let t = &templates[ti];
            let seed = sample_seed(opts.seed, &t.name, i);
            let s = sample_design(&t.spec, &t.name, seed, opts.test, opts.max_attempts)
                .map_err(|e| CommandError::input(format!("{}: {e}", t.origin)))?;
            let ok = match &s.spec {
                Some(spec) => {
                    write_datapoint(&dir.join(&s.name), &s.name, spec, t.svg_scale)?;
                    true
                }
                None => false,
            };
            bar.inc(1);
            Ok(Outcome { name: s.name, ok })
        })
        .collect::<Result<Vec<_>, CommandError>>()?;
    bar.finish_and_clear();
    let mut names: Vec<&str> = outcomes.iter().map(|o| o.name.as_str()).collect();
    names.sort_unstable();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(CommandError::input(format!("two samples drew the same name `{}`: change the seed", w[0])));
    }
    let failures: Vec<&str> = outcomes.iter().filter(|o| !o.ok).map(|o| o.name.as_str()).collect();
    let file_names: Vec<&str> = templates.iter().map(|t| t.file_name.as_str()).collect();
    let props = json!({
        "name": opts.name.clone().unwrap_or_else(|| folder.to_owned()),
        "data_folder": folder,
        "size": outcomes.len(),
        "templates": if file_names.len() == 1 { json!(file_names[0]) } else { json!(file_names) },
        "to_subfolders": true,
        "generator": {
            "config": {
                "random_seed": opts.seed,
                "count_per_template": opts.count,
                "intersection_test": match opts.test { IntersectionTest::Curve => "curve", IntersectionTest::ControlPolygon => "control-polygon" },
                "max_attempts": opts.max_attempts,
            },
            "stats": {
                "generation_time": properties::seconds_text(start.elapsed().as_secs_f64()),
                "fails": { "sampling": failures },
            },
        },
    });
    write_atomic(&dir.join(layout::PROPERTIES_FILE), properties::to_text(&props).as_bytes(), true)?;
    Ok(outcomes)
}
