"""PLASYS for Python: the phone API (UniFFI bindings of plasys-mobile) for research scripts.

Replay recordings, read trips, export them::

    import plasys_mobile as pm
    with pm.open("data-dir") as p:
        for t in p.list_trips(0, 50):
            print(t.trip_id, t.distance_m)
        gpx = p.export_trip(trip_id, pm.ExportFormat.GPX, pm.ExportOptions())
    r = pm.replay_recording("walk.csv", pm.NavMethod.EKF, "ngimu")

Errors are ``pm.PlasysError.<Variant>`` exceptions whose ``str()`` is the message for people.
The generated module (``plasys_mobile.plasys``) and the native library sit beside this file.
"""

import queue as _queue

from .plasys import *  # noqa: F401,F403  (the generated API)
from .plasys import Plasys, PlasysError, ScanEnd, ScanListener


class _ScanQueue(ScanListener):
    """Puts a streaming scan's results on a queue (called from the Rust scan thread)."""

    def __init__(self, q):
        self._q = q

    def on_module_found(self, module):
        self._q.put(module)

    def on_scan_finished(self, end):
        self._q.put(end)


class Scan:
    """A streaming scan: iterating yields each ``ModuleSeen`` as soon as the module is seen
    (once per module) and ends with the scan; then ``end`` is the ``ScanEnd`` (every module,
    strongest first; ``stopped_early``; ``failure``). ``stop()`` ends it before its timeout;
    leaving a ``with`` block stops it too. Bluetooth off, a missing permission or no Bluetooth
    raise ``PlasysError.BluetoothOff`` / ``PermissionDenied`` / ``BluetoothUnavailable`` when
    the scan is started.
    """

    def __init__(self, ffi: Plasys, timeout_s: float):
        self._q = _queue.Queue()
        self.end = None
        self._handle = ffi.start_scan(timeout_s, _ScanQueue(self._q))

    def __iter__(self) -> "Scan":
        return self

    def __next__(self):
        if self.end is not None:
            raise StopIteration
        item = self._q.get()
        if isinstance(item, ScanEnd):
            self.end = item
            raise StopIteration
        return item

    def stop(self) -> bool:
        """Ends the scan early (never blocks); False when it had already ended."""
        return self._handle.stop()

    def finish(self):
        """Reads the scan to its end and returns its ``ScanEnd``."""
        for _ in self:
            pass
        return self.end

    def __enter__(self) -> "Scan":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


class Client:
    """A :class:`Plasys` that closes with ``with`` (stops a live trip, releases the database).

    Every method of :class:`Plasys` is available on it. ``close()`` twice does nothing; calls
    after ``close()`` raise ``PlasysError.Closed``.
    """

    def __init__(self, data_dir: str):
        self._ffi = Plasys.open(data_dir)

    def close(self) -> None:
        """Stops a live trip if one records and closes the database."""
        self._ffi.shutdown()

    def __enter__(self) -> "Client":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def scan_each(self, timeout_s: float = 5.0) -> Scan:
        """Starts a streaming scan (see :class:`Scan`): ``for m in p.scan_each(5.0): ...``."""
        return Scan(self._ffi, timeout_s)

    def __getattr__(self, name):
        return getattr(self._ffi, name)


def open(data_dir: str) -> Client:  # noqa: A001  (reads like the API: plasys_mobile.open)
    """Opens PLASYS on a data directory (created when missing)."""
    return Client(data_dir)


__all__ = [n for n in dir() if not n.startswith("_")] + ["PlasysError"]
