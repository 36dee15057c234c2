//! The stages a worker runs, as file-level library calls: a spec file draped on a body into a folder
//! (`drape`), a draped mesh scanned (`scan`) or rendered (`render`), each writing the 2021 file names with
//! atomic writes. The `drape`, `scan` and `render` commands, the studio, the benches and the farm's stage
//! executors (`crate::stage_executors`) all call these, so a garment comes out the same bytes whichever ran it.
//!
//! `body` is the one place a stage gets its body from (an OBJ, a `<name>_body.json` record, or our default);
//! `garment_obj` reads garment OBJs keeping their vertex order (the segmentation files depend on it).

pub mod body;
pub mod drape;
pub mod garment_obj;
pub mod render;
pub mod scan;
pub mod spec;

/// Why a stage could not run (see [`gf_dataset::Error`]): `Input` fails the same way anywhere, so the farm
/// does not retry it.
pub type StageError = gf_dataset::Error;
