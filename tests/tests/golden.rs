//! Golden tests against the original implementation's outputs (`../shared/reference/golden/`): load +
//! normalise, defaults, every parameter set, panel order, stitches, and the control-polygon intersection rule.

use gf_pattern::{load_spec_file, IntersectionTest, Spec};
use gf_tests::{json_diff, read_json, reference, reference_templates};
use serde_json::{json, Value};

/// `pattern` in the golden layout: panels as a list in panel order, curvature null when straight.
fn golden_layout(spec: &Spec) -> Value {
    let panels: Vec<Value> = spec
        .panel_order
        .iter()
        .map(|&id| {
            let p = spec.panel(id);
            json!({
                "name": p.name,
                "translation": p.translation.to_array(),
                "rotation": p.rotation_deg.to_array(),
                "vertices": p.vertices.iter().map(|v| [v.x, v.y]).collect::<Vec<_>>(),
                "edges": p.edges.iter().map(|e| json!({
                    "endpoints": [e.start, e.end],
                    "curvature": e.quadratic().map(|c| [c.x, c.y]),
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    let stitches: Vec<Value> = spec
        .stitches
        .iter()
        .map(|s| {
            json!(s
                .sides
                .iter()
                .map(|r| json!({"edge": r.edge, "panel": spec.panel(r.panel).name}))
                .collect::<Vec<_>>())
        })
        .collect();
    json!({
        "panel_order": spec.panel_order.iter().map(|&id| spec.panel(id).name.clone()).collect::<Vec<_>>(),
        "panels": panels,
        "stitches": stitches,
    })
}

/// Compare our pattern with a golden one: vertices 1e-6 cm, everything else (curvature, placement) 1e-9.
fn assert_pattern(spec: &Spec, want: &Value, what: &str) {
    let got = golden_layout(spec);
    let mut want = want.clone();
    let si = want.as_object_mut().unwrap().remove("self_intersecting");
    if let Some(d) = json_diff(&got["panel_order"], &want["panel_order"], 0.0, "panel_order")
        .or_else(|| json_diff(&got["stitches"], &want["stitches"], 0.0, "stitches"))
    {
        panic!("{what}: {d}");
    }
    for (i, (g, w)) in got["panels"].as_array().unwrap().iter().zip(want["panels"].as_array().unwrap()).enumerate() {
        let name = w["name"].as_str().unwrap();
        for (key, tol) in
            [("name", 0.0), ("edges", 1e-9), ("translation", 1e-9), ("rotation", 1e-9), ("vertices", 1e-6)]
        {
            if let Some(d) = json_diff(&g[key], &w[key], tol, &format!("panels[{i}]({name}).{key}")) {
                panic!("{what}: {d}");
            }
        }
    }
    if let Some(Value::Bool(si)) = si {
        let ours =
            gf_pattern::intersect::first_self_intersecting_panel(spec, IntersectionTest::ControlPolygon).is_some();
        assert_eq!(ours, si, "{what}: control-polygon self-intersection verdict");
    }
}

fn template_path(name: &str) -> std::path::PathBuf {
    reference().join("templates").join(format!("{name}.json"))
}

#[test]
fn canonical_load_matches_original() {
    for name in reference_templates() {
        let (spec, _) = load_spec_file(&template_path(&name)).unwrap();
        let golden = read_json(&reference().join("golden").join(&name).join("canonical.json"));
        assert_pattern(&spec, &golden["pattern"], &format!("{name} canonical"));
        // The whole normalised document, every key (parameters with converted ranges, properties, ...).
        let ours = spec.to_value();
        if let Some(d) = json_diff(&ours, &golden["normalised_spec"], 1e-6, "") {
            panic!("{name} normalised_spec: {d}");
        }
    }
}

#[test]
fn defaults_match_original() {
    for name in reference_templates() {
        let (mut spec, _) = load_spec_file(&template_path(&name)).unwrap();
        spec.apply_values(&serde_json::Map::new()).unwrap();
        let golden = read_json(&reference().join("golden").join(&name).join("defaults.json"));
        assert_pattern(&spec, &golden["pattern"], &format!("{name} defaults"));
    }
}

#[test]
fn every_parameter_set_matches_original() {
    let mut checked = 0;
    for name in reference_templates() {
        let dir = reference().join("golden").join(&name);
        for i in 0.. {
            let params = dir.join(format!("params_{i}.json"));
            if !params.exists() {
                break;
            }
            let (mut spec, _) = load_spec_file(&template_path(&name)).unwrap();
            let values = read_json(&params);
            spec.apply_values(values.as_object().unwrap()).unwrap();
            let want = read_json(&dir.join(format!("expected_{i}.json")));
            assert_pattern(&spec, &want["pattern"], &format!("{name} expected_{i}"));
            checked += 1;
        }
    }
    assert!(checked >= 40, "only {checked} golden parameter sets found");
}

#[test]
fn panel_order_and_flips_as_spec_b13() {
    let cases = [
        ("jacket", "rbsleeve rfsleeve front_right back front_left lbsleeve lfsleeve", &["back"][..]),
        ("tee", "rbsleeve rfsleeve back front lbsleeve lfsleeve", &["back"]),
        ("tee_sleeveless", "back front", &["back"]),
        ("dress_sleeveless", "skirt_back skirt_front top_back top_front", &[]),
        ("jumpsuit_sleeveless", "Rback Rfront up_back up_front Lback Lfront", &[]),
        ("pants_straight_sides", "Rback Rfront Lback Lfront", &[]),
        ("wb_pants_straight", "Rback Rfront wb_back wb_front Lback Lfront", &[]),
        ("skirt_2_panels", "back front", &[]),
        ("skirt_2_panels_smaller_front", "back front", &["back"]),
        ("skirt_4_panels", "right back front left", &["back"]),
    ];
    for (name, order, flipped) in cases {
        let (spec, report) = load_spec_file(&template_path(name)).unwrap();
        let got: Vec<&str> = spec.panel_order.iter().map(|&id| spec.panel(id).name.as_str()).collect();
        assert_eq!(got.join(" "), order, "{name}");
        assert_eq!(report.flipped_panels, flipped, "{name}");
    }
}

#[test]
fn tee_sleeveless_flip_example() {
    // SPEC B.1.7 worked example: back panel flipped, translation x negated, rotation [180, -0, 180].
    let (spec, _) = load_spec_file(&template_path("tee_sleeveless")).unwrap();
    let back = spec.panel(spec.panel_id("back").unwrap());
    assert!((back.translation.x + 0.53 / 3.0).abs() < 1e-12);
    assert_eq!(back.rotation_deg.to_array(), [180.0, -0.0, 180.0]);
    assert!(back.rotation_deg.y.is_sign_negative());
    let text = spec.to_json_string();
    assert!(text.contains("-0.0"), "negative zero is written literally");
}
