# Sourced by mobile-bindings/test-bindings.sh and android-demo/check.sh: starts a private D-Bus
# system bus for the streaming-scan tests (the tests start tests/support/mock_bluez.py on it
# themselves). libdbus reads DBUS_SYSTEM_BUS_ADDRESS once per process, so the caller's test
# processes inherit it from here. The bus is stopped when the calling script exits.
#
# start_private_system_bus BUS_DIR REPO_ROOT
#   Exports DBUS_SYSTEM_BUS_ADDRESS, PLASYS_MOCK_BLUEZ and PLASYS_MOCK_PYTHON when it could
#   start the bus; without dbus-daemon or python3-dbusmock it says so and returns 0, and the
#   scan tests skip with their reason (they fail under CI).
private_bus_pid=""
start_private_system_bus() {
  local bus_dir="$1" repo_root="$2" mock_python="" py
  for py in python3 /usr/bin/python3; do
    if "$py" -c "import dbus, dbusmock" >/dev/null 2>&1; then mock_python="$py"; break; fi
  done
  if ! command -v dbus-daemon >/dev/null 2>&1 || [ -z "$mock_python" ]; then
    echo "== no dbus-daemon / python3-dbusmock: the streaming-scan tests skip"
    return 0
  fi
  rm -rf "$bus_dir" && mkdir -p "$bus_dir"
  cat >"$bus_dir/bus.conf" <<CONF
<!DOCTYPE busconfig PUBLIC "-//freedesktop//DTD D-Bus Bus Configuration 1.0//EN"
 "http://www.freedesktop.org/standards/dbus/1.0/busconfig.dtd">
<busconfig>
  <type>system</type>
  <listen>unix:path=$bus_dir/system_bus_socket</listen>
  <auth>EXTERNAL</auth>
  <policy context="default">
    <allow user="*"/>
    <allow own="*"/>
    <allow send_destination="*" eavesdrop="true"/>
    <allow eavesdrop="true"/>
  </policy>
</busconfig>
CONF
  dbus-daemon --config-file="$bus_dir/bus.conf" --nofork --print-address=1 >"$bus_dir/address" 2>/dev/null &
  private_bus_pid=$!
  trap '[ -n "$private_bus_pid" ] && kill "$private_bus_pid" 2>/dev/null' EXIT
  for _ in $(seq 50); do [ -s "$bus_dir/address" ] && break; sleep 0.1; done
  if [ -s "$bus_dir/address" ]; then
    export DBUS_SYSTEM_BUS_ADDRESS="$(head -1 "$bus_dir/address")"
    export PLASYS_MOCK_BLUEZ="$repo_root/tests/support/mock_bluez.py"
    export PLASYS_MOCK_PYTHON="$mock_python"
    echo "== private system bus for the scan tests: $DBUS_SYSTEM_BUS_ADDRESS"
  fi
}
