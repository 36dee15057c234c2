//! `garmentfarm bench ...`: throughput measurements (never asserted in tests; run them by hand or in CI logs).

use crate::cli::{BenchDrapeArgs, BenchSampleArgs, BenchScenariosArgs, BenchTemplatesArgs};
use crate::commands::sample::{sample_dataset, SampleOptions};
use crate::templates::{self, Template};
use crate::CommandError;
use gf_pattern::sample::{sample_design, sample_seed, DEFAULT_MAX_ATTEMPTS};
use gf_pattern::IntersectionTest;
use rayon::prelude::*;
use std::path::PathBuf;
use std::time::Instant;

/// The original Python implementation on this machine (median over its templates), designs per minute.
const ORIGINAL_IN_MEMORY_PER_MIN: f64 = 12_800.0;
const ORIGINAL_WITH_FILES_PER_MIN: f64 = 1_800.0;

fn pool(threads: usize) -> Result<rayon::ThreadPool, CommandError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CommandError::Other(anyhow::anyhow!("thread pool: {e}")))
}

fn default_templates() -> Result<Vec<Template>, CommandError> {
    let reference = PathBuf::from("../shared/reference/templates");
    if reference.is_dir() {
        let mut paths: Vec<PathBuf> = std::fs::read_dir(&reference)
            .map_err(|e| CommandError::io(&reference, e))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "json"))
            .collect();
        paths.sort();
        Ok(templates::load_all(&paths)?)
    } else {
        Ok(templates::builtin()?)
    }
}

/// Designs per minute sampling in memory (no files).
fn in_memory(t: &Template, count: u64, threads: usize) -> Result<f64, CommandError> {
    let pool = pool(threads)?;
    let start = Instant::now();
    let ok: u64 = pool.install(|| {
        (0..count)
            .into_par_iter()
            .map(|i| {
                let s = sample_design(
                    &t.spec,
                    &t.name,
                    sample_seed(7, &t.name, i),
                    IntersectionTest::Curve,
                    DEFAULT_MAX_ATTEMPTS,
                );
                u64::from(s.is_ok_and(|s| s.spec.is_some()))
            })
            .sum()
    });
    std::hint::black_box(ok);
    Ok(count as f64 / start.elapsed().as_secs_f64() * 60.0)
}

/// Designs per minute with specification.json + SVG + PNG written per design.
fn with_files(t: &Template, count: u64, threads: usize) -> Result<f64, CommandError> {
    let pool = pool(threads)?;
    let scratch = std::env::temp_dir().join(format!("gf-bench-{}-{}", std::process::id(), t.name));
    let _ = std::fs::remove_dir_all(&scratch);
    let opts = SampleOptions {
        count,
        seed: 7,
        test: IntersectionTest::Curve,
        max_attempts: DEFAULT_MAX_ATTEMPTS,
        name: None,
        progress: false,
    };
    let start = Instant::now();
    let r = pool.install(|| sample_dataset(std::slice::from_ref(t), &opts, &scratch));
    let secs = start.elapsed().as_secs_f64();
    let _ = std::fs::remove_dir_all(&scratch);
    r?;
    Ok(count as f64 / secs * 60.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// Children's user + system CPU seconds of this process so far (`/proc/self/stat` fields 16 and 17, in
/// clock ticks of 1/100 s): the CPU time of the measured runs, which other jobs on the machine do not inflate.
fn children_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name in parentheses (which may hold spaces): state is field 3.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = f.get(13)?.parse::<f64>().ok()? + f.get(14)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// The whole-process figure: this binary run `repeat` times as `--threads 1 sample TEMPLATE --count N -o
/// DIR` (start-up, template loading, the scratch folder, SVG and PNG encoding, the durable properties file
/// and the rename included), timed from spawn to exit. Returns (wall, CPU) designs per minute per run.
fn whole_process(
    exe: &std::path::Path,
    template: &std::path::Path,
    count: u64,
    repeat: usize,
) -> Result<Vec<(f64, f64)>, CommandError> {
    let scratch = std::env::temp_dir().join(format!("gf-bench-process-{}", std::process::id()));
    let mut out = Vec::with_capacity(repeat);
    for k in 0..repeat {
        let dir = scratch.join(k.to_string());
        let _ = std::fs::remove_dir_all(&dir);
        let cpu0 = children_cpu_seconds();
        let start = Instant::now();
        let status = std::process::Command::new(exe)
            .args(["--threads", "1", "sample"])
            .arg(template)
            .args(["--count", &count.to_string(), "--seed", "7", "-o"])
            .arg(&dir)
            .stdout(std::process::Stdio::null())
            .status()
            .map_err(|e| CommandError::Other(anyhow::anyhow!("{}: {e}", exe.display())))?;
        let wall = start.elapsed().as_secs_f64();
        let cpu = match (cpu0, children_cpu_seconds()) {
            (Some(a), Some(b)) if b > a => b - a,
            _ => f64::NAN,
        };
        let _ = std::fs::remove_dir_all(&dir);
        if !status.success() {
            return Err(CommandError::Other(anyhow::anyhow!("{} sample exited with {status}", exe.display())));
        }
        out.push((count as f64 / wall * 60.0, count as f64 / cpu * 60.0));
    }
    let _ = std::fs::remove_dir_all(&scratch);
    Ok(out)
}

fn print_whole_process(args: &BenchSampleArgs) -> Result<(), CommandError> {
    let template = match &args.process_template {
        Some(t) => t.clone(),
        None => {
            let reference = PathBuf::from("../shared/reference/templates/tee.json");
            if reference.is_file() {
                reference
            } else {
                let t = templates::builtin()?.into_iter().find(|t| t.name == "tee_basic");
                let t = t.ok_or_else(|| CommandError::Other(anyhow::anyhow!("no built-in tee_basic")))?;
                let file = std::env::temp_dir().join(format!("gf-bench-{}-{}", std::process::id(), t.file_name));
                std::fs::write(&file, t.spec.to_json_string()).map_err(|e| CommandError::io(&file, e))?;
                file
            }
        }
    };
    let exe = match &args.process_binary {
        Some(b) => b.clone(),
        None => std::env::current_exe().map_err(|e| CommandError::Other(anyhow::anyhow!("this binary: {e}")))?,
    };
    let runs = whole_process(&exe, &template, args.process_count, args.process_repeat.max(1))?;
    let wall: Vec<f64> = runs.iter().map(|r| r.0).collect();
    let cpu: Vec<f64> = runs.iter().map(|r| r.1).collect();
    let best = wall.iter().copied().fold(f64::NAN, f64::max);
    let best_cpu = cpu.iter().copied().fold(f64::NAN, f64::max);
    let (mw, mc) = (median(wall.clone()), median(cpu.clone()));
    println!(
        "whole process, `{} --threads 1 sample {} --count {}` with files, {} runs: best {best:.0}, median {mw:.0} \
         designs/min (wall); per CPU second (user + sys): best {best_cpu:.0}, median {mc:.0} designs/min",
        exe.display(),
        template.display(),
        args.process_count,
        runs.len(),
    );
    println!(
        "vs the original with files ({ORIGINAL_WITH_FILES_PER_MIN}/min): best x{:.1}, median x{:.1} (target x25)",
        best / ORIGINAL_WITH_FILES_PER_MIN,
        mw / ORIGINAL_WITH_FILES_PER_MIN
    );
    Ok(())
}

pub fn sample(args: &BenchSampleArgs) -> Result<(), CommandError> {
    if args.process_only {
        return print_whole_process(args);
    }
    let ts = if args.templates.is_empty() { default_templates()? } else { templates::load_all(&args.templates)? };
    let all = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    println!(
        "designs per minute; in memory: {} designs, with files (spec + SVG + PNG): {} designs",
        args.count, args.file_count
    );
    println!(
        "{:<30} {:>14} {:>14} {:>14} {:>14}",
        "template",
        "mem 1 thr",
        format!("mem {all} thr"),
        "files 1 thr",
        format!("files {all} thr")
    );
    let mut cols: [Vec<f64>; 4] = Default::default();
    for t in &ts {
        let row = [
            in_memory(t, args.count, 1)?,
            in_memory(t, args.count, all)?,
            with_files(t, args.file_count, 1)?,
            with_files(t, args.file_count, all)?,
        ];
        println!("{:<30} {:>14.0} {:>14.0} {:>14.0} {:>14.0}", t.name, row[0], row[1], row[2], row[3]);
        for (c, x) in cols.iter_mut().zip(row) {
            c.push(x);
        }
    }
    let m: Vec<f64> = cols.into_iter().map(median).collect();
    println!("{:<30} {:>14.0} {:>14.0} {:>14.0} {:>14.0}", "median", m[0], m[1], m[2], m[3]);
    println!(
        "vs the original (in memory {ORIGINAL_IN_MEMORY_PER_MIN}/min, with files {ORIGINAL_WITH_FILES_PER_MIN}/min): in memory x{:.0} (target x100), with files x{:.0} (target x20)",
        m[1] / ORIGINAL_IN_MEMORY_PER_MIN,
        m[3] / ORIGINAL_WITH_FILES_PER_MIN
    );
    print_whole_process(args)
}

fn templates_or_default(paths: &[PathBuf]) -> Result<Vec<Template>, CommandError> {
    if paths.is_empty() {
        default_templates()
    } else {
        Ok(templates::load_all(paths)?)
    }
}

/// Meshing time per template (median of 5 runs, all threads).
pub fn mesh(args: &BenchTemplatesArgs) -> Result<(), CommandError> {
    println!("{:<30} {:>9} {:>10} {:>10}", "template", "vertices", "triangles", "ms");
    for t in templates_or_default(&args.templates)? {
        let mut times = Vec::new();
        let mut counts = (0, 0);
        for _ in 0..5 {
            let start = Instant::now();
            let g = gf_mesh::assemble(&t.spec, &gf_mesh::AssemblyOptions::default())
                .map_err(|e| CommandError::input(format!("{}: {e}", t.origin)))?;
            times.push(start.elapsed().as_secs_f64() * 1e3);
            counts = (g.uv.len(), g.triangles.len());
        }
        println!("{:<30} {:>9} {:>10} {:>10.2}", t.name, counts.0, counts.1, median(times));
    }
    Ok(())
}

/// The body a drape bench uses: the given one, else the reference SMPL body if present, else ours.
fn bench_body(given: Option<&PathBuf>) -> Result<gf_worker::stages::body::Body, CommandError> {
    let reference_body = PathBuf::from("../shared/reference/bodies/f_smpl_template.obj");
    let body_path = given.cloned().or_else(|| reference_body.is_file().then_some(reference_body));
    let body = gf_worker::stages::body::load(body_path.as_deref())?;
    println!("body: {}", body.name);
    Ok(body)
}

/// Failure reasons of a drape, or "ok".
fn outcome(s: &gf_worker::stages::drape::DrapeSummary) -> String {
    if s.failures.is_empty() {
        "ok".to_owned()
    } else {
        s.failures.iter().map(|f| f.reason).collect::<Vec<_>>().join(",")
    }
}

/// Drape every template on a body for each resolution and thread count.
pub fn drape(args: &BenchDrapeArgs) -> Result<(), CommandError> {
    let ts = templates_or_default(&args.templates)?;
    let body = bench_body(args.body.as_ref())?;
    println!(
        "{:<30} {:>6} {:>4} {:>7} {:>6} {:>6} {:>8} {:>8}  outcome",
        "template", "res", "thr", "nodes", "sew", "steps", "ms/step", "wall s"
    );
    let scratch = std::env::temp_dir().join(format!("gf-bench-drape-{}", std::process::id()));
    let mut walls = Vec::new();
    for t in &ts {
        let spec_path = scratch.join(format!("{}.json", t.name));
        std::fs::create_dir_all(&scratch).map_err(|e| CommandError::io(&scratch, e))?;
        crate::dataset::atomic::write_atomic(&spec_path, t.spec.to_json_string().as_bytes(), false)?;
        for &res in &args.resolutions {
            for &threads in &args.threads {
                let cfg = gf_sim::config::SimConfig { resolution_cm: res, ..Default::default() };
                let s = pool(threads)?
                    .install(|| gf_worker::stages::drape::drape_file(&spec_path, &body, &cfg, &[], None, &scratch))?;
                let outcome = outcome(&s);
                let steps = s.steps + s.sewing_steps;
                println!(
                    "{:<30} {:>6.2} {:>4} {:>7} {:>6} {:>6} {:>8.1} {:>8.2}  {outcome}",
                    t.name,
                    res,
                    threads,
                    s.nodes,
                    s.sewing_steps,
                    s.steps,
                    s.wall_seconds * 1e3 / steps.max(1) as f64,
                    s.wall_seconds
                );
                if (res - gf_mesh::DEFAULT_RESOLUTION_CM).abs() < 1e-9
                    && threads == *args.threads.iter().max().unwrap_or(&1)
                {
                    walls.push(s.wall_seconds);
                }
            }
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    if !walls.is_empty() {
        println!("median wall time at the default resolution, most threads: {:.2} s (target < 10 s)", median(walls));
    }
    Ok(())
}

/// Every template at its defaults and `designs` random designs each, once per fabric: which drape with no
/// failure flag, and how long they take.
pub fn scenarios(args: &BenchScenariosArgs) -> Result<(), CommandError> {
    let ts = templates_or_default(&args.templates)?;
    // (label, sex, body); the population bodies are drawn from fixed seeds, women and men alternately.
    let mut bodies: Vec<(String, &'static str, gf_worker::stages::body::Body)> = Vec::new();
    if args.bodies == 0 {
        bodies.push(("reference".into(), "female", bench_body(args.body.as_ref())?));
    }
    for i in 0..args.bodies {
        let sex = if i % 2 == 0 { gf_body::Sex::Female } else { gf_body::Sex::Male };
        let m = gf_body::BodySampler::Population.sample_of(i as u64, Some(sex));
        let mesh = gf_body::generate(&m).map_err(|e| CommandError::Other(anyhow::anyhow!("body {i}: {e}")))?;
        let label = format!("{}{i}", &sex.as_str()[..1]);
        println!(
            "body {label}: {} cm, bust {:.1}, waist {:.1}, hips {:.1}",
            m.height_cm.round(),
            m.bust_cm,
            m.waist_cm,
            m.hips_cm
        );
        bodies.push((label.clone(), sex.as_str(), gf_worker::stages::body::Body::generated(&label, &mesh, m)));
    }
    let mut base = gf_worker::stages::drape::load_config(args.sim.as_deref())?;
    base.resolution_cm = args.resolution;
    base.validate().map_err(|e| CommandError::input(format!("--resolution: {e}")))?;
    let mut fabrics: Vec<(String, gf_sim::config::SimConfig)> = Vec::new();
    for name in &args.fabrics {
        let spec = gf_sim::fabric::FabricSpec::from_json(&serde_json::json!(name))
            .map_err(|e| CommandError::input(format!("--fabrics: {e}")))?;
        fabrics.push((name.clone(), gf_sim::config::SimConfig { fabric: Some(spec), ..base.clone() }));
    }
    if fabrics.is_empty() {
        let label = match &base.fabric {
            Some(gf_sim::fabric::FabricSpec::Preset(p)) => p.name.to_owned(),
            Some(_) => "sampled".to_owned(),
            None => "default".to_owned(),
        };
        fabrics.push((label, base.clone()));
    }
    let scratch = args
        .keep
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join(format!("gf-bench-scenarios-{}", std::process::id())));
    let start = Instant::now();
    let (mut defaults_clean, mut defaults_total, mut designs_clean, mut designs_total) = (0, 0, 0u64, 0u64);
    let mut reasons: std::collections::BTreeMap<&'static str, usize> = Default::default();
    let mut per_fabric = Vec::new();
    let mut per_sex: std::collections::BTreeMap<&str, (u64, u64, Vec<f64>)> = Default::default();
    println!(
        "{:<30} {:<16} {:<10} {:>8} {:>9}  {:<40} failure reasons (designs)",
        "template", "fabric", "body", "clean", "median s", "default"
    );
    for ((fabric, cfg), (body_label, sex, body)) in fabrics.iter().flat_map(|f| bodies.iter().map(move |b| (f, b))) {
        let (mut fabric_walls, mut fabric_clean, mut fabric_total) = (Vec::new(), 0u64, 0u64);
        for t in &ts {
            let dir = scratch.join(fabric).join(body_label).join(&t.name);
            std::fs::create_dir_all(&dir).map_err(|e| CommandError::io(&dir, e))?;
            // Index 0 is the template at its defaults, 1..=designs the random designs.
            let mut specs = vec![(format!("{}_default", t.name), Some(t.spec.clone()))];
            for i in 0..args.designs {
                let s = sample_design(
                    &t.spec,
                    &t.name,
                    sample_seed(args.seed, &t.name, i),
                    IntersectionTest::Curve,
                    DEFAULT_MAX_ATTEMPTS,
                )
                .map_err(|e| CommandError::input(format!("{}: {e}", t.name)))?;
                specs.push((s.name, s.spec));
            }
            let (mut clean, mut walls, mut default_outcome) = (0u64, Vec::new(), String::new());
            let mut template_reasons: std::collections::BTreeMap<&'static str, usize> = Default::default();
            for (k, (name, spec)) in specs.iter().enumerate() {
                // A design whose values never gave a valid pattern counts as not clean.
                let Some(spec) = spec else {
                    *template_reasons.entry("pattern_sampling").or_default() += 1;
                    continue;
                };
                let spec_path = dir.join(format!("{name}.json"));
                // On a population body the design is graded to it, as a dataset with `grade` does.
                let text = match &body.measurements {
                    Some(m) => crate::grade::graded(spec, m).1,
                    None => spec.to_json_string(),
                };
                crate::dataset::atomic::write_atomic(&spec_path, text.as_bytes(), false)?;
                let out = dir.join(name);
                let s = gf_worker::stages::drape::drape_file(&spec_path, body, cfg, &[], None, &out)?;
                walls.push(s.wall_seconds);
                tracing::info!(template = %t.name, %fabric, design = %name, outcome = %outcome(&s), wall_s = s.wall_seconds, "scenario");
                if k == 0 {
                    default_outcome = outcome(&s);
                    defaults_clean += usize::from(s.failures.is_empty());
                    continue;
                }
                clean += u64::from(s.failures.is_empty());
                for f in &s.failures {
                    *template_reasons.entry(f.reason).or_default() += 1;
                }
            }
            defaults_total += 1;
            designs_clean += clean;
            designs_total += args.designs;
            fabric_clean += clean;
            fabric_total += args.designs;
            let listed: Vec<String> = template_reasons.iter().map(|(r, n)| format!("{r} {n}")).collect();
            for (r, n) in template_reasons {
                *reasons.entry(r).or_default() += n;
            }
            let entry = per_sex.entry(sex).or_default();
            entry.0 += clean;
            entry.1 += args.designs;
            entry.2.extend(walls.iter().copied());
            println!(
                "{:<30} {:<16} {:<10} {:>5}/{:<2} {:>9.2}  {:<40} {}",
                t.name,
                fabric,
                body_label,
                clean,
                args.designs,
                median(walls.clone()),
                default_outcome,
                listed.join(", ")
            );
            fabric_walls.extend(walls);
        }
        per_fabric.push((fabric.clone(), fabric_clean, fabric_total, fabric_walls));
    }
    if args.keep.is_none() {
        let _ = std::fs::remove_dir_all(&scratch);
    }
    let mut fabric_rows: std::collections::BTreeMap<String, (u64, u64, Vec<f64>)> = Default::default();
    for (fabric, clean, total, walls) in per_fabric {
        let e = fabric_rows.entry(fabric).or_default();
        e.0 += clean;
        e.1 += total;
        e.2.extend(walls);
    }
    let rows = fabric_rows.into_iter().map(|(f, r)| (format!("fabric {f}"), r));
    for (label, (clean, total, walls)) in rows.chain(per_sex.into_iter().map(|(s, r)| (format!("sex {s}"), r))) {
        println!(
            "{label:<24} designs clean {clean}/{total}; drape time median {:.2} s, p95 {:.2} s",
            median(walls.clone()),
            percentile(walls, 0.95)
        );
    }
    let fraction = if designs_total == 0 { 1.0 } else { designs_clean as f64 / designs_total as f64 };
    println!(
        "defaults clean: {defaults_clean}/{defaults_total}; designs clean: {designs_clean}/{designs_total} ({:.1} %, need {:.1} %); {:.0} s",
        100.0 * fraction,
        100.0 * args.min_clean,
        start.elapsed().as_secs_f64()
    );
    if !reasons.is_empty() {
        let listed: Vec<String> = reasons.iter().map(|(r, n)| format!("{r} {n}")).collect();
        println!("failure reasons over all designs: {}", listed.join(", "));
    }
    if defaults_clean < defaults_total || fraction < args.min_clean {
        return Err(CommandError::Other(anyhow::anyhow!("drape scenarios below target")));
    }
    Ok(())
}

/// The `q` quantile of `v` (nearest rank).
fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}
