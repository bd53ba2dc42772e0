//! One module per subcommand.

pub mod bench;
pub mod curriculum;
pub mod eval;
pub mod experiment;
pub mod lab;
pub mod maze;
pub mod play;
pub mod report;
pub mod soak;
pub mod train;

/// A command stopped early by SIGINT/SIGTERM, having said so; `main` exits with status 130.
#[derive(Debug)]
pub struct Interrupted;

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("interrupted")
    }
}

impl std::error::Error for Interrupted {}
