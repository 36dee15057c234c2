//! Loading OBJ bodies: the unit rule, triangulation and welding, clear errors naming the file, and warnings
//! (not errors) for imperfect bodies.

use std::path::PathBuf;

use gf_body::{load_obj, unit_scale, BodyError, BodyWarning};
use proptest::prelude::*;

/// Writes `text` to a file in a fresh temporary directory; the directory lives as long as the guard.
fn obj(text: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("body.obj");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

/// A closed tetrahedron `height` units tall, outward triangles.
fn tetrahedron(height: f32) -> String {
    let h = height;
    format!("v 0 0 0\nv {h} 0 0\nv 0 {h} 0\nv 0 0 {h}\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
}

#[test]
fn units_follow_the_2021_rule_about_the_origin() {
    assert_eq!(unit_scale(1.7), 100.0);
    assert_eq!(unit_scale(170.0), 1.0);
    assert_eq!(unit_scale(220.0), 1.0);
    assert_eq!(unit_scale(1700.0), 0.1);
    for (height, scale) in [(1.7, 100.0), (170.0, 1.0), (1700.0, 0.1)] {
        let (_dir, path) = obj(&tetrahedron(height));
        let b = load_obj(&path).unwrap();
        assert_eq!(b.scale, scale);
        let (lo, hi) = b.mesh.bounds().unwrap();
        // Scaled about the origin, not re-centred: the corner at the origin stays there.
        assert_eq!(lo, glam::Vec3::ZERO);
        assert!((hi.y - height * scale).abs() < 1e-3 * height * scale);
        assert!(b.watertight && b.warnings.is_empty(), "{:?}", b.warnings);
    }
}

#[test]
fn quads_are_triangulated_and_shared_vertices_of_groups_welded() {
    // A unit cube (in metres) whose faces are quads, split over two objects that share its vertices.
    let text = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
                o bottom_half\nf 1 4 3 2\nf 1 2 6 5\nf 2 3 7 6\n\
                o top_half\nf 3 4 8 7\nf 4 1 5 8\nf 5 6 7 8\n";
    let (_dir, path) = obj(text);
    let b = load_obj(&path).unwrap();
    assert_eq!(b.mesh.triangles.len(), 12);
    assert_eq!(b.mesh.positions.len(), 8);
    assert!(b.watertight, "{:?}", b.topology);
    assert!(b.warnings.is_empty(), "{:?}", b.warnings);
    assert!((b.mesh.volume() - 1e6).abs() < 1.0, "100 cm cube: {}", b.mesh.volume());
}

#[test]
fn an_open_or_inside_out_body_loads_with_warnings() {
    let (_dir, path) = obj("v 0 0 0\nv 100 0 0\nv 0 100 0\nv 0 0 100\nf 1 3 2\nf 1 2 4\nf 1 4 3\n");
    let b = load_obj(&path).unwrap();
    assert!(!b.watertight);
    assert_eq!(b.topology.boundary_edges, 3);
    assert!(b.warnings.contains(&BodyWarning::NotWatertight { boundary_edges: 3, non_manifold_edges: 0 }));
    assert_eq!(b.warnings[0].to_string(), "not watertight: 3 boundary edges, 0 edges with more than two faces");

    let flipped =
        tetrahedron(100.0).replace("f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4", "f 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3");
    let (_dir, path) = obj(&flipped);
    let b = load_obj(&path).unwrap();
    assert!(b.watertight);
    assert!(matches!(b.warnings[..], [BodyWarning::InsideOut { .. }]), "{:?}", b.warnings);
}

#[test]
fn bad_files_give_errors_that_name_the_file_and_the_data() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.obj");
    let e = load_obj(&missing).unwrap_err();
    assert!(matches!(e, BodyError::Read { .. }));
    assert!(e.to_string().starts_with(&format!("body `{}`: ", missing.display())), "{e}");

    let cases: [(&str, &str); 7] = [
        ("", "no vertices"),
        ("# only a comment\n", "no vertices"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
        ("v 0 0 0\nv 1 0 0\nv 0 nan 0\nf 1 2 3\n", "vertex 3 (line 3) has a non-finite coordinate"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "face on line 4 refers to vertex 4, but the file has 3 vertices"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", "face on line 4 refers to vertex 0, but the file has 3 vertices"),
        ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -4 -2 -1\n", "face on line 4 refers to vertex -4, but the file has 3 vertices"),
    ];
    for (text, message) in cases {
        let (_dir, path) = obj(text);
        let e = load_obj(&path).unwrap_err();
        assert_eq!(e.to_string(), format!("body `{}`: {message}", path.display()), "for {text:?}");
    }
    let (_dir, path) = obj("v 0 0 zero\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(matches!(load_obj(&path), Err(BodyError::Obj { .. })));
}

#[test]
fn infinite_coordinates_are_refused_too() {
    let (_dir, path) = obj("v 0 0 0\nv 1e39 0 0\nv 0 1 0\nf 1 2 3\n");
    assert!(matches!(load_obj(&path), Err(BodyError::NonFiniteVertex { vertex: 2, line: 2, .. })));
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]

    /// Whatever the text, loading returns a body or an error; it never panics.
    #[test]
    fn any_text_loads_or_fails_cleanly(lines in proptest::collection::vec(
        prop_oneof![
            (-3.0..3.0f32, -3.0..3.0f32, -3.0..3.0f32).prop_map(|(x, y, z)| format!("v {x} {y} {z}")),
            (-6i64..8, -6i64..8, -6i64..8).prop_map(|(a, b, c)| format!("f {a} {b} {c}")),
            (1i64..6, 1i64..6, 1i64..6, 1i64..6).prop_map(|(a, b, c, d)| format!("f {a}/{b} {c}//{d} {a} {d}")),
            Just("o part".to_string()),
            Just("vn 0 0 1".to_string()),
            Just("f".to_string()),
            "[ -~]{0,12}",
        ],
        0..24,
    )) {
        let (_dir, path) = obj(&lines.join("\n"));
        let _ = load_obj(&path);
    }
}
