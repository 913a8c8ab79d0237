//! `plasys trips`.

/// Arguments of `plasys trips`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys trips`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys trips is not built yet")
}
