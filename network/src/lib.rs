//! `network` — the skin's cell network (001 §2.2): topologies on hexagonal patches, link timing,
//! the host behind the interfaces, the two runtimes that drive the sans-IO cells (`sim`, a
//! deterministic discrete-event simulation; `actors`, one tokio task per cell), and the statistics
//! that come out (delivered, dropped, per-hop and end-to-end latency, port load, tree depth).

pub mod actors;
pub mod config;
pub mod host;
pub mod lattice;
pub mod queue;
pub mod report;
pub mod sim;
pub mod stats;
pub mod stimulus;
pub mod topology;

pub use config::NetworkConfig;
pub use report::{NetworkReport, run, run_with_stop, validate};
pub use sim::Sim;
pub use topology::{ConfigError, MAX_CELLS, Topology};
