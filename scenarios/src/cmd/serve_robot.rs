//! `hexskin run FILE --serve-robot [--listen EP] [--record OUT.mcap]`: the world side of a
//! two-process run. The scenario's world (an [`EngineWorld`]: the robot alone for
//! self-exploration, then the scene) answers a controller in another process over zenoh
//! ([`adapters::remote`]); the recording and the report hold what this side saw, ground truth
//! included, the controller's own state changes as it published them.

use std::time::Duration;

use serde_json::json;
use zenoh::Wait;

use crate::cmd::run::Args;
use adapters::bus::{self, BusArgs};
use engine::grasp::GraspTruth;

use crate::{CliError, Common, Output};
use adapters::outputs::Outputs;
use adapters::remote::{self, RobotKeys};
use engine::cosim::CoSim;
use engine::keypose_teach::{load_teach, serve_config, teach_setup};
use engine::link::{EngineWorld, ServeConfig};
use engine::observe::ObservationSink;

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let t = args.robot_timeout;
    if !(t.is_finite() && t > 0.0 && t <= 3600.0) {
        return Err(CliError::input(format!(
            "--robot-timeout: seconds in (0, 3600], got {t}"
        )));
    }
    // a teaching scenario's world holds the person who teaches (engine::keypose_teach::Teacher)
    let teach = match engine::scenario::load(&args.file)? {
        l if l.file.teach.is_some() => Some(load_teach(&args.file)?),
        _ => None,
    };
    let l = match &teach {
        Some(lt) => lt.control.clone(),
        None => engine::scenario::load(&args.file)?,
    };
    let mut teacher = match &teach {
        Some(lt) => Some(teach_setup(lt, common.seed, None)?.teacher),
        None => None,
    };
    let config = match &teach {
        Some(lt) => serve_config(lt),
        None => ServeConfig::of(&l)?,
    };
    let robot = engine::grasp::robot_model(&l)?.name;
    let keys = RobotKeys::new(&robot)?;
    let mut truth = match &l.file.grasp {
        Some(_) => {
            let g = l.grasp_section()?;
            Some((
                GraspTruth::for_scenario(&l, g, common.seed)?,
                g.damage_bound_n,
            ))
        }
        None => None,
    };
    // the zenoh flags serve the world here, not a bus of observations; --foxglove still applies
    let outputs_flags = BusArgs {
        live: args.bus.live.clone(),
        ..BusArgs::default()
    };
    let mut outputs = Outputs::open(args.record.as_deref(), &outputs_flags, &robot)?;
    let opts = bus::ZenohOptions {
        default_connect: false,
        ..args.bus.zenoh_options()?
    };
    let session = bus::open_session(&opts)?;
    let endpoints = match (opts.listen.is_empty(), opts.config_file.is_some()) {
        (false, _) => opts.listen.clone(),
        (true, true) => vec!["the endpoints of --zenoh-config".to_string()],
        (true, false) => vec![bus::DEFAULT_ENDPOINT.to_string()],
    };
    eprintln!(
        "hexskin run: serving the world of `{robot}` on {}: queries on {}",
        endpoints.join(", "),
        keys.all()
    );
    let pacing = if args.realtime {
        remote::Pacing::Realtime
    } else {
        remote::Pacing::Lockstep
    };
    let timeout = Duration::from_secs_f64(t);
    let live = args.runtime == super::topology::Runtime::Actors;
    if live && teacher.is_some() {
        return Err(CliError::input(
            "--runtime actors: a teaching scene's person acts in the co-simulation only",
        ));
    }
    let scale = super::time_scale(args.time_scale, args.runtime)?;
    let served = if live {
        // the live world steps on a thread of its own: the truth is probed there
        let shared = std::sync::Arc::new(std::sync::Mutex::new(truth.take()));
        let t2 = shared.clone();
        let probe: engine::live_link::LiveProbe =
            std::sync::Arc::new(std::sync::Mutex::new(move |w: &world::physics::World| {
                if let Some((t, _)) = t2.lock().unwrap_or_else(|e| e.into_inner()).as_mut() {
                    t.probe_world(w);
                }
            }));
        let mut link =
            engine::live_link::LiveLink::new(&l, common.seed, config, scale, &mut outputs)
                .with_probe(probe);
        let r = remote::serve(&mut link, &session, &keys, timeout, pacing);
        let ended = link.end_stage();
        drop(link);
        truth = shared.lock().unwrap_or_else(|e| e.into_inner()).take();
        ended.and(r)
    } else {
        let mut probe = |c: &CoSim| {
            if let Some((t, _)) = truth.as_mut() {
                t.probe(c);
            }
        };
        let mut world =
            EngineWorld::new(&l, common.seed, config, &mut outputs).with_probe(&mut probe);
        if let Some(t) = teacher.as_mut() {
            world = world.with_agent(t);
        }
        remote::serve(&mut world, &session, &keys, timeout, pacing)
    };
    // the recording is finished whatever happened to the controller
    let finished = outputs.finish();
    let _ = session.close().wait();
    let r = served?;
    finished?;
    let truth_json = truth.map(|(t, bound)| {
        json!({
            "max_cell_force_n": t.max_cell_force_n(),
            "max_link_force_n": t.max_link_force_n(),
            "object": t.object(),
            "object_displacement_m": t.displacement_m(),
            "damage_ok": t.max_cell_force_n() <= bound && t.max_link_force_n() <= bound,
        })
    });
    let json = json!({
        "scenario": args.file.display().to_string(),
        "robot": robot,
        "served": r,
        "truth": truth_json,
        "teacher": teacher.as_ref().map(|t| t.truth()),
    });
    let human = format!(
        "{}: served {} commands in {} stages to the controller ({} outputs, {} garbage, {} refused{})\n",
        args.file.display(),
        r.commands,
        r.starts,
        r.outputs,
        r.garbage,
        r.refused,
        if args.realtime {
            format!("; paced: {} ticks late, {} overruns", r.late, r.overruns)
        } else {
            String::new()
        }
    );
    Ok(Output { json, human })
}
