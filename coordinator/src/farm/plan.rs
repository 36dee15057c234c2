//! The plan of a run, derived from its stored config alone: the garments (name and seed of sample i of
//! template t, exactly as `garmentfarm sample` draws them), the task list, and the files every run writes
//! once (template copies, the body).

use super::artifacts::{fsync_dir, BODY_INPUT};
use super::config::BodySpec;
use super::record::RunMeta;
use super::FarmError;
use super::FarmPaths;
use crate::dataset::atomic::write_atomic;
use crate::dataset::layout;
use crate::templates::Template;
use gf_pattern::draw::Drawing;
use gf_pattern::sample::{sample_design, sample_name, sample_seed};
use gf_task::{ArtifactEntry, ArtifactName, StageStats, TaskId};
use sha2::{Digest, Sha256};

/// One datapoint of the run.
#[derive(Debug, Clone)]
pub struct Garment {
    pub name: String,
    pub template: usize,
    pub index: u64,
    /// The sample seed (`gf_pattern::sample::sample_seed`).
    pub seed: u64,
}

#[derive(Debug)]
pub struct Plan {
    pub meta: RunMeta,
    pub templates: Vec<Template>,
    pub garments: Vec<Garment>,
    /// Every task, in garment order then pipeline order: (garment index, id).
    pub tasks: Vec<(usize, TaskId)>,
    /// The `body.obj` input of leased tasks, when the run uses an OBJ body.
    pub body_input: Option<ArtifactEntry>,
    /// The body sampler, when the run samples a body per garment.
    pub body_sampler: Option<gf_body::BodySampler>,
}

impl Plan {
    pub fn new(meta: RunMeta) -> Result<Self, FarmError> {
        let c = &meta.config;
        let templates = c.load_templates()?;
        let mut garments = Vec::new();
        for (ti, t) in c.templates.iter().enumerate() {
            for i in 0..t.count {
                let seed = sample_seed(c.seed, &t.name, i);
                // A finished design is one garment under its own name.
                let name = if t.fixed { t.name.clone() } else { sample_name(&t.name, seed) };
                garments.push(Garment { name, template: ti, index: i, seed });
            }
        }
        let mut names: Vec<&str> = garments.iter().map(|g| g.name.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(FarmError::input(format!("two samples drew the same name `{}`: change the seed", w[0])));
        }
        let tasks = garments
            .iter()
            .enumerate()
            .flat_map(|(gi, g)| c.stages.iter().map(move |s| (gi, TaskId::new(g.name.clone(), *s))))
            .collect();
        let body_input = match &c.body {
            BodySpec::Default | BodySpec::Sample { .. } => None,
            BodySpec::Obj { sha256, .. } => {
                let mut h = [0u8; 32];
                for (i, b) in h.iter_mut().enumerate() {
                    *b = u8::from_str_radix(&sha256[2 * i..2 * i + 2], 16).unwrap_or(0);
                }
                Some((ArtifactName::new(BODY_INPUT).expect("valid name"), h))
            }
        }
        .map(|(name, sha256)| ArtifactEntry { name, size: 0, sha256 });
        let body_sampler = c.body.sampler();
        let mut plan = Self { meta, templates, garments, tasks, body_input, body_sampler };
        if let (Some(b), BodySpec::Obj { path, .. }) = (&mut plan.body_input, &plan.meta.config.body) {
            b.size = std::fs::metadata(path).map(|m| m.len()).unwrap_or(0);
        }
        Ok(plan)
    }

    /// A plan of `n` garments with nothing but a drape task each, ready at once (for `bench dispatch`).
    pub fn synthetic(n: u64, config: super::config::RunConfig, folder: &str) -> Self {
        let garments: Vec<Garment> =
            (0..n).map(|i| Garment { name: format!("bench_{i:08}"), template: 0, index: i, seed: i }).collect();
        let tasks = garments
            .iter()
            .enumerate()
            .map(|(gi, g)| (gi, TaskId::new(g.name.clone(), gf_task::Stage::Drape)))
            .collect();
        let meta = RunMeta { version: 1, config, folder: folder.to_owned() };
        Self { meta, templates: Vec::new(), garments, tasks, body_input: None, body_sampler: None }
    }

    /// The template copies in the dataset root and the body in the database folder. Idempotent (same bytes
    /// every time), so a resume simply writes them again.
    pub fn write_fixed_files(&self, paths: &FarmPaths) -> Result<(), FarmError> {
        std::fs::create_dir_all(&paths.dataset).map_err(|e| FarmError::io(&paths.dataset, e))?;
        for (t, _) in self.templates.iter().zip(&self.meta.config.templates).filter(|(_, e)| !e.fixed) {
            let dir = &paths.dataset;
            write_atomic(&dir.join(layout::template_spec(&t.name)), t.spec.to_json_string().as_bytes(), true)?;
            let d = Drawing::new(&t.spec, t.svg_scale, true);
            write_atomic(&dir.join(layout::template_svg(&t.name)), d.to_svg().as_bytes(), true)?;
            let png = d.to_png().ok_or_else(|| FarmError::input(format!("{}: drawing too large", t.origin)))?;
            write_atomic(&dir.join(layout::template_png(&t.name)), &png, true)?;
        }
        if let BodySpec::Obj { path, sha256, .. } = &self.meta.config.body {
            let dest = paths.inputs().join(BODY_INPUT);
            let ok = std::fs::read(&dest).map(|b| super::config::hex(&Sha256::digest(&b)) == *sha256).unwrap_or(false);
            if !ok {
                let bytes = std::fs::read(path).map_err(|e| FarmError::io(path, e))?;
                if super::config::hex(&Sha256::digest(&bytes)) != *sha256 {
                    return Err(FarmError::input(format!(
                        "{}: the body changed since the run started (its copy in the database is missing)",
                        path.display()
                    )));
                }
                std::fs::create_dir_all(paths.inputs()).map_err(|e| FarmError::io(paths.inputs(), e))?;
                write_atomic(&dest, &bytes, true)?;
            }
        }
        fsync_dir(&paths.dataset).map_err(|e| FarmError::io(&paths.dataset, e))?;
        Ok(())
    }

    /// Draw garment `g` and write its datapoint folder (the same bytes as `garmentfarm sample`), durably.
    /// A design whose every attempt self-intersects is a result (`fails: ["sampling"]`), not an error.
    pub fn sample(&self, g: usize, paths: &FarmPaths) -> Result<(Vec<ArtifactEntry>, StageStats), String> {
        let garment = &self.garments[g];
        let t = &self.templates[garment.template];
        let c = &self.meta.config;
        let mut stats = StageStats::default();
        let spec = if c.templates[garment.template].fixed {
            // A finished design is written as read (a lossless load and save).
            t.spec.clone()
        } else {
            let s = sample_design(&t.spec, &t.name, garment.seed, c.test(), c.sample_max_attempts)
                .map_err(|e| format!("{}: {e}", t.origin))?;
            let Some(spec) = s.spec else {
                stats.fails.push("sampling".into());
                return Ok((Vec::new(), stats));
            };
            spec
        };
        let dir = paths.dataset.join(&garment.name);
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        // The garment's body, a pure function of its seed like the design; with `grade` the design written
        // (and draped) is graded to it.
        let body = self.body_sampler.as_ref().map(|s| s.sample(garment.seed));
        let (spec, spec_text) = match (&body, &c.body) {
            (Some(m), BodySpec::Sample { grade: true, .. }) => crate::grade::graded(&spec, m),
            _ => {
                let text = spec.to_json_string();
                (spec, text)
            }
        };
        let drawing = Drawing::new(&spec, t.svg_scale, false);
        let png = drawing.to_png().ok_or_else(|| format!("{}: pattern drawing too large", garment.name))?;
        let mut files: Vec<(String, Vec<u8>)> = vec![
            (layout::SPEC_FILE.to_owned(), spec_text.into_bytes()),
            (layout::pattern_svg(&garment.name), drawing.to_svg().into_bytes()),
            (layout::pattern_png(&garment.name), png),
        ];
        if let (Some(m), BodySpec::Sample { write_mesh, .. }) = (&body, &c.body) {
            files.push((layout::body_json(&garment.name), gf_body::BodyRecord::new(m).to_json().into_bytes()));
            if *write_mesh {
                let mesh = gf_body::generate(m).map_err(|e| format!("{}: body: {e}", garment.name))?;
                files.push((layout::body_obj(&garment.name), mesh.to_obj_string().into_bytes()));
            }
        }
        let mut out = Vec::new();
        for (name, bytes) in files {
            write_atomic(&dir.join(&name), &bytes, true).map_err(|e| e.to_string())?;
            out.push(ArtifactEntry {
                name: ArtifactName::new(name).map_err(|e| e.to_string())?,
                size: bytes.len() as u64,
                sha256: Sha256::digest(&bytes).into(),
            });
        }
        fsync_dir(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        Ok((out, stats))
    }
}
