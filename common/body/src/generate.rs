//! Generation of our default body: measurements -> implicit shape -> marching cubes -> relaxed mesh.

use glam::Vec3;

use crate::error::BodyError;
use crate::marching_cubes::{polygonise, Grid};
use crate::measure::measure;
use crate::measurements::BodyMeasurements;
use crate::mesh::BodyMesh;
use crate::relax::relax;
use crate::shape::body_field;

/// Grid spacing of the polygonisation (cm). 1.4 cm gives about 25k triangles for the default body, resolves
/// the 2.2 cm thin mitten hands and the 2 cm gap between the thighs, and keeps generation well under a second.
pub const GRID_STEP_CM: f64 = 1.4;

/// Relaxation rounds after marching cubes; a few are enough to even out the slivers.
const RELAX_ROUNDS: usize = 4;

/// A body measuring further than this (cm) from what was asked is built again with corrected measurements.
/// The first build is within 3 cm everywhere in the accepted ranges; one correction brings it within a few
/// millimetres. The default body needs none.
const CORRECTION_THRESHOLD_CM: f64 = 0.5;

/// Generates a closed, outward-oriented T-pose body mesh (cm, Y up, facing +Z) from measurements.
/// Deterministic: the same measurements give the same mesh, bit for bit.
///
/// The shape is deformed from the default body by the ratios of the measurements to the defaults; far from
/// the defaults the parts interact (a chest much wider than the shoulders moves the armpits), so the body is
/// tape-measured and, if it is off by more than half a centimetre, built once more from measurements
/// corrected by the ratio of asked to measured.
pub fn generate(m: &BodyMeasurements) -> Result<BodyMesh, BodyError> {
    m.validate()?;
    let first = build(m);
    // Our bodies always have their landmarks; if one were missing, the uncorrected body is still a body.
    let Ok(tape) = measure(&first) else {
        return Ok(first);
    };
    let got = tape.body_measurements(m.sex);
    if m.max_difference(&got) <= CORRECTION_THRESHOLD_CM {
        return Ok(first);
    }
    Ok(build(&m.corrected(&got)))
}

/// Builds the body the shape gives for these measurements, without checking what it measures.
fn build(m: &BodyMeasurements) -> BodyMesh {
    let field = body_field(m);
    let b = *field.bbox();
    let grid = Grid::sample(&field, b.lo, b.hi, GRID_STEP_CM);
    let (mut positions, triangles) = polygonise(&grid);
    let raw = positions.clone();
    relax(&field, &mut positions, &triangles, RELAX_ROUNDS);
    untangle(&mut positions, &raw, &triangles);
    in_first_use_order(&positions, triangles)
}

/// Rounds of [`untangle`]: each one puts back the vertices of the triangles still crossing.
const UNTANGLE_ROUNDS: usize = 4;

/// Puts the vertices of triangles that cross each other after relaxing back where marching cubes put them:
/// at a thin part the grid barely resolves (a hand's blunt tip at some grid phases), projecting onto the
/// surface can carry a vertex through the other side (a man of 189 cm with 72 cm arms had 6 crossing pairs
/// at a fingertip). Marching cubes' own surface does not cross itself.
fn untangle(positions: &mut [[f64; 3]], raw: &[[f64; 3]], triangles: &[[u32; 3]]) {
    for _ in 0..UNTANGLE_ROUNDS {
        let mesh = BodyMesh {
            positions: positions.iter().map(|p| Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32)).collect(),
            triangles: triangles.to_vec(),
        };
        let pairs = crate::self_intersection::intersecting_pairs(&mesh, usize::MAX);
        if pairs.is_empty() {
            return;
        }
        for (a, b) in pairs {
            for v in triangles[a as usize].iter().chain(&triangles[b as usize]) {
                positions[*v as usize] = raw[*v as usize];
            }
        }
    }
}

/// Numbers vertices in the order triangles first use them, the order an OBJ reader (tobj) gives back, so a
/// written body reads back as the same mesh.
fn in_first_use_order(positions: &[[f64; 3]], mut triangles: Vec<[u32; 3]>) -> BodyMesh {
    let mut new_index = vec![u32::MAX; positions.len()];
    let mut out = Vec::with_capacity(positions.len());
    for t in &mut triangles {
        for v in t.iter_mut() {
            if new_index[*v as usize] == u32::MAX {
                new_index[*v as usize] = out.len() as u32;
                let p = positions[*v as usize];
                out.push(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
            }
            *v = new_index[*v as usize];
        }
    }
    BodyMesh { positions: out, triangles }
}

/// Where a point placed around the default body goes around the body of `m` (see `Deform::place`): garments
/// made for the default body are moved by it onto another one, each panel as a whole.
pub fn place_for(m: &BodyMeasurements, p: [f64; 3]) -> [f64; 3] {
    crate::deform::Deform::new(m).place(p)
}

/// Our default body: [`generate`] with [`BodyMeasurements::default`], the reference body's measurements.
pub fn default_body() -> BodyMesh {
    generate(&BodyMeasurements::default()).expect("the default measurements are valid")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_narrow_band_sampling_gives_the_full_sampling_mesh() {
        let d = BodyMeasurements::default();
        for m in [d, BodyMeasurements { hips_cm: 125.0, bust_cm: 110.0, ..d }] {
            let field = body_field(&m);
            let b = *field.bbox();
            let fast = polygonise(&Grid::sample(&field, b.lo, b.hi, GRID_STEP_CM));
            let full = polygonise(&Grid::sample_full(&field, b.lo, b.hi, GRID_STEP_CM));
            assert_eq!(fast.1, full.1);
            assert_eq!(fast.0, full.0);
        }
    }

    #[test]
    fn vertices_are_numbered_in_first_use_order() {
        let mesh = default_body();
        let mut next = 0;
        for t in &mesh.triangles {
            for &v in t {
                assert!(v <= next, "vertex {v} used before {next}");
                if v == next {
                    next += 1;
                }
            }
        }
        assert_eq!(next as usize, mesh.positions.len());
    }
}
