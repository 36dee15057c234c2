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
    /// Write our default body (or one built from the given measurements) as an OBJ in cm.
    Body(BodyArgs),
    /// Mesh a spec's panels, place them in 3D and pair the seams (no simulation).
    Assemble(AssembleArgs),
    /// Sew and drape a spec on a body with the CPU cloth solver; failures are flagged in the stats file.
    Drape(DrapeArgs),
    /// Scan imitation (SPEC B.10): remove the garment faces an outside 3D scanner cannot see.
    Scan(ScanArgs),
    /// Front and back pictures of a garment on its body (PNG), optionally coloured by segmentation.
    Render(RenderArgs),
    /// Measure throughput (designs per minute and more).
    #[command(subcommand)]
    Bench(BenchCommand),
    /// Make a whole dataset on this machine: an embedded coordinator and local workers. Re-run to resume.
    Run(crate::cli_farm::RunArgs),
    /// Serve a farm run to pull workers (gRPC): the run's source of truth.
    Coordinator(crate::cli_farm::CoordinatorArgs),
    /// Pull tasks from a coordinator and run them.
    Worker(crate::cli_farm::WorkerArgs),
    /// Progress of a farm run: per stage done / leased / failed / dead, throughput, ETA.
    Status(crate::cli_farm::StatusArgs),
    /// Tools for a finished dataset: validate, stats, split, merge, sheet, requeue.
    #[command(subcommand)]
    Dataset(DatasetCommand),
    /// A local web app: design templates with live patterns, drape them, browse datasets.
    Studio(StudioArgs),
}

#[derive(Debug, Args)]
pub struct StudioArgs {
    /// Folder of template JSON files (and body OBJs) to offer beside the built-in templates; read only.
    #[arg(long)]
    pub templates: Option<PathBuf>,
    /// Dataset folder to browse (2021 layout, finished or running); repeat for several. Read only.
    #[arg(long)]
    pub dataset: Vec<PathBuf>,
    /// Address to serve on. Anything but loopback needs --token. Port 0 picks a free port (the URL is logged).
    #[arg(long, default_value = "127.0.0.1:8731")]
    pub listen: std::net::SocketAddr,
    /// Access token: every request must carry it (the page takes it once as `?token=` and keeps a cookie).
    #[arg(long, env = "GARMENTFARM_STUDIO_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
}

#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Check that a dataset is intact: every datapoint complete and parseable, and the properties agreeing
    /// with the folders. Exit 1 with the list of problems.
    Validate(ValidateArgs),
    /// Training / validation / test lists (NeuralTailor's `data_split_on_full_dataset.json` form), stratified
    /// by template; failed garments are left out unless --include-failed.
    Split(SplitArgs),
    /// One dataset from several runs: hard links where possible, copies otherwise; names must stay unique.
    Merge(MergeArgs),
    /// Contact sheets of the front renders with their names (failed garments' names in red).
    Sheet(SheetArgs),
    /// A report (Markdown and HTML, PNG plots) of what the dataset holds: templates, failures, times,
    /// vertex counts, parameter values, fabrics and bodies.
    Stats(StatsArgs),
    /// Put failed (by flag) or dead tasks of a stage back in the queue, optionally with new stage settings,
    /// and run them again with the later stages of their garments (a finished run is reopened).
    Requeue(crate::cli_farm::RequeueArgs),
}

#[derive(Debug, Args)]
pub struct StatsArgs {
    /// Dataset folder.
    pub dir: PathBuf,
    /// Report folder (created): `report.md`, `report.html`, `plots/`.
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Debug, Args)]
pub struct SheetArgs {
    /// Dataset folder.
    pub dir: PathBuf,
    /// Only this template's garments.
    #[arg(long)]
    pub template: Option<String>,
    /// Only garments with this failure flag (`slid_off`, `intersect_self`, `scan_imitation`, `dead`, ...).
    #[arg(long)]
    pub flag: Option<String>,
    /// Garments per page; pages after the first are `SHEET_2.png`, `SHEET_3.png`, ...
    #[arg(long, default_value_t = 48)]
    pub per_page: usize,
    /// Size of each picture (px).
    #[arg(long, default_value_t = 200)]
    pub thumb: u32,
    /// Output PNG (the first page).
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Debug, Args)]
pub struct SplitArgs {
    /// Dataset folder.
    pub dir: PathBuf,
    /// Fraction of each template's garments for validation.
    #[arg(long, default_value_t = 0.1)]
    pub valid: f64,
    /// Fraction of each template's garments for testing.
    #[arg(long, default_value_t = 0.1)]
    pub test: f64,
    /// Seed of the split: the same seed gives the same split.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Keep the garments listed as failures.
    #[arg(long)]
    pub include_failed: bool,
    /// Output split file.
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Dataset folders to merge (two or more).
    #[arg(required = true, num_args = 2..)]
    pub inputs: Vec<PathBuf>,
    /// Output dataset folder (must not exist, or be empty).
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Debug, Args)]
pub struct ValidateArgs {
    /// Dataset folder (ours, or the original 2021 layout).
    pub dir: PathBuf,
    /// Also measure every drape again on its body and compare with the recorded measures and flags.
    #[arg(long)]
    pub deep: bool,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Body OBJ the garments were draped on, for --deep on a dataset draped on an OBJ.
    #[arg(long)]
    pub body: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BodyArgs {
    /// Output OBJ file.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Rebuild the body a datapoint was draped on from its `<name>_body.json` (bit-identical).
    #[arg(long, conflicts_with_all = ["sex", "height", "bust", "waist", "hips", "shoulder_width", "arm_length", "inseam"])]
    pub from: Option<PathBuf>,
    #[command(flatten)]
    pub measurements: BodyMeasurementArgs,
}

/// Body measurements in cm; any not given keep the default value for the sex.
#[derive(Debug, Args, Clone, Default)]
pub struct BodyMeasurementArgs {
    /// `female` (default: the SMPL average woman) or `male` (GarmentCode's mean man).
    #[arg(long, value_parser = ["female", "male"])]
    pub sex: Option<String>,
    #[arg(long)]
    pub height: Option<f64>,
    #[arg(long)]
    pub bust: Option<f64>,
    #[arg(long)]
    pub waist: Option<f64>,
    #[arg(long)]
    pub hips: Option<f64>,
    #[arg(long)]
    pub shoulder_width: Option<f64>,
    #[arg(long)]
    pub arm_length: Option<f64>,
    #[arg(long)]
    pub inseam: Option<f64>,
}

#[derive(Debug, Args)]
pub struct AssembleArgs {
    /// Spec (or template) JSON.
    pub spec: PathBuf,
    /// Body OBJ (any units by the 2021 rule), or a `<name>_body.json` record: our body rebuilt from it, the
    /// garment placed by its measurements as the farm places it; default: our built-in body.
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Target mesh edge length (cm).
    #[arg(long, default_value_t = gf_mesh::DEFAULT_RESOLUTION_CM)]
    pub resolution: f64,
    /// Pair this stitch head-to-head instead of head-to-tail (repeatable; index into pattern.stitches).
    #[arg(long = "flip-seam")]
    pub flip_seams: Vec<usize>,
}

#[derive(Debug, Args)]
pub struct DrapeArgs {
    /// Spec (or template) JSON.
    pub spec: PathBuf,
    /// Body OBJ (any units by the 2021 rule), or a `<name>_body.json` record: our body rebuilt from it, the
    /// garment placed by its measurements as the farm places it; default: our built-in body.
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Simulation settings: our JSON (see ARCHITECTURE.md) or a 2021 sim-props file.
    #[arg(long)]
    pub sim: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Pair this stitch head-to-head instead of head-to-tail (repeatable).
    #[arg(long = "flip-seam")]
    pub flip_seams: Vec<usize>,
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
    /// Meshing (flatten + triangulate + place + pair) time per template.
    Mesh(BenchTemplatesArgs),
    /// Drape per template: vertices, steps, ms per step, wall time, outcome; 1 and 2 threads, two resolutions.
    Drape(BenchDrapeArgs),
    /// Drape scenarios: every template at its defaults and N random designs each on the reference body; fails
    /// (exit 1) unless every default drape and at least 95 % of the designs have no failure flag.
    Scenarios(BenchScenariosArgs),
    /// Farm dispatch: lease + complete per second and latency with N clients on loopback (durable).
    Dispatch(crate::cli_farm::BenchDispatchArgs),
    /// Farm crash stress: kill the coordinator at random moments, check nothing is lost or doubled.
    Crash(crate::cli_farm::BenchCrashArgs),
    /// Scan imitation: seconds per garment (synthetic 10k / 40k faces and any OBJs given), 1 and 2 threads.
    Scan(BenchStageArgs),
    /// Front + back renders: seconds per garment (synthetic 10k / 40k faces and any OBJs given), 1 and 2 threads.
    Render(BenchStageArgs),
    /// `dataset validate` (not deep): datapoints per minute over DIR's datapoints hard-linked to --count.
    Validate(BenchValidateArgs),
    /// The studio: pattern redraw round trip per template over HTTP, and dataset page loads on a generated
    /// tree of --count datapoint folders.
    Studio(BenchStudioArgs),
}

#[derive(Debug, Args)]
pub struct BenchStudioArgs {
    /// Template files to time (default: the built-in templates).
    pub templates: Vec<PathBuf>,
    /// Redraws per template (each with new random values).
    #[arg(long, default_value_t = 50)]
    pub repeat: usize,
    /// Datapoint folders of the generated dataset (0: skip the dataset part).
    #[arg(long, default_value_t = 100_000)]
    pub count: usize,
}

#[derive(Debug, Args)]
pub struct BenchValidateArgs {
    /// A finished dataset that validates clean; its datapoints are copied (hard links) to make the set.
    pub dir: PathBuf,
    /// Datapoints in the measured set.
    #[arg(long, default_value_t = 2000)]
    pub count: usize,
    /// Runs (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
}

#[derive(Debug, Args)]
pub struct BenchTemplatesArgs {
    /// Templates (default: ../shared/reference/templates if present, else the built-in ones).
    pub templates: Vec<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BenchDrapeArgs {
    /// Templates (default: ../shared/reference/templates if present, else the built-in ones).
    pub templates: Vec<PathBuf>,
    /// Body OBJ (default: ../shared/reference/bodies/f_smpl_template.obj if present, else our body).
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Mesh resolutions to measure (cm).
    #[arg(long, value_delimiter = ',', default_values_t = vec![gf_mesh::DEFAULT_RESOLUTION_CM, 2.0])]
    pub resolutions: Vec<f64>,
    /// Thread counts to measure.
    #[arg(long, value_delimiter = ',', default_values_t = vec![1, 2])]
    pub threads: Vec<usize>,
}

#[derive(Debug, Args)]
pub struct BenchScenariosArgs {
    /// Templates (default: ../shared/reference/templates if present, else the built-in ones).
    pub templates: Vec<PathBuf>,
    /// Body OBJ (default: ../shared/reference/bodies/f_smpl_template.obj if present, else our body).
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Random designs per template (besides the defaults).
    #[arg(long, default_value_t = 20)]
    pub designs: u64,
    /// Dataset seed of the designs (design i of a template is a pure function of it).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Mesh resolution (cm).
    #[arg(long, default_value_t = gf_mesh::DEFAULT_RESOLUTION_CM)]
    pub resolution: f64,
    /// Simulation settings (our JSON or a 2021 sim-props file); the resolution flag wins.
    #[arg(long)]
    pub sim: Option<PathBuf>,
    /// Least fraction of clean designs.
    #[arg(long, default_value_t = 0.95)]
    pub min_clean: f64,
    /// Keep every drape's outputs here (default: a scratch folder, removed).
    #[arg(long)]
    pub keep: Option<PathBuf>,
    /// Fabric presets, comma-separated (`denim,cotton_jersey`): the whole set once per fabric (default: the
    /// sim config's fabric).
    #[arg(long, value_delimiter = ',')]
    pub fabrics: Vec<String>,
    /// Bodies drawn from the population (women and men alternately), each design graded to its body; 0 =
    /// the reference (or `--body`) body only.
    #[arg(long, default_value_t = 0)]
    pub bodies: usize,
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
    /// Designs of the whole-process figure: this binary run as `--threads 1 sample TEMPLATE --count N`.
    #[arg(long, default_value_t = 2000)]
    pub process_count: u64,
    /// Runs of the whole-process figure (best and median are reported).
    #[arg(long, default_value_t = 5)]
    pub process_repeat: usize,
    /// Template of the whole-process figure (default: the reference `tee.json` when present, else the
    /// built-in `tee_basic`).
    #[arg(long)]
    pub process_template: Option<PathBuf>,
    /// Only the whole-process figure.
    #[arg(long)]
    pub process_only: bool,
    /// Measure this garmentfarm binary in the whole-process figure instead of this one (to compare builds).
    #[arg(long)]
    pub process_binary: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct ScanArgs {
    /// Draped garment OBJ (`<name>_sim.obj`; the output name drops the `_sim`).
    pub mesh: PathBuf,
    /// Its segmentation: one label per OBJ vertex (`<name>_sim_segmentation.txt`).
    #[arg(long)]
    pub segmentation: PathBuf,
    /// Body OBJ the garment was draped on (any units by the 2021 rule); default: our built-in body.
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Rays shot from each face centre.
    #[arg(long, default_value_t = gf_scan::DEFAULT_RAYS)]
    pub rays: u32,
    /// Rays that must reach the camera box for a face to be kept.
    #[arg(long, default_value_t = gf_scan::DEFAULT_VISIBLE)]
    pub visible: u32,
    /// Seed of the ray directions (the sample seed); default: derived from the garment name.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Garment OBJ (`<name>_sim.obj` gives `<name>_camera_front.png` and `<name>_camera_back.png`).
    pub mesh: PathBuf,
    /// Body OBJ (any units by the 2021 rule), or a `<name>_body.json` record: our body rebuilt from it, the
    /// garment placed by its measurements as the farm places it; default: our built-in body.
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Colour the garment by these labels (one per OBJ vertex), with the 2021 viewer's palette.
    #[arg(long)]
    pub segmentation: Option<PathBuf>,
    /// Output folder (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Width and height of the pictures in pixels.
    #[arg(long, default_value_t = gf_render::DEFAULT_SIZE)]
    pub size: u32,
    /// Garment colour: `R,G,B` in 0..1 (linear, as the 2021 `garment_color`) or `#RRGGBB` (sRGB); default
    /// 0.8,0.2,0.2.
    #[arg(long, visible_alias = "garment-colour", value_parser = gf_render::parse_colour)]
    pub garment_color: Option<gf_render::Rgb>,
    /// Samples per pixel along each axis (anti-aliasing).
    #[arg(long, default_value_t = gf_render::DEFAULT_SUPERSAMPLE)]
    pub supersample: u32,
}

#[derive(Debug, Args)]
pub struct BenchStageArgs {
    /// Draped garment OBJs to measure besides the synthetic ones.
    pub meshes: Vec<PathBuf>,
    /// Body OBJ; default: our built-in body.
    #[arg(long)]
    pub body: Option<PathBuf>,
    /// Runs per measurement (the median is reported).
    #[arg(long, default_value_t = 3)]
    pub repeat: u32,
}
