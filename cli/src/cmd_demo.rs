//! `plasys demo`.

/// Arguments of `plasys demo`.
#[derive(clap::Args, Debug)]
pub struct Args {}

/// Runs `plasys demo`.
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("plasys demo is not built yet")
}
