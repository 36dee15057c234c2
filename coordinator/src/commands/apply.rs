//! `garmentfarm apply`: template + parameter values -> spec in 2021 form.

use crate::cli::ApplyArgs;
use crate::dataset::atomic::write_atomic;
use crate::CommandError;
use gf_pattern::intersect::first_self_intersecting_panel;

/// What `apply` did, for the caller to report.
#[derive(Debug)]
pub struct ApplyReport {
    /// Panels whose outline crosses itself after applying (a warning only).
    pub self_intersecting_panel: Option<String>,
}

pub fn run(args: &ApplyArgs) -> Result<ApplyReport, CommandError> {
    let (mut spec, _) = gf_pattern::load_spec_file(&args.template)?;
    let values = match &args.values {
        None => serde_json::Map::new(),
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| CommandError::input(format!("{}: {e}", p.display())))?;
            let v: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| CommandError::input(format!("{}: {}", p.display(), gf_pattern::SpecError::from(e))))?;
            match v {
                serde_json::Value::Object(m) => m,
                _ => {
                    return Err(CommandError::input(format!(
                        "{}: values: expected an object of name -> value",
                        p.display()
                    )))
                }
            }
        }
    };
    let origin = args.values.as_ref().unwrap_or(&args.template);
    spec.apply_values(&values).map_err(|e| CommandError::input(format!("{}: {e}", origin.display())))?;
    let self_intersecting_panel =
        first_self_intersecting_panel(&spec, args.intersection_test.into()).map(|id| spec.panel(id).name.clone());
    write_atomic(&args.output, spec.to_json_string().as_bytes(), true)?;
    Ok(ApplyReport { self_intersecting_panel })
}
