//! The simulated shoe module: deterministic from a seed.
//!
//! [`simulate`] turns a [`WalkSpec`] (scenario, distance, gait, walker height, mounting, still
//! period, rate, which error sources are on) into a [`SimWalk`]: the raw counts the module
//! would send, the same converted to SI as the decoder does, the error-free signals, GPS fixes
//! and the ground truth. Same seed, same spec: bit-identical output (ChaCha20 streams, one per
//! error source, so that switching GPS off does not change the IMU data).
//!
//! Frames: navigation ENU with its origin at the module's position during the start still
//! period and the foot's forward direction at the start along +east. Foot frame x forward
//! (toe), y left, z up, origin at the module. Sensor frame = foot frame rotated by the
//! mounting rotation `Rz(yaw) Ry(pitch) Rx(roll)` (a vector in the sensor frame is
//! `R^T` times the same vector in the foot frame). The model is described in `docs/sim.md`.

pub mod force;
mod gait;
pub mod gps;
mod jet;
pub mod lowpass;
mod motion;
mod path;
pub mod sensors;

use std::fmt;
use std::str::FromStr;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::protocol::{DeviceInfo, Encoder, RawSample, SampleConverter, MAX_SAMPLES_PER_FRAME};
use crate::types::{GpsFix, ImuSample};

pub use force::{ForceBehaviour, ForceModel, LoadProfile};
pub use gait::{STAIR_RISER_M, STAIR_TREAD_M};
pub use lowpass::LowPass;
use motion::{rot_zyx_t, FootGeometry, Motion, StrideMotion};
pub use path::StrideDirection;
pub use sensors::{ForceSensor, GyroErrorSources, SensorErrors};

/// Rate of [`Truth::path_m`], Hz.
pub const TRUTH_PATH_RATE_HZ: f64 = 10.0;
/// Largest number of IMU samples one simulation may produce (about 5.5 h at 100 Hz).
pub const MAX_SAMPLES: usize = 2_000_000;

/// What kind of walk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Scenario {
    /// Straight ahead along +east, `distance_m` long (stride count rounded, strides rescaled so
    /// the distance is exact).
    Straight,
    /// A stadium-shaped loop (two straights, two left half circles) ending exactly at the start
    /// pose; at least 6 strides.
    Loop,
    /// Legs of 2-5 strides joined by 90 degree left/right turns (from the seed), each spread over
    /// two strides; at least 5 strides (one turn).
    Turns,
    /// Up a straight flight of stairs (riser [`STAIR_RISER_M`], tread [`STAIR_TREAD_M`], one body
    /// step per stair): `distance_m` is rounded to whole strides of two treads.
    Stairs,
    /// A long walk: wandering heading, street corners every 50-150 m, gentle slopes, GPS outages.
    Outdoor,
    /// Down a straight flight of stairs (as [`Scenario::Stairs`], descending).
    StairsDown,
    /// Blocks of 3 forward strides and 4 side steps (0.31 x the stride, left, then right
    /// after the next forward block), the foot always pointing ahead; whole strides until the
    /// distance is covered, at least one whole block pattern (14).
    SideSteps,
    /// Blocks of 5 forward strides and 4 strides walking backwards (half the stride); whole
    /// strides until the distance is covered, at least one block (9).
    Backwards,
}

impl Scenario {
    /// All scenarios.
    pub const ALL: [Scenario; 8] = [
        Scenario::Straight,
        Scenario::Loop,
        Scenario::Turns,
        Scenario::Stairs,
        Scenario::Outdoor,
        Scenario::StairsDown,
        Scenario::SideSteps,
        Scenario::Backwards,
    ];

    /// The lowercase name ("straight", ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Scenario::Straight => "straight",
            Scenario::Loop => "loop",
            Scenario::Turns => "turns",
            Scenario::Stairs => "stairs",
            Scenario::Outdoor => "outdoor",
            Scenario::StairsDown => "stairs-down",
            Scenario::SideSteps => "side-steps",
            Scenario::Backwards => "backwards",
        }
    }
}

impl fmt::Display for Scenario {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Scenario {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        Scenario::ALL
            .into_iter()
            .find(|x| x.as_str().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| SimError::UnknownScenario { got: s.to_owned() })
    }
}

/// How fast the walker goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Gait {
    /// Slow walk: stride 0.65 x height, 90 steps/min (for 1.75 m), ~0.85 m/s.
    Slow,
    /// Normal walk: stride 0.83 x height, 110 steps/min, ~1.3 m/s.
    Normal,
    /// Fast walk: stride 0.95 x height, 125 steps/min, ~1.7 m/s.
    Fast,
    /// Running: stride 1.3 x height, 160 steps/min, ~3.0 m/s, stance ~38 % of the cycle with a
    /// short (~60 ms) still instant instead of a foot-flat plateau.
    Run,
}

impl Gait {
    /// All gaits.
    pub const ALL: [Gait; 4] = [Gait::Slow, Gait::Normal, Gait::Fast, Gait::Run];

    /// The lowercase name ("slow", ...).
    pub fn as_str(self) -> &'static str {
        match self {
            Gait::Slow => "slow",
            Gait::Normal => "normal",
            Gait::Fast => "fast",
            Gait::Run => "run",
        }
    }
}

impl fmt::Display for Gait {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Gait {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, SimError> {
        Gait::ALL
            .into_iter()
            .find(|x| x.as_str().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| SimError::UnknownGait { got: s.to_owned() })
    }
}

/// Why a walk cannot be simulated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A numeric field is out of its range.
    #[error("invalid walk spec: {field} = {got}, expected {expected}")]
    InvalidSpec {
        /// The field of [`WalkSpec`].
        field: &'static str,
        /// The value given.
        got: f64,
        /// The accepted range.
        expected: &'static str,
    },
    /// The distance is too short for the scenario's shape.
    #[error(
        "walk too short for scenario {scenario}: {distance_m} m gives {strides} strides, \
         at least {min_strides} needed (about {min_distance_m:.1} m at this gait and height)"
    )]
    TooShort {
        /// The scenario.
        scenario: Scenario,
        /// Distance asked for, m.
        distance_m: f64,
        /// Strides that distance gives.
        strides: usize,
        /// Strides the scenario needs.
        min_strides: usize,
        /// Distance that would do, m.
        min_distance_m: f64,
    },
    /// The walk would produce too many samples.
    #[error("walk too long: {samples} samples at {rate_hz} Hz, at most {max} (shorten the walk or lower the rate)")]
    TooLong {
        /// Samples it would need.
        samples: usize,
        /// Sample rate, Hz.
        rate_hz: f64,
        /// [`MAX_SAMPLES`].
        max: usize,
    },
    /// The simulated module's device info is not usable by the decoder (a bug, reported
    /// rather than panicking).
    #[error("simulated device info rejected: {reason}")]
    Device {
        /// The decoder's complaint.
        reason: String,
    },
    /// Unknown scenario name.
    #[error("unknown scenario {got:?}, expected one of straight, loop, turns, stairs, outdoor, stairs-down, side-steps, backwards")]
    UnknownScenario {
        /// The name given.
        got: String,
    },
    /// Unknown gait name.
    #[error("unknown gait {got:?}, expected one of slow, normal, fast, run")]
    UnknownGait {
        /// The name given.
        got: String,
    },
    /// Unknown sensor low-pass name.
    #[error("unknown low-pass {got:?}, expected one of none, thesis, lpf2-25, dlpf-42")]
    UnknownLowPass {
        /// The name given.
        got: String,
    },
}

/// What to simulate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WalkSpec {
    /// Kind of walk.
    pub scenario: Scenario,
    /// Walk length (horizontal), m; 0 < d <= 50 km.
    pub distance_m: f64,
    /// Gait.
    pub gait: Gait,
    /// Walker height, m (1.2-2.2); sets stride length, cadence and foot size.
    pub height_m: f64,
    /// Seed of every random choice.
    pub seed: u64,
    /// Mounting of the module on the foot, roll/pitch/yaw in degrees (sensor frame = foot frame
    /// rotated by `Rz(yaw) Ry(pitch) Rx(roll)`); `None`: drawn from the seed (roll +-10,
    /// pitch +-20, yaw +-30 degrees).
    pub mounting_rpy_deg: Option<[f64; 3]>,
    /// Standing still at the start (set-up calibration), s (0-600).
    pub still_s: f64,
    /// Standing still at the end, s (0-600; at least one normal foot-flat).
    pub end_still_s: f64,
    /// Output sample rate, Hz (50-400).
    pub rate_hz: f64,
    /// Sensor errors on (bias, scale, noise, misalignment, impacts, quantisation); `false`:
    /// `samples` equal `ideal` (the raw counts are still the quantised ideal signals).
    pub sensor_errors: bool,
    /// Produce GPS fixes.
    pub gps: bool,
    /// GPS outages (default: on for [`Scenario::Outdoor`] only).
    pub gps_outages: bool,
    /// Force sensors fitted (`false`: `fsr_*` are `None` in the samples and 0 in the counts).
    pub force_sensors: bool,
    /// How the foot loads the force sensors and how they behave (default: the classic profile,
    /// nominal sensors).
    #[serde(default)]
    pub force_model: ForceModel,
    /// Multiplier of the heel-strike impact transients (1 = typical for the gait: ~2-4 g
    /// walking, ~8 g running; 0 = none). Only with `sensor_errors`.
    pub impact_scale: f64,
    /// Seed of the shoe module's persistent errors (scale factors, misalignment, 60 % of the
    /// gyroscope bias) and of the way it sits on this user's shoe (mounting, with +-2 degrees
    /// of walk-to-walk jitter): the same module seed on several walk seeds is the same module
    /// and user on several walks, which is what a learned profile can learn. `None`: every
    /// error comes from the walk seed (a new module each walk). The module's device id comes
    /// from it too.
    #[serde(default)]
    pub module_seed: Option<u64>,
    /// The GPS's quality (sigma, correlation, outliers, outages, urban canyon).
    #[serde(default)]
    pub gps_quality: gps::GpsQuality,
    /// Which gyroscope errors are on (all by default; only with `sensor_errors`).
    #[serde(default)]
    pub gyro_errors: GyroErrorSources,
    /// The sensors' low-pass filters (default: the thesis module's L3G4200D LPF2 12.5 Hz and
    /// ADXL345 bandwidth; `LowPass::None` point-samples the signals). Only with
    /// `sensor_errors`.
    #[serde(default)]
    pub low_pass: LowPass,
}

impl WalkSpec {
    /// A spec with defaults: height 1.75 m, mounting from the seed, 4 s still at the start,
    /// 2 s at the end, 100 Hz, sensor errors, GPS and force sensors on, outages for outdoor.
    pub fn new(scenario: Scenario, distance_m: f64, gait: Gait, seed: u64) -> Self {
        Self {
            scenario,
            distance_m,
            gait,
            height_m: 1.75,
            seed,
            mounting_rpy_deg: None,
            still_s: 4.0,
            end_still_s: 2.0,
            rate_hz: 100.0,
            sensor_errors: true,
            gps: true,
            gps_outages: scenario == Scenario::Outdoor,
            force_sensors: true,
            force_model: ForceModel::default(),
            impact_scale: 1.0,
            module_seed: None,
            gps_quality: gps::GpsQuality::default(),
            gyro_errors: GyroErrorSources::ALL,
            low_pass: LowPass::default(),
        }
    }

    fn validate(&self) -> Result<(), SimError> {
        fn check(
            field: &'static str,
            got: f64,
            lo: f64,
            hi: f64,
            expected: &'static str,
        ) -> Result<(), SimError> {
            if got.is_finite() && got >= lo && got <= hi {
                Ok(())
            } else {
                Err(SimError::InvalidSpec {
                    field,
                    got,
                    expected,
                })
            }
        }
        check(
            "distance_m",
            self.distance_m,
            1e-3,
            50_000.0,
            "0 < distance_m <= 50000",
        )?;
        check(
            "height_m",
            self.height_m,
            1.2,
            2.2,
            "1.2 <= height_m <= 2.2",
        )?;
        check("still_s", self.still_s, 0.0, 600.0, "0 <= still_s <= 600")?;
        check(
            "force_model.weight",
            self.force_model.weight,
            0.05,
            3.0,
            "0.05 <= force_model.weight <= 3",
        )?;
        check(
            "end_still_s",
            self.end_still_s,
            0.0,
            600.0,
            "0 <= end_still_s <= 600",
        )?;
        check("rate_hz", self.rate_hz, 50.0, 400.0, "50 <= rate_hz <= 400")?;
        check(
            "impact_scale",
            self.impact_scale,
            0.0,
            10.0,
            "0 <= impact_scale <= 10",
        )?;
        if let Err((field, got, expected)) = self.gps_quality.check() {
            return Err(SimError::InvalidSpec {
                field,
                got,
                expected,
            });
        }
        if let Some([r, p, y]) = self.mounting_rpy_deg {
            check("mounting roll_deg", r, -180.0, 180.0, "-180 <= roll <= 180")?;
            check("mounting pitch_deg", p, -90.0, 90.0, "-90 <= pitch <= 90")?;
            check("mounting yaw_deg", y, -180.0, 180.0, "-180 <= yaw <= 180")?;
        }
        Ok(())
    }
}

/// Ground truth of a simulated walk (module position, stances, strides, error parameters).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Truth {
    /// Sum of the horizontal stride displacements, m.
    pub distance_m: f64,
    /// Foot moves (strides of the instrumented foot).
    pub strides: u32,
    /// Body steps = 2 x strides (the other foot's final closing step is counted: each stride of
    /// the instrumented foot stands for two body steps).
    pub steps: u32,
    /// Module position at the end, ENU (e, n, u), m.
    pub displacement_m: [f64; 3],
    /// Foot-flat intervals `[start, end]`, s; the first is the still period, the last the end
    /// still period. `strides + 1` entries; the foot is exactly still inside them.
    pub stance_s: Vec<[f64; 2]>,
    /// `[t, e, n, u]` at the start of each foot flat (module position, m), `strides + 1` rows.
    pub stride_positions_m: Vec<[f64; 4]>,
    /// `[t, e, n, u]` of the module at [`TRUTH_PATH_RATE_HZ`].
    pub path_m: Vec<[f64; 4]>,
    /// Foot heading (yaw from east towards north, not wrapped) during each foot flat, rad.
    pub heading_rad: Vec<f64>,
    /// Heel strikes, s (one per stride).
    pub heel_strike_s: Vec<f64>,
    /// Toe-offs, s (one per stride).
    pub toe_off_s: Vec<f64>,
    /// Mounting roll, pitch, yaw, degrees.
    pub mounting_rpy_deg: [f64; 3],
    /// Gait.
    pub gait: Gait,
    /// Scenario.
    pub scenario: Scenario,
    /// Walker height, m.
    pub height_m: f64,
    /// Seed.
    pub seed: u64,
    /// Nominal stride length of this walker and gait, m.
    pub nominal_stride_m: f64,
    /// Nominal cadence, body steps per minute.
    pub nominal_cadence_steps_per_min: f64,
    /// Total duration, s (the last sample is at or just before it).
    pub duration_s: f64,
    /// The sensor errors drawn (`None` with `sensor_errors: false`).
    pub sensor_errors: Option<SensorErrors>,
    /// Heel and toe force sensors (`None` without force sensors).
    pub force_sensors: Option<[ForceSensor; 2]>,
    /// GPS outages `[start, end]`, s.
    pub gps_outages_s: Vec<[f64; 2]>,
    /// Times of GPS fixes that are outliers, s.
    pub gps_outlier_t_s: Vec<f64>,
    /// 1-sigma per axis of the GPS's correlated error, m (0 without GPS).
    pub gps_sigma_m: f64,
    /// The module seed (`None`: errors from the walk seed).
    pub module_seed: Option<u64>,
    /// The sensors' low-pass filters the samples went through (`none` without sensor errors).
    pub low_pass: LowPass,
    /// Direction of each stride relative to the foot (`strides` entries).
    pub stride_direction: Vec<StrideDirection>,
}

impl Truth {
    /// True if `t_s` lies in a true foot-flat interval.
    pub fn in_stance(&self, t_s: f64) -> bool {
        let i = self.stance_s.partition_point(|s| s[0] <= t_s);
        i > 0 && t_s <= self.stance_s[i - 1][1]
    }

    /// Rotation from the sensor frame to ENU during the start still period (foot flat,
    /// heading 0): the mounting rotation.
    pub fn initial_nav_from_sensor(&self) -> nalgebra::Rotation3<f64> {
        let [r, p, y] = self.mounting_rpy_deg.map(f64::to_radians);
        nalgebra::Rotation3::from_euler_angles(r, p, y)
    }
}

/// A simulated walk.
#[derive(Clone, Debug, PartialEq)]
pub struct SimWalk {
    /// The module's device info ([`DeviceInfo::thesis_module`], rate = spec rate).
    pub device_info: DeviceInfo,
    /// Device timestamp of the first sample, µs (sometimes close to the u32 wrap).
    pub t0_us: u64,
    /// Raw counts, one per sample, quantised and saturated.
    pub raw: Vec<RawSample>,
    /// `raw` converted to SI as the decoder does (`t_s` from 0), or the ideal signals when the
    /// spec turns sensor errors off.
    pub samples: Vec<ImuSample>,
    /// Error-free specific force and angular rate at the same times, sensor frame.
    pub ideal: Vec<ImuSample>,
    /// GPS fixes (1 Hz, none in outages).
    pub gps: Vec<GpsFix>,
    /// Latitude deg, longitude deg, altitude m of the ENU origin.
    pub gps_origin: [f64; 3],
    /// Ground truth.
    pub truth: Truth,
}

impl SimWalk {
    /// Device timestamp of sample `i`, µs (not wrapped: the encoder keeps the low 32 bits).
    pub fn timestamp_us(&self, i: usize) -> u64 {
        self.t0_us + (i as f64 * self.device_info.sample_period_us()).round() as u64
    }

    /// For each sample, whether it lies in a true foot-flat interval (the reference for
    /// evaluating stance detectors).
    pub fn stance_flags(&self) -> Vec<bool> {
        self.samples
            .iter()
            .map(|s| self.truth.in_stance(s.t_s))
            .collect()
    }

    /// The raw samples as the module would send them: one data frame (bytes, through
    /// [`protocol::Encoder`](crate::protocol::Encoder)) per `samples_per_frame` samples
    /// (clamped to 1..=[`MAX_SAMPLES_PER_FRAME`]; the last frame may be shorter), sequence
    /// numbers from 0, the first flagged as stream start, device time from [`Self::t0_us`]
    /// (wrapping at 2^32 µs on the wire).
    pub fn frames(&self, samples_per_frame: usize) -> Vec<Vec<u8>> {
        let n = samples_per_frame.clamp(1, MAX_SAMPLES_PER_FRAME);
        let mut encoder = Encoder::new(self.device_info.sample_rate_hz).with_samples_per_frame(n);
        self.raw
            .chunks(n)
            .enumerate()
            .map(|(k, chunk)| encoder.encode(self.timestamp_us(k * n), chunk))
            .collect()
    }
}

fn rng_stream(seed: u64, stream: u64) -> ChaCha20Rng {
    let mut r = ChaCha20Rng::seed_from_u64(seed);
    r.set_stream(stream);
    r
}

mod stream {
    pub const PATH: u64 = 1;
    pub const TIMING: u64 = 2;
    pub const MOUNTING: u64 = 3;
    pub const SENSOR_PARAMS: u64 = 4;
    pub const ACCEL: u64 = 5;
    pub const GYRO: u64 = 6;
    pub const FSR: u64 = 7;
    pub const IMPACT: u64 = 8;
    pub const GPS: u64 = 9;
    pub const DEVICE: u64 = 10;
    pub const DEVICE_CLOCK: u64 = 11;
    pub const GPS_ORIGIN: u64 = 12;
    /// Drawn from the module seed.
    pub const MODULE: u64 = 13;
    pub const MODULE_MOUNTING: u64 = 14;
    pub const MOUNTING_JITTER: u64 = 15;
}

fn normal(rng: &mut ChaCha20Rng) -> f64 {
    StandardNormal.sample(rng)
}

/// Simulates a walk. Deterministic: the same spec gives bit-identical output.
pub fn simulate(spec: &WalkSpec) -> Result<SimWalk, SimError> {
    spec.validate()?;
    // Running up stairs is fast stair climbing: one step per stair, no flight phase.
    let gait_model = match (spec.scenario, spec.gait) {
        (Scenario::Stairs | Scenario::StairsDown, Gait::Run) => Gait::Fast,
        (_, g) => g,
    };
    let gp = gait::params(gait_model, spec.height_m);
    let plan = path::plan(
        spec.scenario,
        spec.distance_m,
        gp.stride_length_m,
        &mut rng_stream(spec.seed, stream::PATH),
    )?;
    let motion = build_motion(spec, &gp, &plan.poses, &plan.directions);
    let n_samples = (motion.end_s * spec.rate_hz).floor() as usize + 1;
    if n_samples > MAX_SAMPLES {
        return Err(SimError::TooLong {
            samples: n_samples,
            rate_hz: spec.rate_hz,
            max: MAX_SAMPLES,
        });
    }

    let mounting_rpy_deg = spec.mounting_rpy_deg.unwrap_or_else(|| {
        let draw = |mut r: ChaCha20Rng| -> [f64; 3] {
            [
                r.random_range(-10.0..10.0),
                r.random_range(-20.0..20.0),
                r.random_range(-30.0..30.0),
            ]
        };
        match spec.module_seed {
            None => draw(rng_stream(spec.seed, stream::MOUNTING)),
            Some(m) => {
                let base = draw(rng_stream(m, stream::MODULE_MOUNTING));
                let mut j = rng_stream(spec.seed, stream::MOUNTING_JITTER);
                base.map(|b| b + 2.0 * j.random_range(-1.0..1.0))
            }
        }
    });
    let mount = mounting_rpy_deg.map(f64::to_radians);

    let mut device_info = DeviceInfo::thesis_module({
        // The module seed is the module: its device id (what a learned profile is kept
        // under) comes from it.
        let mut r = rng_stream(spec.module_seed.unwrap_or(spec.seed), stream::DEVICE);
        std::array::from_fn(|_| r.random::<u8>())
    });
    device_info.sample_rate_hz = spec.rate_hz as f32;
    let adc_bits = device_info.force_adc_bits;
    if !spec.force_sensors {
        device_info.force_adc_bits = 0;
    }
    let converter = SampleConverter::new(&device_info).map_err(|e| SimError::Device {
        reason: e.to_string(),
    })?;
    let t0_us = {
        let mut r = rng_stream(spec.seed, stream::DEVICE_CLOCK);
        const WRAP: u64 = 1 << 32;
        if r.random_bool(0.25) {
            // Wrap the u32 microsecond counter within the first seconds of the walk.
            let ahead = (motion.end_s.min(20.0) * 1e6) as u64;
            WRAP - r.random_range(1..=ahead.max(2))
        } else {
            r.random_range(0..WRAP / 2)
        }
    };

    let mut sensor_params_rng = rng_stream(spec.seed, stream::SENSOR_PARAMS);
    let mut errors = match spec.module_seed {
        None => SensorErrors::draw(&mut sensor_params_rng, spec.rate_hz),
        Some(m) => SensorErrors::draw_for_module(
            &mut rng_stream(m, stream::MODULE),
            &mut sensor_params_rng,
            spec.rate_hz,
        ),
    };
    spec.gyro_errors.apply(&mut errors);
    let fsr = [
        ForceSensor::draw(&mut sensor_params_rng, adc_bits, spec.sensor_errors),
        ForceSensor::draw(&mut sensor_params_rng, adc_bits, spec.sensor_errors),
    ];
    let impacts = draw_impacts(spec, &gp, &motion);
    // With a low-pass the sensors run at an internal multiple of the output rate (white noise
    // at that rate has the same density, so its per-sample sigma grows by sqrt(oversampling)).
    let oversampling = if spec.sensor_errors {
        spec.low_pass.oversampling(spec.rate_hz)
    } else {
        1
    };
    let internal_rate_hz = spec.rate_hz * oversampling as f64;
    let internal_errors = {
        let mut e = errors.clone();
        if oversampling > 1 {
            let k = (oversampling as f64).sqrt();
            e.gyro_noise_rad_s *= k;
            e.accel_noise_mps2 = e.accel_noise_mps2.map(|n| n * k);
        }
        e
    };
    let mut sensor = sensors::SensorState::new(
        internal_errors,
        rng_stream(spec.seed, stream::ACCEL),
        rng_stream(spec.seed, stream::GYRO),
        internal_rate_hz,
    );
    let mut accel_filter: Option<lowpass::AxisFilters> = None;
    let mut gyro_filter: Option<lowpass::AxisFilters> = None;
    let mut fsr_rng = rng_stream(spec.seed, stream::FSR);
    let fm = spec.force_model;
    let fsr_behaviour = [fm.behaviour.channel(0), fm.behaviour.channel(1)];
    let accel_max =
        sensors::max_counts(device_info.accel_range_g, device_info.accel_scale_g_per_lsb);
    let gyro_max = sensors::max_counts(
        device_info.gyro_range_dps,
        device_info.gyro_scale_dps_per_lsb,
    );
    let g0 = crate::types::STANDARD_GRAVITY_MPS2;
    let accel_range_mps2 = f64::from(device_info.accel_range_g) * g0;
    let gyro_range_rad_s = f64::from(device_info.gyro_range_dps).to_radians();

    let mut raw = Vec::with_capacity(n_samples);
    let mut samples = Vec::with_capacity(n_samples);
    let mut ideal = Vec::with_capacity(n_samples);
    let mut next_impact = 0;
    for i in 0..n_samples {
        let t = i as f64 / spec.rate_hz;
        let k = motion.eval(t);
        let (heel_load, toe_load) = (fm.weighted(k.heel_load), fm.weighted(k.toe_load));
        let f_s = rot_zyx_t(mount, k.specific_force_f);
        let w_s = rot_zyx_t(mount, k.omega_f);
        let (fsr_heel, fsr_toe) = if spec.force_sensors {
            (
                Some(fsr[0].ideal(heel_load, t, &fsr_behaviour[0])),
                Some(fsr[1].ideal(toe_load, t, &fsr_behaviour[1])),
            )
        } else {
            (None, None)
        };
        let ideal_sample = ImuSample {
            t_s: t,
            accel_mps2: f_s,
            gyro_rad_s: w_s,
            fsr_heel,
            fsr_toe,
        };
        ideal.push(ideal_sample);

        let (accel_meas, gyro_meas) = if spec.sensor_errors {
            // The sensors' continuous signal (motion, impacts, errors) at time `tj`.
            let mut measure = |tj: f64, kj: &motion::Kinematics| {
                while next_impact < impacts.len()
                    && impacts[next_impact].t_s + sensors::Impact::LENGTH_S < tj
                {
                    next_impact += 1;
                }
                let mut fa = kj.specific_force_f;
                let mut wa = kj.omega_f;
                for imp in impacts[next_impact..]
                    .iter()
                    .take_while(|imp| imp.t_s <= tj)
                {
                    let sh = imp.shape(tj);
                    for j in 0..3 {
                        fa[j] += sh * imp.accel_f[j];
                        wa[j] += sh * imp.gyro_f[j];
                    }
                }
                (
                    sensor.accel(rot_zyx_t(mount, fa)),
                    sensor.gyro(rot_zyx_t(mount, wa)),
                )
            };
            if oversampling == 1 {
                measure(t, &k)
            } else {
                // The internal samples since the last output, filtered; the output is the
                // filter's value at this sample's time.
                let last = i * oversampling;
                let first = if i == 0 { 0 } else { last - oversampling + 1 };
                let mut out = ([0.0; 3], [0.0; 3]);
                for j in first..=last {
                    let (a, w) = if j == last {
                        measure(t, &k)
                    } else {
                        let tj = j as f64 / internal_rate_hz;
                        measure(tj, &motion.eval(tj))
                    };
                    // The ADC clips before the digital filter.
                    let a = a.map(|x| x.clamp(-accel_range_mps2, accel_range_mps2));
                    let w = w.map(|x| x.clamp(-gyro_range_rad_s, gyro_range_rad_s));
                    let fa = accel_filter.get_or_insert_with(|| {
                        lowpass::AxisFilters::new(
                            spec.low_pass.accel_cutoff_hz(spec.rate_hz),
                            lowpass::FilterShape::Butterworth2,
                            internal_rate_hz,
                            a,
                        )
                    });
                    let fw = gyro_filter.get_or_insert_with(|| {
                        lowpass::AxisFilters::new(
                            spec.low_pass.gyro_cutoff_hz(spec.rate_hz),
                            spec.low_pass.gyro_shape(),
                            internal_rate_hz,
                            w,
                        )
                    });
                    out = (fa.step(a), fw.step(w));
                }
                out
            }
        } else {
            (f_s, w_s)
        };
        let accel = accel_meas
            .map(|a| sensors::quantize(a / g0, device_info.accel_scale_g_per_lsb, accel_max));
        let gyro = gyro_meas.map(|w| {
            sensors::quantize(w.to_degrees(), device_info.gyro_scale_dps_per_lsb, gyro_max)
        });
        let (heel_counts, toe_counts) = if spec.force_sensors {
            if spec.sensor_errors {
                (
                    fsr[0].measure(heel_load, t, &fsr_behaviour[0], &mut fsr_rng),
                    fsr[1].measure(toe_load, t, &fsr_behaviour[1], &mut fsr_rng),
                )
            } else {
                (
                    fsr[0].ideal(heel_load, t, &fsr_behaviour[0]).round() as u16,
                    fsr[1].ideal(toe_load, t, &fsr_behaviour[1]).round() as u16,
                )
            }
        } else {
            (0, 0)
        };
        let r = RawSample {
            accel,
            gyro,
            fsr_heel: heel_counts,
            fsr_toe: toe_counts,
        };
        raw.push(r);
        samples.push(if spec.sensor_errors {
            // Exactly the decoder's conversion (the time stays the exact i / rate).
            converter.convert_sample(t, &r)
        } else {
            ideal_sample
        });
    }

    let gps_origin = {
        let mut r = rng_stream(spec.seed, stream::GPS_ORIGIN);
        [
            r.random_range(-60.0..60.0),
            r.random_range(-180.0..180.0),
            r.random_range(0.0..500.0),
        ]
    };
    let gps_run = if spec.gps {
        gps::simulate_gps(
            &mut rng_stream(spec.seed, stream::GPS),
            gps_origin,
            motion.end_s,
            spec.gps_outages,
            &spec.gps_quality,
            |t| motion.eval(t).pos,
        )
    } else {
        gps::GpsRun::default()
    };

    let mut truth = build_truth(spec, &gp, &motion, mounting_rpy_deg, errors, fsr, &gps_run);
    truth.stride_direction = plan.directions.clone();
    tracing::debug!(
        scenario = %spec.scenario,
        gait = %spec.gait,
        strides = truth.strides,
        samples = raw.len(),
        "simulated walk"
    );
    Ok(SimWalk {
        device_info,
        t0_us,
        raw,
        samples,
        ideal,
        gps: gps_run.fixes,
        gps_origin,
        truth,
    })
}

/// Timing of every stride (with natural variability) on the planned poses.
fn build_motion(
    spec: &WalkSpec,
    gp: &gait::GaitParams,
    poses: &[motion::Pose],
    directions: &[StrideDirection],
) -> Motion {
    let mut rng = rng_stream(spec.seed, stream::TIMING);
    let stairs = matches!(spec.scenario, Scenario::Stairs | Scenario::StairsDown);
    // Stair climbing is slower (~90 steps/min walking, at most ~2 steps/s running).
    let stride_s = if stairs {
        (1.25 * gp.stride_s()).max(0.95)
    } else {
        gp.stride_s()
    };
    // Climbing stairs, the foot lands nearly flat on the tread and rolls off less.
    let stair_pitch = if stairs { 0.6 } else { 1.0 };
    let mut t = spec.still_s;
    let n = poses.len().saturating_sub(1);
    let mut strides = Vec::with_capacity(n);
    for k in 0..n {
        // Side steps and backward strides: slower, the foot lifted nearly flat (the pitch
        // pattern of a forward stride at a fraction of its amplitude; the toe-first contact
        // of walking backwards is not modelled).
        let (time_k, pitch_k) = match directions.get(k) {
            Some(StrideDirection::Side) => (1.2, 0.3),
            Some(StrideDirection::Backward) => (1.1, 0.4),
            _ => (1.0, 1.0),
        };
        let ts = time_k * stride_s * (1.0 + 0.02 * normal(&mut rng)).clamp(0.93, 1.07);
        let amp = |rng: &mut ChaCha20Rng| (1.0 + 0.05 * normal(rng)).clamp(0.85, 1.15);
        let (from, to) = (poses[k], poses[k + 1]);
        let climb = (to.pos[2] - from.pos[2]).max(0.0);
        let t_heel_off = t;
        let t_toe_off = t_heel_off + ts * gp.frac_heel_off;
        let t_heel_strike = t_toe_off + ts * gp.frac_swing;
        let t_foot_flat = t_heel_strike + ts * gp.frac_loading;
        let flat = ts * gp.frac_flat;
        let t_flat_end = t_foot_flat
            + if k + 1 == n {
                flat.max(spec.end_still_s)
            } else {
                flat
            };
        strides.push(StrideMotion {
            t_heel_off,
            t_toe_off,
            t_heel_strike,
            t_foot_flat,
            t_flat_end,
            from,
            to,
            pitch_toe_off_rad: gp.pitch_toe_off_rad * stair_pitch * pitch_k * amp(&mut rng),
            pitch_heel_strike_rad: gp.pitch_heel_strike_rad * stair_pitch * pitch_k * amp(&mut rng),
            lift_m: gp.lift_m * amp(&mut rng) + 0.5 * climb,
            roll_rad: (3.0f64.to_radians() * normal(&mut rng)).clamp(-0.15, 0.15),
        });
        t = t_flat_end;
    }
    let end_s = if n == 0 {
        spec.still_s + spec.end_still_s
    } else {
        t
    };
    Motion {
        geom: FootGeometry::for_height(spec.height_m),
        start: poses.first().copied().unwrap_or(motion::Pose {
            pos: [0.0; 3],
            heading_rad: 0.0,
        }),
        strides,
        end_s,
        load: spec.force_model.profile.shape(),
    }
}

fn draw_impacts(spec: &WalkSpec, gp: &gait::GaitParams, motion: &Motion) -> Vec<sensors::Impact> {
    let mut rng = rng_stream(spec.seed, stream::IMPACT);
    motion
        .strides
        .iter()
        .map(|s| {
            let a = spec.impact_scale
                * gp.impact_mps2
                * (1.0 + 0.25 * normal(&mut rng)).clamp(0.3, 1.8);
            let side = 0.1 * normal(&mut rng);
            let dir = [-0.35, side, 1.0];
            let norm = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
            sensors::Impact {
                t_s: s.t_heel_strike,
                accel_f: dir.map(|d| a * d / norm),
                gyro_f: [
                    0.01 * a * normal(&mut rng),
                    0.04 * a,
                    0.01 * a * normal(&mut rng),
                ],
            }
        })
        .collect()
}

fn build_truth(
    spec: &WalkSpec,
    gp: &gait::GaitParams,
    motion: &Motion,
    mounting_rpy_deg: [f64; 3],
    errors: SensorErrors,
    fsr: [ForceSensor; 2],
    gps_run: &gps::GpsRun,
) -> Truth {
    let mut stance_s = vec![[
        0.0,
        motion
            .strides
            .first()
            .map_or(motion.end_s, |s| s.t_heel_off),
    ]];
    let p0 = motion.start.pos;
    let mut stride_positions_m = vec![[0.0, p0[0], p0[1], p0[2]]];
    let mut heading_rad = vec![motion.start.heading_rad];
    let mut distance_m = 0.0;
    for s in &motion.strides {
        stance_s.push([s.t_foot_flat, s.t_flat_end]);
        let p = s.to.pos;
        stride_positions_m.push([s.t_foot_flat, p[0], p[1], p[2]]);
        heading_rad.push(s.to.heading_rad);
        distance_m += (p[0] - s.from.pos[0]).hypot(p[1] - s.from.pos[1]);
    }
    let n_path = (motion.end_s * TRUTH_PATH_RATE_HZ).floor() as usize + 1;
    let path_m = (0..n_path)
        .map(|i| {
            let t = i as f64 / TRUTH_PATH_RATE_HZ;
            let p = motion.eval(t).pos;
            [t, p[0], p[1], p[2]]
        })
        .collect();
    let strides = motion.strides.len() as u32;
    Truth {
        distance_m,
        strides,
        steps: 2 * strides,
        displacement_m: motion.strides.last().map_or(p0, |s| s.to.pos),
        stance_s,
        stride_positions_m,
        path_m,
        heading_rad,
        heel_strike_s: motion.strides.iter().map(|s| s.t_heel_strike).collect(),
        toe_off_s: motion.strides.iter().map(|s| s.t_toe_off).collect(),
        mounting_rpy_deg,
        gait: spec.gait,
        scenario: spec.scenario,
        height_m: spec.height_m,
        seed: spec.seed,
        nominal_stride_m: gp.stride_length_m,
        nominal_cadence_steps_per_min: gp.cadence_steps_per_min,
        duration_s: motion.end_s,
        sensor_errors: spec.sensor_errors.then_some(errors),
        force_sensors: spec.force_sensors.then_some(fsr),
        gps_outages_s: gps_run.outages_s.clone(),
        gps_outlier_t_s: gps_run.outlier_t_s.clone(),
        gps_sigma_m: gps_run.sigma_m,
        module_seed: spec.module_seed,
        low_pass: if spec.sensor_errors {
            spec.low_pass
        } else {
            LowPass::None
        },
        stride_direction: Vec::new(),
    }
}
