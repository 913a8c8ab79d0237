//! The simulator's physics is self-consistent: strapdown integration of the ideal signals with
//! zero-velocity resets during the true stance periods gives back the true path.

use nalgebra::{UnitQuaternion, Vector3};
use plasys_core::sim::{simulate, Gait, Scenario, SimWalk, WalkSpec};
use plasys_core::types::STANDARD_GRAVITY_MPS2;

/// Integrates `walk.ideal` from the true initial attitude; returns the module position at the
/// start of each true stance (`[e, n, u]`).
fn integrate_ideal(walk: &SimWalk) -> Vec<[f64; 3]> {
    let truth = &walk.truth;
    let mut q = UnitQuaternion::from_rotation_matrix(&truth.initial_nav_from_sensor());
    let g = Vector3::new(0.0, 0.0, STANDARD_GRAVITY_MPS2);
    let (mut v, mut p) = (Vector3::zeros(), Vector3::zeros());
    let mut at_stance = vec![[0.0; 3]];
    let mut next = 1;
    for k in 1..walk.ideal.len() {
        let (s0, s1) = (&walk.ideal[k - 1], &walk.ideal[k]);
        let dt = s1.t_s - s0.t_s;
        let w0 = Vector3::from(s0.gyro_rad_s);
        let w1 = Vector3::from(s1.gyro_rad_s);
        let a0 = q * Vector3::from(s0.accel_mps2) - g;
        // Second-order rotation vector with the coning term.
        let phi = (w0 + w1) * (0.5 * dt) + w0.cross(&w1) * (dt * dt / 12.0);
        q *= UnitQuaternion::from_scaled_axis(phi);
        let a1 = q * Vector3::from(s1.accel_mps2) - g;
        let v1 = v + (a0 + a1) * (0.5 * dt);
        p += (v + v1) * (0.5 * dt);
        v = v1;
        if truth.in_stance(s1.t_s) {
            v = Vector3::zeros();
        }
        while next < truth.stance_s.len() && s1.t_s >= truth.stance_s[next][0] {
            at_stance.push([p.x, p.y, p.z]);
            next += 1;
        }
    }
    at_stance
}

/// Largest error of the integrated stance positions, as a fraction of the walked distance.
fn worst_relative_error(walk: &SimWalk) -> f64 {
    let est = integrate_ideal(walk);
    let truth = &walk.truth;
    assert_eq!(
        est.len(),
        truth.stride_positions_m.len(),
        "one position per stance"
    );
    let mut worst: f64 = 0.0;
    for (e, t) in est.iter().zip(&truth.stride_positions_m) {
        let d = ((e[0] - t[1]).powi(2) + (e[1] - t[2]).powi(2) + (e[2] - t[3]).powi(2)).sqrt();
        worst = worst.max(d);
    }
    worst / truth.distance_m
}

#[test]
fn integrating_ideal_signals_gives_back_the_true_path_for_every_scenario_and_gait() {
    for scenario in Scenario::ALL {
        for gait in Gait::ALL {
            let distance = match scenario {
                Scenario::Outdoor => 150.0,
                Scenario::Loop => 25.0,
                _ => 15.0,
            };
            let mut spec = WalkSpec::new(scenario, distance, gait, 7);
            spec.still_s = 1.0;
            spec.gps = false;
            let walk = simulate(&spec).expect("valid spec");
            let err = worst_relative_error(&walk);
            println!(
                "{scenario}/{gait}: worst stance position error {:.4} % of {:.1} m",
                100.0 * err,
                walk.truth.distance_m
            );
            assert!(
                err < 0.005,
                "{scenario}/{gait}: {:.3} % of distance",
                100.0 * err
            );
        }
    }
}
