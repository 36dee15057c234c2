//! Tests of BVH construction and refit: structure after every mutation, determinism, degenerate inputs.

use crate::bvh::{Bvh, MAX_LEAF_SIZE};
use crate::error::GeomError;
use crate::math::Vec3;
use crate::test_support::{jittered, triangle_soup};
use crate::tri_mesh::TriMesh;

fn meshes() -> Vec<(&'static str, TriMesh)> {
    let mut out = vec![
        ("empty", TriMesh::default()),
        ("sphere", TriMesh::icosphere(Vec3::ZERO, 1.0, 3)),
        ("torus", TriMesh::torus(Vec3::new(0.5, 0.0, 0.0), 2.0, 0.5, 48, 16)),
        ("cube", TriMesh::cuboid(Vec3::splat(-1.0), Vec3::ONE)),
        ("jittered sphere", jittered(TriMesh::icosphere(Vec3::ZERO, 1.0, 2), 5, 0.05)),
    ];
    for n in [1, 2, 3, 4, 5, 7, 17, 100, 1000] {
        out.push(("soup", triangle_soup(n as u64, n, 0.2)));
    }
    // Degenerate: identical triangles, a single point, collinear slivers, a flat sheet.
    let same = TriMesh { positions: vec![Vec3::ZERO, Vec3::X, Vec3::Y], triangles: vec![[0, 1, 2]; 37] };
    let point = TriMesh { positions: vec![Vec3::ONE; 3], triangles: vec![[0, 1, 2]; 9] };
    let line = TriMesh {
        positions: (0..30).map(|i| Vec3::new(i as f64, 2.0 * i as f64, 0.0)).collect(),
        triangles: (0..28).map(|i| [i, i + 1, i + 2]).collect(),
    };
    let mut flat = triangle_soup(3, 200, 0.1);
    for p in &mut flat.positions {
        p.z = 0.0;
    }
    out.extend([("same", same), ("point", point), ("line", line), ("flat", flat)]);
    out
}

#[test]
fn every_build_is_well_formed() {
    for (name, mesh) in meshes() {
        let n = mesh.triangle_count();
        let bvh = Bvh::build(mesh).unwrap_or_else(|e| panic!("{name}: {e}"));
        bvh.assert_well_formed();
        assert_eq!(bvh.primitives().len(), n, "{name}");
        assert_eq!(bvh.nodes().is_empty(), n == 0, "{name}");
        if n > 0 {
            let leaves = bvh.nodes().iter().filter(|nd| nd.is_leaf()).count();
            assert!(leaves >= n.div_ceil(MAX_LEAF_SIZE), "{name}: {leaves} leaves");
            assert_eq!(bvh.nodes().len(), 2 * leaves - 1, "{name}: a binary tree");
        }
    }
}

#[test]
fn sah_tree_is_shallow_on_a_fine_sphere() {
    let bvh = Bvh::build(TriMesh::icosphere(Vec3::ZERO, 1.0, 5)).unwrap();
    bvh.assert_well_formed();
    // log2(20480 / 4) is about 12.3; a good SAH tree stays within a small factor of it.
    assert!(bvh.depth() <= 30, "depth {}", bvh.depth());
}

#[test]
fn build_is_deterministic_across_runs_and_thread_pools() {
    let mesh = jittered(TriMesh::torus(Vec3::ZERO, 3.0, 1.0, 80, 40), 9, 0.02);
    let a = Bvh::build(mesh.clone()).unwrap();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        let b = pool.install(|| Bvh::build(mesh.clone()).unwrap());
        assert_eq!(a, b, "{threads} threads");
    }
}

#[test]
fn build_rejects_bad_meshes() {
    let p = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
    assert!(matches!(Bvh::from_slices(&p, &[[0, 1, 3]]), Err(GeomError::VertexIndexOutOfRange { .. })));
    let nan = vec![Vec3::ZERO, Vec3::X, Vec3::new(0.0, f64::NAN, 0.0)];
    assert!(matches!(Bvh::from_slices(&nan, &[[0, 1, 2]]), Err(GeomError::NonFinitePosition { vertex: 2, .. })));
}

#[test]
fn refit_keeps_the_tree_well_formed_and_tight() {
    for (name, mesh) in meshes() {
        let mut bvh = Bvh::build(mesh.clone()).unwrap();
        let moved: Vec<Vec3> =
            mesh.positions.iter().map(|p| Vec3::new(p.x + 0.3 * p.y.sin(), p.y * 1.5, p.z - 0.2 * p.x * p.x)).collect();
        bvh.refit(&moved).unwrap();
        bvh.assert_well_formed();
        // Tight: the root box is exactly the box of the moved triangles.
        let expected = TriMesh { positions: moved.clone(), triangles: mesh.triangles.clone() }.aabb();
        assert_eq!(bvh.aabb(), expected, "{name}");
        assert_eq!(bvh.mesh().positions, moved);
    }
}

#[test]
fn refit_errors_leave_the_tree_unchanged() {
    let mesh = TriMesh::icosphere(Vec3::ZERO, 1.0, 1);
    let mut bvh = Bvh::build(mesh.clone()).unwrap();
    let before = bvh.clone();
    assert_eq!(
        bvh.refit(&mesh.positions[1..]),
        Err(GeomError::PositionCountMismatch { expected: mesh.vertex_count(), got: mesh.vertex_count() - 1 })
    );
    let mut nan = mesh.positions.clone();
    nan[7].x = f64::INFINITY;
    assert!(matches!(bvh.refit(&nan), Err(GeomError::NonFinitePosition { vertex: 7, .. })));
    assert_eq!(bvh, before);
}

#[test]
fn validate_reports_a_corrupted_tree() {
    let mut bvh = Bvh::build(TriMesh::icosphere(Vec3::ZERO, 1.0, 2)).unwrap();
    bvh.mesh.positions[0] *= 2.0;
    let err = bvh.validate().unwrap_err();
    assert!(err.contains("does not contain"), "{err}");
    let mut bvh = Bvh::build(TriMesh::icosphere(Vec3::ZERO, 1.0, 2)).unwrap();
    bvh.primitives.swap(0, 1);
    bvh.primitives[1] = bvh.primitives[0];
    assert!(bvh.validate().unwrap_err().contains("appears twice"));
}
