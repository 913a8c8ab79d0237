//! The evaluation on the real recordings, as `plasys eval` runs it (skipped with a message
//! when the datasets folder is absent).

use plasys_core::nav::NavConfig;
use plasys_eval::real;

#[test]
fn footprint_walks_loops_and_mocap_score_against_their_truths() {
    let dir = plasys_eval::datasets_dir(None);
    if !dir.join("gdins-microstrain-gcp").exists() {
        println!("SKIPPED: datasets folder {} not found", dir.display());
        return;
    }
    let mut seen = Vec::new();
    let r = real::evaluate(&dir, &NavConfig::default(), |m| seen.push(m.to_owned()))
        .expect("evaluates");
    assert!(r.missing.is_empty(), "missing: {:?}", r.missing);
    // README accuracy table: format A exact on 9/9, 0.88 % mean distance error; x-io loops
    // close within 0.5 %; gaitmap within 0.4 %.
    assert!(r.footprints_a_count >= 9, "{}", r.footprints_a_count);
    assert_eq!(r.footprints_a_exact_strides, r.footprints_a_count);
    assert!(
        r.footprints_a_mean_abs_distance_error_pct < 2.0,
        "{}",
        r.footprints_a_mean_abs_distance_error_pct
    );
    assert_eq!(r.xio.len(), 2);
    for x in &r.xio {
        assert!(
            x.closure_pct_of_distance < 1.0,
            "{}: {}",
            x.name,
            x.closure_pct_of_distance
        );
    }
    assert_eq!(r.mocap.len(), 2);
    for m in &r.mocap {
        assert!(
            m.distance_error_pct.abs() < 2.0,
            "{}: {}",
            m.foot,
            m.distance_error_pct
        );
    }
    assert!(seen.len() >= 13, "{seen:?}");
}
