//! PLACEHOLDER: replaced by the owner of this subcommand.
#[derive(clap::Subcommand)]
pub enum LabCommand {
    /// Placeholder.
    Todo,
}
pub fn run(_command: LabCommand) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
