//! The `piston` command line: one module per subcommand.

pub mod common;
pub mod compliance;
pub mod cross_check;
pub mod film;
pub mod gas;
pub mod simulate;
pub mod sweep;
