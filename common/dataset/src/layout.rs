//! File names of the 2021 dataset layout (SPEC B.8, B.11.1).

/// Name of the dataset's properties file in its root.
pub const PROPERTIES_FILE: &str = "dataset_properties.json";
/// A datapoint's spec file inside its folder.
pub const SPEC_FILE: &str = "specification.json";
/// The run's OBJ body as an input of the farm's leased tasks (when the run drapes on an OBJ body).
pub const BODY_INPUT: &str = "body.obj";

/// The body a garment was draped on, when the run samples bodies: its record and (optionally) its mesh.
pub fn body_json(name: &str) -> String {
    format!("{name}_body.json")
}

pub fn body_obj(name: &str) -> String {
    format!("{name}_body.obj")
}

pub fn pattern_svg(name: &str) -> String {
    format!("{name}_pattern.svg")
}

pub fn pattern_png(name: &str) -> String {
    format!("{name}_pattern.png")
}

/// The template copy in the dataset root: `<template>_template_specification.json`.
pub fn template_spec(template: &str) -> String {
    format!("{template}_template_specification.json")
}

pub fn template_svg(template: &str) -> String {
    format!("{template}_template_pattern.svg")
}

pub fn template_png(template: &str) -> String {
    format!("{template}_template_pattern.png")
}
