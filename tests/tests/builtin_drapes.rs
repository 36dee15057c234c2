//! The built-in templates on the default body: README's main job (at a coarse mesh) keeps every garment on
//! the body, every template drapes clean at its defaults and at corners of its parameter box, long trousers
//! rest on the floor, and a bad fabric in a run config is refused before anything runs.

use gf_tests::{garmentfarm, own_templates, read_json};
use serde_json::{json, Value};
use std::path::Path;

/// The coarse mesh of these tests (cm).
const RESOLUTION: f64 = 3.0;

fn sim_file(dir: &Path) -> std::path::PathBuf {
    let sim = dir.join("sim.json");
    std::fs::write(&sim, json!({"resolution_cm": RESOLUTION, "fabric": "cotton_jersey"}).to_string()).unwrap();
    sim
}

/// Apply `values` to `template` and drape the design on the default body; returns its stats.
fn drape_design(template: &Path, values: &Value, name: &str, dir: &Path) -> Value {
    let (vals, spec, out) = (dir.join(format!("{name}_values.json")), dir.join(format!("{name}.json")), dir.join(name));
    std::fs::write(&vals, values.to_string()).unwrap();
    let t = template.to_str().unwrap();
    let code = garmentfarm(&["apply", t, "--values", vals.to_str().unwrap(), "-o", spec.to_str().unwrap()]);
    assert_eq!(code, 0, "apply {name} {values}");
    let sim = sim_file(dir);
    assert_eq!(
        garmentfarm(&["drape", spec.to_str().unwrap(), "--sim", sim.to_str().unwrap(), "-o", out.to_str().unwrap()]),
        0
    );
    read_json(&out.join(format!("{name}_sim_stats.json")))
}

/// Every parameter of `template` at the low (`at = 0`) or high (`at = 1`) end of its range.
fn corner(template: &Path, at: usize) -> Value {
    let t = read_json(template);
    let values: serde_json::Map<String, Value> = t["parameters"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, p)| {
            // As the sampler does: a value within 0.01 of zero becomes +-0.01 (a zero factor is invalid).
            let x = p["range"][at].as_f64().unwrap();
            let x = if x.abs() < 0.01 { 0.01f64.copysign(x) } else { x };
            let v = if p["value"].is_array() { json!([x, x]) } else { json!(x) };
            (k.clone(), v)
        })
        .collect();
    Value::Object(values)
}

#[test]
fn readme_main_job_at_a_coarse_mesh_keeps_every_garment_on_the_body() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = garmentfarm::farm::config::RunConfig::demo_json(&[
        gf_task::Stage::Drape,
        gf_task::Stage::Scan,
        gf_task::Stage::Render,
    ]);
    cfg["sim"]["resolution_cm"] = json!(RESOLUTION);
    let cfg_file = dir.path().join("demo.json");
    std::fs::write(&cfg_file, cfg.to_string()).unwrap();
    let out = dir.path().join("demo");
    assert_eq!(garmentfarm(&["run", cfg_file.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]), 0);
    let props = read_json(&out.join("dataset_properties.json"));
    let fails = &props["sim"]["stats"]["fails"];
    assert!(fails.get("slid_off").is_none_or(|l| l == &json!([])), "{fails}");
    let flagged: std::collections::BTreeSet<&str> =
        fails.as_object().unwrap().values().flat_map(|l| l.as_array().unwrap()).filter_map(|n| n.as_str()).collect();
    let size = props["size"].as_u64().unwrap() as usize;
    eprintln!("demo at {RESOLUTION} cm: {} of {size} clean; flagged {flagged:?}", size - flagged.len());
    // Every datapoint records its fabric, in its stats file and in the properties.
    let fabrics = props["sim"]["stats"]["fabric"].as_object().unwrap();
    assert_eq!(fabrics.len(), size);
    for (name, f) in fabrics {
        assert_eq!(f["preset"], "cotton_jersey");
        let stats = read_json(&out.join(name).join(format!("{name}_sim_stats.json")));
        assert_eq!(&stats["fabric"], f, "{name}");
        assert!(stats.get("wall_time_s").is_none(), "{name}: the dataset's stats file carries no wall time");
    }
}

#[test]
fn every_builtin_template_drapes_clean_at_its_defaults_and_corners() {
    let dir = tempfile::tempdir().unwrap();
    let mut bad = Vec::new();
    for t in own_templates() {
        let stem = t.file_stem().unwrap().to_string_lossy().into_owned();
        for (label, values) in [("defaults", json!({})), ("low", corner(&t, 0)), ("high", corner(&t, 1))] {
            let stats = drape_design(&t, &values, &format!("{stem}_{label}"), dir.path());
            if stats["outcome"] != "ok" {
                bad.push(format!("{stem} at {label}: {}", stats["failures"]));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
}

#[test]
fn long_trousers_rest_on_the_floor() {
    let dir = tempfile::tempdir().unwrap();
    // The wide-leg pants with their hems 12 cm lower: below the feet (the default body's lowest point is at
    // y = -112.1; the hems are placed at -114).
    let mut t = read_json(&own_templates().into_iter().find(|p| p.ends_with("pants_wide.json")).unwrap());
    for p in t["pattern"]["panels"].as_object_mut().unwrap().values_mut() {
        for v in p["vertices"].as_array_mut().unwrap() {
            if v[1].as_f64().unwrap() <= -101.9 {
                v[1] = json!(-114.0);
            }
        }
    }
    let long = dir.path().join("pants_long.json");
    std::fs::write(&long, t.to_string()).unwrap();
    let stats = drape_design(&long, &json!({}), "pants_long", dir.path());
    assert_eq!(stats["outcome"], "ok", "{stats}");
    let obj = std::fs::read_to_string(dir.path().join("pants_long/pants_long_sim.obj")).unwrap();
    let low = obj
        .lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse::<f64>().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(low >= -112.1, "a vertex at y = {low:.2}, below the floor");
    assert!(low < -109.0, "the hems reach the floor (lowest vertex at y = {low:.2})");
}

#[test]
fn a_bad_fabric_in_a_run_config_is_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    // The scan and render sections are checked at start too.
    for (section, value, want) in [
        ("scan", json!({"rays": -3}), "$.scan: scan settings: `rays` must be a whole number"),
        ("scan", json!({"beams": 3}), "$.scan: scan settings: unknown key `beams`"),
        ("render", json!({"size": "big"}), "$.render: render settings: `size`"),
    ] {
        let cfg = dir.path().join(format!("bad_{section}.json"));
        let mut c = json!({"templates": [{"builtin": "tee_basic", "count": 1}]});
        c[section] = value;
        std::fs::write(&cfg, c.to_string()).unwrap();
        let err = garmentfarm::farm::config::RunConfig::from_file(&cfg).unwrap_err().to_string();
        assert!(err.contains(&format!("{}: {want}", cfg.display())), "{err}");
    }
    let cases = [
        (json!("tweed"), "$.sim.fabric: unknown fabric `tweed`"),
        (json!({"choose": ["denim", "felt"]}), "$.sim.fabric.choose[1]: unknown fabric `felt`"),
        (json!({"stretch": [500, 100]}), "$.sim.fabric.stretch: min 500 is above max 100"),
        (json!({"density": [-1e-5, 1e-5]}), "$.sim.fabric.density[0]: must be a positive number"),
        (json!({"weave": [1, 2]}), "$.sim.fabric.weave: unknown fabric property"),
    ];
    for (i, (fabric, want)) in cases.into_iter().enumerate() {
        let cfg = dir.path().join(format!("bad{i}.json"));
        std::fs::write(
            &cfg,
            json!({"templates": [{"builtin": "tee_basic", "count": 1}], "sim": {"fabric": fabric}}).to_string(),
        )
        .unwrap();
        let err = garmentfarm::farm::config::RunConfig::from_file(&cfg).unwrap_err().to_string();
        assert!(err.contains(&format!("{}: {want}", cfg.display())), "{err}");
        let out = dir.path().join(format!("out{i}"));
        assert_eq!(garmentfarm(&["run", cfg.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]), 2);
        assert!(!out.exists(), "nothing is written for a refused config");
    }
}

#[test]
fn a_run_samples_a_body_per_garment_that_body_from_rebuilds_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("bodies.json");
    let body =
        json!({"sample": {"sex": ["female", "male"], "height": [155, 190], "hips": [92, 110]}, "write_mesh": true});
    std::fs::write(
        &cfg,
        json!({"seed": 5, "templates": [{"builtin": "tee_basic", "count": 4}], "body": body}).to_string(),
    )
    .unwrap();
    let run = |out: &Path, threads: &str| {
        let args = ["--threads", threads, "run", cfg.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
        assert_eq!(garmentfarm(&args), 0);
    };
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    run(&a, "1");
    run(&b, "2");
    let (ta, tb) = (gf_tests::tree(&a), gf_tests::tree(&b));
    let bodies: Vec<&(String, Vec<u8>)> = ta.iter().filter(|(p, _)| p.ends_with("_body.json")).collect();
    assert_eq!(bodies.len(), 4);
    for ((pa, ba), (pb, bb)) in ta.iter().zip(&tb) {
        assert_eq!(pa, pb);
        if pa.contains("_body.") {
            assert!(ba == bb, "{pa} differs between 1 and 2 threads");
        }
    }
    let mut sexes = std::collections::BTreeSet::new();
    for (path, bytes) in bodies {
        let r: Value = serde_json::from_slice(bytes).unwrap();
        sexes.insert(r["sex"].as_str().unwrap().to_owned());
        let h = r["measurements"]["height"].as_f64().unwrap();
        assert!((155.0..=190.0).contains(&h), "{path}: height {h}");
        assert_eq!(r["model"], gf_body::BODY_MODEL);
        let rebuilt = dir.path().join("rebuilt.obj");
        let record = a.join(path);
        assert_eq!(garmentfarm(&["body", "--from", record.to_str().unwrap(), "-o", rebuilt.to_str().unwrap()]), 0);
        let mesh = a.join(path.replace("_body.json", "_body.obj"));
        assert!(
            std::fs::read(&rebuilt).unwrap() == std::fs::read(&mesh).unwrap(),
            "{path}: --from rebuilds another body"
        );
    }
    assert_eq!(sexes.len(), 2, "both sexes drawn: {sexes:?}");
}

#[test]
fn bad_body_samplers_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (json!({"sample": {"height": [190, 150]}}), "$.body.sample.height: min 190 is above max 150"),
        (json!({"sample": {"bust": [-5, 100]}}), "$.body.sample.bust[0]: must be a positive number"),
        (json!({"sample": {"neck": [30, 40]}}), "$.body.sample.neck: unknown measurement"),
        (json!({"sample": {"sex": ["female", "other"]}}), "$.body.sample.sex[1]:"),
        (json!({"sample": {"height": [100, 150]}}), "$.body.sample: the ranges allow an implausible body"),
        (json!({"sample": "everyone"}), "$.body.sample: expected \"population\""),
        (
            json!({"sample": "population", "write_mesh": 1}),
            "$.body.write_mesh: invalid type: integer `1`, expected a boolean",
        ),
    ];
    for (i, (body, want)) in cases.into_iter().enumerate() {
        let cfg = dir.path().join(format!("bad{i}.json"));
        std::fs::write(&cfg, json!({"templates": [{"builtin": "tee_basic", "count": 1}], "body": body}).to_string())
            .unwrap();
        let err = garmentfarm::farm::config::RunConfig::from_file(&cfg).unwrap_err().to_string();
        assert!(err.contains(&format!("{}: {want}", cfg.display())), "{err}");
        let out = dir.path().join(format!("out{i}"));
        assert_eq!(garmentfarm(&["run", cfg.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]), 2);
        assert!(!out.exists());
    }
}

#[test]
fn a_graded_design_records_its_factors_and_follows_its_body() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("graded.json");
    let body = json!({"sample": {"sex": "male", "hips": [96, 98], "height": [185, 186]}, "grade": true});
    let c = json!({"seed": 2, "templates": [{"builtin": "skirt_flared", "count": 2}], "body": body});
    std::fs::write(&cfg, c.to_string()).unwrap();
    let out = dir.path().join("out");
    assert_eq!(garmentfarm(&["run", cfg.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]), 0);
    let plain = dir.path().join("plain");
    let mut c2 = c.clone();
    c2["body"]["grade"] = json!(false);
    std::fs::write(&cfg, c2.to_string()).unwrap();
    assert_eq!(garmentfarm(&["run", cfg.to_str().unwrap(), "-o", plain.to_str().unwrap(), "--quiet"]), 0);
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        if !p.is_dir() {
            continue;
        }
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let spec = read_json(&p.join("specification.json"));
        let g = &spec["properties"]["grading"];
        let record = read_json(&p.join(format!("{name}_body.json")));
        assert_eq!(g["body"], record, "{name}: the grading names the body");
        // The horizontal factors are the girth ratios at the hip, waist and bust stations of the default body.
        let m = &record["measurements"];
        let profile: Vec<(f64, f64)> = g["horizontal"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| (p[0].as_f64().unwrap(), p[1].as_f64().unwrap()))
            .collect();
        let want = [("hips", -31.0, 104.6), ("waist", -4.0, 81.2), ("bust", 7.0, 96.9)];
        assert_eq!(profile.len(), 3, "{name}");
        for ((y, f), (key, wy, default)) in profile.iter().zip(want) {
            assert_eq!(*y, wy, "{name}: the {key} station");
            let r = m[key].as_f64().unwrap() / default;
            assert!((f - r).abs() < 1e-9, "{name}: {key} factor {f}, ratio {r}");
        }
        let at = |y: f64| {
            let k = profile.windows(2).position(|w| y <= w[1].0).unwrap_or(1);
            let ((ya, fa), (yb, fb)) = (profile[k], profile[k + 1]);
            fa + (y.clamp(ya, yb) - ya) / (yb - ya) * (fb - fa)
        };
        assert!(g["vertical"].as_f64().unwrap() > 1.05, "{name}: a tall man's skirt is longer");
        // The same design ungraded: each vertex scaled by the factor at the height it was placed at (the
        // skirt's front is not rotated): the hem below the hips by the hips, the waist between hips and waist.
        let ungraded = read_json(&plain.join(&name).join("specification.json"));
        let (pa, pb) = (&spec["pattern"]["panels"]["front"], &ungraded["pattern"]["panels"]["front"]);
        assert_eq!(pb["rotation"], json!([0.0, 0.0, 0.0]), "{name}");
        let ty = pb["translation"][1].as_f64().unwrap();
        let mut hem = 0;
        for (va, vb) in pa["vertices"].as_array().unwrap().iter().zip(pb["vertices"].as_array().unwrap()) {
            let y = ty + vb[1].as_f64().unwrap();
            let f = at(y);
            if y <= -31.0 {
                assert_eq!(f, profile[0].1, "{name}");
                hem += 1;
            }
            assert!((va[0].as_f64().unwrap() - f * vb[0].as_f64().unwrap()).abs() < 1e-9, "{name} at y {y}");
        }
        assert_eq!(hem, 2, "{name}: the hem's two corners lie below the hips");
        assert!(ungraded["properties"].get("grading").is_none());
    }
}

#[test]
fn drape_on_a_body_record_repeats_the_farms_drape_bit_for_bit() {
    // The farm places a garment by its sampled body's measurements; an OBJ carries none, so only the record
    // (`--body <name>_body.json`) gives the same start and the same drape.
    let dir = tempfile::tempdir().unwrap();
    let sim = json!({"resolution_cm": 3.0, "fabric": "cotton_jersey"});
    let body = json!({"sample": {"sex": "male", "hips": [96, 98], "height": [185, 186]}, "grade": true});
    let c = json!({"seed": 2, "templates": [{"builtin": "skirt_flared", "count": 1}], "stages": ["sample", "drape"],
        "body": body, "sim": sim});
    let (cfg, sim_file) = (dir.path().join("run.json"), dir.path().join("sim.json"));
    std::fs::write(&cfg, c.to_string()).unwrap();
    std::fs::write(&sim_file, sim.to_string()).unwrap();
    let out = dir.path().join("out");
    assert_eq!(garmentfarm(&["run", cfg.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]), 0);
    let point = std::fs::read_dir(&out).unwrap().map(|e| e.unwrap().path()).find(|p| p.is_dir()).unwrap();
    let name = point.file_name().unwrap().to_string_lossy().into_owned();
    let farm = std::fs::read(point.join(format!("{name}_sim.obj"))).unwrap();
    let (spec, record) = (point.join("specification.json"), point.join(format!("{name}_body.json")));
    let redrape = |body: &Path, to: &str| {
        let o = dir.path().join(to);
        let args = ["drape", spec.to_str().unwrap(), "--body", body.to_str().unwrap(), "--sim"];
        assert_eq!(garmentfarm(&[&args[..], &[sim_file.to_str().unwrap(), "-o", o.to_str().unwrap()]].concat()), 0);
        std::fs::read(o.join(format!("{name}_sim.obj"))).unwrap()
    };
    assert!(redrape(&record, "from_record") == farm, "{name}: the record's drape is the farm's");
    let obj = dir.path().join("body.obj");
    assert_eq!(garmentfarm(&["body", "--from", record.to_str().unwrap(), "-o", obj.to_str().unwrap()]), 0);
    assert!(
        redrape(&obj, "from_obj") != farm,
        "{name}: on the bare mesh the panels start where the default body has them"
    );
}

#[test]
fn body_from_a_bad_record_is_refused_naming_the_file_and_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("body.obj");
    let record = |v: Value| {
        let p = dir.path().join("r_body.json");
        std::fs::write(&p, v.to_string()).unwrap();
        p
    };
    let good = json!({"sex": "male", "model": gf_body::BODY_MODEL, "measurements": {"height": 178.9, "bust": 102.8,
        "waist": 89.0, "hips": 102.9, "shoulder_width": 44.4, "arm_length": 69.9, "inseam": 80.2}});
    let mut cases = Vec::new();
    let mut other_model = good.clone();
    other_model["model"] = json!("garmentfarm-body-0");
    cases.push((other_model, "model:"));
    let mut sex = good.clone();
    sex["sex"] = json!("other");
    cases.push((sex, "sex:"));
    let mut short = good.clone();
    short["measurements"]["height"] = json!(20.0);
    cases.push((short, "measurements: measurement `height_cm`"));
    let mut missing = good.clone();
    missing["measurements"].as_object_mut().unwrap().remove("hips");
    cases.push((missing, "missing field `hips`"));
    for (v, want) in cases {
        let p = record(v);
        let err = gf_worker::stages::body::from_record(&p).unwrap_err().to_string();
        assert!(err.contains(&p.display().to_string()) && err.contains(want), "{err}");
        assert_eq!(garmentfarm(&["body", "--from", p.to_str().unwrap(), "-o", out.to_str().unwrap()]), 2);
        assert!(!out.exists(), "nothing is written for a bad record");
    }
    let p = record(good);
    assert_eq!(garmentfarm(&["body", "--from", p.to_str().unwrap(), "-o", out.to_str().unwrap()]), 0);
}

#[test]
fn fabrics_chosen_per_garment_are_the_same_for_1_and_2_threads() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = dir.path().join("fabrics.json");
    let sim = json!({"resolution_cm": RESOLUTION, "fabric": {"choose": ["cotton_jersey", "stretch_knit"]}});
    let c = json!({"seed": 4, "templates": [{"builtin": "skirt_pencil_4", "count": 4}], "stages": ["sample", "drape"], "sim": sim});
    std::fs::write(&cfg, c.to_string()).unwrap();
    let fabrics = |threads: &str| -> Value {
        let out = dir.path().join(format!("t{threads}"));
        let args = ["--threads", threads, "run", cfg.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"];
        assert_eq!(garmentfarm(&args), 0);
        read_json(&out.join("dataset_properties.json"))["sim"]["stats"]["fabric"].clone()
    };
    let (one, two) = (fabrics("1"), fabrics("2"));
    assert_eq!(one, two);
    let presets: std::collections::BTreeSet<&str> =
        one.as_object().unwrap().values().map(|f| f["preset"].as_str().unwrap()).collect();
    assert_eq!(one.as_object().unwrap().len(), 4);
    assert!(presets.len() == 2, "both presets drawn over 4 garments: {presets:?}");
    for f in one.as_object().unwrap().values() {
        let p = gf_sim::fabric::preset(f["preset"].as_str().unwrap()).unwrap();
        assert_eq!(f["stretch"].as_f64().unwrap(), p.values.stretch, "{f}");
    }
}
