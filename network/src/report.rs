//! One network run end to end — build, boot, self-organize, stream, inject faults — and the report
//! that comes out of it. Every figure is measured in the run except where a field says it is
//! computed from measured ones (the worst-case bound).

use cells::packet::{ID_INTERFACE, ID_NONE, Mode};
use cells::scheduler::SOURCES;
use serde::Serialize;

use crate::config::NetworkConfig;
use crate::sim::Sim;
use crate::stats::Percentiles;
use crate::stimulus::{AtRest, ScriptedPresses, StimulusSource};
use crate::topology::{ConfigError, Peer, Topology};

/// Load at the interface ports and in the cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PortLoad {
    /// Busy fraction of the busiest interface link while streaming (measured).
    pub max_utilization: f64,
    /// Most cells whose tree ends at one interface port.
    pub max_cells_per_port: usize,
    /// Offered data load of that port: cells × rate × airtime (1.0 = the link's capacity).
    pub demand: f64,
    /// Busy fraction of the busiest cell engine while streaming (measured).
    pub max_engine_utilization: f64,
}

/// One tree: the cells whose way out ends at one interface port, and how deep it is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TreeStats {
    pub interface: usize,
    pub cells: usize,
    pub depth: u32,
}

/// Packets created while streaming, against what periodic streaming would have sent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Traffic {
    pub mode: Mode,
    pub data_packets: u64,
    pub periodic_equivalent: u64,
    pub ratio: f64,
    pub selforg_packets: u64,
    pub presses: usize,
}

/// The report of `hexskin topology` (its `--json` object; the fields the issue asks for first).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NetworkReport {
    pub cells: usize,
    pub interfaces: usize,
    /// Every powered cell has an ID, the host's map is complete and right, and no powered cell
    /// is cut off from every interface (`unreachable_cells` = 0).
    pub organized: bool,
    pub ids_unique: bool,
    /// Powered cells with a path to an interface (the ones the host can hear).
    pub reachable_cells: usize,
    /// Powered cells with no path to any interface: the host cannot know of them.
    pub unreachable_cells: usize,
    pub max_depth: u32,
    pub organize_time_us: Option<f64>,
    pub per_hop_worst_us: f64,
    pub e2e_latency_us: Percentiles,
    pub deadline_us: f64,
    /// The network organized, is not overloaded, the per-hop bound held for every measured hop
    /// (`bound_holds`), and both the worst case from the bound and the measured end-to-end
    /// latency fit in one sampling period.
    pub deadline_met: bool,
    /// Every measured hop was within `per_hop_bound_us`. The bound covers the round-robin wait
    /// at a port, not queueing behind a cell's own FIFO; when a hop waited longer, the bound does
    /// not describe this run and cannot vouch for the deadline.
    pub bound_holds: bool,
    pub port_load: PortLoad,
    pub delivered: u64,
    pub dropped: u64,
    pub reorganizations: u32,
    pub recovery_time_us: Option<f64>,
    // --- beyond the list
    /// Trees are shortest paths: every cell's hop count equals its breadth-first depth.
    pub trees_shortest: bool,
    /// Adjacency reported to the host agrees with the lattice, port by port (over intact links).
    pub adjacency_correct: bool,
    /// Demand above capacity, or queues overflowing in steady streaming (before any fault).
    pub overloaded: bool,
    pub dead_cells: usize,
    /// Cells switched off and on again (`power_on_after_s`) the host heard from again (any
    /// packet towards it: an ID request, a neighbour report, data).
    pub rejoined_cells: usize,
    /// Of those, the cells whose samples or events reached the host again (the host repeats its
    /// start when the map is whole again, for cells that booted without a mode).
    pub rejoined_streaming: usize,
    /// The run was stopped from outside at this simulated time (s); the figures cover what ran.
    pub stopped_at_s: Option<f64>,
    /// Power cycles: the longest time from switching a cell on to its first data at the host
    /// (µs); `None` when some cycled cell never delivered again.
    pub rejoin_time_us: Option<f64>,
    pub per_hop_p50_us: f64,
    /// Smallest measured hop (processing + airtime of an uncontended hop).
    pub per_hop_min_us: f64,
    /// Round-robin bound from measured figures: smallest hop + (sources − 1) × airtime.
    pub per_hop_bound_us: f64,
    /// Worst case from the interface's farthest cell: max_depth × per_hop_bound + UDP time.
    pub worst_case_e2e_us: f64,
    pub airtime_us: f64,
    pub traffic: Traffic,
    /// Per interface port, as the host's neighbour reports give it.
    pub trees: Vec<TreeStats>,
    pub affected_cells: usize,
    pub sim_time_s: f64,
    pub events_processed: u64,
    pub seed: u64,
}

/// Build and run a network from its configuration.
pub fn run(cfg: &NetworkConfig, seed: u64) -> Result<NetworkReport, ConfigError> {
    run_with_stop(cfg, seed, 1, &|| false)
}

/// [`run`] on up to `threads` threads (the report is the same for any number), polling `stop`
/// every 10 ms of simulated streaming: when it says so the run ends there and the report
/// measures what ran (`stopped_at_s`).
pub fn run_with_stop(
    cfg: &NetworkConfig,
    seed: u64,
    threads: usize,
    stop: &dyn Fn() -> bool,
) -> Result<NetworkReport, ConfigError> {
    let topo = Topology::from_config(cfg, seed)?;
    validate(cfg)?;
    let mut sim = Sim::new(topo, cfg, seed);
    sim.set_threads(threads);
    Ok(run_sim_with_stop(&mut sim, cfg, seed, stop))
}

/// Check the stream, link and load settings (rates, durations, timings) against their ranges,
/// the same for a config from a file or from flags.
pub fn validate(cfg: &NetworkConfig) -> Result<(), ConfigError> {
    let e = |path: &str, msg: String| {
        Err(ConfigError {
            path: path.into(),
            msg,
        })
    };
    let s = &cfg.stream;
    if !(s.rate_hz.is_finite() && s.rate_hz >= 1.0 && s.rate_hz <= 65_535.0) {
        return e(
            "stream.rate_hz",
            format!("must be between 1 and 65535 Hz, got {}", s.rate_hz),
        );
    }
    if !(s.duration_s.is_finite() && s.duration_s > 0.0 && s.duration_s <= 3600.0) {
        return e(
            "stream.duration_s",
            format!("must be > 0 and ≤ 3600 s, got {}", s.duration_s),
        );
    }
    if let Some(a) = s.accel_rate_hz
        && !(a.is_finite() && (1.0..=1000.0).contains(&a))
    {
        return e(
            "stream.accel_rate_hz",
            format!("must be between 1 and 1000 Hz (BMA250), got {a}"),
        );
    }
    if !(s.temp_rate_hz.is_finite() && s.temp_rate_hz >= 1.0 && s.temp_rate_hz <= 255.0) {
        return e(
            "stream.temp_rate_hz",
            format!("must be between 1 and 255 Hz, got {}", s.temp_rate_hz),
        );
    }
    let l = &cfg.link;
    if !(l.bit_rate_bps.is_finite() && l.bit_rate_bps > 0.0) {
        return e(
            "link.bit_rate_bps",
            format!("must be positive, got {}", l.bit_rate_bps),
        );
    }
    if !(l.framing_bits_per_byte.is_finite() && l.framing_bits_per_byte >= 8.0) {
        return e(
            "link.framing_bits_per_byte",
            format!("must be at least 8, got {}", l.framing_bits_per_byte),
        );
    }
    for (name, v) in [
        ("link.processing_us", l.processing_us),
        ("link.break_detect_us", l.break_detect_us),
        ("link.drift_ppm", l.drift_ppm),
        ("link.interface_udp_ns", l.interface_udp_ns),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return e(name, format!("must be ≥ 0, got {v}"));
        }
    }
    if l.queue_capacity < 1 {
        return e(
            "link.queue_capacity",
            format!("must be at least 1, got {}", l.queue_capacity),
        );
    }
    if !(cfg.load.sync_rate_hz.is_finite() && cfg.load.sync_rate_hz >= 0.0) {
        return e(
            "load.sync_rate_hz",
            format!("must be ≥ 0, got {}", cfg.load.sync_rate_hz),
        );
    }
    if !(cfg.load.presses_per_s.is_finite() && cfg.load.presses_per_s >= 0.0) {
        return e(
            "load.presses_per_s",
            format!("must be ≥ 0, got {}", cfg.load.presses_per_s),
        );
    }
    Ok(())
}

/// Run a built simulation through organization and streaming, and measure.
pub fn run_sim(sim: &mut Sim, cfg: &NetworkConfig, seed: u64) -> NetworkReport {
    run_sim_with_stop(sim, cfg, seed, &|| false)
}

/// [`run_sim`], polling `stop` every 10 ms of simulated time.
pub fn run_sim_with_stop(
    sim: &mut Sim,
    cfg: &NetworkConfig,
    seed: u64,
    stop: &dyn Fn() -> bool,
) -> NetworkReport {
    sim.boot();
    let timeout_ns = (cfg.stream.organize_timeout_s * 1e9) as u64 + 10_000_000;
    let mut t = 0;
    while sim.streaming_since().is_none() && t < timeout_ns && !stop() {
        t += 1_000_000;
        sim.run_until(t, &mut AtRest);
    }
    let start = sim.streaming_since().unwrap_or(sim.now_ns());
    let duration_ns = (cfg.stream.duration_s * 1e9) as u64;
    let end = start + duration_ns;
    let mut presses = ScriptedPresses::new(
        &sim.topo,
        seed,
        cfg.load.presses_per_s,
        cfg.load.press_duration_s,
        cfg.load.press_force_n,
        start,
        end,
    );
    let n_presses = presses.presses();
    let src: &mut dyn StimulusSource = &mut presses;
    let mut stopped_at = None;
    let mut t = start;
    while t < end {
        if stop() {
            stopped_at = Some(sim.now_ns());
            break;
        }
        t = (t + 10_000_000).min(end);
        sim.run_until(t, src);
    }
    sim.finish_recovery();
    // a lost shard stopped the run; the caller reads `Sim::shard_lost`
    let _ = sim.finish_shards();
    let end = stopped_at.unwrap_or(end).max(start + 1);
    let mut r = measure(sim, cfg, seed, start, end, n_presses);
    r.stopped_at_s = stopped_at.map(|t| t as f64 * 1e-9);
    r
}

fn measure(
    sim: &Sim,
    cfg: &NetworkConfig,
    seed: u64,
    start: u64,
    end: u64,
    presses: usize,
) -> NetworkReport {
    let m = sim.measurements();
    let n = sim.cells.len();
    let reach = sim.reachable();
    let depths = sim.depths();
    let powered: Vec<bool> = sim.cells.iter().map(|c| c.is_powered()).collect();
    let dead_cells = powered.iter().filter(|p| !**p).count();
    let unreachable_cells = (0..n).filter(|&i| powered[i] && !reach[i]).count();
    // IDs
    let mut ids: Vec<u16> = (0..n)
        .filter(|&i| reach[i])
        .map(|i| sim.cells[i].id())
        .collect();
    let all_assigned = ids.iter().all(|&id| id != ID_NONE);
    ids.sort_unstable();
    let distinct = ids.windows(2).all(|w| w[0] != w[1]);
    let ids_unique = all_assigned && distinct;
    // adjacency, port by port, against the lattice (over intact links)
    let reports = sim.host.reports();
    let mut adjacency_correct = ids_unique;
    for i in (0..n).filter(|&i| reach[i]) {
        let id = sim.cells[i].id();
        let Some(r) = reports.get(&id) else {
            adjacency_correct = false;
            break;
        };
        for p in 0..4 {
            let up = sim.is_link_up(crate::topology::PortAt {
                cell: i as u32,
                port: p as u8,
            });
            let expect = match sim.topo.peers[i][p] {
                Peer::Cell { cell, .. } if up && powered[cell as usize] => {
                    sim.cells[cell as usize].id()
                }
                Peer::Interface(_) if up => ID_INTERFACE,
                _ => ID_NONE,
            };
            if r.neighbors[p] != expect {
                adjacency_correct = false;
            }
        }
    }
    let organized = ids_unique
        && adjacency_correct
        && sim.host.view_complete()
        && !sim.host.gave_up()
        && unreachable_cells == 0;
    // trees
    let max_depth = (0..n)
        .filter(|&i| reach[i])
        .map(|i| sim.cells[i].hops() as u32)
        .max()
        .unwrap_or(0);
    let trees_shortest = (0..n)
        .filter(|&i| reach[i])
        .all(|i| Some(sim.cells[i].hops() as u32) == depths[i]);
    // load
    let window_ns = (end - start).max(1) as f64;
    let k = sim.topo.interfaces.len();
    let mut per_port = vec![0usize; k];
    let mut trees: Vec<TreeStats> = (0..k)
        .map(|i| TreeStats {
            interface: i,
            cells: 0,
            depth: 0,
        })
        .collect();
    for (_, r) in sim.host.current_reports() {
        if let Some(c) = per_port.get_mut(r.interface as usize) {
            *c += 1;
        }
        if let Some(t) = trees.get_mut(r.interface as usize) {
            t.cells += 1;
            t.depth = t.depth.max(r.hops as u32);
        }
    }
    let max_cells_per_port = per_port.iter().copied().max().unwrap_or(0);
    let airtime_ns = sim.airtime_ns() as f64;
    let rate = cfg.stream.rate_hz;
    let demand = max_cells_per_port as f64 * rate * airtime_ns * 1e-9;
    let max_utilization = m
        .interface_busy_ns
        .iter()
        .map(|&b| b as f64 / window_ns)
        .fold(0.0, f64::max);
    let max_engine_utilization = m
        .cell_busy_ns
        .iter()
        .map(|&b| b as f64 / window_ns)
        .fold(0.0, f64::max);
    // drops
    let mut queue_drops = 0;
    let mut dropped = m.lost_in_flight;
    for c in &sim.cells {
        let s = c.stats();
        queue_drops += s.queue_drops.iter().sum::<u64>();
        dropped += s.queue_drops.iter().sum::<u64>() + s.no_route_drops + s.purged;
    }
    // queue overflow counts as overload in steady streaming, not in the burst after a fault
    let steady_drops = m.queue_drops_at_first_fault.unwrap_or(queue_drops);
    let overloaded = demand > 1.0 + 1e-9 || steady_drops > m.queue_drops_before_stream;
    // latency
    let per_hop_min_us = m.per_hop.min_us().unwrap_or(0.0);
    let per_hop_bound_us = per_hop_min_us + (SOURCES as f64 - 1.0) * airtime_ns / 1000.0;
    let udp_us = sim.udp_ns() as f64 / 1000.0;
    let worst_case_e2e_us = max_depth as f64 * per_hop_bound_us + udp_us;
    let deadline_us = 1e6 / rate;
    // measured figures have 1 µs histogram buckets: compare with that slack
    let per_hop_worst_us = m.per_hop.max_us();
    let bound_holds = per_hop_worst_us <= per_hop_bound_us + 1.0;
    let e2e = m.e2e.percentiles();
    let deadline_met = organized
        && !overloaded
        && bound_holds
        && worst_case_e2e_us <= deadline_us
        && e2e.max <= deadline_us;
    let streaming_cells = (0..n)
        .filter(|&i| reach[i] && sim.cells[i].mode().is_some())
        .count();
    // periodic streaming sends one packet per sampling instant of the fastest modality
    let packet_rate = rate.max(cfg.stream.accel_rate_hz.unwrap_or(rate));
    let periodic_equivalent =
        (streaming_cells as f64 * packet_rate * window_ns * 1e-9).round() as u64;
    let recovery_time_us = if m.recovery_ns.is_empty() {
        None
    } else {
        m.recovery_ns
            .iter()
            .try_fold(0.0f64, |acc, r| r.map(|x| acc.max(x as f64 / 1000.0)))
    };
    NetworkReport {
        cells: n,
        interfaces: k,
        organized,
        ids_unique,
        reachable_cells: (0..n).filter(|&i| powered[i] && reach[i]).count(),
        rejoined_cells: m.rejoins.iter().filter(|r| r.2.is_some()).count(),
        rejoined_streaming: m.rejoins_streaming.iter().filter(|r| r.2.is_some()).count(),
        stopped_at_s: None,
        rejoin_time_us: m
            .rejoins
            .iter()
            .try_fold(None::<u64>, |acc, r| {
                r.2.map(|t| Some(acc.map_or(t, |a| a.max(t))))
            })
            .flatten()
            .map(|t| t as f64 / 1000.0),
        unreachable_cells,
        max_depth,
        organize_time_us: sim.host.organized_ns().map(|t| t as f64 / 1000.0),
        per_hop_worst_us,
        e2e_latency_us: e2e,
        deadline_us,
        deadline_met,
        bound_holds,
        port_load: PortLoad {
            max_utilization,
            max_cells_per_port,
            demand,
            max_engine_utilization,
        },
        delivered: m.delivered_data,
        dropped,
        reorganizations: sim.host.reorganizations(),
        recovery_time_us,
        trees_shortest,
        adjacency_correct,
        overloaded,
        dead_cells,
        per_hop_p50_us: m.per_hop.quantile_us(0.5),
        per_hop_min_us,
        per_hop_bound_us,
        worst_case_e2e_us,
        airtime_us: airtime_ns / 1000.0,
        traffic: Traffic {
            mode: cfg.stream.mode,
            data_packets: m.data_created,
            periodic_equivalent,
            ratio: if periodic_equivalent > 0 {
                m.data_created as f64 / periodic_equivalent as f64
            } else {
                0.0
            },
            selforg_packets: m.selforg_transmissions,
            presses,
        },
        trees,
        affected_cells: m.affected_cells.iter().sum(),
        sim_time_s: sim.now_ns() as f64 * 1e-9,
        events_processed: sim.events_processed(),
        seed,
    }
}
