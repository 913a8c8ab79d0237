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

from .plasys import *  # noqa: F401,F403  (the generated API)
from .plasys import Plasys, PlasysError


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

    def __getattr__(self, name):
        return getattr(self._ffi, name)


def open(data_dir: str) -> Client:  # noqa: A001  (reads like the API: plasys_mobile.open)
    """Opens PLASYS on a data directory (created when missing)."""
    return Client(data_dir)


__all__ = [n for n in dir() if not n.startswith("_")] + ["PlasysError"]
