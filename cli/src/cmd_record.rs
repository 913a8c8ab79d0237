//! `plasys record`.

/// Arguments of `plasys record`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys record`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys record is not built yet")
}
