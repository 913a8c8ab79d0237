//! `plasys eval`: measure accuracy on the simulator and the real datasets.

use std::path::PathBuf;

use anyhow::Context;

use indicatif::{ProgressBar, ProgressStyle};
use plasys_core::nav::{NavConfig, StanceKind};
use serde_json::json;

use crate::eval::real;

/// Arguments of `plasys eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print one JSON object (same numbers as the tables).
    #[arg(long)]
    pub json: bool,
    /// The datasets folder (default: ../shared/datasets from the current directory, else from
    /// the workspace root).
    #[arg(long)]
    pub datasets: Option<PathBuf>,
    /// Stance detector for the EKF runs.
    #[arg(long, default_value = "adaptive")]
    pub stance: StanceKind,
    /// Also run with heuristic drift reduction on.
    #[arg(long)]
    pub hdr: bool,
    /// Which parts: all, sim or real.
    #[arg(long, default_value = "all")]
    pub only: String,
    /// Navigation configuration to evaluate instead of the defaults: a JSON `NavConfig`
    /// (fields left out keep their defaults), e.g. `{"filter": {"zaru_gate_sigmas": 4}}`.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Only the EKF (no other methods, no smoother): quicker, for comparing configurations.
    #[arg(long)]
    pub ekf_only: bool,
    /// The learning layer's protocol instead (docs/learning.md): calibration walk, test walks
    /// with GPS outages, with and without the profile.
    #[arg(long)]
    pub learning: bool,
    /// Test walks of `--learning`.
    #[arg(long, default_value_t = 20)]
    pub walks: u64,
    /// Module seed of `--learning`.
    #[arg(long, default_value_t = 7)]
    pub module_seed: u64,
}

/// The datasets folder: the flag, else `../shared/datasets` from the current directory, else
/// from the workspace root.
pub fn datasets_dir(flag: Option<PathBuf>) -> PathBuf {
    if let Some(d) = flag {
        return d;
    }
    let cwd = PathBuf::from("../shared/datasets");
    if cwd.exists() {
        return cwd;
    }
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../shared/datasets"
    ))
}

fn bar(len: u64, quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} {msg}") {
        pb.set_style(style);
    }
    pb
}

/// Runs `plasys eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.learning {
        let quiet = args.json;
        let r = crate::eval::learning::evaluate(args.walks, args.module_seed, &|m| {
            if !quiet {
                eprintln!("{m}");
            }
        })?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&r)?);
        } else {
            crate::eval::learning::print(&r);
        }
        return Ok(());
    }
    let dir = datasets_dir(args.datasets.clone());
    let base = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("reading the configuration {}", p.display()))?;
            let c: NavConfig = serde_json::from_str(&text)
                .with_context(|| format!("parsing the configuration {}", p.display()))?;
            c.validate()
                .with_context(|| format!("checking the configuration {}", p.display()))?;
            c
        }
        None => NavConfig::default(),
    };
    let mut cfg = NavConfig {
        stance: args.stance,
        ..base
    };
    let mut report = serde_json::Map::new();
    let hidden = args.json;
    if args.only == "all" || args.only == "sim" {
        let sim = crate::eval::sim::evaluate(&cfg, hidden, args.ekf_only)?;
        if !args.json {
            crate::eval::sim::print(&sim);
        }
        report.insert("simulator".into(), serde_json::to_value(&sim)?);
    }
    if args.only == "all" || args.only == "real" {
        let mut configs = vec![
            ("ekf", cfg.clone()),
            (
                "ekf-smoothed",
                NavConfig {
                    method: plasys_core::nav::Method::EkfSmoothed,
                    ..cfg.clone()
                },
            ),
        ];
        if args.ekf_only {
            configs.truncate(1);
        }
        if args.hdr {
            cfg.filter.hdr = true;
            configs.push(("ekf+hdr", cfg.clone()));
        }
        let mut reals = serde_json::Map::new();
        for (label, c) in configs {
            let pb = bar(17, hidden);
            let r = real::evaluate(&dir, &c, |m| {
                pb.set_message(m.to_owned());
                pb.inc(1);
            })?;
            pb.finish_and_clear();
            if !args.json {
                print_real(label, &r);
            }
            reals.insert(label.into(), serde_json::to_value(&r)?);
        }
        report.insert("real".into(), serde_json::Value::Object(reals));
        report.insert("datasets".into(), json!(dir.display().to_string()));
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    Ok(())
}

fn print_real(label: &str, r: &real::RealResults) {
    println!("\n== Real recordings ({label}) ==");
    for m in &r.missing {
        println!("missing (skipped): {m}");
    }
    println!("x-io loops: closure error (truth: start = end)");
    println!("  walk        distance_m  strides  closure_m  %dist  %nominal");
    for x in &r.xio {
        println!(
            "  {:<10} {:>10.2} {:>8} {:>10.3} {:>6.2} {:>8.2}",
            x.name,
            x.distance_m,
            x.strides,
            x.closure_m,
            x.closure_pct_of_distance,
            x.closure_pct_of_nominal
        );
    }
    println!("MicroStrain footprint walks (truth: ruler-measured footprints)");
    println!("  exp fmt  truth_m   ours_m   err%  strides  mean_pos_err_m  max_m  hand");
    for f in &r.footprints {
        println!(
            "  {:>3} {:>3} {:>8.2} {:>8.2} {:>+6.2} {:>4}/{:<4} {:>10.2} {:>8.2} {:>+4}",
            f.exp_id,
            f.format,
            f.truth_distance_m,
            f.distance_m,
            f.distance_error_pct,
            f.strides,
            f.truth_strides,
            f.mean_stride_position_error_m,
            f.max_stride_position_error_m,
            f.handedness
        );
    }
    println!(
        "  format A: mean |distance error| {:.2}%, exact stride count {}/{}, mean footprint error {:.2} m",
        r.footprints_a_mean_abs_distance_error_pct,
        r.footprints_a_exact_strides,
        r.footprints_a_count,
        r.footprints_a_mean_position_error_m
    );
    println!(
        "gaitmap motion-capture walk (truth: heel-marker stride lengths between foot-flat phases)"
    );
    for m in &r.mocap {
        println!(
            "  {:<5} truth {:.2} m ({} foot-flat phases; heel path {:.2} m), ours {:.2} m, error {:+.2}%, strides {} ({} labelled straight strides), closure {:.2} m",
            m.foot, m.truth_distance_m, m.truth_stances, m.heel_path_m, m.distance_m, m.distance_error_pct, m.strides, m.labelled_strides, m.closure_m
        );
    }
}
