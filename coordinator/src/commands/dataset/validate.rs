//! `garmentfarm dataset validate`: is a dataset intact? Every datapoint has the files of the stages its run
//! had, and each parses: the spec, the OBJs (with `vt`, every vertex in a face, the counts its stats file
//! records), one segmentation label per vertex from the spec's panels plus `stitch`, PNGs of the right size
//! and complete. `dataset_properties.json` must agree with the folders: the size, every failure list and
//! per-garment stat names an existing garment (or a sampling failure), and no folder is an orphan.
//! `--deep` also measures every drape again (`validate_deep`). Datapoints are checked in parallel and the
//! problems listed in name order.

use super::validate_deep;
use crate::dataset::index::{DatasetIndex, Origin};
use crate::dataset::layout::{self, PROPERTIES_FILE};
use crate::CommandError;
use gf_task::Stage;
use gf_worker::stages::garment_obj::{parse_obj, ObjMesh};
use rayon::prelude::*;
use serde::Serialize;
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, Default)]
pub struct ValidateOptions {
    /// Measure each drape again and compare with its recorded flags.
    pub deep: bool,
    /// The body of a dataset draped on an OBJ (deep checks); default: what the properties name.
    pub body: Option<PathBuf>,
}

/// One problem: the file or folder (relative to the dataset) and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize)]
pub struct Problem {
    pub path: String,
    pub problem: String,
}

impl Problem {
    pub fn new(path: impl Into<String>, problem: impl Into<String>) -> Self {
        Self { path: path.into(), problem: problem.into() }
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.path, self.problem)
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct ValidateReport {
    pub datapoints: usize,
    pub deep: bool,
    pub problems: Vec<Problem>,
    pub seconds: f64,
}

/// What every datapoint is checked against, worked out once from the properties.
pub(super) struct Expect<'a> {
    pub ix: &'a DatasetIndex,
    pub failures: BTreeMap<&'a str, BTreeSet<&'a str>>,
    /// Garment -> stages at which it is a dead letter.
    dead: BTreeMap<&'a str, BTreeSet<Stage>>,
    /// Garment -> its drape flags in the properties (what its stats file must list).
    drape_flags: BTreeMap<&'a str, BTreeSet<&'a str>>,
    /// Scans and renders cut short by their wall-time budget (`<section>.stats.fails_by_kind.timeout`): they
    /// delivered no files.
    timed_out: BTreeMap<&'a str, BTreeSet<Stage>>,
    /// Width and height of the camera pictures.
    render_size: Option<(u32, u32)>,
    sampled_bodies: bool,
}

/// Check the dataset in `dir`.
pub fn validate(dir: &Path, opts: &ValidateOptions) -> Result<ValidateReport, CommandError> {
    let start = std::time::Instant::now();
    if !dir.is_dir() {
        return Err(CommandError::input(format!("{}: not a folder", dir.display())));
    }
    let ix = match DatasetIndex::open(dir) {
        Ok(ix) => ix,
        Err(e) => {
            let msg = e.to_string();
            let full = format!("{}: ", dir.join(PROPERTIES_FILE).display());
            let problem = msg.strip_prefix(&full).unwrap_or(&msg).to_owned();
            return Ok(ValidateReport {
                datapoints: 0,
                deep: opts.deep,
                problems: vec![Problem::new(PROPERTIES_FILE, problem)],
                seconds: start.elapsed().as_secs_f64(),
            });
        }
    };
    let mut problems = Vec::new();
    let expect = Expect::new(&ix, &mut problems);
    properties_agree(&ix, &mut problems);
    let deep = if opts.deep { Some(validate_deep::DeepContext::new(&ix, opts.body.as_deref())?) } else { None };
    let names: Vec<&str> = ix.datapoints().collect();
    let per_point: Vec<Vec<Problem>> = names
        .par_iter()
        .map(|name| {
            let mut p = Vec::new();
            let files = check_datapoint(&expect, name, &mut p);
            if let (Some(d), Some(files)) = (&deep, files) {
                d.check(&expect, name, &files, &mut p);
            }
            p
        })
        .collect();
    problems.extend(per_point.into_iter().flatten());
    Ok(ValidateReport { datapoints: names.len(), deep: opts.deep, problems, seconds: start.elapsed().as_secs_f64() })
}

impl<'a> Expect<'a> {
    fn new(ix: &'a DatasetIndex, problems: &mut Vec<Problem>) -> Self {
        let mut dead: BTreeMap<&str, BTreeSet<Stage>> = BTreeMap::new();
        let mut drape_flags: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
        for l in &ix.fail_lists {
            for n in &l.names {
                if l.flag == "dead" {
                    dead.entry(n).or_default().insert(l.stage);
                } else if l.stage == Stage::Drape && l.flag != "crashes" {
                    drape_flags.entry(n).or_default().insert(&l.flag);
                }
            }
        }
        let render = &ix.props["render"]["config"];
        let render_size = if !ix.stages.contains(&Stage::Render) {
            None
        } else if let Some(r) = render.get("resolution") {
            // The 2021 renderer: `resolution: [w, h]`.
            match r.as_array().map(|a| a.iter().filter_map(Value::as_u64).collect::<Vec<_>>()).as_deref() {
                Some(&[w, h]) => Some((w as u32, h as u32)),
                _ => {
                    problems.push(Problem::new(
                        PROPERTIES_FILE,
                        format!("`render.config.resolution`: expected [width, height], got {r}"),
                    ));
                    None
                }
            }
        } else {
            match render.get("size") {
                None => Some((gf_render::DEFAULT_SIZE, gf_render::DEFAULT_SIZE)),
                Some(s) => match s.as_u64().and_then(|n| u32::try_from(n).ok()) {
                    Some(n) => Some((n, n)),
                    None => {
                        problems.push(Problem::new(
                            PROPERTIES_FILE,
                            format!("`render.config.size`: expected a whole number, got {s}"),
                        ));
                        None
                    }
                },
            }
        };
        let sampled_bodies = ix.props["body"].get("sample").is_some();
        let mut timed_out: BTreeMap<&str, BTreeSet<Stage>> = BTreeMap::new();
        for stage in [Stage::Scan, Stage::Render] {
            let list = ix.props[stage.section()]["stats"]["fails_by_kind"]["timeout"].as_array();
            for n in list.into_iter().flatten().filter_map(Value::as_str) {
                timed_out.entry(n).or_default().insert(stage);
            }
        }
        Self { ix, failures: ix.failures(), dead, drape_flags, timed_out, render_size, sampled_bodies }
    }

    /// Whether files of `stage` may be missing for `name`: the 2021 rule excuses every listed failure; a
    /// farm run delivers files for every finished task, so only dead letters (at this stage or upstream),
    /// drapes of patterns that could not be loaded (no mesh) and timed-out scans and renders are excused.
    fn excused(&self, name: &str, stage: Stage) -> bool {
        match self.ix.origin {
            Origin::Original => self.failures.contains_key(name),
            Origin::Farm => {
                let dead = self.dead.get(name);
                let mut s = Some(stage);
                while let Some(st) = s {
                    if dead.is_some_and(|d| d.contains(&st)) {
                        return true;
                    }
                    s = st.upstream();
                }
                if self.timed_out.get(name).is_some_and(|t| t.contains(&stage)) {
                    return true;
                }
                stage != Stage::Sample && self.drape_flags.get(name).is_some_and(|f| f.contains("pattern_loading"))
            }
        }
    }
}

/// The size, failure lists, per-garment stats and folders of the properties agree with each other.
fn properties_agree(ix: &DatasetIndex, problems: &mut Vec<Problem>) {
    let folders: BTreeSet<&str> = ix.folders.iter().map(String::as_str).collect();
    let sampling = ix.sampling_failures();
    let datapoints = ix.datapoints().count();
    let unsampled = sampling.iter().filter(|n| !folders.contains(*n)).count();
    match ix.props["size"].as_u64() {
        None => problems
            .push(Problem::new(PROPERTIES_FILE, format!("`size`: expected a whole number, got {}", ix.props["size"]))),
        Some(size) if size as usize != datapoints + unsampled => problems.push(Problem::new(
            PROPERTIES_FILE,
            format!(
                "`size` is {size} but the dataset has {datapoints} datapoint folders and {unsampled} sampling failures"
            ),
        )),
        Some(_) => {}
    }
    let leased = ix.stages.iter().any(|s| s.is_leased());
    if leased && ix.props["frozen"] != Value::Bool(true) {
        problems.push(Problem::new(PROPERTIES_FILE, "`frozen` is not true: the run has not finished"));
    }
    let mut known: BTreeSet<&str> = BTreeSet::new();
    for l in &ix.fail_lists {
        for n in &l.names {
            known.insert(n);
            let sampling_list = l.stage == Stage::Sample;
            if sampling_list && folders.contains(n.as_str()) {
                problems.push(Problem::new(PROPERTIES_FILE, format!("`{}` names `{n}`, which has a folder", l.path)));
            } else if !sampling_list && !folders.contains(n.as_str()) {
                problems.push(Problem::new(PROPERTIES_FILE, format!("`{}` names `{n}`, which has no folder", l.path)));
            }
        }
    }
    // Per-garment stats (`sim.stats.sim_time`, `render.stats.render_time`, ...): objects keyed by garment.
    for stage in ix.stages.iter().filter(|s| s.is_leased()) {
        let section = stage.section();
        let Some(stats) = ix.props[section]["stats"].as_object() else { continue };
        for (key, v) in stats {
            let Some(m) = v.as_object().filter(|_| !key.starts_with("fails")) else { continue };
            for n in m.keys() {
                known.insert(n);
                if !folders.contains(n.as_str()) {
                    problems.push(Problem::new(
                        PROPERTIES_FILE,
                        format!("`{section}.stats.{key}` names `{n}`, which has no folder"),
                    ));
                }
            }
        }
    }
    for f in &ix.folders {
        if ix.template_of(f).is_none() {
            let ts = ix.templates.join("`, `");
            problems.push(Problem::new(
                f.as_str(),
                format!("not a datapoint: the name starts with none of the templates `{ts}`"),
            ));
        } else if leased && !known.contains(f.as_str()) {
            problems.push(Problem::new(f.as_str(), "an orphan: no list or stats of dataset_properties.json names it"));
        }
    }
}

/// What the files of one datapoint held, for the deep checks.
pub(super) struct DatapointFiles {
    pub sim_mesh: Option<ObjMesh>,
    pub sim_stats: Option<Value>,
    /// Per vertex of the sim mesh: labelled `stitch` (a seam vertex), when the labels matched the mesh.
    pub sim_stitch: Option<Vec<bool>>,
}

/// Check one datapoint folder; returns what the deep checks need (none when its spec is unreadable).
fn check_datapoint(e: &Expect, name: &str, problems: &mut Vec<Problem>) -> Option<DatapointFiles> {
    let dir = e.ix.root.join(name);
    let rel = |f: &str| format!("{name}/{f}");
    let mut present: BTreeSet<String> = BTreeSet::new();
    match std::fs::read_dir(&dir) {
        Ok(rd) => {
            for entry in rd.flatten() {
                present.insert(entry.file_name().to_string_lossy().into_owned());
            }
        }
        Err(err) => {
            problems.push(Problem::new(name, format!("cannot be read: {err}")));
            return None;
        }
    }
    let known: BTreeSet<String> = Stage::ALL.iter().flat_map(|s| s.artifact_names(name)).collect();
    for f in &present {
        if !known.contains(f) {
            problems.push(Problem::new(rel(f), "unexpected file (a leftover, or from another datapoint)"));
        }
    }
    let mut require = |stage: Stage, files: &[String]| {
        if e.excused(name, stage) {
            return;
        }
        for f in files {
            if !present.contains(f) {
                problems.push(Problem::new(rel(f), format!("missing (a {stage} output)")));
            }
        }
    };
    let n = name;
    let mut sample = vec![layout::SPEC_FILE.to_owned(), layout::pattern_svg(n), layout::pattern_png(n)];
    if e.sampled_bodies {
        sample.push(layout::body_json(n));
    }
    require(Stage::Sample, &sample);
    let has = |s: Stage| e.ix.stages.contains(&s);
    if has(Stage::Drape) {
        let mut files = vec![format!("{n}_sim.obj"), format!("{n}_sim_segmentation.txt")];
        if e.ix.origin == Origin::Farm {
            files.push(format!("{n}_sim_stats.json"));
        }
        require(Stage::Drape, &files);
    }
    if has(Stage::Scan) {
        require(Stage::Scan, &[format!("{n}_scan_imitation.obj"), format!("{n}_scan_imitation_segmentation.txt")]);
    }
    if has(Stage::Render) && !present.contains(&format!("{n}_camera1.png")) {
        require(Stage::Render, &[format!("{n}_camera_front.png"), format!("{n}_camera_back.png")]);
    }
    let path_of = |f: &str| dir.join(f);
    let strip = |full: &Path, msg: String| {
        let prefix = format!("{}: ", full.display());
        msg.strip_prefix(&prefix).map(str::to_owned).unwrap_or(msg)
    };

    // The spec: its panels are the labels of the segmentation.
    let spec_path = path_of(layout::SPEC_FILE);
    let panels: Option<BTreeSet<String>> = if present.contains(layout::SPEC_FILE) {
        match gf_pattern::load_spec_file(&spec_path) {
            Ok((spec, _)) => Some(spec.panels.iter().map(|p| p.name.clone()).collect()),
            Err(err) => {
                problems.push(Problem::new(rel(layout::SPEC_FILE), strip(&spec_path, err.to_string())));
                None
            }
        }
    } else {
        None
    };
    let mut out = DatapointFiles { sim_mesh: None, sim_stats: None, sim_stitch: None };
    if present.contains(&layout::body_json(n)) {
        let p = path_of(&layout::body_json(n));
        if let Err(err) = gf_worker::stages::body::from_record(&p) {
            problems.push(Problem::new(rel(&layout::body_json(n)), strip(&p, err.to_string())));
        }
    }
    // Stats first: the mesh's counts are checked against them.
    let stats_name = format!("{n}_sim_stats.json");
    if present.contains(&stats_name) {
        let p = path_of(&stats_name);
        match std::fs::read_to_string(&p)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str::<Value>(&t).map_err(|e| e.to_string()))
        {
            Ok(v) => {
                check_stats_flags(e, name, &v, &rel(&stats_name), problems);
                out.sim_stats = Some(v);
            }
            Err(err) => problems.push(Problem::new(rel(&stats_name), err)),
        }
    }
    for tag in ["sim", "scan_imitation"] {
        let obj = format!("{n}_{tag}.obj");
        let seg = format!("{n}_{tag}_segmentation.txt");
        let mesh = if present.contains(&obj) {
            let counts = (tag == "sim").then_some(out.sim_stats.as_ref()).flatten();
            check_obj(&path_of(&obj), &rel(&obj), counts, problems)
        } else {
            None
        };
        if present.contains(&seg) {
            let stitch = check_labels(
                e,
                &path_of(&seg),
                &rel(&seg),
                mesh.as_ref().map(|m| (m.positions.len(), obj.as_str())),
                panels.as_ref(),
                problems,
            );
            if tag == "sim" {
                out.sim_stitch = stitch;
            }
        }
        if tag == "sim" {
            out.sim_mesh = mesh;
        }
    }
    for f in [
        layout::pattern_png(n),
        format!("{n}_camera_front.png"),
        format!("{n}_camera_back.png"),
        format!("{n}_camera1.png"),
    ] {
        if present.contains(&f) {
            let size = if f.contains("_camera") { e.render_size } else { None };
            if let Err(m) = check_png(&path_of(&f), size) {
                problems.push(Problem::new(rel(&f), m));
            }
        }
    }
    panels.map(|_| out)
}

/// The stats file lists the same drape flags as the properties.
fn check_stats_flags(e: &Expect, name: &str, stats: &Value, rel: &str, problems: &mut Vec<Problem>) {
    let Some(list) = stats["fails"].as_array() else {
        problems.push(Problem::new(rel, format!("`fails`: expected a list of flags, got {}", stats["fails"])));
        return;
    };
    let file: BTreeSet<&str> = list.iter().filter_map(Value::as_str).collect();
    let props: BTreeSet<&str> = e.drape_flags.get(name).cloned().unwrap_or_default();
    if file != props {
        problems.push(Problem::new(
            rel,
            format!("`fails` lists {file:?} but dataset_properties.json's `sim.stats.fails` lists {props:?} for it"),
        ));
    }
}

/// Parse an OBJ; a complete garment mesh ends its last line, has `vt`, uses every vertex in a face and, when
/// its stats are known, has the vertex and triangle counts they record.
fn check_obj(path: &Path, rel: &str, stats: Option<&Value>, problems: &mut Vec<Problem>) -> Option<ObjMesh> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(err) => {
            problems.push(Problem::new(rel, format!("cannot be read: {err}")));
            return None;
        }
    };
    let before = problems.len();
    if !text.is_empty() && !text.ends_with('\n') {
        problems.push(Problem::new(rel, "truncated: the last line is incomplete"));
    }
    let m = match parse_obj(path, &text) {
        Ok(m) => m,
        Err(err) => {
            let msg = err.to_string();
            let prefix = format!("{}: ", path.display());
            problems.push(Problem::new(rel, msg.strip_prefix(&prefix).unwrap_or(&msg).to_owned()));
            return None;
        }
    };
    if m.texcoords.is_empty() {
        problems.push(Problem::new(rel, "no `vt` lines: the pattern coordinates are missing"));
    }
    let mut used = vec![false; m.positions.len()];
    for t in &m.triangles {
        for &v in &t.v {
            used[v as usize] = true;
        }
    }
    let unused = used.iter().filter(|u| !**u).count();
    if unused > 0 {
        problems
            .push(Problem::new(rel, format!("{unused} of {} vertices are in no face (truncated?)", m.positions.len())));
    }
    if let Some(s) = stats {
        for (key, got) in [("vertices", m.positions.len()), ("triangles", m.triangles.len())] {
            if let Some(want) = s[key].as_u64() {
                if want as usize != got {
                    problems.push(Problem::new(rel, format!("{got} {key}, but its stats file records {want}")));
                }
            }
        }
    }
    (problems.len() == before).then_some(m)
}

/// One label per vertex of the mesh, each a panel of the spec or `stitch` (`None` too in 2021 datasets).
/// Returns which vertices are `stitch` when there is one label per vertex.
fn check_labels(
    e: &Expect,
    path: &Path,
    rel: &str,
    mesh: Option<(usize, &str)>,
    panels: Option<&BTreeSet<String>>,
    problems: &mut Vec<Problem>,
) -> Option<Vec<bool>> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(err) => {
            problems.push(Problem::new(rel, format!("cannot be read: {err}")));
            return None;
        }
    };
    let mut stitch = Vec::new();
    let mut count = 0usize;
    let mut unknown: BTreeMap<&str, usize> = BTreeMap::new();
    for (i, l) in text.lines().enumerate() {
        count += 1;
        stitch.push(l == "stitch");
        let ok =
            l == "stitch" || (l == "None" && e.ix.origin == Origin::Original) || panels.is_none_or(|p| p.contains(l));
        if !ok {
            unknown.entry(l).or_insert(i + 1);
        }
    }
    let mut matched = mesh.is_some();
    if let Some((vertices, obj)) = mesh {
        if count != vertices {
            problems.push(Problem::new(rel, format!("{count} labels for the {vertices} vertices of {obj}")));
            matched = false;
        }
    }
    for (label, line) in unknown {
        problems.push(Problem::new(
            rel,
            format!("line {line}: label `{label}` is neither a panel of specification.json nor `stitch`"),
        ));
    }
    matched.then_some(stitch)
}

/// A PNG: signature, an IHDR of the expected size (when given), and the IEND chunk at the end (not truncated).
pub fn check_png(path: &Path, size: Option<(u32, u32)>) -> Result<(), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot be read: {e}"))?;
    let (w, h) = png_size(&bytes).ok_or("not a PNG file")?;
    if !bytes.ends_with(&[0, 0, 0, 0, b'I', b'E', b'N', b'D', 0xAE, 0x42, 0x60, 0x82]) {
        return Err("truncated: no IEND chunk at the end".into());
    }
    match size {
        Some((ew, eh)) if (w, h) != (ew, eh) => Err(format!("{w} x {h} px, the render settings say {ew} x {eh}")),
        _ if w == 0 || h == 0 => Err(format!("{w} x {h} px")),
        _ => Ok(()),
    }
}

/// Width and height from a PNG's IHDR, if the bytes start like a PNG.
pub fn png_size(bytes: &[u8]) -> Option<(u32, u32)> {
    const SIG: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    if bytes.len() < 24 || bytes[..8] != SIG || &bytes[12..16] != b"IHDR" {
        return None;
    }
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    Some((be(16), be(20)))
}

/// The report as text: one problem a line, then a summary.
pub fn report_text(r: &ValidateReport, dir: &Path) -> String {
    let mut s = String::new();
    for p in &r.problems {
        s.push_str(&format!("{p}\n"));
    }
    let what = if r.deep { "deep-checked" } else { "checked" };
    if r.problems.is_empty() {
        s.push_str(&format!(
            "{}: {} datapoints {what} in {:.2} s: no problems\n",
            dir.display(),
            r.datapoints,
            r.seconds
        ));
    } else {
        s.push_str(&format!(
            "{}: {} datapoints {what} in {:.2} s: {} problems\n",
            dir.display(),
            r.datapoints,
            r.seconds,
            r.problems.len()
        ));
    }
    s
}
