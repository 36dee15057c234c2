//! GarmentCode specs (`../shared/reference/garmentcode/`): golden curve geometry and placement for all 30
//! shared designs, a lossless load and save, and assembly into a valid cloth mesh.

use gf_mesh::garment::{assemble, AssemblyOptions};
use gf_pattern::math::Vec2;
use gf_pattern::{load_spec_file, Format};
use gf_tests::{garmentcode_designs, garmentcode_spec, read_json};
use serde_json::{json, Value};

fn vec2(v: &Value) -> Vec2 {
    Vec2::new(v[0].as_f64().unwrap(), v[1].as_f64().unwrap())
}

#[test]
fn curves_and_placements_meet_the_goldens_of_every_design() {
    let designs = garmentcode_designs();
    assert_eq!(designs.len(), 30);
    let (mut edges, mut kinds) = (0, std::collections::BTreeMap::<String, usize>::new());
    for d in &designs {
        let (spec, report) = load_spec_file(&garmentcode_spec(d)).unwrap();
        assert_eq!(spec.format, Format::GarmentCode, "{}", d.display());
        assert!(report.flipped_panels.is_empty(), "GarmentCode loops are kept as written");
        let golden = read_json(&d.join("golden.json"));
        let gp = golden["panels"].as_object().unwrap();
        assert_eq!(gp.len(), spec.panels.len());
        for panel in &spec.panels {
            let g = &gp[&panel.name];
            let ge = g["edges"].as_array().unwrap();
            assert_eq!(ge.len(), panel.edges.len(), "{}", panel.name);
            for (i, want) in ge.iter().enumerate() {
                let shape = panel.edge_shape(i);
                let kind = want["type"].as_str().unwrap();
                let ours = panel.edges[i].curvature.map_or("straight", |c| c.kind());
                assert_eq!(ours, kind, "{} edge {i}", panel.name);
                *kinds.entry(kind.to_owned()).or_default() += 1;
                for (k, p) in want["points_at_t"].as_array().unwrap().iter().enumerate() {
                    let got = shape.point(k as f64 / 4.0);
                    let err = (got - vec2(p)).length();
                    assert!(
                        err < 1e-6,
                        "{} {} edge {i} t={}: {got} vs {} ({err:e})",
                        d.display(),
                        panel.name,
                        k as f64 / 4.0,
                        vec2(p)
                    );
                }
                let l = want["arc_length"].as_f64().unwrap();
                assert!(
                    (shape.length() - l).abs() < 1e-4 * l,
                    "{} edge {i}: length {} vs {l}",
                    panel.name,
                    shape.length()
                );
                edges += 1;
            }
            for (v, p) in panel.vertices.iter().zip(g["vertices_3d"].as_array().unwrap()) {
                let want =
                    gf_pattern::math::Vec3::new(p[0].as_f64().unwrap(), p[1].as_f64().unwrap(), p[2].as_f64().unwrap());
                let got = panel.to_world(*v);
                assert!((got - want).length() < 1e-6, "{} vertex: {got} vs {want}", panel.name);
            }
        }
    }
    // The set exercises every kind of edge.
    for k in ["straight", "quadratic", "cubic", "circle"] {
        assert!(kinds.get(k).copied().unwrap_or(0) > 0, "no {k} edge in the set: {kinds:?}");
    }
    assert!(edges > 500, "{edges} edges");
}

#[test]
fn a_load_and_save_keeps_the_document() {
    for d in garmentcode_designs() {
        let path = garmentcode_spec(&d);
        let original = read_json(&path);
        let (spec, _) = load_spec_file(&path).unwrap();
        let saved = spec.to_value();
        assert_eq!(saved, original, "{}: a load and save changed the document", path.display());
        // And the saved text reads back to the same spec.
        let (again, _) = gf_pattern::load_spec_str(&spec.to_json_string()).unwrap();
        assert_eq!(again, spec);
    }
}

#[test]
fn unknown_keys_survive_and_markers_are_kept() {
    let path = garmentcode_spec(&garmentcode_designs()[0]);
    let mut doc = read_json(&path);
    doc["pattern"]["panels"].as_object_mut().unwrap().values_mut().next().unwrap()["my_note"] = "kept".into();
    doc["pattern"]["panels"].as_object_mut().unwrap().values_mut().next().unwrap()["edges"][0]["curvature"]["extra"] =
        1.5.into();
    doc["pattern"]["stitches"][0].as_array_mut().unwrap().push("right_wrong".into());
    let (spec, _) = gf_pattern::load_spec_str(&doc.to_string()).unwrap();
    assert!(spec.stitches[0].right_wrong);
    assert_eq!(spec.to_value(), doc);
}

#[test]
fn bad_garmentcode_input_names_the_json_path() {
    let path = garmentcode_spec(&garmentcode_designs()[0]);
    let doc = read_json(&path);
    let first = doc["pattern"]["panels"].as_object().unwrap().keys().next().unwrap().clone();
    let curvature = format!("/pattern/panels/{first}/edges/0/curvature");
    let at = format!("pattern.panels.{first}.edges[0].curvature");
    // (JSON pointer to replace, new value, path named in the error, words of the message)
    let cases = [
        ("/pattern/stitches/0/2".to_owned(), json!("wrong_right"), "pattern.stitches[0][2]".to_owned(), "right_wrong"),
        (curvature.clone(), json!({"type": "spline", "params": []}), format!("{at}.type"), "unknown curvature type"),
        (
            curvature.clone(),
            json!({"type": "cubic", "params": [[0.1, 0.2]]}),
            format!("{at}.params"),
            "expected 2 control",
        ),
        (curvature.clone(), json!({"type": "circle", "params": [-3, 0, 1]}), format!("{at}.params[0]"), "radius"),
        (curvature.clone(), json!({"type": "circle", "params": [3, 2, 1]}), format!("{at}.params[1]"), "0 or 1"),
        (curvature, json!({"params": [[0.5, 0.1]]}), at.clone(), "type"),
        (format!("/pattern/panels/{first}/label"), json!(3), format!("pattern.panels.{first}.label"), "a string"),
    ];
    for (pointer, value, at, what) in cases {
        let mut d = doc.clone();
        let (parent, key) = pointer.rsplit_once('/').unwrap();
        match d.pointer_mut(parent).unwrap() {
            Value::Array(a) => a.push(value),
            Value::Object(m) => {
                m.insert(key.to_owned(), value);
            }
            _ => unreachable!(),
        }
        let e = gf_pattern::load_spec_str(&d.to_string()).unwrap_err().to_string();
        assert!(e.contains(&at) && e.contains(what), "{at}: {e}");
    }
}

#[test]
fn every_design_assembles_into_a_valid_mesh() {
    for d in garmentcode_designs() {
        let (spec, _) = load_spec_file(&garmentcode_spec(&d)).unwrap();
        let g = assemble(&spec, &AssemblyOptions { resolution_cm: 2.0, ..Default::default() })
            .unwrap_or_else(|e| panic!("{}: {e}", d.display()));
        assert_eq!(g.seams.len(), spec.stitches.len());
        for (seam, st) in g.seams.iter().zip(&spec.stitches) {
            assert_eq!(seam.head_to_head, st.right_wrong);
            let [a, b] = st.sides;
            assert_eq!(g.edge_vertices[a.panel.0][a.edge].len(), g.edge_vertices[b.panel.0][b.edge].len());
        }
        // Every triangle of a panel faces the way its loop turns, and the welded garment is consistently
        // oriented: each edge is used at most once in each direction. A `right_wrong` seam joins the right
        // side to the wrong side, so the orientation turns over there by design: its nodes are left out.
        let welded = gf_mesh::weld::WeldMap::from_seams(&g);
        let turned: std::collections::HashSet<u32> = g
            .seams
            .iter()
            .filter(|s| spec.stitches[s.stitch].right_wrong)
            .flat_map(|s| s.pairs.iter().flat_map(|p| p.map(|v| welded.node_of_vertex[v as usize])))
            .collect();
        let mut directed = std::collections::HashMap::<(u32, u32), i32>::new();
        for t in &g.triangles {
            let n = t.map(|v| welded.node_of_vertex[v as usize]);
            for k in 0..3 {
                let (a, b) = (n[k], n[(k + 1) % 3]);
                if !(turned.contains(&a) && turned.contains(&b)) {
                    *directed.entry((a, b)).or_default() += 1;
                }
            }
        }
        let bad = directed.values().filter(|&&c| c > 1).count();
        assert_eq!(bad, 0, "{}: {bad} directed edges used twice (inconsistent orientation)", d.display());
    }
}
