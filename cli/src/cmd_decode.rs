//! `plasys decode`.

/// Arguments of `plasys decode`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys decode`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys decode is not built yet")
}
