//! `plasys bench`.

/// Arguments of `plasys bench`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys bench`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys bench is not built yet")
}
