//! `adapters` — I/O at the edges of a run: the zenoh bus (`bus`: observations out, requests in;
//! `remote`: the robot/world line between two processes), the MCAP recorder (`record`),
//! `scene`, what Foxglove's 3D panel draws (the SDK's typed messages), `live`, the same channels
//! served to Foxglove while the run goes, `outputs`, which fans a run's observations out to
//! whichever of them are open, and `web`, the loopback page server of `hexskin teach --web`.

pub mod bus;
pub mod live;
pub mod outputs;
pub mod record;
pub mod remote;
pub mod scene;
pub mod shards;
pub mod web;
