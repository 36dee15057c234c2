//! The dataset folder in the 2021 layout (SPEC B.11): file names, atomic writes, `dataset_properties.json`.

pub mod atomic;
pub mod layout;
pub mod properties;
