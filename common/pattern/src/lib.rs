//! Sewing-pattern templates in the 2021 JSON format of Korosteleva & Lee, read unchanged and computed with the
//! same numbers as the original.
//!
//! Data flow: text -> [`load_spec_str`] (parse into a typed [`Spec`], keeping the document for unknown keys,
//! then [`normalise`]) -> [`Spec::apply_values`] / [`sample::sample_design`] (parameters, then constraints;
//! [`intersect`] rejects self-intersecting outlines) -> [`Spec::to_json_string`] and [`draw::Drawing`]
//! (SVG + PNG pictures).
//!
//! Principal types: [`Spec`] (panels, stitches, parameters, constraints, panel order), [`Panel`] with its
//! [`Edge`] loop, [`Parameter`] and [`Constraint`] with their [`Influence`]s. Panels are referred to by
//! [`PanelId`] (the JSON dict order), edges by their index in the panel's loop. Units are centimetres.

pub mod curve;
pub mod draw;
pub mod error;
pub mod intersect;
pub mod json;
pub mod math;
pub mod normalise;
pub mod panel_order;
pub mod params;
pub mod sample;
pub mod spec;

pub use curve::{Curve, EdgeShape};
pub use error::{FileError, SpecError};
pub use intersect::IntersectionTest;
pub use normalise::{normalise, NormaliseReport};
pub use spec::{
    Constraint, Direction, Edge, EdgeRef, Format, Influence, InfluenceEdges, LengthEdge, Panel, PanelId, ParamKind,
    ParamValue, Parameter, Properties, Spec, Stitch,
};

use std::path::Path;

/// Parse and normalise a spec or template from JSON text.
pub fn load_spec_str(text: &str) -> Result<(Spec, NormaliseReport), SpecError> {
    let value: serde_json::Value = serde_json::from_str(text)?;
    let mut spec = Spec::from_value(value)?;
    let report = normalise(&mut spec);
    Ok((spec, report))
}

/// Read, parse and normalise a spec file; errors name the file.
pub fn load_spec_file(path: &Path) -> Result<(Spec, NormaliseReport), FileError> {
    let text = std::fs::read_to_string(path).map_err(|source| FileError::Io { path: path.to_owned(), source })?;
    load_spec_str(&text).map_err(|source| FileError::Spec { path: path.to_owned(), source })
}

/// Name of a loaded spec from its path: [`spec_name_from_path`], and GarmentCode's `<name>_specification.json`
/// is `<name>`.
pub fn spec_name(path: &Path, spec: &Spec) -> String {
    let name = spec_name_from_path(path);
    match (spec.format, name.strip_suffix("_specification")) {
        (Format::GarmentCode, Some(n)) if !n.is_empty() => n.to_owned(),
        _ => name,
    }
}

/// Name of a spec from its path (SPEC B.8): the file stem, or the parent folder for the stems
/// `specification`, `template` and `prediction`.
pub fn spec_name_from_path(path: &Path) -> String {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    if matches!(stem.as_str(), "specification" | "template" | "prediction") {
        if let Some(parent) = path.parent().and_then(Path::file_name) {
            return parent.to_string_lossy().into_owned();
        }
    }
    stem
}
