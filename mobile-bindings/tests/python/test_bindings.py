"""Tests of the Python bindings against the host-built library (run by test-bindings.sh)."""

import threading
import xml.etree.ElementTree as ET

import pytest

import plasys_mobile as pm


def simulated(distance_m, pace, seed=1, feed_gps=True, gps_until_s=None):
    return pm.ModuleSource.SIMULATED(
        pm.SimulatedWalk(
            distance_m=distance_m,
            seed=seed,
            pace=pace,
            feed_gps=feed_gps,
            faults=pm.SimulatedFaults(loss_pct=0.0, disconnect_at_s=[], disconnect_for_s=[]),
            gps_until_s=gps_until_s,
        )
    )


class Recorder(pm.LiveTripListener):
    """Keeps every update (called from the Rust listener thread)."""

    def __init__(self):
        self.lock = threading.Lock()
        self.events = []

    def _add(self, kind, value):
        with self.lock:
            self.events.append((kind, value))

    def on_position(self, position):
        self._add("position", position)

    def on_step(self, step):
        self._add("step", step)

    def on_link_status(self, status):
        self._add("link", status)

    def on_gps_fix(self, fix):
        self._add("gps", fix)

    def on_gps_status(self, status):
        self._add("gps_status", status)

    def of(self, kind):
        with self.lock:
            return [v for k, v in self.events if k == kind]


def test_simulated_trip_end_to_end(tmp_path):
    with pm.open(str(tmp_path)) as p:
        listener = Recorder()
        trip = p.start_live_trip(simulated(12.0, 40.0), listener)
        assert trip.wait_walk_finished(120.0)
        summary = trip.stop()
        links = [s.phase for s in listener.of("link")]
        assert links[0].is_connecting()
        assert links[1].is_streaming()
        positions = listener.of("position")
        assert len(positions) > 10
        assert all(a.t_s <= b.t_s for a, b in zip(positions, positions[1:]))
        steps = [s.steps for s in listener.of("step")]
        assert all(a < b for a, b in zip(steps, steps[1:])) and len(steps) >= 4
        assert steps[-1] == summary.nav.steps
        # The stored distance is the last one the listener saw.
        assert positions[-1].distance_m == summary.nav.distance_m
        assert 9.0 < summary.nav.distance_m < 15.0
        assert listener.of("gps")

        listed = p.list_trips(0, 10)
        assert [t.trip_id for t in listed] == [summary.trip_id]
        assert listed[0].status == pm.TripStatus.FINISHED
        assert listed[0].distance_m == pytest.approx(summary.nav.distance_m, abs=1e-9)
        track = p.track(summary.trip_id, pm.ExportOptions())
        assert track.placed and track.points[-1].lat_deg is not None
        gpx = p.export_trip(summary.trip_id, pm.ExportFormat.GPX, pm.ExportOptions())
        root = ET.fromstring(gpx)
        assert root.tag.endswith("gpx")
        assert len(root.findall(".//{*}trkpt")) >= len(track.points)
        out = tmp_path / "trip.csv"
        p.export_trip_to_file(summary.trip_id, pm.ExportFormat.CSV, str(out), pm.ExportOptions())
        assert len(out.read_text().splitlines()) == len(track.points) + 1
        assert p.plot_png(summary.trip_id, None)[:4] == b"\x89PNG"
        re = p.reprocess_trip(summary.trip_id, pm.NavMethod.INS_ZUPT)
        assert re.method == pm.NavMethod.INS_ZUPT
        assert len(p.trip(summary.trip_id).tracks) == 2


def test_errors_are_typed_with_readable_messages(tmp_path):
    with pm.open(str(tmp_path)) as p:
        with pytest.raises(pm.PlasysError.TripNotFound) as e:
            p.trip(424242)
        assert str(e.value) == "trip 424242 not found"
        with pytest.raises(pm.PlasysError.InvalidInput) as e:
            p.list_trips(0, 0)
        assert str(e.value) == "invalid input: page size must be 1..=10000, got 0"
        with pytest.raises(pm.PlasysError.InvalidInput) as e:
            p.start_live_trip(simulated(-5.0, 10.0), Recorder())
        assert str(e.value).startswith("invalid input: the simulator refused the walk")
    other = tmp_path / "other"
    other.mkdir()
    (other / "plasys.db").write_text("this is not a database, just text long enough to be read")
    with pytest.raises(pm.PlasysError.NotAPlasysDatabase) as e:
        pm.open(str(other))
    assert str(e.value).startswith("not a PLASYS database")
    with pytest.raises(pm.PlasysError.Io) as e:
        pm.replay_recording(str(tmp_path / "missing.csv"), pm.NavMethod.EKF, None)
    assert "missing.csv" in str(e.value)


def test_a_second_live_trip_is_refused(tmp_path):
    with pm.open(str(tmp_path)) as p:
        first = p.start_live_trip(simulated(200.0, 5.0), Recorder())
        with pytest.raises(pm.PlasysError.AlreadyRecording) as e:
            p.start_live_trip(simulated(10.0, 10.0), Recorder())
        assert str(e.value) == (
            f"a live trip is already being recorded (trip {first.trip_id()}): "
            "stop it before starting another"
        )
        assert not first.wait_walk_finished(1.5)  # some walking: navigation needs the still start
        first.stop()
        with pytest.raises(pm.PlasysError.Closed):
            first.stop()
        second = p.start_live_trip(simulated(5.0, 50.0), Recorder())
        assert second.wait_walk_finished(60.0)
        second.stop()
        assert p.trip_count() == 2


def test_a_thousand_listener_calls_while_the_api_is_called(tmp_path):
    with pm.open(str(tmp_path)) as p:
        listener = Recorder()
        trip = p.start_live_trip(simulated(150.0, 25.0, seed=5), listener)
        api_calls = 0
        while not trip.wait_walk_finished(0.001):
            assert len(p.list_trips(0, 10)) == 1
            p.trip(trip.trip_id())
            api_calls += 1
        summary = trip.stop()
        assert len(listener.events) >= 1000
        assert api_calls > 10
        assert len(listener.of("position")) == summary.positions_delivered
        assert listener.of("position")[-1].distance_m == summary.nav.distance_m
        assert listener.of("step")[-1].steps == summary.nav.steps


def test_closed_twice_or_used_after_close_fails_cleanly(tmp_path):
    c = pm.open(str(tmp_path))
    c.close()
    c.close()
    with pytest.raises(pm.PlasysError.Closed) as e:
        c.trip_count()
    assert str(e.value) == "PLASYS is closed"
    assert not c.is_open()


def test_replay_a_recording_file(tmp_path):
    # A frame log written by the simulator through the CLI is the research path; here a CSV
    # in PLASYS's own layout: 3 s still, then nothing to navigate -> refused with a reason.
    csv = tmp_path / "still.csv"
    rows = ["t_s,ax,ay,az,gx,gy,gz"]
    rows += [f"{i / 100:.2f},0,0,9.81,0,0,0" for i in range(300)]
    csv.write_text("\n".join(rows) + "\n")
    r = pm.replay_recording(str(csv), pm.NavMethod.EKF, "plasys")
    assert r.samples == 300
    assert r.nav.distance_m < 0.05
    assert "plasys" in pm.recording_presets()
    with pytest.raises(pm.PlasysError.InvalidInput) as e:
        pm.replay_recording(str(csv), pm.NavMethod.EKF, "no-such-preset")
    assert "no-such-preset" in str(e.value)


class Progress(pm.CalibrationListener):
    def __init__(self):
        self.n = 0
        self.last = None

    def on_progress(self, progress):
        self.n += 1
        self.last = progress


def test_calibration_walks_on_the_simulated_module_produce_a_profile(tmp_path):
    with pm.open(str(tmp_path)) as p:
        assert not p.profile().calibrated
        trip = p.start_live_trip(simulated(40.0, 50.0, seed=9), Recorder())
        assert trip.wait_walk_finished(60.0)
        s = trip.stop()
        profile = p.calibrate_known_distance(s.trip_id, 40.0, 0.1)
        assert profile.calibrated and profile.walks == 1
        with pytest.raises(pm.PlasysError.InvalidInput):
            p.calibrate_known_distance(s.trip_id, 5.0, 0.1)
        progress = Progress()
        # The guided walk on the same simulated module: accepted, it teaches that module.
        walk = p.start_calibration_walk(simulated(400.0, 40.0, seed=7), progress)
        assert walk.wait_walk_finished(120.0)
        outcome = walk.finish()
        assert outcome.is_calibrated(), outcome
        assert outcome.profile.walks == 2
        assert outcome.profile.module == s.device_id == p.profile().module
        assert p.profile(s.device_id).walks == 2
        assert not p.profile("0011223344556677").calibrated
        assert progress.n > 50
        # The turn gain is reported with what taught it: the walk's turning each way.
        last = progress.last
        assert 0.0 < last.turn_gain_sigma <= 0.02, last
        assert last.turned_left_deg >= 0.0 and last.turned_right_deg >= 0.0, last
        assert not p.reset_profile().calibrated


def test_a_calibration_walk_without_gps_is_refused_with_its_reason(tmp_path):
    with pm.open(str(tmp_path)) as p:
        walk = p.start_calibration_walk(simulated(60.0, 50.0, seed=3, feed_gps=False), Progress())
        assert walk.wait_walk_finished(60.0)
        outcome = walk.finish()
        assert outcome.is_refused()
        assert outcome.reason == "no usable GPS fix"
        assert p.profile().walks_refused == 1 and not p.profile().calibrated


def _kind(fusion):
    for name in ("off", "waiting", "fusing", "coasting"):
        if getattr(fusion, "is_" + name)():
            return name
    raise AssertionError(fusion)


def test_live_gps_fusion_changes_state_and_places_the_trip(tmp_path):
    with pm.open(str(tmp_path)) as p:
        listener = Recorder()
        # Good simulated GPS for 150 s, then an outage to the end of the 500 m walk.
        trip = p.start_live_trip(simulated(500.0, 40.0, seed=11, gps_until_s=150.0), listener)
        assert trip.wait_walk_finished(120.0)
        summary = trip.stop()
        kinds = []
        for st in listener.of("gps_status"):
            k = _kind(st.fusion)
            if not kinds or kinds[-1] != k:
                kinds.append(k)
        assert kinds == ["off", "waiting", "fusing", "coasting"]
        assert summary.fused and summary.gps_accepted > 100
        last = listener.of("position")[-1]
        assert last.lat_deg is not None and last.lon_deg is not None
        assert last.distance_m == summary.nav.distance_m == p.list_trips(0, 1)[0].distance_m
        # The positions delivered before the anchoring (foot navigation's frame, not on
        # Earth) were revised: the status counts it and the fused track has them on Earth.
        assert any(q.lat_deg is None for q in listener.of("position"))
        assert max(st.track_revision for st in listener.of("gps_status")) >= 1
        track = trip.fused_track()
        assert abs(len(track) - summary.nav.strides) <= 2
        assert all(q.lat_deg is not None and q.lon_deg is not None for q in track)


def test_the_phones_doppler_speed_and_course_are_stored_with_its_fix(tmp_path):
    with pm.open(str(tmp_path)) as p:
        trip = p.start_live_trip(simulated(10.0, 50.0, seed=4, feed_gps=False), Recorder())
        trip.push_gps(pm.GpsFixRecord(t_s=1.0, lat_deg=41.178, lon_deg=-8.608, alt_m=120.0,
                                      h_acc_m=4.0, speed_mps=1.4, bearing_deg=87.5))
        # Without a velocity, as before.
        trip.push_gps(pm.GpsFixRecord(t_s=2.0, lat_deg=41.1781, lon_deg=-8.608, alt_m=120.0,
                                      h_acc_m=4.0))
        with pytest.raises(pm.PlasysError.InvalidInput) as e:
            trip.push_gps(pm.GpsFixRecord(t_s=3.0, lat_deg=41.1782, lon_deg=-8.608, alt_m=120.0,
                                          h_acc_m=4.0, bearing_deg=-5.0))
        assert "bearing_deg" in str(e.value)
        assert trip.wait_walk_finished(60.0)
        summary = trip.stop()
        fixes = p.gps_fixes(summary.trip_id)
        assert [f.t_s for f in fixes] == [1.0, 2.0]
        assert fixes[0].speed_mps == 1.4 and fixes[0].bearing_deg == 87.5
        assert fixes[0].speed_acc_mps is None
        assert fixes[1].speed_mps is None
        p.shutdown()
