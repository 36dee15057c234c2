//! A spec as the stages take it: loaded (errors name the file), meshed and placed, and the output folder.

use super::StageError;
use gf_mesh::{assemble, AssemblyOptions, Garment};
use std::path::Path;

/// Load a spec for a stage: errors name the file (input errors).
pub fn load_spec(path: &Path) -> Result<(String, gf_pattern::Spec), StageError> {
    let (spec, _) = gf_pattern::load_spec_file(path)?;
    Ok((gf_pattern::spec_name(path, &spec), spec))
}

/// Mesh and place a spec; mesh errors are input errors naming the file.
pub fn assemble_spec(path: &Path, spec: &gf_pattern::Spec, opts: &AssemblyOptions) -> Result<Garment, StageError> {
    let g = assemble(spec, opts).map_err(|e| StageError::input(format!("{}: {e}", path.display())))?;
    for w in &g.warnings {
        tracing::warn!(spec = %path.display(), "{w}");
    }
    Ok(g)
}

/// Create the output folder if needed.
pub fn output_dir(dir: &Path) -> Result<(), StageError> {
    std::fs::create_dir_all(dir).map_err(|e| StageError::io(dir, e))
}
