//! `plasys scan`: list the PLASYS shoe modules in range, each as soon as it is seen.

/// Arguments of `plasys scan`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// How long to scan, s (Ctrl-C ends it earlier).
    #[arg(long, default_value_t = 5.0)]
    timeout_s: f64,
    /// Print JSON at the end (an array of {id, name, rssi_dbm}, strongest first) instead of a
    /// line per module as it is found.
    #[arg(long)]
    json: bool,
}

/// Runs `plasys scan`.
#[cfg(feature = "ble")]
pub fn run(args: Args) -> anyhow::Result<()> {
    use std::io::Write;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let json = args.json;
    let mut header = false;
    let stop = async {
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    let outcome = rt.block_on(plasys_mobile::scan_modules_each(
        args.timeout_s,
        stop,
        |seen| {
            if json {
                return;
            }
            let m = &seen.module;
            if !header {
                header = true;
                println!("{:<20} {:>9} {:>8}  NAME", "ID", "RSSI dBm", "AFTER s");
            }
            let rssi = m.rssi_dbm.map_or_else(|| "-".to_owned(), |r| r.to_string());
            println!(
                "{:<20} {:>9} {:>8.1}  {}",
                m.id,
                rssi,
                seen.after_s,
                m.name.as_deref().unwrap_or("-")
            );
            // One line per module as it comes, also into a pipe.
            let _ = std::io::stdout().flush();
        },
    ))?;
    if let Some(f) = &outcome.failure {
        tracing::warn!("the scan ended early: {f}");
    }
    if json {
        println!("{}", serde_json::to_string_pretty(&outcome.modules)?);
        return Ok(());
    }
    let ended = if outcome.stopped_early {
        "stopped"
    } else {
        "scanned"
    };
    if outcome.modules.is_empty() {
        println!(
            "no PLASYS module found ({ended} up to {:.1} s; is it switched on and in range?)",
            args.timeout_s
        );
        return Ok(());
    }
    println!(
        "\n{} module(s) ({ended}); record from one with: plasys record --device ID",
        outcome.modules.len()
    );
    Ok(())
}

/// Runs `plasys scan` (this build has no Bluetooth support).
#[cfg(not(feature = "ble"))]
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("this plasys was built without the `ble` feature: no Bluetooth scanning")
}
