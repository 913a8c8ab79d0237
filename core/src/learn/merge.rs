//! Putting strides and GPS fixes into the order the fusion needs, whatever order they arrive in.
//!
//! The fusion filter ([`super::Fusion`]) and the calibration walk ([`super::CalibrationWalk`])
//! want each fix pushed just **after** the first stride at or after its time (the order
//! [`super::fuse_trip`] uses for a finished trip): the filter then places the fix between the
//! two strides around it (interpolation). Pushed before that stride, the fix had to be
//! compared with the last stride moved on along its own direction, which on every bend
//! overshoots along the track (by `L (1 - cos turn)`): the fixes looked behind the track and
//! the learned scale came out 0.2 % low on the outdoor walks with error-free fixes
//! (docs/learning.md, 18 Dec evening). Live, they arrive through different paths: the phone's
//! fixes through the app, the strides from the module through the link, the decoder and the
//! navigator, each with its own delay. [`TimeMerge`] holds both and releases them in that
//! order:
//!
//! - a stride is released once a fix after its time has arrived (no earlier fix can still come
//!   from an in-order source), or once the data time ([`TimeMerge::advance`], the newest sample
//!   or stride time) is [`TimeMerge::max_fix_delay_s`] past it (GPS late or gone), or at once
//!   while no fix has ever arrived (nothing to wait for);
//! - a fix is released once a stride at or after its time has been released (right after that
//!   stride), or, when no stride after it is held, once the data time is
//!   [`TimeMerge::max_stride_wait_s`] past it (the walker stopped: no stride is coming);
//! - [`TimeMerge::finish`] releases everything that is left.
//!
//! Fixes stay in arrival order (a fix that goes back in time is the gate's to reject and count,
//! not the merger's to hide); a fix without a finite time is released at once (for the gate).
//! Sans-IO: time comes with the data.

use std::collections::VecDeque;

use crate::nav::StrideRecord;
use crate::types::GpsFix;

/// One item in the order the fusion needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Merged {
    /// A GPS fix.
    Fix(GpsFix),
    /// A stride from the navigator.
    Stride(StrideRecord),
}

/// The reorder buffer between the arrival order and the fusion's order (see the module docs).
#[derive(Clone, Debug)]
pub struct TimeMerge {
    max_fix_delay_s: f64,
    strides: VecDeque<StrideRecord>,
    fixes: VecDeque<GpsFix>,
    newest_fix_t_s: f64,
    fixes_seen: u64,
    now_t_s: f64,
    max_stride_wait_s: f64,
    released_stride_t_s: f64,
}

impl Default for TimeMerge {
    fn default() -> Self {
        Self::new(DEFAULT_MAX_FIX_DELAY_S)
    }
}

/// How long a stride waits for a fix after its time before it goes on without one, s (a phone's
/// fix comes within about a second of its time; strides come at about 1 per second).
pub const DEFAULT_MAX_FIX_DELAY_S: f64 = 1.5;

/// How long a fix waits (data time) for the stride after it before it goes on without one, s:
/// a slow stride (1.4 s) plus the navigator's latency in telling it (the end of the stance).
pub const DEFAULT_MAX_STRIDE_WAIT_S: f64 = 2.5;

impl TimeMerge {
    /// A merger whose strides wait at most `max_fix_delay_s` (data time) for a fix after them
    /// (a non-finite or negative value is taken as 0: strides never wait for time alone).
    pub fn new(max_fix_delay_s: f64) -> Self {
        Self {
            max_fix_delay_s: if max_fix_delay_s.is_finite() {
                max_fix_delay_s.max(0.0)
            } else {
                0.0
            },
            strides: VecDeque::new(),
            fixes: VecDeque::new(),
            newest_fix_t_s: f64::NEG_INFINITY,
            fixes_seen: 0,
            now_t_s: f64::NEG_INFINITY,
            max_stride_wait_s: DEFAULT_MAX_STRIDE_WAIT_S,
            released_stride_t_s: f64::NEG_INFINITY,
        }
    }

    /// The same merger whose fixes wait at most `s` (data time) for the stride after them (a
    /// non-finite or negative value is taken as 0: a fix never waits for a stride that is not
    /// held yet).
    #[must_use]
    pub fn with_max_stride_wait_s(mut self, s: f64) -> Self {
        self.max_stride_wait_s = if s.is_finite() { s.max(0.0) } else { 0.0 };
        self
    }

    /// The longest a fix waits for the stride after it, s.
    pub fn max_stride_wait_s(&self) -> f64 {
        self.max_stride_wait_s
    }

    /// The longest a stride waits for a fix, s.
    pub fn max_fix_delay_s(&self) -> f64 {
        self.max_fix_delay_s
    }

    /// Items held (strides + fixes).
    pub fn held(&self) -> usize {
        self.strides.len() + self.fixes.len()
    }

    /// Fixes received so far.
    pub fn fixes_seen(&self) -> u64 {
        self.fixes_seen
    }

    /// A stride from the navigator (navigator order: time never goes back).
    pub fn push_stride(&mut self, s: StrideRecord) {
        if s.t_s.is_finite() {
            self.now_t_s = self.now_t_s.max(s.t_s);
        }
        self.strides.push_back(s);
    }

    /// A fix from the phone.
    pub fn push_fix(&mut self, f: GpsFix) {
        self.fixes_seen += 1;
        if f.t_s.is_finite() {
            self.newest_fix_t_s = self.newest_fix_t_s.max(f.t_s);
        }
        self.fixes.push_back(f);
    }

    /// The data has reached `t_s` (e.g. the newest IMU sample's time), s.
    pub fn advance(&mut self, t_s: f64) {
        if t_s.is_finite() {
            self.now_t_s = self.now_t_s.max(t_s);
        }
    }

    fn stride_ready(&self, s: &StrideRecord) -> bool {
        self.fixes_seen == 0
            || !s.t_s.is_finite()
            || self.newest_fix_t_s > s.t_s
            || self.now_t_s - s.t_s >= self.max_fix_delay_s
    }

    fn next(&mut self, finishing: bool) -> Option<Merged> {
        if let Some(f) = self.fixes.front() {
            // After the stride at or after it; with no stride held, once the walker has
            // evidently stopped (or at the end). Held strides before the fix go first.
            let due = !f.t_s.is_finite()
                || f.t_s <= self.released_stride_t_s
                || (self.strides.is_empty()
                    && (finishing || self.now_t_s - f.t_s >= self.max_stride_wait_s));
            if due {
                return self.fixes.pop_front().map(Merged::Fix);
            }
        }
        let s = self.strides.front()?;
        if finishing || self.stride_ready(s) {
            if s.t_s.is_finite() {
                self.released_stride_t_s = self.released_stride_t_s.max(s.t_s);
            }
            return self.strides.pop_front().map(Merged::Stride);
        }
        None
    }

    /// The next item that may go to the fusion now, if any (call until `None`).
    pub fn pop(&mut self) -> Option<Merged> {
        self.next(false)
    }

    /// The next item at the end of the data: everything held comes out, in order.
    pub fn finish(&mut self) -> Option<Merged> {
        self.next(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stride(t: f64) -> StrideRecord {
        StrideRecord {
            t_s: t,
            position_m: [t, 0.0, 0.0],
            heading_rad: 0.0,
            sigma_m: [0.1; 3],
            activity: Default::default(),
            floor: Default::default(),
        }
    }

    fn fix(t: f64) -> GpsFix {
        GpsFix {
            t_s: t,
            lat_deg: 45.0,
            lon_deg: 7.0,
            alt_m: 200.0,
            h_acc_m: 4.0,
            velocity: None,
        }
    }

    fn times(items: &[Merged]) -> Vec<(char, f64)> {
        items
            .iter()
            .map(|m| match m {
                Merged::Fix(f) => ('F', f.t_s),
                Merged::Stride(s) => ('S', s.t_s),
            })
            .collect()
    }

    fn drain(m: &mut TimeMerge, out: &mut Vec<Merged>) {
        while let Some(x) = m.pop() {
            out.push(x);
        }
    }

    #[test]
    fn late_fixes_still_go_right_after_the_stride_after_them() {
        // The strides come first (the link is ahead of the phone's GPS): they wait.
        let mut m = TimeMerge::new(1.5);
        let mut out = Vec::new();
        m.push_fix(fix(0.5));
        drain(&mut m, &mut out);
        for t in [1.0, 2.0, 3.0] {
            m.push_stride(stride(t));
            m.advance(t);
            drain(&mut m, &mut out);
        }
        // Stride 1 waited 1.5 s of data time for a fix after it (none came), then went on,
        // and the fix before it right after it.
        assert_eq!(times(&out), vec![('S', 1.0), ('F', 0.5)]);
        m.push_fix(fix(2.5));
        drain(&mut m, &mut out);
        m.push_fix(fix(3.5));
        drain(&mut m, &mut out);
        assert_eq!(
            times(&out),
            vec![('S', 1.0), ('F', 0.5), ('S', 2.0), ('S', 3.0), ('F', 2.5)]
        );
        while let Some(x) = m.finish() {
            out.push(x);
        }
        assert_eq!(times(&out).last(), Some(&('F', 3.5)));
        assert_eq!(m.held(), 0);
    }

    #[test]
    fn a_standing_walkers_fixes_go_once_no_stride_can_be_coming() {
        let mut m = TimeMerge::new(1.5);
        let mut out = Vec::new();
        m.push_stride(stride(1.0));
        m.push_fix(fix(1.5));
        m.advance(2.0);
        drain(&mut m, &mut out);
        // Stride 1 went (a fix after it); the fix waits for the stride after it.
        assert_eq!(times(&out), vec![('S', 1.0)]);
        m.advance(1.5 + DEFAULT_MAX_STRIDE_WAIT_S - 0.1);
        drain(&mut m, &mut out);
        assert_eq!(out.len(), 1);
        m.advance(1.5 + DEFAULT_MAX_STRIDE_WAIT_S);
        drain(&mut m, &mut out);
        assert_eq!(times(&out), vec![('S', 1.0), ('F', 1.5)]);
        // A merger whose fixes do not wait for strides.
        let mut m = TimeMerge::new(1.5).with_max_stride_wait_s(f64::NAN);
        assert_eq!(m.max_stride_wait_s(), 0.0);
        m.push_fix(fix(3.0));
        m.advance(3.0);
        assert!(matches!(m.pop(), Some(Merged::Fix(_))));
    }

    #[test]
    fn without_gps_strides_go_at_once_and_time_order_is_what_a_batch_gives() {
        let mut m = TimeMerge::default();
        m.push_stride(stride(1.0));
        assert!(matches!(m.pop(), Some(Merged::Stride(_))));
        // Arrival order of a batch (all fixes, then all strides) gives the batch order.
        let mut b = TimeMerge::default();
        for t in [0.2, 1.5, 1.7, 9.0] {
            b.push_fix(fix(t));
        }
        for t in [1.0, 2.0, 3.0] {
            b.push_stride(stride(t));
        }
        let mut out = Vec::new();
        while let Some(x) = b.finish() {
            out.push(x);
        }
        assert_eq!(
            times(&out),
            vec![
                ('S', 1.0),
                ('F', 0.2),
                ('S', 2.0),
                ('F', 1.5),
                ('F', 1.7),
                ('S', 3.0),
                ('F', 9.0)
            ]
        );
    }

    #[test]
    fn a_fix_going_back_in_time_is_passed_on_for_the_gate_to_reject() {
        let mut m = TimeMerge::default();
        m.push_fix(fix(5.0));
        m.push_fix(fix(f64::NAN));
        m.push_stride(stride(6.0));
        let mut out = Vec::new();
        drain(&mut m, &mut out);
        // Stride 6 waits for a fix after it; the fixes wait for stride 6.
        assert!(out.is_empty());
        m.push_fix(fix(2.0));
        m.push_stride(stride(7.0));
        drain(&mut m, &mut out);
        assert!(out.is_empty());
        while let Some(x) = m.finish() {
            out.push(x);
        }
        let t = times(&out);
        assert_eq!(t[0], ('S', 6.0));
        assert_eq!(t[1], ('F', 5.0));
        assert!(t[2].0 == 'F' && t[2].1.is_nan());
        // The late fix keeps its arrival order: the gate sees it after the fix at 5 s and
        // rejects it as out of order.
        assert_eq!(t[3], ('F', 2.0));
        assert_eq!(t[4], ('S', 7.0));
        assert_eq!(t.len(), 5);
    }
}
