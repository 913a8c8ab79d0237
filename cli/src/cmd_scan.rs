//! `plasys scan`.

/// Arguments of `plasys scan`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys scan`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys scan is not built yet")
}
