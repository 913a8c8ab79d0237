//! The btleplug transport: BlueZ (Linux), CoreBluetooth (macOS/iOS), WinRT, Android.
//!
//! Only the BlueZ path is exercised on this project's machines (against python3-dbusmock's
//! bluez5 template; see `docs/link.md`).
//!
//! Backfill (`docs/protocol.md`, section 12): when the module has the control characteristic,
//! every connection ends, after subscribing, with a write of the control request: "live" on
//! the first connection, "resume after seq" (set by [`Transport::resume_after`]) on
//! reconnections. Modules without it are used as before (what a disconnect costs is lost).

use super::{
    check_device_info, ids, Chunk, Connection, ConnectionEvent, FoundModule, LinkError, ModuleInfo,
    NotPlasysReason, Transport,
};
use crate::protocol::backfill::ControlRequest;
use btleplug::api::{
    BDAddr, Central, CentralEvent, CentralState, Characteristic, Manager as _, Peripheral as _,
    ScanFilter, WriteType,
};
use btleplug::platform::{Adapter, Manager, Peripheral};
use futures::future::BoxFuture;
use futures::{FutureExt, StreamExt};
use serde::{Deserialize, Serialize};
use std::future::Future;
use tokio::task::JoinHandle;
use tokio::time::{Duration, Instant};

/// Time limits of the BLE operations, s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BleTimeouts {
    /// Looking for a module that is not yet known to the platform, s.
    pub find_s: f64,
    /// Establishing the connection, s.
    pub connect_s: f64,
    /// Service discovery, s.
    pub discover_s: f64,
    /// Reading the device info, subscribing, s.
    pub gatt_s: f64,
}

impl Default for BleTimeouts {
    fn default() -> Self {
        Self {
            find_s: 10.0,
            connect_s: 10.0,
            discover_s: 10.0,
            gatt_s: 5.0,
        }
    }
}

/// Maps a btleplug error met during `operation` to a [`LinkError`].
///
/// Every `Error::Other` that carries a D-Bus error outside `org.bluez` (no system bus, no BlueZ
/// service, connection lost), or that happens while opening the manager or listing adapters,
/// becomes [`LinkError::Unavailable`] with the platform's message and D-Bus error name as the
/// reason. BlueZ's own errors map to what they mean (`NotReady`: Bluetooth off; `NotAuthorized`,
/// `NotPermitted`: permission denied; `DoesNotExist`: device not found; anything else: failed).
pub fn map_btleplug_error(operation: &str, device_id: &str, e: btleplug::Error) -> LinkError {
    use btleplug::Error as E;
    match e {
        E::PermissionDenied => LinkError::PermissionDenied,
        E::DeviceNotFound => LinkError::DeviceNotFound {
            id: device_id.to_owned(),
        },
        E::NoAdapterAvailable => LinkError::NoAdapter,
        E::NotConnected => LinkError::Disconnected {
            operation: operation.to_owned(),
        },
        E::TimedOut(d) => LinkError::TimedOut {
            operation: operation.to_owned(),
            after_s: d.as_secs_f64(),
        },
        E::Other(inner) => {
            // bluez-async's D-Bus errors show their name only in Debug: "... (org.x.Error.Y)".
            let debug = format!("{inner:?}");
            let message = inner.to_string();
            let name = dbus_error_name(&debug);
            let reason = match name {
                Some(n) if !message.contains(n) => format!("{message} ({n})"),
                _ => message,
            };
            let setup = matches!(operation, "open the Bluetooth manager" | "list adapters");
            match name {
                Some(n) if n.starts_with("org.bluez.Error.NotReady") => LinkError::BluetoothOff,
                Some(n)
                    if n.starts_with("org.bluez.Error.NotAuthorized")
                        || n.starts_with("org.bluez.Error.NotPermitted") =>
                {
                    LinkError::PermissionDenied
                }
                Some(n) if n.starts_with("org.bluez.Error.DoesNotExist") => {
                    LinkError::DeviceNotFound {
                        id: device_id.to_owned(),
                    }
                }
                Some(n) if n.starts_with("org.bluez.") && !setup => LinkError::Failed {
                    operation: operation.to_owned(),
                    reason,
                },
                Some(_) => LinkError::Unavailable { reason },
                None if setup || debug.contains("D-Bus") => LinkError::Unavailable { reason },
                None => LinkError::Failed {
                    operation: operation.to_owned(),
                    reason,
                },
            }
        }
        other => LinkError::Failed {
            operation: operation.to_owned(),
            reason: other.to_string(),
        },
    }
}

/// The D-Bus error name in a bluez-async/dbus Debug string, e.g.
/// `org.freedesktop.DBus.Error.FileNotFound`.
fn dbus_error_name(debug: &str) -> Option<&str> {
    let start = debug.rfind("(org.").map(|i| i + 1)?;
    let rest = &debug[start..];
    let end = rest
        .find(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '_'))
        .unwrap_or(rest.len());
    Some(&rest[..end]).filter(|n| !n.is_empty())
}

async fn with_timeout<T>(
    operation: &str,
    device_id: &str,
    limit_s: f64,
    fut: impl Future<Output = Result<T, btleplug::Error>>,
) -> Result<T, LinkError> {
    let limit = super::wait_duration(limit_s);
    match tokio::time::timeout(limit, fut).await {
        Ok(r) => r.map_err(|e| map_btleplug_error(operation, device_id, e)),
        Err(_) => Err(LinkError::TimedOut {
            operation: operation.to_owned(),
            after_s: limit_s,
        }),
    }
}

/// Opens the first Bluetooth adapter and checks it is powered.
///
/// # Errors
/// [`LinkError::Unavailable`] (no system bus, no BlueZ), [`LinkError::NoAdapter`],
/// [`LinkError::BluetoothOff`].
pub async fn open_adapter() -> Result<Adapter, LinkError> {
    let manager = Manager::new()
        .await
        .map_err(|e| map_btleplug_error("open the Bluetooth manager", "", e))?;
    let adapters = manager
        .adapters()
        .await
        .map_err(|e| map_btleplug_error("list adapters", "", e))?;
    let adapter = adapters.into_iter().next().ok_or(LinkError::NoAdapter)?;
    match adapter.adapter_state().await {
        Ok(CentralState::PoweredOff) => Err(LinkError::BluetoothOff),
        Ok(_) => Ok(adapter),
        Err(e) => Err(map_btleplug_error("read the adapter state", "", e)),
    }
}

/// The id a module is remembered by: its address where the platform gives one, else the
/// platform's peripheral id.
fn module_id(p: &Peripheral) -> String {
    let addr = p.address();
    if addr == BDAddr::default() {
        p.id().to_string()
    } else {
        addr.to_string()
    }
}

fn matches_id(p: &Peripheral, id: &str) -> bool {
    module_id(p).eq_ignore_ascii_case(id) || p.id().to_string().eq_ignore_ascii_case(id)
}

/// Scans for `timeout` and lists the modules that advertise the PLASYS service, strongest
/// signal first.
///
/// # Errors
/// The adapter errors of [`open_adapter`]; a failed scan start.
pub async fn scan(timeout: Duration) -> Result<Vec<FoundModule>, LinkError> {
    let scan = Scan::start().await?;
    Ok(scan
        .run(timeout, std::future::pending(), |_| {})
        .await
        .modules)
}

/// A scan that reports modules as they are found: [`Scan::start`] opens the adapter and
/// starts scanning (the errors a UI acts on come from here: Bluetooth off, permission, no
/// adapter), [`Scan::run`] reports each PLASYS module once, when it is first seen.
pub struct Scan {
    adapter: Adapter,
    events: std::pin::Pin<Box<dyn futures::Stream<Item = CentralEvent> + Send>>,
    started: Instant,
}

impl std::fmt::Debug for Scan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scan")
            .field("started", &self.started)
            .finish_non_exhaustive()
    }
}

/// A module found by a streaming scan, when it was first seen.
#[derive(Clone, Debug, PartialEq)]
pub struct ModuleSeen {
    /// The module (name and signal strength as first seen).
    pub module: FoundModule,
    /// Time from the scan's start to this report, s.
    pub after_s: f64,
}

/// How a [`Scan::run`] ended.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanOutcome {
    /// Every module found, with its latest name and signal strength, strongest first.
    pub modules: Vec<FoundModule>,
    /// True when the scan was stopped before its timeout.
    pub stopped_early: bool,
    /// The platform's event stream failed before the end (the modules found so far are still
    /// listed); for people.
    pub failure: Option<String>,
}

impl Scan {
    /// Opens the first adapter, checks it is powered and starts scanning for the PLASYS
    /// service.
    ///
    /// # Errors
    /// The adapter errors of [`open_adapter`]; a failed scan start.
    pub async fn start() -> Result<Self, LinkError> {
        let adapter = open_adapter().await?;
        // The event stream first: btleplug synthesises a discovery for every device the
        // platform already knows, so none is missed between the two calls.
        let events = adapter
            .events()
            .await
            .map_err(|e| map_btleplug_error("watch for devices", "", e))?;
        adapter
            .start_scan(ScanFilter {
                services: vec![ids::service_uuid()],
            })
            .await
            .map_err(|e| map_btleplug_error("start scanning", "", e))?;
        Ok(Self {
            adapter,
            events,
            started: Instant::now(),
        })
    }

    /// Runs the scan until `timeout` (from [`Scan::start`]) or until `stop` resolves; calls
    /// `on_found` once per PLASYS module, as soon as it is seen (devices without the PLASYS
    /// service are never reported). Stops scanning before it returns.
    pub async fn run(
        mut self,
        timeout: Duration,
        stop: impl Future<Output = ()>,
        mut on_found: impl FnMut(&ModuleSeen),
    ) -> ScanOutcome {
        let deadline = self.started + timeout;
        let mut found: Vec<FoundModule> = Vec::new();
        let mut stopped_early = false;
        let mut failure = None;
        let stop = stop.fuse();
        futures::pin_mut!(stop);
        loop {
            let id = tokio::select! {
                () = tokio::time::sleep_until(deadline) => break,
                () = &mut stop => {
                    stopped_early = true;
                    break;
                }
                ev = self.events.next() => match ev {
                    Some(
                        CentralEvent::DeviceDiscovered(id)
                        | CentralEvent::DeviceUpdated(id)
                        | CentralEvent::ServicesAdvertisement { id, .. },
                    ) => id,
                    Some(_) => continue,
                    None => {
                        failure = Some("the platform stopped reporting devices".to_owned());
                        break;
                    }
                },
            };
            let Ok(p) = self.adapter.peripheral(&id).await else {
                continue;
            };
            if let Some(m) = plasys_module(&p).await {
                self.note(&mut found, m, &mut on_found);
            }
        }
        // Anything the platform lists that no event announced (some platforms coalesce).
        match self.adapter.peripherals().await {
            Ok(all) => {
                for p in all {
                    if let Some(m) = plasys_module(&p).await {
                        self.note(&mut found, m, &mut on_found);
                    }
                }
            }
            Err(e) if failure.is_none() => {
                failure = Some(map_btleplug_error("list devices", "", e).to_string());
            }
            Err(_) => {}
        }
        if let Err(e) = self.adapter.stop_scan().await {
            tracing::debug!(error = %e, "stop_scan failed");
        }
        found.sort_by(|a, b| b.rssi_dbm.cmp(&a.rssi_dbm).then(a.id.cmp(&b.id)));
        ScanOutcome {
            modules: found,
            stopped_early,
            failure,
        }
    }

    /// Reports `m` when it is new; keeps its latest name and signal strength.
    fn note(
        &self,
        found: &mut Vec<FoundModule>,
        m: FoundModule,
        on_found: &mut impl FnMut(&ModuleSeen),
    ) {
        if let Some(known) = found.iter_mut().find(|k| k.id == m.id) {
            if m.rssi_dbm.is_some() {
                known.rssi_dbm = m.rssi_dbm;
            }
            if m.name.is_some() {
                known.name = m.name;
            }
            return;
        }
        on_found(&ModuleSeen {
            module: m.clone(),
            after_s: self.started.elapsed().as_secs_f64(),
        });
        found.push(m);
    }
}

/// The peripheral as a found module, when it advertises the PLASYS service.
async fn plasys_module(p: &Peripheral) -> Option<FoundModule> {
    let props = p.properties().await.ok().flatten()?;
    if !props.services.contains(&ids::service_uuid()) {
        return None;
    }
    Some(FoundModule {
        id: module_id(p),
        name: props.local_name.or(props.advertisement_name),
        rssi_dbm: props.rssi,
    })
}

struct Active {
    peripheral: Peripheral,
    pump: JoinHandle<()>,
}

/// The btleplug transport to one module, chosen by id (the paired one, or the one the user
/// picked from a scan).
pub struct BleTransport {
    device_id: String,
    timeouts: BleTimeouts,
    adapter: Option<Adapter>,
    active: Option<Active>,
    resume: Option<u16>,
}

impl std::fmt::Debug for BleTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BleTransport")
            .field("device_id", &self.device_id)
            .finish_non_exhaustive()
    }
}

impl BleTransport {
    /// A transport to the module with this id (see [`ModuleInfo::id`]).
    pub fn new(device_id: impl Into<String>, timeouts: BleTimeouts) -> Self {
        Self {
            device_id: device_id.into(),
            timeouts,
            adapter: None,
            active: None,
            resume: None,
        }
    }

    /// The id of the module this transport connects to.
    pub fn device_id(&self) -> &str {
        &self.device_id
    }

    async fn adapter(&mut self) -> Result<Adapter, LinkError> {
        if let Some(a) = &self.adapter {
            return Ok(a.clone());
        }
        let a = open_adapter().await?;
        self.adapter = Some(a.clone());
        Ok(a)
    }

    async fn find(&self, adapter: &Adapter) -> Result<Peripheral, LinkError> {
        let id = self.device_id.as_str();
        let known = |ps: Vec<Peripheral>| ps.into_iter().find(|p| matches_id(p, id));
        let listed = adapter
            .peripherals()
            .await
            .map_err(|e| map_btleplug_error("list devices", id, e))?;
        if let Some(p) = known(listed) {
            return Ok(p);
        }
        let filter = ScanFilter {
            services: vec![ids::service_uuid()],
        };
        adapter
            .start_scan(filter)
            .await
            .map_err(|e| map_btleplug_error("start scanning", id, e))?;
        let deadline = Instant::now() + super::wait_duration(self.timeouts.find_s);
        let found = loop {
            let ps = adapter
                .peripherals()
                .await
                .map_err(|e| map_btleplug_error("list devices", id, e))?;
            if let Some(p) = known(ps) {
                break Some(p);
            }
            if Instant::now() >= deadline {
                break None;
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        };
        if let Err(e) = adapter.stop_scan().await {
            tracing::debug!(error = %e, "stop_scan failed");
        }
        found.ok_or_else(|| LinkError::DeviceNotFound { id: id.to_owned() })
    }

    async fn connect_once(&mut self) -> Result<Connection, LinkError> {
        self.disconnect_now().await;
        let adapter = self.adapter().await?;
        // The adapter may have been switched off since it was opened.
        match adapter.adapter_state().await {
            Ok(CentralState::PoweredOff) => return Err(LinkError::BluetoothOff),
            Ok(_) => {}
            Err(e) => return Err(map_btleplug_error("read the adapter state", "", e)),
        }
        let p = self.find(&adapter).await?;
        let id = module_id(&p);
        let t = self.timeouts.clone();
        // Subscribe to adapter events before connecting, so no disconnect goes unseen.
        let central_events =
            with_timeout("watch the adapter", &id, t.gatt_s, adapter.events()).await?;
        let connected = with_timeout("connect", &id, t.connect_s, p.is_connected()).await?;
        if !connected {
            with_timeout("connect", &id, t.connect_s, p.connect()).await?;
        }
        match self.set_up(&p, &id, &t).await {
            Ok((device_info, data_char, control_char, name)) => {
                let notifications =
                    match with_timeout("subscribe", &id, t.gatt_s, p.notifications()).await {
                        Ok(n) => n,
                        Err(e) => {
                            disconnect_peripheral(&p, t.gatt_s).await;
                            return Err(e);
                        }
                    };
                if let Err(e) =
                    with_timeout("subscribe", &id, t.gatt_s, p.subscribe(&data_char)).await
                {
                    disconnect_peripheral(&p, t.gatt_s).await;
                    return Err(e);
                }
                if let Some(control) = &control_char {
                    let req = match self.resume {
                        Some(seq) => ControlRequest::ResumeAfter { seq },
                        None => ControlRequest::Live,
                    };
                    let bytes = req.encode();
                    let write = p.write(control, &bytes, WriteType::WithResponse);
                    match with_timeout("ask for backfill", &id, t.gatt_s, write).await {
                        Ok(()) => tracing::debug!(module = %id, ?req, "control request written"),
                        // Without the request the module streams live after its wait: the
                        // trip goes on, only the backfill is missed.
                        Err(e) => {
                            tracing::warn!(module = %id, error = %e, "backfill request failed")
                        }
                    }
                }
                let (tx, rx) = futures::channel::mpsc::unbounded();
                let pump = tokio::spawn(pump(
                    p.clone(),
                    data_char.uuid,
                    notifications,
                    central_events,
                    tx,
                ));
                self.active = Some(Active {
                    peripheral: p,
                    pump,
                });
                tracing::info!(module = %id, protocol = device_info.protocol_version, "connected");
                Ok(Connection {
                    module: ModuleInfo { id, name },
                    device_info,
                    events: rx.boxed(),
                })
            }
            Err(e) => {
                disconnect_peripheral(&p, t.gatt_s).await;
                Err(e)
            }
        }
    }

    async fn set_up(
        &self,
        p: &Peripheral,
        id: &str,
        t: &BleTimeouts,
    ) -> Result<
        (
            crate::protocol::DeviceInfo,
            Characteristic,
            Option<Characteristic>,
            Option<String>,
        ),
        LinkError,
    > {
        with_timeout("discover services", id, t.discover_s, p.discover_services()).await?;
        let not_plasys = |reason| LinkError::NotAPlasysModule {
            id: id.to_owned(),
            reason,
        };
        let services = p.services();
        let service = services
            .iter()
            .find(|s| s.uuid == ids::service_uuid())
            .ok_or_else(|| {
                not_plasys(NotPlasysReason::MissingService {
                    expected_service: ids::service_uuid().to_string(),
                })
            })?;
        let find_char = |uuid: uuid::Uuid| {
            service
                .characteristics
                .iter()
                .find(|c| c.uuid == uuid)
                .cloned()
                .ok_or_else(|| {
                    not_plasys(NotPlasysReason::MissingCharacteristic {
                        missing: uuid.to_string(),
                    })
                })
        };
        let info_char = find_char(ids::device_info_char_uuid())?;
        let data_char = find_char(ids::data_char_uuid())?;
        let control_char = find_char(ids::control_char_uuid()).ok();
        let raw = with_timeout("read device info", id, t.gatt_s, p.read(&info_char)).await?;
        let info = ids::decode_device_info(&raw).map_err(not_plasys)?;
        check_device_info(&info).map_err(not_plasys)?;
        let name = match p.properties().await {
            Ok(Some(props)) => props.local_name.or(props.advertisement_name),
            _ => None,
        };
        Ok((info, data_char, control_char, name))
    }

    async fn disconnect_now(&mut self) {
        if let Some(active) = self.active.take() {
            active.pump.abort();
            disconnect_peripheral(&active.peripheral, self.timeouts.gatt_s).await;
        }
    }
}

async fn disconnect_peripheral(p: &Peripheral, limit_s: f64) {
    let limit = super::wait_duration(limit_s);
    match tokio::time::timeout(limit, p.disconnect()).await {
        Ok(Ok(())) => {}
        Ok(Err(e)) => tracing::debug!(error = %e, "disconnect failed"),
        Err(_) => tracing::debug!("disconnect timed out"),
    }
}

async fn pump(
    p: Peripheral,
    data_uuid: uuid::Uuid,
    mut notifications: std::pin::Pin<
        Box<dyn futures::Stream<Item = btleplug::api::ValueNotification> + Send>,
    >,
    mut central_events: std::pin::Pin<Box<dyn futures::Stream<Item = CentralEvent> + Send>>,
    tx: futures::channel::mpsc::UnboundedSender<ConnectionEvent>,
) {
    let my_id = p.id();
    // A drop between connect and the first event would go unseen otherwise.
    if let Ok(false) = p.is_connected().await {
        let _ = tx.unbounded_send(ConnectionEvent::Disconnected {
            reason: "the module disconnected right after connecting".to_owned(),
        });
        return;
    }
    loop {
        tokio::select! {
            n = notifications.next() => match n {
                Some(n) if n.uuid == data_uuid => {
                    let chunk = Chunk { bytes: n.value, arrived: Instant::now() };
                    if tx.unbounded_send(ConnectionEvent::Chunk(chunk)).is_err() {
                        return;
                    }
                }
                Some(_) => {}
                None => {
                    let _ = tx.unbounded_send(ConnectionEvent::Disconnected {
                        reason: "the notification stream ended".to_owned(),
                    });
                    return;
                }
            },
            ev = central_events.next() => match ev {
                Some(CentralEvent::DeviceDisconnected(id)) if id == my_id => {
                    drain(&mut notifications, data_uuid, &tx).await;
                    let _ = tx.unbounded_send(ConnectionEvent::Disconnected {
                        reason: "the module disconnected".to_owned(),
                    });
                    return;
                }
                Some(CentralEvent::StateUpdate(CentralState::PoweredOff)) => {
                    drain(&mut notifications, data_uuid, &tx).await;
                    let _ = tx.unbounded_send(ConnectionEvent::Disconnected {
                        reason: "Bluetooth was switched off".to_owned(),
                    });
                    return;
                }
                Some(_) => {}
                None => {
                    let _ = tx.unbounded_send(ConnectionEvent::Disconnected {
                        reason: "the adapter's event stream ended".to_owned(),
                    });
                    return;
                }
            },
        }
    }
}

/// How long notifications are still taken after a disconnect is seen: the platform delivers
/// them and the disconnect on separate streams, so the last ones may come just after it.
const DRAIN_IDLE: Duration = Duration::from_millis(100);

async fn drain(
    notifications: &mut std::pin::Pin<
        Box<dyn futures::Stream<Item = btleplug::api::ValueNotification> + Send>,
    >,
    data_uuid: uuid::Uuid,
    tx: &futures::channel::mpsc::UnboundedSender<ConnectionEvent>,
) {
    while let Ok(Some(n)) = tokio::time::timeout(DRAIN_IDLE, notifications.next()).await {
        if n.uuid == data_uuid {
            let chunk = Chunk {
                bytes: n.value,
                arrived: Instant::now(),
            };
            if tx.unbounded_send(ConnectionEvent::Chunk(chunk)).is_err() {
                return;
            }
        }
    }
}

impl Transport for BleTransport {
    fn connect(&mut self) -> BoxFuture<'_, Result<Connection, LinkError>> {
        self.connect_once().boxed()
    }

    fn resume_after(&mut self, seq: Option<u16>) {
        self.resume = seq;
    }

    fn disconnect(&mut self) -> BoxFuture<'_, ()> {
        self.disconnect_now().boxed()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dbus_names_are_found_in_debug_strings() {
        let d = "DbusError(D-Bus error: Failed to connect to socket /x: No such file or directory (org.freedesktop.DBus.Error.FileNotFound))";
        assert_eq!(
            dbus_error_name(d),
            Some("org.freedesktop.DBus.Error.FileNotFound")
        );
        assert_eq!(dbus_error_name("no name here"), None);
        assert_eq!(dbus_error_name("(org."), Some("org."));
    }

    #[test]
    fn dbus_errors_map_to_typed_errors() {
        struct Fake(&'static str, &'static str);
        impl std::fmt::Debug for Fake {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(f, "D-Bus error: {} ({})", self.0, self.1)
            }
        }
        impl std::fmt::Display for Fake {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.0)
            }
        }
        impl std::error::Error for Fake {}
        let other = |m, n| btleplug::Error::Other(Box::new(Fake(m, n)));
        let e = map_btleplug_error(
            "list adapters",
            "",
            other(
                "The name org.bluez was not provided",
                "org.freedesktop.DBus.Error.ServiceUnknown",
            ),
        );
        match e {
            LinkError::Unavailable { reason } => {
                assert!(
                    reason.contains("org.freedesktop.DBus.Error.ServiceUnknown"),
                    "{reason}"
                );
                assert!(reason.contains("org.bluez was not provided"), "{reason}");
            }
            other => panic!("expected Unavailable, got {other:?}"),
        }
        assert_eq!(
            map_btleplug_error(
                "connect",
                "AA",
                other("Resource Not Ready", "org.bluez.Error.NotReady")
            ),
            LinkError::BluetoothOff
        );
        assert!(matches!(
            map_btleplug_error("connect", "AA", other("boom", "org.bluez.Error.Failed")),
            LinkError::Failed { .. }
        ));
        assert_eq!(
            map_btleplug_error("connect", "AA", btleplug::Error::DeviceNotFound),
            LinkError::DeviceNotFound { id: "AA".into() }
        );
        assert_eq!(
            map_btleplug_error("x", "", btleplug::Error::PermissionDenied),
            LinkError::PermissionDenied
        );
    }
}
