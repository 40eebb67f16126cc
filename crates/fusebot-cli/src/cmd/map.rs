//! `fusebot map`.
#[derive(Debug, clap::Args)]
pub struct Args {}
pub fn run(_a: Args) -> anyhow::Result<()> {
    anyhow::bail!("not implemented yet")
}
#[derive(Debug, clap::Args)]
pub struct RenderArgs {}
pub fn render(_a: RenderArgs) -> anyhow::Result<()> {
    anyhow::bail!("not implemented yet")
}
