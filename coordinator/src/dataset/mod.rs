//! The dataset folder in the 2021 layout (SPEC B.11): file names, atomic writes, `dataset_properties.json`,
//! and the index of a finished dataset that the dataset tools read.

pub mod atomic;
pub mod index;
pub mod layout;
pub mod properties;
pub mod scratch;
