//! Shared by the commands that use the learning layer: the GPS file, the stored profile.

use std::path::{Path, PathBuf};

use anyhow::Context;
use plasys_core::learn::{gps_csv, FusionResult, Profile, ProfileSource, UserModel};
use plasys_core::GpsFix;
use plasys_storage::profile::LoadedModel;
use plasys_storage::Database;
use serde_json::json;

/// Reads a GPS file and checks that its times overlap `[start_s, end_s]`.
pub fn load_gps(path: &Path, start_s: f64, end_s: f64) -> anyhow::Result<Vec<GpsFix>> {
    let file = std::fs::File::open(path)
        .with_context(|| format!("cannot open GPS file {}", path.display()))?;
    let fixes = gps_csv::read_gps_csv(std::io::BufReader::new(file))
        .with_context(|| format!("reading GPS file {}", path.display()))?;
    gps_csv::check_overlap(&fixes, start_s, end_s)
        .with_context(|| format!("GPS file {}", path.display()))?;
    Ok(fixes)
}

/// Which stored profile: database and user.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ProfileArgs {
    /// Trip database (default: the platform's data directory).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// User whose profile is used (default: "default", the phone's user too).
    #[arg(long)]
    pub user: Option<String>,
    /// The shoe module whose profile is used: its device id, 16 hex digits (default: the
    /// recording's or the simulated module's when known, else the paired module, else
    /// "default", the profile of recordings whose module is not known).
    #[arg(long)]
    pub module: Option<String>,
}

/// Unix time now, s (the CLI is the clock; core never is).
pub fn now_unix_s() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// An opened profile: the database, the user, the model.
pub struct OpenProfile {
    /// The database.
    pub db: Database,
    /// The model as loaded (with the user id and a warning if it was reset).
    pub loaded: LoadedModel,
    /// The user's name.
    pub user_name: String,
    /// The module whose profile this is (16 hex digits, or "default").
    pub module: String,
}

impl OpenProfile {
    /// The module's profile: its own, or the user's profile from before profiles were kept
    /// per module (which it starts from), or an empty one.
    pub fn profile(&self) -> Profile {
        self.loaded.model.profile_for(&self.module).0
    }

    /// Where [`Self::profile`] came from.
    pub fn source(&self) -> ProfileSource {
        self.loaded.model.profile_for(&self.module).1
    }

    /// Replaces the module's profile and stores the model (other modules' are kept).
    pub fn save(&mut self, p: Profile) -> anyhow::Result<()> {
        self.loaded.model.set_profile(&self.module, p);
        self.db
            .save_user_model(self.loaded.user, &self.loaded.model)
            .context("storing the profile")
    }
}

/// A module id as typed: 16 hex digits (any case) or "default".
pub fn parse_module(m: &str) -> anyhow::Result<String> {
    let m = m.trim().to_ascii_lowercase();
    if m == UserModel::DEFAULT_MODULE || (m.len() == 16 && m.chars().all(|c| c.is_ascii_hexdigit()))
    {
        Ok(m)
    } else {
        anyhow::bail!(
            "--module takes a module's device id, 16 hex digits (or \"default\"), got {m:?}"
        )
    }
}

impl ProfileArgs {
    /// True when a database, user or module was named.
    pub fn given(&self) -> bool {
        self.db.is_some() || self.user.is_some() || self.module.is_some()
    }

    /// Opens the database and the user's model; `create`: add the user if new (else an
    /// unknown user is an error). A corrupt profile is reset with a warning on stderr. The
    /// module: `--module`, else the paired one, else "default".
    pub fn open(&self, create: bool) -> anyhow::Result<OpenProfile> {
        self.open_for(create, None)
    }

    /// As [`Self::open`], with the module of the data at hand (`known`: a recording's or the
    /// simulated module's device id), used when `--module` is not given.
    pub fn open_for(&self, create: bool, known: Option<String>) -> anyhow::Result<OpenProfile> {
        let path = match &self.db {
            Some(p) => p.clone(),
            None => crate::cmd_trips::default_db_path()?,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let mut db = Database::open(&path)
            .with_context(|| format!("opening trip database {}", path.display()))?;
        let name = self
            .user
            .clone()
            .unwrap_or_else(|| plasys_storage::profile::DEFAULT_USER.to_owned());
        let module = match (&self.module, known) {
            (Some(m), _) => parse_module(m)?,
            (None, Some(k)) => k,
            (None, None) => db
                .devices()?
                .into_iter()
                .next()
                .map_or_else(|| UserModel::DEFAULT_MODULE.to_owned(), |d| d.device_id),
        };
        let user = if create {
            db.ensure_user(&name, now_unix_s())?
        } else {
            db.user_id(&name)?.with_context(|| {
                format!("no user {name:?} in {} (calibrate first)", path.display())
            })?
        };
        let loaded = db.load_user_model(user, now_unix_s())?;
        if let Some(w) = &loaded.warning {
            eprintln!("warning: {w}");
        }
        Ok(OpenProfile {
            db,
            loaded,
            user_name: name,
            module,
        })
    }
}

/// The `fused` object of `replay --gps` (see the README's CLI contract).
pub fn fused_json(r: &FusionResult) -> serde_json::Value {
    let pts: Vec<serde_json::Value> = r
        .points
        .iter()
        .filter_map(|p| {
            p.geo
                .map(|g| json!([p.t_s, g.lat_deg, g.lon_deg, p.sigma_m]))
        })
        .collect();
    let first = r.points.iter().find_map(|p| p.geo);
    let last = r.points.iter().rev().find_map(|p| p.geo);
    json!({
        "origin_lat_lon": first.map(|g| [g.lat_deg, g.lon_deg]),
        "final_lat_lon": last.map(|g| [g.lat_deg, g.lon_deg]),
        "strides_lat_lon": pts,
        "gps_used": r.counts.accepted,
        "gps_rejected": r.counts.rejected(),
        "gate": r.counts,
        "profile_applied": r.profile_applied,
        "anchored": r.frame.is_some(),
        "estimate": r.estimate,
        "gps_distance_m": r.gps_distance_m,
        "distance_m": r.distance_m,
    })
}
