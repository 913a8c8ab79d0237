//! `plasys replay`.

/// Arguments of `plasys replay`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys replay`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys replay is not built yet")
}
