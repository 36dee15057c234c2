//! One module per subcommand; each exposes a function that tests call directly.

pub mod apply;
pub mod bench;
pub mod sample;
pub mod templates;
