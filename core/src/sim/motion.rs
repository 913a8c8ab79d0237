//! The foot's rigid-body motion: foot flat, heel-off about the ball of the foot, swing,
//! heel strike and loading about the heel, written on jets so that velocity, acceleration and
//! angular rate are analytic.
//!
//! Frames: navigation ENU (z up); foot frame x forward (toe), y left, z up, with its origin at
//! the module. Foot attitude `R = Rz(yaw) Ry(pitch) Rx(roll)`; positive pitch is toe down
//! (heel up).

use super::force::LoadShape;
use super::jet::{pulse, rotate_zyx, step, step_late, Jet, Jet3};
use crate::types::STANDARD_GRAVITY_MPS2;

/// Where the foot rests during a foot-flat phase: the module's position and the foot heading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pose {
    /// Module position, ENU, m.
    pub pos: [f64; 3],
    /// Foot heading (yaw about up, from east towards north), rad.
    pub heading_rad: f64,
}

/// Contact points of the foot relative to the module, in the foot frame, m.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FootGeometry {
    /// Heel contact point.
    pub heel_f: [f64; 3],
    /// Ball of the foot (pivot during heel-off).
    pub ball_f: [f64; 3],
}

impl FootGeometry {
    /// Geometry scaled from the walker's height: module 7 cm above the ground over the heel,
    /// ball at 0.73 x foot length (0.15 x height) in front of the heel.
    pub(crate) fn for_height(height_m: f64) -> Self {
        let k = height_m / 1.75;
        let foot = 0.15 * height_m;
        Self {
            heel_f: [0.0, 0.0, -0.07 * k],
            ball_f: [0.73 * foot, 0.0, -0.07 * k],
        }
    }
}

/// One foot move (heel-off to foot flat) and the foot-flat phase after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct StrideMotion {
    /// Heel-off begins (end of the previous foot flat), s.
    pub t_heel_off: f64,
    /// Toe-off (the ball leaves the ground), s.
    pub t_toe_off: f64,
    /// Heel strike, s.
    pub t_heel_strike: f64,
    /// Foot flat begins, s.
    pub t_foot_flat: f64,
    /// Foot flat ends (next heel-off or end of the walk), s.
    pub t_flat_end: f64,
    /// Pose before the move.
    pub from: Pose,
    /// Pose after the move.
    pub to: Pose,
    /// Pitch at toe-off, rad (toe down).
    pub pitch_toe_off_rad: f64,
    /// Peak dorsiflexion before heel strike, rad (positive number; pitch goes negative).
    pub pitch_heel_strike_rad: f64,
    /// Extra swing lift, m.
    pub lift_m: f64,
    /// Peak roll in swing, rad.
    pub roll_rad: f64,
}

/// Kinematics of the module at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Kinematics {
    /// Position, ENU, m.
    pub pos: [f64; 3],
    /// Velocity, ENU, m/s.
    pub vel: [f64; 3],
    /// Attitude roll, pitch, yaw of the foot frame, rad.
    pub rpy: [f64; 3],
    /// Specific force in the foot frame, m/s^2.
    pub specific_force_f: [f64; 3],
    /// Angular rate in the foot frame, rad/s.
    pub omega_f: [f64; 3],
    /// Heel sensor load, 0..1.
    pub heel_load: f64,
    /// Toe sensor load, 0..1.
    pub toe_load: f64,
}

/// The toe-down rise ends this fraction of the swing after toe-off.
const RISE_AFTER_TOE_OFF: f64 = 0.12;
/// The toe-up fall starts this fraction of the heel-off before toe-off.
const FALL_BEFORE_TOE_OFF: f64 = 0.12;
/// The toe-up fall ends this fraction of the swing before heel strike.
const FALL_END_BEFORE_STRIKE: f64 = 0.0;
/// The heel rocker (toe-down after heel strike) starts this fraction of the swing before it.
const ROCKER_BEFORE_STRIKE: f64 = 0.10;
/// Time warp of the heel-off rotation (1 = symmetric smooth step; larger = rate peaks later).
const HEEL_OFF_WARP: f64 = 1.3;

/// The whole walk's motion.
#[derive(Clone, Debug)]
pub(crate) struct Motion {
    /// Foot geometry.
    pub geom: FootGeometry,
    /// Start pose (still period).
    pub start: Pose,
    /// The foot moves in time order.
    pub strides: Vec<StrideMotion>,
    /// End of the walk (end of the last foot flat), s.
    pub end_s: f64,
    /// How the foot loads the force sensors.
    pub load: LoadShape,
}

impl Motion {
    /// Index of the stride whose span `[t_heel_off, t_flat_end)` holds `t`, or `None` before the
    /// first heel-off.
    pub(crate) fn stride_at(&self, t: f64) -> Option<usize> {
        let n = self.strides.partition_point(|s| s.t_heel_off <= t);
        n.checked_sub(1)
    }

    /// Kinematics at time `t`, s.
    pub(crate) fn eval(&self, t: f64) -> Kinematics {
        match self.stride_at(t) {
            None => still(self.start, self.load.heel_flat, self.load.toe_flat),
            Some(i) => {
                let s = &self.strides[i];
                let (heel, toe) = loads(s, t, &self.load);
                if t >= s.t_foot_flat {
                    still(s.to, heel, toe)
                } else {
                    let mut k = self.moving(s, t);
                    k.heel_load = heel;
                    k.toe_load = toe;
                    k
                }
            }
        }
    }

    fn moving(&self, s: &StrideMotion, t: f64) -> Kinematics {
        let move_s = s.t_foot_flat - s.t_heel_off;
        let swing_s = s.t_heel_strike - s.t_toe_off;
        let yaw = Jet::c(s.from.heading_rad)
            + step(t, s.t_heel_off, move_s) * (s.to.heading_rad - s.from.heading_rad);
        // Pitch = toe-down rise (accelerating through heel-off) - toe-up fall (swing) + the
        // heel rocker after heel strike. The steps overlap around toe-off and heel strike so
        // that the rate reverses sharply there, as a real foot's does; the fall ends before
        // heel strike so that pitch <= 0 while the heel is pinned, and starts so late that
        // pitch >= 0 while the ball is pinned.
        let roll_off_s = s.t_toe_off - s.t_heel_off;
        let rise_end = s.t_toe_off + RISE_AFTER_TOE_OFF * swing_s;
        let fall_start = s.t_toe_off - FALL_BEFORE_TOE_OFF * roll_off_s;
        let fall_end = s.t_heel_strike - FALL_END_BEFORE_STRIKE * swing_s;
        let rocker_start = s.t_heel_strike - ROCKER_BEFORE_STRIKE * swing_s;
        let a1 = s.pitch_toe_off_rad;
        let a3 = s.pitch_heel_strike_rad;
        let pitch = step_late(t, s.t_heel_off, rise_end - s.t_heel_off, HEEL_OFF_WARP) * a1
            - step(t, fall_start, fall_end - fall_start) * (a1 + a3)
            + step(t, rocker_start, s.t_foot_flat - rocker_start) * a3;
        let roll = pulse(t, s.t_toe_off, s.t_toe_off + 0.5 * swing_s, s.t_heel_strike) * s.roll_rad;
        let sigma = step(t, s.t_toe_off, swing_s);
        let lift = pulse(t, s.t_toe_off, s.t_toe_off + 0.4 * swing_s, s.t_heel_strike) * s.lift_m;

        // Ball pinned where it stood before the move; heel pinned where it lands.
        let ball_a = add(s.from.pos, rot_z(s.from.heading_rad, self.geom.ball_f));
        let heel_b = add(s.to.pos, rot_z(s.to.heading_rad, self.geom.heel_f));
        let rb = rotate_zyx(roll, pitch, yaw, self.geom.ball_f);
        let rh = rotate_zyx(roll, pitch, yaw, self.geom.heel_f);
        let one = Jet::c(1.0);
        let mut p: Jet3 = [Jet::c(0.0); 3];
        for i in 0..3 {
            let a = Jet::c(ball_a[i]) - rb[i];
            let c = Jet::c(heel_b[i]) - rh[i];
            p[i] = (one - sigma) * a + sigma * c;
        }
        p[2] = p[2] + lift;

        // Specific force f = R^T (a - g), g = (0, 0, -g0).
        let acc = [p[0].dd, p[1].dd, p[2].dd + STANDARD_GRAVITY_MPS2];
        let (r, pt, y) = (roll.v, pitch.v, yaw.v);
        let f = rot_zyx_t([r, pt, y], acc);
        // Body rates of ZYX Euler angles.
        let (sr, cr) = r.sin_cos();
        let (sp, cp) = pt.sin_cos();
        let omega = [
            roll.d - yaw.d * sp,
            pitch.d * cr + yaw.d * cp * sr,
            -pitch.d * sr + yaw.d * cp * cr,
        ];
        Kinematics {
            pos: [p[0].v, p[1].v, p[2].v],
            vel: [p[0].d, p[1].d, p[2].d],
            rpy: [r, pt, y],
            specific_force_f: f,
            omega_f: omega,
            heel_load: 0.0,
            toe_load: 0.0,
        }
    }
}

fn still(pose: Pose, heel: f64, toe: f64) -> Kinematics {
    Kinematics {
        pos: pose.pos,
        vel: [0.0; 3],
        rpy: [0.0, 0.0, pose.heading_rad],
        specific_force_f: [0.0, 0.0, STANDARD_GRAVITY_MPS2],
        omega_f: [0.0; 3],
        heel_load: heel,
        toe_load: toe,
    }
}

/// Force-sensor loads (0..1) over one stride span, shaped by the profile's levels: the heel
/// unloads at heel-off and loads from heel strike (peak, then the flat level); the toe loads
/// at foot flat (or at initial contact for a forefoot striker), peaks at push-off and unloads
/// at toe-off.
fn loads(s: &StrideMotion, t: f64, shape: &LoadShape) -> (f64, f64) {
    let roll_off = s.t_toe_off - s.t_heel_off;
    let loading = s.t_foot_flat - s.t_heel_strike;
    let flat = s.t_flat_end - s.t_foot_flat;
    let heel = if t < s.t_heel_strike {
        shape.heel_flat * (1.0 - step(t, s.t_heel_off, 0.25 * roll_off).v)
    } else {
        let up = 0.5 * loading;
        let relax_end = s.t_foot_flat + 0.5 * flat.max(1e-3);
        shape.heel_flat * step(t, s.t_heel_strike, up).v
            + (shape.heel_peak - shape.heel_flat)
                * pulse(t, s.t_heel_strike, s.t_heel_strike + up, relax_end).v
    };
    let toe_on = if shape.toe_from_strike {
        s.t_heel_strike
    } else {
        s.t_foot_flat
    };
    let toe = if t < s.t_toe_off {
        let peak = s.t_heel_off + 0.6 * roll_off;
        (shape.toe_flat
            + (shape.toe_peak - shape.toe_flat) * step(t, s.t_heel_off, peak - s.t_heel_off).v)
            * (1.0 - step(t, peak, s.t_toe_off - peak).v)
    } else if t < toe_on {
        0.0
    } else {
        shape.toe_flat * step(t, toe_on, (0.5 * flat).clamp(1e-3, 0.06)).v
    };
    (heel, toe)
}

/// `Rz(yaw) v` for a horizontal rotation.
pub(crate) fn rot_z(yaw: f64, v: [f64; 3]) -> [f64; 3] {
    let (s, c) = yaw.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

/// `(Rz(y) Ry(p) Rx(r))^T v`.
pub(crate) fn rot_zyx_t(rpy: [f64; 3], v: [f64; 3]) -> [f64; 3] {
    let (sr, cr) = rpy[0].sin_cos();
    let (sp, cp) = rpy[1].sin_cos();
    let (sy, cy) = rpy[2].sin_cos();
    // Rz^T
    let (x1, y1, z1) = (cy * v[0] + sy * v[1], -sy * v[0] + cy * v[1], v[2]);
    // Ry^T
    let (x2, y2, z2) = (cp * x1 - sp * z1, y1, sp * x1 + cp * z1);
    // Rx^T
    [x2, cr * y2 + sr * z2, -sr * y2 + cr * z2]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
