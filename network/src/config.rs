//! Configuration of a skin network, as written in scenario files (`[network]` tables) or built from
//! command-line flags. Plain serde types; reading files is the caller's business.

use cells::Mode;
use serde::{Deserialize, Serialize};

/// Everything that describes a network run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetworkConfig {
    /// Patches of cells (at least one for a bare network; a robot's skin brings its own).
    #[serde(default)]
    pub patches: Vec<PatchConfig>,
    /// Cables joining boundary ports of patches.
    #[serde(default)]
    pub joins: Vec<JoinConfig>,
    /// Where the interfaces are.
    #[serde(default)]
    pub interfaces: InterfacesConfig,
    #[serde(default)]
    pub link: LinkConfig,
    #[serde(default)]
    pub stream: StreamConfig,
    /// Faults injected while streaming.
    #[serde(default)]
    pub faults: Vec<FaultConfig>,
    #[serde(default)]
    pub load: LoadConfig,
}

/// One patch: a piece of hexagonal lattice.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchConfig {
    pub name: String,
    /// `rect` (rows × cols), `compact` (N cells grown ring by ring) or `chain` (N cells in a line).
    #[serde(default)]
    pub shape: PatchShape,
    pub rows: Option<i64>,
    pub cols: Option<i64>,
    pub cells: Option<i64>,
    /// Cells left out, as `[row, col]` (rect) or `[q, r]` axial (compact, chain).
    #[serde(default)]
    pub holes: Vec<[i32; 2]>,
}

impl PatchConfig {
    /// A `rows` × `cols` rectangle without holes.
    pub fn rect(name: &str, rows: i64, cols: i64) -> Self {
        PatchConfig {
            name: name.into(),
            shape: PatchShape::Rect,
            rows: Some(rows),
            cols: Some(cols),
            cells: None,
            holes: vec![],
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PatchShape {
    #[default]
    Rect,
    Compact,
    Chain,
}

/// A cell port: patch name, the cell (row/col for rect patches, or `index` in the patch's cell
/// order), and a port number 0–3.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortRef {
    pub patch: String,
    pub row: Option<i32>,
    pub col: Option<i32>,
    pub index: Option<u32>,
    pub port: Option<i64>,
}

/// A cable between two boundary ports.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JoinConfig {
    pub a: PortRef,
    pub b: PortRef,
}

/// Interfaces: listed ports, and/or a number spread automatically over free boundary ports.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct InterfacesConfig {
    #[serde(default)]
    pub ports: Vec<PortRef>,
    /// How many more to place automatically, spread so that trees stay shallow.
    pub auto: Option<i64>,
}

/// Link and firmware timing (001 Table 2 defaults).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinkConfig {
    pub bit_rate_bps: f64,
    pub framing_bits_per_byte: f64,
    pub processing_us: f64,
    /// Interface cost of turning a packet into UDP (001 §2.2.3: 688 ns).
    pub interface_udp_ns: f64,
    /// Time for a cell's receiver to notice a broken line.
    pub break_detect_us: f64,
    /// Packets per input queue.
    pub queue_capacity: i64,
    /// Oscillator tolerance: each cell's clock error is drawn uniformly in ±drift_ppm.
    pub drift_ppm: f64,
}

impl Default for LinkConfig {
    fn default() -> Self {
        Self {
            bit_rate_bps: 4_000_000.0,
            framing_bits_per_byte: 10.0,
            processing_us: 25.0,
            interface_udp_ns: 688.0,
            break_detect_us: 100.0,
            queue_capacity: 32,
            drift_ppm: 50.0,
        }
    }
}

impl LinkConfig {
    /// Time on the wire of one 20-byte packet.
    pub fn airtime_ns(&self) -> u64 {
        (cells::PACKET_LEN as f64 * self.framing_bits_per_byte / self.bit_rate_bps * 1e9).round()
            as u64
    }
}

/// What the cells stream once organized, and for how long.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StreamConfig {
    pub mode: Mode,
    /// Force and proximity sampling rate (001 Table 1: up to 250 Hz for proximity).
    pub rate_hz: f64,
    /// Accelerometer rate (up to 1 kHz); unset = the same as `rate_hz`.
    pub accel_rate_hz: Option<f64>,
    /// Temperature rate (up to 7 Hz).
    pub temp_rate_hz: f64,
    /// Simulated streaming time after organization.
    pub duration_s: f64,
    /// Give up waiting for organization after this simulated time.
    pub organize_timeout_s: f64,
}

impl Default for StreamConfig {
    fn default() -> Self {
        Self {
            mode: Mode::Periodic,
            rate_hz: 250.0,
            accel_rate_hz: None,
            temp_rate_hz: 7.0,
            duration_s: 1.0,
            organize_timeout_s: 1.0,
        }
    }
}

/// A fault injected `at_s` seconds after streaming started.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultConfig {
    pub at_s: f64,
    #[serde(default)]
    pub cut_links: Vec<PortRef>,
    #[serde(default)]
    pub kill_cells: Vec<PortRef>,
    /// A seeded fraction of the cell-to-cell links to cut.
    pub fail_links: Option<f64>,
    /// A seeded fraction of the cells to kill.
    pub kill_fraction: Option<f64>,
    /// Switch this fault's killed cells on again this many seconds later (a power cycle): they
    /// boot with the ID their non-volatile memory kept (001 §2.2.2) and rejoin the network.
    #[serde(default)]
    pub power_on_after_s: Option<f64>,
}

/// Extra load: host broadcasts and scripted touches.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoadConfig {
    /// Host `Sync` broadcasts per second down every tree (0 = none).
    pub sync_rate_hz: f64,
    /// Scripted presses per second over the whole skin (drive event mode).
    pub presses_per_s: f64,
    /// Mean press duration.
    pub press_duration_s: f64,
    /// Peak force of a press (per cell under it, spread over its three sensors).
    pub press_force_n: f64,
}

impl Default for LoadConfig {
    fn default() -> Self {
        Self {
            sync_rate_hz: 0.0,
            presses_per_s: 4.0,
            press_duration_s: 0.3,
            press_force_n: 3.0,
        }
    }
}
