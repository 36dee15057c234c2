//! `garmentfarm bench validate DIR`: datapoints per minute of `dataset validate` (not deep). A dataset of
//! `--count` datapoints is made from DIR's by hard links under new names (the properties renamed to match),
//! so the files are real outputs of the pipeline at the size DIR has; then validate runs `--repeat` times
//! and the median is reported. The files are read from the page cache after the first run: the figure is
//! the checking, not the disk.

use crate::commands::dataset::validate::{validate, ValidateOptions};
use crate::dataset::index::DatasetIndex;
use crate::dataset::layout::PROPERTIES_FILE;
use crate::CommandError;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// Every name of `copies`' keys, in object keys and list items, replaced by its copies.
fn rename(v: &Value, copies: &BTreeMap<String, Vec<String>>) -> Value {
    match v {
        Value::Object(m) => {
            let mut out = serde_json::Map::new();
            for (k, x) in m {
                match copies.get(k) {
                    Some(names) => {
                        for n in names {
                            out.insert(n.clone(), rename(x, copies));
                        }
                    }
                    None => {
                        out.insert(k.clone(), rename(x, copies));
                    }
                }
            }
            Value::Object(out)
        }
        Value::Array(a) => Value::Array(
            a.iter()
                .flat_map(|x| match x.as_str().and_then(|s| copies.get(s)) {
                    Some(names) => names.iter().map(|n| json!(n)).collect::<Vec<_>>(),
                    None => vec![rename(x, copies)],
                })
                .collect(),
        ),
        other => other.clone(),
    }
}

/// Build the enlarged dataset in `out`.
fn replicate(src: &DatasetIndex, count: usize, out: &Path) -> Result<(), CommandError> {
    let names: Vec<&str> = src.datapoints().collect();
    if names.is_empty() {
        return Err(CommandError::input(format!("{}: no datapoints to copy", src.root.display())));
    }
    std::fs::create_dir_all(out).map_err(|e| CommandError::io(out, e))?;
    let mut copies: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for i in 0..count {
        let s = names[i % names.len()];
        let t = src.template_of(s).expect("datapoints have a template");
        let new = format!("{t}_{i:010}");
        let dir = out.join(&new);
        std::fs::create_dir_all(&dir).map_err(|e| CommandError::io(&dir, e))?;
        for e in std::fs::read_dir(src.root.join(s)).map_err(|e| CommandError::io(src.root.join(s), e))? {
            let e = e.map_err(|e| CommandError::io(src.root.join(s), e))?;
            let file = e.file_name().to_string_lossy().replacen(s, &new, 1);
            let dst = dir.join(file);
            if std::fs::hard_link(e.path(), &dst).is_err() {
                std::fs::copy(e.path(), &dst).map_err(|err| CommandError::io(&dst, err))?;
            }
        }
        copies.entry(s.to_owned()).or_default().push(new);
    }
    let mut props = rename(&src.props, &copies);
    props["size"] = json!(count);
    let text = crate::dataset::properties::to_text(&props);
    Ok(crate::dataset::atomic::write_atomic(&out.join(PROPERTIES_FILE), text.as_bytes(), false)?)
}

/// Run the benchmark and print its figures.
pub fn run(dir: &Path, count: usize, repeat: u32) -> Result<(), CommandError> {
    let src = DatasetIndex::open(dir)?;
    let scratch = tempfile_dir(dir)?;
    let result = (|| {
        let data = scratch.join("data");
        replicate(&src, count, &data)?;
        let mut times = Vec::new();
        for _ in 0..repeat.max(1) {
            let r = validate(&data, &ValidateOptions::default())?;
            if !r.problems.is_empty() {
                return Err(CommandError::input(format!(
                    "{}: the copied dataset has {} problems (first: {}); validate DIR first",
                    dir.display(),
                    r.problems.len(),
                    r.problems[0]
                )));
            }
            times.push(r.seconds);
        }
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        println!(
            "validate: {count} datapoints (copies of the {} of {}), {} threads: median {median:.3} s of {} runs = {:.0} datapoints/min",
            src.datapoints().count(),
            dir.display(),
            rayon::current_num_threads(),
            times.len(),
            count as f64 / median * 60.0
        );
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&scratch);
    result
}

/// A scratch folder beside `dir` (same file system, so hard links work).
fn tempfile_dir(dir: &Path) -> Result<std::path::PathBuf, CommandError> {
    let parent = dir.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let p = parent.join(format!(".{name}.bench-validate-{}", std::process::id()));
    std::fs::create_dir_all(&p).map_err(|e| CommandError::io(&p, e))?;
    Ok(p)
}
