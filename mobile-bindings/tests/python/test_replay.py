"""Replay from Python (researchers' use) with every format the CLI reads: frame logs, PLASYS's
CSV, and foreign CSVs through the same import options as ``plasys replay`` (preset, units,
rate, columns), parsed and checked by the same core code."""

import csv
import io
import math
import os
from pathlib import Path

import pytest

import plasys_mobile as pm

G = 9.80665


class Quiet(pm.LiveTripListener):
    def on_position(self, position):
        pass

    def on_step(self, step):
        pass

    def on_link_status(self, status):
        pass

    def on_gps_fix(self, fix):
        pass

    def on_gps_status(self, status):
        pass


def simulated_samples_csv(data_dir, distance_m=15.0):
    """A simulated walk recorded through the phone API, exported as PLASYS's sample CSV."""
    walk = pm.SimulatedWalk(
        distance_m=distance_m,
        seed=3,
        pace=50.0,
        feed_gps=False,
        faults=pm.SimulatedFaults(loss_pct=0.0, disconnect_at_s=[], disconnect_for_s=[]),
    )
    with pm.open(str(data_dir)) as p:
        trip = p.start_live_trip(pm.ModuleSource.SIMULATED(walk), Quiet())
        assert trip.wait_walk_finished(120.0)
        trip_id = trip.trip_id()
        trip.stop()
        return p.export_trip(trip_id, pm.ExportFormat.CSV_SAMPLES, pm.ExportOptions())


FOREIGN_COLUMNS = (
    "t=Time (ms),ax=AccX [g],ay=AccY [g],az=AccZ [g],"
    "gx=GyrX [deg/s],gy=GyrY [deg/s],gz=GyrZ [deg/s],fsr_heel=Heel,fsr_toe=Toe"
)


def to_foreign_layout(own_csv_text):
    """The same samples as another logger would write them: ms, g, deg/s, its own column names
    in another order."""
    rows = list(csv.DictReader(io.StringIO(own_csv_text)))
    out = io.StringIO()
    w = csv.writer(out)
    w.writerow(
        ["GyrZ [deg/s]", "Time (ms)", "AccX [g]", "AccY [g]", "AccZ [g]", "GyrX [deg/s]",
         "GyrY [deg/s]", "Heel", "Toe"]
    )
    for r in rows:
        deg = lambda k: repr(math.degrees(float(r[k])))  # noqa: E731
        g = lambda k: repr(float(r[k]) / G)  # noqa: E731
        w.writerow(
            [deg("gyro_z_rad_s"), repr(float(r["t_s"]) * 1000.0), g("accel_x_mps2"),
             g("accel_y_mps2"), g("accel_z_mps2"), deg("gyro_x_rad_s"), deg("gyro_y_rad_s"),
             r["fsr_heel"], r["fsr_toe"]]
        )
    return out.getvalue(), len(rows)


def test_a_foreign_csv_replays_to_the_same_walk_with_the_clis_options(tmp_path):
    own = tmp_path / "own.csv"
    own.write_text(simulated_samples_csv(tmp_path / "data"))
    ref = pm.replay_recording_with(str(own), pm.NavMethod.EKF, pm.ReplayOptions())
    assert 11.0 < ref.nav.distance_m < 19.0, ref.nav.distance_m

    text, n = to_foreign_layout(own.read_text())
    foreign = tmp_path / "foreign.csv"
    foreign.write_text(text)
    opts = pm.ReplayOptions(
        accel_unit="g", gyro_unit="dps", time_unit="ms", columns=FOREIGN_COLUMNS
    )
    r = pm.replay_recording_with(str(foreign), pm.NavMethod.EKF, opts)
    assert r.samples == ref.samples == n
    assert r.nav.distance_m == pytest.approx(ref.nav.distance_m, rel=1e-6)
    assert r.nav.steps == ref.nav.steps
    assert len(r.strides) == len(ref.strides)

    # Times left in seconds: refused, naming the option to set (no distance computed).
    wrong = pm.ReplayOptions(accel_unit="g", gyro_unit="dps", columns=FOREIGN_COLUMNS)
    with pytest.raises(pm.PlasysError.InvalidInput) as e:
        pm.replay_recording_with(str(foreign), pm.NavMethod.EKF, wrong)
    assert "ms" in str(e.value) and "force" in str(e.value)
    # Acceleration read as m/s^2: refused too.
    wrong = pm.ReplayOptions(gyro_unit="dps", time_unit="ms", columns=FOREIGN_COLUMNS)
    with pytest.raises(pm.PlasysError.InvalidInput, match="g"):
        pm.replay_recording_with(str(foreign), pm.NavMethod.EKF, wrong)
    # force navigates anyway.
    forced = pm.ReplayOptions(
        accel_unit="g", gyro_unit="dps", columns=FOREIGN_COLUMNS, force=True
    )
    assert pm.replay_recording_with(str(foreign), pm.NavMethod.EKF, forced).samples == n

    # Options that do not parse name themselves, and a preset excludes explicit units.
    with pytest.raises(pm.PlasysError.InvalidInput, match='"furlongs"'):
        pm.replay_recording_with(
            str(foreign), pm.NavMethod.EKF, pm.ReplayOptions(accel_unit="furlongs")
        )
    with pytest.raises(pm.PlasysError.InvalidInput, match="time_unit"):
        pm.replay_recording_with(
            str(foreign), pm.NavMethod.EKF, pm.ReplayOptions(preset="ngimu", time_unit="ms")
        )
    with pytest.raises(pm.PlasysError.InvalidInput, match="Nope"):
        pm.replay_recording_with(
            str(foreign), pm.NavMethod.EKF, pm.ReplayOptions(columns="t=Nope,ax=AccX [g]")
        )


def test_a_csv_without_a_time_column_replays_with_a_rate(tmp_path):
    own = tmp_path / "own.csv"
    own.write_text(simulated_samples_csv(tmp_path / "data", distance_m=8.0))
    rows = list(csv.DictReader(io.StringIO(own.read_text())))
    dt = float(rows[1]["t_s"]) - float(rows[0]["t_s"])
    no_time = tmp_path / "no_time.csv"
    with no_time.open("w", newline="") as f:
        w = csv.writer(f)
        keys = ["accel_x_mps2", "accel_y_mps2", "accel_z_mps2", "gyro_x_rad_s",
                "gyro_y_rad_s", "gyro_z_rad_s", "fsr_heel", "fsr_toe"]
        w.writerow(keys)
        for r in rows:
            w.writerow([r[k] for k in keys])
    ref = pm.replay_recording_with(str(own), pm.NavMethod.EKF, pm.ReplayOptions())
    cols = ("t=,ax=accel_x_mps2,ay=accel_y_mps2,az=accel_z_mps2,gx=gyro_x_rad_s,"
            "gy=gyro_y_rad_s,gz=gyro_z_rad_s,fsr_heel=fsr_heel,fsr_toe=fsr_toe")
    r = pm.replay_recording_with(
        str(no_time), pm.NavMethod.EKF, pm.ReplayOptions(rate_hz=1.0 / dt, columns=cols)
    )
    assert r.samples == ref.samples
    assert r.nav.distance_m == pytest.approx(ref.nav.distance_m, rel=1e-3)


def datasets_dir():
    env = os.environ.get("PLASYS_DATASETS")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / ".." / "shared" / "datasets"


def test_a_real_ngimu_walk_replays_with_its_preset_and_with_the_same_options_spelled_out():
    path = datasets_dir() / "xio-ngimu-loop-walks" / "short_walk.csv"
    if not path.exists():
        pytest.skip(f"dataset not here: {path} (set PLASYS_DATASETS)")
    preset = pm.replay_recording_with(str(path), pm.NavMethod.EKF, pm.ReplayOptions(preset="ngimu"))
    # 16,539 rows, a few with repeated timestamps dropped; the walk is a ~25 m loop.
    assert 16_000 < preset.samples <= 16_539
    assert 15.0 < preset.nav.distance_m < 35.0, preset.nav.distance_m
    spelled = pm.ReplayOptions(
        accel_unit="g",
        gyro_unit="dps",
        time_unit="s",
        columns=(
            "t=Time (s),ax=Accelerometer X (g),ay=Accelerometer Y (g),az=Accelerometer Z (g),"
            "gx=Gyroscope X (deg/s),gy=Gyroscope Y (deg/s),gz=Gyroscope Z (deg/s)"
        ),
    )
    r = pm.replay_recording_with(str(path), pm.NavMethod.EKF, spelled)
    assert r.samples == preset.samples
    assert r.nav.distance_m == pytest.approx(preset.nav.distance_m, rel=1e-12)
    # Without the preset the units are wrong (g read as m/s^2): refused with the advice.
    with pytest.raises(pm.PlasysError.InvalidInput) as e:
        pm.replay_recording(str(path), pm.NavMethod.EKF, None)
    assert "units look wrong" in str(e.value) or "column" in str(e.value)
