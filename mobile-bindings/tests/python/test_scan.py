"""The streaming scan from Python (``Client.scan_each``) against a mock BlueZ.

test-bindings.sh starts a private D-Bus system bus and sets DBUS_SYSTEM_BUS_ADDRESS before
Python starts (libdbus reads it once per process) and PLASYS_MOCK_BLUEZ; this test starts the
mock BlueZ (tests/support/mock_bluez.py) on it and drives it. Skips with the reason where the
tools are absent (fails under CI, which installs them).
"""

import os
import subprocess
import sys
import time

import pytest

import plasys_mobile as pm


class MockBluez:
    def __init__(self, script):
        python = os.environ.get("PLASYS_MOCK_PYTHON", sys.executable)
        self.p = subprocess.Popen(
            [python, script], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        first = self.p.stdout.readline().strip()
        assert first == "ready", f"mock_bluez.py did not start: {first!r}"

    def cmd(self, line):
        self.p.stdin.write(line + "\n")
        self.p.stdin.flush()
        answer = self.p.stdout.readline().strip()
        assert answer.startswith("ok"), f"mock command {line!r} failed: {answer}"
        return answer[2:].strip()

    def close(self):
        try:
            self.cmd("quit")
        except (AssertionError, OSError, ValueError):
            pass
        try:
            self.p.wait(5)
        except subprocess.TimeoutExpired:
            self.p.kill()


@pytest.fixture
def mock():
    script = os.environ.get("PLASYS_MOCK_BLUEZ")
    if not script or not os.environ.get("DBUS_SYSTEM_BUS_ADDRESS"):
        why = "no mock BlueZ (dbus-daemon or python3-dbusmock missing)"
        if os.environ.get("CI"):
            pytest.fail(why + ", but CI must run the scan tests")
        pytest.skip(why)
    m = MockBluez(script)
    yield m
    m.close()


def test_scan_streams_modules_as_they_appear(mock, tmp_path):
    with pm.open(str(tmp_path)) as p:
        with pytest.raises(pm.PlasysError.BluetoothUnavailable):
            p.scan_each(1.0)
        mock.cmd("adapter hci0")
        mock.cmd("device AA:BB:CC:DD:EE:31 PLASYS-Left plasys 00")
        mock.cmd("device AA:BB:CC:DD:EE:33 Headphones other")
        t0 = time.monotonic()
        with p.scan_each(30.0) as scan:
            first = next(scan)
            assert first.id == "AA:BB:CC:DD:EE:31" and first.name == "PLASYS-Left"
            assert time.monotonic() - t0 < 10.0, "reported as found, not at the timeout"
            mock.cmd("device AA:BB:CC:DD:EE:32 PLASYS-Right plasys 00")
            second = next(scan)
            assert second.id == "AA:BB:CC:DD:EE:32"
            assert scan.stop()
            end = scan.finish()
        assert end.stopped_early and end.failure is None
        assert {m.id for m in end.modules} == {"AA:BB:CC:DD:EE:31", "AA:BB:CC:DD:EE:32"}
        assert time.monotonic() - t0 < 20.0
        # Run to its timeout: every module once, then the end.
        scan = p.scan_each(0.5)
        ids = [m.id for m in scan]
        assert sorted(ids) == ["AA:BB:CC:DD:EE:31", "AA:BB:CC:DD:EE:32"]
        assert scan.end is not None and not scan.end.stopped_early
        assert list(scan) == []
        with pytest.raises(pm.PlasysError.InvalidInput, match="got 0"):
            p.scan_each(0.0)
        mock.cmd("power hci0 off")
        with pytest.raises(pm.PlasysError.BluetoothOff, match="switched off"):
            p.scan_each(1.0)
