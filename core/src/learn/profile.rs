//! What a user and shoe module teach across trips: a versioned JSON profile.
//!
//! Every value carries its 1-sigma, the walks and metres behind it. A walk's estimate `(v,
//! sigma_w)` updates a value `(p, sigma_p)` recursively with forgetting (shoes and gait change):
//! `var = sigma_p^2 / lambda`, `K = var / (var + sigma_w^2)`, `p += K (v - p)`,
//! `sigma_p^2 = (1 - K) var`, with `lambda` = [`Profile::forgetting`] and a floor
//! ([`LearnedValue::update`]). The heading's drift and turn gain are partly each walk's own, so
//! a walk teaches them with that part added to its noise and the profile starts them from half
//! the default prior ([`LearnedValue::update_shared`]): one walk's value is shrunk, several
//! walks that agree are believed. Only walks with enough good GPS teach ([`Profile::learn`]).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::fusion::{Estimate, FusionResult, Priors, StepSample};

/// The profile format this build writes.
pub const PROFILE_VERSION: u32 = 1;
/// Good-GPS metres a walk needs to teach.
pub const MIN_TEACHING_DISTANCE_M: f64 = 150.0;

/// The heading's drift of a walk is partly the module's (the part of the bias its still period
/// does not take out) and partly the walk's own (the turn-on bias, the bias random walk). How
/// much is which is not known before several walks agree, so the default prior's variance (a
/// trip without a profile) is split evenly: the module's part starts with half of it and each
/// walk's own part is the other half. Returns (the module's prior, the walk's own 1-sigma).
/// Measured 18 Dec evening: a one-walk profile's drift +5.4 +- 8.8 deg/h taken whole made a
/// 5 km loop 2.70 % instead of 0.70 % without a profile (docs/learning.md). The turn gain has
/// its own split ([`TURN_GAIN_WALK_SIGMA`]).
fn drift_prior_split(default: Estimate) -> (Estimate, f64) {
    prior_split(default, default.sigma * std::f64::consts::FRAC_1_SQRT_2)
}

/// The walk's own part of the turn gain, 1-sigma (heading error per radian turned). The turn
/// gain is the gyroscope's scale about the vertical as the navigator sees it: the module's
/// scale factors and misalignment weighted by how the module sits, a property of the part
/// that a walk changes only through the mounting. Measured 24 Dec on the simulator (the
/// navigator's heading against the truth's over 1000 m outdoor walks, seeds 1-4): module 7's
/// INS turns -0.53 / -0.73 / -0.62 / -0.41 % short (spread 0.14 %), ideal sensors -0.18 /
/// -0.20 / -0.14 / -0.26 %. Twice the spread, for the remounting a real shoe sees (over
/// 3000 m walks the same fit spreads 0.2-0.5 %, the bias random walk's wander leaking into it;
/// docs/learning.md). The protocol's outages are flat from 0.0015 to 0.006.
pub const TURN_GAIN_WALK_SIGMA: f64 = 0.003;

/// Splits a default prior into the module's part (the rest of the variance) and the walk's own
/// part (`walk_sigma`, at most the whole).
fn prior_split(default: Estimate, walk_sigma: f64) -> (Estimate, f64) {
    let walk = walk_sigma.min(default.sigma);
    (
        Estimate {
            value: default.value,
            sigma: (default.sigma.powi(2) - walk.powi(2)).max(0.0).sqrt(),
        },
        walk,
    )
}

/// The turn gain's split: the module's part and the walk's own [`TURN_GAIN_WALK_SIGMA`].
fn turn_gain_prior_split(default: Estimate) -> (Estimate, f64) {
    prior_split(default, TURN_GAIN_WALK_SIGMA)
}

/// What a profile that knows the module perfectly would still leave open for each walk:
/// the walk's own 1-sigma of the heading drift (rad/s) and of the turn gain.
pub fn walk_own_sigmas() -> (f64, f64) {
    let d = Priors::default();
    (
        drift_prior_split(d.drift_rad_s).1,
        turn_gain_prior_split(d.turn_gain).1,
    )
}

/// Cadence bands (body steps per second) with their own distance scale.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum CadenceBand {
    /// Below 1.65 steps/s.
    Slow,
    /// 1.65-1.95 steps/s.
    Normal,
    /// 1.95-2.4 steps/s.
    Fast,
    /// Above 2.4 steps/s (running).
    Run,
}

impl CadenceBand {
    /// All bands, slowest first.
    pub const ALL: [CadenceBand; 4] = [
        CadenceBand::Slow,
        CadenceBand::Normal,
        CadenceBand::Fast,
        CadenceBand::Run,
    ];

    /// The band of a cadence, body steps/s.
    pub fn of(cadence_steps_per_s: f64) -> CadenceBand {
        match cadence_steps_per_s {
            c if c < 1.65 => CadenceBand::Slow,
            c if c < 1.95 => CadenceBand::Normal,
            c if c < 2.4 => CadenceBand::Fast,
            _ => CadenceBand::Run,
        }
    }

    /// Position in [`CadenceBand::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// Lowercase name.
    pub fn as_str(self) -> &'static str {
        match self {
            CadenceBand::Slow => "slow",
            CadenceBand::Normal => "normal",
            CadenceBand::Fast => "fast",
            CadenceBand::Run => "run",
        }
    }
}

/// One learned value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LearnedValue {
    /// The value.
    pub value: f64,
    /// 1-sigma.
    pub sigma: f64,
    /// Walks behind it.
    pub walks: u32,
    /// Metres (with good GPS, or measured) behind it.
    pub metres: f64,
}

impl LearnedValue {
    /// Nothing learned yet: `value` with the default `sigma`.
    pub fn unknown(value: f64, sigma: f64) -> Self {
        Self {
            value,
            sigma,
            walks: 0,
            metres: 0.0,
        }
    }

    /// Folds in one walk's estimate (see the module docs). `floor`: the smallest sigma kept.
    pub fn update(&mut self, walk: Estimate, metres: f64, forgetting: f64, floor: f64) {
        if !(walk.value.is_finite() && walk.sigma.is_finite() && walk.sigma > 0.0) {
            return;
        }
        let sw2 = walk.sigma.max(floor).powi(2);
        if self.walks == 0 {
            self.value = walk.value;
            self.sigma = sw2.sqrt();
        } else {
            let var = self.sigma.powi(2) / forgetting;
            let k = var / (var + sw2);
            self.value += k * (walk.value - self.value);
            self.sigma = ((1.0 - k) * var).sqrt().max(floor);
        }
        self.walks += 1;
        self.metres += metres;
    }

    /// Folds in one walk's estimate of a value that is only partly the module's: a walk's value
    /// is the module's plus a part of its own, `walk_sigma` (1-sigma), that the next walk will not
    /// share. The module's part starts at `prior` (its value and 1-sigma) and each walk teaches it
    /// with noise `sigma_w^2 + walk_sigma^2`, so a single walk's estimate is shrunk towards the
    /// prior instead of being taken whole. `floor`: the smallest sigma kept.
    pub fn update_shared(
        &mut self,
        walk: Estimate,
        metres: f64,
        forgetting: f64,
        floor: f64,
        prior: Estimate,
        walk_sigma: f64,
    ) {
        if !(walk.value.is_finite() && walk.sigma.is_finite() && walk.sigma > 0.0) {
            return;
        }
        let (value, var) = if self.walks == 0 {
            (prior.value, prior.sigma.powi(2))
        } else {
            (self.value, self.sigma.powi(2) / forgetting)
        };
        let noise = walk.sigma.max(floor).powi(2) + walk_sigma.powi(2);
        let k = var / (var + noise);
        self.value = value + k * (walk.value - value);
        self.sigma = ((1.0 - k) * var).sqrt().max(floor);
        self.walks += 1;
        self.metres += metres;
    }

    /// As a prior for a walk of a value learnt with [`LearnedValue::update_shared`]: the
    /// module's part widened by one walk of forgetting, plus the walk's own part.
    pub fn as_walk_prior(&self, forgetting: f64, walk_sigma: f64) -> Estimate {
        let e = self.as_prior(forgetting);
        Estimate {
            value: e.value,
            sigma: e.sigma.hypot(walk_sigma),
        }
    }

    /// As a prior for the filter: the value, its sigma widened by one walk of forgetting.
    pub fn as_prior(&self, forgetting: f64) -> Estimate {
        Estimate {
            value: self.value,
            sigma: self.sigma / forgetting.sqrt(),
        }
    }
}

/// Step length = `a + b x cadence` (body steps/s), fitted by recursive least squares with
/// forgetting in information form (`info` = inverse covariance of (a, b), `info_vec` = info x
/// (a, b)), starting from a weak prior.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepModel {
    /// Intercept, m.
    pub a_m: f64,
    /// Slope, m per (step/s).
    pub b_m_s: f64,
    /// 1-sigma of a, m.
    pub sigma_a_m: f64,
    /// 1-sigma of b.
    pub sigma_b_m_s: f64,
    /// Information matrix of (a, b), row-major.
    pub info: [[f64; 2]; 2],
    /// Information vector.
    pub info_vec: [f64; 2],
    /// Walks behind it.
    pub walks: u32,
    /// Metres behind it.
    pub metres: f64,
}

impl Default for StepModel {
    fn default() -> Self {
        // Prior: a = -0.1 +- 0.3 m, b = 0.45 +- 0.15 (step length ~ 0.41 H x cadence-ish for
        // a 1.75 m walker); weak enough for one walk to move it.
        let (a, sa, b, sb) = (-0.1, 0.3, 0.45, 0.15);
        let info = [[1.0 / (sa * sa), 0.0], [0.0, 1.0 / (sb * sb)]];
        let mut m = Self {
            a_m: a,
            b_m_s: b,
            sigma_a_m: sa,
            sigma_b_m_s: sb,
            info,
            info_vec: [a * info[0][0], b * info[1][1]],
            walks: 0,
            metres: 0.0,
        };
        m.solve();
        m
    }
}

impl StepModel {
    fn solve(&mut self) {
        let [[a, b], [c, d]] = self.info;
        let det = a * d - b * c;
        if det.abs() < 1e-18 || !det.is_finite() {
            return;
        }
        let inv = [[d / det, -b / det], [-c / det, a / det]];
        self.a_m = inv[0][0] * self.info_vec[0] + inv[0][1] * self.info_vec[1];
        self.b_m_s = inv[1][0] * self.info_vec[0] + inv[1][1] * self.info_vec[1];
        self.sigma_a_m = inv[0][0].max(0.0).sqrt();
        self.sigma_b_m_s = inv[1][1].max(0.0).sqrt();
    }

    /// Folds in one walk's steps: one point per cadence band (the band's mean cadence and mean
    /// step length, at least 20 steps), worth 20 independent steps of 3 cm (its steps are
    /// strongly correlated through the scale, so one walk cannot freeze the model). Single
    /// strides are not fitted one by one: within a walk the walker's speed is nearly constant,
    /// so a stride that lasts longer is longer (length = speed / cadence), and that timing
    /// jitter, not the way step length follows cadence from pace to pace, would set the slope
    /// (one normal-pace walk gave b = 0.31 and +8 to +12 % at slow pace). A walk at one pace
    /// thus moves `a + b c` at its cadence and leaves the slope to the prior; walks at other
    /// paces (other bands, or other means) learn it.
    pub fn update(&mut self, samples: &[StepSample], metres: f64, forgetting: f64) {
        const MIN_STEPS: usize = 20;
        let good: Vec<&StepSample> = samples
            .iter()
            .filter(|s| {
                s.cadence_steps_per_s.is_finite()
                    && s.step_length_m.is_finite()
                    && (0.5..4.0).contains(&s.cadence_steps_per_s)
                    && (0.1..2.0).contains(&s.step_length_m)
            })
            .collect();
        let mut bands = [(0usize, 0.0f64, 0.0f64); 4];
        for s in &good {
            let b = &mut bands[CadenceBand::of(s.cadence_steps_per_s).index()];
            b.0 += 1;
            b.1 += s.cadence_steps_per_s;
            b.2 += s.step_length_m;
        }
        let points: Vec<(f64, f64, usize)> = bands
            .iter()
            .filter(|b| b.0 >= MIN_STEPS)
            .map(|b| (b.1 / b.0 as f64, b.2 / b.0 as f64, b.0))
            .collect();
        if points.is_empty() {
            return;
        }
        let total: usize = points.iter().map(|p| p.2).sum();
        for row in &mut self.info {
            for v in row {
                *v *= forgetting;
            }
        }
        for v in &mut self.info_vec {
            *v *= forgetting;
        }
        for (c, len, n) in points {
            // The walk's 20 steps' worth shared among its bands by their steps.
            let w = MIN_STEPS as f64 * n as f64 / total as f64 / 0.03f64.powi(2);
            self.info[0][0] += w;
            self.info[0][1] += w * c;
            self.info[1][0] += w * c;
            self.info[1][1] += w * c * c;
            self.info_vec[0] += w * len;
            self.info_vec[1] += w * c * len;
        }
        self.walks += 1;
        self.metres += metres;
        self.solve();
    }

    /// Step length at a cadence, m.
    pub fn step_length_m(&self, cadence_steps_per_s: f64) -> f64 {
        (self.a_m + self.b_m_s * cadence_steps_per_s).max(0.0)
    }
}

/// A learned profile of one user with one shoe module.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Format version ([`PROFILE_VERSION`]).
    pub version: u32,
    /// Distance scale correction per cadence band (true = (1 + s) x INS).
    pub scale_by_band: BTreeMap<CadenceBand, LearnedValue>,
    /// Heading drift rate, rad/s.
    pub drift_rad_s: LearnedValue,
    /// Heading error per radian turned.
    pub turn_gain: LearnedValue,
    /// Step-length model for the `steps-*` methods and for bridging link gaps.
    pub step_model: StepModel,
    /// Forgetting factor per walk (0 < lambda <= 1; 1 = never forget).
    pub forgetting: f64,
    /// Walks that taught it.
    pub walks: u32,
    /// Metres that taught it.
    pub metres: f64,
    /// GPS-aided walks that were offered but did not teach (not enough good GPS).
    pub walks_refused: u32,
}

impl Default for Profile {
    fn default() -> Self {
        Self::new()
    }
}

/// Why a profile could not be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProfileError {
    /// Not JSON, or not a profile.
    #[error("profile is not valid: {reason}")]
    Corrupt {
        /// The parser's complaint.
        reason: String,
    },
    /// Written by a newer build.
    #[error("profile version {got} is newer than this build's {expected}")]
    Version {
        /// Version found.
        got: u32,
        /// [`PROFILE_VERSION`].
        expected: u32,
    },
}

/// What [`Profile::learn`] did with a walk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "outcome")]
pub enum LearnOutcome {
    /// The walk taught the profile.
    Learned,
    /// Not enough good GPS.
    NotEnoughGps {
        /// Good-GPS metres in the walk.
        gps_distance_m: f64,
        /// Needed.
        needed_m: f64,
    },
}

impl Profile {
    /// A profile that knows nothing (the filter's default priors).
    pub fn new() -> Self {
        let p = Priors::default();
        Self {
            version: PROFILE_VERSION,
            scale_by_band: BTreeMap::new(),
            drift_rad_s: LearnedValue::unknown(0.0, p.drift_rad_s.sigma),
            turn_gain: LearnedValue::unknown(0.0, p.turn_gain.sigma),
            step_model: StepModel::default(),
            forgetting: 0.85,
            walks: 0,
            metres: 0.0,
            walks_refused: 0,
        }
    }

    /// True when nothing was learned yet.
    pub fn is_empty(&self) -> bool {
        self.walks == 0
    }

    /// The filter's priors from this profile. A band never walked takes the nearest learned
    /// band's scale with 1 % more sigma (gaits differ), or the default.
    pub fn priors(&self) -> Priors {
        let mut p = Priors::default();
        if self.is_empty() {
            return p;
        }
        for band in CadenceBand::ALL {
            let own = self.scale_by_band.get(&band);
            let est = match own {
                Some(v) if v.walks > 0 => Some(v.as_prior(self.forgetting)),
                _ => self
                    .scale_by_band
                    .iter()
                    .filter(|(_, v)| v.walks > 0)
                    .min_by_key(|(b, _)| (b.index() as i32 - band.index() as i32).abs())
                    .map(|(_, v)| {
                        let e = v.as_prior(self.forgetting);
                        Estimate {
                            value: e.value,
                            sigma: (e.sigma.powi(2) + 0.01f64.powi(2)).sqrt(),
                        }
                    }),
            };
            if let Some(e) = est {
                p.scale_by_band[band.index()] = e;
            }
        }
        if self.drift_rad_s.walks > 0 {
            let (_, walk) = drift_prior_split(p.drift_rad_s);
            p.drift_rad_s = self.drift_rad_s.as_walk_prior(self.forgetting, walk);
        }
        if self.turn_gain.walks > 0 {
            let (_, walk) = turn_gain_prior_split(p.turn_gain);
            p.turn_gain = self.turn_gain.as_walk_prior(self.forgetting, walk);
        }
        p.from_profile = true;
        p
    }

    /// Teaches the profile one GPS-aided walk (the filter run with [`Priors::default`], so
    /// that the walk's estimate is independent of the profile). Walks with less than
    /// [`MIN_TEACHING_DISTANCE_M`] of good GPS do not teach.
    pub fn learn(&mut self, walk: &FusionResult) -> LearnOutcome {
        if walk.gps_distance_m < MIN_TEACHING_DISTANCE_M || walk.frame.is_none() {
            self.walks_refused += 1;
            return LearnOutcome::NotEnoughGps {
                gps_distance_m: walk.gps_distance_m,
                needed_m: MIN_TEACHING_DISTANCE_M,
            };
        }
        let m = walk.gps_distance_m;
        let e = &walk.estimate;
        let lambda = self.forgetting;
        self.scale_by_band
            .entry(e.band)
            .or_insert_with(|| LearnedValue::unknown(0.0, 0.03))
            .update(e.scale, m, lambda, 5e-4);
        let (drift_module, drift_walk) = drift_prior_split(Priors::default().drift_rad_s);
        self.drift_rad_s
            .update_shared(e.drift_rad_s, m, lambda, 1e-6, drift_module, drift_walk);
        let (turn_module, turn_walk) = turn_gain_prior_split(Priors::default().turn_gain);
        self.turn_gain
            .update_shared(e.turn_gain, m, lambda, 5e-4, turn_module, turn_walk);
        self.step_model.update(&walk.step_samples, m, lambda);
        self.walks += 1;
        self.metres += m;
        LearnOutcome::Learned
    }

    /// Teaches the profile a walk of known length without GPS: the distance scale of its
    /// cadence band and the step model.
    pub fn learn_known_distance(&mut self, r: &super::calibration::KnownDistanceResult) {
        let lambda = self.forgetting;
        self.scale_by_band
            .entry(r.band)
            .or_insert_with(|| LearnedValue::unknown(0.0, 0.03))
            .update(r.scale, r.true_distance_m, lambda, 5e-4);
        self.step_model.update(&[r.step], r.true_distance_m, lambda);
        self.walks += 1;
        self.metres += r.true_distance_m;
    }

    /// Reads a profile; checks the version and the numbers.
    pub fn from_json(s: &str) -> Result<Self, ProfileError> {
        let v: serde_json::Value = serde_json::from_str(s).map_err(|e| ProfileError::Corrupt {
            reason: e.to_string(),
        })?;
        let version = v.get("version").and_then(|x| x.as_u64()).unwrap_or(0) as u32;
        if version > PROFILE_VERSION {
            return Err(ProfileError::Version {
                got: version,
                expected: PROFILE_VERSION,
            });
        }
        let p: Profile = serde_json::from_value(v).map_err(|e| ProfileError::Corrupt {
            reason: e.to_string(),
        })?;
        p.check()?;
        Ok(p)
    }

    fn check(&self) -> Result<(), ProfileError> {
        let bad = |what: &str| {
            Err(ProfileError::Corrupt {
                reason: format!("{what} is not a usable number"),
            })
        };
        let ok = |v: &LearnedValue| {
            v.value.is_finite() && v.sigma.is_finite() && v.sigma >= 0.0 && v.metres >= 0.0
        };
        if !(self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return bad("forgetting");
        }
        if !ok(&self.drift_rad_s) {
            return bad("drift_rad_s");
        }
        if !ok(&self.turn_gain) {
            return bad("turn_gain");
        }
        if self
            .scale_by_band
            .values()
            .any(|v| !ok(v) || v.value <= -0.5)
        {
            return bad("scale_by_band");
        }
        let s = &self.step_model;
        if ![s.a_m, s.b_m_s, s.sigma_a_m, s.sigma_b_m_s]
            .iter()
            .all(|v| v.is_finite())
        {
            return bad("step_model");
        }
        Ok(())
    }

    /// The profile as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|_| String::from("{}"))
    }
}

/// What `users.model_json` holds: a profile per shoe module of the user.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct UserModel {
    /// Format version ([`PROFILE_VERSION`]).
    pub version: u32,
    /// Profiles by module id (16 hex digits, or "default" when the module is not known).
    pub profiles: BTreeMap<String, Profile>,
}

impl UserModel {
    /// The key of recordings whose module is not known.
    pub const DEFAULT_MODULE: &'static str = "default";

    /// Empty.
    pub fn new() -> Self {
        Self {
            version: PROFILE_VERSION,
            profiles: BTreeMap::new(),
        }
    }

    /// Reads `users.model_json` (version and every profile checked). A bare [`Profile`] (what
    /// the phone API stored before profiles were kept per module) is read as the profile of
    /// [`UserModel::DEFAULT_MODULE`], so nothing learned is lost.
    pub fn from_json(s: &str) -> Result<Self, ProfileError> {
        let v: serde_json::Value = serde_json::from_str(s).map_err(|e| ProfileError::Corrupt {
            reason: e.to_string(),
        })?;
        let version = v.get("version").and_then(|x| x.as_u64()).unwrap_or(0) as u32;
        if version > PROFILE_VERSION {
            return Err(ProfileError::Version {
                got: version,
                expected: PROFILE_VERSION,
            });
        }
        if v.get("profiles").is_none() && v.get("scale_by_band").is_some() {
            let p = Profile::from_json(s)?;
            let mut m = UserModel::new();
            m.profiles.insert(Self::DEFAULT_MODULE.to_owned(), p);
            return Ok(m);
        }
        let m: UserModel = serde_json::from_value(v).map_err(|e| ProfileError::Corrupt {
            reason: e.to_string(),
        })?;
        for p in m.profiles.values() {
            p.check()?;
        }
        Ok(m)
    }

    /// As JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|_| String::from("{}"))
    }

    /// The profile stored under exactly this key (empty if none yet).
    pub fn profile(&self, module: &str) -> Profile {
        self.profiles.get(module).cloned().unwrap_or_default()
    }

    /// The profile that applies to a module: its own, else the one learned before profiles
    /// were kept per module ([`UserModel::DEFAULT_MODULE`]: same user, most likely the same
    /// shoe; it is the start of the module's own profile at its next walk), else an empty one.
    pub fn profile_for(&self, module: &str) -> (Profile, ProfileSource) {
        if let Some(p) = self.profiles.get(module) {
            return (p.clone(), ProfileSource::Module);
        }
        match self.profiles.get(Self::DEFAULT_MODULE) {
            Some(p) if !p.is_empty() => (p.clone(), ProfileSource::Default),
            _ => (Profile::new(), ProfileSource::None),
        }
    }

    /// Stores a module's profile (the [`UserModel::DEFAULT_MODULE`] one stays as it is).
    pub fn set_profile(&mut self, module: &str, p: Profile) {
        self.profiles.insert(module.to_owned(), p);
    }
}

/// Where [`UserModel::profile_for`] found a module's profile.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProfileSource {
    /// The module's own.
    Module,
    /// The user's profile from before profiles were kept per module (key "default").
    Default,
    /// Nothing learned for this module.
    None,
}

/// The profile key of a module: its device id, 16 lowercase hex digits.
pub fn module_key(device_id: &[u8; 8]) -> String {
    device_id.iter().map(|b| format!("{b:02x}")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One walk's heading drift is partly that walk's own: a profile takes about half of a
    /// single sure walk's value, and the module's value once several walks agree; the prior it
    /// hands a trip keeps the walk's own part in its sigma.
    #[test]
    fn a_heading_value_is_shrunk_until_walks_agree() {
        let default = Priors::default().drift_rad_s;
        let (module, walk_sigma) = drift_prior_split(default);
        let one_walk = Estimate {
            value: 4e-5,
            sigma: 1e-6,
        };
        let mut v = LearnedValue::unknown(0.0, default.sigma);
        v.update_shared(one_walk, 1000.0, 0.9, 1e-6, module, walk_sigma);
        assert!((v.value - 2e-5).abs() < 1e-6, "one walk: {}", v.value);
        let prior = v.as_walk_prior(0.9, walk_sigma);
        assert!(prior.sigma > walk_sigma, "{prior:?}");
        for _ in 0..15 {
            v.update_shared(one_walk, 1000.0, 0.9, 1e-6, module, walk_sigma);
        }
        assert!((v.value - 4e-5).abs() < 4e-6, "sixteen walks: {}", v.value);
        // A non-finite walk teaches nothing.
        let before = v;
        v.update_shared(
            Estimate {
                value: f64::NAN,
                sigma: 1e-6,
            },
            1000.0,
            0.9,
            1e-6,
            module,
            walk_sigma,
        );
        assert_eq!(v, before);
    }

    /// The turn gain is nearly all the module's: one calibration walk's value is mostly
    /// believed (the drift's is halved, above), and the prior a trip gets is nearly as sure as
    /// the walk was.
    #[test]
    fn one_walks_turn_gain_is_mostly_believed() {
        let default = Priors::default().turn_gain;
        let (module, walk_sigma) = turn_gain_prior_split(default);
        assert!((module.sigma.hypot(walk_sigma) - default.sigma).abs() < 1e-12);
        assert_eq!(walk_sigma, TURN_GAIN_WALK_SIGMA);
        let one_walk = Estimate {
            value: 0.006,
            sigma: 0.004,
        };
        let mut v = LearnedValue::unknown(0.0, default.sigma);
        v.update_shared(one_walk, 1000.0, 0.85, 5e-4, module, walk_sigma);
        assert!(
            v.value > 0.8 * 0.006 && v.value < 0.006,
            "one walk: {}",
            v.value
        );
        let prior = v.as_walk_prior(0.85, walk_sigma);
        // An even split would leave 0.014 in every prior; this one is within 1.6x the walk's.
        assert!(
            prior.sigma > walk_sigma && prior.sigma < 1.6 * one_walk.sigma,
            "{prior:?}"
        );
        assert_eq!(walk_own_sigmas().1, TURN_GAIN_WALK_SIGMA);
    }

    #[test]
    fn recursive_update_converges_and_forgets() {
        let mut v = LearnedValue::unknown(0.0, 0.03);
        for _ in 0..10 {
            v.update(
                Estimate {
                    value: 0.02,
                    sigma: 0.005,
                },
                500.0,
                0.85,
                5e-4,
            );
        }
        assert!((v.value - 0.02).abs() < 1e-9);
        assert!(v.sigma < 0.005 && v.sigma >= 5e-4, "{}", v.sigma);
        assert_eq!(v.walks, 10);
        assert_eq!(v.metres, 5000.0);
        // The module changes: a few walks move the value most of the way (forgetting).
        for _ in 0..4 {
            v.update(
                Estimate {
                    value: 0.04,
                    sigma: 0.005,
                },
                500.0,
                0.85,
                5e-4,
            );
        }
        assert!(v.value > 0.03, "{}", v.value);
        // Garbage estimates are ignored.
        let before = v;
        v.update(
            Estimate {
                value: f64::NAN,
                sigma: 0.01,
            },
            1.0,
            0.85,
            5e-4,
        );
        assert_eq!(v, before);
    }

    #[test]
    fn json_round_trip_version_and_corruption() {
        let mut m = UserModel::new();
        let mut p = Profile::new();
        p.drift_rad_s.update(
            Estimate {
                value: 1e-4,
                sigma: 1e-5,
            },
            300.0,
            0.85,
            1e-6,
        );
        p.walks = 1;
        m.profiles.insert("default".into(), p.clone());
        let back = UserModel::from_json(&m.to_json()).expect("test value");
        // serde_json's default float parsing may differ in the last bit.
        let (b, p0) = (&back.profiles["default"], &m.profiles["default"]);
        assert_eq!(b.walks, 1);
        assert!((b.drift_rad_s.value - p0.drift_rad_s.value).abs() < 1e-15);
        assert!((b.step_model.b_m_s - p0.step_model.b_m_s).abs() < 1e-12);
        assert!(matches!(
            UserModel::from_json("{not json"),
            Err(ProfileError::Corrupt { .. })
        ));
        let newer = m.to_json().replacen("\"version\": 1", "\"version\": 99", 1);
        assert!(matches!(
            UserModel::from_json(&newer),
            Err(ProfileError::Version { got: 99, .. })
        ));
        let nan = p
            .to_json()
            .replacen("\"forgetting\": 0.85", "\"forgetting\": -3", 1);
        assert!(Profile::from_json(&nan).is_err());
    }

    #[test]
    fn profiles_are_per_module_and_the_old_default_one_is_kept_and_used_as_a_start() {
        let mut learned = Profile::new();
        learned.walks = 3;
        // What the phone API stored before: a bare profile.
        let m = UserModel::from_json(&learned.to_json()).expect("test value");
        assert_eq!(m.profiles[UserModel::DEFAULT_MODULE].walks, 3);
        let key = module_key(&[0xab, 1, 2, 3, 4, 5, 6, 0xff]);
        assert_eq!(key, "ab010203040506ff");
        let (p, src) = m.profile_for(&key);
        assert_eq!((p.walks, src), (3, ProfileSource::Default));
        let mut m = m;
        let mut own = p;
        own.walks += 1;
        m.set_profile(&key, own);
        assert_eq!(m.profile_for(&key).1, ProfileSource::Module);
        assert_eq!(m.profile_for(&key).0.walks, 4);
        assert_eq!(m.profiles[UserModel::DEFAULT_MODULE].walks, 3);
        assert_eq!(UserModel::new().profile_for(&key).1, ProfileSource::None);
        let back = UserModel::from_json(&m.to_json()).expect("test value");
        assert_eq!(back.profiles.len(), 2);
    }

    #[test]
    fn step_model_learns_two_paces() {
        let mut m = StepModel::default();
        let truth = |c: f64| -0.2 + 0.5 * c;
        let walk = |c: f64| -> Vec<StepSample> {
            (0..200)
                .map(|_| StepSample {
                    cadence_steps_per_s: c,
                    step_length_m: truth(c),
                })
                .collect()
        };
        m.update(&walk(1.5), 300.0, 0.85);
        m.update(&walk(2.1), 300.0, 0.85);
        for c in [1.5, 1.8, 2.1] {
            let e = (m.step_length_m(c) - truth(c)).abs() / truth(c);
            assert!(e < 0.01, "cadence {c}: {e}");
        }
    }

    #[test]
    fn stride_timing_jitter_within_a_walk_does_not_set_the_slope() {
        // One walk at a constant 1.35 m/s, cadence jittering +-6 % stride to stride: each step
        // is speed / cadence, a slope of about -0.4 within the walk that says nothing of how
        // the walker's step follows cadence from pace to pace.
        let mut m = StepModel::default();
        let prior_b = m.b_m_s;
        let samples: Vec<StepSample> = (0..400)
            .map(|i| {
                let c = 1.83 * (1.0 + 0.06 * ((i as f64) * 0.7).sin());
                StepSample {
                    cadence_steps_per_s: c,
                    step_length_m: 1.35 / c,
                }
            })
            .collect();
        m.update(&samples, 600.0, 0.85);
        assert!((m.b_m_s - prior_b).abs() < 0.03, "slope {}", m.b_m_s);
        let mean_len = samples.iter().map(|s| s.step_length_m).sum::<f64>() / 400.0;
        assert!((m.step_length_m(1.83) - mean_len).abs() < 0.01);
    }
}
