//! Learned profiles in the database: `users.model_json` holds a
//! [`UserModel`](plasys_core::learn::UserModel) (a profile per shoe module); calibration walks
//! go to `calibration_walks`; what a track had applied goes to `tracks.learning_json`.
//!
//! A profile that cannot be read (not JSON, wrong shape, impossible numbers, a newer version)
//! is never a crash: it is copied into `profile_quarantine` with the reason, the user's model is
//! reset, and the load says so in [`LoadedModel::warning`] (also logged).

use crate::db::Database;
use crate::error::{Error, Result, StorageResult};
use crate::model::TrackId;
use plasys_core::learn::UserModel;
use rusqlite::{params, OptionalExtension};

/// The user whose profiles the CLI and the phone API use when none is named (one user per
/// database on a phone).
pub const DEFAULT_USER: &str = "default";

/// The name the phone API used for its one user before [`DEFAULT_USER`] was shared with the
/// CLI ([`Database::adopt_legacy_phone_user`] renames it).
pub const LEGACY_PHONE_USER: &str = "me";

/// A user's model as loaded.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadedModel {
    /// The user's id.
    pub user: i64,
    /// The profiles (empty when none, or after a corrupt one was reset).
    pub model: UserModel,
    /// Set when a corrupt profile was kept aside and reset.
    pub warning: Option<String>,
}

/// A profile kept aside.
#[derive(Clone, Debug, PartialEq)]
pub struct QuarantinedProfile {
    /// When, Unix time, s.
    pub saved_at: f64,
    /// Why it could not be read.
    pub reason: String,
    /// The text as it was.
    pub model_json: String,
}

impl Database {
    /// The id of the user with this name, if any.
    pub fn user_id(&mut self, name: &str) -> StorageResult<Option<i64>> {
        Ok(self.write(|tx| -> Result<Option<i64>> {
            Ok(tx
                .query_row("SELECT id FROM users WHERE name = ?1", [name], |r| r.get(0))
                .optional()?)
        })?)
    }

    /// Renames the phone API's old user ([`LEGACY_PHONE_USER`]) to [`DEFAULT_USER`] when there
    /// is no user of that name yet, so its profile and walks stay the phone's (idempotent).
    /// True when it renamed.
    pub fn adopt_legacy_phone_user(&mut self) -> StorageResult<bool> {
        Ok(self.write(|tx| -> Result<bool> {
            let n = tx.execute(
                "UPDATE users SET name = ?2 WHERE name = ?1
                 AND NOT EXISTS (SELECT 1 FROM users WHERE name = ?2)",
                params![LEGACY_PHONE_USER, DEFAULT_USER],
            )?;
            Ok(n > 0)
        })?)
    }

    /// The id of the user with this name, created if new.
    pub fn ensure_user(&mut self, name: &str, now_unix_s: f64) -> StorageResult<i64> {
        match self.user_id(name)? {
            Some(id) => Ok(id),
            None => self.add_user(name, None, now_unix_s),
        }
    }

    /// Loads the user's model; a corrupt one is quarantined and reset (see the module docs).
    pub fn load_user_model(&mut self, user: i64, now_unix_s: f64) -> StorageResult<LoadedModel> {
        Ok(self.write(|tx| -> Result<LoadedModel> {
            let row: Option<Option<String>> = tx
                .query_row("SELECT model_json FROM users WHERE id = ?1", [user], |r| {
                    r.get(0)
                })
                .optional()?;
            let Some(text) = row else {
                return Err(Error::NotFound {
                    what: "user",
                    id: user,
                });
            };
            let Some(text) = text else {
                return Ok(LoadedModel {
                    user,
                    model: UserModel::new(),
                    warning: None,
                });
            };
            match UserModel::from_json(&text) {
                Ok(model) => Ok(LoadedModel {
                    user,
                    model,
                    warning: None,
                }),
                Err(e) => {
                    let reason = e.to_string();
                    tx.execute(
                        "INSERT INTO profile_quarantine (user_ref, saved_at, model_json, reason)
                         VALUES (?1, ?2, ?3, ?4)",
                        params![user, now_unix_s, text, reason],
                    )?;
                    tx.execute("UPDATE users SET model_json = NULL WHERE id = ?1", [user])?;
                    let warning = format!(
                        "the stored profile could not be read ({reason}); it was kept aside in \
                         profile_quarantine and the profile reset"
                    );
                    tracing::warn!(user, "{warning}");
                    Ok(LoadedModel {
                        user,
                        model: UserModel::new(),
                        warning: Some(warning),
                    })
                }
            }
        })?)
    }

    /// Stores the user's model.
    pub fn save_user_model(&mut self, user: i64, model: &UserModel) -> StorageResult<()> {
        let json = model.to_json();
        Ok(self.write(|tx| -> Result<()> {
            let n = tx.execute(
                "UPDATE users SET model_json = ?2 WHERE id = ?1",
                params![user, json],
            )?;
            if n == 0 {
                return Err(Error::NotFound {
                    what: "user",
                    id: user,
                });
            }
            Ok(())
        })?)
    }

    /// Profiles kept aside for the user, oldest first.
    pub fn quarantined_profiles(&mut self, user: i64) -> StorageResult<Vec<QuarantinedProfile>> {
        Ok(self.write(|tx| -> Result<Vec<QuarantinedProfile>> {
            let mut stmt = tx.prepare(
                "SELECT saved_at, reason, model_json FROM profile_quarantine
                 WHERE user_ref = ?1 ORDER BY saved_at, id",
            )?;
            let rows = stmt
                .query_map([user], |r| {
                    Ok(QuarantinedProfile {
                        saved_at: r.get(0)?,
                        reason: r.get(1)?,
                        model_json: r.get(2)?,
                    })
                })?
                .collect::<rusqlite::Result<Vec<_>>>()?;
            Ok(rows)
        })?)
    }

    /// Records what the learning layer applied to a track (JSON).
    pub fn set_track_learning(
        &mut self,
        track: TrackId,
        learning: &serde_json::Value,
    ) -> StorageResult<()> {
        let json = serde_json::to_string(learning).map_err(Error::from)?;
        Ok(self.write(|tx| -> Result<()> {
            let n = tx.execute(
                "UPDATE tracks SET learning_json = ?2 WHERE id = ?1",
                params![track, json],
            )?;
            if n == 0 {
                return Err(Error::NotFound {
                    what: "track",
                    id: track,
                });
            }
            Ok(())
        })?)
    }

    /// What the learning layer applied to a track, if anything.
    pub fn track_learning(&mut self, track: TrackId) -> StorageResult<Option<serde_json::Value>> {
        Ok(self.write(|tx| -> Result<Option<serde_json::Value>> {
            let v: Option<Option<String>> = tx
                .query_row(
                    "SELECT learning_json FROM tracks WHERE id = ?1",
                    [track],
                    |r| r.get(0),
                )
                .optional()?;
            match v.flatten() {
                None => Ok(None),
                Some(s) => Ok(Some(serde_json::from_str(&s).map_err(|e| {
                    Error::BadStoredValue {
                        table: "tracks",
                        column: "learning_json",
                        row: track,
                        detail: e.to_string(),
                    }
                })?)),
            }
        })?)
    }
}

/// Navigates a stored trip again with `cfg`, then applies a learned profile through the
/// fusion (the smoother, with the trip's GPS fixes if it has any): the stored track is the
/// corrected one (positions from the start; east/north when GPS anchored it, else the INS
/// frame corrected for scale and drift), and what was applied goes to `tracks.learning_json`.
pub fn reprocess_with_profile(
    db: &mut Database,
    trip: crate::model::TripId,
    cfg: &plasys_core::nav::NavConfig,
    profile: &plasys_core::learn::Profile,
    user_name: &str,
    created_at_unix_s: f64,
) -> StorageResult<crate::reprocess::Reprocessed> {
    use plasys_core::learn::{fuse_trip, FusionConfig};
    let decoded = crate::reprocess::decode_trip(db, trip)?;
    let cfg = &cfg.clone().aligned_to(&decoded.device_info);
    let mut summary = plasys_core::nav::navigate(cfg, &decoded.samples)
        .map_err(|e| Error::Reprocess(e.to_string()))?;
    let gps = db.gps_fixes(trip)?;
    let priors = profile.priors();
    let fused = fuse_trip(
        &FusionConfig::default(),
        priors.clone(),
        &summary.track,
        &gps,
        true,
    )
    .map_err(|e| Error::Reprocess(e.to_string()))?;
    summary = plasys_core::learn::fused_summary(&summary, &fused);
    let track_id = db.add_track(trip, &summary, created_at_unix_s)?;
    let learning = serde_json::json!({
        "profile_applied": !profile.is_empty(),
        "user": user_name,
        "profile_walks": profile.walks,
        "priors": priors,
        "gate": fused.counts,
        "estimate": fused.estimate,
        "anchored": fused.frame.is_some(),
        "frame": if fused.frame.is_some() { "east_north_from_start" } else { "ins_corrected" },
    });
    db.set_track_learning(track_id, &learning)?;
    tracing::info!(trip, track_id, "trip reprocessed with the learned profile");
    Ok(crate::reprocess::Reprocessed {
        track_id,
        summary,
        samples: decoded.samples.len(),
        frames: decoded.frames,
        frame_errors: decoded.frame_errors,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use plasys_core::learn::Profile;

    #[test]
    fn profile_round_trip_and_corrupt_profile_is_kept_aside() {
        let dir = tempfile::tempdir().expect("test value");
        let mut db = Database::open(dir.path().join("p.db")).expect("test value");
        let u = db.ensure_user("ana", 1.0).expect("test value");
        assert_eq!(db.ensure_user("ana", 2.0).expect("test value"), u);
        let loaded = db.load_user_model(u, 3.0).expect("test value");
        assert!(loaded.model.profiles.is_empty() && loaded.warning.is_none());
        let mut m = UserModel::new();
        let mut p = Profile::new();
        p.walks = 2;
        m.profiles.insert("default".into(), p);
        db.save_user_model(u, &m).expect("test value");
        let back = db.load_user_model(u, 4.0).expect("test value").model;
        assert_eq!(back.profiles["default"].walks, 2);
        // Corrupt it behind the API's back.
        db.write(|tx| {
            tx.execute(
                "UPDATE users SET model_json = '{\"version\": 1, \"profiles\": 7' WHERE id = ?1",
                [u],
            )
        })
        .expect("test value");
        let l = db.load_user_model(u, 5.0).expect("test value");
        assert!(l
            .warning
            .as_deref()
            .is_some_and(|w| w.contains("kept aside")));
        assert!(l.model.profiles.is_empty());
        let q = db.quarantined_profiles(u).expect("test value");
        assert_eq!(q.len(), 1);
        assert!(q[0].model_json.contains("\"profiles\": 7"));
        // Reset: the next load is clean.
        let again = db.load_user_model(u, 6.0).expect("test value");
        assert!(again.warning.is_none());
    }

    #[test]
    fn the_phone_apis_old_user_and_bare_profile_become_the_default_users_default_profile() {
        let dir = tempfile::tempdir().expect("test value");
        let mut db = Database::open(dir.path().join("p.db")).expect("test value");
        // What the phone API stored before: user "me" with a bare profile.
        let me = db.ensure_user(LEGACY_PHONE_USER, 1.0).expect("test value");
        let mut p = Profile::new();
        p.walks = 2;
        db.write(|tx| {
            tx.execute(
                "UPDATE users SET model_json = ?2 WHERE id = ?1",
                params![me, p.to_json()],
            )
        })
        .expect("test value");
        assert!(db.adopt_legacy_phone_user().expect("test value"));
        assert!(
            !db.adopt_legacy_phone_user().expect("test value"),
            "idempotent"
        );
        assert_eq!(db.user_id(DEFAULT_USER).expect("test value"), Some(me));
        let l = db.load_user_model(me, 2.0).expect("test value");
        assert!(l.warning.is_none(), "{:?}", l.warning);
        assert_eq!(l.model.profiles[UserModel::DEFAULT_MODULE].walks, 2);
        // With a "default" user already there, nothing is renamed.
        let other = db.ensure_user(LEGACY_PHONE_USER, 3.0).expect("test value");
        assert!(!db.adopt_legacy_phone_user().expect("test value"));
        assert_ne!(db.user_id(LEGACY_PHONE_USER).expect("test value"), None);
        assert_ne!(other, me);
    }
}
