//! Rust side of the mock BlueZ harness: a private `dbus-daemon` and `mock_bluez.py`
//! (python3-dbusmock's bluez5 template, scripted over stdin).
//!
//! Include with `#[path = "../support/mock_bluez.rs"] mod mock_bluez;`.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

/// A running private system bus with a scriptable mock BlueZ on it.
pub struct MockBluez {
    daemon: Child,
    ctl: Child,
    stdin: ChildStdin,
    stdout: BufReader<ChildStdout>,
    _dir: tempfile::TempDir,
    /// The bus address (what `DBUS_SYSTEM_BUS_ADDRESS` must be set to).
    pub address: String,
}

/// A python interpreter that has `dbus` and `dbusmock`, if any.
pub fn python_with_dbusmock() -> Option<String> {
    for py in ["python3", "/usr/bin/python3"] {
        let ok = Command::new(py)
            .args(["-c", "import dbus, dbusmock"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if ok {
            return Some(py.to_owned());
        }
    }
    None
}

/// True when `dbus-daemon` can be run.
pub fn have_dbus_daemon() -> bool {
    Command::new("dbus-daemon")
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .map(|s| s.success())
        .unwrap_or(false)
}

/// Starts a private bus (its own config, allow-all policy) and returns (daemon, address).
pub fn start_private_bus(dir: &std::path::Path) -> Result<(Child, String), String> {
    let socket = dir.join("system_bus_socket");
    let config = dir.join("bus.conf");
    let conf = format!(
        r#"<!DOCTYPE busconfig PUBLIC "-//freedesktop//DTD D-Bus Bus Configuration 1.0//EN"
 "http://www.freedesktop.org/standards/dbus/1.0/busconfig.dtd">
<busconfig>
  <type>system</type>
  <listen>unix:path={}</listen>
  <auth>EXTERNAL</auth>
  <policy context="default">
    <allow user="*"/>
    <allow own="*"/>
    <allow send_destination="*" eavesdrop="true"/>
    <allow eavesdrop="true"/>
  </policy>
</busconfig>
"#,
        socket.display()
    );
    std::fs::write(&config, conf).map_err(|e| format!("write bus config: {e}"))?;
    let mut daemon = Command::new("dbus-daemon")
        .arg(format!("--config-file={}", config.display()))
        .args(["--nofork", "--print-address=1"])
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| format!("spawn dbus-daemon: {e}"))?;
    let out = daemon.stdout.take().ok_or("no dbus-daemon stdout")?;
    let mut line = String::new();
    BufReader::new(out)
        .read_line(&mut line)
        .map_err(|e| format!("read bus address: {e}"))?;
    let address = line.trim().to_owned();
    if address.is_empty() {
        let _ = daemon.kill();
        return Err("dbus-daemon printed no address".into());
    }
    Ok((daemon, address))
}

impl MockBluez {
    /// Starts the bus and the mock, or explains why the tools are absent (`Ok(None)`: skip).
    /// `uuids`: (service, data characteristic, device info characteristic).
    ///
    /// Under CI (`CI` set, as `.ci/run` runs), where `.ci/run` installs the tools, their absence is
    /// an error, never a silent skip.
    pub fn start(uuids: (String, String, String)) -> Result<Option<Self>, String> {
        let skip = |why: &str| -> Result<Option<Self>, String> {
            if std::env::var_os("CI").is_some() {
                Err(format!(
                    "{why}, but CI must run the mock BlueZ tests (.ci/run installs it)"
                ))
            } else {
                eprintln!("SKIP: {why}");
                Ok(None)
            }
        };
        if !have_dbus_daemon() {
            return skip("dbus-daemon not found (apt-get install -y dbus python3-dbusmock bluez)");
        }
        let Some(py) = python_with_dbusmock() else {
            return skip(
                "python3 with dbus + dbusmock not found (apt-get install -y python3-dbusmock)",
            );
        };
        let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
        let (daemon, address) = start_private_bus(dir.path())?;
        let script: PathBuf = [env!("CARGO_MANIFEST_DIR"), "support", "mock_bluez.py"]
            .iter()
            .collect();
        let mut ctl = Command::new(py)
            .arg(script)
            .env("DBUS_SYSTEM_BUS_ADDRESS", &address)
            .env("PLASYS_SERVICE_UUID", uuids.0)
            .env("PLASYS_DATA_UUID", uuids.1)
            .env("PLASYS_INFO_UUID", uuids.2)
            .env(
                "PLASYS_CONTROL_UUID",
                plasys_core::link::ids::control_char_uuid().to_string(),
            )
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(|e| format!("spawn mock_bluez.py: {e}"))?;
        let stdin = ctl.stdin.take().ok_or("no stdin")?;
        let stdout = BufReader::new(ctl.stdout.take().ok_or("no stdout")?);
        let mut me = Self {
            daemon,
            ctl,
            stdin,
            stdout,
            _dir: dir,
            address,
        };
        let first = me.read_line()?;
        if first != "ready" {
            return Err(format!("mock_bluez.py did not start: {first:?}"));
        }
        Ok(Some(me))
    }

    /// Starts the mock with the PLASYS GATT UUIDs and points this process's system bus at it
    /// (`None`: the tools are absent, skip). Each test binary that calls it must hold a single
    /// test: libdbus caches the system bus address per process.
    #[allow(dead_code)] // not every test binary that includes this file calls it
    pub fn start_plasys() -> Option<Self> {
        use plasys_core::link::ids;
        let uuids = (
            ids::service_uuid().to_string(),
            ids::data_char_uuid().to_string(),
            ids::device_info_char_uuid().to_string(),
        );
        let mock = match Self::start(uuids) {
            Ok(Some(m)) => m,
            Ok(None) => return None,
            Err(e) => panic!("mock BlueZ did not start: {e}"),
        };
        // Sound in edition 2021: the calling test binary runs one test, before any bus use.
        std::env::set_var("DBUS_SYSTEM_BUS_ADDRESS", &mock.address);
        Some(mock)
    }

    fn read_line(&mut self) -> Result<String, String> {
        let mut line = String::new();
        let n = self
            .stdout
            .read_line(&mut line)
            .map_err(|e| format!("read from mock: {e}"))?;
        if n == 0 {
            return Err("mock_bluez.py exited".into());
        }
        Ok(line.trim().to_owned())
    }

    /// Sends one command; returns what follows `ok`, or the mock's error.
    pub fn cmd(&mut self, line: &str) -> Result<String, String> {
        writeln!(self.stdin, "{line}").map_err(|e| format!("write to mock: {e}"))?;
        self.stdin.flush().map_err(|e| e.to_string())?;
        let answer = self.read_line()?;
        match answer.strip_prefix("ok") {
            Some(rest) => Ok(rest.trim().to_owned()),
            None => Err(format!("mock command {line:?} failed: {answer}")),
        }
    }
}

impl Drop for MockBluez {
    fn drop(&mut self) {
        let _ = writeln!(self.stdin, "quit");
        let _ = self.stdin.flush();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(5);
        while std::time::Instant::now() < deadline {
            if let Ok(Some(_)) = self.ctl.try_wait() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let _ = self.ctl.kill();
        let _ = self.ctl.wait();
        let _ = self.daemon.kill();
        let _ = self.daemon.wait();
    }
}

/// Lowercase hex of bytes (the mock's wire format).
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}
