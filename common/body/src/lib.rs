//! Bodies: our own parametric default body (generated from measurements) and loading of any OBJ body.
//!
//! A body is the collider a garment drapes on: a closed triangle mesh in centimetres, Y up, facing +Z, in
//! T-pose with the arms along X. Two ways to get one:
//!
//! - [`generate()`] builds our default body from a few [`BodyMeasurements`] (height, bust, waist, hips,
//!   shoulder width, arm length, inseam); [`default_body`] uses the defaults, which are those of the 2021
//!   reference body (the SMPL average female), in the same place in space, so the 2021 garment templates fit
//!   around it. Inside, [`BodyMeasurements`] drive a deformation of cross-section tables (`deform`, `shape`);
//!   the tables become an implicit surface of lofts and ellipsoids joined by smooth unions and a hip morph
//!   (`implicit`), which marching cubes turn into a mesh (`marching_cubes`), then relaxed onto the surface
//!   (`relax`). The result is watertight, consistently oriented and free of self-intersections by
//!   construction, and the same measurements always give the same bytes.
//! - [`load_obj`] reads any OBJ with `tobj`, scales it to centimetres by the 2021 rule ([`unit_scale`]: x100
//!   below 2.2 tall, x0.1 above 220, about the origin) and reports, without rejecting, what is wrong with it
//!   ([`LoadedBody::warnings`]).
//!
//! [`BodyMesh`] holds positions and triangles; [`BodyMesh::validate`] checks every invariant a collider needs
//! (tests call [`BodyMesh::assert_well_formed`] on each body they make), [`BodyMesh::topology`] counts the
//! defects, [`BodyMesh::write_obj`] writes plain OBJ text. [`measure()`] tape-measures any T-pose body the same
//! way (see [the `measure` module](mod@measure) for the landmarks), so our bodies can be checked against what was asked and against the
//! reference.
//!
//! ```
//! let body = gf_body::default_body();
//! body.assert_well_formed();
//! let tape = gf_body::measure(&body).unwrap();
//! assert!((tape.height_cm - 165.8).abs() < 1.0);
//! ```

mod deform;
mod error;
mod generate;
mod implicit;
mod load;
mod marching_cubes;
pub mod measure;
mod measurements;
mod mesh;
mod mesh_validation;
mod pchip;
pub mod population;
#[cfg(test)]
mod reference_tests;
mod relax;
mod section;
mod self_intersection;
mod shape;

pub use deform::{station_factor, BUST_Y, FLOOR_Y, HIP_Y, WAIST_Y};
pub use error::{BodyError, BodyWarning, MeshDefect};
pub use generate::{default_body, generate, place_for, GRID_STEP_CM};
pub use load::{garmentcode_levels, load_obj, unit_scale, GarmentCodeLevels, LoadedBody};
pub use measure::{measure, TapeMeasurements};
pub use measurements::{BodyMeasurements, Sex};
pub use mesh::BodyMesh;
pub use mesh_validation::TopologyReport;
pub use population::{BodyRecord, BodySampler, BODY_MODEL};
pub use self_intersection::intersecting_pairs;
