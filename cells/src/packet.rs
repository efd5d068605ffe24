//! The 20-byte cell-to-cell packet (001 Table 2) and its codec.
//!
//! Byte layout (little-endian):
//!
//! | bytes  | field    | meaning                                                              |
//! |--------|----------|----------------------------------------------------------------------|
//! | 0      | kind     | [`Kind`] code                                                        |
//! | 1..3   | addr     | source cell ID (upward), new ID (`IdAssign`), broadcast number (down) |
//! | 3      | seq      | per-source sequence number (wraps)                                   |
//! | 4..19  | payload  | 15 bytes, layout per kind (see [`Body`])                             |
//! | 19     | check    | CRC-8 (polynomial 0x07, init 0x00) over bytes 0..19                  |
//!
//! ID 0 means "no ID yet"; [`ID_INTERFACE`] marks an interface in neighbour lists.
//! Decoding never panics: any 20 bytes either decode or give a [`DecodeError`].

/// Length of every packet on the wire.
pub const PACKET_LEN: usize = 20;
/// Payload bytes per packet.
pub const PAYLOAD_LEN: usize = 15;
/// Cell ID meaning "not assigned".
pub const ID_NONE: u16 = 0;
/// Neighbour-list marker for a port wired to an interface.
pub const ID_INTERFACE: u16 = 0xFFFE;
/// Largest assignable cell ID.
pub const ID_MAX: u16 = 0xFFFD;
/// Hops a source route can hold (2 bits per hop in 10 bytes).
pub const MAX_ROUTE_HOPS: usize = 40;

/// Raw bytes of one packet.
pub type Wire = [u8; PACKET_LEN];

/// Packet kinds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Kind {
    Probe = 0x01,
    ProbeAck = 0x02,
    Tree = 0x03,
    Poison = 0x04,
    TreeQuery = 0x05,
    IdRequest = 0x06,
    IdAssign = 0x07,
    Hello = 0x08,
    NeighborReport = 0x09,
    Sample = 0x10,
    Event = 0x11,
    Start = 0x20,
    Sync = 0x21,
}

impl Kind {
    fn from_u8(b: u8) -> Option<Kind> {
        use Kind::*;
        Some(match b {
            0x01 => Probe,
            0x02 => ProbeAck,
            0x03 => Tree,
            0x04 => Poison,
            0x05 => TreeQuery,
            0x06 => IdRequest,
            0x07 => IdAssign,
            0x08 => Hello,
            0x09 => NeighborReport,
            0x10 => Sample,
            0x11 => Event,
            0x20 => Start,
            0x21 => Sync,
            _ => return None,
        })
    }

    /// Does a packet of this kind travel towards the interface (to the master port)?
    pub fn is_upward(self) -> bool {
        matches!(
            self,
            Kind::IdRequest | Kind::NeighborReport | Kind::Sample | Kind::Event
        )
    }
}

/// Streaming mode a `Start` packet sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// A sample packet at every sampling instant.
    Periodic,
    /// Packets only when a tactile level changes (001 §5.2).
    Events,
    /// Periodic samples and tactile events.
    Both,
}

/// A source route: the ports a packet took, from the interface inwards (2 bits per hop).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Route {
    pub len: u8,
    pub hops: [u8; 10],
}

impl Route {
    /// Port of hop `i` (0 = the cell next to the interface).
    pub fn get(&self, i: usize) -> u8 {
        (self.hops[i / 4] >> ((i % 4) * 2)) & 0b11
    }

    /// Append a hop; false if the route is full.
    pub fn push(&mut self, port: u8) -> bool {
        let i = self.len as usize;
        if i >= MAX_ROUTE_HOPS {
            return false;
        }
        self.hops[i / 4] &= !(0b11 << ((i % 4) * 2));
        self.hops[i / 4] |= (port & 0b11) << ((i % 4) * 2);
        self.len += 1;
        true
    }

    /// Remove and return the first hop (the port to forward on, as a packet travels down).
    pub fn pop_front(&mut self) -> Option<u8> {
        if self.len == 0 {
            return None;
        }
        let first = self.get(0);
        let mut out = Route::default();
        for i in 1..self.len as usize {
            out.push(self.get(i));
        }
        *self = out;
        Some(first)
    }

    /// Prepend a hop (used while a request travels up: each cell adds the port it came in on,
    /// which is one hop further from the interface than the ones already recorded).
    pub fn prepend(&mut self, port: u8) -> bool {
        let n = self.len as usize;
        if n >= MAX_ROUTE_HOPS {
            return false;
        }
        let mut out = Route::default();
        out.push(port);
        for i in 0..n {
            out.push(self.get(i));
        }
        *self = out;
        true
    }
}

/// Sensor values carried by a `Sample` packet: raw ADC codes, bit-packed (001 Table 1 widths).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
pub struct SampleBody {
    /// Local timestamp, in cell ticks of 64 µs (wraps).
    pub ticks: u16,
    /// Bit 0 force, 1 proximity, 2 acceleration, 3 temperature: which values are fresh.
    pub fresh: u8,
    /// Three 12-bit force codes.
    pub force: [u16; 3],
    /// 16-bit proximity code.
    pub proximity: u16,
    /// Three signed 10-bit accelerometer codes.
    pub accel: [i16; 3],
    /// Signed 14-bit temperature code.
    pub temperature: i16,
}

/// Decoded payload, per kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Body {
    /// Port discovery (phase 1). `serial` is the sender's factory serial number.
    Probe {
        serial: u32,
    },
    /// Answer to a probe; `interface` is set when an interface answers.
    ProbeAck {
        serial: u32,
        interface: bool,
    },
    /// Distance advertisement (phase 2): the sender is `hops` from interface `sink` in tree
    /// generation `epoch` (the host starts a new generation to re-organize after a failure).
    Tree {
        hops: u16,
        sink: u16,
        epoch: u16,
    },
    /// The sender lost its way to the interface; receivers whose master is the sender detach.
    Poison,
    /// Ask neighbours to advertise their distance.
    TreeQuery,
    /// Ask the host for an ID (phase 3); the route records the ports taken so far.
    IdRequest {
        serial: u32,
        route: Route,
    },
    /// The host's answer, travelling down the recorded route; `addr` carries the ID.
    IdAssign {
        serial: u32,
        route: Route,
    },
    /// Tell neighbours our ID (phase 4).
    Hello,
    /// Neighbour IDs per port, sent to the host (phase 4). `link_lost` stays set from a broken link
    /// until the host answers with a new tree epoch (it asks the host to re-organize).
    NeighborReport {
        neighbors: [u16; 4],
        hops: u16,
        master: u8,
        serial: u32,
        link_lost: bool,
    },
    Sample(SampleBody),
    /// A tactile level change (001 §5.2): modality 0 force, 1 proximity.
    Event {
        modality: u8,
        level: u8,
        value: u16,
        ticks: u16,
    },
    /// Start streaming (host broadcast): force and proximity at `rate_hz`, the accelerometer at
    /// `accel_rate_hz` (0 = same as `rate_hz`), temperature at `temp_rate_hz`.
    Start {
        mode: Mode,
        rate_hz: u16,
        temp_rate_hz: u8,
        accel_rate_hz: u16,
    },
    /// A host broadcast with no effect but load (synchronization / command traffic).
    Sync {
        host_time_us: u32,
    },
}

/// A decoded packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Packet {
    pub addr: u16,
    pub seq: u8,
    pub body: Body,
}

/// Why 20 bytes are not a packet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("check byte mismatch")]
    Check,
    #[error("unknown packet kind 0x{0:02x}")]
    Kind(u8),
    #[error("invalid field in a {0:?} packet")]
    Field(Kind),
}

/// CRC-8, polynomial x⁸ + x² + x + 1 (0x07), init 0.
///
/// Eight bytes at a time ("slicing by 8"): the register is linear over GF(2), so after eight
/// bytes it is `T₇[r ⊕ b₀] ⊕ T₆[b₁] ⊕ … ⊕ T₀[b₇]` with `Tₖ` the byte table followed by `k` zero
/// bytes — eight independent lookups instead of a chain of eight dependent ones (every relaying
/// cell checks every packet). A tail of `r < 8` bytes is sliced the same way with `Tᵣ₋₁ … T₀`
/// (three bytes of a 19-byte packet). Equal to the bytewise form (tested).
pub fn crc8(bytes: &[u8]) -> u8 {
    let mut crc = 0u8;
    let mut chunks = bytes.chunks_exact(8);
    for c in &mut chunks {
        crc = CRC8_SLICES[7][(crc ^ c[0]) as usize]
            ^ CRC8_SLICES[6][c[1] as usize]
            ^ CRC8_SLICES[5][c[2] as usize]
            ^ CRC8_SLICES[4][c[3] as usize]
            ^ CRC8_SLICES[3][c[4] as usize]
            ^ CRC8_SLICES[2][c[5] as usize]
            ^ CRC8_SLICES[1][c[6] as usize]
            ^ CRC8_SLICES[0][c[7] as usize];
    }
    if let [first, rest @ ..] = chunks.remainder() {
        let mut k = rest.len();
        let mut acc = CRC8_SLICES[k][(crc ^ first) as usize];
        for &b in rest {
            k -= 1;
            acc ^= CRC8_SLICES[k][b as usize];
        }
        crc = acc;
    }
    crc
}

/// `CRC8_SLICES[k][x]` = `CRC8_TABLE[x]` followed by `k` zero bytes.
const CRC8_SLICES: [[u8; 256]; 8] = {
    let mut t = [[0u8; 256]; 8];
    t[0] = CRC8_TABLE;
    let mut k = 1;
    while k < 8 {
        let mut i = 0;
        while i < 256 {
            t[k][i] = CRC8_TABLE[t[k - 1][i] as usize];
            i += 1;
        }
        k += 1;
    }
    t
};

/// `CRC8_TABLE[x]` = the CRC-8 (0x07) register after shifting the byte `x` through it.
const CRC8_TABLE: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = i as u8;
        let mut k = 0;
        while k < 8 {
            crc = if crc & 0x80 != 0 {
                (crc << 1) ^ 0x07
            } else {
                crc << 1
            };
            k += 1;
        }
        t[i] = crc;
        i += 1;
    }
    t
};

/// Packs fields LSB first into up to 128 bits (the sample body uses 96 = 12 bytes).
struct BitWriter {
    acc: u128,
    bit: u32,
}

impl BitWriter {
    fn new() -> Self {
        Self { acc: 0, bit: 0 }
    }
    fn put(&mut self, value: u32, bits: u32) {
        let mask = (1u128 << bits) - 1;
        self.acc |= (value as u128 & mask) << self.bit;
        self.bit += bits;
    }
    /// The packed bits as little-endian bytes into `out` (at most 16).
    fn write_to(&self, out: &mut [u8]) {
        let bytes = self.acc.to_le_bytes();
        out.copy_from_slice(&bytes[..out.len()]);
    }
}

/// Reads fields LSB first from up to 16 little-endian bytes.
struct BitReader {
    acc: u128,
}

impl BitReader {
    fn new(buf: &[u8]) -> Self {
        let mut bytes = [0u8; 16];
        bytes[..buf.len()].copy_from_slice(buf);
        Self {
            acc: u128::from_le_bytes(bytes),
        }
    }
    fn get(&mut self, bits: u32) -> u32 {
        let v = (self.acc & ((1u128 << bits) - 1)) as u32;
        self.acc >>= bits;
        v
    }
    fn get_signed(&mut self, bits: u32) -> i16 {
        let v = self.get(bits);
        let shift = 32 - bits;
        (((v << shift) as i32) >> shift) as i16
    }
}

impl Packet {
    pub fn new(addr: u16, seq: u8, body: Body) -> Self {
        Self { addr, seq, body }
    }

    pub fn kind(&self) -> Kind {
        match self.body {
            Body::Probe { .. } => Kind::Probe,
            Body::ProbeAck { .. } => Kind::ProbeAck,
            Body::Tree { .. } => Kind::Tree,
            Body::Poison => Kind::Poison,
            Body::TreeQuery => Kind::TreeQuery,
            Body::IdRequest { .. } => Kind::IdRequest,
            Body::IdAssign { .. } => Kind::IdAssign,
            Body::Hello => Kind::Hello,
            Body::NeighborReport { .. } => Kind::NeighborReport,
            Body::Sample(_) => Kind::Sample,
            Body::Event { .. } => Kind::Event,
            Body::Start { .. } => Kind::Start,
            Body::Sync { .. } => Kind::Sync,
        }
    }

    /// Encode to the 20 wire bytes. Values wider than their field are truncated to it.
    pub fn encode(&self) -> Wire {
        let mut w = [0u8; PACKET_LEN];
        w[0] = self.kind() as u8;
        w[1..3].copy_from_slice(&self.addr.to_le_bytes());
        w[3] = self.seq;
        let p = &mut w[4..19];
        match self.body {
            Body::Probe { serial } => p[0..4].copy_from_slice(&serial.to_le_bytes()),
            Body::ProbeAck { serial, interface } => {
                p[0..4].copy_from_slice(&serial.to_le_bytes());
                p[4] = interface as u8;
            }
            Body::Tree { hops, sink, epoch } => {
                p[0..2].copy_from_slice(&hops.to_le_bytes());
                p[2..4].copy_from_slice(&sink.to_le_bytes());
                p[4..6].copy_from_slice(&epoch.to_le_bytes());
            }
            Body::Poison | Body::TreeQuery | Body::Hello => {}
            Body::IdRequest { serial, route } | Body::IdAssign { serial, route } => {
                p[0..4].copy_from_slice(&serial.to_le_bytes());
                p[4] = route.len;
                p[5..15].copy_from_slice(&route.hops);
            }
            Body::NeighborReport {
                neighbors,
                hops,
                master,
                serial,
                link_lost,
            } => {
                for (i, n) in neighbors.iter().enumerate() {
                    p[2 * i..2 * i + 2].copy_from_slice(&n.to_le_bytes());
                }
                p[8..10].copy_from_slice(&hops.to_le_bytes());
                p[10] = (master & 0x07) | if link_lost { 0x80 } else { 0 };
                p[11..15].copy_from_slice(&serial.to_le_bytes());
            }
            Body::Sample(s) => {
                p[0..2].copy_from_slice(&s.ticks.to_le_bytes());
                p[2] = s.fresh & 0x0F;
                let mut bw = BitWriter::new();
                for f in s.force {
                    bw.put(f as u32 & 0xFFF, 12);
                }
                bw.put(s.proximity as u32, 16);
                for a in s.accel {
                    bw.put(a as u16 as u32 & 0x3FF, 10);
                }
                bw.put(s.temperature as u16 as u32 & 0x3FFF, 14);
                bw.write_to(&mut p[3..15]);
            }
            Body::Event {
                modality,
                level,
                value,
                ticks,
            } => {
                p[0] = modality;
                p[1] = level;
                p[2..4].copy_from_slice(&value.to_le_bytes());
                p[4..6].copy_from_slice(&ticks.to_le_bytes());
            }
            Body::Start {
                mode,
                rate_hz,
                temp_rate_hz,
                accel_rate_hz,
            } => {
                p[0] = match mode {
                    Mode::Periodic => 0,
                    Mode::Events => 1,
                    Mode::Both => 2,
                };
                p[1..3].copy_from_slice(&rate_hz.to_le_bytes());
                p[3] = temp_rate_hz;
                p[4..6].copy_from_slice(&accel_rate_hz.to_le_bytes());
            }
            Body::Sync { host_time_us } => p[0..4].copy_from_slice(&host_time_us.to_le_bytes()),
        }
        w[19] = crc8(&w[..19]);
        w
    }

    /// Decode 20 wire bytes; never panics.
    /// For the kinds a cell only relays towards an interface (neighbour reports, samples,
    /// events): `Ok(Some(kind))` when [`Packet::decode`] would accept the bytes — the same check
    /// byte, kind and field tests, without building the body — `Ok(None)` for every other kind,
    /// and decode's error otherwise. A relaying cell needs no more than this (its firmware reads
    /// the header and the check byte; the host unpacks the body).
    pub fn check_relayed(w: &Wire) -> Result<Option<Kind>, DecodeError> {
        if crc8(&w[..19]) != w[19] {
            return Err(DecodeError::Check);
        }
        let kind = Kind::from_u8(w[0]).ok_or(DecodeError::Kind(w[0]))?;
        let p = &w[4..19];
        let valid = match kind {
            Kind::NeighborReport => p[10] & 0x7F <= 4,
            Kind::Sample => p[2] & 0xF0 == 0,
            Kind::Event => p[0] <= 1 && p[1] <= 4,
            _ => return Ok(None),
        };
        if valid {
            Ok(Some(kind))
        } else {
            Err(DecodeError::Field(kind))
        }
    }

    pub fn decode(w: &Wire) -> Result<Packet, DecodeError> {
        if crc8(&w[..19]) != w[19] {
            return Err(DecodeError::Check);
        }
        let kind = Kind::from_u8(w[0]).ok_or(DecodeError::Kind(w[0]))?;
        let addr = u16::from_le_bytes([w[1], w[2]]);
        let seq = w[3];
        let p = &w[4..19];
        let u16_at = |i: usize| u16::from_le_bytes([p[i], p[i + 1]]);
        let u32_at = |i: usize| u32::from_le_bytes([p[i], p[i + 1], p[i + 2], p[i + 3]]);
        let body = match kind {
            Kind::Probe => Body::Probe { serial: u32_at(0) },
            Kind::ProbeAck => {
                if p[4] > 1 {
                    return Err(DecodeError::Field(kind));
                }
                Body::ProbeAck {
                    serial: u32_at(0),
                    interface: p[4] == 1,
                }
            }
            Kind::Tree => Body::Tree {
                hops: u16_at(0),
                sink: u16_at(2),
                epoch: u16_at(4),
            },
            Kind::Poison => Body::Poison,
            Kind::TreeQuery => Body::TreeQuery,
            Kind::Hello => Body::Hello,
            Kind::IdRequest | Kind::IdAssign => {
                if p[4] as usize > MAX_ROUTE_HOPS {
                    return Err(DecodeError::Field(kind));
                }
                let mut hops = [0u8; 10];
                hops.copy_from_slice(&p[5..15]);
                let route = Route { len: p[4], hops };
                let serial = u32_at(0);
                if kind == Kind::IdRequest {
                    Body::IdRequest { serial, route }
                } else {
                    Body::IdAssign { serial, route }
                }
            }
            Kind::NeighborReport => {
                if p[10] & 0x7F > 4 {
                    return Err(DecodeError::Field(kind));
                }
                Body::NeighborReport {
                    neighbors: [u16_at(0), u16_at(2), u16_at(4), u16_at(6)],
                    hops: u16_at(8),
                    master: p[10] & 0x7F,
                    serial: u32_at(11),
                    link_lost: p[10] & 0x80 != 0,
                }
            }
            Kind::Sample => {
                if p[2] & 0xF0 != 0 {
                    return Err(DecodeError::Field(kind));
                }
                let mut br = BitReader::new(&p[3..15]);
                let force = [br.get(12) as u16, br.get(12) as u16, br.get(12) as u16];
                let proximity = br.get(16) as u16;
                let accel = [br.get_signed(10), br.get_signed(10), br.get_signed(10)];
                let temperature = br.get_signed(14);
                Body::Sample(SampleBody {
                    ticks: u16_at(0),
                    fresh: p[2],
                    force,
                    proximity,
                    accel,
                    temperature,
                })
            }
            Kind::Event => {
                if p[0] > 1 || p[1] > 4 {
                    return Err(DecodeError::Field(kind));
                }
                Body::Event {
                    modality: p[0],
                    level: p[1],
                    value: u16_at(2),
                    ticks: u16_at(4),
                }
            }
            Kind::Start => {
                let mode = match p[0] {
                    0 => Mode::Periodic,
                    1 => Mode::Events,
                    2 => Mode::Both,
                    _ => return Err(DecodeError::Field(kind)),
                };
                Body::Start {
                    mode,
                    rate_hz: u16_at(1),
                    temp_rate_hz: p[3],
                    accel_rate_hz: u16_at(4),
                }
            }
            Kind::Sync => Body::Sync {
                host_time_us: u32_at(0),
            },
        };
        Ok(Packet { addr, seq, body })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn arb_route() -> impl Strategy<Value = Route> {
        (
            0usize..=MAX_ROUTE_HOPS,
            proptest::collection::vec(0u8..4, MAX_ROUTE_HOPS),
        )
            .prop_map(|(n, ports)| {
                let mut r = Route::default();
                for &p in &ports[..n] {
                    r.push(p);
                }
                r
            })
    }

    fn arb_body() -> impl Strategy<Value = Body> {
        prop_oneof![
            any::<u32>().prop_map(|serial| Body::Probe { serial }),
            (any::<u32>(), any::<bool>())
                .prop_map(|(serial, interface)| Body::ProbeAck { serial, interface }),
            (any::<u16>(), any::<u16>(), any::<u16>()).prop_map(|(hops, sink, epoch)| Body::Tree {
                hops,
                sink,
                epoch
            }),
            Just(Body::Poison),
            Just(Body::TreeQuery),
            Just(Body::Hello),
            (any::<u32>(), arb_route())
                .prop_map(|(serial, route)| Body::IdRequest { serial, route }),
            (any::<u32>(), arb_route())
                .prop_map(|(serial, route)| Body::IdAssign { serial, route }),
            (
                any::<[u16; 4]>(),
                any::<u16>(),
                0u8..=4,
                any::<u32>(),
                any::<bool>()
            )
                .prop_map(|(neighbors, hops, master, serial, link_lost)| {
                    Body::NeighborReport {
                        neighbors,
                        hops,
                        master,
                        serial,
                        link_lost,
                    }
                }),
            (
                any::<u16>(),
                0u8..16,
                [0u16..4096, 0u16..4096, 0u16..4096],
                any::<u16>(),
                [-512i16..512, -512i16..512, -512i16..512],
                -8192i16..8192
            )
                .prop_map(|(ticks, fresh, force, proximity, accel, temperature)| {
                    Body::Sample(SampleBody {
                        ticks,
                        fresh,
                        force,
                        proximity,
                        accel,
                        temperature,
                    })
                }),
            (0u8..2, 0u8..5, any::<u16>(), any::<u16>()).prop_map(
                |(modality, level, value, ticks)| Body::Event {
                    modality,
                    level,
                    value,
                    ticks
                }
            ),
            (
                prop_oneof![Just(Mode::Periodic), Just(Mode::Events), Just(Mode::Both)],
                any::<u16>(),
                any::<u8>(),
                any::<u16>()
            )
                .prop_map(|(mode, rate_hz, temp_rate_hz, accel_rate_hz)| Body::Start {
                    mode,
                    rate_hz,
                    temp_rate_hz,
                    accel_rate_hz
                }),
            any::<u32>().prop_map(|host_time_us| Body::Sync { host_time_us }),
        ]
    }

    proptest! {
        #[test]
        fn roundtrip(addr in any::<u16>(), seq in any::<u8>(), body in arb_body()) {
            let p = Packet::new(addr, seq, body);
            let w = p.encode();
            prop_assert_eq!(Packet::decode(&w), Ok(p));
        }

        #[test]
        fn random_bytes_never_panic(bytes in any::<[u8; 20]>()) {
            let _ = Packet::decode(&bytes);
        }

        #[test]
        fn single_bit_flips_are_caught(addr in any::<u16>(), seq in any::<u8>(), body in arb_body(), bit in 0usize..160) {
            let mut w = Packet::new(addr, seq, body).encode();
            w[bit / 8] ^= 1 << (bit % 8);
            prop_assert!(Packet::decode(&w).is_err());
        }
    }

    proptest! {
        /// The relay check agrees with a full decode on arbitrary bytes (half with a valid
        /// check byte so the field tests are reached).
        #[test]
        fn relay_check_agrees_with_decode(mut w in any::<[u8; 20]>(), kind in prop::sample::select(vec![0x09u8, 0x10, 0x11, 0x01, 0x20, 0x42])) {
            w[0] = kind;
            if w[1] & 1 == 0 {
                w[19] = crc8(&w[..19]);
            }
            let full = Packet::decode(&w);
            match Packet::check_relayed(&w) {
                Ok(Some(k)) => prop_assert_eq!(full.map(|p| p.kind()), Ok(k)),
                Ok(None) => prop_assert!(!matches!(full.map(|p| p.kind()), Ok(Kind::NeighborReport | Kind::Sample | Kind::Event))),
                Err(e) => prop_assert_eq!(full, Err(e)),
            }
        }
    }

    proptest! {
        /// The sliced CRC equals the plain one-byte-at-a-time register for any length.
        #[test]
        fn crc8_sliced_equals_bytewise(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
            let mut crc = 0u8;
            for &b in &bytes {
                crc = CRC8_TABLE[(crc ^ b) as usize];
            }
            prop_assert_eq!(crc8(&bytes), crc);
        }
    }

    #[test]
    fn crc8_matches_the_standard_check_value() {
        // CRC-8 (poly 0x07, init 0, no reflection) of "123456789" is 0xF4.
        assert_eq!(crc8(b"123456789"), 0xF4);
        assert_eq!(crc8(&[]), 0);
    }

    #[test]
    fn sample_fields_are_packed_lsb_first_in_the_documented_order() {
        let s = SampleBody {
            ticks: 0xBEEF,
            fresh: 0b1010,
            force: [0xABC, 0x123, 0xFFF],
            proximity: 0x1234,
            accel: [-1, 511, -512],
            temperature: -8192,
        };
        let w = Packet::new(7, 9, Body::Sample(s)).encode();
        // Reference: bit by bit, LSB first, force ×3 (12), proximity (16), accel ×3 (10), temp (14).
        let fields: [(u32, u32); 8] = [
            (0xABC, 12),
            (0x123, 12),
            (0xFFF, 12),
            (0x1234, 16),
            (0x3FF, 10),
            (0x1FF, 10),
            (0x200, 10),
            (0x2000, 14),
        ];
        let mut want = [0u8; 12];
        let mut bit = 0;
        for (v, n) in fields {
            for i in 0..n {
                if v >> i & 1 == 1 {
                    want[bit / 8] |= 1 << (bit % 8);
                }
                bit += 1;
            }
        }
        assert_eq!(bit, 96);
        assert_eq!(&w[7..19], &want);
        assert_eq!(Packet::decode(&w).unwrap().body, Body::Sample(s));
    }

    #[test]
    fn route_prepend_orders_from_interface() {
        let mut r = Route::default();
        r.prepend(2); // the deepest hop is recorded first ...
        r.prepend(1); // ... and the hop nearer the interface goes in front
        assert_eq!((r.len, r.get(0), r.get(1)), (2, 1, 2));
        let mut full = Route::default();
        for _ in 0..MAX_ROUTE_HOPS {
            assert!(full.push(3));
        }
        assert!(!full.push(0));
        assert!(!full.prepend(0));
    }
}
