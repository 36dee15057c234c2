//! The SPEC B.7.6 penetration measures on hand-made scenes with known answers.

use crate::bvh::Bvh;
use crate::error::GeomError;
use crate::math::Vec3;
use crate::mesh_topology::{triangle_has_vertex, unique_edges};
use crate::ray::Ray;
use crate::segment_checks::{edges_crossing_mesh, self_intersection_hits};
use crate::test_support::{brute_all_hits, jittered, merged};
use crate::tri_mesh::TriMesh;

/// A flat square sheet in the plane z = `z`, `n` x `n` quads over `[-half, half]^2`.
fn sheet(half: f64, z: f64, n: u32) -> TriMesh {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
            positions.push(Vec3::new(-half + 2.0 * half * u, -half + 2.0 * half * v, z));
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut triangles = Vec::new();
    for j in 0..n {
        for i in 0..n {
            triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    TriMesh { positions, triangles }
}

#[test]
fn body_edges_through_a_sheet_are_summed() {
    let body = jittered(TriMesh::icosphere(Vec3::ZERO, 1.0, 3), 1, 0.05);
    let edges = unique_edges(&body.triangles);
    let through = Bvh::build(sheet(2.0, 0.013, 16)).unwrap();
    let crossing = edges_crossing_mesh(&through, &body.positions, &edges).unwrap();
    // Brute force: an edge crosses the plane exactly when its endpoints are on opposite sides.
    let expected: Vec<u32> = (0..edges.len() as u32)
        .filter(|&e| {
            let [a, b] = edges[e as usize];
            (body.positions[a as usize].z - 0.013) * (body.positions[b as usize].z - 0.013) <= 0.0
        })
        .collect();
    assert_eq!(crossing.edges, expected);
    let length: f64 = expected
        .iter()
        .map(|&e| {
            let [a, b] = edges[e as usize];
            (body.positions[a as usize] - body.positions[b as usize]).length()
        })
        .sum();
    assert_eq!(crossing.total_length, length);
    let above = Bvh::build(sheet(2.0, 1.5, 4)).unwrap();
    let none = edges_crossing_mesh(&above, &body.positions, &edges).unwrap();
    assert!(none.edges.is_empty() && none.total_length == 0.0);
}

#[test]
fn a_closed_shell_does_not_hit_itself_but_two_overlapping_shells_do() {
    let shell = TriMesh::icosphere(Vec3::ZERO, 1.0, 3);
    let bvh = Bvh::build(shell.clone()).unwrap();
    let hits = self_intersection_hits(&bvh, &unique_edges(&shell.triangles)).unwrap();
    assert_eq!(hits.hits, 0, "edges touch only the faces around their own endpoints");

    let two = merged(&shell, &jittered(TriMesh::icosphere(Vec3::new(0.9, 0.2, 0.0), 0.8, 3), 2, 0.05));
    let bvh = Bvh::build(two.clone()).unwrap();
    let edges = unique_edges(&two.triangles);
    let hits = self_intersection_hits(&bvh, &edges).unwrap();
    let brute: usize = edges
        .iter()
        .map(|&[i, j]| {
            let ray = Ray::segment(two.positions[i as usize], two.positions[j as usize]);
            brute_all_hits(&two, &ray, |t| {
                let tri = two.triangles[t as usize];
                !triangle_has_vertex(tri, i) && !triangle_has_vertex(tri, j)
            })
            .len()
        })
        .sum();
    assert!(hits.hits > 0);
    assert_eq!(hits.hits, brute);
    assert!(hits.edges.len() <= hits.hits);
}

#[test]
fn edge_indices_are_checked() {
    let shell = TriMesh::cuboid(Vec3::ZERO, Vec3::ONE);
    let bvh = Bvh::build(shell.clone()).unwrap();
    assert_eq!(
        self_intersection_hits(&bvh, &[[0, 1], [2, 8]]),
        Err(GeomError::EdgeIndexOutOfRange { edge: 1, index: 8, vertex_count: 8 })
    );
    assert!(edges_crossing_mesh(&bvh, &shell.positions[..2], &[[0, 2]]).is_err());
}
