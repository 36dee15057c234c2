//! The command line: one binary, `garmentfarm`, with a subcommand per job.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Debug, Parser)]
#[command(name = "garmentfarm", version, about = "Synthetic datasets of 3D garments with their sewing patterns")]
pub struct Cli {
    /// Worker threads for parallel work (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    /// Log format on stderr.
    #[arg(long, global = true, value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum LogFormat {
    Text,
    Json,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Load and normalise a template, apply parameter values and constraints, write the spec (2021 form).
    Apply(ApplyArgs),
    /// Sample a dataset of designs from one or more templates (2021 layout: specs, SVG and PNG pictures).
    Sample(SampleArgs),
    /// Measure throughput (designs per minute and more).
    #[command(subcommand)]
    Bench(BenchCommand),
}

#[derive(Debug, Clone, Copy, Default, ValueEnum)]
pub enum IntersectionTestArg {
    /// The true quadratic-Bezier outline (default).
    #[default]
    Curve,
    /// The control polygon, as the 2021 original (rejects some valid designs).
    ControlPolygon,
}

impl From<IntersectionTestArg> for gf_pattern::IntersectionTest {
    fn from(a: IntersectionTestArg) -> Self {
        match a {
            IntersectionTestArg::Curve => Self::Curve,
            IntersectionTestArg::ControlPolygon => Self::ControlPolygon,
        }
    }
}

#[derive(Debug, Args)]
pub struct ApplyArgs {
    /// Template (or spec) JSON in the 2021 format.
    pub template: PathBuf,
    /// JSON object of parameter values, name -> number or list (additive lengths in cm); missing names keep
    /// their default. Without it, all defaults.
    #[arg(long)]
    pub values: Option<PathBuf>,
    /// Output spec file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Outline used to report self-intersecting panels (a warning; the spec is still written).
    #[arg(long, value_enum, default_value_t)]
    pub intersection_test: IntersectionTestArg,
}

#[derive(Debug, Args)]
pub struct SampleArgs {
    /// Template JSON files; none = every built-in template.
    pub templates: Vec<PathBuf>,
    /// Designs per template.
    #[arg(long, default_value_t = 10)]
    pub count: u64,
    /// Dataset seed: sample i is a pure function of (seed, template name, i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output dataset folder (must not exist, or be empty).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Dataset name in dataset_properties.json (default: the folder name).
    #[arg(long)]
    pub name: Option<String>,
    #[arg(long, value_enum, default_value_t)]
    pub intersection_test: IntersectionTestArg,
    /// Value draws per design before it is recorded as a sampling failure.
    #[arg(long, default_value_t = gf_pattern::sample::DEFAULT_MAX_ATTEMPTS)]
    pub max_attempts: u32,
    /// Do not show a progress bar.
    #[arg(long)]
    pub quiet: bool,
}

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// Designs per minute per template, in memory and with spec + SVG + PNG written, 1 thread and all threads.
    Sample(BenchSampleArgs),
}

#[derive(Debug, Args)]
pub struct BenchSampleArgs {
    /// Templates to measure (default: ../shared/reference/templates if present, else the built-in ones).
    pub templates: Vec<PathBuf>,
    /// Designs per measurement.
    #[arg(long, default_value_t = 2000)]
    pub count: u64,
    /// Designs per measurement when files are written.
    #[arg(long, default_value_t = 500)]
    pub file_count: u64,
}
