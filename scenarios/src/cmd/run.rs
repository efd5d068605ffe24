//! `hexskin run FILE.toml`: any scenario described by a file — robot, skin, network, world, touches —
//! run as one co-simulation; reports what the host received, and optionally publishes on zenoh,
//! records MCAP and serves the run live to Foxglove (docs/RECORDING.md).

use std::path::PathBuf;
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::json;

use crate::{CliError, Common, Output, progress};
use engine::cosim::CoSim;
use engine::observe::{Observation, ObservationSink};
use engine::scenario;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The scenario file (see `scenarios/configs/`).
    pub file: PathBuf,
    /// Simulated duration, seconds (overrides `[run] duration_s`).
    #[arg(long)]
    pub duration: Option<f64>,
    /// Record every raw packet, event, state change and the world's ground truth to an MCAP file.
    #[arg(long)]
    pub record: Option<PathBuf>,
    /// Pace the simulation to the wall clock.
    #[arg(long)]
    pub realtime: bool,
    /// Serve the scenario's world to a controller in another process over zenoh (keys
    /// `hexskin/<robot>/robot/{start,exchange,publish,end}`, docs/ARCHITECTURE.md), on --listen
    /// (default tcp/127.0.0.1:7447), until the controller says `end`.
    /// With --realtime the world runs one tick per control period of the wall clock and holds a
    /// late controller's last command (counted), instead of waiting for it.
    #[arg(long, conflicts_with_all = ["duration", "zenoh"])]
    pub serve_robot: bool,
    /// With --serve-robot: seconds to wait for the controller's first and each next request.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 60.0,
        requires = "serve_robot"
    )]
    pub robot_timeout: f64,
    /// Threads the network simulation runs the skin's patches on (default: every core, fewer
    /// for a skin under 1,000 cells per core). The report and the recording are the same for
    /// any number.
    #[arg(long)]
    pub threads: Option<i64>,
    /// Run the skin's patches in N shard processes (`hexskin shard --scenario FILE --shard K/N
    /// --connect EP`, started separately) that connect to --listen (default
    /// tcp/127.0.0.1:7447); the host, the world and the controller stay here. The report and
    /// the recording are those of one process.
    #[arg(long, value_name = "N", conflicts_with_all = ["serve_robot", "zenoh"])]
    pub shards: Option<i64>,
    /// With --shards: seconds to wait for the shards to join, and for each reply.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    pub shard_timeout: f64,
    /// sim: the deterministic co-simulation; actors: the skin's cells as tokio tasks on the
    /// wall clock, the world stepping beside them on its own thread (docs/NETWORK.md, "The live
    /// runtime"); with --serve-robot, that live world is what the controller drives. Not
    /// reproducible.
    #[arg(long, value_enum, default_value = "sim", conflicts_with_all = ["shards", "threads"])]
    pub runtime: super::topology::Runtime,
    /// With --runtime actors: simulated seconds per wall second, in (0, 1].
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub time_scale: f64,
    /// With --runtime actors: boot every cell without an ID, as a skin never organized. By
    /// default the cells keep the IDs a first organization gives them (the same as the
    /// co-simulation's and a calibration's for the seed), as an organized skin keeps them in
    /// non-volatile memory.
    #[arg(long)]
    pub blank_ids: bool,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

/// How far a `--realtime` run fell behind the wall clock.
#[derive(Default)]
struct Lateness {
    steps: u64,
    max_s: f64,
}

/// Counts observations by kind (for the report).
#[derive(Default)]
struct Counter {
    packets: u64,
    samples: u64,
    events: u64,
    topology: u64,
    world: u64,
    states: u64,
    other: u64,
}

impl ObservationSink for Counter {
    fn observe(&mut self, o: &Observation) -> Result<(), CliError> {
        match o {
            Observation::Packet(_) => self.packets += 1,
            Observation::Sample(_) => self.samples += 1,
            Observation::Event(_) => self.events += 1,
            Observation::Topology(_) => self.topology += 1,
            Observation::World(_) => self.world += 1,
            Observation::State(_) => self.states += 1,
            Observation::Contacts(_) | Observation::Symbol(_) | Observation::Button(_) => {
                self.other += 1
            }
        }
        Ok(())
    }
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let loaded = scenario::load(&args.file)?;
    super::time_scale(args.time_scale, args.runtime)?;
    if args.runtime == super::topology::Runtime::Actors {
        return run_live(args, common, &loaded);
    }
    let threads = super::threads(args.threads)?;
    let mut cosim = CoSim::from_scenario(&loaded, common.seed)?;
    cosim.sim.set_threads(threads);
    let shards = match args.shards {
        Some(n) => {
            let n = super::sharding::check_count(n)?;
            let opts = adapters::bus::ZenohOptions {
                listen: args.bus.listen.clone(),
                connect: args.bus.connect.clone(),
                config_file: args.bus.zenoh_config.clone(),
                default_listen: true,
                ..Default::default()
            };
            let name = super::sharding::run_name(Some(&loaded));
            let stats = super::sharding::coordinate(
                &mut cosim.sim,
                n,
                &name,
                common.seed,
                &opts,
                args.shard_timeout,
            )?;
            Some((n, stats))
        }
        None => None,
    };
    let duration_s = duration_of(args, &loaded)?;
    let dof = cosim.world.robot().dof();
    let zero = vec![0.0; dof];
    let steps = (duration_s * 1e9 / cosim.step_ns() as f64).round() as u64;
    let mut counter = Counter::default();
    // with --shards, --listen and --zenoh-config were the shards' (and --zenoh is refused)
    let bus = match shards {
        Some(_) => adapters::bus::BusArgs {
            listen: Vec::new(),
            connect: Vec::new(),
            zenoh_config: None,
            ..args.bus.clone()
        },
        None => args.bus.clone(),
    };
    let mut outputs = adapters::outputs::Outputs::open(args.record.as_deref(), &bus, &cosim.robot)?;
    let sinks: Vec<&mut dyn ObservationSink> = vec![&mut counter, &mut outputs];
    let mut fan = engine::observe::Fanout(sinks);
    let bar = progress::bar(steps, "simulating", common.json);
    let mut late = Lateness::default();
    let wall = Instant::now();
    let cpu0 = progress::cpu_time_s();
    for k in 0..steps {
        if let Some(sig) = files::interrupt::requested() {
            // stop at this step boundary, the recording finished with what came before
            bar.finish_and_clear();
            fan.finish()?;
            return Err(files::interrupt::interrupted_error(
                sig,
                cosim.now_ns() as f64 * 1e-9,
            ));
        }
        cosim.step(&zero, &mut fan)?;
        if cosim.sim.shard_lost().is_some() {
            break;
        }
        if args.realtime {
            let target = Duration::from_nanos((k + 1) * cosim.step_ns());
            match target.checked_sub(wall.elapsed()) {
                Some(wait) => std::thread::sleep(wait),
                None => {
                    late.steps += 1;
                    late.max_s = late.max_s.max((wall.elapsed() - target).as_secs_f64());
                }
            }
        }
        if k % 100 == 0 {
            bar.set_position(k);
        }
    }
    bar.finish_and_clear();
    fan.finish()?;
    drop(fan);
    if let Some((n, _)) = &shards {
        let kept = if args.record.is_some() {
            "; the recording up to then is kept"
        } else {
            ""
        };
        let _ = cosim.sim.finish_shards();
        if let Some(e) = super::sharding::lost_error(&cosim.sim, *n, kept) {
            return Err(e);
        }
    }
    let wall_s = wall.elapsed().as_secs_f64();
    let cpu_s = match (cpu0, progress::cpu_time_s()) {
        (Some(a), Some(b)) => Some(b - a),
        _ => None,
    };
    let sim_s = cosim.world.time_s();
    let host = cosim.sim.host.stats();
    let m = cosim.sim.measurements();
    // the host's view is complete when every ID it handed out reported; a cell cut off from
    // every interface never got one, so the report (ground truth) counts those too
    let cells_without_id = cosim
        .sim
        .cells
        .iter()
        .filter(|c| c.id() == cells::packet::ID_NONE)
        .count();
    let organized = cosim.sim.host.view_complete() && cells_without_id == 0;
    let mut report = json!({
        "scenario": loaded.file.name.clone().unwrap_or_else(|| args.file.display().to_string()),
        "robot": cosim.robot,
        "dof": dof,
        "cells": cosim.world.skin().cell_count(),
        "uncovered_links": cosim.world.skin().uncovered(cosim.world.robot()),
        "interfaces": cosim.sim.topo.interfaces.len(),
        "organized": organized,
        "cells_without_id": cells_without_id,
        "organize_time_us": cosim.sim.host.organized_ns().map(|t| t as f64 / 1000.0),
        "received": {
            "packets": cosim.received().packets,
            "samples": cosim.received().samples,
            "events": cosim.received().events,
            "force_events": cosim.received().force_events,
            "proximity_events": cosim.received().proximity_events,
            "decode_errors": host.decode_errors,
        },
        "traffic": {
            "transmissions": m.transmissions,
            "selforg_transmissions": m.selforg_transmissions,
            "e2e_latency_us": m.e2e.percentiles(),
            "per_hop_worst_us": m.per_hop.max_us(),
            "sim_events": cosim.sim.events_processed(),
            "sim_events_pending_at_end": cosim.sim.pending_events(),
            "sim_stale_wakes": m.stale_wakes,
        },
        "observations": {
            "packets": counter.packets, "samples": counter.samples, "events": counter.events,
            "topology": counter.topology, "world": counter.world, "states": counter.states,
            "other": counter.other,
        },
        "per_cell": cosim.per_cell(),
        "sim_time_s": sim_s,
        "wall_time_s": wall_s,
        "real_time_factor": if wall_s > 0.0 { sim_s / wall_s } else { 0.0 },
        "cpu_time_s": cpu_s,
        "real_time_factor_cpu": cpu_s.filter(|&c| c > 0.0).map(|c| sim_s / c),
        "seed": common.seed,
    });
    if let Some(live) = outputs.live_stats() {
        report["foxglove"] = json!(live);
    }
    if let Some((n, stats)) = &shards {
        report["shards"] = stats.to_json();
        report["shards"]["count"] = json!(n);
    }
    if args.realtime {
        // steps the wall clock had passed already when they were done
        report["realtime"] = json!({"late_steps": late.steps, "max_late_s": late.max_s});
    }
    let human = format!(
        "{}: robot {} ({} DoF), {} cells, {} interfaces, organized {}\nreceived {} samples, {} events ({} force, {} proximity), {} packets\nsimulated {:.2} s in {:.2} s wall: {:.1} × real time\n",
        report["scenario"].as_str().unwrap_or(""),
        cosim.robot,
        dof,
        report["cells"],
        report["interfaces"],
        if organized { "yes" } else { "NO" },
        cosim.received().samples,
        cosim.received().events,
        cosim.received().force_events,
        cosim.received().proximity_events,
        cosim.received().packets,
        sim_s,
        wall_s,
        report["real_time_factor"].as_f64().unwrap_or(0.0),
    );
    Ok(Output {
        json: report,
        human,
    })
}

/// `--duration`, else the scenario's `[run] duration_s`.
fn duration_of(args: &Args, loaded: &scenario::Loaded) -> Result<f64, CliError> {
    match args.duration {
        Some(d) if !(d.is_finite() && d > 0.0 && d <= engine::cosim::MAX_DURATION_S) => {
            Err(CliError::input(format!(
                "--duration: seconds in (0, {}], got {d}",
                engine::cosim::MAX_DURATION_S
            )))
        }
        Some(d) => Ok(d),
        None => Ok(loaded.file.run.unwrap_or_default().duration_s),
    }
}

/// `--runtime actors`: the cells as tasks on the (scaled) wall clock, the world on a thread of
/// its own, the host's output observed, counted and recorded as it comes.
fn run_live(args: &Args, common: &Common, loaded: &scenario::Loaded) -> Result<Output, CliError> {
    use engine::live::{WorldFeed, WorldThread};
    use network::actors::{ActorsOptions, Live};
    let scale = super::time_scale(args.time_scale, args.runtime)?;
    let duration_s = duration_of(args, loaded)?;
    let cosim = CoSim::from_scenario(loaded, common.seed)?;
    let robot = cosim.robot.clone();
    let dof = cosim.world.robot().dof();
    let CoSim { world, mut sim, .. } = cosim;
    let topo = sim.topo.clone();
    let mut cfg = sim.config().clone();
    let ids = if args.blank_ids {
        None
    } else {
        // the skin's first organization, at rest (what a calibration of this seed saw)
        sim.organize((cfg.stream.organize_timeout_s * 1e9) as u64 + 10_000_000);
        Some(sim.cells.iter().map(|c| c.id()).collect())
    };
    cfg.stream.duration_s = duration_s;
    let feed = Arc::new(WorldFeed::new(world.cell_poses().len()));
    // every task and the world thread are ready before simulated time 0
    let start = Instant::now() + Duration::from_millis(200);
    let bus = args.bus.clone();
    let mut outputs = adapters::outputs::Outputs::open(args.record.as_deref(), &bus, &robot)?;
    let (ws_tx, world_states) = std::sync::mpsc::channel();
    let period = loaded.file.run.unwrap_or_default().world_state_period_s;
    let mut states = engine::live_link::WorldStates::new(ws_tx, period);
    let drive = engine::live::Drive {
        after_step: Box::new(move |w| states.after_step(w)),
        ..Default::default()
    };
    let world_thread = WorldThread::spawn_driven(world, feed.clone(), (start, scale), drive);
    let (tx, rx) = std::sync::mpsc::channel();
    let host_view = Arc::new(std::sync::Mutex::new(
        network::actors::HostSnapshot::default(),
    ));
    let live = Live {
        stimuli: Some(feed),
        outputs: Some(tx),
        start: Some(start),
        ids,
        host_view: Some(host_view.clone()),
        ..Default::default()
    };
    let seed = common.seed;
    let net = std::thread::spawn(move || {
        network::actors::run_live_blocking(
            topo,
            &cfg,
            seed,
            ActorsOptions { time_scale: scale },
            live,
        )
    });
    let mut counter = Counter::default();
    let mut observer = engine::cosim::HostObserver::default();
    {
        let sinks: Vec<&mut dyn ObservationSink> = vec![&mut counter, &mut outputs];
        let mut fan = engine::observe::Fanout(sinks);
        let mut seen_view = 0;
        loop {
            let done = match rx.recv_timeout(Duration::from_millis(20)) {
                Ok(o) => {
                    if let Some(obs) = observer.observe(&o) {
                        fan.observe(&obs)?;
                        observer.reuse(obs);
                    }
                    false
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => false,
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => true,
            };
            for ws in world_states.try_iter() {
                fan.observe(&Observation::World(ws))?;
            }
            let view = host_view.lock().unwrap_or_else(|e| e.into_inner()).clone();
            if view.started && view.version != seen_view {
                seen_view = view.version;
                let snap = engine::live_link::topology_of(&view, view.changed_ns);
                fan.observe(&Observation::Topology(snap))?;
            }
            if done {
                break;
            }
        }
        fan.finish()?;
    }
    let report = net
        .join()
        .map_err(|_| CliError::runtime("the live runtime panicked"))?
        .map_err(CliError::runtime)?;
    let (_, pace) = world_thread.finish().map_err(CliError::runtime)?;
    let mut json = serde_json::to_value(&report).map_err(|e| CliError::runtime(e.to_string()))?;
    let r = &observer.received;
    json["scenario"] = json!(
        loaded
            .file
            .name
            .clone()
            .unwrap_or_else(|| args.file.display().to_string())
    );
    json["robot"] = json!(robot);
    json["dof"] = json!(dof);
    json["received"] = json!({
        "packets": r.packets, "samples": r.samples, "events": r.events,
        "force_events": r.force_events, "proximity_events": r.proximity_events,
    });
    json["observations"] = json!({
        "packets": counter.packets, "samples": counter.samples, "events": counter.events,
    });
    json["per_cell"] = json!(observer.per_cell());
    json["world"] = json!(pace);
    json["seed"] = json!(seed);
    if let Some(live) = outputs.live_stats() {
        json["foxglove"] = json!(live);
    }
    let human = format!(
        "{}: robot {robot}, live (actors, time scale {scale}): organized {}\nreceived {} samples, {} events ({} force, {} proximity); world {} steps, {} late\n",
        json["scenario"].as_str().unwrap_or(""),
        if report.organized { "yes" } else { "NO" },
        r.samples,
        r.events,
        r.force_events,
        r.proximity_events,
        pace.steps,
        pace.late_steps,
    );
    Ok(Output { json, human })
}
