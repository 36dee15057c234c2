//! `garmentfarm bench ...`: every benchmark, one file per subject. They measure and report; they never
//! assert a speed (targets are read from their output, not from tests).
//!
//! `pipeline` (sample, mesh, drape, scenarios), `stages` (scan, render), `dispatch` (lease + complete
//! round trips through the farm's gRPC service), `crash` (the coordinator kill stress), `studio` (the
//! studio's redraw round trip and grid pages), `validate` (`dataset validate` throughput). The benches sit
//! above the libraries they measure (`farm`, `studio`, `commands`): nothing below imports them.

pub mod crash;
pub mod dispatch;
pub mod pipeline;
pub mod stages;
pub mod studio;
pub mod validate;
