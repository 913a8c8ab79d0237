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

/// One force sensor's adaptive press threshold and stuck detector.
#[derive(Clone, Debug)]
struct FsrChannel {
    lo: f64,
    hi: f64,
    pressed: bool,
    seen: bool,
    /// IMU stance phases since this sensor last changed state.
    stances_since_toggle: u32,
}

impl FsrChannel {
    fn new() -> Self {
        Self {
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
            pressed: false,
            seen: false,
            stances_since_toggle: 0,
        }
    }
    fn push(&mut self, v: f64, dt_s: f64) {
        self.seen = true;
        // Envelope with a slow (about 10 s) relaxation towards the value.
        let relax = (dt_s / 10.0).clamp(0.0, 1.0);
        if v < self.lo {
            self.lo = v;
        } else {
            self.lo += (v - self.lo) * relax * 0.1;
        }
        if v > self.hi {
            self.hi = v;
        } else {
            self.hi += (v - self.hi) * relax * 0.1;
        }
        let range = self.hi - self.lo;
        let mid = self.lo + 0.5 * range;
        // Hysteresis: 10% of the range around the middle.
        let was = self.pressed;
        if range > 0.0 {
            if self.pressed && v < mid - 0.1 * range {
                self.pressed = false;
            } else if !self.pressed && v > mid + 0.1 * range {
                self.pressed = true;
            }
        }
        if was != self.pressed {
            self.stances_since_toggle = 0;
        }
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
    pending: VecDeque<(u64, ImuSample, f64, f64, bool)>,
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

    fn fsr_pressed(&mut self, s: &ImuSample, dt: f64) -> Option<bool> {
        if let Some(v) = s.fsr_heel {
            self.heel.push(v, dt);
        }
        if let Some(v) = s.fsr_toe {
            self.toe.push(v, dt);
        }
        let any_seen = self.heel.seen || self.toe.seen;
        if !any_seen {
            self.fsr_health = FsrHealth::Absent;
            return None;
        }
        // Failed if every present channel has missed the last 4 IMU stance phases.
        let stuck = |c: &FsrChannel| !c.seen || c.stances_since_toggle > 4;
        if stuck(&self.heel) && stuck(&self.toe) {
            self.fsr_health = FsrHealth::Failed;
            return None;
        }
        self.fsr_health = FsrHealth::Healthy;
        let ok = |c: &FsrChannel| c.seen && c.stances_since_toggle <= 4;
        Some((ok(&self.heel) && self.heel.pressed) || (ok(&self.toe) && self.toe.pressed))
    }

    /// Feeds one sample; appends to `out` the samples whose decision is now final, each with
    /// `true` when the foot is at rest. The fixed detectors decide at once; `adaptive` decides
    /// `adaptive_lag_s` later (it looks at the valley of the statistic around each sample).
    pub fn push(&mut self, s: &ImuSample, out: &mut Vec<(ImuSample, bool)>) {
        let (still, c, cap, pressed) = self.classify(s);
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
        self.pending.push_back((idx, *s, c, cap, pressed));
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
        let Some((m, s, c, cap, pressed)) = self.pending.pop_front() else {
            return;
        };
        while self.mins.front().is_some_and(|&(i, _)| i + self.lag_n < m) {
            self.mins.pop_front();
        }
        let local_min = self.mins.front().map_or(c, |&(_, v)| v);
        let thr = (self.p.adaptive_valley_factor * local_min)
            .max(self.p.adaptive_min_rad_s)
            .min(cap);
        out.push((s, c < thr && pressed));
    }

    /// The causal part: (decision of the fixed detectors, statistic C, adaptive cap, FSR gate).
    fn classify(&mut self, s: &ImuSample) -> (bool, f64, f64, bool) {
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
        let pressed = self.fsr_pressed(s, dt);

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
            // Causal stand-in (FSR stuck detection only); the decision is made with the lag.
            StanceKind::Adaptive => c < self.threshold,
        };
        let still = match self.kind {
            StanceKind::Fsr | StanceKind::Adaptive => imu_still && pressed.unwrap_or(true),
            _ => imu_still,
        };
        // IMU stance phase starts drive the FSR stuck detector.
        if imu_still && !self.imu_stance {
            self.heel.stances_since_toggle += 1;
            self.toe.stances_since_toggle += 1;
        }
        self.imu_stance = imu_still;
        (still, c, self.threshold, pressed.unwrap_or(true))
    }
}
