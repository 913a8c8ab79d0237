#!/usr/bin/env python3
"""A scriptable mock BlueZ for the btleplug transport's tests (python3-dbusmock, bluez5 template).

Run with DBUS_SYSTEM_BUS_ADDRESS pointing at a private dbus-daemon (the Rust test starts one).
It starts `python3 -m dbusmock --system --template bluez5` on that bus, prints `ready`, then reads
one command per line from stdin and answers `ok [...]` or `err <reason>` per command:

  adapter NAME                      add an adapter (e.g. hci0), powered
  power NAME on|off                 switch the adapter's Powered property
  device ADDR NAME KIND [INFO_HEX]  add a device; KIND is `plasys` (our GATT service: device info
                                    characteristic holding INFO_HEX, data characteristic with
                                    notify), `plasys-backfill` (the same plus the control
                                    characteristic, write, of modules that backfill) or `other`
                                    (advertises nothing of ours)
  writes ADDR                       the values written to the control characteristic so far,
                                    oldest first: `ok HEX HEX ...`
  wait-notifying ADDR SECONDS       wait until the data characteristic's Notifying is true
  notify ADDR HEX [HEX ...]         one notification of the data characteristic per HEX
  drop ADDR                         the module goes away: Connected=false, ServicesResolved=false
  refuse ADDR on|off                further Connect calls fail with org.bluez.Error.Failed
  rssi ADDR DBM                     set the advertised signal strength
  deny-scan NAME                    the adapter's StartDiscovery fails with
                                    org.bluez.Error.NotAuthorized (permission missing)
  connected ADDR                    answers `ok true` or `ok false`
  quit

Two catches of the mock (known): Connect must also set ServicesResolved=true (bluez-async waits
for it), and every GATT service object needs at least one method, else btleplug's introspection
parse fails with "duplicate field 'interface'".
"""

import os
import subprocess
import sys
import time

import dbus

# The PLASYS GATT UUIDs (docs/protocol.md; core/src/protocol/mod.rs) unless the caller sets them.
SERVICE_UUID = os.environ.get("PLASYS_SERVICE_UUID", "2d460001-50f7-427a-b066-c9d14ba5cecb")
DATA_UUID = os.environ.get("PLASYS_DATA_UUID", "2d460002-50f7-427a-b066-c9d14ba5cecb")
INFO_UUID = os.environ.get("PLASYS_INFO_UUID", "2d460003-50f7-427a-b066-c9d14ba5cecb")
CONTROL_UUID = os.environ.get("PLASYS_CONTROL_UUID", "2d460004-50f7-427a-b066-c9d14ba5cecb")

MOCK = "org.freedesktop.DBus.Mock"
DEVICE = "org.bluez.Device1"
SERVICE = "org.bluez.GattService1"
CHAR = "org.bluez.GattCharacteristic1"
ADAPTER = "org.bluez.Adapter1"


def v(x):
    """Marks a value as a variant for a{sv} dicts."""
    if isinstance(x, bool):
        return dbus.Boolean(x, variant_level=1)
    if isinstance(x, str):
        return dbus.String(x, variant_level=1)
    return x


def bytes_array(b):
    return dbus.Array([dbus.Byte(x) for x in b], signature="y", variant_level=1)


CONNECT_CODE = """
if getattr(self, 'refuse', False):
    raise dbus.exceptions.DBusException('le-connection-abort-by-local', name='org.bluez.Error.Failed')
if self.props['org.bluez.Device1']['Connected']:
    raise dbus.exceptions.DBusException('Already Connected', name='org.bluez.Error.AlreadyConnected')
self.UpdateProperties('org.bluez.Device1', {
    'Connected': dbus.Boolean(True, variant_level=1),
    'ServicesResolved': dbus.Boolean(True, variant_level=1),
})
"""

DISCONNECT_CODE = """
self.UpdateProperties('org.bluez.Device1', {
    'Connected': dbus.Boolean(False, variant_level=1),
    'ServicesResolved': dbus.Boolean(False, variant_level=1),
})
"""

READ_CODE = """
ret = dbus.Array([dbus.Byte(b) for b in self.props['org.bluez.GattCharacteristic1']['Value']], signature='y')
"""

START_NOTIFY_CODE = """
self.UpdateProperties('org.bluez.GattCharacteristic1', {'Notifying': dbus.Boolean(True, variant_level=1)})
"""

WRITE_CODE = """
self.writes = getattr(self, 'writes', []) + [bytes(bytearray(args[0])).hex()]
self.UpdateProperties('org.bluez.GattCharacteristic1', {'Value': dbus.Array(args[0], signature='y', variant_level=1)})
"""

WRITES_CODE = """
ret = dbus.Array(getattr(self, 'writes', []), signature='s')
"""

STOP_NOTIFY_CODE = """
self.UpdateProperties('org.bluez.GattCharacteristic1', {'Notifying': dbus.Boolean(False, variant_level=1)})
"""


class Harness:
    def __init__(self):
        address = os.environ["DBUS_SYSTEM_BUS_ADDRESS"]
        self.server = subprocess.Popen(
            [sys.executable, "-m", "dbusmock", "--system", "--template", "bluez5"],
            stdout=subprocess.DEVNULL,
            stderr=sys.stderr,
        )
        self.bus = dbus.bus.BusConnection(address)
        deadline = time.time() + 20
        while True:
            try:
                self.bus.get_object("org.bluez", "/").Introspect(
                    dbus_interface="org.freedesktop.DBus.Introspectable"
                )
                break
            except dbus.exceptions.DBusException:
                if time.time() > deadline or self.server.poll() is not None:
                    raise RuntimeError("the dbusmock bluez5 server did not come up")
                time.sleep(0.05)
        self.root = self.bus.get_object("org.bluez", "/")
        self.adapters = {}
        self.devices = {}

    def obj(self, path):
        return self.bus.get_object("org.bluez", path)

    def mock(self, path):
        return dbus.Interface(self.obj(path), MOCK)

    def cmd_adapter(self, name):
        path = self.root.AddAdapter(name, "plasys-test", dbus_interface="org.bluez.Mock")
        self.adapters[name] = str(path)
        return ""

    def cmd_power(self, name, state):
        self.mock(self.adapters[name]).UpdateProperties(ADAPTER, {"Powered": v(state == "on")})
        return ""

    def cmd_device(self, addr, name, kind, info_hex=""):
        adapter = next(iter(self.adapters))
        path = str(self.root.AddDevice(adapter, addr, name, dbus_interface="org.bluez.Mock"))
        dev = self.mock(path)
        # Our own Connect/Disconnect (the template's does not set ServicesResolved).
        dev.AddMethod(DEVICE, "Connect", "", "", CONNECT_CODE)
        dev.AddMethod(DEVICE, "Disconnect", "", "", DISCONNECT_CODE)
        dev.AddMethod("org.plasys.Test", "SetRefuse", "b", "", "self.refuse = bool(args[0])")
        uuids = []
        if kind in ("plasys", "plasys-backfill"):
            uuids = [SERVICE_UUID]
            spath = path + "/service0010"
            dev.AddObject(
                spath,
                SERVICE,
                {"UUID": v(SERVICE_UUID), "Primary": v(True), "Device": dbus.ObjectPath(path, variant_level=1)},
                [("Dummy", "", "", "")],
            )
            ipath = spath + "/char0011"
            dev.AddObject(
                ipath,
                CHAR,
                {
                    "UUID": v(INFO_UUID),
                    "Service": dbus.ObjectPath(spath, variant_level=1),
                    "Flags": dbus.Array(["read"], signature="s", variant_level=1),
                    "Value": bytes_array(bytes.fromhex(info_hex)),
                    "Notifying": v(False),
                },
                [("ReadValue", "a{sv}", "ay", READ_CODE)],
            )
            dpath = spath + "/char0013"
            dev.AddObject(
                dpath,
                CHAR,
                {
                    "UUID": v(DATA_UUID),
                    "Service": dbus.ObjectPath(spath, variant_level=1),
                    "Flags": dbus.Array(["notify"], signature="s", variant_level=1),
                    "Value": bytes_array(b""),
                    "Notifying": v(False),
                },
                [
                    ("ReadValue", "a{sv}", "ay", READ_CODE),
                    ("StartNotify", "", "", START_NOTIFY_CODE),
                    ("StopNotify", "", "", STOP_NOTIFY_CODE),
                ],
            )
            cpath = None
            if kind == "plasys-backfill":
                cpath = spath + "/char0015"
                dev.AddObject(
                    cpath,
                    CHAR,
                    {
                        "UUID": v(CONTROL_UUID),
                        "Service": dbus.ObjectPath(spath, variant_level=1),
                        "Flags": dbus.Array(["write"], signature="s", variant_level=1),
                        "Value": bytes_array(b""),
                        "Notifying": v(False),
                    },
                    [
                        ("ReadValue", "a{sv}", "ay", READ_CODE),
                        ("WriteValue", "aya{sv}", "", WRITE_CODE),
                    ],
                )
                self.mock(cpath).AddMethod("org.plasys.Test", "Writes", "", "as", WRITES_CODE)
            self.devices[addr] = {"path": path, "data": dpath, "control": cpath}
        else:
            self.devices[addr] = {"path": path, "data": None, "control": None}
        dev.UpdateProperties(
            DEVICE,
            {"UUIDs": dbus.Array(uuids, signature="s", variant_level=1), "RSSI": dbus.Int16(-55 if kind == "plasys" else -40, variant_level=1)},
        )
        return path

    def cmd_wait_notifying(self, addr, seconds):
        dpath = self.devices[addr]["data"]
        props = dbus.Interface(self.obj(dpath), "org.freedesktop.DBus.Properties")
        deadline = time.time() + float(seconds)
        while not bool(props.Get(CHAR, "Notifying")):
            if time.time() > deadline:
                raise RuntimeError("the data characteristic was never subscribed")
            time.sleep(0.02)
        return ""

    def cmd_notify(self, addr, *hexes):
        m = self.mock(self.devices[addr]["data"])
        for h in hexes:
            m.UpdateProperties(CHAR, {"Value": bytes_array(bytes.fromhex(h))})
        return str(len(hexes))

    def cmd_writes(self, addr):
        cpath = self.devices[addr]["control"]
        if cpath is None:
            raise RuntimeError("the device has no control characteristic")
        return " ".join(str(w) for w in dbus.Interface(self.obj(cpath), "org.plasys.Test").Writes())

    def cmd_drop(self, addr):
        self.mock(self.devices[addr]["path"]).UpdateProperties(
            DEVICE, {"Connected": v(False), "ServicesResolved": v(False)}
        )
        if self.devices[addr]["data"]:
            self.mock(self.devices[addr]["data"]).UpdateProperties(CHAR, {"Notifying": v(False)})
        return ""

    def cmd_refuse(self, addr, state):
        dbus.Interface(self.obj(self.devices[addr]["path"]), "org.plasys.Test").SetRefuse(state == "on")
        return ""

    def cmd_rssi(self, addr, dbm):
        self.mock(self.devices[addr]["path"]).UpdateProperties(
            DEVICE, {"RSSI": dbus.Int16(int(dbm), variant_level=1)}
        )
        return ""

    def cmd_deny_scan(self, name):
        self.mock(self.adapters[name]).AddMethod(
            ADAPTER,
            "StartDiscovery",
            "",
            "",
            "raise dbus.exceptions.DBusException('Not authorized', name='org.bluez.Error.NotAuthorized')",
        )
        return ""

    def cmd_connected(self, addr):
        props = dbus.Interface(self.obj(self.devices[addr]["path"]), "org.freedesktop.DBus.Properties")
        return "true" if bool(props.Get(DEVICE, "Connected")) else "false"

    def close(self):
        self.server.terminate()
        try:
            self.server.wait(5)
        except subprocess.TimeoutExpired:
            self.server.kill()


def main():
    h = Harness()
    print("ready", flush=True)
    try:
        for line in sys.stdin:
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "quit":
                print("ok", flush=True)
                break
            fn = getattr(h, "cmd_" + parts[0].replace("-", "_"), None)
            if fn is None:
                print("err unknown command " + parts[0], flush=True)
                continue
            try:
                out = fn(*parts[1:])
                print(("ok " + out).strip(), flush=True)
            except Exception as e:  # noqa: BLE001 - report every failure to the test
                print("err " + repr(e).replace("\n", " "), flush=True)
    finally:
        h.close()


if __name__ == "__main__":
    main()
