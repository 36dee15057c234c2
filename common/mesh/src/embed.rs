//! The vertices of one meshing of a spec as points of the triangles of another (coarser) meshing of the
//! same panels, found by pattern coordinates: a shape of the coarse mesh then carries over to the fine one
//! (the drape sews on a coarse mesh and drapes on the fine one, see `gf_sim::drape`).

use crate::{Garment, MeshError};
use gf_pattern::math::{Vec2, Vec3};
use rayon::prelude::*;

/// Per vertex of the fine mesh: a triangle of the coarse mesh (of the vertex's panel) and the vertex's
/// barycentric weights in it. A vertex outside every triangle of its panel (on a curved edge, the coarse
/// outline's chords cut inside the fine one by their sagitta) takes the triangle it is least outside of,
/// with the weights extrapolated (one of them slightly negative).
#[derive(Debug, Clone)]
pub struct Embedding {
    pub at: Vec<(u32, [f64; 3])>,
}

impl Embedding {
    /// `fine`'s vertices in `coarse`'s triangles; both must mesh the same panels (same names, same order).
    pub fn new(fine: &Garment, coarse: &Garment) -> Result<Self, MeshError> {
        let names = |g: &Garment| g.panels.iter().map(|p| p.name.clone()).collect::<Vec<_>>();
        if names(fine) != names(coarse) {
            return Err(MeshError::Option(format!(
                "a coarse mesh of other panels ({:?}) than the garment's ({:?})",
                names(coarse),
                names(fine)
            )));
        }
        let at = (0..fine.uv.len())
            .into_par_iter()
            .map(|v| {
                let panel = &coarse.panels[fine.vertex_panel[v].0];
                let tris = panel.first_triangle..panel.first_triangle + panel.triangle_count;
                let p = fine.uv[v];
                let mut best = (f64::NEG_INFINITY, 0u32, [0.0; 3]);
                for t in tris {
                    let Some(w) = barycentric(coarse, t, p) else { continue };
                    let inside = w[0].min(w[1]).min(w[2]);
                    if inside > best.0 {
                        best = (inside, t as u32, w);
                        if inside >= 0.0 {
                            break;
                        }
                    }
                }
                (best.1, best.2)
            })
            .collect();
        Ok(Self { at })
    }

    /// The fine mesh's positions for coarse positions `x` (one per coarse vertex).
    pub fn positions(&self, coarse: &Garment, x: &[Vec3]) -> Vec<Vec3> {
        self.at
            .iter()
            .map(|&(t, w)| {
                let [a, b, c] = coarse.triangles[t as usize];
                x[a as usize] * w[0] + x[b as usize] * w[1] + x[c as usize] * w[2]
            })
            .collect()
    }
}

/// Barycentric weights of `p` in triangle `t` of `g` by pattern coordinates (None for a degenerate one).
fn barycentric(g: &Garment, t: usize, p: Vec2) -> Option<[f64; 3]> {
    let [a, b, c] = g.triangles[t].map(|i| g.uv[i as usize]);
    let (e1, e2, d) = (b - a, c - a, p - a);
    let det = e1.x * e2.y - e1.y * e2.x;
    if det.abs() < 1e-12 {
        return None;
    }
    let wb = (d.x * e2.y - d.y * e2.x) / det;
    let wc = (e1.x * d.y - e1.y * d.x) / det;
    Some([1.0 - wb - wc, wb, wc])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{assemble, AssemblyOptions};

    fn garment(resolution_cm: f64) -> Garment {
        let (spec, _) = gf_pattern::load_spec_str(include_str!("../../../templates/skirt_flared.json")).unwrap();
        let opts = AssemblyOptions { resolution_cm, ..AssemblyOptions::default() };
        assemble(&spec, &opts).expect("it meshes")
    }

    #[test]
    fn a_fine_mesh_follows_an_affine_map_of_the_coarse_one_exactly_inside() {
        let (fine, coarse) = (garment(1.25), garment(2.5));
        let e = Embedding::new(&fine, &coarse).unwrap();
        // Each panel's coarse vertices mapped by an affine map of their pattern coordinates (a different one
        // per panel): every fine vertex lands where the same map puts it, up to its extrapolation outside.
        let map = |panel: usize, uv: Vec2| Vec3::new(2.0 * uv.x + 0.5 * uv.y + panel as f64, uv.y - uv.x, 3.0 * uv.y);
        let x: Vec<Vec3> = (0..coarse.uv.len()).map(|v| map(coarse.vertex_panel[v].0, coarse.uv[v])).collect();
        let y = e.positions(&coarse, &x);
        for (v, (got, (panel, uv))) in y.iter().zip(fine.vertex_panel.iter().zip(&fine.uv)).enumerate() {
            let want = map(panel.0, *uv);
            assert!((*got - want).length() < 1e-9, "vertex {v}: {got:?} against {want:?}");
        }
        // Most of them lie inside their triangle, the rest barely outside (curved edges' sagitta).
        let outside: Vec<f64> = e.at.iter().map(|(_, w)| w[0].min(w[1]).min(w[2])).filter(|m| *m < -1e-9).collect();
        assert!(outside.len() * 10 < fine.uv.len(), "{} of {} outside", outside.len(), fine.uv.len());
        assert!(outside.iter().all(|m| *m > -0.5), "{outside:?}");
    }

    #[test]
    fn meshes_of_other_panels_are_refused() {
        let (fine, mut coarse) = (garment(1.25), garment(2.5));
        coarse.panels[0].name = "other".into();
        let err = Embedding::new(&fine, &coarse).unwrap_err().to_string();
        assert!(err.contains("other"), "{err}");
    }
}
