//! Step detection and distance from steps (thesis 7.1.1-7.1.2, 2.3.1).
//!
//! # Detection (Fig. 50-51)
//! The acceleration is low-pass filtered (first order, time constant in seconds) and compared
//! with a dynamic threshold; a stride is counted each time the acceleration rises through the
//! threshold. The threshold state resets (re-arms) when the acceleration falls below its at-rest
//! value, which it does between the peaks of each stride (Fig. 47). The force sensors, when the
//! module has them, gate the detector: while A (heel) or B (toe) is pressed the foot is on the
//! ground, the acceleration and the threshold are held at preset values and nothing is counted.
//!
//! The thesis's "composite acceleration (x and y)" on its ankle mounting contained gravity
//! (Fig. 47 reads about 1 g at rest and crosses 1 g twice in swing). Since the mounting of a
//! real module is arbitrary (the MicroStrain recordings in `datasets/` sit at 35 degrees with
//! varying signs), the default signal is the magnitude of the specific force, which has the same
//! at-rest value (g) and the same pattern whatever the mounting; [`StepSignal::SensorXy`] keeps
//! the literal x/y composite.
//!
//! What the figure does not give (it is missing from the text) is filled in and documented on
//! [`StepDetectorConfig`]: the threshold is a fraction of the recent stride peak above rest,
//! never below a minimum rise; besides the thesis's reset (a dip below rest), the state also
//! re-arms after a short foot-flat or a timeout of most of a stride interval (fast walks and
//! runs do not dip below rest after the low-pass, as the thesis notes for running); and one
//! stride is counted at most every `max(min_stride_s, 65 % of the recent stride interval)` (a
//! foot's push-off and heel-strike peaks, about 0.3-0.5 s apart, would otherwise count twice
//! without force sensors).
//!
//! Checked on recordings nobody tuned it on: 3 strides off out of 613 on the eleven
//! MicroStrain footprint walks (200/250 Hz, 35 degree mounting), every stride of the
//! simulator's slow/normal/fast/run walks at 100 and 400 Hz with and without force sensors
//! (tests `thesis_datasets`, `thesis_sim_eval`).
//!
//! The detector reports **strides of the instrumented foot**; body steps are 2 per stride.
//!
//! # Distance (Tables 2 and 14)
//! Body steps are counted in windows of 2 s; each window's count sets the step length from the
//! user's height, and the window adds `steps x length`. See [`StepLengthModel`].

use crate::types::ImuSample;

/// Which acceleration the step detector looks at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepSignal {
    /// |f|, the magnitude of the specific force (mounting independent; default).
    Magnitude,
    /// sqrt(f_x^2 + f_y^2) of the sensor axes, literally as the thesis (depends on mounting).
    SensorXy,
}

/// Parameters of [`StepDetector`]. All times in seconds, so the detector behaves the same at
/// any sample rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepDetectorConfig {
    /// Signal to threshold.
    pub signal: StepSignal,
    /// Time constant of the first-order low-pass filter, s.
    pub lowpass_tau_s: f64,
    /// The at-rest value of the signal, m/s^2; `None` = learned as the mean of the filtered
    /// signal over the first `rest_learn_s` (a set-up still period), falling back to standard
    /// gravity (for [`StepSignal::Magnitude`]) if that period is not still.
    pub at_rest_mps2: Option<f64>,
    /// Length of the period at the start used to learn the at-rest value, s.
    pub rest_learn_s: f64,
    /// The threshold is `at_rest + fraction x (recent stride peak - at_rest)`.
    pub threshold_fraction: f64,
    /// The threshold never goes below `at_rest + min_rise_mps2` (Fig. 51's threshold control).
    pub min_rise_mps2: f64,
    /// The state resets when the signal falls below `at_rest - reset_margin_mps2`.
    pub reset_margin_mps2: f64,
    /// Smoothing of the recent stride peak (weight of the newest peak, 0-1).
    pub peak_weight: f64,
    /// Shortest time between two counted strides, s.
    pub min_stride_s: f64,
    /// The state also resets after the signal has stayed within `rest_band_mps2` of rest for
    /// this long, s (a foot-flat phase; our addition: on fast walks the swing dip is too brief
    /// to fall below rest after the low-pass filter, and the thesis notes its reset "does not
    /// hold when running").
    pub rest_rearm_s: f64,
    /// The signal counts as foot-flat for `rest_rearm_s` while below
    /// `rest + max(rest_band_mps2, rest_band_fraction x (threshold - rest))`, m/s^2 ...
    pub rest_band_mps2: f64,
    /// ... (fraction of the threshold's height above rest).
    pub rest_band_fraction: f64,
    /// The shortest time between strides also grows to this fraction of the recent stride
    /// interval (a foot's swing lasts 35-45% of its stride; its peaks must count once) ...
    pub refractory_fraction: f64,
    /// ... up to this many seconds.
    pub max_refractory_s: f64,
    /// The state also resets this fraction of the recent stride interval after the last
    /// stride, so that a gait with neither a dip below rest nor a foot-flat phase (running)
    /// cannot stall the detector ...
    pub rearm_timeout_fraction: f64,
    /// ... or this long after the last stride while no interval is known yet, s.
    pub initial_rearm_timeout_s: f64,
    /// A force sensor counts as pressed above its lowest reading plus this fraction of its
    /// range (highest - lowest reading so far): "Threshold_Forca", values near the unloaded
    /// level are set to zero, whatever the sensor's offset ...
    pub fsr_pressed_fraction: f64,
    /// ... once the range is at least this, raw counts (before that the sensor is not used).
    pub fsr_min_counts: f64,
    /// The force sensors are judged stuck and ignored from then on when they report the foot
    /// on the ground for longer than this while the acceleration rises through the threshold
    /// three times, s.
    pub fsr_stuck_s: f64,
}

impl Default for StepDetectorConfig {
    /// Defaults chosen from gait physiology, not fitted to a recording: a 50 ms low-pass (the
    /// thesis's processing period), the at-rest value learned over the first 0.5 s, a
    /// threshold at half the recent stride peak and at least 2 m/s^2 above rest; re-armed
    /// 0.5 m/s^2 below rest, after 60 ms of foot-flat (below rest + max(2 m/s^2, 40 % of the
    /// threshold height)), or 90 % of the stride interval (0.6 s before one is known) after
    /// the last stride; at most one stride per max(0.5 s, 65 % of the stride interval, capped
    /// at 0.8 s): a foot's push-off and heel-strike peaks lie within its swing, 35-45 % of the
    /// stride. Force sensors count as pressed above 20 % of their range over their lowest
    /// reading (once the range exceeds 20 counts), and are ignored if stuck for 3 s.
    fn default() -> Self {
        Self {
            signal: StepSignal::Magnitude,
            lowpass_tau_s: 0.05,
            at_rest_mps2: None,
            rest_learn_s: 0.5,
            threshold_fraction: 0.5,
            min_rise_mps2: 2.0,
            reset_margin_mps2: 0.5,
            peak_weight: 0.3,
            min_stride_s: 0.5,
            rest_rearm_s: 0.06,
            rest_band_mps2: 2.0,
            rest_band_fraction: 0.4,
            refractory_fraction: 0.65,
            max_refractory_s: 0.8,
            rearm_timeout_fraction: 0.9,
            initial_rearm_timeout_s: 0.6,
            fsr_pressed_fraction: 0.2,
            fsr_min_counts: 20.0,
            fsr_stuck_s: 3.0,
        }
    }
}

/// The learning state of the at-rest value.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Rest {
    Learning {
        t0_s: f64,
        sum: f64,
        sum2: f64,
        n: u32,
    },
    Known(f64),
}

/// The thesis's step detector (Fig. 50-51), fed sample by sample; reports strides of the
/// instrumented foot.
#[derive(Clone, Debug)]
pub struct StepDetector {
    cfg: StepDetectorConfig,
    rest: Rest,
    filtered: Option<f64>,
    last_t_s: Option<f64>,
    armed: bool,
    above: bool,
    cycle_peak: f64,
    recent_peak: Option<f64>,
    last_stride_s: Option<f64>,
    fsr_lo: [f64; 2],
    fsr_hi: [f64; 2],
    /// Since when the force sensors have said "on the ground", and how many threshold
    /// crossings happened meanwhile.
    ground_since_s: Option<f64>,
    ground_crossings: u32,
    ground_above: bool,
    fsr_failed: bool,
    near_rest_since_s: Option<f64>,
    stride_interval_s: Option<f64>,
    strides: u32,
}

impl StepDetector {
    /// A detector with these parameters.
    pub fn new(cfg: StepDetectorConfig) -> Self {
        let rest = match cfg.at_rest_mps2 {
            Some(v) if v.is_finite() => Rest::Known(v),
            _ => Rest::Learning {
                t0_s: f64::NAN,
                sum: 0.0,
                sum2: 0.0,
                n: 0,
            },
        };
        Self {
            cfg,
            rest,
            filtered: None,
            last_t_s: None,
            armed: true,
            above: false,
            cycle_peak: f64::NEG_INFINITY,
            recent_peak: None,
            last_stride_s: None,
            fsr_lo: [f64::INFINITY; 2],
            fsr_hi: [f64::NEG_INFINITY; 2],
            ground_since_s: None,
            ground_crossings: 0,
            ground_above: false,
            fsr_failed: false,
            near_rest_since_s: None,
            stride_interval_s: None,
            strides: 0,
        }
    }

    /// Strides counted so far.
    pub fn strides(&self) -> u32 {
        self.strides
    }

    /// Body steps so far (2 per stride of the instrumented foot).
    pub fn body_steps(&self) -> u32 {
        self.strides.saturating_mul(2)
    }

    /// The at-rest value in use, m/s^2, once known.
    pub fn at_rest_mps2(&self) -> Option<f64> {
        match self.rest {
            Rest::Known(v) => Some(v),
            Rest::Learning { .. } => None,
        }
    }

    /// The current threshold, m/s^2, once the at-rest value is known.
    pub fn threshold_mps2(&self) -> Option<f64> {
        let rest = self.at_rest_mps2()?;
        let min = rest + self.cfg.min_rise_mps2;
        Some(match self.recent_peak {
            Some(p) => (rest + self.cfg.threshold_fraction * (p - rest)).max(min),
            None => min,
        })
    }

    fn raw_signal(&self, s: &ImuSample) -> f64 {
        let [x, y, z] = s.accel_mps2;
        match self.cfg.signal {
            StepSignal::Magnitude => (x * x + y * y + z * z).sqrt(),
            StepSignal::SensorXy => x.hypot(y),
        }
    }

    /// Force sensors thresholded and fused: `Some(true)` when A or B is pressed, `None` when
    /// the sample has no force sensor.
    fn on_ground(&mut self, s: &ImuSample) -> Option<bool> {
        let mut any = false;
        let mut pressed = false;
        for (i, v) in [s.fsr_heel, s.fsr_toe].into_iter().enumerate() {
            if let Some(v) = v.filter(|v| v.is_finite()) {
                any = true;
                self.fsr_lo[i] = self.fsr_lo[i].min(v);
                self.fsr_hi[i] = self.fsr_hi[i].max(v);
                let range = self.fsr_hi[i] - self.fsr_lo[i];
                if range >= self.cfg.fsr_min_counts
                    && v > self.fsr_lo[i] + self.cfg.fsr_pressed_fraction * range
                {
                    pressed = true;
                }
            }
        }
        if self.fsr_failed {
            return None;
        }
        any.then_some(pressed)
    }

    /// True when the force sensors are judged stuck and ignored.
    pub fn fsr_failed(&self) -> bool {
        self.fsr_failed
    }

    /// Feed one sample. Returns the time (s) of a stride of the instrumented foot when one is
    /// detected at this sample.
    pub fn push(&mut self, s: &ImuSample) -> Option<f64> {
        if !s.is_finite() {
            return None;
        }
        if let Some(t) = self.last_t_s {
            if s.t_s <= t {
                return None;
            }
        }
        let dt = self.last_t_s.map(|t| s.t_s - t);
        self.last_t_s = Some(s.t_s);
        let raw = self.raw_signal(s);
        let a = match (self.filtered, dt) {
            (Some(f), Some(dt)) => {
                let alpha = if self.cfg.lowpass_tau_s > 0.0 {
                    1.0 - (-dt / self.cfg.lowpass_tau_s).exp()
                } else {
                    1.0
                };
                f + alpha * (raw - f)
            }
            _ => raw,
        };
        self.filtered = Some(a);
        let ground = self.on_ground(s);

        // Learn the at-rest value from the set-up still period.
        if let Rest::Learning { t0_s, sum, sum2, n } = &mut self.rest {
            if t0_s.is_nan() {
                *t0_s = s.t_s;
            }
            *sum += a;
            *sum2 += a * a;
            *n += 1;
            if s.t_s - *t0_s >= self.cfg.rest_learn_s {
                let nf = f64::from(*n);
                let mean = *sum / nf;
                let std = (*sum2 / nf - mean * mean).max(0.0).sqrt();
                let value = if std < 0.5 || self.cfg.signal == StepSignal::SensorXy {
                    mean
                } else {
                    tracing::debug!(std_mps2 = std, "step detector: start not still, using g");
                    crate::types::STANDARD_GRAVITY_MPS2
                };
                self.rest = Rest::Known(value);
            }
            return None;
        }
        let Rest::Known(rest) = self.rest else {
            return None;
        };

        if ground == Some(true) {
            // Foot on the ground: acceleration and threshold held at preset values (rest and
            // the threshold); no counting; the cycle ends here. A sensor that keeps saying
            // "on the ground" while the foot obviously swings is stuck: ignore it.
            let since = *self.ground_since_s.get_or_insert(s.t_s);
            let above = a > self.threshold_mps2().unwrap_or(f64::INFINITY);
            if above && !self.ground_above {
                self.ground_crossings += 1;
            }
            self.ground_above = above;
            if s.t_s - since > self.cfg.fsr_stuck_s && self.ground_crossings >= 3 {
                tracing::warn!("step detector: force sensors stuck on 'pressed', ignored");
                self.fsr_failed = true;
            }
            self.close_cycle();
            self.armed = true;
            self.above = false;
            return None;
        }

        self.ground_since_s = None;
        self.ground_crossings = 0;
        self.ground_above = false;
        if a < rest - self.cfg.reset_margin_mps2 {
            // Between peaks the acceleration dips below rest: reset (Fig. 51, dashed).
            self.armed = true;
            self.above = false;
        }
        let threshold = self
            .threshold_mps2()
            .unwrap_or(rest + self.cfg.min_rise_mps2);
        let flat_level = rest
            + self
                .cfg
                .rest_band_mps2
                .max(self.cfg.rest_band_fraction * (threshold - rest));
        if a <= flat_level {
            let since = *self.near_rest_since_s.get_or_insert(s.t_s);
            if s.t_s - since >= self.cfg.rest_rearm_s {
                self.armed = true;
            }
        } else {
            self.near_rest_since_s = None;
        }
        if let Some(last) = self.last_stride_s {
            let timeout = self
                .stride_interval_s
                .map_or(self.cfg.initial_rearm_timeout_s, |i| {
                    self.cfg.rearm_timeout_fraction * i
                })
                .max(self.refractory_s());
            if s.t_s - last >= timeout {
                self.armed = true;
            }
        }
        self.cycle_peak = self.cycle_peak.max(a);
        let mut out = None;
        if a <= threshold {
            self.above = false;
        } else if !self.above {
            self.above = true;
            let refractory = self.refractory_s();
            let refractory_ok = self.last_stride_s.is_none_or(|t| s.t_s - t >= refractory);
            if self.armed && refractory_ok {
                if let Some(last) = self.last_stride_s {
                    let dt = s.t_s - last;
                    if dt <= MAX_STRIDE_INTERVAL_S {
                        self.stride_interval_s = Some(match self.stride_interval_s {
                            Some(i) => i + 0.3 * (dt - i),
                            None => dt,
                        });
                    }
                }
                self.close_cycle();
                self.cycle_peak = a;
                self.armed = false;
                self.last_stride_s = Some(s.t_s);
                self.strides += 1;
                out = Some(s.t_s);
            }
        }
        out
    }

    /// The current shortest time between two strides, s.
    fn refractory_s(&self) -> f64 {
        let adaptive = self
            .stride_interval_s
            .map_or(0.0, |i| self.cfg.refractory_fraction * i)
            .min(self.cfg.max_refractory_s);
        adaptive.max(self.cfg.min_stride_s)
    }

    /// Fold the peak of the cycle just ended into the recent peak.
    fn close_cycle(&mut self) {
        if self.cycle_peak.is_finite() {
            let w = self.cfg.peak_weight.clamp(0.0, 1.0);
            self.recent_peak = Some(match self.recent_peak {
                Some(p) => p + w * (self.cycle_peak - p),
                None => self.cycle_peak,
            });
        }
        self.cycle_peak = f64::NEG_INFINITY;
    }
}

/// How a window's body-step count becomes a step length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepLengthModel {
    /// Zhao's table (thesis Table 2), body steps per 2 s -> step length: 1 -> H/5, 2 -> H/4,
    /// 3 -> H/3, 4 -> H/2, 5 -> H/1.2, 6-7 -> H, >= 8 -> 1.2 H.
    Zhao {
        /// User height, m.
        height_m: f64,
    },
    /// The thesis's table for a 1.80 m user (Table 14): 2-3 -> H/3, 4 -> H/2.5, 5 -> H/2,
    /// 6 -> H/1.5; 0-1 step in 2 s is not movement (turning on the spot). Beyond 6 steps the
    /// thesis measured nothing; we hold H/1.5 (1.2 m for 1.80 m, a running step) rather than
    /// extrapolate.
    Thesis {
        /// User height, m.
        height_m: f64,
    },
    /// A per-user linear model: `step length = a + b x cadence` (cadence in body steps/s).
    /// Windows with fewer than 2 steps per 2 s (cadence < 1 step/s) add nothing, as Table 14.
    Calibrated {
        /// Intercept, m.
        a_m: f64,
        /// Slope, m per (step/s) = m s.
        b_m_s: f64,
    },
}

impl StepLengthModel {
    /// Step length, m, for `steps_per_2s` body steps counted in a 2 s window (a count from
    /// a window of another length is scaled to 2 s and rounded by the caller).
    pub fn step_length_m(&self, steps_per_2s: u32) -> f64 {
        match *self {
            StepLengthModel::Zhao { height_m: h } => match steps_per_2s {
                0 => 0.0,
                1 => h / 5.0,
                2 => h / 4.0,
                3 => h / 3.0,
                4 => h / 2.0,
                5 => h / 1.2,
                6 | 7 => h,
                _ => 1.2 * h,
            },
            StepLengthModel::Thesis { height_m: h } => match steps_per_2s {
                0 | 1 => 0.0,
                2 | 3 => h / 3.0,
                4 => h / 2.5,
                5 => h / 2.0,
                _ => h / 1.5,
            },
            StepLengthModel::Calibrated { a_m, b_m_s } => {
                if steps_per_2s < 2 {
                    0.0
                } else {
                    let cadence = f64::from(steps_per_2s) / 2.0;
                    (a_m + b_m_s * cadence).max(0.0)
                }
            }
        }
    }

    /// Step length, m, for a cadence in body steps per second (continuous; used for
    /// [`StepLengthModel::Calibrated`] with windows of any length).
    fn length_for(&self, steps: u32, duration_s: f64, window_s: f64) -> f64 {
        match *self {
            StepLengthModel::Calibrated { a_m, b_m_s } => {
                let cadence = f64::from(steps) / duration_s;
                if cadence < 1.0 {
                    0.0
                } else {
                    (a_m + b_m_s * cadence).max(0.0)
                }
            }
            _ => {
                let per_2s = (f64::from(steps) * 2.0 / duration_s).round();
                let _ = window_s;
                self.step_length_m(per_2s.clamp(0.0, 1000.0) as u32)
            }
        }
    }
}

/// Distance from steps in fixed windows (thesis 7.1.2): steps are binned into windows of
/// `window_s` starting at the first step; each window adds `steps x step_length(count)`.
///
/// The steps of the last, partial window are given the step length of the previous full
/// window's count (the trip ended mid-window, the cadence did not change); a trip shorter than
/// one window is scaled to the window (at least half a window long).
#[derive(Clone, Debug)]
pub struct StepDistance {
    model: StepLengthModel,
    window_s: f64,
    window_start_s: Option<f64>,
    in_window: u32,
    last_full_count: Option<u32>,
    last_stride_s: Option<f64>,
    last_interval_s: Option<f64>,
    distance_m: f64,
    steps: u32,
    finished: bool,
}

/// Longest stride interval still counted as continuous walking, s (a longer one was a pause
/// and then a stride).
pub const MAX_STRIDE_INTERVAL_S: f64 = 2.5;
/// Half a typical stride, s: where the other foot's closing step goes when a walking bout had
/// a single stride (no interval measured).
const DEFAULT_HALF_STRIDE_S: f64 = 0.55;

impl StepDistance {
    /// A distance estimator with this step-length model and window length (s; the thesis uses
    /// 2 s; non-positive values are replaced by 2 s).
    pub fn new(model: StepLengthModel, window_s: f64) -> Self {
        let window_s = if window_s.is_finite() && window_s > 0.0 {
            window_s
        } else {
            2.0
        };
        Self {
            model,
            window_s,
            window_start_s: None,
            in_window: 0,
            last_full_count: None,
            last_stride_s: None,
            last_interval_s: None,
            distance_m: 0.0,
            steps: 0,
            finished: false,
        }
    }

    fn close_full_windows_before(&mut self, t_s: f64) {
        while let Some(start) = self.window_start_s {
            if t_s < start + self.window_s {
                break;
            }
            let n = self.in_window;
            self.distance_m +=
                f64::from(n) * self.model.length_for(n, self.window_s, self.window_s);
            self.last_full_count = Some(n);
            self.in_window = 0;
            self.window_start_s = Some(start + self.window_s);
            if n == 0 {
                // Idle: restart the grid at the next step instead of counting empty windows.
                self.window_start_s = None;
            }
        }
    }

    /// One body step at `t_s` (s). Steps must come in time order; earlier ones are ignored.
    pub fn push_step(&mut self, t_s: f64) {
        if !t_s.is_finite() || self.finished {
            return;
        }
        if let Some(start) = self.window_start_s {
            if t_s < start {
                return;
            }
        }
        self.close_full_windows_before(t_s);
        if self.window_start_s.is_none() {
            self.window_start_s = Some(t_s);
        }
        self.in_window += 1;
        self.steps += 1;
    }

    /// One stride of the instrumented foot at `t_s` (as [`StepDetector::push`] reports them):
    /// two body steps. Within a walking bout the other foot's step is placed half-way since
    /// the previous stride; the first stride of a bout gives one step and the other foot's
    /// closing step is added half a stride after the last stride of the bout (when the next
    /// bout starts or at [`StepDistance::finish`]), so a bout of N strides gives 2N steps.
    pub fn push_stride(&mut self, t_s: f64) {
        if !t_s.is_finite() || self.finished {
            return;
        }
        match self.last_stride_s {
            Some(prev) if t_s <= prev => return,
            Some(prev) if t_s - prev <= MAX_STRIDE_INTERVAL_S => {
                self.push_step(0.5 * (prev + t_s));
                self.last_interval_s = Some(t_s - prev);
            }
            Some(prev) => {
                self.close_bout(prev, t_s);
                self.last_interval_s = None;
            }
            None => {}
        }
        self.push_step(t_s);
        self.last_stride_s = Some(t_s);
    }

    /// The other foot's closing step of the bout whose last stride was at `last_s`.
    fn close_bout(&mut self, last_s: f64, before_s: f64) {
        let half = self
            .last_interval_s
            .map_or(DEFAULT_HALF_STRIDE_S, |i| 0.5 * i);
        self.push_step((last_s + half).min(before_s));
    }

    /// End of the trip at `t_end_s`: the last (partial) window is added.
    pub fn finish(&mut self, t_end_s: f64) {
        if self.finished {
            return;
        }
        let t_end = if t_end_s.is_finite() {
            t_end_s
        } else {
            f64::NEG_INFINITY
        };
        if let Some(last) = self.last_stride_s.take() {
            self.close_bout(last, t_end.max(last));
        }
        self.close_full_windows_before(t_end);
        if let Some(start) = self.window_start_s {
            let n = self.in_window;
            if n > 0 {
                let d = (t_end - start).clamp(0.0, self.window_s);
                let len = match self.last_full_count.filter(|&c| c > 0) {
                    // The trip ended inside a window: the steps in it are taken at the cadence
                    // of the previous window (scaling a short tail would look like a sprint or
                    // a crawl depending on where the end falls).
                    Some(full) => self.model.length_for(full, self.window_s, self.window_s),
                    // A trip shorter than one window: scale to the window.
                    None => self
                        .model
                        .length_for(n, d.max(0.5 * self.window_s), self.window_s),
                };
                self.distance_m += f64::from(n) * len;
            }
        }
        self.window_start_s = None;
        self.in_window = 0;
        self.finished = true;
    }

    /// Distance so far, m (complete windows only until [`StepDistance::finish`]).
    pub fn distance_m(&self) -> f64 {
        self.distance_m
    }

    /// Body steps pushed so far.
    pub fn steps(&self) -> u32 {
        self.steps
    }
}

/// The `steps-*` methods end to end: [`StepDetector`] feeding [`StepDistance`], with the
/// summary the other methods hand out.
#[derive(Clone, Debug)]
pub struct StepNav {
    model: StepLengthModel,
    detector: StepDetector,
    distance: StepDistance,
    first_t_s: Option<f64>,
    last_t_s: f64,
    stride_times_s: Vec<f64>,
}

impl StepNav {
    /// The detector with `cfg`, distance in 2 s windows with `model`.
    pub fn new(model: StepLengthModel, cfg: StepDetectorConfig) -> Self {
        Self {
            model,
            detector: StepDetector::new(cfg),
            distance: StepDistance::new(model, 2.0),
            first_t_s: None,
            last_t_s: 0.0,
            stride_times_s: Vec::new(),
        }
    }

    /// The same, with distance in windows of `window_s` (the thesis's tables are for 2 s
    /// windows; a non-positive or non-finite value keeps 2 s).
    pub fn with_window_s(mut self, window_s: f64) -> Self {
        self.distance = StepDistance::new(self.model, window_s);
        self
    }

    /// The navigation [`Method`](crate::nav::output::Method) this model implements.
    pub fn method(&self) -> crate::nav::output::Method {
        use crate::nav::output::Method;
        match self.model {
            StepLengthModel::Zhao { .. } => Method::StepsZhao,
            StepLengthModel::Thesis { .. } => Method::StepsThesis,
            StepLengthModel::Calibrated { .. } => Method::StepsCalibrated,
        }
    }

    /// Feed one sample; returns one [`NavEvent::Stride`](crate::nav::output::NavEvent::Stride)
    /// when a stride is detected (with the body steps so far and the running distance).
    pub fn push(&mut self, s: &ImuSample) -> Option<crate::nav::output::NavEvent> {
        if s.t_s.is_finite() {
            self.first_t_s.get_or_insert(s.t_s);
            self.last_t_s = self.last_t_s.max(s.t_s);
        }
        let t = self.detector.push(s)?;
        self.distance.push_stride(t);
        self.stride_times_s.push(t);
        Some(crate::nav::output::NavEvent::Stride(
            crate::nav::output::StrideEvent {
                t_s: t,
                strides: self.detector.strides(),
                steps: self.detector.body_steps(),
                distance_m: self.distance.distance_m(),
                record: None,
            },
        ))
    }

    /// Distance so far (complete windows), m.
    pub fn distance_m(&self) -> f64 {
        self.distance.distance_m()
    }

    /// Times of the detected strides, s.
    pub fn stride_times_s(&self) -> &[f64] {
        &self.stride_times_s
    }

    /// End of the trip: the summary. Steps methods have no position: the final position and
    /// the track are empty/zero, the distance is the step-length sum.
    pub fn finish(mut self) -> crate::nav::output::NavSummary {
        self.distance.finish(self.last_t_s);
        crate::nav::output::NavSummary {
            method: self.method(),
            distance_m: self.distance.distance_m(),
            strides: self.detector.strides(),
            steps: self.distance.steps(),
            duration_s: self.last_t_s - self.first_t_s.unwrap_or(self.last_t_s),
            final_position_m: [0.0; 3],
            gap_s: 0.0,
            skipped_samples: 0,
            track: Vec::new(),
            activity: Default::default(),
            stairs_height_m: 0.0,
            floor: 0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zhao_table() {
        let m = StepLengthModel::Zhao { height_m: 1.8 };
        let want = [0.0, 0.36, 0.45, 0.6, 0.9, 1.5, 1.8, 1.8, 2.16, 2.16];
        for (n, w) in want.iter().enumerate() {
            assert!((m.step_length_m(n as u32) - w).abs() < 1e-9, "n={n}");
        }
    }

    #[test]
    fn thesis_table() {
        let m = StepLengthModel::Thesis { height_m: 1.8 };
        let want = [0.0, 0.0, 0.6, 0.6, 0.72, 0.9, 1.2, 1.2, 1.2];
        for (n, w) in want.iter().enumerate() {
            assert!((m.step_length_m(n as u32) - w).abs() < 1e-9, "n={n}");
        }
    }

    #[test]
    fn calibrated_model() {
        let m = StepLengthModel::Calibrated {
            a_m: 0.2,
            b_m_s: 0.3,
        };
        assert!((m.step_length_m(4) - (0.2 + 0.3 * 2.0)).abs() < 1e-12);
        assert_eq!(m.step_length_m(1), 0.0);
    }

    #[test]
    fn windows_sum_steps_times_length() {
        // 4 steps per 2 s for 10 s (20 steps), thesis table -> 0.72 m each.
        let mut d = StepDistance::new(StepLengthModel::Thesis { height_m: 1.8 }, 2.0);
        for k in 0..20 {
            d.push_step(0.25 + k as f64 * 0.5);
        }
        d.finish(10.25);
        assert_eq!(d.steps(), 20);
        assert!(
            (d.distance_m() - 20.0 * 0.72).abs() < 1e-9,
            "{}",
            d.distance_m()
        );
    }
}
