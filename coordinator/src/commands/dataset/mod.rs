//! `garmentfarm dataset <verb>`: tools for a finished dataset (ours or one in the original 2021 layout),
//! one module per verb. Each reads the dataset through `crate::dataset::index::DatasetIndex`.

pub mod validate;
pub mod validate_deep;

use crate::cli::DatasetCommand;
use crate::CommandError;

/// Run one `dataset` verb; problems found (validate) are exit code 1.
pub fn run(cmd: DatasetCommand) -> Result<(), CommandError> {
    match cmd {
        DatasetCommand::Validate(a) => {
            let opts = validate::ValidateOptions { deep: a.deep, body: a.body.clone() };
            let r = validate::validate(&a.dir, &opts)?;
            if a.json {
                println!("{}", serde_json::to_string_pretty(&r).map_err(|e| CommandError::Other(e.into()))?);
            } else {
                print!("{}", validate::report_text(&r, &a.dir));
            }
            if !r.problems.is_empty() {
                return Err(CommandError::Other(anyhow::anyhow!(
                    "{}: {} problems",
                    a.dir.display(),
                    r.problems.len()
                )));
            }
        }
    }
    Ok(())
}
