//! Where templates come from: files named on the command line, or the built-in set embedded at build time.

use gf_pattern::{load_spec_str, Spec};
use std::path::{Path, PathBuf};

include!(concat!(env!("OUT_DIR"), "/builtin_templates.rs"));

/// A template that cannot be used: the message names its file (or `built-in template X`) and the JSON path.
/// Always the input's fault (exit code 2 in the command line).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct TemplateError(pub String);

impl TemplateError {
    fn new(msg: impl Into<String>) -> Self {
        Self(msg.into())
    }
}

/// A template ready to sample from: normalised, at its default values.
#[derive(Debug, Clone)]
pub struct Template {
    /// Name used for sample names and file names (SPEC B.8 rule: file stem, or parent folder).
    pub name: String,
    /// How `dataset_properties.json` refers to it: the file name.
    pub file_name: String,
    /// Where it came from, for messages.
    pub origin: String,
    pub spec: Spec,
    /// Drawing scale, fixed per template (SPEC B.6.1).
    pub svg_scale: f64,
}

/// A template from a loaded spec. Sampling starts from the default state, so a template saved with other
/// values is restored first (`restore`); a finished design keeps its values.
pub fn from_spec(
    name: String,
    file_name: String,
    origin: String,
    mut spec: Spec,
    restore: bool,
) -> Result<Template, TemplateError> {
    if restore {
        spec.restore_template(true).map_err(|e| TemplateError::new(format!("{origin}: {e}")))?;
    }
    let svg_scale = gf_pattern::draw::svg_scale(&spec);
    Ok(Template { name, file_name, origin, spec, svg_scale })
}

/// Parse `text` (errors name `origin` and the JSON path).
pub fn parse(origin: &str, text: &str) -> Result<Spec, TemplateError> {
    load_spec_str(text).map(|(spec, _)| spec).map_err(|e| TemplateError::new(format!("{origin}: {e}")))
}

fn from_text(name: String, file_name: String, origin: String, text: &str) -> Result<Template, TemplateError> {
    let spec = parse(&origin, text)?;
    from_spec(name, file_name, origin, spec, true)
}

/// Load a template file (errors name the file and the JSON path; exit code 2).
pub fn load_file(path: &Path) -> Result<Template, TemplateError> {
    let text = std::fs::read_to_string(path).map_err(|e| TemplateError::new(format!("{}: {e}", path.display())))?;
    let origin = path.display().to_string();
    let spec = parse(&origin, &text)?;
    let name = gf_pattern::spec_name(path, &spec);
    let file_name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| name.clone());
    from_spec(name, file_name, origin, spec, true)
}

/// All built-in templates, in file-name order.
pub fn builtin() -> Result<Vec<Template>, TemplateError> {
    BUILTIN_TEMPLATES
        .iter()
        .map(|(file, text)| {
            let name = file.trim_end_matches(".json").to_owned();
            from_text(name, (*file).to_owned(), format!("built-in template {file}"), text)
        })
        .collect()
}

/// The named files, or the built-in set when none is named. Duplicate template names are an error (sample
/// names would collide).
pub fn load_all(paths: &[PathBuf]) -> Result<Vec<Template>, TemplateError> {
    let ts = if paths.is_empty() {
        builtin()?
    } else {
        paths.iter().map(|p| load_file(p)).collect::<Result<Vec<_>, _>>()?
    };
    if ts.is_empty() {
        return Err(TemplateError::new("no templates given and none built in"));
    }
    for (i, t) in ts.iter().enumerate() {
        if let Some(o) = ts[..i].iter().find(|o| o.name == t.name) {
            return Err(TemplateError::new(format!("{} and {}: two templates named `{}`", o.origin, t.origin, t.name)));
        }
    }
    Ok(ts)
}
