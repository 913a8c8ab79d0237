//! `plasys profile show|reset`: the learned profile of a user.

use plasys_core::learn::{Profile, ProfileSource};

use crate::learn_args::ProfileArgs;

/// Arguments of `plasys profile`.
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub command: Command,
}

/// What to do.
#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Print the profile: every value with its sigma, walks and metres.
    Show {
        #[command(flatten)]
        profile: ProfileArgs,
        /// Print JSON (the stored format).
        #[arg(long)]
        json: bool,
    },
    /// Forget everything learned (the calibration walks stay recorded).
    Reset {
        #[command(flatten)]
        profile: ProfileArgs,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

/// Runs `plasys profile`.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args.command {
        Command::Show { profile, json } => {
            let op = profile.open(false)?;
            let p = op.profile();
            let source = op.source();
            if json {
                let v = serde_json::json!({
                    "user": op.user_name,
                    "module": op.module,
                    "source": source,
                    "profile": p,
                    "modules": op.loaded.model.profiles.keys().collect::<Vec<_>>(),
                    "warning": op.loaded.warning,
                });
                println!("{}", serde_json::to_string_pretty(&v)?);
            } else {
                print_profile(&op.user_name, &op.module, source, &p);
            }
        }
        Command::Reset { profile, json } => {
            let mut op = profile.open(false)?;
            op.save(Profile::new())?;
            if json {
                println!(
                    "{}",
                    serde_json::json!({"user": op.user_name, "module": op.module, "reset": true})
                );
            } else {
                println!(
                    "profile of {} with module {} reset",
                    op.user_name, op.module
                );
            }
        }
    }
    Ok(())
}

fn print_profile(user: &str, module: &str, source: ProfileSource, p: &Profile) {
    println!(
        "profile of {user} with module {module}{}: {} walks, {:.0} m taught, {} walks refused",
        if source == ProfileSource::Default {
            " (its own is not learned yet: the user's earlier profile, \"default\")"
        } else {
            ""
        },
        p.walks,
        p.metres,
        p.walks_refused
    );
    if p.is_empty() {
        println!("  nothing learned yet (plasys calibrate)");
        return;
    }
    for (b, v) in &p.scale_by_band {
        println!(
            "  distance scale ({:<6}) {:+.3} % +- {:.3} %  [{} walks, {:.0} m]",
            b.as_str(),
            100.0 * v.value,
            100.0 * v.sigma,
            v.walks,
            v.metres
        );
    }
    let d = &p.drift_rad_s;
    println!(
        "  heading drift           {:+.2} +- {:.2} deg/h  [{} walks, {:.0} m]",
        d.value.to_degrees() * 3600.0,
        d.sigma.to_degrees() * 3600.0,
        d.walks,
        d.metres
    );
    let t = &p.turn_gain;
    println!(
        "  turn gain               {:+.4} +- {:.4} rad/rad  [{} walks, {:.0} m]",
        t.value, t.sigma, t.walks, t.metres
    );
    let s = &p.step_model;
    println!(
        "  step length             {:.3} (+- {:.3}) + {:.3} (+- {:.3}) x cadence m  [{} walks, {:.0} m]",
        s.a_m, s.sigma_a_m, s.b_m_s, s.sigma_b_m_s, s.walks, s.metres
    );
    println!("  forgetting per walk     {:.2}", p.forgetting);
}
