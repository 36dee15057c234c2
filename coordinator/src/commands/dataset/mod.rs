//! `garmentfarm dataset <verb>`: tools for a finished dataset (ours or one in the original 2021 layout),
//! one module per verb. Each reads the dataset through `crate::dataset::index::DatasetIndex`, except
//! `requeue`, which reopens the farm run that made it.

pub mod merge;
pub mod requeue;
pub mod sheet;
pub mod split;
pub mod stats;
pub mod stats_report;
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
                return Err(CommandError::Other(anyhow::anyhow!("{}: {} problems", a.dir.display(), r.problems.len())));
            }
        }
        DatasetCommand::Split(a) => {
            let opts =
                split::SplitOptions { valid: a.valid, test: a.test, seed: a.seed, include_failed: a.include_failed };
            let s = split::run(&a.dir, &opts, &a.output)?;
            println!(
                "wrote {}: {} training, {} validation, {} test ({} failed garments left out)",
                a.output.display(),
                s.training.len(),
                s.validation.len(),
                s.test.len(),
                s.left_out
            );
        }
        DatasetCommand::Merge(a) => {
            let inputs: Vec<&std::path::Path> = a.inputs.iter().map(|p| p.as_path()).collect();
            let r = merge::merge(&inputs, &a.output)?;
            println!(
                "merged {} datasets into {}: {} datapoints ({} files linked, {} copied)",
                inputs.len(),
                a.output.display(),
                r.datapoints,
                r.linked,
                r.copied
            );
        }
        DatasetCommand::Sheet(a) => {
            let opts = sheet::SheetOptions {
                template: a.template.clone(),
                flag: a.flag.clone(),
                per_page: a.per_page,
                thumb: a.thumb,
            };
            let r = sheet::sheet(&a.dir, &opts, &a.output)?;
            let pages: Vec<String> = r.pages.iter().map(|p| p.display().to_string()).collect();
            println!("{} garments on {} pages: {}", r.garments, pages.len(), pages.join(", "));
        }
        DatasetCommand::Requeue(a) => requeue::run(&a)?,
        DatasetCommand::Stats(a) => {
            let r = stats::stats(&a.dir, &a.output)?;
            println!("wrote {} and {} ({} plots)", r.markdown.display(), r.html.display(), r.plots);
        }
    }
    Ok(())
}
