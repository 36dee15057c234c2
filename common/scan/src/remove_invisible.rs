//! Deleting the invisible faces and the vertices no face uses any more (SPEC B.10 step 3), and carrying
//! per-vertex data (segmentation labels) over to the smaller mesh.
//!
//! What is left keeps its order: kept faces in their original order, kept vertices in their original order.
//! That is exactly what the original's `match_vert_lists(after, before)` assumes (B.9.3: vertices only
//! removed, never reordered), so the new-to-old vertex map is an increasing list and labels follow their
//! vertices without any coordinate matching.

use gf_geom::TriMesh;

use crate::error::ScanError;

/// The scanned garment and how it relates to the garment that went in.
#[derive(Debug, Clone, PartialEq)]
pub struct Scan {
    /// The kept faces over the kept vertices.
    pub mesh: TriMesh,
    /// Original index of every kept face, increasing: face `i` of `mesh` was face `kept_faces[i]`.
    pub kept_faces: Vec<u32>,
    /// Original index of every kept vertex, increasing: vertex `i` of `mesh` was `kept_vertices[i]`.
    pub kept_vertices: Vec<u32>,
    /// Face and vertex counts of the garment that went in.
    pub original_faces: usize,
    pub original_vertices: usize,
    /// Rays shot to decide (0 when the verdicts came from elsewhere).
    pub rays_cast: u64,
}

/// `garment` without the faces whose `keep` entry is false, and without the vertices no kept face uses
/// (including vertices no face used to begin with). `garment` must pass [`TriMesh::validate`].
///
/// # Panics
/// If `keep` does not have one entry per triangle.
pub fn remove_faces(garment: &TriMesh, keep: &[bool]) -> Scan {
    assert_eq!(keep.len(), garment.triangles.len(), "one keep flag per triangle");
    let kept_faces: Vec<u32> = (0..keep.len() as u32).filter(|&f| keep[f as usize]).collect();
    let mut used = vec![false; garment.positions.len()];
    for &f in &kept_faces {
        for v in garment.triangles[f as usize] {
            used[v as usize] = true;
        }
    }
    let mut new_index = vec![u32::MAX; garment.positions.len()];
    let mut kept_vertices = Vec::new();
    for (v, _) in used.iter().enumerate().filter(|(_, u)| **u) {
        new_index[v] = kept_vertices.len() as u32;
        kept_vertices.push(v as u32);
    }
    let positions = kept_vertices.iter().map(|&v| garment.positions[v as usize]).collect();
    let triangles = kept_faces.iter().map(|&f| garment.triangles[f as usize].map(|v| new_index[v as usize])).collect();
    Scan {
        mesh: TriMesh { positions, triangles },
        kept_faces,
        kept_vertices,
        original_faces: garment.triangles.len(),
        original_vertices: garment.positions.len(),
        rays_cast: 0,
    }
}

impl Scan {
    /// Faces the scan removed (SPEC B.10 `faces_removed`).
    pub fn faces_removed(&self) -> usize {
        self.original_faces - self.kept_faces.len()
    }

    /// Vertices removed with them.
    pub fn vertices_removed(&self) -> usize {
        self.original_vertices - self.kept_vertices.len()
    }

    /// Per-vertex data of the original garment (one entry per vertex, e.g. its segmentation labels) for the
    /// vertices that are left, in their new order.
    pub fn carry<T: Clone>(&self, per_vertex: &[T]) -> Result<Vec<T>, ScanError> {
        if per_vertex.len() != self.original_vertices {
            return Err(ScanError::VertexDataCount { expected: self.original_vertices, got: per_vertex.len() });
        }
        Ok(self.kept_vertices.iter().map(|&v| per_vertex[v as usize].clone()).collect())
    }

    /// Panics with the first violated invariant; see [`Scan::validate`].
    #[track_caller]
    pub fn assert_well_formed(&self, original: &TriMesh) {
        if let Err(e) = self.validate(original) {
            panic!("scan is not well formed: {e}");
        }
    }

    /// Checks the scan against the garment it came from:
    /// - the mesh is valid ([`TriMesh::validate`]) and every one of its vertices is used by a face;
    /// - `kept_faces` and `kept_vertices` are strictly increasing and within the original counts;
    /// - every vertex sits where its original did, and every face is its original face, renumbered.
    pub fn validate(&self, original: &TriMesh) -> Result<(), String> {
        self.mesh.validate().map_err(|e| e.to_string())?;
        if (self.original_faces, self.original_vertices) != (original.triangles.len(), original.positions.len()) {
            return Err(format!(
                "made from {} faces / {} vertices, compared with {} / {}",
                self.original_faces,
                self.original_vertices,
                original.triangles.len(),
                original.positions.len()
            ));
        }
        increasing("kept_faces", &self.kept_faces, self.original_faces)?;
        increasing("kept_vertices", &self.kept_vertices, self.original_vertices)?;
        if self.kept_faces.len() != self.mesh.triangles.len() || self.kept_vertices.len() != self.mesh.positions.len() {
            return Err(format!(
                "{} kept faces and {} kept vertices for a mesh of {} faces and {} vertices",
                self.kept_faces.len(),
                self.kept_vertices.len(),
                self.mesh.triangles.len(),
                self.mesh.positions.len()
            ));
        }
        let mut used = vec![false; self.mesh.positions.len()];
        for (i, (&tri, &f)) in self.mesh.triangles.iter().zip(&self.kept_faces).enumerate() {
            let was = original.triangles[f as usize];
            let now = tri.map(|v| self.kept_vertices[v as usize]);
            if now != was {
                return Err(format!("face {i} (was {f}) has original corners {now:?}, expected {was:?}"));
            }
            tri.iter().for_each(|&v| used[v as usize] = true);
        }
        if let Some(v) = used.iter().position(|u| !u) {
            return Err(format!("vertex {v} (was {}) is used by no face", self.kept_vertices[v]));
        }
        for (v, (&p, &was)) in self.mesh.positions.iter().zip(&self.kept_vertices).enumerate() {
            if p != original.positions[was as usize] {
                return Err(format!("vertex {v} (was {was}) moved"));
            }
        }
        Ok(())
    }
}

fn increasing(what: &str, ids: &[u32], bound: usize) -> Result<(), String> {
    if let Some(w) = ids.windows(2).position(|w| w[0] >= w[1]) {
        return Err(format!("{what} is not strictly increasing at {w}: {} then {}", ids[w], ids[w + 1]));
    }
    match ids.last() {
        Some(&last) if last as usize >= bound => Err(format!("{what}: {last} out of range for {bound}")),
        _ => Ok(()),
    }
}
