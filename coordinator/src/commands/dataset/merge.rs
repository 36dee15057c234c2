//! `garmentfarm dataset merge`: one dataset from several runs. Datapoint folders are hard-linked where the
//! file system allows it and copied otherwise, so nothing in the inputs changes; the output is built in a
//! scratch folder beside it and renamed into place. Garment names must stay unique: a name in two inputs is
//! an error that lists the names. The properties are merged as the 2021 `Properties.merge(re_write=False)`
//! does (SPEC B.11.3): lists inside `stats` are concatenated, per-garment maps joined, other values that
//! differ kept under `<key>_<input name>`; then the size, templates and summaries (`_sum`, `_avg`) are
//! worked out again, and `merged_from` records the inputs.

use crate::dataset::atomic::write_atomic;
use crate::dataset::index::{DatasetIndex, RENDERS_FOLDER};
use crate::dataset::layout::PROPERTIES_FILE;
use crate::dataset::properties;
use crate::farm::dataset_props::timedelta_text;
use crate::CommandError;
use serde_json::{json, Map, Value};
use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

#[derive(Debug, Clone)]
pub struct MergeReport {
    pub datapoints: usize,
    /// Files hard-linked and files copied.
    pub linked: usize,
    pub copied: usize,
}

/// Seconds of a Python `timedelta` string (`H:MM:SS.ffffff`, `N day(s), ` before) or of `"%.3f s"`.
pub fn parse_seconds(text: &str) -> Option<f64> {
    if let Some(s) = text.strip_suffix(" s") {
        return s.parse().ok();
    }
    let (days, hms) = match text.split_once(", ") {
        Some((d, rest)) => (d.split_whitespace().next()?.parse::<f64>().ok()?, rest),
        None => (0.0, text),
    };
    let mut parts = hms.split(':');
    let (h, m, s) =
        (parts.next()?.parse::<f64>().ok()?, parts.next()?.parse::<f64>().ok()?, parts.next()?.parse::<f64>().ok()?);
    if parts.next().is_some() {
        return None;
    }
    Some(days * 86_400.0 + h * 3600.0 + m * 60.0 + s)
}

/// Keys whose values are worked out again after merging.
fn is_summary(key: &str) -> bool {
    key.ends_with("_sum") || key.ends_with("_avg") || key == "generation_time"
}

/// Merge `b` into `a` (SPEC B.11.3 with `re_write=false`); `tag` is `b`'s dataset name.
fn merge_value(a: &mut Value, b: &Value, key_path: &str, tag: &str, in_stats: bool) {
    match (a, b) {
        (Value::Object(ma), Value::Object(mb)) => {
            for (k, vb) in mb {
                if in_stats && is_summary(k) {
                    continue;
                }
                let path = format!("{key_path}.{k}");
                match ma.get_mut(k) {
                    None => {
                        ma.insert(k.clone(), vb.clone());
                    }
                    Some(va) if va == vb => {}
                    Some(va) if va.is_object() && vb.is_object() => {
                        merge_value(va, vb, &path, tag, in_stats || k == "stats");
                    }
                    Some(va) if in_stats && va.is_array() && vb.is_array() => {
                        va.as_array_mut().expect("array").extend(vb.as_array().expect("array").iter().cloned());
                    }
                    Some(_) => {
                        let mut name = format!("{k}_{tag}");
                        while ma.contains_key(&name) {
                            name.push_str("_added");
                        }
                        ma.insert(name, vb.clone());
                    }
                }
            }
        }
        (a, b) => {
            if a != b {
                *a = json!([a.clone(), b.clone()]);
            }
        }
    }
}

/// Work out the summaries of a stats object again from its per-garment maps.
fn summarise(stats: &mut Map<String, Value>) {
    let keys: Vec<String> = stats.keys().cloned().collect();
    for k in keys {
        let Some(m) = stats[&k].as_object().filter(|_| !k.starts_with("fails")) else { continue };
        let nums: Vec<f64> = m.values().filter_map(Value::as_f64).collect();
        if nums.is_empty() || nums.len() != m.len() {
            continue;
        }
        let sum: f64 = nums.iter().sum();
        let avg = sum / nums.len() as f64;
        let (sum_key, avg_key) = (format!("{k}_sum"), format!("{k}_avg"));
        // Time-like values are summarised as timedelta strings (SPEC B.11.2), others as numbers.
        if stats.get(&sum_key).is_some_and(Value::is_string) || stats.get(&avg_key).is_some_and(Value::is_string) {
            stats.insert(sum_key, json!(timedelta_text(sum)));
            stats.insert(avg_key, json!(timedelta_text(avg)));
        } else if stats.contains_key(&avg_key) {
            stats.insert(avg_key, json!(avg));
        }
    }
}

/// Merge the inputs' properties; `sizes` and `names` are per input.
fn merged_properties(inputs: &[DatasetIndex], out_name: &str) -> Value {
    let mut merged = inputs[0].props.clone();
    let tag = |ix: &DatasetIndex| ix.props["name"].as_str().map(str::to_owned).unwrap_or_else(|| ix.folder_name());
    for ix in &inputs[1..] {
        merge_value(&mut merged, &ix.props, "", &tag(ix), false);
    }
    let size: u64 = inputs.iter().filter_map(|ix| ix.props["size"].as_u64()).sum();
    let mut templates: Vec<Value> = Vec::new();
    for ix in inputs {
        let t = &ix.props["templates"];
        for v in t.as_array().cloned().unwrap_or_else(|| vec![t.clone()]) {
            if !templates.contains(&v) {
                templates.push(v);
            }
        }
    }
    let generation: f64 = inputs
        .iter()
        .filter_map(|ix| ix.props["generator"]["stats"]["generation_time"].as_str().and_then(parse_seconds))
        .sum();
    let o = merged.as_object_mut().expect("properties are objects");
    o.insert("name".into(), json!(out_name));
    o.insert("data_folder".into(), json!(out_name));
    o.insert("size".into(), json!(size));
    o.insert("templates".into(), if templates.len() == 1 { templates[0].clone() } else { Value::Array(templates) });
    o.insert("frozen".into(), json!(inputs.iter().all(|ix| ix.props["frozen"] == Value::Bool(true))));
    o.retain(|k, _| !(k.starts_with("name_") || k.starts_with("data_folder_") || k.starts_with("frozen_")));
    if let Some(g) = o.get_mut("generator").and_then(|g| g["stats"].as_object_mut()) {
        g.insert("generation_time".into(), json!(properties::seconds_text(generation)));
    }
    for section in o.values_mut() {
        if let Some(stats) = section.get_mut("stats").and_then(Value::as_object_mut) {
            summarise(stats);
            if let Some(Value::Object(fails)) = stats.get_mut("fails") {
                for l in fails.values_mut() {
                    sort_unique(l);
                }
            } else if let Some(l) = stats.get_mut("fails") {
                sort_unique(l);
            }
        }
    }
    if let Some(farm) = o.get_mut("farm").and_then(Value::as_object_mut) {
        let mut sums: BTreeMap<String, f64> = BTreeMap::new();
        for ix in inputs {
            for (stage, t) in ix.props["farm"]["stage_time_sum"].as_object().into_iter().flatten() {
                *sums.entry(stage.clone()).or_default() += t.as_str().and_then(parse_seconds).unwrap_or(0.0);
            }
        }
        farm.insert(
            "stage_time_sum".into(),
            json!(sums.into_iter().map(|(k, v)| (k, json!(timedelta_text(v)))).collect::<Map<_, _>>()),
        );
        if let Some(Value::Object(dead)) = farm.get_mut("dead_letters") {
            for l in dead.values_mut() {
                sort_unique(l);
            }
        }
        let fields: BTreeSet<&str> = inputs
            .iter()
            .flat_map(|ix| ix.props["farm"]["timing_fields"].as_array().into_iter().flatten())
            .filter_map(Value::as_str)
            .collect();
        farm.insert("timing_fields".into(), json!(fields));
        farm.retain(|k, _| !k.starts_with("stage_time_sum_") && !k.starts_with("timing_fields_"));
    }
    let from: Vec<Value> = inputs
        .iter()
        .map(|ix| json!({"name": tag(ix), "size": ix.props["size"], "folder": ix.root.display().to_string()}))
        .collect();
    o.insert("merged_from".into(), Value::Array(from));
    merged
}

fn sort_unique(l: &mut Value) {
    if let Some(a) = l.as_array_mut() {
        let mut names: Vec<String> = a.iter().filter_map(|v| v.as_str().map(str::to_owned)).collect();
        names.sort();
        names.dedup();
        *a = names.into_iter().map(Value::String).collect();
    }
}

/// Hard-link `from` to `to`, or copy it where links are not possible (another file system).
fn link_or_copy(from: &Path, to: &Path, report: &mut MergeReport) -> Result<(), CommandError> {
    if std::fs::hard_link(from, to).is_ok() {
        report.linked += 1;
        return Ok(());
    }
    std::fs::copy(from, to).map_err(|e| CommandError::io(to, e))?;
    report.copied += 1;
    Ok(())
}

fn link_folder(from: &Path, to: &Path, report: &mut MergeReport) -> Result<(), CommandError> {
    std::fs::create_dir_all(to).map_err(|e| CommandError::io(to, e))?;
    for e in std::fs::read_dir(from).map_err(|e| CommandError::io(from, e))? {
        let e = e.map_err(|e| CommandError::io(from, e))?;
        let (src, dst) = (e.path(), to.join(e.file_name()));
        if e.file_type().map_err(|err| CommandError::io(&src, err))?.is_dir() {
            link_folder(&src, &dst, report)?;
        } else {
            link_or_copy(&src, &dst, report)?;
        }
    }
    Ok(())
}

/// Refuse names that two inputs share (datapoints or sampling failures), naming them.
fn check_unique(inputs: &[DatasetIndex]) -> Result<(), CommandError> {
    let mut seen: BTreeMap<&str, &Path> = BTreeMap::new();
    let mut clashes: Vec<String> = Vec::new();
    for ix in inputs {
        let sampling = ix.sampling_failures();
        let names: BTreeSet<&str> = ix.datapoints().chain(sampling.iter().copied()).collect();
        for n in names {
            if let Some(first) = seen.insert(n, &ix.root) {
                clashes.push(format!("`{n}` ({} and {})", first.display(), ix.root.display()));
            }
        }
    }
    if clashes.is_empty() {
        return Ok(());
    }
    let shown = clashes.len().min(20);
    let more = if clashes.len() > shown { format!(" and {} more", clashes.len() - shown) } else { String::new() };
    Err(CommandError::input(format!(
        "{} garment names are in more than one input: {}{more}",
        clashes.len(),
        clashes[..shown].join(", ")
    )))
}

/// Merge the datasets `inputs` into the new folder `output`.
pub fn merge(inputs: &[&Path], output: &Path) -> Result<MergeReport, CommandError> {
    if inputs.len() < 2 {
        return Err(CommandError::input("merge needs at least two datasets"));
    }
    crate::dataset::scratch::check_output(output)?;
    let indices = inputs.iter().map(|p| DatasetIndex::open(p)).collect::<Result<Vec<_>, _>>()?;
    for ix in &indices[1..] {
        if ix.stages != indices[0].stages {
            let names = |ix: &DatasetIndex| ix.stages.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ");
            return Err(CommandError::input(format!(
                "{} ran the stages {} but {} ran {}: only datasets of the same stages merge",
                ix.root.display(),
                names(ix),
                indices[0].root.display(),
                names(&indices[0])
            )));
        }
    }
    check_unique(&indices)?;
    crate::dataset::scratch::build_in_place(output, |scratch, name| build(&indices, scratch, name))
}

fn build(indices: &[DatasetIndex], dir: &Path, out_name: &str) -> Result<MergeReport, CommandError> {
    std::fs::create_dir_all(dir).map_err(|e| CommandError::io(dir, e))?;
    let mut report = MergeReport { datapoints: 0, linked: 0, copied: 0 };
    let mut root_files: BTreeMap<String, Vec<u8>> = BTreeMap::new();
    for ix in indices {
        for name in ix.datapoints() {
            link_folder(&ix.root.join(name), &dir.join(name), &mut report)?;
            report.datapoints += 1;
        }
        if ix.folders.iter().any(|f| f == RENDERS_FOLDER) || ix.root.join(RENDERS_FOLDER).is_dir() {
            link_folder(&ix.root.join(RENDERS_FOLDER), &dir.join(RENDERS_FOLDER), &mut report)?;
        }
        for e in std::fs::read_dir(&ix.root).map_err(|e| CommandError::io(&ix.root, e))? {
            let e = e.map_err(|e| CommandError::io(&ix.root, e))?;
            let file = e.file_name().to_string_lossy().into_owned();
            if !e.path().is_file() || file == PROPERTIES_FILE {
                continue;
            }
            // Template copies are kept as they are (one per template); other root files (logs) get the
            // input's name in front, as the 2021 merge does.
            let target =
                if file.contains("_template_") { file.clone() } else { format!("{}_{file}", ix.folder_name()) };
            let bytes = std::fs::read(e.path()).map_err(|err| CommandError::io(e.path(), err))?;
            match root_files.get(&target) {
                Some(b) if *b == bytes => {}
                Some(_) => {
                    return Err(CommandError::input(format!(
                        "{}: differs from the file of the same name in another input",
                        e.path().display()
                    )))
                }
                None => {
                    link_or_copy(&e.path(), &dir.join(&target), &mut report)?;
                    root_files.insert(target, bytes);
                }
            }
        }
    }
    let props = merged_properties(indices, out_name);
    write_atomic(&dir.join(PROPERTIES_FILE), properties::to_text(&props).as_bytes(), true)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seconds_of_timedeltas_and_generator_times() {
        assert_eq!(parse_seconds("0:00:42.123456"), Some(42.123456));
        assert_eq!(parse_seconds("1 day, 2:03:04.5"), Some(86400.0 + 7384.5));
        assert_eq!(parse_seconds("0.147 s"), Some(0.147));
        assert_eq!(parse_seconds("soon"), None);
        for s in [0.0, 42.123456, 90061.5] {
            assert!((parse_seconds(&timedelta_text(s)).unwrap() - s).abs() < 1e-6);
        }
    }

    #[test]
    fn stats_lists_concatenate_and_other_differences_are_kept_by_name() {
        let mut a = json!({"sim": {"config": {"x": 1}, "stats": {"fails": {"slid_off": ["a"]}, "t": {"a": 1.0}}}});
        let b = json!({"sim": {"config": {"x": 2}, "stats": {"fails": {"slid_off": ["b"]}, "t": {"b": 3.0}}}});
        merge_value(&mut a, &b, "", "run2", false);
        assert_eq!(a["sim"]["stats"]["fails"]["slid_off"], json!(["a", "b"]));
        assert_eq!(a["sim"]["stats"]["t"], json!({"a": 1.0, "b": 3.0}));
        assert_eq!(a["sim"]["config"], json!({"x": 1, "x_run2": 2}));
    }
}
