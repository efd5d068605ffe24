//! `hexskin topology`: build, self-organize and load a skin network (001 §2.2).

use std::path::PathBuf;

use cells::Mode;
use network::config::*;
use network::report::NetworkReport;

use crate::{CliError, Common, Output};
use engine::scenario;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// A scenario file with a `[network]` section.
    pub file: Option<PathBuf>,
    /// A compact patch of N cells (instead of, or replacing, the file's patches).
    #[arg(long)]
    pub cells: Option<i64>,
    /// Cells per patch with --cells (the skin is split into compact patches of this size).
    #[arg(long, default_value_t = 64)]
    pub patch_cells: i64,
    /// A rectangular patch of R rows ...
    #[arg(long, requires = "cols", conflicts_with = "cells")]
    pub rows: Option<i64>,
    /// ... and C columns.
    #[arg(long, requires = "rows")]
    pub cols: Option<i64>,
    /// Interfaces placed automatically on free boundary ports (default: one per patch with
    /// --cells, one per 64 cells with --rows/--cols).
    #[arg(long)]
    pub interfaces: Option<i64>,
    /// Sampling rate of force, proximity and acceleration.
    #[arg(long)]
    pub rate: Option<f64>,
    /// periodic streaming, or tactile events only.
    #[arg(long, value_enum)]
    pub mode: Option<ModeArg>,
    /// Simulated streaming time, seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Cut this fraction of cell-to-cell links halfway through streaming.
    #[arg(long)]
    pub fail_links: Option<f64>,
    /// sim: deterministic discrete-event runtime; actors: one tokio task per cell, wall clock.
    #[arg(long, value_enum, default_value = "sim")]
    pub runtime: Runtime,
    /// With --runtime actors: simulated seconds per wall second, in (0, 1] (0.1 runs ten times
    /// slower than real time, so the wire timing holds on a loaded machine).
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub time_scale: f64,
    /// Add wall-clock figures (wall_time_s, real_time_factor, events_per_s) to the report; they
    /// differ between runs, so the report is then no longer byte-identical for a seed.
    #[arg(long)]
    pub timing: bool,
    /// Threads the sim runs the skin's patches on (default: every core, fewer for a skin under
    /// 1,000 cells per core). The report is the same for any number.
    #[arg(long)]
    pub threads: Option<i64>,
    /// Run the patches in N shard processes (`hexskin shard --scenario FILE --shard K/N
    /// --connect EP`, started separately); this process keeps the host and waits for all N.
    /// The report is the one of a single process.
    #[arg(long, value_name = "N", conflicts_with = "runtime")]
    pub shards: Option<i64>,
    /// With --shards: the zenoh endpoint the shards connect to (loopback only unless
    /// --zenoh-config; default tcp/127.0.0.1:7447).
    #[arg(long, value_name = "ENDPOINT", requires = "shards")]
    pub listen: Vec<String>,
    /// With --shards: a standard zenoh JSON5 config file (for shards on other hosts).
    #[arg(long, value_name = "FILE", requires = "shards")]
    pub zenoh_config: Option<PathBuf>,
    /// With --shards: seconds to wait for the shards to join, and for each reply.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub shard_timeout: f64,
}

impl Default for Args {
    fn default() -> Self {
        Self {
            file: None,
            cells: None,
            patch_cells: 64,
            rows: None,
            cols: None,
            interfaces: None,
            rate: None,
            mode: None,
            duration: None,
            fail_links: None,
            runtime: Runtime::Sim,
            time_scale: 1.0,
            timing: false,
            threads: None,
            shards: None,
            listen: Vec::new(),
            zenoh_config: None,
            shard_timeout: 60.0,
        }
    }
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum ModeArg {
    Periodic,
    Events,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Runtime {
    Sim,
    Actors,
}

/// The network configuration the arguments describe, and where it came from.
pub fn network_config(args: &Args) -> Result<(NetworkConfig, Option<scenario::Loaded>), CliError> {
    let loaded = args.file.as_deref().map(scenario::load).transpose()?;
    let mut cfg = match &loaded {
        Some(l) => l.file.network.clone().ok_or_else(|| {
            CliError::input(format!(
                "{}: no [network] section (needed by `hexskin topology`)",
                l.origin
            ))
        })?,
        None => {
            if args.cells.is_none() && args.rows.is_none() {
                return Err(CliError::input(
                    "give a scenario FILE, or --cells N, or --rows R --cols C",
                ));
            }
            NetworkConfig {
                patches: vec![],
                joins: vec![],
                interfaces: InterfacesConfig::default(),
                link: LinkConfig::default(),
                stream: StreamConfig::default(),
                faults: vec![],
                load: LoadConfig::default(),
            }
        }
    };
    let flag = |name: &str, v: i64| -> Result<i64, CliError> {
        if v <= 0 {
            Err(CliError::input(format!(
                "--{name}: must be at least 1, got {v}"
            )))
        } else {
            Ok(v)
        }
    };
    let max = network::MAX_CELLS as i64;
    let mut n_cells = None;
    if let Some(n) = args.cells {
        let n = flag("cells", n)?;
        if n > max {
            return Err(CliError::input(format!("--cells {n}: at most {max} cells")));
        }
        let per = flag("patch-cells", args.patch_cells)?;
        // a large skin is made of patches, as real skin is: interfaces sit on boundary ports only,
        // so one huge patch would leave its middle too deep for any deadline
        let patches = (n + per - 1) / per;
        n_cells = Some(patches);
        cfg.patches = (0..patches)
            .map(|i| PatchConfig {
                name: if patches == 1 {
                    "skin".into()
                } else {
                    format!("patch{i}")
                },
                shape: PatchShape::Compact,
                rows: None,
                cols: None,
                cells: Some(if i + 1 == patches {
                    n - per * (patches - 1)
                } else {
                    per
                }),
                holes: vec![],
            })
            .collect();
        cfg.joins.clear();
        cfg.interfaces.ports.clear();
    }
    if let (Some(r), Some(c)) = (args.rows, args.cols) {
        let (r, c) = (flag("rows", r)?, flag("cols", c)?);
        if r.checked_mul(c).is_none_or(|n| n > max) {
            return Err(CliError::input(format!(
                "--rows {r} --cols {c}: at most {max} cells"
            )));
        }
        n_cells = Some(((r * c) + 63) / 64);
        cfg.patches = vec![PatchConfig::rect("skin", r, c)];
        cfg.joins.clear();
        cfg.interfaces.ports.clear();
    }
    if let Some(k) = args.interfaces {
        if k < 0 {
            return Err(CliError::input(format!(
                "--interfaces: must not be negative, got {k}"
            )));
        }
        cfg.interfaces.auto = Some(k);
    } else if let Some(patches) = n_cells {
        // one interface per patch (with --rows/--cols: one per 64 cells)
        cfg.interfaces.auto = Some(patches.max(1));
    }
    if let Some(rate) = args.rate {
        cfg.stream.rate_hz = rate;
    }
    if let Some(m) = args.mode {
        cfg.stream.mode = match m {
            ModeArg::Periodic => Mode::Periodic,
            ModeArg::Events => Mode::Events,
        };
    }
    if let Some(d) = args.duration {
        cfg.stream.duration_s = d;
    }
    if let Some(f) = args.fail_links {
        if !(0.0..=1.0).contains(&f) {
            return Err(CliError::input(format!(
                "--fail-links: a fraction in [0, 1], got {f}"
            )));
        }
        cfg.faults.push(FaultConfig {
            at_s: cfg.stream.duration_s / 2.0,
            cut_links: vec![],
            kill_cells: vec![],
            fail_links: Some(f),
            kill_fraction: None,
            power_on_after_s: None,
        });
    }
    Ok((cfg, loaded))
}

pub fn config_error(e: network::ConfigError, loaded: &Option<scenario::Loaded>) -> CliError {
    match loaded {
        Some(l) => l.field_error(&format!("network.{}", e.path), &e.msg),
        None => CliError::input(format!("{}: {}", e.path, e.msg)),
    }
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let (cfg, loaded) = network_config(args)?;
    super::time_scale(args.time_scale, args.runtime)?;
    let threads = super::threads(args.threads)?;
    let wall = std::time::Instant::now();
    let cpu0 = crate::progress::cpu_time_s();
    let (mut json, report) = match args.runtime {
        Runtime::Sim if args.shards.is_some() => {
            let (report, stats) = run_sharded(args, &cfg, &loaded, common.seed)?;
            let mut json =
                serde_json::to_value(&report).map_err(|e| CliError::runtime(e.to_string()))?;
            json["shards"] = stats;
            (json, Some(report))
        }
        Runtime::Sim => {
            // Ctrl-C / SIGTERM end the streaming at the next 10 ms; the report covers what ran
            let stop = || files::interrupt::requested().is_some();
            let report = network::run_with_stop(&cfg, common.seed, threads, &stop)
                .map_err(|e| config_error(e, &loaded))?;
            (
                serde_json::to_value(&report).map_err(|e| CliError::runtime(e.to_string()))?,
                Some(report),
            )
        }
        Runtime::Actors => {
            let topo = network::Topology::from_config(&cfg, common.seed)
                .map_err(|e| config_error(e, &loaded))?;
            let opts = network::actors::ActorsOptions {
                time_scale: args.time_scale,
            };
            let report = network::actors::run_blocking(topo, &cfg, common.seed, opts)
                .map_err(CliError::runtime)?;
            (
                serde_json::to_value(&report).map_err(|e| CliError::runtime(e.to_string()))?,
                None,
            )
        }
    };
    if args.timing {
        let wall_s = wall.elapsed().as_secs_f64();
        let sim_s = json["sim_time_s"].as_f64().unwrap_or(0.0);
        json["wall_time_s"] = serde_json::json!(wall_s);
        json["real_time_factor"] =
            serde_json::json!(if wall_s > 0.0 { sim_s / wall_s } else { 0.0 });
        if let Some(ev) = json["events_processed"].as_f64() {
            json["events_per_s"] = serde_json::json!(ev / wall_s.max(1e-9));
        }
        if let (Some(a), Some(b)) = (cpu0, crate::progress::cpu_time_s()) {
            let cpu_s = (b - a).max(1e-9);
            json["cpu_time_s"] = serde_json::json!(cpu_s);
            json["real_time_factor_cpu"] = serde_json::json!(sim_s / cpu_s);
        }
    }
    let human = match &report {
        Some(r) => human_table(r, &json),
        None => actors_text(&json),
    };
    if let (Some(sig), Some(at)) = (
        files::interrupt::requested(),
        report.as_ref().and_then(|r| r.stopped_at_s),
    ) {
        // stopped from outside: the report of what ran still goes out, then the exit says so
        use std::io::Write;
        let text = if common.json {
            format!("{}\n", serde_json::to_string(&json).unwrap_or_default())
        } else {
            human
        };
        let _ = std::io::stdout().lock().write_all(text.as_bytes());
        files::interrupt::note_kept(format!("the report of the first {at:.3} s (stdout)"));
        return Err(files::interrupt::interrupted_error(sig, at));
    }
    Ok(Output { json, human })
}

/// The sim with its patches in `--shards N` processes; the report and the shard counters.
fn run_sharded(
    args: &Args,
    cfg: &NetworkConfig,
    loaded: &Option<scenario::Loaded>,
    seed: u64,
) -> Result<(NetworkReport, serde_json::Value), CliError> {
    use super::sharding as shard;
    let n = shard::check_count(args.shards.unwrap_or(1))?;
    let topo = network::Topology::from_config(cfg, seed).map_err(|e| config_error(e, loaded))?;
    network::validate(cfg).map_err(|e| config_error(e, loaded))?;
    let mut sim = network::Sim::new(topo, cfg, seed);
    let opts = adapters::bus::ZenohOptions {
        listen: args.listen.clone(),
        config_file: args.zenoh_config.clone(),
        ..Default::default()
    };
    let name = shard::run_name(loaded.as_ref());
    let stats = shard::coordinate(&mut sim, n, &name, seed, &opts, args.shard_timeout)?;
    let stop = || files::interrupt::requested().is_some();
    let report = network::report::run_sim_with_stop(&mut sim, cfg, seed, &stop);
    if let Some(e) = shard::lost_error(&sim, n, "") {
        return Err(e);
    }
    let mut json = stats.to_json();
    json["count"] = serde_json::json!(n);
    Ok((report, json))
}

fn human_table(r: &NetworkReport, json: &serde_json::Value) -> String {
    let yes = |b: bool| if b { "yes" } else { "NO" };
    let opt = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.1} µs"));
    let mut s = String::new();
    s += &format!(
        "cells {}  interfaces {}  mode {:?} at {} Hz\n",
        r.cells,
        r.interfaces,
        r.traffic.mode,
        1e6 / r.deadline_us
    );
    s += &format!(
        "organized          {}   (ids unique {}, adjacency {}, shortest trees {})\n",
        yes(r.organized),
        yes(r.ids_unique),
        yes(r.adjacency_correct),
        yes(r.trees_shortest)
    );
    s += &format!("organize time      {}\n", opt(r.organize_time_us));
    s += &format!(
        "reachable cells    {}   unreachable {}   dead cells {}\n",
        r.reachable_cells, r.unreachable_cells, r.dead_cells
    );
    s += &format!("max depth          {}\n", r.max_depth);
    s += &format!(
        "per hop            p50 {:.1} µs   worst {:.1} µs   bound {:.1} µs{}\n",
        r.per_hop_p50_us,
        r.per_hop_worst_us,
        r.per_hop_bound_us,
        if r.bound_holds {
            ""
        } else {
            " (a measured hop exceeded the bound)"
        }
    );
    s += &format!(
        "end to end         p50 {:.1} µs   p99 {:.1} µs   max {:.1} µs\n",
        r.e2e_latency_us.p50, r.e2e_latency_us.p99, r.e2e_latency_us.max
    );
    s += &format!(
        "worst case         {:.1} µs against a deadline of {:.1} µs: {}\n",
        r.worst_case_e2e_us,
        r.deadline_us,
        if r.deadline_met { "met" } else { "NOT met" }
    );
    s += &format!(
        "port load          utilization {:.3}  demand {:.3}  cells per port {}  busiest engine {:.3}{}\n",
        r.port_load.max_utilization,
        r.port_load.demand,
        r.port_load.max_cells_per_port,
        r.port_load.max_engine_utilization,
        if r.overloaded { "  OVERLOADED" } else { "" }
    );
    s += &format!(
        "packets            delivered {}  dropped {}\n",
        r.delivered, r.dropped
    );
    s += &format!(
        "traffic            {} data packets = {:.3} × periodic; {} self-organization packets\n",
        r.traffic.data_packets, r.traffic.ratio, r.traffic.selforg_packets
    );
    s += &format!(
        "reorganizations    {}   recovery {}   affected cells {}\n",
        r.reorganizations,
        opt(r.recovery_time_us),
        r.affected_cells
    );
    if let Some(rtf) = json.get("real_time_factor").and_then(|v| v.as_f64()) {
        s += &format!(
            "speed              {:.2} × real time ({:.2} s wall)\n",
            rtf,
            json["wall_time_s"].as_f64().unwrap_or(0.0)
        );
    }
    s
}

/// The live runtime's report in a few lines (`--json` has every field).
fn actors_text(j: &serde_json::Value) -> String {
    let us = |k: &str| j[k].as_f64().map_or("–".to_string(), |v| format!("{v:.0}"));
    format!(
        "actors, time scale {}: {} cells, {} interfaces, organized {} in {} µs simulated ({:.2} s wall), depth {}\n\
         hops (data, streaming): min {} / p50 {} / worst {} µs; {} samples delivered\n\
         {} packets dropped in the cells' queues, {} late arrivals (served after their instant)\n",
        j["time_scale"],
        j["cells"],
        j["interfaces"],
        if j["organized"] == true { "yes" } else { "NO" },
        us("organize_time_us"),
        j["wall_time_s"].as_f64().unwrap_or(0.0),
        j["max_depth"],
        us("per_hop_min_us"),
        us("per_hop_p50_us"),
        us("per_hop_worst_us"),
        j["delivered_samples"],
        j["dropped"],
        j["late_arrivals"],
    )
}
