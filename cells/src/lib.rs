//! `cells` — one skin cell as sans-IO firmware (001 §2.1–2.2).
//!
//! A cell samples its sensors (one proximity, one three-axis accelerometer, one temperature and three
//! normal force sensors; Table 1), turns readings into packets or tactile events, routes 20-byte
//! packets round robin between its four ports and its own data, and runs its part of the network's
//! self-organization. It owns no clock, thread or socket: drivers call [`Cell::handle`] and drain
//! [`Cell::poll_transmit`] (see `network::sim` and `network::actors`).

pub mod cell;
pub mod events;
pub mod nvm;
pub mod packet;
pub mod scheduler;
pub mod sensors;

pub use cell::{
    Cell, CellConfig, CellStats, Input, PORTS, PortState, Transmit, edge_port, opposite_port,
    port_edge,
};
pub use nvm::Nvm;
pub use packet::{
    Body, DecodeError, ID_INTERFACE, ID_NONE, Kind, Mode, PACKET_LEN, Packet, Route, SampleBody,
    Wire,
};
pub use scheduler::{OWN, RoundRobin, SOURCES, Trace};
pub use sensors::{AccelRange, Calibration, NoiseConfig, Stimulus};
