//! The MCAP recorder (docs/RECORDING.md): every observation of a run into one `.mcap` file that Foxglove
//! opens, with `log_time` = `publish_time` = simulated time in nanoseconds.
//!
//! Channels (all `json` messages with `jsonschema` schemas; see `docs/RECORDING.md`):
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
//! assigned in a fixed order, and schema texts are written with sorted keys — so the same
//! observations give the same bytes.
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

use engine::observe::{Observation, ObservationSink, RawPacket, WorldState};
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
    /// Force (N) drawn as full red on a cell in `/scene`. Default 10 N (the force sensors' range).
    pub force_full_scale_n: f64,
    /// Proximity distance (m) at which a cell starts turning blue in `/scene`; full blue at
    /// contact. Default 0.2 m (the proximity sensor's range).
    pub proximity_range_m: f64,
    /// Diameter (m) of the flat cylinder drawn per cell. Default 28 mm.
    pub cell_diameter_m: f64,
    /// Thickness (m) of the flat cylinder drawn per cell. Default 3.3 mm.
    pub cell_thickness_m: f64,
    /// Length (m) per newton of the arrows drawn for contacts. Default 1 cm/N.
    pub contact_arrow_m_per_n: f64,
    /// Compress chunks with zstd (single-threaded, deterministic). Default on.
    pub compress: bool,
}

impl Default for RecordOptions {
    fn default() -> Self {
        Self {
            world_period_ns: 20_000_000,
            force_full_scale_n: 10.0,
            proximity_range_m: 0.2,
            cell_diameter_m: 0.028,
            cell_thickness_m: 0.0033,
            contact_arrow_m_per_n: 0.01,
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

/// Writes observations to an MCAP file. See the module documentation.
pub struct McapRecorder {
    path: PathBuf,
    /// Where the recording is written until it is finished.
    partial: PathBuf,
    writer: Option<mcap::Writer<BufWriter<File>>>,
    /// The message time of the last chunk flush.
    flushed_ns: u64,
    channel_ids: [u16; N_CHANNELS],
    counts: [u64; N_CHANNELS],
    options: RecordOptions,
    last_world_ns: Option<u64>,
    skipped_world: u64,
    finished: bool,
}

impl McapRecorder {
    /// Start a recording at `path` (written to [`partial_path`] until finished; an existing file
    /// at `path` is replaced then). A path whose directory does not exist or cannot be written is
    /// bad input.
    pub fn create(path: &Path, options: RecordOptions) -> Result<Self, CliError> {
        let name = path
            .file_name()
            .ok_or_else(|| CliError::input(format!("{}: not a file path", path.display())))?;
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
        if !(options.force_full_scale_n > 0.0 && options.proximity_range_m > 0.0) {
            return Err(CliError::input(
                "recording: force_full_scale_n and proximity_range_m must be positive",
            ));
        }
        let _ = name;
        let partial = partial_path(path);
        let file = File::create(&partial).map_err(|e| {
            CliError::input(format!("{}: cannot create recording: {e}", path.display()))
        })?;
        let mut rec = Self {
            path: path.to_path_buf(),
            partial,
            writer: None,
            flushed_ns: 0,
            channel_ids: [0; N_CHANNELS],
            counts: [0; N_CHANNELS],
            options,
            last_world_ns: None,
            skipped_world: 0,
            finished: false,
        };
        let opts = write_options(rec.options.compress);
        let mut writer = opts
            .create(BufWriter::new(file))
            .map_err(|e| rec.write_error(e))?;
        let no_metadata = BTreeMap::new();
        for (i, ((topic, schema_name), schema)) in CHANNELS.iter().zip(schemas()).enumerate() {
            let text = canonical_json(&schema);
            let schema_id = writer
                .add_schema(schema_name, "jsonschema", text.as_bytes())
                .map_err(|e| rec.write_error(e))?;
            rec.channel_ids[i] = writer
                .add_channel(schema_id, topic, "json", &no_metadata)
                .map_err(|e| rec.write_error(e))?;
        }
        rec.writer = Some(writer);
        Ok(rec)
    }

    /// The target path (where `finish` puts the file).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far per topic.
    pub fn counts(&self) -> BTreeMap<&'static str, u64> {
        CHANNELS
            .iter()
            .zip(self.counts)
            .map(|((t, _), n)| (*t, n))
            .collect()
    }

    /// World states not recorded because of decimation.
    pub fn skipped_world_states(&self) -> u64 {
        self.skipped_world
    }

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

    fn write_json<T: Serialize>(
        &mut self,
        channel: usize,
        t_ns: u64,
        x: &T,
    ) -> Result<(), CliError> {
        let data = serde_json::to_vec(x).map_err(|e| self.write_error(e))?;
        self.write(channel, t_ns, &data)
    }

    fn world(&mut self, w: &WorldState) -> Result<(), CliError> {
        if let Some(last) = self.last_world_ns
            && w.t_ns.saturating_sub(last) < self.options.world_period_ns
        {
            self.skipped_world += 1;
            return Ok(());
        }
        self.last_world_ns = Some(w.t_ns);
        self.write_json(WORLD, w.t_ns, w)?;
        let tf = frame_transforms(w);
        self.write_json(TF, w.t_ns, &tf)?;
        let scene = scene_update(w, &self.options);
        self.write_json(SCENE, w.t_ns, &scene)
    }
}

impl ObservationSink for McapRecorder {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        match o {
            Observation::Packet(p) => self.write_json(PACKETS, p.t_ns, &PacketRecord::new(p)),
            Observation::Sample(s) => self.write_json(SAMPLES, s.t_ns, s),
            Observation::Event(e) => self.write_json(EVENTS, e.t_ns, e),
            Observation::Topology(t) => self.write_json(TOPOLOGY, t.t_ns, t),
            Observation::State(s) => self.write_json(STATE, s.t_ns, s),
            Observation::World(w) => self.world(w),
            Observation::Contacts(c) => self.write_json(CONTACTS, c.t_ns, c),
            Observation::Symbol(x) => self.write_json(SYMBOLS, x.t_ns, x),
            Observation::Button(b) => self.write_json(BUTTONS, b.t_ns, b),
        }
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
}

impl McapRecorder {
    fn kept_line(&self) -> String {
        format!(
            "{} ({} messages, up to where the run stopped)",
            self.path.display(),
            self.counts.iter().sum::<u64>()
        )
    }
}

impl Drop for McapRecorder {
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

/// Foxglove `time`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Time {
    pub sec: u64,
    pub nsec: u32,
}

impl Time {
    pub fn from_ns(t_ns: u64) -> Self {
        Self {
            sec: t_ns / 1_000_000_000,
            nsec: (t_ns % 1_000_000_000) as u32,
        }
    }
}

/// Foxglove `duration`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Duration {
    pub sec: i64,
    pub nsec: u32,
}

/// `foxglove.Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

impl Vector3 {
    fn from(a: [f64; 3]) -> Self {
        Self {
            x: a[0],
            y: a[1],
            z: a[2],
        }
    }
}

/// `foxglove.Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    fn from(q: [f64; 4]) -> Self {
        Self {
            x: q[0],
            y: q[1],
            z: q[2],
            w: q[3],
        }
    }
}

/// `foxglove.FrameTransform`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTransform {
    pub timestamp: Time,
    pub parent_frame_id: String,
    pub child_frame_id: String,
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `foxglove.FrameTransforms`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameTransforms {
    pub transforms: Vec<FrameTransform>,
}

/// `foxglove.Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FoxPose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

impl FoxPose {
    fn from(p: &engine::observe::Pose) -> Self {
        Self {
            position: Vector3::from(p.position),
            orientation: Quaternion::from(p.orientation),
        }
    }
}

/// `foxglove.Color`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

/// `foxglove.KeyValuePair`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KeyValuePair {
    pub key: String,
    pub value: String,
}

/// `foxglove.ArrowPrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ArrowPrimitive {
    pub pose: FoxPose,
    pub shaft_length: f64,
    pub shaft_diameter: f64,
    pub head_length: f64,
    pub head_diameter: f64,
    pub color: Color,
}

/// `foxglove.CubePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CubePrimitive {
    pub pose: FoxPose,
    pub size: Vector3,
    pub color: Color,
}

/// `foxglove.SpherePrimitive`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpherePrimitive {
    pub pose: FoxPose,
    pub size: Vector3,
    pub color: Color,
}

/// `foxglove.CylinderPrimitive` (flat faces perpendicular to the pose's z axis).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CylinderPrimitive {
    pub pose: FoxPose,
    pub size: Vector3,
    pub bottom_scale: f64,
    pub top_scale: f64,
    pub color: Color,
}

/// `foxglove.SceneEntity`. Primitive kinds this recorder does not draw (lines, triangles,
/// texts, models) are written as empty arrays.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntity {
    pub timestamp: Time,
    pub frame_id: String,
    pub id: String,
    pub lifetime: Duration,
    pub frame_locked: bool,
    pub metadata: Vec<KeyValuePair>,
    pub arrows: Vec<ArrowPrimitive>,
    pub cubes: Vec<CubePrimitive>,
    pub spheres: Vec<SpherePrimitive>,
    pub cylinders: Vec<CylinderPrimitive>,
    pub lines: Vec<Value>,
    pub triangles: Vec<Value>,
    pub texts: Vec<Value>,
    pub models: Vec<Value>,
}

impl SceneEntity {
    fn new(t_ns: u64, id: String) -> Self {
        Self {
            timestamp: Time::from_ns(t_ns),
            frame_id: "world".into(),
            id,
            lifetime: Duration { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: Vec::new(),
            arrows: Vec::new(),
            cubes: Vec::new(),
            spheres: Vec::new(),
            cylinders: Vec::new(),
            lines: Vec::new(),
            triangles: Vec::new(),
            texts: Vec::new(),
            models: Vec::new(),
        }
    }
}

/// `foxglove.SceneEntityDeletion` (never emitted: entities are replaced by ID).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneEntityDeletion {
    pub timestamp: Time,
    #[serde(rename = "type")]
    pub kind: u8,
    pub id: String,
}

/// `foxglove.SceneUpdate`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SceneUpdate {
    pub deletions: Vec<SceneEntityDeletion>,
    pub entities: Vec<SceneEntity>,
}

/// `/tf`: one transform per link, parent `world`, child the link's name.
pub fn frame_transforms(w: &WorldState) -> FrameTransforms {
    let timestamp = Time::from_ns(w.t_ns);
    let transforms = w
        .link_names
        .iter()
        .zip(&w.link_poses)
        .map(|(name, pose)| FrameTransform {
            timestamp,
            parent_frame_id: "world".into(),
            child_frame_id: name.clone(),
            translation: Vector3::from(pose.position),
            rotation: Quaternion::from(pose.orientation),
        })
        .collect();
    FrameTransforms { transforms }
}

/// Colour of a cell: grey when untouched, towards red with force, towards blue as an object
/// comes near.
pub fn cell_color(force_n: f64, proximity_m: Option<f64>, o: &RecordOptions) -> Color {
    let f = clamp01(force_n / o.force_full_scale_n);
    let p = proximity_m.map_or(0.0, |d| clamp01(1.0 - d / o.proximity_range_m));
    let base = 0.35;
    Color {
        r: base + (1.0 - base) * f,
        g: base * (1.0 - f.max(p)),
        b: base + (1.0 - base) * p * (1.0 - f),
        a: 1.0,
    }
}

fn clamp01(x: f64) -> f64 {
    if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) }
}

/// `/scene`: entity `cell/<index>` per cell (a flat cylinder at the cell pose), `object/<name>`
/// per object (one primitive per convex part, see [`add_part`]), and `contacts` (one arrow per contact,
/// ending at the contact point, along the force on the robot). All in frame `world`.
pub fn scene_update(w: &WorldState, o: &RecordOptions) -> SceneUpdate {
    let mut entities = Vec::with_capacity(w.cell_poses.len() + w.objects.len() + 1);
    for (i, pose) in w.cell_poses.iter().enumerate() {
        let force = w.cell_force_n.get(i).copied().unwrap_or(0.0);
        let prox = w.cell_proximity_m.get(i).copied().flatten();
        let mut e = SceneEntity::new(w.t_ns, format!("cell/{i}"));
        e.metadata = vec![
            KeyValuePair {
                key: "force_n".into(),
                value: format!("{force}"),
            },
            KeyValuePair {
                key: "proximity_m".into(),
                value: prox.map_or_else(|| "none".to_string(), |d| format!("{d}")),
            },
        ];
        e.cylinders.push(CylinderPrimitive {
            pose: FoxPose::from(pose),
            size: Vector3 {
                x: o.cell_diameter_m,
                y: o.cell_diameter_m,
                z: o.cell_thickness_m,
            },
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: cell_color(force, prox, o),
        });
        entities.push(e);
    }
    for obj in &w.objects {
        let mut e = SceneEntity::new(w.t_ns, format!("object/{}", obj.name));
        e.metadata = vec![KeyValuePair {
            key: "kind".into(),
            value: obj.kind.clone(),
        }];
        let color = object_color(&obj.kind);
        for part in &obj.parts {
            add_part(&mut e, part, color);
        }
        entities.push(e);
    }
    let mut contacts = SceneEntity::new(w.t_ns, "contacts".into());
    for c in &w.contacts {
        let f = nalgebra::Vector3::from(c.force_n);
        let mag = f.norm();
        // no arrow for a vanishing force, nor for a NaN one
        if mag.is_nan() || mag <= 1e-9 {
            continue;
        }
        let dir = f / mag;
        let len = (mag * o.contact_arrow_m_per_n).clamp(0.01, 0.3);
        let rot = nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::x(), &dir)
            .unwrap_or_else(|| {
                nalgebra::UnitQuaternion::from_axis_angle(
                    &nalgebra::Vector3::z_axis(),
                    std::f64::consts::PI,
                )
            });
        let tail = nalgebra::Vector3::from(c.point_m) - dir * len;
        let q = rot.coords;
        let head = (0.3 * len).min(0.02);
        contacts.arrows.push(ArrowPrimitive {
            pose: FoxPose {
                position: Vector3 {
                    x: tail.x,
                    y: tail.y,
                    z: tail.z,
                },
                orientation: Quaternion {
                    x: q.x,
                    y: q.y,
                    z: q.z,
                    w: q.w,
                },
            },
            shaft_length: len - head,
            shaft_diameter: 0.004,
            head_length: head,
            head_diameter: 0.01,
            color: Color {
                r: 1.0,
                g: 0.85,
                b: 0.1,
                a: 1.0,
            },
        });
        contacts.metadata.push(KeyValuePair {
            key: format!("contact/{}", contacts.arrows.len() - 1),
            value: c.link.clone(),
        });
    }
    entities.push(contacts);
    SceneUpdate {
        deletions: Vec::new(),
        entities,
    }
}

/// Colour of an object by its kind: people skin-toned, tables brown, other objects grey-green;
/// all translucent so the cells behind stay visible.
pub fn object_color(kind: &str) -> Color {
    match kind {
        "human" => Color {
            r: 0.9,
            g: 0.7,
            b: 0.55,
            a: 0.6,
        },
        "table" => Color {
            r: 0.55,
            g: 0.4,
            b: 0.25,
            a: 0.6,
        },
        _ => Color {
            r: 0.55,
            g: 0.6,
            b: 0.55,
            a: 0.6,
        },
    }
}

/// One primitive per part (box → cube, sphere → sphere, cylinder → cylinder), a capsule as a
/// cylinder and its two end spheres; an unknown shape is drawn as a box of its extents.
pub fn add_part(e: &mut SceneEntity, part: &engine::observe::PartState, color: Color) {
    let pose = FoxPose::from(&part.pose);
    let [a, b, c] = part.size_m;
    let size = Vector3 { x: a, y: b, z: c };
    match part.shape.as_str() {
        "sphere" => e.spheres.push(SpherePrimitive { pose, size, color }),
        "cylinder" => e.cylinders.push(CylinderPrimitive {
            pose,
            size,
            bottom_scale: 1.0,
            top_scale: 1.0,
            color,
        }),
        "capsule" => {
            let d = a.max(b);
            let body = (c - d).max(0.0);
            e.cylinders.push(CylinderPrimitive {
                pose,
                size: Vector3 {
                    x: a,
                    y: b,
                    z: body,
                },
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            });
            let [qx, qy, qz, qw] = part.pose.orientation;
            let rot = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                qw, qx, qy, qz,
            ));
            let axis = rot * nalgebra::Vector3::z();
            for sign in [-1.0, 1.0] {
                let p = nalgebra::Vector3::from(part.pose.position) + axis * (sign * body / 2.0);
                e.spheres.push(SpherePrimitive {
                    pose: FoxPose {
                        position: Vector3 {
                            x: p.x,
                            y: p.y,
                            z: p.z,
                        },
                        orientation: pose.orientation,
                    },
                    size: Vector3 { x: d, y: d, z: d },
                    color,
                });
            }
        }
        _ => e.cubes.push(CubePrimitive { pose, size, color }),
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

/// The JSON schemas of the channels, in [`CHANNELS`] order.
pub fn schemas() -> Vec<Value> {
    vec![
        raw_packet_schema(),
        cell_sample_schema(),
        tactile_event_schema(),
        topology_schema(),
        state_change_schema(),
        world_state_schema(),
        frame_transforms_schema(),
        scene_update_schema(),
        contact_estimates_schema(),
        recognized_symbol_schema(),
        button_event_schema(),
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
        "One convex part of an object",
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
            ("parts", array(part, "The convex parts it is made of")),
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

// Foxglove's well-known schemas (foxglove/schemas, `schemas/jsonschema/`): same structure, field
// names, types and descriptions; no field is required there.

fn fox_time(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "description": description,
    })
}

fn fox_duration(description: &str) -> Value {
    json!({
        "type": "object",
        "title": "duration",
        "properties": {
            "sec": {"type": "integer"},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
        },
        "description": description,
    })
}

fn fox_object(title: &str, description: &str, props: Vec<(&str, Value)>) -> Value {
    let properties: serde_json::Map<String, Value> =
        props.into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    json!({"title": title, "description": description, "type": "object", "properties": properties})
}

fn fox_vector3(description: &str) -> Value {
    fox_object(
        "foxglove.Vector3",
        description,
        vec![
            ("x", number("x coordinate length")),
            ("y", number("y coordinate length")),
            ("z", number("z coordinate length")),
        ],
    )
}

fn fox_point3() -> Value {
    fox_object(
        "foxglove.Point3",
        "A point representing a position in 3D space",
        vec![
            ("x", number("x coordinate position")),
            ("y", number("y coordinate position")),
            ("z", number("z coordinate position")),
        ],
    )
}

fn fox_quaternion(description: &str) -> Value {
    fox_object(
        "foxglove.Quaternion",
        description,
        vec![
            ("x", number("x value")),
            ("y", number("y value")),
            ("z", number("z value")),
            ("w", number("w value")),
        ],
    )
}

fn fox_pose(description: &str) -> Value {
    fox_object(
        "foxglove.Pose",
        description,
        vec![
            (
                "position",
                fox_vector3("Point denoting position in 3D space"),
            ),
            (
                "orientation",
                fox_quaternion("Quaternion denoting orientation in 3D space"),
            ),
        ],
    )
}

fn fox_color(description: &str) -> Value {
    fox_object(
        "foxglove.Color",
        description,
        vec![
            ("r", number("Red value between 0 and 1")),
            ("g", number("Green value between 0 and 1")),
            ("b", number("Blue value between 0 and 1")),
            ("a", number("Alpha value between 0 and 1")),
        ],
    )
}

fn frame_transforms_schema() -> Value {
    let transform = fox_object(
        "foxglove.FrameTransform",
        "A transform between two reference frames in 3D space",
        vec![
            ("timestamp", fox_time("Timestamp of transform")),
            ("parent_frame_id", string("Name of the parent frame")),
            ("child_frame_id", string("Name of the child frame")),
            (
                "translation",
                fox_vector3("Translation component of the transform"),
            ),
            (
                "rotation",
                fox_quaternion("Rotation component of the transform"),
            ),
        ],
    );
    fox_object(
        "foxglove.FrameTransforms",
        "An array of FrameTransform messages",
        vec![("transforms", array(transform, "Array of transforms"))],
    )
}

fn scene_update_schema() -> Value {
    let deletion = fox_object(
        "foxglove.SceneEntityDeletion",
        "Command to remove previously published entities",
        vec![
            (
                "timestamp",
                fox_time(
                    "Timestamp of the deletion. Only matching entities earlier than this timestamp will be deleted.",
                ),
            ),
            (
                "type",
                json!({
                    "title": "foxglove.SceneEntityDeletionType",
                    "description": "Type of deletion action to perform",
                    "oneOf": [
                        {"title": "MATCHING_ID", "const": 0,
                         "description": "Delete the existing entity on the same topic that has the provided `id`"},
                        {"title": "ALL", "const": 1,
                         "description": "Delete all existing entities on the same topic"},
                    ],
                }),
            ),
            (
                "id",
                string("Identifier which must match if `type` is `MATCHING_ID`."),
            ),
        ],
    );
    let key_value = fox_object(
        "foxglove.KeyValuePair",
        "A key with its associated value",
        vec![("key", string("Key")), ("value", string("Value"))],
    );
    let arrow = fox_object(
        "foxglove.ArrowPrimitive",
        "A primitive representing an arrow",
        vec![
            (
                "pose",
                fox_pose(
                    "Position of the arrow's tail and orientation of the arrow. Identity orientation means the arrow points in the +x direction.",
                ),
            ),
            ("shaft_length", number("Length of the arrow shaft")),
            ("shaft_diameter", number("Diameter of the arrow shaft")),
            ("head_length", number("Length of the arrow head")),
            ("head_diameter", number("Diameter of the arrow head")),
            ("color", fox_color("Color of the arrow")),
        ],
    );
    let cube = fox_object(
        "foxglove.CubePrimitive",
        "A primitive representing a cube or rectangular prism",
        vec![
            (
                "pose",
                fox_pose("Position of the center of the cube and orientation of the cube"),
            ),
            ("size", fox_vector3("Size of the cube along each axis")),
            ("color", fox_color("Color of the cube")),
        ],
    );
    let sphere = fox_object(
        "foxglove.SpherePrimitive",
        "A primitive representing a sphere or ellipsoid",
        vec![
            (
                "pose",
                fox_pose("Position of the center of the sphere and orientation of the sphere"),
            ),
            (
                "size",
                fox_vector3("Size (diameter) of the sphere along each axis"),
            ),
            ("color", fox_color("Color of the sphere")),
        ],
    );
    let cylinder = fox_object(
        "foxglove.CylinderPrimitive",
        "A primitive representing a cylinder, elliptic cylinder, or truncated cone",
        vec![
            (
                "pose",
                fox_pose(
                    "Position of the center of the cylinder and orientation of the cylinder. The flat face(s) are perpendicular to the z-axis.",
                ),
            ),
            ("size", fox_vector3("Size of the cylinder's bounding box")),
            (
                "bottom_scale",
                number(
                    "0-1, ratio of the diameter of the cylinder's bottom face (min z) to the bottom of the bounding box",
                ),
            ),
            (
                "top_scale",
                number(
                    "0-1, ratio of the diameter of the cylinder's top face (max z) to the top of the bounding box",
                ),
            ),
            ("color", fox_color("Color of the cylinder")),
        ],
    );
    let indices = json!({
        "type": "array",
        "items": {"type": "integer", "minimum": 0},
        "description": "Indices into the `points` and `colors` attribute arrays, which can be used to avoid duplicating attribute data.\n\nIf omitted or empty, indexing will not be used. This default behavior is equivalent to specifying [0, 1, ..., N-1] for the indices (where N is the number of `points` provided).",
    });
    let line = fox_object(
        "foxglove.LinePrimitive",
        "A primitive representing a series of points connected by lines",
        vec![
            (
                "type",
                json!({
                    "title": "foxglove.LineType",
                    "description": "Drawing primitive to use for lines",
                    "oneOf": [
                        {"title": "LINE_STRIP", "const": 0,
                         "description": "Connected line segments: 0-1, 1-2, ..., (n-1)-n"},
                        {"title": "LINE_LOOP", "const": 1,
                         "description": "Closed polygon: 0-1, 1-2, ..., (n-1)-n, n-0"},
                        {"title": "LINE_LIST", "const": 2,
                         "description": "Individual line segments: 0-1, 2-3, 4-5, ..."},
                    ],
                }),
            ),
            (
                "pose",
                fox_pose("Origin of lines relative to reference frame"),
            ),
            ("thickness", number("Line thickness")),
            (
                "scale_invariant",
                json!({"type": "boolean", "description": "Indicates whether `thickness` is a fixed size in screen pixels (true), or specified in world coordinates and scales with distance from the camera (false)"}),
            ),
            ("points", array(fox_point3(), "Points along the line")),
            (
                "color",
                fox_color(
                    "Solid color to use for the whole line. One of `color` or `colors` must be provided.",
                ),
            ),
            (
                "colors",
                array(
                    fox_color("A color in RGBA format"),
                    "Per-point colors (if specified, must have the same length as `points`). One of `color` or `colors` must be provided.",
                ),
            ),
            ("indices", indices.clone()),
        ],
    );
    let triangles = fox_object(
        "foxglove.TriangleListPrimitive",
        "A primitive representing a set of triangles or a surface tiled by triangles",
        vec![
            (
                "pose",
                fox_pose("Origin of triangles relative to reference frame"),
            ),
            (
                "points",
                array(
                    fox_point3(),
                    "Vertices to use for triangles, interpreted as a list of triples (0-1-2, 3-4-5, ...)",
                ),
            ),
            (
                "color",
                fox_color(
                    "Solid color to use for the whole shape. One of `color` or `colors` must be provided.",
                ),
            ),
            (
                "colors",
                array(
                    fox_color("A color in RGBA format"),
                    "Per-vertex colors (if specified, must have the same length as `points`). One of `color` or `colors` must be provided.",
                ),
            ),
            ("indices", indices),
        ],
    );
    let text = fox_object(
        "foxglove.TextPrimitive",
        "A primitive representing a text label",
        vec![
            (
                "pose",
                fox_pose(
                    "Position of the center of the text box and orientation of the text. Identity orientation means the text is oriented in the xy-plane and flows from -x to +x.",
                ),
            ),
            (
                "billboard",
                json!({"type": "boolean", "description": "Whether the text should respect `pose.orientation` (false) or always face the camera (true)"}),
            ),
            (
                "font_size",
                number("Font size (height of one line of text)"),
            ),
            (
                "scale_invariant",
                json!({"type": "boolean", "description": "Indicates whether `font_size` is a fixed size in screen pixels (true), or specified in world coordinates and scales with distance from the camera (false)"}),
            ),
            ("color", fox_color("Color of the text")),
            ("text", string("Text")),
        ],
    );
    let model = fox_object(
        "foxglove.ModelPrimitive",
        "A primitive representing a 3D model file loaded from an external URL or embedded data",
        vec![
            (
                "pose",
                fox_pose("Origin of model relative to reference frame"),
            ),
            (
                "scale",
                fox_vector3("Scale factor to apply to the model along each axis"),
            ),
            (
                "color",
                fox_color("Solid color to use for the whole model if `override_color` is true."),
            ),
            (
                "override_color",
                json!({"type": "boolean", "description": "Whether to use the color specified in `color` instead of any materials embedded in the original model."}),
            ),
            (
                "url",
                string("URL pointing to model file. One of `url` or `data` should be provided."),
            ),
            (
                "media_type",
                string(
                    "[Media type](https://developer.mozilla.org/en-US/docs/Web/HTTP/Basics_of_HTTP/MIME_types) of embedded model (e.g. `model/gltf-binary`). Required if `data` is provided instead of `url`. Overrides the inferred media type if `url` is provided.",
                ),
            ),
            (
                "data",
                json!({"type": "string", "contentEncoding": "base64", "description": "Embedded model. One of `url` or `data` should be provided. If `data` is provided, `media_type` must be set to indicate the type of the data."}),
            ),
        ],
    );
    let entity = fox_object(
        "foxglove.SceneEntity",
        "A visual element in a 3D scene. An entity may be composed of multiple primitives which all share the same frame of reference.",
        vec![
            ("timestamp", fox_time("Timestamp of the entity")),
            ("frame_id", string("Frame of reference")),
            (
                "id",
                string(
                    "Identifier for the entity. A entity will replace any prior entity on the same topic with the same `id`.",
                ),
            ),
            (
                "lifetime",
                fox_duration(
                    "Length of time (relative to `timestamp`) after which the entity should be automatically removed. Zero value indicates the entity should remain visible until it is replaced or deleted.",
                ),
            ),
            (
                "frame_locked",
                json!({"type": "boolean", "description": "Whether the entity should keep its location in the fixed frame (false) or follow the frame specified in `frame_id` as it moves relative to the fixed frame (true)"}),
            ),
            (
                "metadata",
                array(
                    key_value,
                    "Additional user-provided metadata associated with the entity. Keys must be unique.",
                ),
            ),
            ("arrows", array(arrow, "Arrow primitives")),
            ("cubes", array(cube, "Cube primitives")),
            ("spheres", array(sphere, "Sphere primitives")),
            ("cylinders", array(cylinder, "Cylinder primitives")),
            ("lines", array(line, "Line primitives")),
            ("triangles", array(triangles, "Triangle list primitives")),
            ("texts", array(text, "Text primitives")),
            ("models", array(model, "Model primitives")),
        ],
    );
    fox_object(
        "foxglove.SceneUpdate",
        "An update to the entities displayed in a 3D scene",
        vec![
            ("deletions", array(deletion, "Scene entities to delete")),
            (
                "entities",
                array(entity, "Scene entities to add or replace"),
            ),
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

    #[test]
    fn cell_color_turns_red_with_force_and_blue_with_proximity() {
        let o = RecordOptions::default();
        let idle = cell_color(0.0, None, &o);
        let pressed = cell_color(10.0, None, &o);
        let near = cell_color(0.0, Some(0.0), &o);
        assert!(pressed.r > idle.r + 0.5 && pressed.b <= idle.b);
        assert!(near.b > idle.b + 0.5 && near.r <= idle.r);
        let far = cell_color(0.0, Some(1.0), &o);
        assert_eq!(far, idle);
    }

    #[test]
    fn time_splits_seconds_and_nanoseconds() {
        assert_eq!(Time::from_ns(3_000_000_007), Time { sec: 3, nsec: 7 });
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
