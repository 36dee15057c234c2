//! Bad input: every case exits with code 2, names the file and the JSON path, and writes nothing.

use gf_tests::{garmentfarm, reference};
use serde_json::{json, Value};
use std::path::Path;

fn skirt() -> Value {
    gf_tests::read_json(&reference().join("templates/skirt_2_panels.json"))
}

/// Run `apply` and `sample` on `text`; both must fail with code 2 and leave no output behind. Returns the
/// error message of the library call (the same one the binary prints).
fn rejected(text: &str, expect: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("broken.json");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out.json");
    let data = dir.path().join("data");
    assert_eq!(garmentfarm(&["apply", file.to_str().unwrap(), "-o", out.to_str().unwrap()]), 2);
    assert_eq!(
        garmentfarm(&["sample", file.to_str().unwrap(), "--count", "3", "--quiet", "-o", data.to_str().unwrap()]),
        2
    );
    assert!(!out.exists() && !data.exists());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "nothing but the input is left");
    let msg = garmentfarm::templates::load_file(&file).unwrap_err().to_string();
    assert!(msg.contains("broken.json"), "names the file: {msg}");
    for e in expect {
        assert!(msg.contains(e), "`{msg}` should mention `{e}`");
    }
}

fn with(mut v: Value, edit: impl FnOnce(&mut Value)) -> String {
    edit(&mut v);
    serde_json::to_string_pretty(&v).unwrap()
}

#[test]
fn malformed_json() {
    rejected("{\"pattern\": {", &["malformed JSON", "line"]);
    rejected("{\"pattern\": NaN}", &["malformed JSON"]);
}

#[test]
fn missing_keys() {
    rejected(&with(skirt(), |v| drop(v.as_object_mut().unwrap().remove("pattern"))), &["pattern: missing"]);
    rejected(
        &with(skirt(), |v| drop(v["pattern"]["panels"]["front"].as_object_mut().unwrap().remove("translation"))),
        &["pattern.panels.front.translation: missing"],
    );
}

#[test]
fn stitch_to_unknown_panel_or_edge() {
    rejected(
        &with(skirt(), |v| v["pattern"]["stitches"][1][0]["panel"] = json!("sleeve")),
        &["pattern.stitches[1][0].panel", "sleeve"],
    );
    rejected(
        &with(skirt(), |v| v["pattern"]["stitches"][0][1]["edge"] = json!(17)),
        &["pattern.stitches[0][1].edge", "out of range"],
    );
}

#[test]
fn open_loop_and_degenerate_edge() {
    rejected(
        &with(skirt(), |v| v["pattern"]["panels"]["front"]["edges"][1]["endpoints"][0] = json!(0)),
        &["pattern.panels.front.edges", "does not close"],
    );
    rejected(
        &with(skirt(), |v| {
            let p = &mut v["pattern"]["panels"]["back"];
            let e0 = p["edges"][0]["endpoints"].clone();
            p["vertices"][e0[1].as_u64().unwrap() as usize] = p["vertices"][e0[0].as_u64().unwrap() as usize].clone();
        }),
        &["pattern.panels.back.edges[0].endpoints", "degenerate"],
    );
}

#[test]
fn non_finite_numbers() {
    rejected(
        &with(skirt(), |v| v["pattern"]["panels"]["front"]["vertices"][0][0] = json!("x")),
        &["pattern.panels.front.vertices[0][0]"],
    );
    let text = with(skirt(), |v| v["pattern"]["panels"]["front"]["translation"][1] = json!(123456.5));
    rejected(&text.replace("123456.5", "1e999"), &["malformed JSON", "number out of range"]);
}

#[test]
fn curve_parameter_on_straight_edge() {
    let v = skirt();
    let (name, _) = v["parameters"].as_object().unwrap().iter().find(|(_, p)| p["type"] == "curve").unwrap();
    let name = name.clone();
    rejected(
        &with(v, |v| {
            let panel = v["parameters"][&name]["influence"][0]["panel"].as_str().unwrap().to_owned();
            let straight = v["pattern"]["panels"][&panel]["edges"]
                .as_array()
                .unwrap()
                .iter()
                .position(|e| e.get("curvature").is_none())
                .unwrap();
            v["parameters"][&name]["influence"][0]["edge_list"][0] = json!(straight);
        }),
        &[&format!("parameters.{name}.influence[0].edge_list[0]"), "no curvature"],
    );
}

#[test]
fn empty_range() {
    let v = skirt();
    let name = v["parameters"].as_object().unwrap().keys().next().unwrap().clone();
    rejected(
        &with(v.clone(), |v| v["parameters"][&name]["range"] = json!([2.0, 1.0])),
        &[&format!("parameters.{name}.range"), "empty range"],
    );
    rejected(&with(v, |v| v["parameters"][&name]["range"] = json!([])), &[&format!("parameters.{name}.range")]);
}

#[test]
fn bad_values_file() {
    let dir = tempfile::tempdir().unwrap();
    let values = dir.path().join("values.json");
    std::fs::write(&values, r#"{"no_such_parameter": 1.2}"#).unwrap();
    let out = dir.path().join("out.json");
    let t = reference().join("templates/skirt_2_panels.json");
    assert_eq!(
        garmentfarm(&["apply", t.to_str().unwrap(), "--values", values.to_str().unwrap(), "-o", out.to_str().unwrap()]),
        2
    );
    assert!(!out.exists());
}

#[test]
fn sample_never_overwrites_a_folder_with_data() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir(&data).unwrap();
    std::fs::write(data.join("precious.txt"), "keep me").unwrap();
    let t = reference().join("templates/skirt_2_panels.json");
    assert_eq!(
        garmentfarm(&["sample", t.to_str().unwrap(), "--count", "2", "--quiet", "-o", data.to_str().unwrap()]),
        2
    );
    assert_eq!(std::fs::read_to_string(data.join("precious.txt")).unwrap(), "keep me");
    assert_eq!(std::fs::read_dir(&data).unwrap().count(), 1);
    assert!(Path::new(&data).is_dir());
}

/// Drape `spec` (written to a file) on the default body; returns the error of the library call.
fn drape_error(spec: &Value, dir: &Path) -> String {
    let file = dir.join("spec.json");
    std::fs::write(&file, spec.to_string()).unwrap();
    let body = gf_worker::stages::body::load(None).unwrap();
    let cfg = gf_sim::config::SimConfig::default();
    let out = dir.join("out");
    let e = gf_worker::stages::drape::drape_file(&file, &body, &cfg, &[], None, &out).unwrap_err().to_string();
    assert!(!out.join("spec_sim.obj").exists(), "no mesh is written");
    e
}

#[test]
fn a_spec_in_the_wrong_units_is_refused_before_meshing_naming_the_panel() {
    let dir = tempfile::tempdir().unwrap();
    let mut tee = gf_tests::read_json(&reference().join("templates/tee.json"));
    let sleeve = tee["pattern"]["panels"].as_object().unwrap().keys().find(|k| k.contains("sleeve")).unwrap().clone();
    for v in tee["pattern"]["panels"][&sleeve]["vertices"].as_array_mut().unwrap() {
        for c in v.as_array_mut().unwrap() {
            *c = json!(c.as_f64().unwrap() * 1e5);
        }
    }
    let t = std::time::Instant::now();
    let e = drape_error(&tee, dir.path());
    assert!(e.contains(&format!("panel `{sleeve}`")) && e.contains("budget") && e.contains(" cm"), "{e}");
    // Refused from the spec alone: no meshing happened (generous bound for a loaded machine).
    assert!(t.elapsed().as_secs() < 60, "took {:?}", t.elapsed());
    // The budget is a setting (`sim.max_nodes`), checked like every other one.
    assert_eq!(gf_sim::config::SimConfig::default().max_nodes, gf_mesh::DEFAULT_MAX_NODES);
    let e = gf_sim::config::SimConfig::from_json(json!({"max_nodes": 0})).unwrap_err().to_string();
    assert!(e.contains("max_nodes"), "{e}");
    let tight = gf_sim::config::SimConfig::from_json(json!({"max_nodes": 500})).unwrap();
    let tee = gf_tests::read_json(&reference().join("templates/tee.json"));
    let file = dir.path().join("tee.json");
    std::fs::write(&file, tee.to_string()).unwrap();
    let body = gf_worker::stages::body::load(None).unwrap();
    let e = gf_worker::stages::drape::drape_file(&file, &body, &tight, &[], None, &dir.path().join("t"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("budget of 500") && e.contains("panel `"), "{e}");
}
