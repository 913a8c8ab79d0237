//! The heading experiment measures the navigator's yaw error, not its own artefacts.

use plasys_core::nav::NavConfig;
use plasys_core::sim::{simulate, Gait, GyroErrorSources, LowPass, Scenario, WalkSpec};
use plasys_eval::heading::yaw_trace;

fn loop_walk(errors: bool, impacts: bool) -> plasys_core::sim::SimWalk {
    let mut spec = WalkSpec::new(Scenario::Loop, 120.0, Gait::Normal, 11);
    spec.low_pass = LowPass::None;
    spec.gps = false;
    spec.sensor_errors = errors;
    spec.gyro_errors = GyroErrorSources::NONE;
    if !impacts {
        spec.impact_scale = 0.0;
    }
    simulate(&spec).expect("valid spec")
}

/// Ideal signals: the yaw error is measured at every foot-flat and stays near zero; a
/// perfect gyroscope with the heel-strike impacts point-sampled (no low-pass) drifts more than
/// without them.
#[test]
fn yaw_error_is_near_zero_on_ideal_signals_and_impacts_add_to_it() {
    let cfg = NavConfig::default();
    let ideal = loop_walk(false, false);
    let (trace, s) = yaw_trace(&ideal, &cfg).expect("navigates");
    assert_eq!(s.strides, ideal.truth.strides);
    assert_eq!(
        trace.len(),
        ideal.truth.strides as usize,
        "one point per foot-flat"
    );
    let worst = trace.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    assert!(
        worst.to_degrees() < 0.3,
        "ideal: {:.3} deg",
        worst.to_degrees()
    );
    let rms = |w: &plasys_core::sim::SimWalk| {
        let (t, _) = yaw_trace(w, &cfg).expect("navigates");
        (t.iter().map(|p| p.1 * p.1).sum::<f64>() / t.len() as f64).sqrt()
    };
    let with = rms(&loop_walk(true, true));
    let without = rms(&loop_walk(true, false));
    assert!(with > without, "impacts {with} rad vs none {without} rad");
}
