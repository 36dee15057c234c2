//! CPU implicit cloth solver for draping garments.
//!
//! Data flow: a [`gf_mesh::Garment`] -> [`model::Model`] (nodes, masses, rest shapes, bending stencils,
//! sparsity) -> [`step::step`] (backward Euler, one Newton step, filtered PCG in [`cg`]) driven by
//! [`drape::drape`] (sewing, welding, draping, stopping). Energies: [`membrane`], [`bending`], [`spring`];
//! contacts through the [`collider::Collider`] trait. No I/O, no async; results do not depend on the
//! number of threads (fixed-order reductions in [`sparse`]).

pub mod bending;
pub mod body_collider;
pub mod cg;
pub mod collider;
pub mod config;
pub mod drape;
pub mod fabric;
mod fd_check;
pub mod math;
pub mod membrane;
pub mod model;
pub mod multigrid;
pub mod quality;
mod scenario_tests;
pub mod self_collision;
pub mod sparse;
pub mod spring;
pub mod step;
