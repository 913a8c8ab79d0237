//! Typed navigation configuration. Every default is rate independent (windows in seconds) and
//! was chosen to work on foot IMUs at 100-400 Hz without per-user or per-device tuning.

use super::error::NavError;
use super::output::Method;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Which zero-velocity (stance) detector drives the filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StanceKind {
    /// Thesis algorithm (a): acceleration magnitude within a threshold of gravity in this and
    /// the previous sample.
    Accel,
    /// Thesis algorithm (b): (a) and a force sensor pressed (falls back to (a) if the force
    /// sensors are missing or judged failed).
    Fsr,
    /// Generalised likelihood ratio test (SHOE) over a window of accelerometer and gyroscope
    /// samples, fixed threshold.
    Shoe,
    /// The default: SHOE statistic with a threshold that adapts to gait speed, force sensors
    /// used when present and healthy. See `docs/navigation.md`.
    #[default]
    Adaptive,
}

impl StanceKind {
    /// Every detector.
    pub const ALL: [StanceKind; 4] = [
        StanceKind::Accel,
        StanceKind::Fsr,
        StanceKind::Shoe,
        StanceKind::Adaptive,
    ];
    /// The name used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            StanceKind::Accel => "accel",
            StanceKind::Fsr => "fsr",
            StanceKind::Shoe => "shoe",
            StanceKind::Adaptive => "adaptive",
        }
    }
}

impl fmt::Display for StanceKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The name given is not a known stance detector.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown stance detector {got:?}; expected one of: accel, fsr, shoe, adaptive")]
pub struct UnknownStance {
    /// What was given.
    pub got: String,
}

impl FromStr for StanceKind {
    type Err = UnknownStance;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StanceKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| UnknownStance { got: s.to_owned() })
    }
}

/// Which part of the gyroscope bias the zero-velocity updates may correct.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ZuptGyroBias {
    /// All of it (through its correlation with the tilt and hence the velocity), heading
    /// included (the default until 18 Dec 2026).
    All,
    /// Only the part about the horizontal axes of the stance: the bias about the vertical (the
    /// heading's drift) is a consider state of the zero-velocity update, learnt from ZARU only.
    Horizontal,
    /// None: the gyroscope bias is a consider state of the zero-velocity update.
    None,
    /// All of it, but what the zero-velocity updates learn of it turns only the tilt: the
    /// rotation about the vertical integrates the bias without their share (the heading's drift
    /// is learnt from the still period and ZARU only), while roll and pitch use the whole
    /// estimate. The default: the swing's unmodelled motion, which the updates take for bias
    /// about the vertical, no longer drifts the heading, and the strides are the same as `All`'s.
    #[default]
    Tilt,
}

/// Set-up calibration parameters (still period detection).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CalibParams {
    /// Minimum still time needed to calibrate, s.
    pub min_still_s: f64,
    /// A sample belongs to the still period while every gyro axis stays within this of the
    /// running mean, rad/s.
    pub gyro_dev_rad_s: f64,
    /// ... and every accelerometer axis within this of the running mean, m/s^2.
    pub accel_dev_mps2: f64,
    /// Apply the thesis's 3-sigma gyro dead band (readings within it are set to zero). Off by
    /// default: it throws away slow real rotation that the filter needs.
    pub deadband: bool,
}

impl Default for CalibParams {
    fn default() -> Self {
        Self {
            min_still_s: 0.5,
            gyro_dev_rad_s: 0.1,
            accel_dev_mps2: 0.4,
            deadband: false,
        }
    }
}

/// Stance detector parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StanceParams {
    /// Thesis (a)/(b): acceleration magnitude threshold around gravity, m/s^2.
    pub accel_threshold_mps2: f64,
    /// Thesis (a)/(b) also require the gyro norm below this, rad/s (the thesis's gyro dead band
    /// idea; infinite disables it).
    pub accel_gyro_threshold_rad_s: f64,
    /// SHOE window, s.
    pub shoe_window_s: f64,
    /// SHOE accelerometer noise, m/s^2 (1 sigma).
    pub shoe_sigma_accel_mps2: f64,
    /// SHOE gyroscope noise, rad/s (1 sigma).
    pub shoe_sigma_gyro_rad_s: f64,
    /// SHOE threshold on the test statistic (dimensionless).
    pub shoe_threshold: f64,
    /// Adaptive: the detector works on `C = shoe_sigma_gyro_rad_s * sqrt(T)` (T the SHOE
    /// statistic), an angular rate; the threshold on C is this fraction of C's running median.
    pub adaptive_ratio: f64,
    /// Adaptive: lower bound of the threshold on C, rad/s.
    pub adaptive_min_rad_s: f64,
    /// Adaptive: upper bound of the threshold on C, rad/s.
    pub adaptive_max_rad_s: f64,
    /// Adaptive: time constant of the running median, s.
    pub adaptive_tau_s: f64,
    /// Adaptive: a sample is at rest when C is below this factor times the lowest C within
    /// `adaptive_lag_s` around it (the bottom of its valley), bounded by the limits above.
    pub adaptive_valley_factor: f64,
    /// Adaptive: half-width of the look-around window, s (the detector's latency).
    pub adaptive_lag_s: f64,
    /// Adaptive: weight of the rotation about the vertical in the statistic (1 = plain SHOE;
    /// lower lets a foot pivoting flat on the ground during a turn still count as at rest).
    pub adaptive_vertical_rate_weight: f64,
    /// A stance phase shorter than this is ignored, s.
    pub min_stance_s: f64,
    /// Two stance phases separated by less swing than this are merged, s.
    pub min_swing_s: f64,
    /// A stance longer than this is a stand, s: the position at this point of it ends the
    /// stride; what the filter corrects later in the stand (gyro bias, heading) moves the path
    /// but is not walked distance.
    pub stand_after_s: f64,
    /// Adaptive with force sensors: a sample the force sensors see in contact is at rest when
    /// C is below this factor times the IMU-only threshold (the force sensors confirm and
    /// extend a stance the IMU nearly sees; 1 = they never extend one).
    pub fsr_extend_factor: f64,
    /// Adaptive with force sensors: a sample the IMU calls at rest but with C above this
    /// fraction of the threshold (a shallow part of the valley) is in motion when every healthy
    /// force sensor is at its unloaded level (splits two stances the IMU merged; 1 = never).
    /// The deep part of a stance the IMU sees clearly is never removed.
    pub fsr_split_fraction: f64,
}

impl Default for StanceParams {
    fn default() -> Self {
        Self {
            accel_threshold_mps2: 0.6,
            accel_gyro_threshold_rad_s: 0.6,
            shoe_window_s: 0.04,
            shoe_sigma_accel_mps2: 0.4,
            shoe_sigma_gyro_rad_s: 0.2,
            shoe_threshold: 25.0,
            adaptive_ratio: 0.6,
            adaptive_min_rad_s: 0.3,
            adaptive_max_rad_s: 4.0,
            adaptive_tau_s: 2.0,
            adaptive_valley_factor: 2.0,
            adaptive_lag_s: 0.55,
            adaptive_vertical_rate_weight: 1.0,
            min_stance_s: 0.02,
            min_swing_s: 0.3,
            stand_after_s: 1.5,
            fsr_extend_factor: 1.5,
            fsr_split_fraction: 0.6,
        }
    }
}

/// Error-state Kalman filter parameters. Noise values are standard deviations (1 sigma), the
/// unit says whether it is a density (per square-root second) or a plain value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct EkfParams {
    /// Accelerometer white noise density, m/s^2/sqrt(Hz) (includes vibration and model error).
    pub accel_noise_mps2_rthz: f64,
    /// Gyroscope white noise density, rad/s/sqrt(Hz).
    pub gyro_noise_rad_s_rthz: f64,
    /// Accelerometer bias random walk, m/s^3/sqrt(Hz).
    pub accel_bias_rw: f64,
    /// Gyroscope bias random walk, rad/s^2/sqrt(Hz).
    pub gyro_bias_rw: f64,
    /// Zero-velocity pseudo-measurement noise, m/s (1 sigma).
    pub zupt_sigma_m_s: f64,
    /// The zero-velocity noise grows by this lever arm times the angular rate, m.
    pub zupt_lever_m: f64,
    /// Height of the sensor above the sole's contact with the ground, m. In stance the foot
    /// rolls about a point on the ground below the sensor, so the sensor moves at
    /// `ω × (h up)`; the zero-velocity update expects that velocity instead of zero
    /// (0 = the sensor itself is at rest). Default 0.05: a shoe's sole plus a module on the
    /// instep or heel (the simulated module is 7 cm above the ground).
    pub zupt_contact_height_m: f64,
    /// Let zero-velocity updates correct the yaw. Yaw is only weakly observable through them
    /// (horizontal acceleration in swing), so with a large yaw uncertainty (after a gap) they
    /// turn accelerometer errors into heading errors; off, yaw is a "consider" state of the
    /// zero-velocity update (its uncertainty counted, the yaw not corrected). Off by default:
    /// what they "observe" of the yaw is mostly the foot's own roll and twist in stance.
    pub zupt_corrects_yaw: bool,
    /// Which part of the gyroscope bias the zero-velocity updates correct, and whether it turns
    /// the heading (`tilt` by default: they correct all of it, but only roll and pitch use what
    /// they learnt; x-io long loop 0.48 -> 0.20 %, the same strides everywhere; see
    /// docs/navigation-log.md, 2026-12-18 evening). `horizontal` keeps the bias about the
    /// stance's vertical out of them altogether (better heading on the simulator, longer
    /// strides on the footprint walks).
    pub zupt_gyro_bias: ZuptGyroBias,
    /// Zero-angular-rate pseudo-measurement noise, rad/s (1 sigma).
    pub zaru_sigma_rad_s: f64,
    /// ZARU is applied only while the bias-corrected rate is below this many times the gyro's
    /// noise measured in the still period (norm of the per-axis standard deviations).
    pub zaru_gate_sigmas: f64,
    /// ... but the gate is at least this, rad/s.
    pub zaru_gate_min_rad_s: f64,
    /// The ZARU noise (1 sigma) grows by this factor times the residual rate (dimensionless;
    /// 0 = fixed noise).
    pub zaru_rate_weight: f64,
    /// Time constant, s, with which the position's correlation with the other states fades
    /// (0 = never). A zero-velocity update corrects the position only through that correlation:
    /// the error the states it learns (tilt, biases, heading) built into the position. Over a
    /// few minutes that linear picture holds; over an hour it does not, and each stance's small
    /// unmodelled residual then moved the position sideways by about the distance walked times
    /// the heading error the residual implied: white stride-to-stride jitter of 0.15 m, which
    /// made a simulated 1.5 km straight walk's path 0.41 % longer than its displacement (see
    /// docs/navigation-log.md, 2026-12-24). The position's own variance is not faded.
    pub position_correlation_s: f64,
    /// Initial accelerometer bias uncertainty, m/s^2 (1 sigma).
    pub init_accel_bias_sigma_mps2: f64,
    /// Model the set-up calibration's tilt and gravity magnitude as coming from the biased
    /// still reading (tilt error correlated with the bias, gravity = |still mean - bias|), so
    /// the bias can be learnt after each swing.
    pub still_bias_coupling: bool,
    /// Local gravity magnitude, m/s^2 (default: standard gravity; the Earth's surface spans
    /// 9.78-9.83), or 0 to take the still period's reading as gravity. When set, the still
    /// period's excess over it (`|mean| - g`) is the accelerometer's offset along gravity and
    /// starts the filter's accelerometer bias; otherwise the filter's gravity absorbs it, and
    /// the offset then leaks into the horizontal channel whenever the foot pitches in swing.
    pub known_gravity_mps2: f64,
    /// Initial gyroscope bias uncertainty after calibration, rad/s (1 sigma).
    pub init_gyro_bias_sigma_rad_s: f64,
    /// Initial roll/pitch uncertainty, rad (1 sigma).
    pub init_tilt_sigma_rad: f64,
    /// Heuristic drift reduction: pull the heading of near-straight strides to the dominant
    /// direction of the recent strides. Off by default (it assumes corridors).
    pub hdr: bool,
    /// HDR: strides whose heading differs from the reference by less than this are pulled, rad.
    pub hdr_window_rad: f64,
    /// HDR heading pseudo-measurement noise, rad (1 sigma).
    pub hdr_sigma_rad: f64,
    /// A time step larger than this many nominal periods is a gap (not integrated across).
    pub gap_factor: f64,
    /// ... and at least this long, s. Shorter holes (lost frames) are integrated across: up to
    /// about half a swing that is measured to cost less than giving up the rest of the stride
    /// (simulated 60 m loops with 20 % of 5-sample frames lost: 1.1 m end error at 0.25 s,
    /// 13 m at 0.05 s).
    pub gap_min_s: f64,
    /// After a gap, the horizontal position uncertainty grows by this much per second not
    /// observed (about a walking speed: a stride length per second), m/s (1 sigma).
    pub gap_pos_sigma_m_s: f64,
    /// ... the vertical position uncertainty by this much per second (stairs, slopes), m/s.
    pub gap_up_sigma_m_s: f64,
    /// ... and the yaw uncertainty by this much per second, rad/s (1 sigma).
    pub gap_yaw_sigma_rad_s: f64,
    /// Tilt uncertainty after re-levelling from the accelerometer at the first stance after a
    /// gap, rad (1 sigma; the zero-velocity updates of that stance refine it).
    pub gap_tilt_sigma_rad: f64,
    /// Delay applied to the accelerometer before navigating, s (0 = none, the default): the
    /// gyroscope's low-pass group delay minus the accelerometer's, for a module whose parts
    /// filter differently. The thesis module (L3G4200D LPF2 12.5 Hz, ADXL345 at half the
    /// rate) lags its gyroscope ~13.5 ms behind its accelerometer (docs/navigation-log.md,
    /// 2026-12-18); 0 for modules whose sensors share a filter.
    pub accel_delay_s: f64,
    /// The gyroscope part's own low-pass cut-off, Hz (0, the default: none or unknown). Set
    /// with `gyro_lowpass_rate_hz` from the module's device info ([`NavConfig::aligned_to`]);
    /// with it the navigator restores the gyroscope's bandwidth to `gyro_restore_hz` before
    /// anything sees the samples (docs/navigation.md, "Gyroscope bandwidth").
    pub gyro_lowpass_hz: f64,
    /// The output rate the part's low-pass runs at, Hz (0 with `gyro_lowpass_hz` 0).
    pub gyro_lowpass_rate_hz: f64,
    /// The gyroscope bandwidth restored, Hz (0 = do not restore): a second-order Butterworth
    /// at this corner replaces the part's at `gyro_lowpass_hz` (default 25 Hz, at most
    /// 0.4 x the rate; nothing is restored for a part already that wide).
    pub gyro_restore_hz: f64,
}

/// Highest restored gyroscope corner, as a fraction of the sample rate.
pub const MAX_GYRO_RESTORE_FRACTION: f64 = 0.4;

impl EkfParams {
    /// The corner the gyroscope is restored to, Hz, or `None` when nothing is restored (no
    /// part filter known, restoration off, or the part already as wide).
    pub fn restored_gyro_hz(&self) -> Option<f64> {
        let to = self
            .gyro_restore_hz
            .min(MAX_GYRO_RESTORE_FRACTION * self.gyro_lowpass_rate_hz);
        (self.gyro_lowpass_hz > 0.0 && to > self.gyro_lowpass_hz).then_some(to)
    }

    /// These parameters for sensors behind `filters`: the part's gyroscope low-pass noted (so
    /// that it is restored, see [`EkfParams::restored_gyro_hz`]) and the accelerometer delayed
    /// by the lag left between the two. Unchanged when a delay or a part filter is already set
    /// (e.g. by the user).
    #[must_use]
    pub fn aligned_to_filters(mut self, filters: &crate::types::SensorFilters) -> Self {
        if self.accel_delay_s != 0.0 || self.gyro_lowpass_hz != 0.0 {
            return self;
        }
        self.gyro_lowpass_hz = filters.gyro_cutoff_hz;
        self.gyro_lowpass_rate_hz = filters.rate_hz;
        let effective = crate::types::SensorFilters {
            gyro_cutoff_hz: self.restored_gyro_hz().unwrap_or(filters.gyro_cutoff_hz),
            ..*filters
        };
        self.accel_delay_s = effective.gyro_lag_s().min(MAX_ACCEL_DELAY_S);
        self
    }
}

impl Default for EkfParams {
    fn default() -> Self {
        Self {
            accel_noise_mps2_rthz: 0.05,
            gyro_noise_rad_s_rthz: 0.003,
            accel_bias_rw: 1e-3,
            gyro_bias_rw: 1e-4,
            zupt_sigma_m_s: 0.01,
            zupt_lever_m: 0.05,
            zupt_contact_height_m: 0.05,
            zupt_corrects_yaw: false,
            zupt_gyro_bias: ZuptGyroBias::Tilt,
            zaru_sigma_rad_s: 0.02,
            zaru_gate_sigmas: 3.0,
            zaru_gate_min_rad_s: 0.005,
            zaru_rate_weight: 0.0,
            position_correlation_s: 100.0,
            init_accel_bias_sigma_mps2: 0.05,
            still_bias_coupling: false,
            known_gravity_mps2: crate::types::STANDARD_GRAVITY_MPS2,
            init_gyro_bias_sigma_rad_s: 0.002,
            init_tilt_sigma_rad: 0.01,
            hdr: false,
            hdr_window_rad: 0.2,
            hdr_sigma_rad: 0.02,
            gap_factor: 10.0,
            gap_min_s: 0.25,
            gap_pos_sigma_m_s: 1.5,
            gap_up_sigma_m_s: 0.3,
            gap_yaw_sigma_rad_s: 0.035,
            gap_tilt_sigma_rad: 0.05,
            accel_delay_s: 0.0,
            gyro_lowpass_hz: 0.0,
            gyro_lowpass_rate_hz: 0.0,
            gyro_restore_hz: 25.0,
        }
    }
}

/// Parameters of the step-counting methods.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct StepParams {
    /// Window for the steps-per-window step-length tables, s (thesis: 2 s).
    pub window_s: f64,
    /// Calibrated model: step length = a + b * step frequency; a, m.
    pub calibrated_a_m: f64,
    /// Calibrated model: b, m*s (metres per step per step/s).
    pub calibrated_b_m_s: f64,
}

impl Default for StepParams {
    fn default() -> Self {
        Self {
            window_s: 2.0,
            calibrated_a_m: 0.3,
            calibrated_b_m_s: 0.25,
        }
    }
}

/// Everything that configures a [`crate::nav::Navigator`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct NavConfig {
    /// Navigation method.
    pub method: Method,
    /// Stance detector.
    pub stance: StanceKind,
    /// User height, m (step-length methods).
    pub height_m: f64,
    /// Step-length model parameters.
    pub step: StepParams,
    /// Error-state filter parameters.
    pub filter: EkfParams,
    /// Stance detector parameters.
    pub stance_params: StanceParams,
    /// Set-up calibration parameters.
    pub calib: CalibParams,
    /// Emit a `NavEvent::Position` every this many seconds of accepted samples (0 = every sample).
    pub position_every_s: f64,
}

impl Default for NavConfig {
    fn default() -> Self {
        Self {
            method: Method::Ekf,
            stance: StanceKind::Adaptive,
            height_m: 1.75,
            step: StepParams::default(),
            filter: EkfParams::default(),
            stance_params: StanceParams::default(),
            calib: CalibParams::default(),
            position_every_s: 0.1,
        }
    }
}

/// Largest accelerometer delay [`EkfParams::accel_delay_s`] accepted, s.
pub const MAX_ACCEL_DELAY_S: f64 = 0.1;

fn positive(field: &'static str, v: f64) -> Result<(), NavError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(NavError::InvalidConfig {
            field,
            value: v,
            reason: "must be finite and > 0",
        })
    }
}

impl NavConfig {
    /// This configuration for samples of the module `info` describes: its gyroscope's known
    /// low-pass restored and the accelerometer delayed by the lag left
    /// ([`EkfParams::aligned_to_filters`] with [`DeviceInfo::sensor_filters`]), unless a delay
    /// or a part filter is already set (e.g. given by the user). Unknown parts: unchanged.
    ///
    /// [`DeviceInfo::sensor_filters`]: crate::protocol::DeviceInfo::sensor_filters
    #[must_use]
    pub fn aligned_to(self, info: &crate::protocol::DeviceInfo) -> Self {
        match info.sensor_filters() {
            Some(f) => self.aligned_to_filters(&f),
            None => self,
        }
    }

    /// This configuration for sensors behind `filters` (see [`EkfParams::aligned_to_filters`]).
    #[must_use]
    pub fn aligned_to_filters(mut self, filters: &crate::types::SensorFilters) -> Self {
        self.filter = self.filter.aligned_to_filters(filters);
        self
    }

    /// Checks every numeric parameter.
    pub fn validate(&self) -> Result<(), NavError> {
        positive("height_m", self.height_m)?;
        positive("step.window_s", self.step.window_s)?;
        let f = &self.filter;
        positive("filter.accel_noise_mps2_rthz", f.accel_noise_mps2_rthz)?;
        positive("filter.gyro_noise_rad_s_rthz", f.gyro_noise_rad_s_rthz)?;
        positive("filter.accel_bias_rw", f.accel_bias_rw)?;
        positive("filter.gyro_bias_rw", f.gyro_bias_rw)?;
        positive("filter.zupt_sigma_m_s", f.zupt_sigma_m_s)?;
        positive("filter.zaru_sigma_rad_s", f.zaru_sigma_rad_s)?;
        positive("filter.zupt_lever_m", f.zupt_lever_m)?;
        if !(f.zupt_contact_height_m.is_finite() && f.zupt_contact_height_m.abs() <= 0.5) {
            return Err(NavError::InvalidConfig {
                field: "filter.zupt_contact_height_m",
                value: f.zupt_contact_height_m,
                reason: "must be finite and within +-0.5 m",
            });
        }
        positive("filter.zaru_gate_sigmas", f.zaru_gate_sigmas)?;
        positive("filter.zaru_gate_min_rad_s", f.zaru_gate_min_rad_s)?;
        if !(f.position_correlation_s.is_finite() && f.position_correlation_s >= 0.0) {
            return Err(NavError::InvalidConfig {
                field: "filter.position_correlation_s",
                value: f.position_correlation_s,
                reason: "must be finite and >= 0 s (0 = never fade)",
            });
        }
        if !(f.zaru_rate_weight.is_finite() && f.zaru_rate_weight >= 0.0) {
            return Err(NavError::InvalidConfig {
                field: "filter.zaru_rate_weight",
                value: f.zaru_rate_weight,
                reason: "must be finite and >= 0",
            });
        }
        positive(
            "filter.init_accel_bias_sigma_mps2",
            f.init_accel_bias_sigma_mps2,
        )?;
        positive(
            "filter.init_gyro_bias_sigma_rad_s",
            f.init_gyro_bias_sigma_rad_s,
        )?;
        positive("filter.init_tilt_sigma_rad", f.init_tilt_sigma_rad)?;
        positive("filter.hdr_window_rad", f.hdr_window_rad)?;
        positive("filter.hdr_sigma_rad", f.hdr_sigma_rad)?;
        positive("filter.gap_factor", f.gap_factor)?;
        positive("filter.gap_min_s", f.gap_min_s)?;
        positive("filter.gap_pos_sigma_m_s", f.gap_pos_sigma_m_s)?;
        positive("filter.gap_up_sigma_m_s", f.gap_up_sigma_m_s)?;
        positive("filter.gap_yaw_sigma_rad_s", f.gap_yaw_sigma_rad_s)?;
        positive("filter.gap_tilt_sigma_rad", f.gap_tilt_sigma_rad)?;
        if !(f.accel_delay_s.is_finite() && (0.0..=MAX_ACCEL_DELAY_S).contains(&f.accel_delay_s)) {
            return Err(NavError::InvalidConfig {
                field: "filter.accel_delay_s",
                value: f.accel_delay_s,
                reason: "must be within 0 ..= 0.1 s",
            });
        }
        for (field, v) in [
            ("filter.gyro_lowpass_hz", f.gyro_lowpass_hz),
            ("filter.gyro_lowpass_rate_hz", f.gyro_lowpass_rate_hz),
            ("filter.gyro_restore_hz", f.gyro_restore_hz),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(NavError::InvalidConfig {
                    field,
                    value: v,
                    reason: "must be finite and >= 0",
                });
            }
        }
        if f.gyro_lowpass_hz > 0.0 && f.gyro_lowpass_hz >= 0.5 * f.gyro_lowpass_rate_hz {
            return Err(NavError::InvalidConfig {
                field: "filter.gyro_lowpass_rate_hz",
                value: f.gyro_lowpass_rate_hz,
                reason: "must be more than twice filter.gyro_lowpass_hz",
            });
        }
        let s = &self.stance_params;
        positive("stance_params.accel_threshold_mps2", s.accel_threshold_mps2)?;
        positive(
            "stance_params.accel_gyro_threshold_rad_s",
            s.accel_gyro_threshold_rad_s,
        )?;
        positive("stance_params.shoe_window_s", s.shoe_window_s)?;
        positive(
            "stance_params.shoe_sigma_accel_mps2",
            s.shoe_sigma_accel_mps2,
        )?;
        positive(
            "stance_params.shoe_sigma_gyro_rad_s",
            s.shoe_sigma_gyro_rad_s,
        )?;
        positive("stance_params.shoe_threshold", s.shoe_threshold)?;
        positive("stance_params.adaptive_ratio", s.adaptive_ratio)?;
        positive("stance_params.adaptive_min_rad_s", s.adaptive_min_rad_s)?;
        positive("stance_params.adaptive_max_rad_s", s.adaptive_max_rad_s)?;
        positive("stance_params.adaptive_tau_s", s.adaptive_tau_s)?;
        positive(
            "stance_params.adaptive_valley_factor",
            s.adaptive_valley_factor,
        )?;
        positive("stance_params.adaptive_lag_s", s.adaptive_lag_s)?;
        positive(
            "stance_params.adaptive_vertical_rate_weight",
            s.adaptive_vertical_rate_weight,
        )?;
        positive("stance_params.min_stance_s", s.min_stance_s)?;
        positive("stance_params.min_swing_s", s.min_swing_s)?;
        positive("stance_params.stand_after_s", s.stand_after_s)?;
        if !(s.fsr_extend_factor.is_finite() && s.fsr_extend_factor >= 1.0) {
            return Err(NavError::InvalidConfig {
                field: "stance_params.fsr_extend_factor",
                value: s.fsr_extend_factor,
                reason: "must be finite and >= 1",
            });
        }
        if !(s.fsr_split_fraction.is_finite() && (0.0..=1.0).contains(&s.fsr_split_fraction)) {
            return Err(NavError::InvalidConfig {
                field: "stance_params.fsr_split_fraction",
                value: s.fsr_split_fraction,
                reason: "must be within 0..=1",
            });
        }
        positive("calib.min_still_s", self.calib.min_still_s)?;
        positive("calib.gyro_dev_rad_s", self.calib.gyro_dev_rad_s)?;
        positive("calib.accel_dev_mps2", self.calib.accel_dev_mps2)?;
        if !(self.position_every_s.is_finite() && self.position_every_s >= 0.0) {
            return Err(NavError::InvalidConfig {
                field: "position_every_s",
                value: self.position_every_s,
                reason: "must be finite and >= 0",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::DeviceInfo;

    #[test]
    fn the_thesis_module_is_aligned_for_the_lag_its_filters_leave() {
        let info = DeviceInfo::thesis_module([1; 8]);
        let gd = crate::dsp::butterworth2_group_delay_s;
        // Restoration off: the part's 12.5 Hz lag against the accelerometer's (13.5 ms).
        let mut off = NavConfig::default();
        off.filter.gyro_restore_hz = 0.0;
        let off = off.aligned_to(&info);
        assert_eq!(off.filter.restored_gyro_hz(), None);
        assert!((off.filter.accel_delay_s - (gd(12.5) - gd(50.0))).abs() < 1e-12);
        assert!((off.filter.accel_delay_s - 0.0135).abs() < 1e-4);
        // Restored to 30 Hz: only the lag a 30 Hz part would have is left.
        let mut on = NavConfig::default();
        on.filter.gyro_restore_hz = 30.0;
        let on = on.aligned_to(&info);
        assert_eq!(on.filter.restored_gyro_hz(), Some(30.0));
        assert!((on.filter.accel_delay_s - (gd(30.0) - gd(50.0))).abs() < 1e-12);
        assert!(on.validate().is_ok());
        // Never above 0.4 x the rate.
        let mut wide = NavConfig::default();
        wide.filter.gyro_restore_hz = 200.0;
        assert_eq!(wide.aligned_to(&info).filter.restored_gyro_hz(), Some(40.0));
    }

    #[test]
    fn unknown_parts_and_a_users_delay_are_left_alone() {
        let mut info = DeviceInfo::thesis_module([1; 8]);
        info.gyro_model = "BMI270".to_owned();
        assert_eq!(NavConfig::default().aligned_to(&info), NavConfig::default());
        let mut user = NavConfig::default();
        user.filter.accel_delay_s = 0.02;
        let thesis = DeviceInfo::thesis_module([1; 8]);
        assert_eq!(user.clone().aligned_to(&thesis), user);
    }

    #[test]
    fn a_part_filter_above_nyquist_is_refused() {
        let mut c = NavConfig::default();
        c.filter.gyro_lowpass_hz = 60.0;
        c.filter.gyro_lowpass_rate_hz = 100.0;
        assert!(c.validate().is_err());
        c.filter.gyro_lowpass_hz = f64::NAN;
        assert!(c.validate().is_err());
    }
}
