//! The `plasys` command-line tool: a thin UI over plasys-core, plasys-storage and the facade.

use clap::{Parser, Subcommand};

mod cmd_bench;
mod cmd_decode;
mod cmd_demo;
mod cmd_eval;
mod cmd_inspect;
mod cmd_record;
mod cmd_replay;
mod cmd_scan;
mod cmd_simulate;
mod cmd_trips;
mod import_args;

/// PLASYS: pedestrian inertial navigation from a foot-mounted shoe module.
#[derive(Parser, Debug)]
#[command(name = "plasys", version, about, long_about = None)]
struct Cli {
    /// Log filter (tracing env-filter syntax), e.g. `info` or `plasys_core=debug`.
    #[arg(long, global = true, default_value = "warn", env = "PLASYS_LOG")]
    log: String,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
#[allow(clippy::large_enum_variant)] // parsed once per run
enum Command {
    /// Run the main job on its embedded default: a simulated walk through the whole pipeline.
    Demo(cmd_demo::Args),
    /// Simulate a walk of the shoe module and write its recording and ground truth.
    Simulate(cmd_simulate::Args),
    /// Decode a raw frame file (frames.bin or a frame log) into a CSV of SI samples.
    Decode(cmd_decode::Args),
    /// Check a recording before trusting it: rate, duration, gaps, ranges, saturation, still periods.
    Inspect(cmd_inspect::Args),
    /// Navigate a recording and print the result.
    Replay(cmd_replay::Args),
    /// Measure accuracy on the simulator and the real datasets.
    Eval(cmd_eval::Args),
    /// Measure throughput.
    Bench(cmd_bench::Args),
    /// Review stored trips: list, show, export, plot, delete, reprocess.
    Trips(cmd_trips::Args),
    /// Scan for PLASYS shoe modules over Bluetooth LE.
    Scan(cmd_scan::Args),
    /// Record a live trip from a shoe module (or the simulated one) until Ctrl-C.
    Record(cmd_record::Args),
}

/// Restores the default SIGPIPE action, so that `plasys ... | head` ends quietly like any Unix
/// tool instead of failing on a closed stdout.
#[cfg(unix)]
#[allow(unsafe_code)]
fn default_sigpipe() {
    // SAFETY: called once at start-up before any thread exists; SIG_DFL is always valid.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn default_sigpipe() {}

/// Whether log lines get ANSI colours: only on a terminal, and never with `NO_COLOR` set
/// (<https://no-color.org>); a file or a pipe gets plain text.
fn log_colours() -> bool {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}

/// Parses the `--log` filter; a filter that does not parse is refused (never silently replaced).
fn log_filter(spec: &str) -> Result<tracing_subscriber::EnvFilter, String> {
    tracing_subscriber::EnvFilter::builder()
        .parse(spec)
        .map_err(|e| {
            format!(
                "invalid --log filter {spec:?}: {e} (examples: `warn`, `info`, \
                 `plasys_storage=debug,warn`)"
            )
        })
}

fn main() -> std::process::ExitCode {
    default_sigpipe();
    let cli = Cli::parse();
    let filter = match log_filter(&cli.log) {
        Ok(f) => f,
        Err(msg) => {
            eprintln!("error: {msg}");
            return std::process::ExitCode::from(2);
        }
    };
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(log_colours())
        .init();
    let result = match cli.command {
        Command::Demo(a) => cmd_demo::run(a),
        Command::Simulate(a) => cmd_simulate::run(a),
        Command::Decode(a) => cmd_decode::run(a),
        Command::Inspect(a) => cmd_inspect::run(a),
        Command::Replay(a) => cmd_replay::run(a),
        Command::Eval(a) => cmd_eval::run(a),
        Command::Bench(a) => cmd_bench::run(a),
        Command::Trips(a) => cmd_trips::run(a),
        Command::Scan(a) => cmd_scan::run(a),
        Command::Record(a) => cmd_record::run(a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::log_filter;

    #[test]
    fn log_filters_parse_and_nonsense_is_refused() {
        for ok in ["warn", "info", "plasys_storage=debug,warn", "off"] {
            assert!(log_filter(ok).is_ok(), "{ok}");
        }
        for bad in ["plasys=loud", "=debug", "warn,[", "info,x=y=z"] {
            let err = log_filter(bad).expect_err(bad);
            assert!(err.contains("invalid --log filter"), "{err}");
        }
    }
}
