//! GarmentCode specs through the whole pipeline: `drape` refuses our own body for them and drapes them on
//! GarmentCode's `mean_all`, with panel names as labels; a run config lists finished specs (`{"spec": FILE}`,
//! `{"specs": DIR}`) and `garmentfarm run` drapes, scans and renders them in the 2021 layout.

use gf_tests::{garmentcode_designs, garmentcode_spec, garmentfarm, read_json, reference};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// A coarse cloth mesh keeps these tests short (cm).
const RESOLUTION: f64 = 3.0;

fn design(name: &str) -> PathBuf {
    garmentcode_designs().into_iter().find(|d| d.ends_with(name)).unwrap()
}

fn mean_all() -> PathBuf {
    reference().join("garmentcode/bodies/mean_all.obj")
}

fn panel_names(spec: &Path) -> std::collections::BTreeSet<String> {
    read_json(spec)["pattern"]["panels"].as_object().unwrap().keys().cloned().collect()
}

#[test]
fn drape_takes_garmentcode_bodies_and_never_silently_our_own() {
    let dir = tempfile::tempdir().unwrap();
    let spec = garmentcode_spec(&design("gc_003"));
    let sim = dir.path().join("sim.json");
    std::fs::write(&sim, json!({"resolution_cm": RESOLUTION}).to_string()).unwrap();
    let (s, sim_s, out) = (spec.to_str().unwrap(), sim.to_str().unwrap(), dir.path().join("out"));
    let o = out.to_str().unwrap();
    assert_ne!(garmentfarm(&["drape", s, "--sim", sim_s, "-o", o]), 0);
    let own = gf_worker::stages::body::load(None).unwrap();
    let cfg = gf_sim::config::SimConfig::default();
    let err = gf_worker::stages::drape::drape_file(&spec, &own, &cfg, &[], None, &out).unwrap_err().to_string();
    assert!(err.contains("GarmentCode") && err.contains("--body") && err.contains("gc_003"), "{err}");
    assert!(!out.exists(), "nothing is written for a refused drape");
    assert_eq!(garmentfarm(&["drape", s, "--body", mean_all().to_str().unwrap(), "--sim", sim_s, "-o", o]), 0);
    let stats = read_json(&out.join("gc_003_sim_stats.json"));
    assert_eq!(stats["outcome"], "ok", "{stats}");
    // Labels are the panel names (and `stitch` on welded seam nodes, as in 2021 datasets).
    let names = panel_names(&spec);
    let seg = std::fs::read_to_string(out.join("gc_003_sim_segmentation.txt")).unwrap();
    let obj = std::fs::read_to_string(out.join("gc_003_sim.obj")).unwrap();
    assert_eq!(seg.lines().count(), obj.lines().filter(|l| l.starts_with("v ")).count());
    let used: std::collections::BTreeSet<&str> = seg.lines().collect();
    for l in &used {
        assert!(names.contains(*l) || *l == "stitch", "label {l} is not a panel name");
    }
    assert!(names.iter().all(|n| used.contains(n.as_str())), "{used:?}");
}

#[test]
fn a_run_config_lists_garmentcode_specs_and_run_makes_their_datapoints() {
    let dir = tempfile::tempdir().unwrap();
    // One design named by file, one found in a folder of designs (GarmentCode's layout: DIR/<name>/).
    let folder = dir.path().join("designs/gc_001");
    std::fs::create_dir_all(&folder).unwrap();
    let second = garmentcode_spec(&design("gc_001"));
    std::fs::copy(&second, folder.join("gc_001_specification.json")).unwrap();
    let first = garmentcode_spec(&design("gc_003"));
    let body = mean_all();
    let cfg = json!({
        "seed": 3,
        "templates": [{"spec": first.to_str().unwrap()}, {"specs": dir.path().join("designs").to_str().unwrap()}],
        "body": {"obj": body.to_str().unwrap()},
        "stages": ["sample", "drape", "scan", "render"],
        "sim": {"resolution_cm": RESOLUTION},
    });
    let cfg_file = dir.path().join("gc.json");
    std::fs::write(&cfg_file, cfg.to_string()).unwrap();
    let out = dir.path().join("data");
    assert_eq!(garmentfarm(&["run", cfg_file.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]), 0);
    let props = read_json(&out.join("dataset_properties.json"));
    assert_eq!(props["size"], 2, "{props}");
    for (name, original) in [("gc_003", &first), ("gc_001", &second)] {
        let dp = out.join(name);
        // The spec is the design as written, byte for byte in meaning.
        assert_eq!(read_json(&dp.join("specification.json")), read_json(original), "{name}");
        for f in [
            "pattern.svg",
            "pattern.png",
            "sim.obj",
            "sim_segmentation.txt",
            "sim_stats.json",
            "scan_imitation.obj",
            "camera_front.png",
            "camera_back.png",
        ] {
            assert!(dp.join(format!("{name}_{f}")).is_file(), "{name}: no {f}");
        }
        let seg = std::fs::read_to_string(dp.join(format!("{name}_sim_segmentation.txt"))).unwrap();
        let names = panel_names(original);
        assert!(seg.lines().all(|l| names.contains(l) || l == "stitch"), "{name}: labels");
    }
    // No template copies for finished designs.
    let roots: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert!(!roots.iter().any(|n| n.contains("_template_")), "{roots:?}");
}

#[test]
fn garmentcode_specs_with_our_body_or_bad_entries_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let spec = garmentcode_spec(&design("gc_003"));
    let s = spec.to_str().unwrap();
    let cases: Vec<(Value, &str)> = vec![
        (json!({"templates": [{"spec": s}]}), "$.body"),
        (json!({"templates": [{"spec": s}], "body": {"sample": {"sex": ["female"]}}}), "$.body"),
        (json!({"templates": [{"spec": s, "count": 3}], "body": {"obj": mean_all()}}), "$.templates[0].count"),
        (
            json!({"templates": [{"specs": dir.path().join("none")}], "body": {"obj": mean_all()}}),
            "$.templates[0].specs",
        ),
        (json!({"templates": [{"spec": s}, {"spec": s}], "body": {"obj": mean_all()}}), "a second spec named `gc_003`"),
    ];
    for (cfg, want) in cases {
        let f = dir.path().join("c.json");
        std::fs::write(&f, cfg.to_string()).unwrap();
        let err = garmentfarm::farm::config::RunConfig::from_file(&f).unwrap_err().to_string();
        assert!(err.contains(want) && err.contains("c.json"), "{cfg}: {err}");
    }
}

/// The arms that GarmentCode's lower-body panels pass through: on `mean_all` (A-pose) they are the hands and
/// the arms below the armpits, apart from the torso; nothing of the torso, the legs or the shoulders is an arm.
/// Our own body stands in a T-pose: its arms are level with the shoulders and nothing below them is an arm.
#[test]
fn arms_apart_from_the_torso_are_found_on_an_a_pose_body_only() {
    let body = gf_worker::stages::body::load(Some(&mean_all())).unwrap();
    let arm = gf_sim::body_collider::arm_vertices(&body.positions, &body.triangles);
    let n = arm.len() as f64;
    let count = arm.iter().filter(|a| **a).count() as f64;
    let (lo, hi) = body.positions.iter().fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.y), h.max(p.y)));
    let height = hi - lo;
    let mut right = (f64::MIN, 0usize);
    let mut left = (f64::MAX, 0usize);
    for (v, p) in body.positions.iter().enumerate() {
        if p.x > right.0 {
            right = (p.x, v);
        }
        if p.x < left.0 {
            left = (p.x, v);
        }
        // The middle of the body (torso and legs within 12 cm of its axis), its head and its feet are never arms.
        if p.x.abs() < 12.0 || p.y > lo + 0.85 * height || p.y < lo + 0.3 * height {
            assert!(!arm[v], "vertex {v} at {p:?} is not on an arm");
        }
    }
    assert!(arm[right.1] && arm[left.1], "the outermost points (the hands) are on the arms");
    // The collider lets lower-body cloth through the arms only: a point just off the hand touches the body
    // only with the arms; one just off the hips touches it either way.
    use gf_sim::collider::Collider;
    let collider = gf_sim::body_collider::MeshCollider::new(&body.positions, &body.triangles).unwrap();
    assert!(collider.has_separate_arms());
    let off_hand = body.positions[right.1] + gf_sim::math::Vec3::X * 0.2;
    let (with, without) = (collider.proximity(off_hand, 1.0), collider.proximity_without_arms(off_hand, 1.0));
    assert!(with.is_some() && without.is_none(), "off the hand: {with:?} with the arms, {without:?} without");
    let hip = body
        .positions
        .iter()
        .filter(|p| (p.y - 0.52 * height - lo).abs() < 1.0 && p.x < 25.0)
        .max_by(|a, b| a.x.total_cmp(&b.x));
    let off_hip = *hip.unwrap() + gf_sim::math::Vec3::X * 0.2;
    assert!(collider.proximity(off_hip, 1.0).is_some() && collider.proximity_without_arms(off_hip, 1.0).is_some());
    // Both arms, each 4-15 % of the body's vertices (its hands are finely meshed).
    let sides = [arm.iter().zip(&body.positions).filter(|(a, p)| **a && p.x > 0.0).count() as f64, 0.0];
    let sides = [sides[0], count - sides[0]];
    for s in sides {
        assert!((0.04..0.15).contains(&(s / n)), "arm fractions {:?} of {n}", sides.map(|s| s / n));
    }
    let ours = gf_worker::stages::body::load(None).unwrap();
    let arm = gf_sim::body_collider::arm_vertices(&ours.positions, &ours.triangles);
    let (lo, hi) = ours.positions.iter().fold((f64::MAX, f64::MIN), |(l, h), p| (l.min(p.y), h.max(p.y)));
    let below_shoulders = arm.iter().zip(&ours.positions).filter(|(a, p)| **a && p.y < lo + 0.7 * (hi - lo)).count();
    assert_eq!(below_shoulders, 0, "a T-pose body has no arm below its shoulders");
}

/// GarmentCodeData's waist attachment: a lone waistband far looser than the hips (gc_006: 148 cm round on
/// `mean_all`'s 103 cm hips) is held at the body's waist, read from `mean_all.yaml` beside the OBJ, by
/// `drape` and by `run` alike; with the attachment off it falls to the floor.
#[test]
fn a_loose_garmentcode_waistband_is_held_at_the_waist_of_the_body_measurement_file() {
    let dir = tempfile::tempdir().unwrap();
    let spec = garmentcode_spec(&design("gc_006"));
    let waist = 171.99 - 26.3262 - 36.8913;
    let body = mean_all();
    let drape = |sim: Value, out: &str| -> Value {
        let sim_file = dir.path().join(format!("{out}.json"));
        std::fs::write(&sim_file, sim.to_string()).unwrap();
        let out = dir.path().join(out);
        let args = ["drape", spec.to_str().unwrap(), "--body", body.to_str().unwrap()];
        let rest = ["--sim", sim_file.to_str().unwrap(), "-o", out.to_str().unwrap()];
        assert_eq!(garmentfarm(&[&args[..], &rest[..]].concat()), 0);
        read_json(&out.join("gc_006_sim_stats.json"))
    };
    let held = drape(json!({"resolution_cm": RESOLUTION}), "held");
    assert_eq!(held["outcome"], "ok", "{held}");
    let band = &held["attachments"]["lower_interface"];
    assert!((band["level_cm"].as_f64().unwrap() - waist).abs() < 1e-9, "{held}");
    assert!(band["vertices"].as_u64().unwrap() > 10, "{held}");
    assert!(held["attachments"].get("strapless_top").is_none(), "a waistband has no strapless top: {held}");
    let free = drape(json!({"resolution_cm": RESOLUTION, "attachment_s": 0}), "free");
    assert!(free["fails"].as_array().unwrap().contains(&json!("slid_off")), "{free}");
    assert!(free["attachments"].is_null(), "{free}");
    // The farm reads the same file when the run config names the body.
    let cfg = json!({
        "templates": [{"spec": spec.to_str().unwrap()}],
        "body": {"obj": body.to_str().unwrap()},
        "stages": ["sample", "drape"],
        "sim": {"resolution_cm": RESOLUTION},
    });
    let cfg_file = dir.path().join("run.json");
    std::fs::write(&cfg_file, cfg.to_string()).unwrap();
    let out = dir.path().join("data");
    assert_eq!(garmentfarm(&["run", cfg_file.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]), 0);
    let stats = read_json(&out.join("gc_006/gc_006_sim_stats.json"));
    assert_eq!(stats["outcome"], "ok", "{stats}");
    assert_eq!(stats["attachments"], held["attachments"]);
}
