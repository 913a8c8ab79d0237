//! Force sensors never make navigation worse: on every member of the simulator's force-sensor
//! family (load profiles, walker weights, sensor behaviours) the default detector with the
//! force sensors counts the same strides and measures the same distance as without them.

use plasys_core::nav::calib::StillCalibrator;
use plasys_core::nav::stance::{FsrHealth, StanceDetector};
use plasys_core::nav::{navigate, NavConfig, StanceKind};
use plasys_core::sim::{
    simulate, ForceBehaviour, ForceModel, Gait, LoadProfile, Scenario, WalkSpec,
};

fn walk(model: ForceModel, gait: Gait, seed: u64) -> plasys_core::sim::SimWalk {
    let mut spec = WalkSpec::new(Scenario::Straight, 10.0, gait, seed);
    spec.force_model = model;
    simulate(&spec).expect("valid spec")
}

#[test]
fn with_force_sensors_never_worse_than_without_on_every_profile_and_gait() {
    let cfg = NavConfig::default();
    for (name, model) in ForceModel::family() {
        for (gi, gait) in [Gait::Slow, Gait::Normal, Gait::Fast]
            .into_iter()
            .enumerate()
        {
            let w = walk(model, gait, 900 + gi as u64);
            let with = navigate(&cfg, &w.samples).expect("navigates");
            let mut bare = w.samples.clone();
            for s in &mut bare {
                s.fsr_heel = None;
                s.fsr_toe = None;
            }
            let without = navigate(&cfg, &bare).expect("navigates");
            assert_eq!(
                with.strides, w.truth.strides,
                "{name} {gait}: strides with force sensors"
            );
            assert_eq!(
                without.strides, w.truth.strides,
                "{name} {gait}: strides IMU only"
            );
            let err = |d: f64| 100.0 * (d - w.truth.distance_m).abs() / w.truth.distance_m;
            assert!(
                err(with.distance_m) <= err(without.distance_m) + 0.1,
                "{name} {gait}: {:.2} % with vs {:.2} % without",
                err(with.distance_m),
                err(without.distance_m)
            );
        }
    }
}

/// The thesis's detector (b) on a heel-to-toe roll: both sensors sit near 10 % of their peak
/// in mid-stance, which is still contact (above the unloaded level), so (b) keeps every stride.
#[test]
fn contact_is_above_the_unloaded_level_not_above_the_middle() {
    for behaviour in [
        ForceBehaviour::Nominal,
        ForceBehaviour::Inverted,
        ForceBehaviour::GainSpread,
    ] {
        let model = ForceModel {
            profile: LoadProfile::HeelToeRoll,
            weight: 1.0,
            behaviour,
        };
        let w = walk(model, Gait::Normal, 77);
        let cfg = NavConfig {
            stance: StanceKind::Fsr,
            ..NavConfig::default()
        };
        let s = navigate(&cfg, &w.samples).expect("navigates");
        assert_eq!(s.strides, w.truth.strides, "{behaviour:?}");
    }
}

/// The force sensors are used (healthy) when they follow the gait, and judged failed when one
/// is dead and the other stuck.
#[test]
fn healthy_and_failed_sensors_are_told_apart() {
    let health = |model: ForceModel| {
        let w = walk(model, Gait::Normal, 5);
        let c = NavConfig::default().calib;
        let mut cal = StillCalibrator::new(c.min_still_s, c.gyro_dev_rad_s, c.accel_dev_mps2);
        let calib = w
            .samples
            .iter()
            .find_map(|s| cal.push(s))
            .expect("a still period");
        let params = NavConfig::default().stance_params;
        let mut det = StanceDetector::new(StanceKind::Adaptive, &params, &calib);
        let mut out = Vec::new();
        for s in &w.samples {
            det.push(s, &mut out);
        }
        det.fsr_health()
    };
    let roll = ForceModel {
        profile: LoadProfile::HeelToeRoll,
        ..ForceModel::default()
    };
    assert_eq!(health(roll), FsrHealth::Healthy);
    for b in [
        ForceBehaviour::Inverted,
        ForceBehaviour::Temperature,
        ForceBehaviour::HeelDead,
        ForceBehaviour::ToeStuck,
    ] {
        assert_eq!(
            health(ForceModel {
                behaviour: b,
                ..roll
            }),
            FsrHealth::Healthy,
            "{b:?}"
        );
    }
    // Both channels flat: the detector falls back to the IMU.
    let w = walk(roll, Gait::Normal, 5);
    let flat: Vec<_> = w
        .samples
        .iter()
        .map(|s| plasys_core::ImuSample {
            fsr_heel: Some(12.0),
            fsr_toe: Some(700.0),
            ..*s
        })
        .collect();
    let c = NavConfig::default().calib;
    let mut cal = StillCalibrator::new(c.min_still_s, c.gyro_dev_rad_s, c.accel_dev_mps2);
    let calib = flat
        .iter()
        .find_map(|s| cal.push(s))
        .expect("a still period");
    let mut det = StanceDetector::new(
        StanceKind::Adaptive,
        &NavConfig::default().stance_params,
        &calib,
    );
    let mut out = Vec::new();
    for s in &flat {
        det.push(s, &mut out);
    }
    assert_eq!(det.fsr_health(), FsrHealth::Failed);
}
