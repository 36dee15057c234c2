//! `garmentfarm apply`: template + parameter values -> spec in 2021 form. The library half (`parse_values`,
//! `apply_values`) is what the studio calls on every slider move, so both report the same errors.

use crate::cli::ApplyArgs;
use crate::dataset::atomic::write_atomic;
use crate::CommandError;
use gf_pattern::intersect::first_self_intersecting_panel;
use gf_pattern::{IntersectionTest, Spec};
use serde_json::{Map, Value};

/// What `apply` did, for the caller to report.
#[derive(Debug)]
pub struct ApplyReport {
    /// Panels whose outline crosses itself after applying (a warning only).
    pub self_intersecting_panel: Option<String>,
}

/// Parameter values as `apply` reads them: a JSON object of name -> number or list. `origin` names the
/// source in messages (a file, or the studio's request).
pub fn parse_values(origin: &str, text: &str) -> Result<Map<String, Value>, CommandError> {
    let v: Value = serde_json::from_str(text)
        .map_err(|e| CommandError::input(format!("{origin}: {}", gf_pattern::SpecError::from(e))))?;
    values_object(origin, v)
}

/// A parsed JSON value that must be an object of name -> value.
pub fn values_object(origin: &str, v: Value) -> Result<Map<String, Value>, CommandError> {
    match v {
        Value::Object(m) => Ok(m),
        _ => Err(CommandError::input(format!("{origin}: values: expected an object of name -> value"))),
    }
}

/// Set `values` on `spec` (restored to the template first) and apply parameters and constraints; errors
/// name `origin` and the offending `values.<name>`.
pub fn apply_values(
    spec: &mut Spec,
    values: &Map<String, Value>,
    origin: &str,
    test: IntersectionTest,
) -> Result<ApplyReport, CommandError> {
    spec.apply_values(values).map_err(|e| CommandError::input(format!("{origin}: {e}")))?;
    let self_intersecting_panel = first_self_intersecting_panel(spec, test).map(|id| spec.panel(id).name.clone());
    Ok(ApplyReport { self_intersecting_panel })
}

pub fn run(args: &ApplyArgs) -> Result<ApplyReport, CommandError> {
    let (mut spec, _) = gf_pattern::load_spec_file(&args.template)?;
    let values = match &args.values {
        None => Map::new(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| CommandError::input(format!("{}: {e}", p.display())))?;
            parse_values(&p.display().to_string(), &text)?
        }
    };
    let origin = args.values.as_ref().unwrap_or(&args.template);
    let report = apply_values(&mut spec, &values, &origin.display().to_string(), args.intersection_test.into())?;
    write_atomic(&args.output, spec.to_json_string().as_bytes(), true)?;
    Ok(report)
}
