//! Drape scenarios (the fast ones; `garmentfarm bench scenarios` runs the full set): real templates sewn and
//! draped on our default body and on the reference body come out with no failure flag, the outputs are
//! consistent, and the bytes do not depend on the thread count.

use gf_tests::{garmentfarm, reference, tree};
use std::path::Path;

fn drape(spec: &Path, out: &Path, threads: &str, sim: &Path) -> serde_json::Value {
    drape_on(spec, None, out, threads, sim)
}

fn drape_on(spec: &Path, body: Option<&Path>, out: &Path, threads: &str, sim: &Path) -> serde_json::Value {
    let mut args = vec!["drape", spec.to_str().unwrap(), "--sim", sim.to_str().unwrap(), "--threads", threads];
    if let Some(b) = body {
        args.extend(["--body", b.to_str().unwrap()]);
    }
    args.extend(["-o", out.to_str().unwrap()]);
    let code = garmentfarm(&args);
    assert_eq!(code, 0);
    let name = spec.file_stem().unwrap().to_string_lossy().into_owned();
    gf_tests::read_json(&out.join(format!("{name}_sim_stats.json")))
}

#[test]
fn a_skirt_drapes_on_the_default_body_without_flags_and_deterministically() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.json");
    std::fs::write(&sim, r#"{"resolution_cm": 2.0}"#).unwrap();
    let spec = reference().join("templates/skirt_2_panels.json");
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let stats = drape(&spec, &a, "1", &sim);
    assert_eq!(stats["outcome"], "ok", "{stats}");
    assert_eq!(stats["reached_static"], true);
    // One segmentation label per OBJ vertex; normals and pattern coordinates present.
    let obj = std::fs::read_to_string(a.join("skirt_2_panels_sim.obj")).unwrap();
    let nv = obj.lines().filter(|l| l.starts_with("v ")).count();
    assert_eq!(nv as u64, stats["vertices"].as_u64().unwrap());
    assert_eq!(obj.lines().filter(|l| l.starts_with("vn ")).count(), nv);
    assert!(obj.lines().any(|l| l.starts_with("vt ")));
    let seg = std::fs::read_to_string(a.join("skirt_2_panels_sim_segmentation.txt")).unwrap();
    assert_eq!(seg.lines().count(), nv);
    // The skirt hangs from the hips: nothing above the waist, nothing on the floor.
    let ys: Vec<f64> = obj
        .lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    let (lo, hi) = ys.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &y| (l.min(y), h.max(y)));
    assert!(hi < 5.0 && lo > -90.0, "skirt spans y {lo:.1}..{hi:.1}");
    // Same bytes with two threads (the stats differ only in the wall time).
    let stats2 = drape(&spec, &b, "2", &sim);
    for ((pa, ba), (pb, bb)) in tree(&a).iter().zip(&tree(&b)) {
        assert_eq!(pa, pb);
        if !pa.ends_with("_stats.json") {
            assert!(ba == bb, "{pa} differs between 1 and 2 threads");
        }
    }
    let strip = |mut v: serde_json::Value| {
        v.as_object_mut().unwrap().remove("wall_time_s");
        v
    };
    assert_eq!(strip(stats), strip(stats2));
}

/// Lowest and highest y of an OBJ's vertices.
fn y_span(obj: &Path) -> (f64, f64) {
    let text = std::fs::read_to_string(obj).unwrap();
    text.lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse::<f64>().unwrap())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), y| (l.min(y), h.max(y)))
}

#[test]
fn reference_templates_drape_on_the_reference_body_without_flags() {
    // The fast part of the scenario set: 2 cm meshes; each garment must also sit where it belongs on the
    // SMPL body (top of the head at y = 53.8 cm, floor at -112 cm).
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.json");
    std::fs::write(&sim, r#"{"resolution_cm": 2.0}"#).unwrap();
    let body = reference().join("bodies/f_smpl_template.obj");
    for (name, top, bottom) in [
        ("tee_sleeveless", (20.0, 35.0), (-40.0, -10.0)),
        ("tee", (20.0, 35.0), (-40.0, -10.0)),
        ("pants_straight_sides", (-15.0, 0.0), (-80.0, -55.0)),
        // Its tight waistband stays about where it was placed (top at y = 1.0 cm), held by the friction of
        // its tension on the hips; it slid to just below y = 0 when friction counted only gravity.
        ("skirt_4_panels", (-20.0, 3.0), (-90.0, -55.0)),
    ] {
        let spec = reference().join(format!("templates/{name}.json"));
        let out = dir.path().join(name);
        let stats = drape_on(&spec, Some(&body), &out, "2", &sim);
        assert_eq!(stats["outcome"], "ok", "{name}: {stats}");
        let (lo, hi) = y_span(&out.join(format!("{name}_sim.obj")));
        assert!(hi > top.0 && hi < top.1, "{name}: top at y {hi:.1}, expected {top:?}");
        assert!(lo > bottom.0 && lo < bottom.1, "{name}: bottom at y {lo:.1}, expected {bottom:?}");
    }
}

#[test]
fn a_self_intersecting_spec_is_a_pattern_loading_failure_not_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(reference().join("templates/skirt_2_panels.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // Swap two vertices of the front panel: its outline becomes a bow tie.
    let verts = v["pattern"]["panels"]["front"]["vertices"].as_array_mut().unwrap();
    verts.swap(0, 1);
    let spec = dir.path().join("bowtie.json");
    std::fs::write(&spec, serde_json::to_string(&v).unwrap()).unwrap();
    let out = dir.path().join("out");
    assert_eq!(garmentfarm(&["drape", spec.to_str().unwrap(), "-o", out.to_str().unwrap()]), 0);
    let stats = gf_tests::read_json(&out.join("bowtie_sim_stats.json"));
    assert_eq!(stats["fails"][0], "pattern_loading", "{stats}");
    assert!(!out.join("bowtie_sim.obj").exists());
}

#[test]
fn a_bad_sim_config_is_rejected_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.json");
    std::fs::write(&sim, r#"{"time_step": -1}"#).unwrap();
    let out = dir.path().join("out");
    let spec = reference().join("templates/skirt_2_panels.json");
    assert_eq!(
        garmentfarm(&["drape", spec.to_str().unwrap(), "--sim", sim.to_str().unwrap(), "-o", out.to_str().unwrap()]),
        2
    );
    std::fs::write(&sim, r#"{"no_such_setting": 1}"#).unwrap();
    assert_eq!(
        garmentfarm(&["drape", spec.to_str().unwrap(), "--sim", sim.to_str().unwrap(), "-o", out.to_str().unwrap()]),
        2
    );
    for (bad, field) in [
        (r#"{"sewing_softening": 1.5}"#, "sewing_softening"),
        (r#"{"sewing_softening": 0}"#, "sewing_softening"),
        (r#"{"stiffening_gravity_exponent": -1}"#, "stiffening_gravity_exponent"),
        (r#"{"material": {"lockup_strain": -0.1}}"#, "material.lockup_strain"),
        (r#"{"material": {"lockup_ratio": -2}}"#, "material.lockup_ratio"),
    ] {
        let err = gf_sim::config::SimConfig::from_json_str(bad).unwrap_err().to_string();
        assert!(err.starts_with(&format!("{field}: must be")), "{bad}: {err}");
    }
    assert!(!out.exists());
    // The 2021 sim-props files are accepted.
    let props = reference().join("sim_props/T_body_green_intersect_tolerance.json");
    let cfg = gf_sim::config::SimConfig::from_json_str(&std::fs::read_to_string(props).unwrap()).unwrap();
    assert_eq!(cfg.thresholds.body_edges_crossing_cm, 260.0);
    assert_eq!(cfg.thresholds.self_hits, 30);
    assert!((cfg.non_static_fraction - 0.025).abs() < 1e-12);
}

#[test]
fn a_drape_past_its_wall_time_budget_ends_with_the_timeout_flag() {
    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim.json");
    std::fs::write(&sim, r#"{"resolution_cm": 3.0, "max_wall_seconds": 0.001}"#).unwrap();
    let spec = reference().join("templates/skirt_2_panels.json");
    let stats = drape(&spec, &dir.path().join("out"), "1", &sim);
    assert_eq!(stats["outcome"], "failed", "{stats}");
    let fails: Vec<&str> = stats["fails"].as_array().unwrap().iter().map(|f| f.as_str().unwrap()).collect();
    assert!(fails.contains(&"timeout"), "{fails:?}");
    assert!(!fails.contains(&"static_equilibrium"), "a cut-short drape is not judged static or not: {fails:?}");
    let f = stats["failures"].as_array().unwrap().iter().find(|f| f["reason"] == "timeout").unwrap();
    assert_eq!(f["measure"], "wall_seconds");
    assert!(f["value"].as_f64().unwrap() > 0.001);
}
