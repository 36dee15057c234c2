//! CPU implicit cloth solver.

pub mod math;
pub mod membrane;
mod fd_check;
pub mod bending;
pub mod cg;
pub mod sparse;
pub mod spring;
