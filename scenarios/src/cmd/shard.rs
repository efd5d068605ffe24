//! `hexskin shard --scenario FILE --shard K/N --connect EP`: the K-th of N shares of a skin's
//! patches, run in this process for a coordinator (`hexskin run FILE --shards N`, or `hexskin
//! topology FILE --shards N`) that keeps the host, the world and the controller
//! (`adapters::shards`, docs/NETWORK.md "Shards").

use std::path::PathBuf;

use adapters::bus::{DEFAULT_ENDPOINT, ZenohOptions};
use adapters::shards::{self, ShardKeys};
use network::Sim;
use network::sim::shard::ShardSide;

use crate::{CliError, Common, Output};
use engine::scenario;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The coordinator's scenario file: a co-simulation (with `[robot]`) or a network.
    #[arg(long, value_name = "FILE", required_unless_present_any = ["cells", "rows"])]
    pub scenario: Option<PathBuf>,
    /// Which share this process runs: K/N, K from 1 to N.
    #[arg(long, value_name = "K/N")]
    pub shard: String,
    /// The coordinator's zenoh endpoint (loopback only unless --zenoh-config).
    #[arg(long, value_name = "ENDPOINT", default_value = DEFAULT_ENDPOINT)]
    pub connect: String,
    /// A standard zenoh JSON5 config file (to reach a coordinator on another host).
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Seconds to wait for the coordinator: its welcome, and each next message.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub timeout: f64,
    /// For a network: the same `--cells`, `--patch-cells`, `--rows`/`--cols`, `--interfaces`,
    /// `--rate` and `--mode` the coordinator's `hexskin topology` got.
    #[arg(long)]
    pub cells: Option<i64>,
    #[arg(long, default_value_t = 64)]
    pub patch_cells: i64,
    #[arg(long, requires = "cols", conflicts_with = "cells")]
    pub rows: Option<i64>,
    #[arg(long, requires = "rows")]
    pub cols: Option<i64>,
    #[arg(long)]
    pub interfaces: Option<i64>,
    #[arg(long)]
    pub rate: Option<f64>,
    #[arg(long, value_enum)]
    pub mode: Option<super::topology::ModeArg>,
    /// For tests of a coordinator's recovery: the process exits abruptly (exit code 3, its
    /// session not closed) after this many windows, as a crashed shard would.
    #[arg(long, value_name = "N", hide = true)]
    pub crash_after_windows: Option<u64>,
}

/// `K/N` with 1 ≤ K ≤ N ≤ 64, as (K − 1, N).
pub fn parse_share(s: &str) -> Result<(usize, usize), CliError> {
    let bad = || CliError::input(format!("--shard {s:?}: expected K/N with 1 ≤ K ≤ N ≤ 64"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n || n > 64 {
        return Err(bad());
    }
    Ok((k - 1, n))
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let (k, n) = parse_share(&args.shard)?;
    let timeout = super::sharding::seconds("timeout", args.timeout)?;
    let (sim, loaded) = build(args, common.seed)?;
    let name = super::sharding::run_name(loaded.as_ref());
    let hash = shards::run_hash(&sim.topo, sim.config(), common.seed, n);
    let topo = sim.topo.clone();
    let shares = network::sim::shard::shares(&sim, n)
        .map_err(|e| CliError::input(format!("--shard: {e}")))?;
    let side =
        ShardSide::new(sim, &shares, k).map_err(|e| CliError::input(format!("--shard: {e}")))?;
    let opts = ZenohOptions {
        connect: vec![args.connect.clone()],
        config_file: args.zenoh_config.clone(),
        default_listen: false,
        ..ZenohOptions::default()
    };
    let job = shards::ShardJob {
        keys: ShardKeys::new(&name)?,
        hash,
        k,
        n,
        timeout,
        crash_after_windows: args.crash_after_windows,
    };
    let report = shards::serve_shard(&opts, &job, side, &topo)?;
    let json = serde_json::to_value(&report).map_err(|e| CliError::runtime(e.to_string()))?;
    let human = format!(
        "shard {}/{}: {} cells in {} parts, {} windows, {} stimuli fetched ({} missed by the \
         prefetch), {} garbage messages, {:.2} s\n",
        report.shard,
        report.of,
        report.cells,
        report.parts,
        report.windows,
        report.stimuli_fetched,
        report.stimulus_misses,
        report.garbage,
        report.wall_time_s
    );
    Ok(Output { json, human })
}

/// The simulation the coordinator builds, booted: the co-simulation's network for a scenario
/// with a robot, else the network `hexskin topology` would run.
fn build(args: &Args, seed: u64) -> Result<(Sim, Option<scenario::Loaded>), CliError> {
    if let Some(path) = &args.scenario {
        let loaded = scenario::load(path)?;
        if loaded.file.robot.is_some() {
            let cosim = engine::cosim::CoSim::from_scenario(&loaded, seed)?;
            return Ok((cosim.sim, Some(loaded)));
        }
    }
    let targs = super::topology::Args {
        file: args.scenario.clone(),
        cells: args.cells,
        patch_cells: args.patch_cells,
        rows: args.rows,
        cols: args.cols,
        interfaces: args.interfaces,
        rate: args.rate,
        mode: args.mode,
        ..super::topology::Args::default()
    };
    let (cfg, loaded) = super::topology::network_config(&targs)?;
    let topo = network::Topology::from_config(&cfg, seed)
        .map_err(|e| super::topology::config_error(e, &loaded))?;
    network::validate(&cfg).map_err(|e| super::topology::config_error(e, &loaded))?;
    let mut sim = Sim::new(topo, &cfg, seed);
    sim.boot();
    Ok((sim, loaded))
}
