//! A finished dataset as the dataset tools read it: its properties, its datapoint folders, the stages it ran
//! and which garments failed where. Works for our datasets and for the original 2021 layout (SPEC B.11):
//! both keep one folder per datapoint and the failure lists under `<section>.stats.fails`.

use crate::layout::PROPERTIES_FILE;
use crate::DatasetError;
use gf_task::Stage;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The folder the 2021 `gather_renders.py` fills; never a datapoint.
pub const RENDERS_FOLDER: &str = "renders";

/// Who made the dataset: our farm (a `farm` section) or anything else in the 2021 layout (the original code,
/// or our `sample` command, which writes the 2021 keys only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    Farm,
    Original,
}

/// One failure list of the properties: where it is (`sim.stats.fails.slid_off`) and the names it holds.
#[derive(Debug, Clone)]
pub struct FailList {
    /// The JSON path of the list, for messages.
    pub path: String,
    /// The flag, as `split --flag` and `sheet --flag` name it: the list's key (`slid_off`), or the section for
    /// plain lists (`scan_imitation`), or `dead` for dead letters.
    pub flag: String,
    /// The stage whose list it is.
    pub stage: Stage,
    pub names: Vec<String>,
}

#[derive(Debug, Clone)]
pub struct DatasetIndex {
    pub root: PathBuf,
    pub props: Value,
    pub origin: Origin,
    /// The enabled stages, in pipeline order (a section of the properties per stage; `sample` always).
    pub stages: Vec<Stage>,
    /// Template names (stems), longest first so that prefixes match the most specific one.
    pub templates: Vec<String>,
    /// Datapoint folders (every subfolder but `renders`), sorted.
    pub folders: Vec<String>,
    pub fail_lists: Vec<FailList>,
}

/// `dataset_properties.json` of `dir`, parsed; errors name the file.
pub fn read_properties(dir: &Path) -> Result<Value, DatasetError> {
    let path = dir.join(PROPERTIES_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| DatasetError::input(format!("{}: {e}", path.display())))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| DatasetError::input(format!("{}: {e}", path.display())))?;
    if !v.is_object() {
        return Err(DatasetError::input(format!("{}: expected a JSON object", path.display())));
    }
    Ok(v)
}

/// Template names of a `templates` value: one path or a list of paths (SPEC B.8 naming rule).
pub fn template_names(props: &Value) -> Result<Vec<String>, String> {
    let paths: Vec<&str> = match &props["templates"] {
        Value::String(s) => vec![s.as_str()],
        Value::Array(a) => {
            a.iter().map(|v| v.as_str().ok_or("`templates`: expected file names")).collect::<Result<_, _>>()?
        }
        Value::Null => return Err("`templates` is missing".into()),
        other => return Err(format!("`templates`: expected a file name or a list, got {other}")),
    };
    let mut names: Vec<String> = paths.iter().map(|p| gf_pattern::spec_name_from_path(Path::new(p))).collect();
    names.sort_by(|a, b| b.len().cmp(&a.len()).then(a.cmp(b)));
    names.dedup();
    Ok(names)
}

/// Every failure list of the properties (SPEC B.11.2: a fail is a name in any list under any section's
/// `stats.fails`), with the farm's dead letters.
pub fn fail_lists(props: &Value) -> Result<Vec<FailList>, String> {
    let mut out = Vec::new();
    let names = |v: &Value, path: &str| -> Result<Vec<String>, String> {
        v.as_array()
            .ok_or_else(|| format!("`{path}`: expected a list of names, got {v}"))?
            .iter()
            .map(|n| n.as_str().map(str::to_owned).ok_or_else(|| format!("`{path}`: `{n}` is not a name")))
            .collect()
    };
    for stage in Stage::ALL {
        let section = stage.section();
        let fails = &props[section]["stats"]["fails"];
        match fails {
            Value::Null => {}
            Value::Object(m) => {
                for (flag, list) in m {
                    let path = format!("{section}.stats.fails.{flag}");
                    out.push(FailList { names: names(list, &path)?, path, flag: flag.clone(), stage });
                }
            }
            Value::Array(_) => {
                let path = format!("{section}.stats.fails");
                out.push(FailList { names: names(fails, &path)?, path, flag: section.to_owned(), stage });
            }
            other => return Err(format!("`{section}.stats.fails`: expected lists of names, got {other}")),
        }
    }
    if let Some(dead) = props["farm"]["dead_letters"].as_object() {
        for (stage, list) in dead {
            let path = format!("farm.dead_letters.{stage}");
            let st: Stage = stage.parse().map_err(|e| format!("`{path}`: {e}"))?;
            out.push(FailList { names: names(list, &path)?, path, flag: "dead".into(), stage: st });
        }
    }
    Ok(out)
}

impl DatasetIndex {
    /// Read `dir`: its properties and the list of its subfolders (nothing inside them is read).
    pub fn open(dir: &Path) -> Result<Self, DatasetError> {
        let props = read_properties(dir)?;
        let file = dir.join(PROPERTIES_FILE);
        let bad = |m: String| DatasetError::input(format!("{}: {m}", file.display()));
        let templates = template_names(&props).map_err(bad)?;
        let fail_lists = fail_lists(&props).map_err(bad)?;
        let origin = if props.get("farm").is_some() { Origin::Farm } else { Origin::Original };
        let stages =
            Stage::ALL.into_iter().filter(|s| *s == Stage::Sample || props.get(s.section()).is_some()).collect();
        let mut folders = Vec::new();
        for e in std::fs::read_dir(dir).map_err(|e| DatasetError::io(dir, e))? {
            let e = e.map_err(|e| DatasetError::io(dir, e))?;
            let name = e.file_name().to_string_lossy().into_owned();
            if e.file_type().map_err(|err| DatasetError::io(e.path(), err))?.is_dir() && name != RENDERS_FOLDER {
                folders.push(name);
            }
        }
        folders.sort();
        Ok(Self { root: dir.to_owned(), props, origin, stages, templates, folders, fail_lists })
    }

    /// The template a garment name belongs to: the longest template name `t` with the name `t_<suffix>`.
    pub fn template_of<'a>(&'a self, name: &str) -> Option<&'a str> {
        self.templates
            .iter()
            .find(|t| name.len() > t.len() + 1 && name.starts_with(t.as_str()) && name.as_bytes()[t.len()] == b'_')
            .map(String::as_str)
    }

    /// Garment -> the flags it failed (sorted, unique); garments that never failed are absent.
    pub fn failures(&self) -> BTreeMap<&str, BTreeSet<&str>> {
        let mut m: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
        for l in &self.fail_lists {
            for n in &l.names {
                m.entry(n.as_str()).or_default().insert(l.flag.as_str());
            }
        }
        m
    }

    /// Names the sampler could not draw (no folder): the generator's `sampling` list and dead sample tasks.
    pub fn sampling_failures(&self) -> BTreeSet<&str> {
        self.fail_lists
            .iter()
            .filter(|l| l.stage == Stage::Sample)
            .flat_map(|l| l.names.iter().map(String::as_str))
            .collect()
    }

    /// The dataset's name in split files and merges: `data_folder`, else the folder's name.
    pub fn folder_name(&self) -> String {
        self.props["data_folder"].as_str().map(str::to_owned).unwrap_or_else(|| {
            self.root.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "dataset".into())
        })
    }

    /// The datapoint folders that belong to the dataset: those named after one of its templates.
    pub fn datapoints(&self) -> impl Iterator<Item = &str> {
        self.folders.iter().map(String::as_str).filter(|f| self.template_of(f).is_some())
    }
}
