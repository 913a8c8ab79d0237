//! `plasys scan`: list the PLASYS shoe modules in range.

/// Arguments of `plasys scan`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// How long to scan, s.
    #[arg(long, default_value_t = 5.0)]
    timeout_s: f64,
    /// Print JSON (an array of {id, name, rssi_dbm}) instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs `plasys scan`.
#[cfg(feature = "ble")]
pub fn run(args: Args) -> anyhow::Result<()> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let found = rt.block_on(plasys_mobile::scan_modules(args.timeout_s))?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&found)?);
        return Ok(());
    }
    if found.is_empty() {
        println!(
            "no PLASYS module found in {:.1} s (is it switched on and in range?)",
            args.timeout_s
        );
        return Ok(());
    }
    println!("{:<20} {:>9}  NAME", "ID", "RSSI dBm");
    for m in &found {
        let rssi = m.rssi_dbm.map_or_else(|| "-".to_owned(), |r| r.to_string());
        println!(
            "{:<20} {:>9}  {}",
            m.id,
            rssi,
            m.name.as_deref().unwrap_or("-")
        );
    }
    println!("\nrecord from one with: plasys record --device ID");
    Ok(())
}

/// Runs `plasys scan` (this build has no Bluetooth support).
#[cfg(not(feature = "ble"))]
pub fn run(_args: Args) -> anyhow::Result<()> {
    anyhow::bail!("this plasys was built without the `ble` feature: no Bluetooth scanning")
}
