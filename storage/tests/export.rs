//! Export (GPX, GeoJSON, CSV) and plots of stored trips, read back with the same crates.

mod common;

use common::*;
use plasys_core::nav::Method;
use plasys_storage::export::{self, ExportOptions, GeoOrigin};
use plasys_storage::{plot, Database, StorageError};

fn db_with_trip() -> (tempfile::TempDir, Database, i64) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let id = finished_trip(&mut db, 1_700_000_000.0, 20, 15);
    (dir, db, id)
}

#[test]
fn gpx_round_trips_with_times_and_gps_anchor() {
    let (_d, mut db, id) = db_with_trip();
    let input = export::load_input(&mut db, id, None).expect("input");
    let mut buf = Vec::new();
    export::write_gpx(&input, &ExportOptions::default(), &mut buf).expect("gpx");
    let doc = gpx::read(buf.as_slice()).expect("valid GPX");
    assert_eq!(doc.version, gpx::GpxVersion::Gpx11);
    assert_eq!(doc.tracks.len(), 2, "path + GPS fixes");
    let pts = &doc.tracks[0].segments[0].points;
    assert_eq!(pts.len(), 15 + 1, "start + one point per stride");
    // Times: started_at + t_s.
    let t0: time::OffsetDateTime = pts[0].time.expect("time").into();
    assert_eq!(t0.unix_timestamp(), 1_700_000_000);
    let t5: time::OffsetDateTime = pts[5].time.expect("time").into();
    let want = 1_700_000_000.0 + summary(Method::Ekf, 15).track[4].t_s;
    assert!(((t5.unix_timestamp_nanos() as f64) / 1e9 - want).abs() < 1e-3);
    // The start is within a couple of metres of the GPS fix (the fix is at t = 0.5 s, before
    // the first stance, so the anchor sits a fraction of the first stride from the start).
    let p0 = pts[0].point();
    assert!((p0.y() - 48.0).abs() < 3.0 / 111_000.0, "lat off");
    assert!((p0.x() - 11.0).abs() < 3.0 / 74_000.0, "lon off");
    // Consecutive points are about a stride apart on the ground.
    let (a, b) = (pts[3].point(), pts[4].point());
    let de = (b.x() - a.x()) * 111_320.0 * 48f64.to_radians().cos();
    let dn = (b.y() - a.y()) * 111_132.0;
    let d = de.hypot(dn);
    assert!((d - 1.4).abs() < 0.05, "stride on the map {d} m");
}

#[test]
fn geojson_has_line_and_stride_points() {
    let (_d, mut db, id) = db_with_trip();
    let input = export::load_input(&mut db, id, None).expect("input");
    let mut buf = Vec::new();
    export::write_geojson(&input, &ExportOptions::default(), &mut buf).expect("geojson");
    let text = String::from_utf8(buf).expect("utf8");
    let gj: geojson::GeoJson = text.parse().expect("valid GeoJSON");
    let geojson::GeoJson::FeatureCollection(fc) = gj else {
        panic!("not a collection")
    };
    assert_eq!(fc.features.len(), 1 + 15);
    let line = &fc.features[0];
    match &line.geometry.as_ref().expect("geometry").value {
        geojson::Value::LineString(c) => assert_eq!(c.len(), 16),
        other => panic!("{other:?}"),
    }
    let props = line.properties.as_ref().expect("props");
    assert_eq!(props["strides"], 15);
    assert_eq!(props["method"], "ekf");
    let p = fc.features[3].properties.as_ref().expect("props");
    assert_eq!(p["kind"], "stride");
    assert!(p["sigma_e_m"].as_f64().expect("sigma") > 0.0);
}

#[test]
fn csv_per_stride_and_origin_when_no_gps() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let id = w.trip_id();
    w.push_frame(0.0, &[1, 2, 3]).expect("frame");
    w.finish(&summary(Method::StepsThesis, 7), 1.7e9 + 10.0)
        .expect("finish");
    let input = export::load_input(&mut db, id, None).expect("input");

    // No GPS and no origin: GPX is refused with a request for an origin.
    let err =
        export::write_gpx(&input, &ExportOptions::default(), Vec::new()).expect_err("no anchor");
    assert!(
        matches!(err, StorageError::InvalidRequest(ref m) if m.contains("origin")),
        "{err}"
    );
    // CSV still works, with empty geo columns.
    let mut buf = Vec::new();
    export::write_csv_strides(&input, &ExportOptions::default(), &mut buf).expect("csv");
    let mut r = csv::Reader::from_reader(buf.as_slice());
    let rows: Vec<csv::StringRecord> = r.records().collect::<Result<_, _>>().expect("rows");
    assert_eq!(rows.len(), 7);
    assert_eq!(&rows[0][10], "");
    let want = summary(Method::StepsThesis, 7).track;
    let e: f64 = rows[6][2].parse().expect("e_m");
    assert!((e - want[6].position_m[0]).abs() < 1e-3);

    // With an origin and a bearing of 0 (initial heading north), x becomes north.
    let opts = ExportOptions {
        origin: Some(GeoOrigin {
            lat_deg: 40.0,
            lon_deg: -3.0,
            alt_m: 650.0,
        }),
        initial_bearing_deg: Some(0.0),
        ..Default::default()
    };
    let mut buf = Vec::new();
    export::write_gpx(&input, &opts, &mut buf).expect("gpx with origin");
    let doc = gpx::read(buf.as_slice()).expect("gpx");
    let pts = &doc.tracks[0].segments[0].points;
    assert_eq!(pts[0].point().y(), 40.0);
    let last = pts.last().expect("last").point();
    let north = (last.y() - 40.0) * 111_035.0;
    assert!((north - want[6].position_m[0]).abs() < 0.1, "{north}");
}

#[test]
fn trip_without_track_asks_for_reprocessing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut db = Database::open(dir.path().join("t.db")).expect("open");
    let mut w = db.start_trip(&new_trip(1.7e9)).expect("start");
    let id = w.trip_id();
    w.push_frame(0.0, &[1]).expect("frame");
    w.interrupt().expect("interrupt");
    let err = export::load_input(&mut db, id, None)
        .err()
        .expect("no track");
    assert!(err.to_string().contains("reprocess"), "{err}");
}

#[test]
fn plots_svg_and_png() {
    let (dir, mut db, id) = db_with_trip();
    let track = db.latest_track(id).expect("t").expect("track");
    let svg = plot::plot_svg_string(&track).expect("svg");
    assert!(svg.starts_with("<svg"));
    assert!(
        svg.contains("<polyline") || svg.contains("<path"),
        "path drawn"
    );
    assert!(svg.contains("1-sigma") && svg.contains("start") && svg.contains("end"));
    // Scale bar label for a ~25 m wide track.
    assert!(svg.contains("\n5 m\n"), "scale bar label");
    let png = dir.path().join("t.png");
    plot::plot_to_file(&track, &png).expect("png");
    let bytes = std::fs::read(&png).expect("read png");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert!(bytes.len() > 10_000, "png is {} bytes", bytes.len());
    let bad = dir.path().join("t.jpg");
    assert!(matches!(
        plot::plot_to_file(&track, &bad),
        Err(StorageError::InvalidRequest(_))
    ));
}

#[test]
#[ignore = "writes /tmp/plasys-plot.svg for a look"]
fn dump_plot() {
    let (_dir, mut db, id) = db_with_trip();
    let track = db.latest_track(id).expect("t").expect("track");
    plot::plot_to_file(&track, std::path::Path::new("/tmp/plasys-plot.svg")).expect("svg");
    plot::plot_to_file(&track, std::path::Path::new("/tmp/plasys-plot.png")).expect("png");
}
