//! One module per subcommand.

pub mod bench;
pub mod lab;
pub mod maze;
pub mod report;
