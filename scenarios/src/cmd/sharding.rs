//! What the coordinators of a sharded run share (`hexskin run` and `hexskin topology` with
//! `--shards N`, the shard's `hexskin shard`): counts, names, the attach, the lost-shard line.

use std::sync::Arc;
use std::time::Duration;

use adapters::bus::ZenohOptions;
use adapters::shards::{self, ShardKeys, ShardStats, ZenohShards};
use network::Sim;

use crate::CliError;
use engine::scenario;

/// `--shards N` of a coordinator: 1 to 64.
pub fn check_count(n: i64) -> Result<usize, CliError> {
    if !(1..=64).contains(&n) {
        return Err(CliError::input(format!(
            "--shards {n}: give 1 to 64 shard processes"
        )));
    }
    Ok(n as usize)
}

/// The keys' name for a run: the scenario's `name`, the file's stem, or `generated`.
pub fn run_name(loaded: Option<&scenario::Loaded>) -> String {
    loaded
        .map(|l| {
            l.file.name.clone().unwrap_or_else(|| {
                std::path::Path::new(&l.origin)
                    .file_stem()
                    .map_or("scenario".into(), |s| s.to_string_lossy().into_owned())
            })
        })
        .unwrap_or_else(|| "generated".into())
}

/// Seconds for a timeout flag, in (0, 86400].
pub fn seconds(flag: &str, s: f64) -> Result<Duration, CliError> {
    if !(s.is_finite() && s > 0.0 && s <= 86_400.0) {
        return Err(CliError::input(format!(
            "--{flag} {s}: seconds in (0, 86400]"
        )));
    }
    Ok(Duration::from_secs_f64(s))
}

/// Put `sim`'s parts in `n` shard processes: listen, wait for them all, attach. Returns the
/// counters of the shard traffic for the report.
pub fn coordinate(
    sim: &mut Sim,
    n: usize,
    name: &str,
    seed: u64,
    opts: &ZenohOptions,
    timeout_s: f64,
) -> Result<Arc<ShardStats>, CliError> {
    let timeout = seconds("shard-timeout", timeout_s)?;
    if !sim.topo.faults.is_empty() {
        return Err(CliError::input(
            "--shards: a run with faults cannot be split into shards (they touch every part at \
             once)",
        ));
    }
    let shares = network::sim::shard::shares(sim, n)
        .map_err(|e| CliError::input(format!("--shards: {e}")))?;
    let hash = shards::run_hash(&sim.topo, sim.config(), seed, n);
    let keys = ShardKeys::new(name)?;
    let cells = shares.iter().map(|s| s.cells.clone()).collect();
    let link = ZenohShards::open(opts, &keys, &hash, cells, timeout)?;
    let stats = link.stats();
    sim.attach_shards(shares, Box::new(link))
        .map_err(CliError::runtime)?;
    Ok(stats)
}

/// Why a sharded run ended early, naming the shard and its patches.
pub fn lost_error(sim: &Sim, n: usize, note: &str) -> Option<CliError> {
    let lost = sim.shard_lost()?;
    Some(CliError::runtime(format!(
        "shard {}/{n} (patches {}) was lost at {:.3} s: {}; the run ended there{note}",
        lost.shard + 1,
        patch_list(&sim.shard_patches(lost.shard)),
        sim.now_ns() as f64 * 1e-9,
        lost.why
    )))
}

/// Patch names for a message: all of a few, else the first and last of many.
fn patch_list(names: &[String]) -> String {
    match names {
        [] => "none".into(),
        [a, b, c, .., z] if names.len() > 4 => {
            format!("{a}, {b}, {c} … {z}: {} patches", names.len())
        }
        _ => names.join(", "),
    }
}
