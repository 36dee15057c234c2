//! `garmentfarm dataset stats DIR -o REPORT_DIR`: what a dataset holds, as `report.md` and `report.html`
//! with PNG plots in `plots/`: garments and failure rates per template, garments per failure flag, stage
//! time and vertex count histograms, parameter value histograms per template, and the fabric and body
//! distributions when the run recorded them. It streams: the specs are read one at a time into fixed-bin
//! histograms (over each parameter's range), and per-garment figures come from the properties file, which
//! is already a summary; no mesh is read.

use super::stats_report::{bars_png, Block, Histogram, Report};
use crate::dataset::index::DatasetIndex;
use crate::dataset::layout::SPEC_FILE;
use crate::CommandError;
use gf_task::Stage;
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Bins of every histogram.
const BINS: usize = 20;
const PLOT_W: u32 = 480;
const PLOT_H: u32 = 200;

#[derive(Debug, Clone)]
pub struct StatsReport {
    pub markdown: PathBuf,
    pub html: PathBuf,
    pub plots: usize,
}

struct Writer<'a> {
    dir: &'a Path,
    report: Report,
    plots: usize,
}

fn fmt(x: f64) -> String {
    if x == x.round() && x.abs() < 1e15 {
        format!("{x:.0}")
    } else if x.abs() >= 100.0 {
        format!("{x:.1}")
    } else {
        format!("{x:.4}")
    }
}

/// A file-name-safe form of a label.
fn slug(s: &str) -> String {
    s.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect()
}

impl Writer<'_> {
    fn push(&mut self, b: Block) {
        self.report.blocks.push(b);
    }

    fn bars(&mut self, name: &str, heights: &[f64], caption: String) -> Result<(), CommandError> {
        let file = format!("plots/{}.png", slug(name));
        bars_png(&self.dir.join(&file), heights, PLOT_W, PLOT_H)?;
        self.plots += 1;
        self.push(Block::Image { file, caption });
        Ok(())
    }

    /// A histogram plot with its range and counts in the caption.
    fn histogram(&mut self, name: &str, what: &str, h: &Histogram) -> Result<(), CommandError> {
        let heights: Vec<f64> = h.bins.iter().map(|&c| c as f64).collect();
        let max = h.bins.iter().max().copied().unwrap_or(0);
        let caption = format!(
            "{what}: {} values in {} bins from {} to {} (tallest bar {max})",
            h.total(),
            h.bins.len(),
            fmt(h.lo),
            fmt(h.hi)
        );
        self.bars(name, &heights, caption)
    }

    /// Min, median, mean and max of `values` as a table row.
    fn summary_row(label: &str, values: &[f64]) -> Vec<String> {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let mean = v.iter().sum::<f64>() / v.len().max(1) as f64;
        let med = if v.is_empty() { f64::NAN } else { v[v.len() / 2] };
        vec![
            label.to_owned(),
            v.len().to_string(),
            fmt(*v.first().unwrap_or(&f64::NAN)),
            fmt(med),
            fmt(mean),
            fmt(*v.last().unwrap_or(&f64::NAN)),
        ]
    }
}

/// Numbers of a per-garment map (`sim.stats.sim_time`).
fn per_garment(props: &Value, section: &str, key: &str) -> Vec<f64> {
    props[section]["stats"][key].as_object().map(|m| m.values().filter_map(Value::as_f64).collect()).unwrap_or_default()
}

/// One parameter of a spec: its name, range (when given) and sampled values.
struct ParameterValues {
    name: String,
    range: Option<(f64, f64)>,
    values: Vec<f64>,
}

/// The parameters of one spec.
fn spec_parameters(path: &Path) -> Result<Vec<ParameterValues>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| e.to_string())?;
    let v: Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let Some(params) = v["parameters"].as_object() else { return Ok(Vec::new()) };
    Ok(params
        .iter()
        .map(|(name, p)| {
            let range = match p["range"].as_array().map(|a| a.iter().filter_map(Value::as_f64).collect::<Vec<_>>()) {
                Some(r) if r.len() == 2 => Some((r[0], r[1])),
                _ => None,
            };
            let values = match &p["value"] {
                Value::Array(a) => a.iter().filter_map(Value::as_f64).collect(),
                x => x.as_f64().into_iter().collect(),
            };
            ParameterValues { name: name.clone(), range, values }
        })
        .collect())
}

/// Write the report of `dir` into `out` (created; must not hold a report already).
pub fn stats(dir: &Path, out: &Path) -> Result<StatsReport, CommandError> {
    let ix = DatasetIndex::open(dir)?;
    if out.join("report.md").exists() {
        return Err(CommandError::input(format!("{}: already holds a report", out.display())));
    }
    std::fs::create_dir_all(out.join("plots")).map_err(|e| CommandError::io(out, e))?;
    let failures = ix.failures();
    let sampling = ix.sampling_failures();
    let mut w = Writer {
        dir: out,
        report: Report { title: format!("Dataset {}", ix.folder_name()), blocks: Vec::new() },
        plots: 0,
    };
    let stages: Vec<&str> = ix.stages.iter().map(|s| s.as_str()).collect();
    w.push(Block::Para(format!(
        "{} datapoints of {} templates; stages {}; {} garments failed somewhere, {} designs could not be sampled.",
        ix.datapoints().count(),
        ix.templates.len(),
        stages.join(", "),
        failures.keys().filter(|n| !sampling.contains(*n)).count(),
        sampling.len()
    )));

    // Templates: garments and failure rates.
    let mut per_template: BTreeMap<&str, (u64, u64)> = ix.templates.iter().map(|t| (t.as_str(), (0, 0))).collect();
    for n in ix.datapoints() {
        let e = per_template.get_mut(ix.template_of(n).expect("a datapoint")).expect("a template");
        e.0 += 1;
        e.1 += failures.contains_key(n) as u64;
    }
    w.push(Block::Heading("Templates".into()));
    let rows: Vec<Vec<String>> = per_template
        .iter()
        .map(|(t, (n, f))| {
            let rate = if *n > 0 { *f as f64 / *n as f64 } else { 0.0 };
            vec![t.to_string(), n.to_string(), f.to_string(), format!("{:.1} %", 100.0 * rate)]
        })
        .collect();
    w.push(Block::Table {
        header: vec!["template".into(), "garments".into(), "failed".into(), "failure rate".into()],
        rows,
    });
    let order: Vec<&str> = per_template.keys().copied().collect();
    let counts: Vec<f64> = per_template.values().map(|(n, _)| *n as f64).collect();
    let rates: Vec<f64> =
        per_template.values().map(|(n, f)| if *n > 0 { *f as f64 / *n as f64 } else { 0.0 }).collect();
    w.bars("templates_garments", &counts, format!("garments per template, left to right: {}", order.join(", ")))?;
    w.bars(
        "templates_failure_rate",
        &rates,
        format!("failure rate per template (0 to 1), left to right: {}", order.join(", ")),
    )?;

    // Failure flags.
    w.push(Block::Heading("Failure flags".into()));
    let lists: Vec<(&str, usize)> = ix.fail_lists.iter().map(|l| (l.path.as_str(), l.names.len())).collect();
    if lists.is_empty() {
        w.push(Block::Para("The dataset records no failure lists.".into()));
    } else {
        let total = ix.datapoints().count().max(1) as f64;
        let rows = lists
            .iter()
            .map(|(p, n)| vec![p.to_string(), n.to_string(), format!("{:.1} %", 100.0 * *n as f64 / total)])
            .collect();
        w.push(Block::Table { header: vec!["list".into(), "garments".into(), "of all".into()], rows });
        let heights: Vec<f64> = lists.iter().map(|(_, n)| *n as f64).collect();
        let names: Vec<&str> = lists.iter().map(|(p, _)| *p).collect();
        w.bars("flags", &heights, format!("garments per failure list, left to right: {}", names.join(", ")))?;
    }

    // Stage times and mesh sizes.
    let mut figures: Vec<(String, Vec<f64>)> = Vec::new();
    for stage in ix.stages.iter().filter(|s| s.is_leased()) {
        figures.push((
            format!("{} time (s): {}.stats.{}", stage, stage.section(), stage.time_key()),
            per_garment(&ix.props, stage.section(), stage.time_key()),
        ));
    }
    if ix.stages.contains(&Stage::Drape) {
        figures.push(("draped vertices: sim.stats.vertices".into(), per_garment(&ix.props, "sim", "vertices")));
        figures.push(("drape steps: sim.stats.fin_frame".into(), per_garment(&ix.props, "sim", "fin_frame")));
    }
    if ix.stages.contains(&Stage::Scan) {
        figures.push((
            "faces removed by the scan: scan_imitation.stats.faces_removed".into(),
            per_garment(&ix.props, "scan_imitation", "faces_removed"),
        ));
    }
    figures.retain(|(_, v)| !v.is_empty());
    if !figures.is_empty() {
        w.push(Block::Heading("Times and mesh sizes".into()));
        let rows = figures.iter().map(|(l, v)| Writer::summary_row(l, v)).collect();
        w.push(Block::Table {
            header: ["figure", "garments", "min", "median", "mean", "max"].map(String::from).to_vec(),
            rows,
        });
        for (i, (label, values)) in figures.iter().enumerate() {
            w.histogram(&format!("figure_{i}"), label, &Histogram::of(values, BINS))?;
        }
    }

    // Parameters per template: one spec at a time into histograms over the parameter's range.
    let mut params: BTreeMap<(String, String), Histogram> = BTreeMap::new();
    for n in ix.datapoints() {
        let t = ix.template_of(n).expect("a datapoint");
        let path = ix.root.join(n).join(SPEC_FILE);
        let ps = match spec_parameters(&path) {
            Ok(p) => p,
            Err(e) => {
                tracing::warn!(file = %path.display(), "skipped: {e}");
                continue;
            }
        };
        for ParameterValues { name, range, values } in ps {
            let Some((lo, hi)) = range else { continue };
            let h = params.entry((t.to_owned(), name)).or_insert_with(|| Histogram::new(lo, hi, BINS));
            for v in values {
                h.add(v);
            }
        }
    }
    if !params.is_empty() {
        w.push(Block::Heading("Parameters".into()));
        w.push(Block::Para("Sampled parameter values per template, over each parameter's range.".into()));
        for ((t, p), h) in &params {
            w.histogram(&format!("param_{t}_{p}"), &format!("{t}: {p}"), h)?;
        }
    }

    // Fabrics and bodies, when the run recorded them.
    let fabrics = ix.props["sim"]["stats"]["fabric"].as_object();
    if let Some(f) = fabrics.filter(|f| !f.is_empty()) {
        w.push(Block::Heading("Fabrics".into()));
        distribution(&mut w, "fabric", f.values(), "preset")?;
    }
    let bodies = ix.props["sim"]["stats"]["body"].as_object();
    if let Some(b) = bodies.filter(|b| !b.is_empty()) {
        w.push(Block::Heading("Bodies".into()));
        let flat: Vec<Value> = b
            .values()
            .map(|r| {
                let mut m = r["measurements"].as_object().cloned().unwrap_or_default();
                m.insert("sex".into(), r["sex"].clone());
                Value::Object(m)
            })
            .collect();
        distribution(&mut w, "body", flat.iter(), "sex")?;
    }

    let md = out.join("report.md");
    let html = out.join("report.html");
    crate::dataset::atomic::write_atomic(&md, w.report.markdown().as_bytes(), false)?;
    crate::dataset::atomic::write_atomic(&html, w.report.html().as_bytes(), false)?;
    Ok(StatsReport { markdown: md, html, plots: w.plots })
}

/// Counts of the `kind` field and histograms of every numeric field of per-garment records.
fn distribution<'a>(
    w: &mut Writer,
    prefix: &str,
    records: impl Iterator<Item = &'a Value>,
    kind: &str,
) -> Result<(), CommandError> {
    let mut kinds: BTreeMap<String, u64> = BTreeMap::new();
    let mut numbers: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    for r in records {
        let Some(o) = r.as_object() else { continue };
        if let Some(k) = o.get(kind).and_then(Value::as_str) {
            *kinds.entry(k.to_owned()).or_default() += 1;
        }
        for (k, v) in o {
            if let Some(x) = v.as_f64() {
                numbers.entry(k.clone()).or_default().push(x);
            }
        }
    }
    if !kinds.is_empty() {
        let rows = kinds.iter().map(|(k, n)| vec![k.clone(), n.to_string()]).collect();
        w.push(Block::Table { header: vec![kind.into(), "garments".into()], rows });
        let heights: Vec<f64> = kinds.values().map(|&n| n as f64).collect();
        let names: Vec<&str> = kinds.keys().map(String::as_str).collect();
        w.bars(
            &format!("{prefix}_{kind}"),
            &heights,
            format!("garments per {kind}, left to right: {}", names.join(", ")),
        )?;
    }
    let rows = numbers.iter().map(|(k, v)| Writer::summary_row(k, v)).collect();
    w.push(Block::Table {
        header: ["field", "garments", "min", "median", "mean", "max"].map(String::from).to_vec(),
        rows,
    });
    for (k, v) in &numbers {
        w.histogram(&format!("{prefix}_{k}"), &format!("{prefix} {k}"), &Histogram::of(v, BINS))?;
    }
    Ok(())
}
