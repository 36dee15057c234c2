//! Scan imitation on synthetic scenes whose answer is known, plus determinism and bad input.

use gf_geom::math::Vec3;
use gf_geom::{GeomError, TriMesh};

use crate::test_scenes::{grid_box, merged, sheet, z_fold, FoldPart};
use crate::visibility::seeing_rays_exhaustive;
use crate::{remove_faces, scan, visible_faces, Scan, ScanError, ScanOptions};

fn opts(seed: u64) -> ScanOptions {
    ScanOptions { seed, ..ScanOptions::default() }
}

fn scanned(garment: &TriMesh, body: Option<&TriMesh>, seed: u64) -> Scan {
    let s = scan(garment, body, &opts(seed)).unwrap();
    s.assert_well_formed(garment);
    s
}

fn kept(s: &Scan, face: usize) -> bool {
    s.kept_faces.binary_search(&(face as u32)).is_ok()
}

fn centre(m: &TriMesh, f: usize) -> Vec3 {
    let [a, b, c] = m.corners(f as u32);
    (a + b + c) / 3.0
}

#[test]
fn closed_box_inside_closed_box_loses_all_inner_faces() {
    let inner = grid_box(Vec3::splat(-1.0), Vec3::splat(1.0), 4);
    let outer = grid_box(Vec3::splat(-3.0), Vec3::splat(3.0), 4);
    let garment = merged(&inner, &outer);
    let n_inner = inner.triangle_count();
    for seed in [1, 2, 3] {
        let s = scanned(&garment, None, seed);
        assert!((0..n_inner).all(|f| !kept(&s, f)), "an inner face survived (seed {seed})");
        // Outer walls and top see out. (The bottom looks down through the open floor, but the walls reach
        // 0.25 x the height below the scene, so it is seen at grazing angles too, as in the original.)
        for f in n_inner..garment.triangle_count() {
            if centre(&garment, f).y > -3.0 {
                assert!(kept(&s, f), "outer face {f} at {} (seed {seed})", centre(&garment, f));
            }
        }
        assert!(s.kept_vertices.iter().all(|&v| v as usize >= inner.vertex_count()), "inner vertices are gone");
    }
    // The same inner box as the garment, with the outer box as the body: nothing can be seen.
    let s = scanned(&inner, Some(&outer), 1);
    assert_eq!((s.mesh.triangle_count(), s.mesh.vertex_count(), s.faces_removed()), (0, 0, n_inner));
}

#[test]
fn single_open_sheet_keeps_all_faces() {
    let upright = sheet(Vec3::new(-20.0, 0.0, 0.0), Vec3::new(40.0, 0.0, 0.0), Vec3::new(0.0, 60.0, 0.0), 12, 16);
    let tilted = sheet(Vec3::ZERO, Vec3::new(30.0, 0.0, 10.0), Vec3::new(0.0, 20.0, -15.0), 10, 10);
    let flat = sheet(Vec3::ZERO, Vec3::new(30.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 30.0), 10, 10);
    for (name, m) in [("upright", upright), ("tilted", tilted), ("flat", flat)] {
        let s = scanned(&m, None, 5);
        assert_eq!(s.faces_removed(), 0, "{name}");
        assert_eq!(s.vertices_removed(), 0, "{name}");
        assert_eq!(s.mesh, m, "{name}: nothing removed means the same mesh");
    }
}

#[test]
fn folded_sheet_loses_the_inside_of_the_fold() {
    let (width, height, gap) = (40.0, 40.0, 0.02);
    let (m, parts) = z_fold(width, height, gap, 20);
    let s = scanned(&m, None, 11);
    let mut inside = 0;
    for (f, part) in parts.iter().enumerate() {
        let c = centre(&m, f);
        match part {
            FoldPart::Outer => assert!(kept(&s, f), "outer layer face {f} at {c} was removed"),
            // Deep inside the middle layer (4 cm from the open sides and from the top opening of its gap),
            // rays escape only within about gap / 4 cm = 0.005 rad of the layer.
            FoldPart::Middle if c.x.abs() < width / 2.0 - 4.0 && c.y < height - 4.0 => {
                inside += 1;
                assert!(!kept(&s, f), "inside face {f} at {c} was kept");
            }
            _ => {}
        }
    }
    assert!(inside > 200, "{inside} faces deep inside the fold");
}

#[test]
fn body_hides_the_cloth_behind_it() {
    // A sheet just behind a wide box (the body), facing it: only the faces that stick out are seen.
    let body = grid_box(Vec3::new(-10.0, 0.0, 0.0), Vec3::new(10.0, 50.0, 10.0), 2);
    let cloth = sheet(Vec3::new(-15.0, 10.0, -0.05), Vec3::new(30.0, 0.0, 0.0), Vec3::new(0.0, 30.0, 0.0), 30, 6);
    let s = scanned(&cloth, Some(&body), 3);
    for f in 0..cloth.triangle_count() {
        let c = centre(&cloth, f);
        // Behind the body the sheet still sees backwards (-z), so every face is visible: the body hides one side.
        assert!(kept(&s, f), "face {f} at {c}");
    }
    // Sandwich the sheet between the body and a second box, 0.05 cm from each: now only the parts outside
    // both are seen (5 cm from the open sides, rays escape only within about 0.01 rad of the sheet).
    let back = grid_box(Vec3::new(-10.0, 0.0, -10.0), Vec3::new(10.0, 50.0, -0.1), 2);
    let both = merged(&body, &back);
    let s = scanned(&cloth, Some(&both), 3);
    for f in 0..cloth.triangle_count() {
        let c = centre(&cloth, f);
        if c.x.abs() < 5.0 {
            assert!(!kept(&s, f), "face {f} at {c} between the boxes was kept");
        } else if c.x.abs() > 11.0 {
            assert!(kept(&s, f), "face {f} at {c} outside the boxes was removed");
        }
    }
}

#[test]
fn labels_follow_their_vertices() {
    let (fold, _) = z_fold(20.0, 20.0, 0.02, 10);
    let garment = merged(&grid_box(Vec3::new(30.0, 0.0, 0.0), Vec3::new(32.0, 2.0, 2.0), 2), &fold);
    // Each label names its vertex's position, so a carried label must name the position it now sits at.
    let labels: Vec<String> = garment.positions.iter().map(|p| format!("{p:?}")).collect();
    let s = scanned(&garment, None, 2);
    assert!(s.faces_removed() > 0 && s.vertices_removed() > 0);
    let carried = s.carry(&labels).unwrap();
    assert_eq!(carried.len(), s.mesh.vertex_count());
    for (v, (label, p)) in carried.iter().zip(&s.mesh.positions).enumerate() {
        assert_eq!(label, &format!("{p:?}"), "vertex {v}");
    }
    // The new-to-old map is what the original's match_vert_lists(after, before) computes (SPEC B.9.3).
    let mut walk = garment.positions.iter().enumerate();
    for (v, p) in s.mesh.positions.iter().enumerate() {
        let (old, _) = walk.by_ref().find(|(_, q)| (**q - *p).abs().max_element() <= 1e-5).unwrap();
        assert_eq!(old as u32, s.kept_vertices[v]);
    }
    assert_eq!(
        s.carry(&labels[1..]),
        Err(ScanError::VertexDataCount { expected: labels.len(), got: labels.len() - 1 })
    );
}

#[test]
fn unused_vertices_are_removed_and_order_is_kept() {
    let mut m = sheet(Vec3::ZERO, Vec3::X * 10.0, Vec3::Y * 10.0, 2, 2);
    m.positions.insert(0, Vec3::new(5.0, 5.0, 5.0));
    for t in &mut m.triangles {
        *t = t.map(|v| v + 1);
    }
    let keep: Vec<bool> = (0..m.triangle_count()).map(|f| f % 3 != 1).collect();
    let s = remove_faces(&m, &keep);
    s.assert_well_formed(&m);
    assert!(!s.kept_vertices.contains(&0), "the vertex no face used is gone");
    assert_eq!(s.kept_faces, (0..8).filter(|f| f % 3 != 1).collect::<Vec<u32>>());
    assert!(s.kept_vertices.windows(2).all(|w| w[0] < w[1]));
}

#[test]
fn early_exit_gives_the_verdict_of_all_rays() {
    let (fold, _) = z_fold(20.0, 20.0, 0.05, 8);
    let body = grid_box(Vec3::new(-5.0, 2.0, 1.0), Vec3::new(5.0, 18.0, 6.0), 2);
    for o in [opts(9), ScanOptions { rays: 12, visible: 6, seed: 4 }, ScanOptions { rays: 5, visible: 5, seed: 1 }] {
        let v = visible_faces(&fold, Some(&body), &o).unwrap();
        let counts = seeing_rays_exhaustive(&fold, Some(&body), &o);
        let expected: Vec<bool> = counts.iter().map(|&c| c >= o.visible).collect();
        assert_eq!(v.visible, expected, "{o:?}");
        assert!(v.rays_cast < fold.triangle_count() as u64 * u64::from(o.rays), "the early exit saves rays");
        assert!(v.visible.iter().any(|&x| x) && v.visible.iter().any(|&x| !x), "a scene with both verdicts");
    }
}

#[test]
fn same_result_for_one_and_two_threads() {
    let (fold, _) = z_fold(30.0, 40.0, 0.1, 24);
    let body = grid_box(Vec3::new(-8.0, 5.0, 0.5), Vec3::new(8.0, 35.0, 8.0), 3);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| scan(&fold, Some(&body), &opts(123)).unwrap())
    };
    let one = run(1);
    one.assert_well_formed(&fold);
    assert!(one.faces_removed() > 0 && !one.kept_faces.is_empty());
    assert_eq!(one, run(2));
    assert_eq!(one, run(2), "and again");
}

#[test]
fn bad_input_is_named() {
    let m = sheet(Vec3::ZERO, Vec3::X, Vec3::Y, 1, 1);
    let bad = |g: &TriMesh, b: Option<&TriMesh>, o: ScanOptions| scan(g, b, &o).unwrap_err();
    assert_eq!(bad(&TriMesh::default(), None, opts(0)), ScanError::NoFaces);
    for (rays, visible) in [(0, 0), (30, 0), (3, 4)] {
        assert_eq!(bad(&m, None, ScanOptions { rays, visible, seed: 0 }), ScanError::Options { rays, visible });
    }
    let mut nan = m.clone();
    nan.positions[2].z = f64::NAN;
    assert!(matches!(bad(&nan, None, opts(0)), ScanError::Garment(GeomError::NonFinitePosition { vertex: 2, .. })));
    let mut out_of_range = m.clone();
    out_of_range.triangles[1][2] = 9;
    assert!(matches!(bad(&out_of_range, None, opts(0)), ScanError::Garment(GeomError::VertexIndexOutOfRange { .. })));
    assert!(matches!(bad(&m, Some(&out_of_range), opts(0)), ScanError::Body(_)));
    let point = TriMesh::new(vec![Vec3::ONE; 3], vec![[0, 1, 2]]).unwrap();
    assert_eq!(bad(&point, None, opts(0)), ScanError::ZeroExtent);
    assert_eq!(
        ScanError::Options { rays: 3, visible: 4 }.to_string(),
        "scan options: 4 visible rays out of 3 (need 1 <= visible <= rays)"
    );
}

#[test]
fn a_scan_past_its_deadline_stops_and_one_within_it_is_the_same_scan() {
    let inner = grid_box(Vec3::splat(-1.0), Vec3::splat(1.0), 4);
    let outer = grid_box(Vec3::splat(-3.0), Vec3::splat(3.0), 4);
    let garment = merged(&inner, &outer);
    let past = std::time::Instant::now().checked_sub(std::time::Duration::from_millis(1)).unwrap();
    assert_eq!(crate::scan_until(&garment, None, &opts(1), Some(past)).unwrap_err(), ScanError::OutOfTime);
    let later = std::time::Instant::now() + std::time::Duration::from_secs(600);
    let s = crate::scan_until(&garment, None, &opts(1), Some(later)).unwrap();
    assert_eq!(s.kept_faces, scanned(&garment, None, 1).kept_faces);
}
