//! `plasys eval`.

/// Arguments of `plasys eval`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys eval`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys eval is not built yet")
}
