//! One module per subcommand; each exposes a function that tests call directly.

pub mod apply;
pub mod assemble;
pub mod body;
pub mod coordinator;
pub mod dataset;
pub mod drape;
pub mod render;
pub mod run;
pub mod sample;
pub mod scan;
pub mod status;
pub mod worker;
