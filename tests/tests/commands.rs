//! The `apply` and `sample` commands end to end: outputs, determinism across threads, bad input.

use gf_pattern::{load_spec_file, IntersectionTest};
use gf_tests::{garmentfarm, json_diff, own_templates, read_json, reference, tree};
use std::path::Path;

fn tpl(name: &str) -> String {
    reference().join("templates").join(format!("{name}.json")).to_string_lossy().into_owned()
}

#[test]
fn apply_writes_the_golden_pattern() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("spec.json");
    let values = reference().join("golden/skirt_4_panels/params_2.json");
    let code = garmentfarm(&[
        "apply",
        &tpl("skirt_4_panels"),
        "--values",
        values.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    // The written spec loads back (it is normalised already) with the golden vertices and the constraint fields.
    let (spec, report) = load_spec_file(&out).unwrap();
    assert!(report.flipped_panels.is_empty(), "a written spec is already normalised");
    let want = read_json(&reference().join("golden/skirt_4_panels/expected_2.json"));
    for w in want["pattern"]["panels"].as_array().unwrap() {
        let p = spec.panel(spec.panel_id(w["name"].as_str().unwrap()).unwrap());
        let got: Vec<[f64; 2]> = p.vertices.iter().map(|v| [v.x, v.y]).collect();
        assert!(json_diff(&serde_json::json!(got), &w["vertices"], 1e-6, "vertices").is_none());
    }
    let text = std::fs::read_to_string(&out).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let item = &v["constraints"]["front_stitches"]["influence"][0]["edge_list"][0];
    assert!(item["length"].is_number() && item["value"].is_number(), "constraint value and length written: {item}");
    assert_eq!(v["properties"]["units_in_meter"], 100);
    assert_eq!(v["properties"]["normalized_edge_loops"], true);
    assert!(v["pattern"]["panel_order"].is_array());
}

#[test]
fn apply_without_values_gives_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("spec.json");
    assert_eq!(garmentfarm(&["apply", &tpl("skirt_4_panels"), "-o", out.to_str().unwrap()]), 0);
    let (spec, _) = load_spec_file(&out).unwrap();
    let want = read_json(&reference().join("golden/skirt_4_panels/defaults.json"));
    let right = spec.panel(spec.panel_id("right").unwrap());
    let w = &want["pattern"]["panels"][0];
    assert_eq!(w["name"], "right");
    assert!((right.vertices[3].x - w["vertices"][3][0].as_f64().unwrap()).abs() < 1e-6, "constraints ran at defaults");
}

fn sample_into(dir: &Path, seed: &str, threads: &str, templates: &[String]) {
    let mut args =
        vec!["sample", "--count", "12", "--seed", seed, "--threads", threads, "--quiet", "-o", dir.to_str().unwrap()];
    args.extend(templates.iter().map(String::as_str));
    assert_eq!(garmentfarm(&args), 0);
}

/// Every byte equal, except the wall-clock `generation_time` of dataset_properties.json.
fn assert_same_dataset(a: &Path, b: &Path) {
    let (ta, tb) = (tree(a), tree(b));
    assert_eq!(ta.len(), tb.len());
    for ((pa, ba), (pb, bb)) in ta.iter().zip(&tb) {
        assert_eq!(pa, pb);
        if pa == "dataset_properties.json" {
            let strip = |bytes: &[u8]| {
                let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
                v["generator"]["stats"]
                    .as_object_mut()
                    .unwrap()
                    .remove("generation_time")
                    .expect("generation_time present");
                v
            };
            assert_eq!(strip(ba), strip(bb));
        } else {
            assert!(ba == bb, "{pa} differs");
        }
    }
}

#[test]
fn same_seed_same_bytes_for_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let templates = vec![tpl("tee"), tpl("skirt_4_panels")];
    // Same folder name in different places: the folder name is part of dataset_properties.json.
    let (a, b, c) = (dir.path().join("1/data"), dir.path().join("2/data"), dir.path().join("3/data"));
    sample_into(&a, "5", "1", &templates);
    sample_into(&b, "5", "2", &templates);
    assert_same_dataset(&a, &b);
    sample_into(&c, "6", "2", &templates);
    let names = |d: &Path| tree(d).into_iter().map(|(p, _)| p).collect::<Vec<_>>();
    assert_ne!(names(&a), names(&c), "another seed gives other designs");
}

#[test]
fn dataset_layout_is_the_2021_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("data");
    sample_into(&out, "11", "2", &[tpl("tee")]);
    let props = read_json(&out.join("dataset_properties.json"));
    assert_eq!(props["size"], 12);
    assert_eq!(props["templates"], "tee.json");
    assert_eq!(props["to_subfolders"], true);
    assert_eq!(props["generator"]["config"]["random_seed"], 11);
    assert!(props["generator"]["stats"]["generation_time"].as_str().unwrap().ends_with(" s"));
    assert!(props["generator"]["stats"]["fails"]["sampling"].as_array().unwrap().is_empty());
    for f in ["tee_template_specification.json", "tee_template_pattern.svg", "tee_template_pattern.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let mut folders = 0;
    for e in std::fs::read_dir(&out).unwrap() {
        let p = e.unwrap().path();
        if !p.is_dir() {
            continue;
        }
        folders += 1;
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        let suffix = name.strip_prefix("tee_").expect("named after the template");
        assert!(suffix.len() == 10 && suffix.bytes().all(|b| b.is_ascii_uppercase() || b.is_ascii_digit()), "{name}");
        for f in ["specification.json".to_owned(), format!("{name}_pattern.svg"), format!("{name}_pattern.png")] {
            assert!(p.join(&f).is_file(), "{name}/{f}");
        }
        let (spec, _) = load_spec_file(&p.join("specification.json")).unwrap();
        assert!(gf_pattern::intersect::first_self_intersecting_panel(&spec, IntersectionTest::Curve).is_none());
        let png = std::fs::read(p.join(format!("{name}_pattern.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
    assert_eq!(folders, 12);
    // No scratch folder is left beside the dataset.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn own_templates_sample_100_designs_without_failure() {
    let templates = own_templates();
    assert!(templates.len() >= 6, "templates/ holds {} templates", templates.len());
    for t in templates {
        let template = garmentfarm::templates::load_file(&t).unwrap();
        for i in 0..100 {
            let seed = gf_pattern::sample::sample_seed(42, &template.name, i);
            let s =
                gf_pattern::sample::sample_design(&template.spec, &template.name, seed, IntersectionTest::Curve, 100)
                    .unwrap();
            assert!(s.spec.is_some(), "{}: sample {i} failed after {} attempts", t.display(), s.attempts);
        }
    }
}

#[test]
fn builtin_templates_are_the_files_in_templates() {
    let builtin = garmentfarm::templates::builtin().unwrap();
    let files = own_templates();
    assert_eq!(builtin.len(), files.len());
    for (b, f) in builtin.iter().zip(&files) {
        assert_eq!(b.file_name, f.file_name().unwrap().to_string_lossy());
    }
}
