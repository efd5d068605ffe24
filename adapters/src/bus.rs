//! The bus (docs/ARCHITECTURE.md, "Bus keys and defaults"): where a run publishes what it observes, for other processes to see.
//!
//! - [`Bus`] is the small trait: publish bytes under a key with a declared [`Encoding`].
//!   [`InMemoryBus`] records everything (tests, determinism); [`ZenohBus`] publishes on zenoh.
//! - [`Keys`] builds the key expressions of docs/ARCHITECTURE.md ("Bus keys and defaults") and validates robot and segment names.
//! - [`BusSink`] is an [`ObservationSink`] that maps each [`Observation`] to its key.
//! - [`BusArgs`] are the CLI flags of the publishing side (`hexskin run --zenoh …`).
//!
//! # Keys (`<robot>` is the scenario's robot name or `--bus-robot`)
//! | observation | key |
//! |---|---|
//! | [`CellSample`](engine::observe::CellSample) | `hexskin/<robot>/skin/cells/<id>/data` |
//! | [`TactileEvent`](engine::observe::TactileEvent) | `hexskin/<robot>/skin/events` |
//! | [`TopologySnapshot`](engine::observe::TopologySnapshot) | `hexskin/<robot>/skin/topology` |
//! | [`StateChange`](engine::observe::StateChange) | `hexskin/<robot>/control/state`, or `hexskin/<robot>/selforg/<stage>` when `source` is `selforg` (stage = `state`) or `selforg/<stage>`, or `hexskin/<robot>/skin/calibration` when `source` is `calibration` |
//! | [`WorldState`](engine::observe::WorldState) | `hexskin/<robot>/world/state` (extension: simulation ground truth) |
//! | [`RawPacket`](engine::observe::RawPacket) | `hexskin/<robot>/skin/packets` (extension; only with `--bus-raw`) |
//!
//! # Encodings
//! Every sample declares its encoding (zenoh `Encoding`):
//! - bincode (default): `application/octet-stream;bincode`. The payload is the observation struct
//!   (not the `Observation` enum: the key says the type) encoded with bincode 2
//!   `config::standard()` through serde: fields in declaration order, integers as variable-length
//!   (LEB-like bincode varint), `f64` as 8 bytes little-endian, arrays without length, `Vec` and
//!   `String` as a varint length then the items / UTF-8 bytes, `Option` as a `0`/`1` byte then the
//!   value.
//! - JSON: `application/json`, one object whose field names are the Rust field names.
//!
//! # Network safety
//! Without `--zenoh-config`, a session is a peer with multicast and gossip scouting off, that
//! listens on `tcp/127.0.0.1:7447` (or the `--listen` endpoints; nothing when only `--connect` is
//! given) and refuses any endpoint whose host is not a loopback address. With `--zenoh-config FILE`
//! (a standard zenoh JSON5 config) the user's file decides, and `--listen`/`--connect` override its
//! endpoints.

use std::collections::HashMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde::Serialize;
use serde::de::DeserializeOwned;
use zenoh::Wait;

use engine::observe::{Observation, ObservationSink};
use files::CliError;

/// The default endpoint a publishing session listens on and `hexskin watch` connects to.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";
/// The robot name used in keys when neither the scenario nor `--bus-robot` gives one.
pub const DEFAULT_ROBOT: &str = "robot";
/// The schema that marks bincode payloads (`application/octet-stream;bincode`).
pub const BINCODE_SCHEMA: &str = "bincode";
/// Bincode decoding refuses payloads that claim more than this many bytes (network input).
pub const DECODE_LIMIT: usize = 64 << 20;

// ---------------------------------------------------------------------------------------------
// Encoding

/// How payloads are encoded on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Encoding {
    /// Compact: bincode 2, standard config (see the module docs for the layout).
    #[default]
    Bincode,
    /// JSON objects with the Rust field names.
    Json,
}

impl Encoding {
    /// `bincode` or `json`.
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Bincode => "bincode",
            Encoding::Json => "json",
        }
    }

    /// The zenoh encoding declared on every sample.
    pub fn to_zenoh(self) -> zenoh::bytes::Encoding {
        match self {
            Encoding::Bincode => {
                zenoh::bytes::Encoding::APPLICATION_OCTET_STREAM.with_schema(BINCODE_SCHEMA)
            }
            Encoding::Json => zenoh::bytes::Encoding::APPLICATION_JSON,
        }
    }

    /// Recognize a zenoh encoding by its text form (`application/json`,
    /// `application/octet-stream;bincode`); `None` for anything else.
    pub fn from_zenoh_str(s: &str) -> Option<Encoding> {
        let (mime, schema) = s.split_once(';').unwrap_or((s, ""));
        match (mime, schema) {
            ("application/json", _) => Some(Encoding::Json),
            ("application/octet-stream", BINCODE_SCHEMA) => Some(Encoding::Bincode),
            _ => None,
        }
    }

    /// Recognize a zenoh encoding; `None` for anything else.
    pub fn from_zenoh(e: &zenoh::bytes::Encoding) -> Option<Encoding> {
        Self::from_zenoh_str(&e.to_string())
    }
}

impl std::fmt::Display for Encoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Serialize a value in the given encoding.
pub fn encode<T: Serialize + ?Sized>(value: &T, encoding: Encoding) -> Result<Vec<u8>, CliError> {
    match encoding {
        Encoding::Json => serde_json::to_vec(value)
            .map_err(|e| CliError::runtime(format!("cannot encode a bus payload as JSON: {e}"))),
        Encoding::Bincode => bincode::serde::encode_to_vec(value, bincode::config::standard())
            .map_err(|e| CliError::runtime(format!("cannot encode a bus payload as bincode: {e}"))),
    }
}

/// Deserialize a payload (from the network: errors, never panics; the whole payload must be used).
pub fn decode<T: DeserializeOwned>(bytes: &[u8], encoding: Encoding) -> Result<T, CliError> {
    match encoding {
        Encoding::Json => serde_json::from_slice(bytes)
            .map_err(|e| CliError::input(format!("bad JSON payload: {e}"))),
        Encoding::Bincode => {
            let config = bincode::config::standard().with_limit::<DECODE_LIMIT>();
            let (v, used) = bincode::serde::decode_from_slice(bytes, config)
                .map_err(|e| CliError::input(format!("bad bincode payload: {e}")))?;
            if used != bytes.len() {
                return Err(CliError::input(format!(
                    "bad bincode payload: {} trailing bytes",
                    bytes.len() - used
                )));
            }
            Ok(v)
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Keys

/// Check one key segment (a robot name, a button name, a stage): not empty, no `/`, `*`, `$`,
/// `#`, `?`, no whitespace or control characters.
pub fn validate_segment(what: &str, s: &str) -> Result<(), CliError> {
    if s.is_empty() {
        return Err(CliError::input(format!(
            "bad {what}: empty (a bus key segment needs a name)"
        )));
    }
    if let Some(c) = s
        .chars()
        .find(|c| matches!(c, '/' | '*' | '$' | '#' | '?') || c.is_whitespace() || c.is_control())
    {
        return Err(CliError::input(format!(
            "bad {what} {s:?}: {c:?} is not allowed in a bus key segment (no '/', '*', '$', '#', '?', spaces)"
        )));
    }
    Ok(())
}

/// Replace what [`validate_segment`] refuses with `_` (for names that come from the run itself).
pub fn sanitize_segment(s: &str) -> String {
    let out: String = s
        .chars()
        .map(|c| {
            if matches!(c, '/' | '*' | '$' | '#' | '?') || c.is_whitespace() || c.is_control() {
                '_'
            } else {
                c
            }
        })
        .collect();
    if out.is_empty() { "_".into() } else { out }
}

/// Which teaching stream (`hexskin/<robot>/teach/{touch,correct,motion}`, and `stop`, which
/// ends a `hexskin teach --serve` session).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TeachStream {
    Touch,
    Correct,
    Motion,
    Stop,
}

/// The key expressions of docs/ARCHITECTURE.md ("Bus keys and defaults") for one robot.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    prefix: String,
}

impl Keys {
    /// Keys under `hexskin/<robot>/`; the robot name is validated.
    pub fn new(robot: &str) -> Result<Self, CliError> {
        validate_segment("robot name", robot)?;
        Ok(Self {
            prefix: format!("hexskin/{robot}"),
        })
    }
    /// `hexskin/<robot>`.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }
    /// `hexskin/<robot>/skin/cells/<id>/data`.
    pub fn cell_data(&self, cell_id: u16) -> String {
        format!("{}/skin/cells/{cell_id}/data", self.prefix)
    }
    /// `hexskin/<robot>/skin/events`.
    pub fn skin_events(&self) -> String {
        format!("{}/skin/events", self.prefix)
    }
    /// `hexskin/<robot>/skin/topology`.
    pub fn skin_topology(&self) -> String {
        format!("{}/skin/topology", self.prefix)
    }
    /// `hexskin/<robot>/skin/packets` (extension: raw packets, only with `--bus-raw`).
    pub fn skin_packets(&self) -> String {
        format!("{}/skin/packets", self.prefix)
    }
    /// `hexskin/<robot>/control/state`.
    pub fn control_state(&self) -> String {
        format!("{}/control/state", self.prefix)
    }
    /// `hexskin/<robot>/estimator/contacts`.
    pub fn estimator_contacts(&self) -> String {
        format!("{}/estimator/contacts", self.prefix)
    }
    /// `hexskin/<robot>/touch/symbols`.
    pub fn touch_symbols(&self) -> String {
        format!("{}/touch/symbols", self.prefix)
    }
    /// `hexskin/<robot>/buttons/<name>` (name validated).
    pub fn button(&self, name: &str) -> Result<String, CliError> {
        validate_segment("button name", name)?;
        Ok(format!("{}/buttons/{name}", self.prefix))
    }
    /// `hexskin/<robot>/skin/calibration`: the skin calibration the robot side uses (a
    /// `StateChange` from source `calibration`, the file's TOML as `detail`).
    pub fn skin_calibration(&self) -> String {
        format!("{}/skin/calibration", self.prefix)
    }
    /// `hexskin/<robot>/selforg/<stage>` (stage validated).
    pub fn selforg(&self, stage: &str) -> Result<String, CliError> {
        validate_segment("self-organization stage", stage)?;
        Ok(format!("{}/selforg/{stage}", self.prefix))
    }
    /// `hexskin/<robot>/teach/{touch,correct,motion}`.
    pub fn teach(&self, stream: TeachStream) -> String {
        let s = match stream {
            TeachStream::Touch => "touch",
            TeachStream::Correct => "correct",
            TeachStream::Motion => "motion",
            TeachStream::Stop => "stop",
        };
        format!("{}/teach/{s}", self.prefix)
    }
    /// `hexskin/<robot>/world/state` (extension: ground truth of the simulated world).
    pub fn world_state(&self) -> String {
        format!("{}/world/state", self.prefix)
    }
}

/// What a key carries, read back from the key alone (for `hexskin watch`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum KeyKind {
    CellData(u16),
    SkinEvents,
    SkinTopology,
    SkinPackets,
    SkinCalibration,
    ControlState,
    Selforg(String),
    WorldState,
    EstimatorContacts,
    TouchSymbols,
    Button(String),
    /// A key of §7.2 whose payload type is not one of `observe.rs` (teach, …).
    Other,
}

/// Classify a concrete key `hexskin/<robot>/…`.
pub fn classify_key(key: &str) -> KeyKind {
    let parts: Vec<&str> = key.split('/').collect();
    if parts.len() < 3 || parts[0] != "hexskin" {
        return KeyKind::Other;
    }
    match &parts[2..] {
        ["skin", "cells", id, "data"] => {
            id.parse().map(KeyKind::CellData).unwrap_or(KeyKind::Other)
        }
        ["skin", "events"] => KeyKind::SkinEvents,
        ["skin", "topology"] => KeyKind::SkinTopology,
        ["skin", "packets"] => KeyKind::SkinPackets,
        ["skin", "calibration"] => KeyKind::SkinCalibration,
        ["control", "state"] => KeyKind::ControlState,
        ["selforg", stage] => KeyKind::Selforg((*stage).to_string()),
        ["world", "state"] => KeyKind::WorldState,
        ["estimator", "contacts"] => KeyKind::EstimatorContacts,
        ["touch", "symbols"] => KeyKind::TouchSymbols,
        ["buttons", name] => KeyKind::Button((*name).to_string()),
        _ => KeyKind::Other,
    }
}

/// Decode a payload by its key and encoding into JSON for display: bincode payloads of known keys
/// become the `observe.rs` struct; JSON payloads are parsed; anything else becomes
/// `{"bytes": N, "hex": "first bytes…"}`. Never panics on network bytes.
pub fn payload_to_json(key: &str, encoding: Option<Encoding>, bytes: &[u8]) -> serde_json::Value {
    use engine::observe::*;
    fn typed<T: DeserializeOwned + Serialize>(bytes: &[u8]) -> Option<serde_json::Value> {
        let v: T = decode(bytes, Encoding::Bincode).ok()?;
        serde_json::to_value(v).ok()
    }
    let decoded = match encoding {
        Some(Encoding::Json) => serde_json::from_slice(bytes).ok(),
        Some(Encoding::Bincode) => match classify_key(key) {
            KeyKind::CellData(_) => typed::<CellSample>(bytes),
            KeyKind::SkinEvents => typed::<TactileEvent>(bytes),
            KeyKind::SkinTopology => typed::<TopologySnapshot>(bytes),
            KeyKind::SkinPackets => typed::<RawPacket>(bytes),
            KeyKind::ControlState | KeyKind::Selforg(_) | KeyKind::SkinCalibration => {
                typed::<StateChange>(bytes)
            }
            KeyKind::WorldState => typed::<WorldState>(bytes),
            KeyKind::EstimatorContacts => typed::<ContactEstimates>(bytes),
            KeyKind::TouchSymbols => typed::<RecognizedSymbol>(bytes),
            KeyKind::Button(_) => typed::<ButtonEvent>(bytes),
            KeyKind::Other => None,
        },
        None => None,
    };
    decoded.unwrap_or_else(|| {
        let hex: String = bytes.iter().take(32).map(|b| format!("{b:02x}")).collect();
        serde_json::json!({ "bytes": bytes.len(), "hex": hex })
    })
}

// ---------------------------------------------------------------------------------------------
// The trait and the in-memory bus

/// A publish-only bus.
pub trait Bus {
    /// Publish `payload` (already encoded as `encoding`) under the concrete key `key`.
    fn publish(&mut self, key: &str, payload: &[u8], encoding: Encoding) -> Result<(), CliError>;
    /// Flush and close (idempotent).
    fn close(&mut self) -> Result<(), CliError> {
        Ok(())
    }
}

/// Typed publishing for every bus.
pub trait BusExt: Bus {
    /// Serialize `value` in `encoding` and publish it.
    fn publish_value<T: Serialize + ?Sized>(
        &mut self,
        key: &str,
        value: &T,
        encoding: Encoding,
    ) -> Result<(), CliError> {
        let bytes = encode(value, encoding)?;
        self.publish(key, &bytes, encoding)
    }
}

impl<B: Bus + ?Sized> BusExt for B {}

impl<B: Bus + ?Sized> Bus for Box<B> {
    fn publish(&mut self, key: &str, payload: &[u8], encoding: Encoding) -> Result<(), CliError> {
        (**self).publish(key, payload, encoding)
    }
    fn close(&mut self) -> Result<(), CliError> {
        (**self).close()
    }
}

/// One published sample, as [`InMemoryBus`] keeps it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Record {
    pub key: String,
    pub encoding: Encoding,
    pub bytes: Vec<u8>,
}

/// A bus that records every sample in order (tests, determinism).
#[derive(Debug, Clone, Default)]
pub struct InMemoryBus {
    pub records: Vec<Record>,
    pub closed: bool,
}

impl InMemoryBus {
    pub fn new() -> Self {
        Self::default()
    }
}

impl Bus for InMemoryBus {
    fn publish(&mut self, key: &str, payload: &[u8], encoding: Encoding) -> Result<(), CliError> {
        if self.closed {
            return Err(CliError::runtime("publish on a closed bus"));
        }
        self.records.push(Record {
            key: key.to_string(),
            encoding,
            bytes: payload.to_vec(),
        });
        Ok(())
    }
    fn close(&mut self) -> Result<(), CliError> {
        self.closed = true;
        Ok(())
    }
}

// ---------------------------------------------------------------------------------------------
// Zenoh

/// How to open a zenoh session.
#[derive(Debug, Clone, PartialEq)]
pub struct ZenohOptions {
    /// Endpoints to listen on (`tcp/127.0.0.1:PORT`); see [`ZenohOptions::default_listen`].
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// A standard zenoh JSON5 config file; when given, its settings stand and non-loopback
    /// endpoints are allowed.
    pub config_file: Option<PathBuf>,
    /// Listen on [`DEFAULT_ENDPOINT`] when neither `listen` nor `connect` is given.
    pub default_listen: bool,
    /// Connect to [`DEFAULT_ENDPOINT`] when neither `listen` nor `connect` is given.
    pub default_connect: bool,
    /// With `connect` endpoints: how long the first publish waits for a connected peer (and for
    /// its subscriptions to match).
    pub peer_wait: Duration,
}

impl Default for ZenohOptions {
    fn default() -> Self {
        Self {
            listen: Vec::new(),
            connect: Vec::new(),
            config_file: None,
            default_listen: true,
            default_connect: false,
            peer_wait: Duration::from_secs(5),
        }
    }
}

/// Check an endpoint's syntax (`tcp/HOST:PORT`), and, when `loopback_only`, that HOST is a
/// loopback address (`127.0.0.1`, `::1` in brackets, or `localhost`).
pub fn check_endpoint(endpoint: &str, loopback_only: bool) -> Result<(), CliError> {
    use std::str::FromStr;
    let ep = zenoh::config::EndPoint::from_str(endpoint)
        .map_err(|e| CliError::input(format!("bad zenoh endpoint {endpoint:?}: {e}")))?;
    let protocol = ep.protocol().as_str().to_string();
    if protocol != "tcp" {
        return Err(CliError::input(format!(
            "bad zenoh endpoint {endpoint:?}: protocol {protocol:?} is not supported (only tcp, e.g. {DEFAULT_ENDPOINT})"
        )));
    }
    let address = ep.address().as_str().to_string();
    let Some((host, port)) = address.rsplit_once(':') else {
        return Err(CliError::input(format!(
            "bad zenoh endpoint {endpoint:?}: expected tcp/HOST:PORT, e.g. {DEFAULT_ENDPOINT}"
        )));
    };
    if port.parse::<u16>().is_err() {
        return Err(CliError::input(format!(
            "bad zenoh endpoint {endpoint:?}: bad port {port:?}"
        )));
    }
    if loopback_only {
        let bare = host
            .strip_prefix('[')
            .and_then(|h| h.strip_suffix(']'))
            .unwrap_or(host);
        let is_loopback = bare.eq_ignore_ascii_case("localhost")
            || bare
                .parse::<std::net::IpAddr>()
                .map(|ip| ip.is_loopback())
                .unwrap_or(false);
        if !is_loopback {
            return Err(CliError::input(format!(
                "refusing zenoh endpoint {endpoint:?}: host {host:?} is not a loopback address \
                 (use 127.0.0.1 or [::1]; to join another network pass --zenoh-config FILE)"
            )));
        }
    }
    Ok(())
}

fn json_list(v: &[String]) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| "[]".into())
}

fn insert(config: &mut zenoh::Config, key: &str, value: &str) -> Result<(), CliError> {
    config
        .insert_json5(key, value)
        .map_err(|e| CliError::input(format!("bad zenoh setting {key} = {value}: {e}")))
}

/// Build the zenoh config: the safe defaults, or the user's file; then the endpoints.
pub fn zenoh_config(opts: &ZenohOptions) -> Result<zenoh::Config, CliError> {
    let user_file = opts.config_file.is_some();
    for e in opts.listen.iter().chain(&opts.connect) {
        check_endpoint(e, !user_file)?;
    }
    let mut config = match &opts.config_file {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| {
                CliError::input(format!("cannot read zenoh config {}: {e}", path.display()))
            })?;
            zenoh::Config::from_json5(&text)
                .map_err(|e| CliError::input(format!("bad zenoh config {}: {e}", path.display())))?
        }
        None => {
            let mut c = zenoh::Config::default();
            insert(&mut c, "mode", "\"peer\"")?;
            insert(&mut c, "scouting/multicast/enabled", "false")?;
            insert(&mut c, "scouting/gossip/enabled", "false")?;
            c
        }
    };
    // Defaults apply only without a user file and without endpoints on the command line.
    let none = !user_file && opts.listen.is_empty() && opts.connect.is_empty();
    let listen: Vec<String> = if !opts.listen.is_empty() {
        opts.listen.clone()
    } else if none && opts.default_listen {
        vec![DEFAULT_ENDPOINT.to_string()]
    } else {
        Vec::new()
    };
    let connect: Vec<String> = if !opts.connect.is_empty() {
        opts.connect.clone()
    } else if none && opts.default_connect {
        vec![DEFAULT_ENDPOINT.to_string()]
    } else {
        Vec::new()
    };
    // The user's file keeps its own endpoints unless the command line names some.
    if !user_file || !listen.is_empty() {
        insert(&mut config, "listen/endpoints", &json_list(&listen))?;
    }
    if !user_file || !connect.is_empty() {
        insert(&mut config, "connect/endpoints", &json_list(&connect))?;
    }
    Ok(config)
}

/// zenoh blocks with `tokio::task::block_in_place`, which panics on a current-thread runtime:
/// refuse that case with an error instead.
fn check_runtime() -> Result<(), CliError> {
    if let Ok(h) = tokio::runtime::Handle::try_current()
        && h.runtime_flavor() == tokio::runtime::RuntimeFlavor::CurrentThread
    {
        return Err(CliError::runtime(
            "the zenoh bus cannot run inside a current-thread tokio runtime (use a multi-thread one or a plain thread)",
        ));
    }
    Ok(())
}

/// Open a zenoh session with [`zenoh_config`].
/// Why a session did not open, on one line: a listen endpoint already in use is the user's to
/// change (exit 2, naming it); zenoh's message otherwise, without the source locations it
/// appends (`… at /path/file.rs:61.`).
fn session_error(msg: &str, listen: &[String]) -> CliError {
    let clean: String = msg
        .split(" at /")
        .next()
        .unwrap_or(msg)
        .trim_end_matches(['.', ' '])
        .to_string();
    if msg.contains("Address already in use") || msg.contains("AddrInUse") {
        let which = listen
            .iter()
            .find(|ep| msg.contains(ep.trim_start_matches("tcp/")))
            .cloned()
            .unwrap_or_else(|| listen.join(", "));
        return CliError::input(format!(
            "cannot listen on {which}: the address is already in use (another hexskin or zenoh \
             peer?); pick another with --listen"
        ));
    }
    CliError::runtime(format!("cannot open the zenoh session: {clean}"))
}

pub fn open_session(opts: &ZenohOptions) -> Result<zenoh::Session, CliError> {
    let config = zenoh_config(opts)?;
    check_runtime()?;
    zenoh::open(config)
        .wait()
        .map_err(|e| session_error(&e.to_string(), &opts.listen))
}

/// Number of peers and routers the session is connected to.
pub fn connected_peers(session: &zenoh::Session) -> usize {
    session.info().peers_zid().wait().count() + session.info().routers_zid().wait().count()
}

/// Publishes on zenoh: one publisher per key, declared on first use.
pub struct ZenohBus {
    session: Option<zenoh::Session>,
    publishers: HashMap<String, zenoh::pubsub::Publisher<'static>>,
    /// Connect endpoints were given and the first publish has not waited yet.
    wait_pending: bool,
    peer_wait: Duration,
    published: u64,
    /// The latest sample of every latched key, answered to late subscribers' queries.
    latched: LatchedStore,
    queryables: Vec<zenoh::query::Queryable<()>>,
}

/// The latest sample of each latched key, shared with the queryables that answer for them.
type LatchedStore = std::sync::Arc<std::sync::Mutex<HashMap<String, (Vec<u8>, Encoding)>>>;

/// Keys whose latest sample stays available to a subscriber that comes late (a `get` on the key
/// answers it): state published once or rarely — the skin's topology and calibration, and what
/// the robot learnt of its body (activity matrix, tree, sensory-motor map).
pub fn is_latched(key: &str) -> bool {
    const LATCHED: [&str; 5] = [
        "/skin/topology",
        "/skin/calibration",
        "/selforg/activity",
        "/selforg/tree",
        "/selforg/map",
    ];
    LATCHED.iter().any(|k| key.ends_with(k))
}

impl ZenohBus {
    /// Open the session (see [`ZenohOptions`]).
    pub fn open(opts: &ZenohOptions) -> Result<Self, CliError> {
        let session = open_session(opts)?;
        Ok(Self {
            session: Some(session),
            publishers: HashMap::new(),
            wait_pending: !opts.connect.is_empty(),
            peer_wait: opts.peer_wait,
            published: 0,
            latched: Default::default(),
            queryables: Vec::new(),
        })
    }

    /// The session (e.g. to read `info()`); `None` after [`Bus::close`].
    pub fn session(&self) -> Option<&zenoh::Session> {
        self.session.as_ref()
    }

    /// Samples published so far.
    pub fn published(&self) -> u64 {
        self.published
    }

    /// Wait (bounded) until a peer is connected and `publisher` matches a subscriber, so that a
    /// subscriber already listening gets the first sample.
    fn wait_for_peer(&self, session: &zenoh::Session, publisher: &zenoh::pubsub::Publisher<'_>) {
        let deadline = Instant::now() + self.peer_wait;
        while connected_peers(session) == 0 {
            if Instant::now() >= deadline {
                tracing::warn!(
                    "no zenoh peer connected after {:.1} s; publishing anyway",
                    self.peer_wait.as_secs_f64()
                );
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // The peer's subscriptions arrive just after the connection: give them a moment.
        let deadline = Instant::now() + self.peer_wait.min(Duration::from_secs(2));
        loop {
            let matching = publisher
                .matching_status()
                .wait()
                .map(|m| m.matching())
                .unwrap_or(true);
            if matching || Instant::now() >= deadline {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl ZenohBus {
    /// Keep `payload` as the latest of `key`, and answer queries on the key with it.
    fn latch(
        store: &LatchedStore,
        queryables: &mut Vec<zenoh::query::Queryable<()>>,
        session: &zenoh::Session,
        key: &str,
        payload: &[u8],
        encoding: Encoding,
    ) -> Result<(), CliError> {
        let mut latched = store.lock().unwrap_or_else(|e| e.into_inner());
        let first = latched
            .insert(key.to_string(), (payload.to_vec(), encoding))
            .is_none();
        drop(latched);
        if first {
            let store = store.clone();
            let k = key.to_string();
            let q = session
                .declare_queryable(key.to_string())
                .callback(move |query| {
                    let latest = store
                        .lock()
                        .unwrap_or_else(|e| e.into_inner())
                        .get(&k)
                        .cloned();
                    if let Some((bytes, enc)) = latest {
                        let _ = query
                            .reply(k.clone(), bytes)
                            .encoding(enc.to_zenoh())
                            .wait();
                    }
                })
                .wait()
                .map_err(|e| {
                    CliError::runtime(format!("cannot serve {key} to late subscribers: {e}"))
                })?;
            queryables.push(q);
        }
        Ok(())
    }
}

impl Bus for ZenohBus {
    fn publish(&mut self, key: &str, payload: &[u8], encoding: Encoding) -> Result<(), CliError> {
        check_runtime()?;
        let Some(session) = self.session.as_ref() else {
            return Err(CliError::runtime("publish on a closed zenoh bus"));
        };
        if !self.publishers.contains_key(key) {
            let ke = zenoh::key_expr::KeyExpr::try_from(key.to_string())
                .map_err(|e| CliError::input(format!("bad key expression {key:?}: {e}")))?;
            let publisher = session
                .declare_publisher(ke)
                .encoding(encoding.to_zenoh())
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .wait()
                .map_err(|e| {
                    CliError::runtime(format!("cannot declare a zenoh publisher on {key}: {e}"))
                })?;
            if self.wait_pending {
                self.wait_pending = false;
                self.wait_for_peer(session, &publisher);
            }
            self.publishers.insert(key.to_string(), publisher);
        }
        if is_latched(key) {
            Self::latch(
                &self.latched,
                &mut self.queryables,
                session,
                key,
                payload,
                encoding,
            )?;
        }
        let publisher = &self.publishers[key];
        publisher
            .put(payload.to_vec())
            .encoding(encoding.to_zenoh())
            .wait()
            .map_err(|e| CliError::runtime(format!("zenoh publish on {key} failed: {e}")))?;
        self.published += 1;
        Ok(())
    }

    fn close(&mut self) -> Result<(), CliError> {
        let Some(session) = self.session.take() else {
            return Ok(());
        };
        check_runtime()?;
        for q in self.queryables.drain(..) {
            let _ = q.undeclare().wait();
        }
        for (key, p) in self.publishers.drain() {
            p.undeclare().wait().map_err(|e| {
                CliError::runtime(format!("cannot undeclare the publisher on {key}: {e}"))
            })?;
        }
        session
            .close()
            .wait()
            .map_err(|e| CliError::runtime(format!("cannot close the zenoh session: {e}")))
    }
}

impl Drop for ZenohBus {
    fn drop(&mut self) {
        if self.session.is_some() && check_runtime().is_ok() {
            let _ = self.close();
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The sink

/// Publishes observations under their keys (see the module docs).
pub struct BusSink<B: Bus = ZenohBus> {
    bus: B,
    keys: Keys,
    encoding: Encoding,
    raw: bool,
    published: u64,
}

impl<B: Bus> BusSink<B> {
    /// `raw`: also publish raw packets (`hexskin/<robot>/skin/packets`).
    pub fn new(bus: B, keys: Keys, encoding: Encoding, raw: bool) -> Self {
        Self {
            bus,
            keys,
            encoding,
            raw,
            published: 0,
        }
    }
    pub fn bus(&self) -> &B {
        &self.bus
    }
    pub fn into_bus(self) -> B {
        self.bus
    }
    pub fn keys(&self) -> &Keys {
        &self.keys
    }
    pub fn encoding(&self) -> Encoding {
        self.encoding
    }
    /// Samples published so far.
    pub fn published(&self) -> u64 {
        self.published
    }

    /// The key an observation goes to; `None` when it is not published (raw packets without `raw`).
    pub fn key_for(&self, o: &Observation) -> Option<String> {
        Some(match o {
            Observation::Packet(_) if !self.raw => return None,
            Observation::Packet(_) => self.keys.skin_packets(),
            Observation::Sample(s) => self.keys.cell_data(s.cell_id),
            Observation::Event(_) => self.keys.skin_events(),
            Observation::Topology(_) => self.keys.skin_topology(),
            Observation::World(_) => self.keys.world_state(),
            Observation::State(s) => {
                if s.source == "calibration" {
                    self.keys.skin_calibration()
                } else if s.source == "selforg" {
                    self.keys.selforg(&sanitize_segment(&s.state)).ok()?
                } else if let Some(stage) = s.source.strip_prefix("selforg/") {
                    self.keys.selforg(&sanitize_segment(stage)).ok()?
                } else {
                    self.keys.control_state()
                }
            }
            Observation::Contacts(_) => self.keys.estimator_contacts(),
            Observation::Symbol(_) => self.keys.touch_symbols(),
            Observation::Button(b) => self.keys.button(&sanitize_segment(&b.name)).ok()?,
        })
    }
}

impl<B: Bus> ObservationSink for BusSink<B> {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        let Some(key) = self.key_for(o) else {
            return Ok(());
        };
        let e = self.encoding;
        match o {
            Observation::Packet(x) => self.bus.publish_value(&key, x, e)?,
            Observation::Sample(x) => self.bus.publish_value(&key, x, e)?,
            Observation::Event(x) => self.bus.publish_value(&key, x, e)?,
            Observation::Topology(x) => self.bus.publish_value(&key, x, e)?,
            Observation::World(x) => self.bus.publish_value(&key, x, e)?,
            Observation::State(x) => self.bus.publish_value(&key, x, e)?,
            Observation::Contacts(x) => self.bus.publish_value(&key, x, e)?,
            Observation::Symbol(x) => self.bus.publish_value(&key, x, e)?,
            Observation::Button(x) => self.bus.publish_value(&key, x, e)?,
        }
        self.published += 1;
        Ok(())
    }

    fn finish(&mut self) -> Result<(), CliError> {
        self.bus.close()
    }
}

// ---------------------------------------------------------------------------------------------
// CLI flags of the publishing side

/// Bus flags for a command that publishes (`#[command(flatten)]` them).
#[derive(Debug, Clone, PartialEq, clap::Args)]
pub struct BusArgs {
    /// Publish what the run observes on zenoh (default: listen on tcp/127.0.0.1:7447).
    #[arg(long)]
    pub zenoh: bool,
    /// Zenoh endpoint to listen on (repeatable; loopback only unless --zenoh-config); with
    /// --zenoh or --serve-robot.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// Zenoh endpoint to connect to (repeatable; loopback only unless --zenoh-config); the first
    /// publish waits up to --zenoh-wait seconds for the peer. With --zenoh.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// A standard zenoh JSON5 config file (to join a real network: your choice of endpoints).
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Payload encoding on the bus.
    #[arg(long, value_enum, value_name = "ENC", default_value_t = Encoding::Bincode)]
    pub encoding: Encoding,
    /// Robot name in the keys (`hexskin/<robot>/…`), instead of the scenario's.
    #[arg(long, value_name = "NAME")]
    pub bus_robot: Option<String>,
    /// Also publish every raw cell packet (`hexskin/<robot>/skin/packets`; many).
    #[arg(long)]
    pub bus_raw: bool,
    /// With --connect: seconds the first publish waits for a peer.
    #[arg(long, value_name = "S", default_value_t = 5.0)]
    pub zenoh_wait: f64,
    #[command(flatten)]
    pub live: crate::live::LiveArgs,
}

impl Default for BusArgs {
    fn default() -> Self {
        Self {
            zenoh: false,
            listen: Vec::new(),
            connect: Vec::new(),
            zenoh_config: None,
            encoding: Encoding::Bincode,
            bus_robot: None,
            bus_raw: false,
            zenoh_wait: 5.0,
            live: crate::live::LiveArgs::default(),
        }
    }
}

impl BusArgs {
    /// The session options these flags describe (validated).
    pub fn zenoh_options(&self) -> Result<ZenohOptions, CliError> {
        if !self.zenoh_wait.is_finite() || self.zenoh_wait < 0.0 || self.zenoh_wait > 3600.0 {
            return Err(CliError::input(format!(
                "bad --zenoh-wait {}: seconds in [0, 3600]",
                self.zenoh_wait
            )));
        }
        Ok(ZenohOptions {
            listen: self.listen.clone(),
            connect: self.connect.clone(),
            config_file: self.zenoh_config.clone(),
            default_listen: true,
            default_connect: false,
            peer_wait: Duration::from_secs_f64(self.zenoh_wait),
        })
    }

    /// Endpoint flags without `--zenoh` would be silently ignored: refuse them.
    pub fn check_unused(&self) -> Result<(), CliError> {
        let flag = if !self.listen.is_empty() {
            "--listen"
        } else if !self.connect.is_empty() {
            "--connect"
        } else if self.zenoh_config.is_some() {
            "--zenoh-config"
        } else {
            return Ok(());
        };
        Err(CliError::input(format!(
            "{flag} needs --zenoh (or, for `run`, --serve-robot)"
        )))
    }

    /// The robot name used in keys: `--bus-robot`, else `scenario_robot` (sanitized).
    pub fn robot_name(&self, scenario_robot: &str) -> Result<String, CliError> {
        match &self.bus_robot {
            Some(r) => {
                validate_segment("--bus-robot", r)?;
                Ok(r.clone())
            }
            None => Ok(sanitize_segment(scenario_robot)),
        }
    }

    /// With `--zenoh`: open the session and a sink under `hexskin/<robot>/` (robot from
    /// `--bus-robot` or [`DEFAULT_ROBOT`]). `None` without `--zenoh`.
    pub fn open(&self) -> Result<Option<BusSink>, CliError> {
        self.open_for(DEFAULT_ROBOT)
    }

    /// As [`BusArgs::open`], with the scenario's robot name as the default.
    pub fn open_for(&self, scenario_robot: &str) -> Result<Option<BusSink>, CliError> {
        if !self.zenoh {
            self.check_unused()?;
            return Ok(None);
        }
        let keys = Keys::new(&self.robot_name(scenario_robot)?)?;
        let opts = self.zenoh_options()?;
        let bus = ZenohBus::open(&opts)?;
        // one line saying where to find the run (stdout stays the report's)
        let place = match (opts.listen.is_empty(), opts.connect.is_empty()) {
            (false, _) => format!("listening on {}", opts.listen.join(", ")),
            (true, false) => format!("connected to {}", opts.connect.join(", ")),
            (true, true) if opts.config_file.is_some() => {
                "with the endpoints of --zenoh-config".into()
            }
            (true, true) => format!("listening on {DEFAULT_ENDPOINT}"),
        };
        eprintln!(
            "hexskin: publishing under {}/ on zenoh, {place}",
            keys.prefix()
        );
        Ok(Some(BusSink::new(bus, keys, self.encoding, self.bus_raw)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use engine::observe::*;

    fn sample_observations() -> Vec<Observation> {
        vec![
            Observation::Packet(RawPacket {
                t_ns: 1,
                interface: 0,
                bytes: vec![0xAB; 20],
            }),
            Observation::Sample(CellSample {
                t_ns: 2,
                cell_id: 17,
                fresh: 0b1011,
                force_n: [0.1, -0.25, 3.5],
                proximity: 0.75,
                accel_mps2: [0.0, 0.0, -9.81],
                temperature_c: 31.5,
            }),
            Observation::Event(TactileEvent {
                t_ns: 3,
                cell_id: 17,
                modality: "force".into(),
                level: 2,
                level_name: "medium".into(),
                value: 0.5,
            }),
            Observation::Topology(TopologySnapshot {
                t_ns: 4,
                epoch: 3,
                organized: true,
                cells: vec![
                    CellNeighbors {
                        cell_id: 1,
                        neighbors: [2, 0, 65534, 0],
                        hops: 1,
                        interface: 0,
                    },
                    CellNeighbors {
                        cell_id: 2,
                        neighbors: [0, 1, 0, 0],
                        hops: 2,
                        interface: 0,
                    },
                ],
            }),
            Observation::World(WorldState {
                t_ns: 5,
                robot: "hrp2".into(),
                joint_names: vec!["j1".into()],
                q_rad: vec![0.5],
                qd_rad_s: vec![-0.1],
                link_names: vec!["base".into()],
                link_poses: vec![Pose {
                    position: [1.0, 2.0, 3.0],
                    orientation: [0.0, 0.0, 0.0, 1.0],
                }],
                link_parts: vec![vec![PartState {
                    pose: Pose {
                        position: [1.0, 2.0, 3.1],
                        orientation: [0.0, 0.0, 0.0, 1.0],
                    },
                    shape: "box".into(),
                    size_m: [0.1, 0.2, 0.3],
                }]],
                cell_poses: vec![],
                cell_force_n: vec![0.0, 2.5],
                cell_proximity_m: vec![None, Some(0.02)],
                objects: vec![],
                contacts: vec![ContactState {
                    link: "base".into(),
                    point_m: [0.1; 3],
                    force_n: [0.0, 0.0, 1.0],
                }],
            }),
            Observation::State(StateChange {
                t_ns: 6,
                source: "grasp".into(),
                state: "approach".into(),
                detail: "".into(),
            }),
            Observation::State(StateChange {
                t_ns: 7,
                source: "selforg".into(),
                state: "structure".into(),
                detail: "{\"fraction\":0.5}".into(),
            }),
            Observation::Contacts(ContactEstimates {
                t_ns: 8,
                method: "intrinsic".into(),
                contacts: vec![ContactEstimate {
                    link: "link4".into(),
                    point_m: [0.1, 0.2, 0.3],
                    force_n: [0.0, -4.0, 1.5],
                }],
            }),
            Observation::Symbol(RecognizedSymbol {
                t_ns: 9,
                label: "7".into(),
                confidence: 0.9,
                top3: vec![
                    LabelScore {
                        label: "7".into(),
                        confidence: 0.9,
                    },
                    LabelScore {
                        label: "1".into(),
                        confidence: 0.05,
                    },
                ],
                charset: "digits".into(),
            }),
            Observation::Button(ButtonEvent {
                t_ns: 10,
                name: "F1".into(),
                kind: "function".into(),
                active: true,
                value: 1.0,
            }),
        ]
    }

    /// Decode a record back to the observation it came from, by its key.
    fn decode_record(r: &Record) -> Observation {
        match classify_key(&r.key) {
            KeyKind::SkinPackets => Observation::Packet(decode(&r.bytes, r.encoding).unwrap()),
            KeyKind::CellData(_) => Observation::Sample(decode(&r.bytes, r.encoding).unwrap()),
            KeyKind::SkinEvents => Observation::Event(decode(&r.bytes, r.encoding).unwrap()),
            KeyKind::SkinTopology => Observation::Topology(decode(&r.bytes, r.encoding).unwrap()),
            KeyKind::WorldState => Observation::World(decode(&r.bytes, r.encoding).unwrap()),
            KeyKind::ControlState | KeyKind::Selforg(_) | KeyKind::SkinCalibration => {
                Observation::State(decode(&r.bytes, r.encoding).unwrap())
            }
            KeyKind::EstimatorContacts => {
                Observation::Contacts(decode(&r.bytes, r.encoding).unwrap())
            }
            KeyKind::TouchSymbols => Observation::Symbol(decode(&r.bytes, r.encoding).unwrap()),
            KeyKind::Button(_) => Observation::Button(decode(&r.bytes, r.encoding).unwrap()),
            KeyKind::Other => panic!("unexpected key {}", r.key),
        }
    }

    #[test]
    fn keys_follow_spec() {
        let k = Keys::new("hrp2").unwrap();
        assert_eq!(k.cell_data(42), "hexskin/hrp2/skin/cells/42/data");
        assert_eq!(k.skin_events(), "hexskin/hrp2/skin/events");
        assert_eq!(k.skin_topology(), "hexskin/hrp2/skin/topology");
        assert_eq!(k.control_state(), "hexskin/hrp2/control/state");
        assert_eq!(k.estimator_contacts(), "hexskin/hrp2/estimator/contacts");
        assert_eq!(k.touch_symbols(), "hexskin/hrp2/touch/symbols");
        assert_eq!(k.button("stop").unwrap(), "hexskin/hrp2/buttons/stop");
        assert_eq!(k.selforg("smm").unwrap(), "hexskin/hrp2/selforg/smm");
        assert_eq!(k.teach(TeachStream::Touch), "hexskin/hrp2/teach/touch");
        assert_eq!(k.teach(TeachStream::Correct), "hexskin/hrp2/teach/correct");
        assert_eq!(k.teach(TeachStream::Motion), "hexskin/hrp2/teach/motion");
        assert_eq!(k.teach(TeachStream::Stop), "hexskin/hrp2/teach/stop");
        assert_eq!(k.world_state(), "hexskin/hrp2/world/state");
        // Every key is a valid zenoh key expression.
        for key in [
            k.cell_data(0),
            k.skin_events(),
            k.world_state(),
            k.button("a-b_c.1").unwrap(),
        ] {
            assert!(
                zenoh::key_expr::KeyExpr::try_from(key.clone()).is_ok(),
                "{key}"
            );
        }
    }

    #[test]
    fn bad_names_are_refused_with_an_input_error() {
        for bad in ["", "a/b", "a*", "$x", "a#b", "what?", "two words", "tab\t"] {
            let e = Keys::new(bad).unwrap_err();
            assert_eq!(e.code, 2, "{bad:?}");
            assert!(e.msg.contains("robot name"), "{}", e.msg);
            assert!(!e.msg.contains('\n'));
            let k = Keys::new("r").unwrap();
            assert_eq!(k.button(bad).unwrap_err().code, 2);
            assert_eq!(k.selforg(bad).unwrap_err().code, 2);
        }
        assert!(Keys::new("sara-7_b.x").is_ok());
        assert_eq!(sanitize_segment("a/b*c d"), "a_b_c_d");
        assert_eq!(sanitize_segment(""), "_");
        assert!(validate_segment("x", &sanitize_segment("?$#/ ")).is_ok());
    }

    #[test]
    fn classify_key_reads_back_the_spec_keys() {
        let k = Keys::new("r").unwrap();
        assert_eq!(classify_key(&k.cell_data(65535)), KeyKind::CellData(65535));
        assert_eq!(classify_key(&k.skin_events()), KeyKind::SkinEvents);
        assert_eq!(classify_key(&k.skin_topology()), KeyKind::SkinTopology);
        assert_eq!(classify_key(&k.control_state()), KeyKind::ControlState);
        assert_eq!(
            classify_key(&k.selforg("smm").unwrap()),
            KeyKind::Selforg("smm".into())
        );
        assert_eq!(classify_key(&k.world_state()), KeyKind::WorldState);
        assert_eq!(classify_key(&k.touch_symbols()), KeyKind::TouchSymbols);
        assert_eq!(
            classify_key(&k.estimator_contacts()),
            KeyKind::EstimatorContacts
        );
        assert_eq!(
            classify_key(&k.button("F1").unwrap()),
            KeyKind::Button("F1".into())
        );
        assert_eq!(classify_key(&k.teach(TeachStream::Touch)), KeyKind::Other);
        assert_eq!(
            classify_key("hexskin/r/skin/cells/notanumber/data"),
            KeyKind::Other
        );
        assert_eq!(classify_key("other/r/skin/events"), KeyKind::Other);
    }

    #[test]
    fn zenoh_encodings_are_declared_and_recognized() {
        assert_eq!(Encoding::Json.to_zenoh().to_string(), "application/json");
        assert_eq!(
            Encoding::Bincode.to_zenoh().to_string(),
            "application/octet-stream;bincode"
        );
        for e in [Encoding::Json, Encoding::Bincode] {
            assert_eq!(Encoding::from_zenoh(&e.to_zenoh()), Some(e));
        }
        assert_eq!(
            Encoding::from_zenoh(&zenoh::bytes::Encoding::APPLICATION_OCTET_STREAM),
            None
        );
        assert_eq!(
            Encoding::from_zenoh(&zenoh::bytes::Encoding::TEXT_PLAIN),
            None
        );
        assert_eq!(Encoding::default(), Encoding::Bincode);
    }

    #[test]
    fn both_encodings_round_trip_every_observation_through_the_sink() {
        for enc in [Encoding::Json, Encoding::Bincode] {
            let mut sink = BusSink::new(InMemoryBus::new(), Keys::new("hrp2").unwrap(), enc, true);
            let obs = sample_observations();
            for o in &obs {
                sink.observe(o).unwrap();
            }
            sink.finish().unwrap();
            assert_eq!(sink.published(), obs.len() as u64);
            let bus = sink.into_bus();
            assert!(bus.closed);
            assert_eq!(bus.records.len(), obs.len());
            for (r, o) in bus.records.iter().zip(&obs) {
                assert_eq!(r.encoding, enc);
                assert_eq!(&decode_record(r), o, "{enc} on {}", r.key);
            }
            let keys: Vec<&str> = bus.records.iter().map(|r| r.key.as_str()).collect();
            assert_eq!(
                keys,
                [
                    "hexskin/hrp2/skin/packets",
                    "hexskin/hrp2/skin/cells/17/data",
                    "hexskin/hrp2/skin/events",
                    "hexskin/hrp2/skin/topology",
                    "hexskin/hrp2/world/state",
                    "hexskin/hrp2/control/state",
                    "hexskin/hrp2/selforg/structure",
                    "hexskin/hrp2/estimator/contacts",
                    "hexskin/hrp2/touch/symbols",
                    "hexskin/hrp2/buttons/F1",
                ]
            );
        }
    }

    #[test]
    fn json_field_names_are_the_rust_field_names() {
        let obs = sample_observations();
        let Observation::Sample(s) = &obs[1] else {
            unreachable!()
        };
        let v: serde_json::Value =
            serde_json::from_slice(&encode(s, Encoding::Json).unwrap()).unwrap();
        let mut fields: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        fields.sort();
        assert_eq!(
            fields,
            [
                "accel_mps2",
                "cell_id",
                "force_n",
                "fresh",
                "proximity",
                "t_ns",
                "temperature_c"
            ]
        );
        assert_eq!(v["cell_id"], 17);
        assert_eq!(v["force_n"][2], 3.5);
    }

    #[test]
    fn bincode_is_the_compact_documented_layout() {
        let e = TactileEvent {
            t_ns: 300,
            cell_id: 5,
            modality: "force".into(),
            level: 2,
            level_name: "lo".into(),
            value: 1.0,
        };
        let b = encode(&e, Encoding::Bincode).unwrap();
        let mut want = vec![251, 0x2c, 0x01]; // varint u64 300
        want.push(5); // varint u16
        want.push(5);
        want.extend_from_slice(b"force");
        want.push(2);
        want.push(2);
        want.extend_from_slice(b"lo");
        want.extend_from_slice(&1.0f64.to_le_bytes());
        assert_eq!(b, want);
        assert!(b.len() < encode(&e, Encoding::Json).unwrap().len());
    }

    #[test]
    fn raw_packets_are_not_published_by_default() {
        let mut sink = BusSink::new(
            InMemoryBus::new(),
            Keys::new("r").unwrap(),
            Encoding::Json,
            false,
        );
        for o in sample_observations() {
            sink.observe(&o).unwrap();
        }
        let bus = sink.into_bus();
        assert_eq!(bus.records.len(), sample_observations().len() - 1);
        assert!(
            bus.records
                .iter()
                .all(|r| !r.key.ends_with("/skin/packets"))
        );
    }

    #[test]
    fn selforg_stage_comes_from_source_or_state_and_is_sanitized() {
        let sink = BusSink::new(
            InMemoryBus::new(),
            Keys::new("r").unwrap(),
            Encoding::Json,
            false,
        );
        let st = |source: &str, state: &str| {
            Observation::State(StateChange {
                t_ns: 0,
                source: source.into(),
                state: state.into(),
                detail: String::new(),
            })
        };
        assert_eq!(
            sink.key_for(&st("selforg", "smm")).unwrap(),
            "hexskin/r/selforg/smm"
        );
        assert_eq!(
            sink.key_for(&st("selforg/structure", "move")).unwrap(),
            "hexskin/r/selforg/structure"
        );
        assert_eq!(
            sink.key_for(&st("selforg", "a/b")).unwrap(),
            "hexskin/r/selforg/a_b"
        );
        assert_eq!(
            sink.key_for(&st("grasp", "hug")).unwrap(),
            "hexskin/r/control/state"
        );
    }

    #[test]
    fn decoding_garbage_is_an_error_not_a_panic() {
        let garbage: Vec<&[u8]> = vec![
            b"",
            b"\xff\xff\xff\xff\xff\xff\xff\xff\xff",
            b"{not json",
            b"\x05ab",
        ];
        for g in garbage {
            for enc in [Encoding::Json, Encoding::Bincode] {
                assert!(decode::<TactileEvent>(g, enc).is_err());
                assert!(decode::<WorldState>(g, enc).is_err());
            }
            // The watcher's display never panics either.
            let v = payload_to_json("hexskin/r/world/state", Some(Encoding::Bincode), g);
            assert_eq!(v["bytes"], g.len());
        }
        // A huge claimed length is refused, not allocated.
        // t_ns, cell_id, an empty modality, level, then a level_name that claims 2^60 bytes.
        let mut huge = vec![0u8, 0, 0, 0];
        huge.push(253);
        huge.extend_from_slice(&(1u64 << 60).to_le_bytes());
        assert!(decode::<TactileEvent>(&huge, Encoding::Bincode).is_err());
        // Trailing bytes are refused.
        let mut b = encode(
            &StateChange {
                t_ns: 1,
                source: "a".into(),
                state: "b".into(),
                detail: "c".into(),
            },
            Encoding::Bincode,
        )
        .unwrap();
        b.push(0);
        assert!(decode::<StateChange>(&b, Encoding::Bincode).is_err());
    }

    #[test]
    fn payload_to_json_decodes_bincode_by_key() {
        let ev = TactileEvent {
            t_ns: 9,
            cell_id: 3,
            modality: "proximity".into(),
            level: 4,
            level_name: "close".into(),
            value: 0.99,
        };
        let b = encode(&ev, Encoding::Bincode).unwrap();
        let v = payload_to_json("hexskin/x/skin/events", Some(Encoding::Bincode), &b);
        assert_eq!(v, serde_json::to_value(&ev).unwrap());
        // Unknown key: length and hex.
        let v = payload_to_json(
            "hexskin/x/touch/symbols",
            Some(Encoding::Bincode),
            &[1, 2, 0xfe],
        );
        assert_eq!(v, serde_json::json!({"bytes": 3, "hex": "0102fe"}));
        // JSON payloads are parsed whatever the key.
        let v = payload_to_json(
            "hexskin/x/touch/symbols",
            Some(Encoding::Json),
            b"{\"a\":1}",
        );
        assert_eq!(v["a"], 1);
    }

    #[test]
    fn endpoints_must_be_tcp_and_loopback_without_a_user_config() {
        for ok in [
            "tcp/127.0.0.1:7447",
            "tcp/[::1]:0",
            "tcp/localhost:9000",
            "tcp/127.0.0.1:7447#iface=lo",
        ] {
            assert!(check_endpoint(ok, true).is_ok(), "{ok}");
        }
        for bad in [
            "tcp/0.0.0.0:7447",
            "tcp/192.168.1.2:7447",
            "tcp/[::]:7447",
            "tcp/example.com:7447",
        ] {
            let e = check_endpoint(bad, true).unwrap_err();
            assert_eq!(e.code, 2);
            assert!(e.msg.contains("not a loopback"), "{}", e.msg);
            assert!(e.msg.contains("--zenoh-config"));
            // A user config makes it their choice.
            assert!(check_endpoint(bad, false).is_ok(), "{bad}");
        }
        for bad in [
            "127.0.0.1:7447",
            "udp/127.0.0.1:7447",
            "tcp/127.0.0.1",
            "tcp/127.0.0.1:99999",
            "",
        ] {
            let e = check_endpoint(bad, true).unwrap_err();
            assert_eq!(e.code, 2, "{bad}");
            assert!(e.msg.contains("endpoint"), "{}", e.msg);
        }
        // Through the CLI flags.
        let args = BusArgs {
            zenoh: true,
            connect: vec!["tcp/10.0.0.1:7447".into()],
            ..Default::default()
        };
        let e = args.open().err().unwrap();
        assert_eq!(e.code, 2);
        assert!(e.msg.contains("10.0.0.1"));
    }

    #[test]
    fn default_config_is_a_loopback_peer_without_scouting() {
        let c = zenoh_config(&ZenohOptions::default()).unwrap();
        assert_eq!(c.get_json("mode").unwrap(), "\"peer\"");
        assert_eq!(c.get_json("scouting/multicast/enabled").unwrap(), "false");
        assert_eq!(c.get_json("scouting/gossip/enabled").unwrap(), "false");
        assert_eq!(
            c.get_json("listen/endpoints").unwrap(),
            "[\"tcp/127.0.0.1:7447\"]"
        );
        assert_eq!(c.get_json("connect/endpoints").unwrap(), "[]");
        // With only --connect, nothing is listened on.
        let o = ZenohOptions {
            connect: vec!["tcp/127.0.0.1:1234".into()],
            ..Default::default()
        };
        let c = zenoh_config(&o).unwrap();
        assert_eq!(c.get_json("listen/endpoints").unwrap(), "[]");
        assert_eq!(
            c.get_json("connect/endpoints").unwrap(),
            "[\"tcp/127.0.0.1:1234\"]"
        );
        // The watcher's defaults: connect to the default endpoint.
        let o = ZenohOptions {
            default_listen: false,
            default_connect: true,
            ..Default::default()
        };
        let c = zenoh_config(&o).unwrap();
        assert_eq!(c.get_json("listen/endpoints").unwrap(), "[]");
        assert_eq!(
            c.get_json("connect/endpoints").unwrap(),
            "[\"tcp/127.0.0.1:7447\"]"
        );
    }

    #[test]
    fn user_config_file_errors_name_the_file() {
        let dir = std::env::temp_dir().join(format!("hexskin-bus-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let missing = dir.join("missing.json5");
        let e = zenoh_config(&ZenohOptions {
            config_file: Some(missing.clone()),
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.msg.contains("missing.json5"), "{}", e.msg);
        let bad = dir.join("bad.json5");
        std::fs::write(
            &bad,
            "{ mode: \"peer\", scouting: { multicast: { enabled: 42 } } }",
        )
        .unwrap();
        let e = zenoh_config(&ZenohOptions {
            config_file: Some(bad.clone()),
            ..Default::default()
        })
        .unwrap_err();
        assert_eq!(e.code, 2);
        assert!(e.msg.contains("bad.json5"), "{}", e.msg);
        assert!(!e.msg.contains('\n'));
        let good = dir.join("good.json5");
        std::fs::write(&good, "{ mode: \"peer\", listen: { endpoints: [\"tcp/127.0.0.1:0\"] }, scouting: { multicast: { enabled: false } } }")
            .unwrap();
        let c = zenoh_config(&ZenohOptions {
            config_file: Some(good.clone()),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(
            c.get_json("listen/endpoints").unwrap(),
            "[\"tcp/127.0.0.1:0\"]"
        );
        // Command-line endpoints override the file's, and any host is allowed with a file.
        let o = ZenohOptions {
            config_file: Some(good),
            listen: vec!["tcp/192.168.0.10:7447".into()],
            ..Default::default()
        };
        assert_eq!(
            zenoh_config(&o)
                .unwrap()
                .get_json("listen/endpoints")
                .unwrap(),
            "[\"tcp/192.168.0.10:7447\"]"
        );
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bus_args_validate() {
        assert!(BusArgs::default().open().unwrap().is_none());
        let a = BusArgs {
            zenoh: true,
            zenoh_wait: f64::NAN,
            ..Default::default()
        };
        assert_eq!(a.open().err().unwrap().code, 2);
        let a = BusArgs {
            zenoh: true,
            bus_robot: Some("a/b".into()),
            ..Default::default()
        };
        let e = a.open().err().unwrap();
        assert_eq!(e.code, 2);
        assert!(e.msg.contains("--bus-robot"));
        assert_eq!(BusArgs::default().robot_name("HRP 2").unwrap(), "HRP_2");
    }
}

#[cfg(test)]
mod session_error_tests {
    use super::*;

    #[test]
    fn a_port_in_use_is_bad_input_naming_the_endpoint_without_source_paths() {
        let zenoh_text = "Can not create a new TCP listener bound to tcp/127.0.0.1:7655: \
            [127.0.0.1:7655: Address already in use (os error 98) at /root/.cargo/registry/src/\
            zenoh-link-commons-1.10.2/src/tcp.rs:61.] at /root/x/unicast.rs:338.";
        let e = session_error(zenoh_text, &["tcp/127.0.0.1:7655".into()]);
        assert_eq!(e.code, 2);
        assert!(e.msg.contains("tcp/127.0.0.1:7655"), "{}", e.msg);
        assert!(!e.msg.contains(".rs"), "{}", e.msg);
        let e = session_error("something else at /root/x/y.rs:3.", &[]);
        assert_eq!(e.code, 1);
        assert_eq!(e.msg, "cannot open the zenoh session: something else");
    }
}
