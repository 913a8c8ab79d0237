//! Stance (zero-velocity) detectors: the thesis's (a) `accel` and (b) `fsr`, the SHOE
//! generalised likelihood ratio test, and the default `adaptive` detector.
//!
//! Every detector is causal (it decides on the sample pushed, using the past only) and rate
//! independent (windows are given in seconds and converted with the period measured during the
//! still period).

use super::calib::SetupCalibration;
use super::config::{StanceKind, StanceParams};
use crate::types::ImuSample;
use std::collections::VecDeque;

/// Health of the force sensors as the detector sees it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FsrHealth {
    /// The samples carry no force sensor readings.
    Absent,
    /// The force sensors follow the gait.
    Healthy,
    /// The force sensors stopped following the gait (stuck, disconnected, saturated): ignored.
    Failed,
}

/// Contact is a departure from the unloaded level of more than this fraction of the largest
/// loaded departure seen (a heel-to-toe roll leaves ~15 % of the peak in mid-stance).
const FSR_CONTACT_FRACTION: f64 = 0.06;
/// ... and of more than this many noise standard deviations.
const FSR_CONTACT_NOISE_SIGMAS: f64 = 6.0;
/// Contact ends below this fraction of the contact threshold (hysteresis).
const FSR_RELEASE_RATIO: f64 = 0.6;
/// Weight of each swing's floor in the running unloaded level.
const FSR_FLOOR_GAIN: f64 = 0.5;
/// A swing shorter than this says nothing about the unloaded level, s.
const FSR_MIN_SWING_S: f64 = 0.1;
/// Time constant of the decay of the largest loaded departure, s.
const FSR_PEAK_TAU_S: f64 = 30.0;
/// Time constant of the stance / swing means that decide the polarity, s.
const FSR_MEAN_TAU_S: f64 = 5.0;
/// Time constant of the noise estimate, s.
const FSR_NOISE_TAU_S: f64 = 5.0;
/// `E|x_k - x_(k-1)| = (2 / sqrt(pi)) sigma` for white noise: sigma from the mean step.
const MEAN_ABS_STEP_TO_SIGMA: f64 = 0.886_226_925_452_758;
/// A channel that has not changed state for this many IMU stance phases has failed.
const FSR_STUCK_STANCES: u32 = 4;

/// One force sensor: its unloaded level (the swing floor, learnt from the IMU's swings), its
/// polarity, its contact state and its stuck detector. Contact means "loaded above the
/// unloaded level", whatever the gain, offset, polarity or drift of the sensor.
#[derive(Clone, Debug)]
struct FsrChannel {
    /// Unloaded level, counts (`None` until the first swing).
    floor: Option<f64>,
    /// Running mean during IMU stance and during IMU swing, counts.
    stance_mean: Option<f64>,
    swing_mean: Option<f64>,
    /// Extremes of the current swing, counts.
    swing_lo: f64,
    swing_hi: f64,
    swing_from_t: Option<f64>,
    /// Largest loaded departure from the floor (slowly decaying), counts.
    peak_dev: f64,
    /// Noise standard deviation, counts.
    noise_sd: f64,
    last_v: Option<f64>,
    contact: bool,
    seen: bool,
    /// IMU stance phases since this sensor last changed state.
    stances_since_toggle: u32,
}

impl FsrChannel {
    fn new() -> Self {
        Self {
            floor: None,
            stance_mean: None,
            swing_mean: None,
            swing_lo: f64::INFINITY,
            swing_hi: f64::NEG_INFINITY,
            swing_from_t: None,
            peak_dev: 0.0,
            noise_sd: 0.0,
            last_v: None,
            contact: false,
            seen: false,
            stances_since_toggle: 0,
        }
    }

    /// +1 when force raises the counts, -1 when it lowers them, `None` while unknown.
    fn polarity(&self) -> Option<f64> {
        let (st, sw) = (self.stance_mean?, self.swing_mean?);
        let d = st - sw;
        (d.abs() > FSR_CONTACT_NOISE_SIGMAS * self.noise_sd && d != 0.0).then(|| d.signum())
    }

    /// Feeds one reading at `t_s`, `dt_s` after the previous one; `imu_still` is the IMU's
    /// causal stance guess.
    fn push(&mut self, v: f64, t_s: f64, dt_s: f64, imu_still: bool) {
        self.seen = true;
        let ema = |m: &mut Option<f64>, tau: f64| {
            let a = (dt_s / tau).clamp(0.0, 1.0);
            *m = Some(m.map_or(v, |x| x + a * (v - x)));
        };
        if let Some(last) = self.last_v {
            let a = (dt_s / FSR_NOISE_TAU_S).clamp(0.0, 1.0);
            let step = (v - last).abs() * MEAN_ABS_STEP_TO_SIGMA;
            // Steps far above the noise are the load changing, not noise.
            if self.noise_sd == 0.0 || step < 4.0 * self.noise_sd {
                self.noise_sd += a * (step - self.noise_sd);
            }
        }
        self.last_v = Some(v);
        if imu_still {
            ema(&mut self.stance_mean, FSR_MEAN_TAU_S);
            self.end_swing(t_s);
        } else {
            ema(&mut self.swing_mean, FSR_MEAN_TAU_S);
            self.swing_from_t.get_or_insert(t_s);
            self.swing_lo = self.swing_lo.min(v);
            self.swing_hi = self.swing_hi.max(v);
        }
        let was = self.contact;
        if let (Some(floor), Some(pol)) = (self.floor, self.polarity()) {
            let dev = pol * (v - floor);
            let decay = (-dt_s / FSR_PEAK_TAU_S).exp();
            self.peak_dev = (self.peak_dev * decay).max(dev);
            let thr = (FSR_CONTACT_FRACTION * self.peak_dev)
                .max(FSR_CONTACT_NOISE_SIGMAS * self.noise_sd);
            if self.contact && dev < FSR_RELEASE_RATIO * thr {
                self.contact = false;
            } else if !self.contact && dev > thr {
                self.contact = true;
            }
        }
        if was != self.contact {
            self.stances_since_toggle = 0;
        }
    }

    /// The IMU's swing ended: its unloaded end (the extreme away from the loaded side) moves
    /// the floor.
    fn end_swing(&mut self, t_s: f64) {
        let Some(from) = self.swing_from_t.take() else {
            return;
        };
        let (lo, hi) = (self.swing_lo, self.swing_hi);
        self.swing_lo = f64::INFINITY;
        self.swing_hi = f64::NEG_INFINITY;
        if t_s - from < FSR_MIN_SWING_S {
            return;
        }
        let Some(pol) = self.polarity() else {
            return;
        };
        let unloaded = if pol > 0.0 { lo } else { hi };
        self.floor = Some(match self.floor {
            None => unloaded,
            Some(f) => f + FSR_FLOOR_GAIN * (unloaded - f),
        });
    }

    /// Following the gait (not dead, stuck or saturated in one state).
    fn healthy(&self) -> bool {
        self.seen && self.stances_since_toggle <= FSR_STUCK_STANCES
    }

    /// Contact evidence: `None` while the channel has no unloaded level or has failed.
    fn evidence(&self) -> Option<bool> {
        (self.healthy() && self.floor.is_some() && self.polarity().is_some())
            .then_some(self.contact)
    }
}

/// The SHOE test statistic over a trailing window (Skog et al. 2010):
/// `T = 1/W sum( |a - g a_mean/|a_mean||^2 / sa^2 + |w|^2 / sw^2 )`.
#[derive(Clone, Debug)]
struct ShoeWindow {
    len: usize,
    buf: VecDeque<([f64; 3], [f64; 3])>,
    sum_a: [f64; 3],
    sum_aa: f64,
    /// Sum of w w^T: xx, yy, zz, xy, xz, yz.
    sum_wwt: [f64; 6],
    pushes: u64,
    inv_sa2: f64,
    inv_sw2: f64,
    gravity: f64,
    vertical_weight: f64,
}

impl ShoeWindow {
    fn new(len: usize, sa: f64, sw: f64, gravity: f64, vertical_weight: f64) -> Self {
        Self {
            len: len.max(2),
            buf: VecDeque::with_capacity(len.max(2) + 1),
            sum_a: [0.0; 3],
            sum_aa: 0.0,
            sum_wwt: [0.0; 6],
            pushes: 0,
            inv_sa2: 1.0 / (sa * sa),
            inv_sw2: 1.0 / (sw * sw),
            gravity,
            vertical_weight,
        }
    }

    fn add(&mut self, a: &[f64; 3], w: &[f64; 3], sign: f64) {
        for (s, v) in self.sum_a.iter_mut().zip(a) {
            *s += sign * v;
        }
        self.sum_aa += sign * (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
        let o = [
            w[0] * w[0],
            w[1] * w[1],
            w[2] * w[2],
            w[0] * w[1],
            w[0] * w[2],
            w[1] * w[2],
        ];
        for (s, v) in self.sum_wwt.iter_mut().zip(o) {
            *s += sign * v;
        }
    }

    /// Pushes a sample; returns T over the window. Running sums make it O(1) per sample;
    /// they are rebuilt from the window every 4096 samples so rounding cannot accumulate.
    fn push(&mut self, a: [f64; 3], w: [f64; 3]) -> f64 {
        self.buf.push_back((a, w));
        self.add(&a, &w, 1.0);
        if self.buf.len() > self.len {
            if let Some((oa, ow)) = self.buf.pop_front() {
                self.add(&oa, &ow, -1.0);
            }
        }
        self.pushes += 1;
        if self.pushes % 4096 == 0 {
            self.sum_a = [0.0; 3];
            self.sum_aa = 0.0;
            self.sum_wwt = [0.0; 6];
            for k in 0..self.buf.len() {
                let (a, w) = self.buf[k];
                self.add(&a, &w, 1.0);
            }
        }
        let n = self.buf.len() as f64;
        let sa = self.sum_a;
        let mn = (sa[0] * sa[0] + sa[1] * sa[1] + sa[2] * sa[2])
            .sqrt()
            .max(1e-9);
        // Unit gravity direction of the window and u = g * that direction.
        let d = [sa[0] / mn, sa[1] / mn, sa[2] / mn];
        let g = self.gravity;
        // sum |a_i - u|^2 = sum |a_i|^2 - 2 u . sum a_i + n |u|^2
        let da = (self.sum_aa - 2.0 * g * mn + n * g * g).max(0.0);
        let s = &self.sum_wwt;
        let w2 = s[0] + s[1] + s[2];
        // A foot pivoting flat on the ground turns about the vertical (the window's gravity
        // direction): that component counts only `vertical_weight` as much.
        let wv2 = d[0] * d[0] * s[0]
            + d[1] * d[1] * s[1]
            + d[2] * d[2] * s[2]
            + 2.0 * (d[0] * d[1] * s[3] + d[0] * d[2] * s[4] + d[1] * d[2] * s[5]);
        let dw = (w2 - (1.0 - self.vertical_weight * self.vertical_weight) * wv2).max(0.0);
        (da * self.inv_sa2 + dw * self.inv_sw2) / n
    }
}

/// A causal stance detector. Push every accepted sample; it answers whether the foot is at
/// rest at that sample.
#[derive(Clone, Debug)]
pub struct StanceDetector {
    kind: StanceKind,
    p: StanceParams,
    calib: SetupCalibration,
    prev_accel_ok: bool,
    shoe: ShoeWindow,
    heel: FsrChannel,
    toe: FsrChannel,
    fsr_health: FsrHealth,
    // Adaptive threshold state.
    threshold: f64,
    median: f64,
    last_stat: f64,
    imu_stance: bool,
    last_t: Option<f64>,
    // Adaptive look-ahead.
    lag_n: u64,
    next_idx: u64,
    mins: VecDeque<(u64, f64)>,
    pending: VecDeque<(u64, ImuSample, f64, f64, Option<bool>)>,
}

impl StanceDetector {
    /// A detector of the given kind, using the calibration's gyro zero rate, gravity and period.
    pub fn new(kind: StanceKind, params: &StanceParams, calib: &SetupCalibration) -> Self {
        let period = if calib.period_s() > 0.0 {
            calib.period_s()
        } else {
            0.01
        };
        let len = (params.shoe_window_s / period).round() as usize;
        Self {
            kind,
            p: params.clone(),
            calib: calib.clone(),
            prev_accel_ok: false,
            shoe: ShoeWindow::new(
                len,
                params.shoe_sigma_accel_mps2,
                params.shoe_sigma_gyro_rad_s,
                calib.gravity_mps2,
                if kind == StanceKind::Adaptive {
                    params.adaptive_vertical_rate_weight
                } else {
                    1.0
                },
            ),
            heel: FsrChannel::new(),
            toe: FsrChannel::new(),
            fsr_health: FsrHealth::Absent,
            threshold: params.adaptive_min_rad_s,
            median: 1.0,
            last_stat: 0.0,
            imu_stance: true,
            last_t: None,
            lag_n: (params.adaptive_lag_s / period).round() as u64,
            next_idx: 0,
            mins: VecDeque::new(),
            pending: VecDeque::new(),
        }
    }

    /// The detector kind.
    pub fn kind(&self) -> StanceKind {
        self.kind
    }

    /// The force sensors' health.
    pub fn fsr_health(&self) -> FsrHealth {
        self.fsr_health
    }

    /// The last SHOE test statistic T (dimensionless).
    pub fn statistic(&self) -> f64 {
        self.last_stat
    }

    /// The adaptive detector's current upper bound (cap) of the threshold on
    /// `C = shoe_sigma_gyro * sqrt(T)`, rad/s.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Updates the zero-rate output and gravity after a later still period.
    pub fn recalibrate(&mut self, calib: &SetupCalibration) {
        self.calib.gyro_bias_rad_s = calib.gyro_bias_rad_s;
        self.calib.gravity_mps2 = calib.gravity_mps2;
        self.shoe.gravity = calib.gravity_mps2;
    }

    /// The force sensors' contact evidence for this sample: `Some(true)` when a healthy sensor
    /// is loaded above its unloaded level, `Some(false)` when every healthy one is at it,
    /// `None` without usable force sensors.
    fn fsr_contact(&mut self, s: &ImuSample, dt: f64, imu_still: bool) -> Option<bool> {
        if let Some(v) = s.fsr_heel {
            self.heel.push(v, s.t_s, dt, imu_still);
        }
        if let Some(v) = s.fsr_toe {
            self.toe.push(v, s.t_s, dt, imu_still);
        }
        if !(self.heel.seen || self.toe.seen) {
            self.fsr_health = FsrHealth::Absent;
            return None;
        }
        if !self.heel.healthy() && !self.toe.healthy() {
            self.fsr_health = FsrHealth::Failed;
            return None;
        }
        self.fsr_health = FsrHealth::Healthy;
        match (self.heel.evidence(), self.toe.evidence()) {
            (None, None) => None,
            (a, b) => Some(a.unwrap_or(false) || b.unwrap_or(false)),
        }
    }

    /// Feeds one sample; appends to `out` the samples whose decision is now final, each with
    /// `true` when the foot is at rest. The fixed detectors decide at once; `adaptive` decides
    /// `adaptive_lag_s` later (it looks at the valley of the statistic around each sample).
    pub fn push(&mut self, s: &ImuSample, out: &mut Vec<(ImuSample, bool)>) {
        let (still, c, cap, contact) = self.classify(s);
        if self.kind != StanceKind::Adaptive || self.lag_n == 0 {
            out.push((*s, still));
            return;
        }
        let idx = self.next_idx;
        self.next_idx += 1;
        while self.mins.back().is_some_and(|&(_, v)| v >= c) {
            self.mins.pop_back();
        }
        self.mins.push_back((idx, c));
        self.pending.push_back((idx, *s, c, cap, contact));
        while self
            .pending
            .front()
            .is_some_and(|p| idx >= p.0 + self.lag_n)
        {
            self.decide_front(out);
        }
    }

    /// Decides every sample still waiting (end of the recording).
    pub fn flush(&mut self, out: &mut Vec<(ImuSample, bool)>) {
        while !self.pending.is_empty() {
            self.decide_front(out);
        }
    }

    fn decide_front(&mut self, out: &mut Vec<(ImuSample, bool)>) {
        let Some((m, s, c, cap, contact)) = self.pending.pop_front() else {
            return;
        };
        while self.mins.front().is_some_and(|&(i, _)| i + self.lag_n < m) {
            self.mins.pop_front();
        }
        let local_min = self.mins.front().map_or(c, |&(_, v)| v);
        let thr = (self.p.adaptive_valley_factor * local_min)
            .max(self.p.adaptive_min_rad_s)
            .min(cap);
        // The force sensors are evidence, never a veto of what the IMU sees clearly: contact
        // extends a stance the IMU nearly sees; no contact splits only the shallow part of a
        // valley (two stances the IMU merged).
        let still = match contact {
            None => c < thr,
            Some(true) => c < thr * self.p.fsr_extend_factor,
            Some(false) => c < thr * self.p.fsr_split_fraction,
        };
        out.push((s, still));
    }

    /// The causal part: (decision of the fixed detectors, statistic C, adaptive cap, force
    /// sensor contact evidence).
    fn classify(&mut self, s: &ImuSample) -> (bool, f64, f64, Option<bool>) {
        let dt = self.last_t.map_or(0.0, |t| (s.t_s - t).max(0.0));
        self.last_t = Some(s.t_s);
        let w = self.calib.correct_gyro(s.gyro_rad_s, false);
        let a = s.accel_mps2;
        let an = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let wn = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let accel_ok = (an - self.calib.gravity_mps2).abs() < self.p.accel_threshold_mps2
            && wn < self.p.accel_gyro_threshold_rad_s;
        let thesis_a = accel_ok && self.prev_accel_ok;
        self.prev_accel_ok = accel_ok;
        let stat = self.shoe.push(a, w);
        self.last_stat = stat;

        // Combined statistic in rad/s-equivalent units: C = sigma_w * sqrt(T).
        let c = self.p.shoe_sigma_gyro_rad_s * stat.max(0.0).sqrt();
        if self.kind == StanceKind::Adaptive {
            // Sign-based running median of C (time constant adaptive_tau_s), scale invariant.
            let step = (dt / self.p.adaptive_tau_s).min(1.0) * self.median.max(0.5);
            self.median += step * (c - self.median).signum();
            self.threshold = (self.p.adaptive_ratio * self.median)
                .clamp(self.p.adaptive_min_rad_s, self.p.adaptive_max_rad_s);
        }
        let imu_still = match self.kind {
            StanceKind::Accel | StanceKind::Fsr => thesis_a,
            StanceKind::Shoe => stat < self.p.shoe_threshold,
            // Causal stand-in (the force sensors' swing floor and stuck detection only); the
            // decision is made with the lag.
            StanceKind::Adaptive => c < self.threshold,
        };
        let contact = self.fsr_contact(s, dt, imu_still);
        // The thesis's detector (b): the accelerometer test and the force sensors both.
        let still = match self.kind {
            StanceKind::Fsr => imu_still && contact.unwrap_or(true),
            _ => imu_still,
        };
        // IMU stance phase starts drive the force sensors' stuck detector.
        if imu_still && !self.imu_stance {
            self.heel.stances_since_toggle += 1;
            self.toe.stances_since_toggle += 1;
        }
        self.imu_stance = imu_still;
        (still, c, self.threshold, contact)
    }
}
