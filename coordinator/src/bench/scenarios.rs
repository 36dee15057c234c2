//! `garmentfarm bench scenarios`: the drape scenario set (templates at their defaults and random designs,
//! per fabric and body); it exits 1 unless enough of them drape with no failure flag.

use super::drape::{bench_body, outcome};
use super::{median, percentile, templates_or_default};
use crate::cli::BenchScenariosArgs;
use crate::CommandError;
use gf_pattern::sample::{sample_design, sample_seed, DEFAULT_MAX_ATTEMPTS};
use gf_pattern::IntersectionTest;
use std::time::Instant;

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
