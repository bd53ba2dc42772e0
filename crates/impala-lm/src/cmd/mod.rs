//! One module per subcommand.

pub mod bench;
pub mod curriculum;
pub mod eval;
pub mod experiment;
pub mod lab;
pub mod maze;
pub mod play;
pub mod report;
pub mod train;
