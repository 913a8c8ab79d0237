//! `plasys eval`: measure accuracy on the simulator and the real datasets. The evaluation is
//! the `plasys-eval` library; this file parses the arguments and prints the tables.

use std::path::PathBuf;

use anyhow::Context;

use indicatif::{ProgressBar, ProgressStyle};
use plasys_core::nav::{NavConfig, StanceKind};
use plasys_eval::sim::{SimResults, GAITS};
use plasys_eval::{real, EvalOptions, Parts};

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
    #[arg(long, default_value = "all", value_parser = parse_parts)]
    pub only: Parts,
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
    /// The heading experiment instead (docs/navigation-log.md): yaw error growth on 5 km
    /// simulated loops with the gyroscope's errors switched on one at a time, for the
    /// configuration given (`--config`).
    #[arg(long)]
    pub heading: bool,
    /// Loops of `--heading` (1-4).
    #[arg(long, default_value_t = 4)]
    pub heading_walks: usize,
}

fn parse_parts(s: &str) -> Result<Parts, String> {
    match s {
        "all" => Ok(Parts::All),
        "sim" => Ok(Parts::Sim),
        "real" => Ok(Parts::Real),
        _ => Err(format!("expected all, sim or real, got {s:?}")),
    }
}

/// The datasets folder: the flag, else `../shared/datasets` from the current directory, else
/// from the workspace root.
pub fn datasets_dir(flag: Option<PathBuf>) -> PathBuf {
    plasys_eval::datasets_dir(flag)
}

/// Runs `plasys eval`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.learning {
        let quiet = args.json;
        let r = plasys_eval::learning::evaluate(args.walks, args.module_seed, &|m| {
            if !quiet {
                eprintln!("{m}");
            }
        })?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&r)?);
        } else {
            plasys_eval::learning::print(&r);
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
    let cfg = NavConfig {
        stance: args.stance,
        ..base
    };
    if args.heading {
        let quiet = args.json;
        let r = plasys_eval::heading::evaluate(&cfg, args.heading_walks, |m| {
            if !quiet {
                eprintln!("{m}");
            }
        })?;
        if args.json {
            println!("{}", serde_json::to_string_pretty(&r)?);
        } else {
            plasys_eval::heading::print(&r);
        }
        return Ok(());
    }
    let opts = EvalOptions {
        parts: args.only,
        ekf_only: args.ekf_only,
        hdr: args.hdr,
    };
    let pb = if args.json {
        ProgressBar::hidden()
    } else {
        let pb = ProgressBar::new(0);
        if let Ok(style) = ProgressStyle::with_template("{bar:30} {pos}/{len} {prefix} {msg}") {
            pb.set_style(style);
        }
        pb
    };
    let mut part = String::new();
    let report = plasys_eval::evaluate(&dir, &cfg, &opts, |p| {
        if p.part != part {
            part = p.part.to_owned();
            pb.reset();
            pb.set_length(p.total);
            pb.set_prefix(part.clone());
        }
        pb.set_message(p.item.to_owned());
        pb.inc(1);
    })?;
    pb.finish_and_clear();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    if let Some(sim) = &report.simulator {
        print_sim(sim);
    }
    for label in &report.real_order {
        if let Some(r) = report.real.get(label) {
            print_real(label, r);
        }
    }
    Ok(())
}

/// Prints the tables.
fn print_sim(r: &SimResults) {
    println!("== Simulator: the thesis's protocol (20 straight 10 m walks per gait) ==");
    println!("  mean |distance error| %, exact stride counts in brackets; thesis Table 15 beside");
    println!(
        "  {:<22} {:>14} {:>14} {:>14} {:>10}",
        "method", "slow", "normal", "fast", "thesis"
    );
    let mut names: Vec<&str> = Vec::new();
    for c in &r.protocol {
        if !names.contains(&c.method.as_str()) {
            names.push(c.method.as_str());
        }
    }
    for name in names {
        let mut line = format!("  {name:<22}");
        let mut thesis = None;
        for g in GAITS {
            if let Some(c) = r
                .protocol
                .iter()
                .find(|c| c.method == name && c.gait == g.to_string())
            {
                line += &format!(
                    " {:>7.2} ({:>2}/{:<2})",
                    c.mean_abs_distance_error_pct, c.exact_strides, c.walks
                );
                thesis = c.thesis_pct;
            }
        }
        line += &match thesis {
            Some(t) => format!(" {t:>9.3}%"),
            None => "         -".into(),
        };
        println!("{line}");
    }
    println!("  (thesis per gait for ZUPT+AUPT: 13.7 slow, 8.1 normal, 5.9 fast; best 8.172% with force-sensor stance)");
    print_force(r);
    print_activity(r);
    println!("== Simulator: longer walks ==");
    println!("  scenario  gait    method              truth_m  ours_m   err%   end_err%  strides");
    for w in &r.long_walks {
        println!(
            "  {:<9} {:<7} {:<18} {:>8.2} {:>7.2} {:>+6.2} {:>9.2} {:>+8}",
            w.scenario,
            w.gait,
            w.method,
            w.truth_distance_m,
            w.distance_m,
            w.distance_error_pct,
            w.end_error_pct_of_distance,
            w.stride_count_error
        );
    }
    print_low_pass(r);
}

fn print_low_pass(r: &SimResults) {
    if r.low_pass.is_empty() {
        return;
    }
    println!("== Simulator: the sensor low-pass family (ekf; the tables above use the default, thesis) ==");
    println!("  protocol mean |distance error| % (exact strides); longer walks: distance err % / end err %");
    for row in &r.low_pass {
        let mut line = format!("  {:<8} {:>4.0} Hz", row.low_pass, row.rate_hz);
        for c in &row.protocol {
            line += &format!(
                " {:>5.2} ({:>2}/{:<2})",
                c.mean_abs_distance_error_pct, c.exact_strides, c.walks
            );
        }
        line += " |";
        for w in &row.long_walks {
            line += &format!(
                " {} {}: {:+.2}/{:.2} ({:+})",
                w.scenario,
                w.gait,
                w.distance_error_pct,
                w.end_error_pct_of_distance,
                w.stride_count_error
            );
        }
        println!("{line}");
    }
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

fn print_force(r: &SimResults) {
    if r.force_sensors.is_empty() {
        return;
    }
    println!(
        "== Simulator: force-sensor family ({} straight 10 m walks per gait and model) ==",
        plasys_eval::sim::FORCE_WALKS_PER_GAIT
    );
    println!("  mean |distance error| % (exact strides), with force sensors | without");
    println!(
        "  {:<26} {:<9} {:>25} {:>25} {:>25}",
        "model", "detector", "slow", "normal", "fast"
    );
    let mut keys: Vec<(&str, &str)> = Vec::new();
    for c in &r.force_sensors {
        let k = (c.model.as_str(), c.detector.as_str());
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for (model, det) in keys {
        let mut line = format!("  {model:<26} {det:<9}");
        for g in GAITS {
            let g = g.to_string();
            let cell = |with: bool| {
                r.force_sensors.iter().find(|c| {
                    c.model == model
                        && c.detector == det
                        && c.gait == g
                        && c.with_force_sensors == with
                })
            };
            if let (Some(a), Some(b)) = (cell(true), cell(false)) {
                line += &format!(
                    " {:>5.2} ({}/{}) | {:>5.2} ({}/{})",
                    a.mean_abs_distance_error_pct,
                    a.exact_strides,
                    a.walks,
                    b.mean_abs_distance_error_pct,
                    b.exact_strides,
                    b.walks
                );
            }
        }
        println!("{line}");
    }
}

fn print_activity(r: &SimResults) {
    let a = &r.activity;
    if a.walks == 0 {
        return;
    }
    println!(
        "== Simulator: activity per stride (ekf; {} walks, {} skipped for a stride count off the truth) ==",
        a.walks, a.skipped_walks
    );
    println!(
        "  {} of {} strides right: {:.1} %  (rows: truth, columns: ours)",
        a.correct, a.strides, a.accuracy_pct
    );
    let mut head = format!("  {:<12}", "");
    for l in &a.labels {
        head += &format!(" {l:>11}");
    }
    println!("{head}");
    for (l, row) in a.labels.iter().zip(&a.confusion) {
        if row.iter().all(|v| *v == 0) {
            continue;
        }
        let mut line = format!("  {l:<12}");
        for v in row {
            line += &format!(" {v:>11}");
        }
        println!("{line}");
    }
}
