//! PLACEHOLDER: replaced by the owner of this subcommand.
#[derive(clap::Subcommand)]
pub enum BenchCommand {
    /// Placeholder.
    Todo,
}
pub fn run(_command: BenchCommand) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
