//! `plasys inspect`.

/// Arguments of `plasys inspect`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys inspect`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys inspect is not built yet")
}
