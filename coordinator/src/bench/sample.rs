//! `garmentfarm bench sample`: designs per minute, in memory and with files, and the whole-process figure.

use super::{default_templates, median, pool};
use crate::cli::BenchSampleArgs;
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
