//! The MCAP recorder (docs/RECORDING.md): every observation of a run into one `.mcap` file that Foxglove
//! opens, with `log_time` = `publish_time` = simulated time in nanoseconds.
//!
//! Channels (`json` messages with `jsonschema` schemas, but `/tf` and `/scene`: `protobuf`
//! messages with the Foxglove SDK's schemas, see [`crate::scene`]; `docs/RECORDING.md`):
//!
//! | topic | schema | what |
//! |---|---|---|
//! | `/skin/packets` | `hexskin.RawPacket` | every raw 20-byte packet at an interface, hex + decoded header |
//! | `/skin/samples` | `hexskin.CellSample` | every decoded cell sample |
//! | `/skin/events` | `hexskin.TactileEvent` | every tactile event |
//! | `/skin/topology` | `hexskin.TopologySnapshot` | every topology snapshot |
//! | `/control/state` | `hexskin.StateChange` | every controller / self-organization state change |
//! | `/world/state` | `hexskin.WorldState` | ground truth, decimated |
//! | `/tf` | `foxglove.FrameTransforms` | one transform per link (parent `world`), decimated |
//! | `/scene` | `foxglove.SceneUpdate` | cells coloured by force / proximity, objects, contacts, decimated |
//! | `/estimator/contacts` | `hexskin.ContactEstimates` | contacts estimated by a localization method |
//! | `/touch/symbols` | `hexskin.RecognizedSymbol` | symbols read from touch trajectories |
//! | `/buttons` | `hexskin.ButtonEvent` | virtual button and slider changes |
//!
//! The `hexskin.*` messages are what serde writes for the types of [`engine::observe`] (field names
//! as in Rust); their schemas list every field as required and allow no others. World states can
//! arrive at 1 kHz: `/world/state`, `/tf` and `/scene` keep one every
//! [`RecordOptions::world_period_ns`] of simulated time.
//!
//! Determinism: nothing here reads a clock. The MCAP header's library field is fixed, zstd runs
//! single-threaded (its output then depends only on its input), channel and schema IDs are
//! assigned in a fixed order, schema texts are written with sorted keys and protobuf fields in
//! tag order — so the same observations give the same bytes. The SDK's own MCAP writer is not
//! used: it adds a channel only with its first message (docs/RECORDING.md measures it).
//!
//! Nothing of a run is lost on the way out. While the run lasts the file is `NAME.partial.mcap`
//! beside the target (visible, not hidden; an existing target stays untouched until the new
//! recording is complete), renamed to the target when finished. A chunk is closed and flushed to
//! disk every simulated second ([`FLUSH_PERIOD_NS`], by the messages' times, so the
//! bytes stay the same for the same input): a crash (kill -9, power loss) leaves the partial file,
//! which readers stream up to its last complete chunk and [`recover`] rewrites whole. A recorder
//! dropped without [`ObservationSink::finish`] — a failed or interrupted run — finishes the file
//! (summary and footer) with what it got and notes it as kept ([`files::interrupt::note_kept`]).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::{Value, json};

use crate::scene;
use engine::observe::{Observation, ObservationSink, RawPacket};
use files::CliError;

/// Topic names.
pub mod topics {
    pub const PACKETS: &str = "/skin/packets";
    pub const SAMPLES: &str = "/skin/samples";
    pub const EVENTS: &str = "/skin/events";
    pub const TOPOLOGY: &str = "/skin/topology";
    pub const STATE: &str = "/control/state";
    pub const WORLD: &str = "/world/state";
    pub const TF: &str = "/tf";
    pub const SCENE: &str = "/scene";
    pub const CONTACTS: &str = "/estimator/contacts";
    pub const SYMBOLS: &str = "/touch/symbols";
    pub const BUTTONS: &str = "/buttons";
}

/// Number of channels in every recording.
pub const N_CHANNELS: usize = 11;

/// Every channel of a recording, in channel-ID order (IDs 1…11), with its schema name.
pub const CHANNELS: [(&str, &str); N_CHANNELS] = [
    (topics::PACKETS, "hexskin.RawPacket"),
    (topics::SAMPLES, "hexskin.CellSample"),
    (topics::EVENTS, "hexskin.TactileEvent"),
    (topics::TOPOLOGY, "hexskin.TopologySnapshot"),
    (topics::STATE, "hexskin.StateChange"),
    (topics::WORLD, "hexskin.WorldState"),
    (topics::TF, "foxglove.FrameTransforms"),
    (topics::SCENE, "foxglove.SceneUpdate"),
    (topics::CONTACTS, "hexskin.ContactEstimates"),
    (topics::SYMBOLS, "hexskin.RecognizedSymbol"),
    (topics::BUTTONS, "hexskin.ButtonEvent"),
];

const PACKETS: usize = 0;
const SAMPLES: usize = 1;
const EVENTS: usize = 2;
const TOPOLOGY: usize = 3;
const STATE: usize = 4;
const WORLD: usize = 5;
const TF: usize = 6;
const SCENE: usize = 7;
const CONTACTS: usize = 8;
const SYMBOLS: usize = 9;
const BUTTONS: usize = 10;

/// How to record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordOptions {
    /// Simulated time (ns) between two recorded world states (`/world/state`, `/tf`, `/scene`):
    /// a world state is kept when at least this much time has passed since the last kept one.
    /// 0 keeps every one. Default 20 ms (50 Hz).
    pub world_period_ns: u64,
    /// How `/scene` draws cells and contacts.
    pub style: scene::Style,
    /// Compress chunks with zstd (single-threaded, deterministic). Default on.
    pub compress: bool,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            world_period_ns: 20_000_000,
            style: scene::Style::default(),
            compress: true,
        }
    }
}

/// The value written in the MCAP header's `library` field (fixed: no version, host or time).
pub const LIBRARY: &str = "hexskin";

/// The writer settings every hexskin MCAP uses: a fixed library field, zstd single-threaded
/// (its output then depends only on its input), or no compression.
fn write_options(compress: bool) -> mcap::WriteOptions {
    mcap::WriteOptions::new()
        .library(LIBRARY)
        .profile("")
        .compression(compress.then_some(mcap::Compression::Zstd))
        .compression_level(3)
        .compression_threads(0)
}

/// Where a recording for `target` is written until it is finished: `out.partial.mcap` for
/// `out.mcap` (a name without the `.mcap` extension gets `.partial` appended).
pub fn partial_path(target: &Path) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let partial = match name.strip_suffix(".mcap") {
        Some(stem) => format!("{stem}.partial.mcap"),
        None => format!("{name}.partial"),
    };
    target.with_file_name(partial)
}

/// A chunk is closed and flushed to disk at least this often in the messages' (simulated) time.
pub const FLUSH_PERIOD_NS: u64 = 1_000_000_000;

/// Where [`Encoder::encode`] puts a message: `(channel index, time ns, bytes)`.
pub type Emit<'a> = dyn FnMut(usize, u64, &[u8]) -> Result<(), CliError> + 'a;

/// Turns observations into the messages of the [`CHANNELS`]: `(channel index, time ns, JSON
/// bytes)`, decimating world states to [`RecordOptions::world_period_ns`]. The recorder and the
/// live view (`live`) share it, so a live client sees the bytes a recording holds.
#[derive(Debug, Clone)]
pub struct Encoder {
    options: RecordOptions,
    last_world_ns: Option<u64>,
    skipped_world: u64,
}

impl Encoder {
    pub fn new(options: RecordOptions) -> Result<Self, CliError> {
        let style = &options.style;
        if !(style.force_full_scale_n > 0.0 && style.proximity_range_m > 0.0) {
            return Err(CliError::input(
                "recording: force_full_scale_n and proximity_range_m must be positive",
            ));
        }
        Ok(Self {
            options,
            last_world_ns: None,
            skipped_world: 0,
        })
    }

    pub fn options(&self) -> &RecordOptions {
        &self.options
    }

    /// World states not encoded because of decimation.
    pub fn skipped_world_states(&self) -> u64 {
        self.skipped_world
    }

    /// Hand `emit` the messages of `o`, on the channels `wanted` accepts (the others are not
    /// serialized; decimation advances all the same, so what is kept never depends on who
    /// listens).
    pub fn encode(
        &mut self,
        o: &Observation,
        wanted: &dyn Fn(usize) -> bool,
        emit: &mut Emit<'_>,
    ) -> Result<(), CliError> {
        let mut json = |channel: usize, t_ns: u64, x: &dyn erased::Json| {
            if !wanted(channel) {
                return Ok(());
            }
            let data = x.to_json()?;
            emit(channel, t_ns, &data)
        };
        match o {
            Observation::Packet(p) => json(PACKETS, p.t_ns, &PacketRecord::new(p)),
            Observation::Sample(s) => json(SAMPLES, s.t_ns, s),
            Observation::Event(e) => json(EVENTS, e.t_ns, e),
            Observation::Topology(t) => json(TOPOLOGY, t.t_ns, t),
            Observation::State(s) => json(STATE, s.t_ns, s),
            Observation::Contacts(c) => json(CONTACTS, c.t_ns, c),
            Observation::Symbol(x) => json(SYMBOLS, x.t_ns, x),
            Observation::Button(b) => json(BUTTONS, b.t_ns, b),
            Observation::World(w) => {
                if let Some(last) = self.last_world_ns
                    && w.t_ns.saturating_sub(last) < self.options.world_period_ns
                {
                    self.skipped_world += 1;
                    return Ok(());
                }
                self.last_world_ns = Some(w.t_ns);
                json(WORLD, w.t_ns, w)?;
                if wanted(TF) {
                    emit(TF, w.t_ns, &scene::encode(&scene::frame_transforms(w))?)?;
                }
                if wanted(SCENE) {
                    let update = scene::scene_update(w, &self.options.style);
                    emit(SCENE, w.t_ns, &scene::encode(&update)?)?;
                }
                Ok(())
            }
        }
    }
}

/// `serde_json::to_vec` behind a trait object, so one closure serializes every message type.
mod erased {
    use files::CliError;

    pub trait Json {
        fn to_json(&self) -> Result<Vec<u8>, CliError>;
    }

    impl<T: serde::Serialize> Json for T {
        fn to_json(&self) -> Result<Vec<u8>, CliError> {
            serde_json::to_vec(self)
                .map_err(|e| CliError::runtime(format!("cannot encode a message: {e}")))
        }
    }
}

/// One channel as a recording and the live view declare it.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelSpec {
    pub topic: &'static str,
    pub schema_name: &'static str,
    /// `jsonschema` or `protobuf`.
    pub schema_encoding: &'static str,
    /// The schema: JSON text with sorted keys, or a protobuf `FileDescriptorSet`.
    pub schema: Vec<u8>,
    /// `json` or `protobuf`.
    pub message_encoding: &'static str,
}

/// Every channel, in [`CHANNELS`] order: hexskin's own as `json` with `jsonschema` schemas,
/// `/tf` and `/scene` as `protobuf` with the Foxglove SDK's schemas.
pub fn channel_schemas() -> Vec<ChannelSpec> {
    CHANNELS
        .iter()
        .zip(schemas())
        .map(|(&(topic, schema_name), json)| match json {
            Some(schema) => ChannelSpec {
                topic,
                schema_name,
                schema_encoding: "jsonschema",
                schema: canonical_json(&schema).into_bytes(),
                message_encoding: "json",
            },
            None => {
                let sdk = match topic {
                    topics::TF => {
                        <foxglove::messages::FrameTransforms as foxglove::Encode>::get_schema()
                    }
                    _ => <foxglove::messages::SceneUpdate as foxglove::Encode>::get_schema(),
                }
                .expect("the SDK's well-known messages have schemas");
                debug_assert_eq!(sdk.name, schema_name);
                ChannelSpec {
                    topic,
                    schema_name,
                    schema_encoding: "protobuf",
                    schema: sdk.data.into_owned(),
                    message_encoding: "protobuf",
                }
            }
        })
        .collect()
}

/// Writes observations to an MCAP file. See the module documentation.
pub struct McapRecorder {
    encoder: Encoder,
    file: McapFile,
}

/// The file side of a recording: the MCAP writer and where it goes.
struct McapFile {
    path: PathBuf,
    /// Where the recording is written until it is finished.
    partial: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    /// The message time of the last chunk flush.
    flushed_ns: u64,
    channel_ids: [u16; N_CHANNELS],
    counts: [u64; N_CHANNELS],
    finished: bool,
}

impl McapRecorder {
    /// Start a recording at `path` (written to [`partial_path`] until finished; an existing file
    /// at `path` is replaced then). A path whose directory does not exist or cannot be written is
    /// bad input.
    pub fn create(path: &Path, options: RecordOptions) -> Result<Self, CliError> {
        if path.file_name().is_none() {
            return Err(CliError::input(format!(
                "{}: not a file path",
                path.display()
            )));
        }
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !dir.is_dir() {
            return Err(CliError::input(format!(
                "{}: cannot create recording: directory {} does not exist",
                path.display(),
                dir.display()
            )));
        }
        if path.is_dir() {
            return Err(CliError::input(format!(
                "{}: cannot create recording: it is a directory",
                path.display()
            )));
        }
        let encoder = Encoder::new(options)?;
        let partial = partial_path(path);
        let file = File::create(&partial).map_err(|e| {
            CliError::input(format!("{}: cannot create recording: {e}", path.display()))
        })?;
        let mut out = McapFile {
            path: path.to_path_buf(),
            partial,
            writer: None,
            flushed_ns: 0,
            channel_ids: [0; N_CHANNELS],
            counts: [0; N_CHANNELS],
            finished: false,
        };
        let opts = write_options(encoder.options().compress);
        let mut writer = opts
            .create(BufWriter::new(file))
            .map_err(|e| out.write_error(e))?;
        let no_metadata = BTreeMap::new();
        for (i, c) in channel_schemas().into_iter().enumerate() {
            let schema_id = writer
                .add_schema(c.schema_name, c.schema_encoding, &c.schema)
                .map_err(|e| out.write_error(e))?;
            out.channel_ids[i] = writer
                .add_channel(schema_id, c.topic, c.message_encoding, &no_metadata)
                .map_err(|e| out.write_error(e))?;
        }
        out.writer = Some(writer);
        Ok(Self { encoder, file: out })
    }

    /// The target path (where `finish` puts the file).
    pub fn path(&self) -> &Path {
        &self.file.path
    }

    /// Messages written so far per topic.
    pub fn counts(&self) -> BTreeMap<&'static str, u64> {
        CHANNELS
            .iter()
            .zip(self.file.counts)
            .map(|((t, _), n)| (*t, n))
            .collect()
    }

    /// World states not recorded because of decimation.
    pub fn skipped_world_states(&self) -> u64 {
        self.encoder.skipped_world_states()
    }
}

impl McapFile {
    fn write_error(&self, e: impl std::fmt::Display) -> CliError {
        CliError::runtime(format!(
            "{}: cannot write recording: {e}",
            self.path.display()
        ))
    }

    fn write(&mut self, channel: usize, t_ns: u64, data: &[u8]) -> Result<(), CliError> {
        let Some(writer) = self.writer.as_mut() else {
            return Err(CliError::runtime(format!(
                "{}: recording already finished",
                self.path.display()
            )));
        };
        let header = mcap::records::MessageHeader {
            channel_id: self.channel_ids[channel],
            sequence: self.counts[channel] as u32,
            log_time: t_ns,
            publish_time: t_ns,
        };
        let mut r = writer.write_to_known_channel(&header, data);
        if r.is_ok() && t_ns >= self.flushed_ns + FLUSH_PERIOD_NS {
            // close the chunk and put it on disk: a crash keeps everything before it
            r = writer.flush();
            self.flushed_ns = t_ns;
        }
        r.map_err(|e| self.write_error(e))?;
        self.counts[channel] += 1;
        Ok(())
    }

    /// Close the MCAP (summary, footer), sync it and rename it to the target. Calling it again
    /// does nothing.
    fn finish(&mut self) -> Result<(), CliError> {
        if self.finished {
            return Ok(());
        }
        let Some(mut writer) = self.writer.take() else {
            return Err(CliError::runtime(format!(
                "{}: recording failed",
                self.path.display()
            )));
        };
        let result = (|| -> Result<(), String> {
            writer.finish().map_err(|e| e.to_string())?;
            let file = writer
                .into_inner()
                .into_inner()
                .map_err(|e| e.error().to_string())?;
            file.sync_all().map_err(|e| e.to_string())?;
            drop(file);
            std::fs::rename(&self.partial, &self.path).map_err(|e| e.to_string())
        })();
        self.finished = true;
        result.map_err(|e| self.write_error(e))?;
        if files::interrupt::requested().is_some() {
            files::interrupt::note_kept(self.kept_line());
        }
        Ok(())
    }

    fn kept_line(&self) -> String {
        format!(
            "{} ({} messages, up to where the run stopped)",
            self.path.display(),
            self.counts.iter().sum::<u64>()
        )
    }
}

impl ObservationSink for McapRecorder {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        let file = &mut self.file;
        self.encoder
            .encode(o, &|_| true, &mut |c, t_ns, data| file.write(c, t_ns, data))
    }

    /// Close the MCAP (summary, footer), sync it and rename it to the target. Calling it again
    /// does nothing.
    fn finish(&mut self) -> Result<(), CliError> {
        self.file.finish()
    }
}

impl Drop for McapFile {
    fn drop(&mut self) {
        // a run that failed or was interrupted: keep what it recorded, as a complete file
        if !self.finished
            && self.writer.is_some()
            && self.finish().is_ok()
            && files::interrupt::requested().is_none()
        {
            files::interrupt::note_kept(self.kept_line());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Messages

/// One raw packet on `/skin/packets` (schema `hexskin.RawPacket`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PacketRecord {
    pub t_ns: u64,
    pub interface: u16,
    /// The bytes as lowercase hex, two digits per byte (40 digits for a 20-byte packet).
    pub hex: String,
    /// Packet kind name (`Sample`, `Event`, `Probe`, …) when the bytes decode, else `invalid`.
    pub kind: String,
    /// Header fields read from bytes 1..3 (little-endian) and 3, when there are at least 4 bytes.
    pub addr: Option<u16>,
    pub seq: Option<u8>,
    /// Whether the bytes decode (length 20, check byte, kind, fields); `error` says why not.
    pub valid: bool,
    pub error: Option<String>,
}

impl PacketRecord {
    pub fn new(p: &RawPacket) -> Self {
        use std::fmt::Write as _;
        let mut hex = String::with_capacity(2 * p.bytes.len());
        for b in &p.bytes {
            let _ = write!(hex, "{b:02x}");
        }
        let (addr, seq) = if p.bytes.len() >= 4 {
            (
                Some(u16::from_le_bytes([p.bytes[1], p.bytes[2]])),
                Some(p.bytes[3]),
            )
        } else {
            (None, None)
        };
        let decoded = match <&cells::Wire>::try_from(p.bytes.as_slice()) {
            Ok(w) => cells::Packet::decode(w).map_err(|e| e.to_string()),
            Err(_) => Err(format!(
                "{} bytes, not {}",
                p.bytes.len(),
                cells::PACKET_LEN
            )),
        };
        let (kind, valid, error) = match decoded {
            Ok(pkt) => (format!("{:?}", pkt.kind()), true, None),
            Err(e) => ("invalid".to_string(), false, Some(e)),
        };
        Self {
            t_ns: p.t_ns,
            interface: p.interface,
            hex,
            kind,
            addr,
            seq,
            valid,
            error,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Schemas

/// Serialize JSON with object keys sorted at every level, whatever the `serde_json` features.
pub fn canonical_json(v: &Value) -> String {
    fn put(v: &Value, out: &mut String) {
        match v {
            Value::Object(m) => {
                let mut keys: Vec<&String> = m.keys().collect();
                keys.sort();
                out.push('{');
                for (i, k) in keys.into_iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    out.push_str(&Value::String(k.clone()).to_string());
                    out.push(':');
                    put(&m[k], out);
                }
                out.push('}');
            }
            Value::Array(a) => {
                out.push('[');
                for (i, x) in a.iter().enumerate() {
                    if i > 0 {
                        out.push(',');
                    }
                    put(x, out);
                }
                out.push(']');
            }
            _ => out.push_str(&v.to_string()),
        }
    }
    let mut out = String::new();
    put(v, &mut out);
    out
}

/// The JSON schema of each channel, in [`CHANNELS`] order; `None` for the two Foxglove
/// channels, whose protobuf schemas come from the SDK ([`channel_schemas`]).
pub fn schemas() -> Vec<Option<Value>> {
    vec![
        Some(raw_packet_schema()),
        Some(cell_sample_schema()),
        Some(tactile_event_schema()),
        Some(topology_schema()),
        Some(state_change_schema()),
        Some(world_state_schema()),
        None,
        None,
        Some(contact_estimates_schema()),
        Some(recognized_symbol_schema()),
        Some(button_event_schema()),
    ]
}

const DRAFT: &str = "https://json-schema.org/draft/2020-12/schema";

/// A closed object: every property required, no others.
fn strict(title: Option<&str>, description: &str, props: Vec<(&str, Value)>) -> Value {
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let properties: serde_json::Map<String, Value> =
        props.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    let mut v = json!({
        "type": "object",
        "description": description,
        "properties": properties,
        "required": required,
        "additionalProperties": false,
    });
    if let Some(t) = title {
        v["title"] = json!(t);
        v["$schema"] = json!(DRAFT);
    }
    v
}

fn uint(max: u64, description: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "maximum": max, "description": description})
}

fn number(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn string(description: &str) -> Value {
    json!({"type": "string", "description": description})
}

fn numbers(n: usize, description: &str) -> Value {
    json!({"type": "array", "items": {"type": "number"}, "minItems": n, "maxItems": n,
           "description": description})
}

fn array(items: Value, description: &str) -> Value {
    json!({"type": "array", "items": items, "description": description})
}

fn raw_packet_schema() -> Value {
    strict(
        Some("hexskin.RawPacket"),
        "A raw cell packet as it reached an interface",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("interface", uint(u16::MAX as u64, "Interface number")),
            (
                "hex",
                json!({"type": "string", "pattern": "^([0-9a-f]{2})*$",
                       "description": "The packet bytes, lowercase hex, two digits per byte"}),
            ),
            (
                "kind",
                string("Decoded packet kind (Sample, Event, Probe, ...) or `invalid`"),
            ),
            (
                "addr",
                json!({"type": ["integer", "null"], "minimum": 0, "maximum": 65535,
                       "description": "Bytes 1..3 little-endian (source cell ID upward)"}),
            ),
            (
                "seq",
                json!({"type": ["integer", "null"], "minimum": 0, "maximum": 255,
                       "description": "Byte 3: per-source sequence number"}),
            ),
            (
                "valid",
                json!({"type": "boolean", "description": "Whether the bytes decode"}),
            ),
            (
                "error",
                json!({"type": ["string", "null"], "description": "Why the bytes do not decode"}),
            ),
        ],
    )
}

fn cell_sample_schema() -> Value {
    strict(
        Some("hexskin.CellSample"),
        "A decoded cell sample, physical units",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("cell_id", uint(u16::MAX as u64, "Network cell ID")),
            (
                "fresh",
                uint(
                    u8::MAX as u64,
                    "Fresh values: bit 0 force, 1 proximity, 2 acceleration, 3 temperature",
                ),
            ),
            ("force_n", numbers(3, "Three normal forces (N)")),
            (
                "proximity",
                number("Normalized proximity in [0, 1] (1 = contact)"),
            ),
            ("accel_mps2", numbers(3, "Acceleration (m/s²)")),
            ("temperature_c", number("Temperature (°C)")),
        ],
    )
}

fn tactile_event_schema() -> Value {
    strict(
        Some("hexskin.TactileEvent"),
        "A level change of force or proximity at one cell",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("cell_id", uint(u16::MAX as u64, "Network cell ID")),
            ("modality", string("`force` or `proximity`")),
            (
                "level",
                uint(
                    u8::MAX as u64,
                    "Level index (0 = none … 4 = pain / close contact)",
                ),
            ),
            ("level_name", string("Level name")),
            ("value", number("Normalized reading that caused the event")),
        ],
    )
}

fn topology_schema() -> Value {
    let neighbors = strict(
        None,
        "One cell's neighbours",
        vec![
            ("cell_id", uint(u16::MAX as u64, "Network cell ID")),
            (
                "neighbors",
                json!({"type": "array", "items": {"type": "integer", "minimum": 0, "maximum": 65535},
                       "minItems": 4, "maxItems": 4,
                       "description": "Neighbour ID per port (0 = none, 65534 = an interface)"}),
            ),
            ("hops", uint(u16::MAX as u64, "Hops to the interface")),
            (
                "interface",
                uint(u16::MAX as u64, "Interface the cell reports to"),
            ),
        ],
    );
    strict(
        Some("hexskin.TopologySnapshot"),
        "The network topology as the host knows it",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("epoch", uint(u16::MAX as u64, "Self-organization epoch")),
            (
                "organized",
                json!({"type": "boolean", "description": "Whether organization finished"}),
            ),
            ("cells", array(neighbors, "Cells")),
        ],
    )
}

fn state_change_schema() -> Value {
    strict(
        Some("hexskin.StateChange"),
        "A state change of a controller or a self-organization stage",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("source", string("What changed state")),
            ("state", string("The new state")),
            ("detail", string("Free-form detail")),
        ],
    )
}

fn contact_estimates_schema() -> Value {
    let contact = strict(
        None,
        "One estimated contact",
        vec![
            ("link", string("Link the contact is on")),
            ("point_m", numbers(3, "Contact point, world frame (m)")),
            ("force_n", numbers(3, "Force on the robot, world frame (N)")),
        ],
    );
    strict(
        Some("hexskin.ContactEstimates"),
        "The contacts one localization method sees at one instant",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("method", string("`intrinsic` or `skin`")),
            (
                "contacts",
                array(contact, "Estimated contacts (empty: none)"),
            ),
        ],
    )
}

fn recognized_symbol_schema() -> Value {
    let score = strict(
        None,
        "A label and its confidence",
        vec![
            ("label", string("Class label")),
            ("confidence", number("Softmax probability")),
        ],
    );
    strict(
        Some("hexskin.RecognizedSymbol"),
        "A symbol read from a touch trajectory",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("label", string("Best label")),
            ("confidence", number("Its softmax probability")),
            ("top3", array(score, "The three best labels, best first")),
            ("charset", string("`digits`, `letters` or `all`")),
        ],
    )
}

fn button_event_schema() -> Value {
    strict(
        Some("hexskin.ButtonEvent"),
        "A virtual button or slider on the skin changed",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("name", string("Button name")),
            (
                "kind",
                string("`function`, `continuous`, `slider` or `arrow`"),
            ),
            (
                "active",
                json!({"type": "boolean", "description": "Pressed now"}),
            ),
            (
                "value",
                number("1/0, force (N), or normalized slider position"),
            ),
        ],
    )
}

fn pose_schema(description: &str) -> Value {
    strict(
        None,
        description,
        vec![
            ("position", numbers(3, "Translation (m)")),
            ("orientation", numbers(4, "Unit quaternion (x, y, z, w)")),
        ],
    )
}

fn world_state_schema() -> Value {
    let part = strict(
        None,
        "One convex part of an object or of the robot",
        vec![
            (
                "pose",
                pose_schema("World pose of the part (cylinders and capsules along its z axis)"),
            ),
            ("shape", string("`box`, `cylinder`, `sphere` or `capsule`")),
            (
                "size_m",
                numbers(
                    3,
                    "Full extents (m): box [x, y, z]; cylinder, capsule [d, d, length]; sphere [d, d, d]",
                ),
            ),
        ],
    );
    let object = strict(
        None,
        "An object of the world",
        vec![
            ("name", string("Object name")),
            ("kind", string("`object`, `human` or `table`")),
            ("pose", pose_schema("World pose of the body frame")),
            (
                "parts",
                array(part.clone(), "The convex parts it is made of"),
            ),
        ],
    );
    let contact = strict(
        None,
        "A contact on the robot",
        vec![
            ("link", string("Link name")),
            ("point_m", numbers(3, "Contact point, world (m)")),
            ("force_n", numbers(3, "Force on the robot (N)")),
        ],
    );
    let strings = |d: &str| array(json!({"type": "string"}), d);
    let nums = |d: &str| array(json!({"type": "number"}), d);
    strict(
        Some("hexskin.WorldState"),
        "Ground truth of the simulated world at one instant",
        vec![
            ("t_ns", uint(u64::MAX, "Simulated time (ns)")),
            ("robot", string("Robot name")),
            ("joint_names", strings("Joint names, DoF order")),
            ("q_rad", nums("Joint positions (rad)")),
            ("qd_rad_s", nums("Joint velocities (rad/s)")),
            ("link_names", strings("Link names")),
            (
                "link_poses",
                array(pose_schema("Link world pose"), "World pose of every link"),
            ),
            (
                "link_parts",
                array(
                    array(part, "The link's collision shapes"),
                    "The robot's collision geometry per link, world poses (a mesh as its bounding box)",
                ),
            ),
            (
                "cell_poses",
                array(
                    pose_schema("Cell world pose"),
                    "World pose of every cell, by cell index",
                ),
            ),
            ("cell_force_n", nums("Total normal force per cell (N)")),
            (
                "cell_proximity_m",
                array(
                    json!({"type": ["number", "null"]}),
                    "Proximity distance per cell (m), null beyond range",
                ),
            ),
            ("objects", array(object, "Objects")),
            ("contacts", array(contact, "Contacts")),
        ],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn canonical_json_sorts_keys_at_every_level() {
        let v = json!({"b": 1, "a": {"d": [ {"z": 1, "y": 2} ], "c": "x"}});
        assert_eq!(
            canonical_json(&v),
            r#"{"a":{"c":"x","d":[{"y":2,"z":1}]},"b":1}"#
        );
    }

    #[test]
    fn packet_record_decodes_kind_and_flags_bad_bytes() {
        let pkt = cells::Packet::new(7, 3, cells::Body::Hello).encode();
        let ok = PacketRecord::new(&RawPacket {
            t_ns: 5,
            interface: 2,
            bytes: pkt.to_vec(),
        });
        assert_eq!(ok.kind, "Hello");
        assert!(ok.valid && ok.error.is_none());
        assert_eq!((ok.addr, ok.seq), (Some(7), Some(3)));
        assert_eq!(ok.hex.len(), 40);
        assert_eq!(&ok.hex[..2], format!("{:02x}", pkt[0]));
        let mut bad = pkt;
        bad[19] ^= 0xff;
        let bad = PacketRecord::new(&RawPacket {
            t_ns: 5,
            interface: 2,
            bytes: bad.to_vec(),
        });
        assert_eq!(bad.kind, "invalid");
        assert!(!bad.valid && bad.error.is_some());
        let short = PacketRecord::new(&RawPacket {
            t_ns: 5,
            interface: 2,
            bytes: vec![1, 2],
        });
        assert_eq!(
            (short.addr, short.seq, short.hex.as_str()),
            (None, None, "0102")
        );
        assert!(!short.valid);
    }
}

/// What [`recover`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Recovered {
    pub messages: u64,
    pub channels: usize,
    /// The input was a complete MCAP (summary and footer).
    pub complete: bool,
    /// Where reading stopped, when the input was cut off (a crash).
    pub cut_off: Option<String>,
}

/// Rewrite the MCAP at `input` — complete, or cut off by a crash — as a complete file at
/// `output` (written atomically): every message up to the last one that can be read, with its
/// channel and schema.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, CliError> {
    let bytes = std::fs::read(input)
        .map_err(|e| CliError::input(format!("{}: cannot read: {e}", input.display())))?;
    let bad =
        |e: mcap::McapError| CliError::input(format!("{}: not an MCAP file: {e}", input.display()));
    let stream = mcap::MessageStream::new(&bytes).map_err(bad)?;
    let opts = write_options(true);
    let mut out = std::io::Cursor::new(Vec::new());
    let mut writer = opts
        .create(&mut out)
        .map_err(|e| CliError::runtime(format!("recover: {e}")))?;
    let mut r = Recovered {
        messages: 0,
        channels: 0,
        complete: true,
        cut_off: None,
    };
    let mut channels = std::collections::BTreeSet::new();
    for m in stream {
        match m {
            Ok(m) => {
                channels.insert(m.channel.id);
                writer
                    .write(&m)
                    .map_err(|e| CliError::runtime(format!("recover: {e}")))?;
                r.messages += 1;
            }
            Err(e) => {
                r.complete = false;
                r.cut_off = Some(e.to_string());
                break;
            }
        }
    }
    writer
        .finish()
        .map_err(|e| CliError::runtime(format!("recover: {e}")))?;
    drop(writer);
    r.channels = channels.len();
    files::config::write_atomic(output, out.get_ref())?;
    Ok(r)
}
