//! `actors` — the live runtime: one tokio task per cell, bounded channels as wires, wall-clock
//! pacing. The cells and the host are the same sans-IO state machines that `sim` drives; only the
//! driver differs. Timing follows tokio's timers (millisecond resolution), so the results agree with
//! `sim` in structure (IDs, trees, neighbour maps), not to the microsecond.

use std::time::Duration;

use cells::packet::{ID_INTERFACE, ID_NONE, Wire};
use cells::scheduler::Trace;
use cells::{Cell, Input, Stimulus};
use serde::Serialize;
use tokio::sync::mpsc;
use tokio::time::Instant;

use crate::config::NetworkConfig;
use crate::host::Host;
use crate::sim::{build_cells, host_config};
use crate::topology::{Peer, Topology};

/// Capacity of each wire (channel), in packets.
const WIRE_CAPACITY: usize = 64;

enum ToCell {
    Packet { port: u8, wire: Wire, trace: Trace },
    Stop,
}

enum ToHost {
    Packet { iface: u16, wire: Wire },
    Stop,
}

/// What the live run found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActorsReport {
    pub runtime: &'static str,
    pub cells: usize,
    pub interfaces: usize,
    pub organized: bool,
    pub ids_unique: bool,
    pub adjacency_correct: bool,
    pub max_depth: u32,
    /// Wall-clock time until the host's neighbour map was complete.
    pub organize_time_us: Option<f64>,
    pub delivered_samples: u64,
    /// Channel sends that found a full wire.
    pub dropped: u64,
    pub sim_time_s: f64,
    /// The ID each cell ended with, by cell index.
    pub ids: Vec<u16>,
    /// Neighbour IDs per port each cell reported to the host, by cell index.
    pub reported_neighbors: Vec<[u16; 4]>,
}

fn now_ns(start: Instant) -> u64 {
    start.elapsed().as_nanos() as u64
}

async fn cell_task(
    mut cell: Cell,
    mut rx: mpsc::Receiver<ToCell>,
    cell_peers: [Option<(mpsc::Sender<ToCell>, u8)>; 4],
    host_peers: [Option<(mpsc::Sender<ToHost>, u16)>; 4],
    start: Instant,
) -> (Cell, u64) {
    let mut dropped = 0;
    let rest = Stimulus::at_rest();
    cell.boot(now_ns(start));
    loop {
        let now = now_ns(start);
        if cell.next_sample_ns().is_some_and(|t| t <= now) {
            cell.handle(now, Input::Sense(&rest));
        }
        cell.handle(now, Input::Timer);
        while let Some(tx) = cell.poll_transmit(now) {
            for p in 0..4 {
                if tx.ports & (1 << p) == 0 {
                    continue;
                }
                if let Some((s, port)) = &cell_peers[p] {
                    if s.try_send(ToCell::Packet {
                        port: *port,
                        wire: tx.wire,
                        trace: tx.trace,
                    })
                    .is_err()
                    {
                        dropped += 1;
                    }
                } else if let Some((s, iface)) = &host_peers[p]
                    && s.try_send(ToHost::Packet {
                        iface: *iface,
                        wire: tx.wire,
                    })
                    .is_err()
                {
                    dropped += 1;
                }
            }
        }
        let next = match (cell.poll_timeout(), cell.next_sample_ns()) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        let deadline = start + Duration::from_nanos(next.unwrap_or(now + 1_000_000_000));
        tokio::select! {
            msg = rx.recv() => match msg {
                Some(ToCell::Packet { port, wire, trace }) => {
                    let now = now_ns(start);
                    cell.handle(now, Input::Packet { port, wire: &wire, trace });
                }
                Some(ToCell::Stop) | None => break,
            },
            _ = tokio::time::sleep_until(deadline) => {}
        }
    }
    (cell, dropped)
}

async fn host_task(
    mut host: Host,
    mut rx: mpsc::Receiver<ToHost>,
    interfaces: Vec<(mpsc::Sender<ToCell>, u8)>,
    started: tokio::sync::watch::Sender<bool>,
    start: Instant,
) -> (Host, u64) {
    let mut dropped = 0;
    host.boot(now_ns(start));
    loop {
        let now = now_ns(start);
        host.handle_timer(now);
        if host.started_ns().is_some() && !*started.borrow() {
            let _ = started.send(true);
        }
        while let Some((k, wire, trace)) = host.poll_send() {
            if let Some((s, port)) = interfaces.get(k as usize)
                && s.try_send(ToCell::Packet {
                    port: *port,
                    wire,
                    trace,
                })
                .is_err()
            {
                dropped += 1;
            }
        }
        let deadline = start
            + Duration::from_nanos(host.poll_timeout().unwrap_or(now + 1_000_000_000).max(now));
        tokio::select! {
            msg = rx.recv() => match msg {
                Some(ToHost::Packet { iface, wire }) => host.handle_packet(now_ns(start), iface, &wire),
                Some(ToHost::Stop) | None => break,
            },
            _ = tokio::time::sleep_until(deadline) => {}
        }
    }
    (host, dropped)
}

/// Run the network live until it is organized (or the organize timeout passes), stream for the
/// configured duration (at most 1 s of wall time), then stop every task and report.
pub async fn run(topo: Topology, cfg: &NetworkConfig, seed: u64) -> ActorsReport {
    let n = topo.cell_count();
    let k = topo.interfaces.len();
    let cells = build_cells(n, cfg, seed);
    let host = Host::new(host_config(cfg), k);
    let (cell_tx, cell_rx): (Vec<_>, Vec<_>) = (0..n)
        .map(|_| mpsc::channel::<ToCell>(WIRE_CAPACITY))
        .unzip();
    let (host_tx, host_rx) = mpsc::channel::<ToHost>(WIRE_CAPACITY * k.max(1));
    let start = Instant::now();
    let mut handles = Vec::with_capacity(n);
    for (i, (cell, rx)) in cells.into_iter().zip(cell_rx).enumerate() {
        let mut cp: [Option<(mpsc::Sender<ToCell>, u8)>; 4] = Default::default();
        let mut hp: [Option<(mpsc::Sender<ToHost>, u16)>; 4] = Default::default();
        for p in 0..4 {
            match topo.peers[i][p] {
                Peer::Cell { cell, port } => cp[p] = Some((cell_tx[cell as usize].clone(), port)),
                Peer::Interface(iface) => hp[p] = Some((host_tx.clone(), iface)),
                Peer::None => {}
            }
        }
        handles.push(tokio::spawn(cell_task(cell, rx, cp, hp, start)));
    }
    let ifaces: Vec<(mpsc::Sender<ToCell>, u8)> = topo
        .interfaces
        .iter()
        .map(|at| (cell_tx[at.cell as usize].clone(), at.port))
        .collect();
    let (started_tx, mut started_rx) = tokio::sync::watch::channel(false);
    let host_handle = tokio::spawn(host_task(host, host_rx, ifaces, started_tx, start));
    // wait until the host starts streaming (organized, or its organize timeout), then stream
    let timeout = Duration::from_secs_f64(cfg.stream.organize_timeout_s.clamp(0.1, 30.0) + 1.0);
    let _ = tokio::time::timeout(timeout, started_rx.wait_for(|s| *s)).await;
    tokio::time::sleep(Duration::from_secs_f64(
        cfg.stream.duration_s.clamp(0.0, 1.0),
    ))
    .await;
    for tx in &cell_tx {
        let _ = tx.send(ToCell::Stop).await;
    }
    let _ = host_tx.send(ToHost::Stop).await;
    let mut cells = Vec::with_capacity(n);
    let mut dropped = 0;
    for h in handles {
        if let Ok((c, d)) = h.await {
            cells.push(c);
            dropped += d;
        }
    }
    let (host, hd) = match host_handle.await {
        Ok(x) => x,
        Err(_) => (Host::new(host_config(cfg), k), 0),
    };
    dropped += hd;
    let sim_time_s = start.elapsed().as_secs_f64();
    report(&topo, &cells, &host, dropped, sim_time_s)
}

fn report(
    topo: &Topology,
    cells: &[Cell],
    host: &Host,
    dropped: u64,
    sim_time_s: f64,
) -> ActorsReport {
    let n = cells.len();
    let ids: Vec<u16> = cells.iter().map(|c| c.id()).collect();
    let mut sorted = ids.clone();
    sorted.sort_unstable();
    let ids_unique = n == topo.cell_count()
        && sorted.iter().all(|&i| i != ID_NONE)
        && sorted.windows(2).all(|w| w[0] != w[1]);
    let reports = host.reports();
    let mut adjacency_correct = ids_unique;
    let mut reported_neighbors = Vec::with_capacity(n);
    for i in 0..n {
        let r = reports
            .get(&ids[i])
            .map(|r| r.neighbors)
            .unwrap_or([ID_NONE; 4]);
        reported_neighbors.push(r);
        for (p, &got) in r.iter().enumerate() {
            let expect = match topo.peers[i][p] {
                Peer::Cell { cell, .. } => ids[cell as usize],
                Peer::Interface(_) => ID_INTERFACE,
                Peer::None => ID_NONE,
            };
            if got != expect {
                adjacency_correct = false;
            }
        }
    }
    ActorsReport {
        runtime: "actors",
        cells: n,
        interfaces: topo.interfaces.len(),
        organized: ids_unique && adjacency_correct && host.view_complete(),
        ids_unique,
        adjacency_correct,
        max_depth: cells
            .iter()
            .map(|c| c.hops() as u32)
            .filter(|&h| h != u16::MAX as u32)
            .max()
            .unwrap_or(0),
        organize_time_us: host.organized_ns().map(|t| t as f64 / 1000.0),
        delivered_samples: host.stats().samples,
        dropped,
        sim_time_s,
        ids,
        reported_neighbors,
    }
}

/// Run [`run`] on a fresh multi-thread tokio runtime.
pub fn run_blocking(
    topo: Topology,
    cfg: &NetworkConfig,
    seed: u64,
) -> Result<ActorsReport, String> {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_time()
        .build()
        .map_err(|e| format!("cannot start the tokio runtime: {e}"))?;
    Ok(rt.block_on(run(topo, cfg, seed)))
}
