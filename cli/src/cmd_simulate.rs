//! `plasys simulate`.

/// Arguments of `plasys simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys simulate`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys simulate is not built yet")
}
