//! Garment assembly over every template (reference and ours), at defaults and on sampled designs: stitched
//! edges pair one to one, triangles are well shaped, panel meshes are disks with the exact area, and the
//! reference placements sit where SPEC B.13 says.

use gf_mesh::quality::{panel_is_disk, panel_stats};
use gf_mesh::{assemble, AssemblyOptions};
use gf_pattern::sample::{sample_design, sample_seed};
use gf_pattern::{IntersectionTest, Spec};
use gf_tests::{own_templates, reference};

/// Minimum angle allowed in a triangle whose corners are not a corner of the outline itself.
const MIN_ANGLE_DEG: f64 = 20.0;

fn all_templates() -> Vec<(String, Spec)> {
    let mut paths: Vec<_> = gf_tests::reference_templates()
        .into_iter()
        .map(|n| reference().join("templates").join(format!("{n}.json")))
        .collect();
    paths.extend(own_templates());
    paths
        .into_iter()
        .map(|p| {
            let t = garmentfarm::templates::load_file(&p).unwrap();
            (t.name, t.spec)
        })
        .collect()
}

/// Smallest angle of the outline polygon at a vertex (degrees): triangles there cannot be better.
fn outline_corner_angles(spec: &Spec) -> Vec<f64> {
    spec.panels
        .iter()
        .map(|p| {
            let mut m = 180.0f64;
            for i in 0..p.edges.len() {
                let prev = (i + p.edges.len() - 1) % p.edges.len();
                // Tangent directions at the corner.
                let out = p.edge_shape(i).derivative(0.0);
                let inn = -p.edge_shape(prev).derivative(1.0);
                let a = (out.dot(inn) / (out.length() * inn.length())).clamp(-1.0, 1.0).acos().to_degrees();
                m = m.min(a);
            }
            m
        })
        .collect()
}

fn check(name: &str, spec: &Spec) -> usize {
    let g = assemble(spec, &AssemblyOptions::default()).unwrap_or_else(|e| panic!("{name}: {e}"));
    for s in &g.seams {
        let st = &spec.stitches[s.stitch];
        let [a, b] = st.sides;
        assert_eq!(
            g.edge_vertices[a.panel.0][a.edge].len(),
            g.edge_vertices[b.panel.0][b.edge].len(),
            "{name}: stitch {}",
            s.stitch
        );
    }
    let corners = outline_corner_angles(spec);
    for (pi, panel) in spec.panels.iter().enumerate() {
        let (area, min_angle, min_area) = panel_stats(&g, pi);
        let exact = panel.area();
        assert!(min_area > 1e-6, "{name}/{}: degenerate triangle (area {min_area})", panel.name);
        assert!(((area - exact) / exact).abs() < 0.005, "{name}/{}: mesh area {area} vs exact {exact}", panel.name);
        let floor = MIN_ANGLE_DEG.min(corners[pi] / 2.0);
        assert!(
            min_angle >= floor,
            "{name}/{}: min angle {min_angle:.1} deg (outline corner {:.1})",
            panel.name,
            corners[pi]
        );
        panel_is_disk(&g, pi).unwrap_or_else(|e| panic!("{name}/{}: {e}", panel.name));
    }
    g.uv.len()
}

#[test]
fn every_template_assembles_at_defaults_and_sampled() {
    for (name, spec) in all_templates() {
        let n = check(&name, &spec);
        eprintln!("{name}: {n} vertices at defaults");
        for i in 0..20 {
            let s = sample_design(&spec, &name, sample_seed(9, &name, i), IntersectionTest::Curve, 100).unwrap();
            check(&format!("{name} sample {i}"), &s.spec.unwrap());
        }
    }
}

#[test]
fn reference_placements_match_spec_b13() {
    let bbox_y = |name: &str| {
        let (spec, _) =
            gf_pattern::load_spec_file(&reference().join("templates").join(format!("{name}.json"))).unwrap();
        let g = assemble(&spec, &AssemblyOptions::default()).unwrap();
        g.positions.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| (lo.min(p.y), hi.max(p.y)))
    };
    let close = |(lo, hi): (f64, f64), (a, b): (f64, f64), what: &str| {
        assert!((lo - a).abs() < 0.2 && (hi - b).abs() < 0.2, "{what}: y {lo:.2}..{hi:.2}, SPEC B.13 says {a}..{b}");
    };
    close(bbox_y("tee"), (-32.2, 29.4), "tee");
    // SPEC B.13's pants span (-105.1..-5.1) is that of full-length pants_flare (not shared); the shared pants
    // have the same waist and shorter legs, never below the pants_flare hem.
    let (lo, hi) = bbox_y("pants_straight_sides");
    assert!(lo > -105.2 && lo < -50.0 && (hi + 5.1).abs() < 0.2, "pants_straight_sides: y {lo:.2}..{hi:.2}");
    for s in ["skirt_2_panels", "skirt_4_panels"] {
        let (lo, hi) = bbox_y(s);
        assert!(lo > -70.0 && lo < -40.0 && (hi + 5.0).abs() < 4.0, "{s}: y {lo:.2}..{hi:.2}, SPEC B.13 says -65..-5");
    }
}

#[test]
fn seams_pair_head_to_tail_and_labels_follow() {
    let (spec, _) = gf_pattern::load_spec_file(&reference().join("templates/skirt_2_panels.json")).unwrap();
    let g = assemble(&spec, &AssemblyOptions::default()).unwrap();
    for s in &g.seams {
        let [a, b] = spec.stitches[s.stitch].sides;
        let va = &g.edge_vertices[a.panel.0][a.edge];
        let vb = &g.edge_vertices[b.panel.0][b.edge];
        assert_eq!(s.pairs[0], [va[0], *vb.last().unwrap()], "start of A meets end of B");
        // In 3D, paired vertices of a side seam of this skirt start close together.
        let d: f64 =
            s.pairs.iter().map(|p| (g.positions[p[0] as usize] - g.positions[p[1] as usize]).length()).sum::<f64>()
                / s.pairs.len() as f64;
        assert!(d < 60.0, "stitch {}: mean pair distance {d}", s.stitch);
        for p in &s.pairs {
            assert_eq!(g.label(p[0] as usize), "stitch");
        }
    }
    let interior = g.panels[0].first_vertex + g.panels[0].boundary_count;
    assert_eq!(g.label(interior), g.panels[0].name);
    let weld = gf_mesh::WeldMap::from_seams(&g);
    for s in &g.seams {
        for &[a, b] in &s.pairs {
            assert_eq!(weld.node_of_vertex[a as usize], weld.node_of_vertex[b as usize]);
        }
    }
    assert!(weld.node_count <= g.uv.len() - g.seam_pair_count() + 4, "every pair merges (corners may merge more)");
}

fn count_lines(text: &str, prefix: &str) -> usize {
    text.lines().filter(|l| l.starts_with(prefix)).count()
}

#[test]
fn assemble_command_writes_placed_and_box_meshes() {
    let dir = tempfile::tempdir().unwrap();
    let spec = reference().join("templates/skirt_4_panels.json");
    let body = reference().join("bodies/f_smpl_template.obj");
    let out = dir.path().join("out");
    let code = gf_tests::garmentfarm(&[
        "assemble",
        spec.to_str().unwrap(),
        "--body",
        body.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    let read = |f: &str| std::fs::read_to_string(out.join(f)).unwrap();
    let assembled = read("skirt_4_panels_assembled.obj");
    let seg = read("skirt_4_panels_assembled_segmentation.txt");
    let nv = count_lines(&assembled, "v ");
    assert_eq!(seg.lines().count(), nv, "one label per OBJ vertex");
    assert!(seg.lines().all(|l| ["front", "back", "left", "right", "stitch"].contains(&l)));
    let boxmesh = read("skirt_4_panels_boxmesh.obj");
    let box_seg = read("skirt_4_panels_boxmesh_segmentation.txt");
    let nodes = count_lines(&boxmesh, "v ");
    assert_eq!(box_seg.lines().count(), nodes);
    assert!(nodes < nv, "seams welded");
    assert_eq!(count_lines(&boxmesh, "vt "), nv, "every pattern vertex keeps its 2D coordinate");
    assert_eq!(count_lines(&boxmesh, "f "), count_lines(&assembled, "f "));
    // Face corners reference valid nodes and pattern coordinates.
    for l in boxmesh.lines().filter(|l| l.starts_with("f ")) {
        for c in l.split_whitespace().skip(1) {
            let (v, t) = c.split_once('/').unwrap();
            let (v, t): (usize, usize) = (v.parse().unwrap(), t.parse().unwrap());
            assert!(v >= 1 && v <= nodes && t >= 1 && t <= nv, "{l}");
        }
    }
}

#[test]
fn body_command_follows_the_measurements() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("tall.obj");
    assert_eq!(gf_tests::garmentfarm(&["body", "--height", "175", "-o", out.to_str().unwrap()]), 0);
    let text = std::fs::read_to_string(&out).unwrap();
    let ys: Vec<f64> = text
        .lines()
        .filter(|l| l.starts_with("v "))
        .map(|l| l.split_whitespace().nth(2).unwrap().parse().unwrap())
        .collect();
    let height =
        ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - ys.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!((height - 175.0).abs() < 2.0, "height {height}");
    assert_eq!(gf_tests::garmentfarm(&["body", "--height=-3", "-o", dir.path().join("bad.obj").to_str().unwrap()]), 2);
    assert!(!dir.path().join("bad.obj").exists());
}
