//! A dataset folder is built in a scratch folder beside its target and renamed into place when complete, so
//! an interrupted command never leaves half a dataset; an existing non-empty target is refused.

use crate::DatasetError;
use std::path::Path;

/// Refuse to touch a folder that already holds something: nothing already written is overwritten.
pub fn check_output(output: &Path) -> Result<(), DatasetError> {
    match std::fs::read_dir(output) {
        Ok(mut rd) => {
            if rd.next().is_some() {
                return Err(DatasetError::input(format!(
                    "{}: output folder exists and is not empty",
                    output.display()
                )));
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotADirectory => {
            Err(DatasetError::input(format!("{}: output exists and is not a folder", output.display())))
        }
        Err(e) => Err(DatasetError::io(output, e)),
    }
}

/// Run `build(scratch, folder name)` and rename the scratch folder to `output`; on an error the scratch
/// folder is removed and `output` is untouched. Checks `output` first ([`check_output`]).
pub fn build_in_place<T, E: From<DatasetError>>(
    output: &Path,
    build: impl FnOnce(&Path, &str) -> Result<T, E>,
) -> Result<T, E> {
    check_output(output)?;
    let folder = output
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| DatasetError::input(format!("{}: not a folder path", output.display())))?;
    let parent = output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(parent).map_err(|e| DatasetError::io(parent, e))?;
    let scratch = parent.join(format!(".{folder}.partial-{}", std::process::id()));
    let value = match build(&scratch, &folder) {
        Ok(v) => v,
        Err(e) => {
            let _ = std::fs::remove_dir_all(&scratch);
            return Err(e);
        }
    };
    if output.exists() {
        std::fs::remove_dir(output).map_err(|e| DatasetError::io(output, e))?;
    }
    std::fs::rename(&scratch, output).map_err(|e| DatasetError::io(output, e))?;
    Ok(value)
}
