//! `hexskin localize`: touches on the `sara` arm, localized intrinsically (joint torques + base and
//! wrist F/T → momentum observer → line of action, 000 eq. 1–11) and by a skin on the same arm.
//!
//! `hexskin localize [--touches N | --touches-file FILE.json] [--moving] [--contacts 1|2] [--json]
//! [--trajectories DIR]`. Random touches land anywhere on the arm (force 0.3–30 N log-uniform,
//! within 30° of the inward normal, 0.5 s each); a touches file is a JSON list of
//! `{"link", "p", "f", "t0", "duration_s"}` (base frame, `p` projected onto the link's surface,
//! equal `t0` = simultaneous). Both methods see the same touches. `--json` prints
//! `{touches, methods: {skin: M, intrinsic: M}}` (see `estimator::intrinsic::experiment::MethodReport`).
//! `--trajectories DIR` writes the intrinsic contact estimates as touch trajectory files
//! (docs/ARCHITECTURE.md, "Files a user writes"), `DIR/touch_000.json`, ….
//!
//! `--zenoh` (the bus flags of `hexskin run`) publishes, and `--record FILE.mcap` records, the
//! contact estimates of both methods (`hexskin/sara/estimator/contacts`, MCAP channel
//! `/estimator/contacts`, one [`ContactEstimates`] per method and instant, `method` = `intrinsic`
//! or `skin`) and the arm's ground truth (`…/world/state`, `/world/state` + `/tf`, 50 Hz). The
//! 8 kHz intrinsic stream and the 250 Hz skin stream are decimated to `--publish-rate` (default
//! 100 Hz) while a method sees a contact, plus one message whenever the set of touched links
//! changes (an empty list: the contact is gone). Times are simulated.

use std::path::{Path, PathBuf};

use body::builtin::sara::{FtSensorFrames, sara};
use body::skin::default_skin;
use estimator::intrinsic::SensorLayout;
use estimator::intrinsic::experiment::{
    ExperimentConfig, MethodReport, Motion, RandomTouches, Report, StepView, Touch, random_touches,
    run_experiment_observed,
};
use serde_json::json;

use crate::{CliError, Common, Output, progress};
use adapters::outputs::Outputs;
use engine::observe::{
    ContactEstimate, ContactEstimates, ContactState, Observation, ObservationSink, Pose, WorldState,
};
use files::config;

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Number of random touches (default 100 when no file is given).
    #[arg(long, conflicts_with = "touches_file")]
    pub touches: Option<usize>,
    /// Press virtual buttons F1–F4 and a slider on the arm instead (000 Fig. 4), driven by the
    /// intrinsic estimates; the report gains `buttons` (press accuracy, slider level error).
    #[arg(long, conflicts_with_all = ["touches", "touches_file", "moving", "contacts"])]
    pub buttons: bool,
    /// A JSON list of touches {link, p, f, t0, duration_s} instead of random ones.
    #[arg(long)]
    pub touches_file: Option<PathBuf>,
    /// Move every joint along a sine while touching (else the arm stands still).
    #[arg(long)]
    pub moving: bool,
    /// Random touches: 1 contact at a time, or 2 at once (one on the structure, one beyond the wrist).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub contacts: u8,
    /// The joints with a torque sensor: `sara` (000's 16 measurements: base and wrist F/T and
    /// four joint torques; the default), `all-joints` (one in every joint: 19), or a list of
    /// joints by number from 1 or by name (`2,4,6`).
    #[arg(long, value_name = "LAYOUT")]
    pub sensors: Option<String>,
    /// How far the estimator's model and the sensors stray from the simulated arm: `none` (the
    /// exact model), `typical` (the default: a calibrated arm, ±5 % masses, 5 mm centres of
    /// mass, drift, noise at 000's 0.1 N resolution) or `poor` (three times that); drawn from
    /// --seed.
    #[arg(long, value_name = "PROFILE")]
    pub model_error: Option<String>,
    /// Follow sensor drift while nothing is detected, with this time constant (s; 0: the
    /// start-up tare only; default 2).
    #[arg(long, value_name = "S")]
    pub drift_tracking_s: Option<f64>,
    /// Read the joints without a torque sensor from their motor currents: the motor's torque,
    /// with the friction in the motor and gear that no link-side sensor sees.
    #[arg(long)]
    pub motor_currents: bool,
    /// A TOML file with an `[intrinsic]` table: `sensors`, `model_error`, `drift_tracking_s`,
    /// `motor_currents` (the flags above win over it).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Untouched time after the touches (s): the false alarms of a robot at rest.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub idle_s: f64,
    /// Write the intrinsic contact estimates as touch trajectory files into this directory.
    #[arg(long)]
    pub trajectories: Option<PathBuf>,
    /// Record the contact estimates of both methods and the arm's ground truth to an MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Contact estimates per second and method on the bus and in the recording (plus one at
    /// every change of the touched links).
    #[arg(long, value_name = "HZ", default_value_t = 100.0)]
    pub publish_rate: f64,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

/// `[intrinsic]` of a `--config` file.
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct IntrinsicSection {
    sensors: Option<String>,
    model_error: Option<String>,
    drift_tracking_s: Option<f64>,
    motor_currents: Option<bool>,
}

#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct ConfigFile {
    #[serde(default)]
    intrinsic: IntrinsicSection,
}

/// The intrinsic settings of the run: the flag, else the `--config` file's `[intrinsic]`, else
/// the default; a bad value in the file names its line.
struct Intrinsic {
    sensors: String,
    model_error: String,
    drift_tracking_s: f64,
    motor_currents: bool,
}

fn intrinsic_settings(args: &Args) -> Result<Intrinsic, CliError> {
    let (file, text, origin) = match &args.config {
        Some(p) => {
            let text = config::read_text(p)?;
            let origin = p.display().to_string();
            (
                config::parse_toml::<ConfigFile>(&text, &origin)?,
                text,
                origin,
            )
        }
        None => Default::default(),
    };
    let from_file = |field: &str, e: String| match &args.config {
        Some(_) => files::field_error(&text, &origin, &format!("intrinsic.{field}"), &e),
        None => CliError::input(format!("--{}: {e}", field.replace('_', "-"))),
    };
    let f = &file.intrinsic;
    let sensors = args.sensors.clone().or(f.sensors.clone());
    let model_error = args.model_error.clone().or(f.model_error.clone());
    let drift = args.drift_tracking_s.or(f.drift_tracking_s);
    let robot = sara().map_err(|e| CliError::runtime(e.to_string()))?;
    let s = Intrinsic {
        sensors: sensors.unwrap_or_else(|| "sara".into()),
        model_error: model_error.unwrap_or_else(|| "typical".into()),
        drift_tracking_s: drift.unwrap_or(2.0),
        motor_currents: args.motor_currents || f.motor_currents.unwrap_or(false),
    };
    // a flag's bad value is the flag's error; one from the file names the file's line
    let blame = |field: &str, flag_given: bool, e: String| {
        if flag_given {
            CliError::input(format!("--{}: {e}", field.replace('_', "-")))
        } else {
            from_file(field, e)
        }
    };
    SensorLayout::new(&robot, &FtSensorFrames::sara())
        .and_then(|l| l.with_joint_sensors(&s.sensors))
        .map_err(|e| blame("sensors", args.sensors.is_some(), e.to_string()))?;
    estimator::intrinsic::ModelError::profile(&s.model_error)
        .map_err(|e| blame("model_error", args.model_error.is_some(), e.to_string()))?;
    if !(s.drift_tracking_s.is_finite() && s.drift_tracking_s >= 0.0) {
        return Err(blame(
            "drift_tracking_s",
            args.drift_tracking_s.is_some(),
            format!("seconds >= 0, got {}", s.drift_tracking_s),
        ));
    }
    Ok(s)
}

fn load_touches(path: &Path, robot: &body::Robot) -> Result<Vec<Touch>, CliError> {
    let touches: Vec<Touch> = config::load_json(path)?;
    for (i, t) in touches.iter().enumerate() {
        if robot.link_index(&t.link).is_none() {
            return Err(CliError::input(format!(
                "{}: touch [{i}]: link `{}` does not exist on robot `{}`",
                path.display(),
                t.link,
                robot.name
            )));
        }
    }
    if touches.is_empty() {
        return Err(CliError::input(format!(
            "{}: the list of touches is empty",
            path.display()
        )));
    }
    Ok(touches)
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    let mut outputs = Outputs::open(args.record.as_deref(), &args.bus, "sara")?;
    check_rate(args.publish_rate)?;
    if outputs.is_empty() {
        return run_with_sink(args, common, None);
    }
    let out = run_with_sink(args, common, Some(&mut outputs))?;
    outputs.finish()?;
    Ok(out)
}

fn check_rate(hz: f64) -> Result<(), CliError> {
    if !(hz.is_finite() && hz > 0.0 && hz <= 8000.0) {
        return Err(CliError::input(format!(
            "--publish-rate: must be in (0, 8000] Hz, got {hz}"
        )));
    }
    Ok(())
}

/// [`run`] with the observations going to `sink` (the bus, the recorder, a test's vector; the
/// sink is not finished here). With a sink the JSON report gains
/// `published: {contacts_intrinsic, contacts_skin, world}`, the messages handed to it.
pub fn run_with_sink(
    args: &Args,
    common: &Common,
    sink: Option<&mut dyn ObservationSink>,
) -> Result<Output, CliError> {
    check_rate(args.publish_rate)?;
    if let Some(n) = args.touches {
        crate::cmd::at_most("touches", n, 100_000)?;
    }
    let robot = sara().map_err(|e| CliError::runtime(e.to_string()))?;
    let frames = FtSensorFrames::sara();
    let settings = intrinsic_settings(args)?;
    if !(args.idle_s.is_finite() && (0.0..=3600.0).contains(&args.idle_s)) {
        return Err(CliError::input(format!(
            "--idle-s: seconds in [0, 3600], got {}",
            args.idle_s
        )));
    }
    let skin = default_skin(&robot).map_err(|e| CliError::runtime(e.to_string()))?;
    let motion = if args.moving {
        Motion::sara_sines()
    } else {
        Motion::sara_rest()
    };
    let presses = if args.buttons {
        Some(crate::cmd::localize_buttons::presses(&robot, common.seed)?)
    } else {
        None
    };
    let touches = match (&args.touches_file, &presses) {
        (_, Some(p)) => p.iter().map(|(_, t)| t.clone()).collect(),
        (Some(path), None) => load_touches(path, &robot)?,
        (None, None) => {
            let n = args.touches.unwrap_or(100);
            if n == 0 {
                return Err(CliError::input("--touches must be at least 1"));
            }
            let plan = RandomTouches::new(n, args.contacts as usize);
            random_touches(&robot, &frames, &motion, &plan, common.seed)
                .map_err(|e| CliError::input(e.to_string()))?
        }
    };
    let d = settings.drift_tracking_s;
    let intrinsic = estimator::intrinsic::IntrinsicConfig {
        drift_tracking_s: (d > 0.0).then_some(d),
        ..Default::default()
    };
    let cfg = ExperimentConfig {
        intrinsic,
        record_trajectories: args.trajectories.is_some(),
        joint_sensors: settings.sensors.clone(),
        model_error: settings.model_error.clone(),
        motor_currents: settings.motor_currents,
        idle_s: args.idle_s,
        ..ExperimentConfig::default()
    };
    let bar = progress::bar(100, "localize", common.json);
    let origin = args
        .touches_file
        .as_ref()
        .map(|p| format!("{}: ", p.display()))
        .unwrap_or_default();
    let mut publisher = sink.map(|s| Decimator::new(&robot, s, args.publish_rate));
    // the panel at 1 kHz (every 8th sensor step)
    let mut panel = match &presses {
        Some(_) => Some(crate::cmd::localize_buttons::Driver::new(
            crate::cmd::localize_buttons::panel()?,
            8,
        )),
        None => None,
    };
    let result = run_experiment_observed(
        &robot,
        &frames,
        &skin,
        &touches,
        &motion,
        &cfg,
        common.seed,
        &mut |d, n| bar.set_position((100 * d / n.max(1)) as u64),
        &mut |v| {
            if let Some(p) = publisher.as_mut() {
                p.step(v)
            }
            if let Some(d) = panel.as_mut() {
                d.step(v)
            }
        },
    )
    .map_err(|e| CliError::input(format!("{origin}{e}")))?;
    bar.finish_and_clear();
    let published = publisher.map(Decimator::finish).transpose()?;
    if let Some(dir) = &args.trajectories {
        std::fs::create_dir_all(dir).map_err(|e| {
            CliError::runtime(format!("{}: cannot create directory: {e}", dir.display()))
        })?;
        for (i, t) in result.trajectories.iter().enumerate() {
            let path = dir.join(format!("touch_{i:03}.json"));
            let text =
                serde_json::to_vec_pretty(t).map_err(|e| CliError::runtime(e.to_string()))?;
            config::write_atomic(&path, &text)?;
        }
    }
    let mut json =
        serde_json::to_value(&result.report).map_err(|e| CliError::runtime(e.to_string()))?;
    let mut human_text = human(&result.report, args, result.trajectories.len());
    if let (Some(p), Some(d)) = (&presses, &panel) {
        let b = crate::cmd::localize_buttons::score(p, &d.events);
        human_text.push_str(&format!(
            "\nbuttons: {} of {} presses on the right button ({} on another, {} missed); \
             slider level errors {:?}; {} of {} presses where no button is pressed one\n",
            b.correct,
            b.button_presses,
            b.wrong_button,
            b.missed,
            b.slider_level_errors
                .iter()
                .map(|e| e.map(|x| (x * 1000.0).round() / 1000.0))
                .collect::<Vec<_>>(),
            b.false_presses,
            b.presses_where_no_button_is
        ));
        json["buttons"] = serde_json::to_value(&b).map_err(|e| CliError::runtime(e.to_string()))?;
    }
    if let Some(published) = published {
        json["published"] = json!({
            "contacts_intrinsic": published.contacts[0],
            "contacts_skin": published.contacts[1],
            "world": published.world,
        });
    }
    Ok(Output {
        json,
        human: human_text,
    })
}

/// Messages handed to the sink.
#[derive(Debug, Clone, Copy, Default)]
struct Published {
    /// Contact estimate messages: intrinsic, skin.
    contacts: [u64; 2],
    world: u64,
}

/// Simulated time between two world states (50 Hz, the recorder's default).
const WORLD_PERIOD_NS: u64 = 20_000_000;
const METHODS: [&str; 2] = ["intrinsic", "skin"];

/// Thins the experiment's steps into observations: per method, a [`ContactEstimates`] at most
/// every `period_ns` while contacts are seen, and one whenever the touched links change; a
/// [`WorldState`] every [`WORLD_PERIOD_NS`]. The first sink error stops the publishing and is
/// reported by [`Decimator::finish`].
struct Decimator<'a> {
    robot: &'a body::Robot,
    sink: &'a mut dyn ObservationSink,
    period_ns: u64,
    /// Per method: time of the last message and the links it named.
    last: [(Option<u64>, Vec<String>); 2],
    last_world: Option<u64>,
    joint_names: Vec<String>,
    link_names: Vec<String>,
    published: Published,
    error: Option<CliError>,
}

impl<'a> Decimator<'a> {
    fn new(robot: &'a body::Robot, sink: &'a mut dyn ObservationSink, rate_hz: f64) -> Self {
        Self {
            robot,
            sink,
            period_ns: (1e9 / rate_hz).round() as u64,
            last: [(None, Vec::new()), (None, Vec::new())],
            last_world: None,
            joint_names: robot.dof_names().iter().map(|s| s.to_string()).collect(),
            link_names: robot.links.iter().map(|l| l.name.clone()).collect(),
            published: Published::default(),
            error: None,
        }
    }

    fn emit(&mut self, o: Observation) {
        if self.error.is_none()
            && let Err(e) = self.sink.observe(&o)
        {
            self.error = Some(e);
        }
    }

    fn contacts(&mut self, method: usize, t_ns: u64, contacts: Vec<ContactEstimate>) {
        let mut links: Vec<String> = contacts.iter().map(|c| c.link.clone()).collect();
        links.sort();
        let (last_t, last_links) = &self.last[method];
        let changed = &links != last_links;
        let due = !links.is_empty() && last_t.is_none_or(|l| t_ns >= l + self.period_ns);
        if !(changed || due) {
            return;
        }
        self.last[method] = (Some(t_ns), links);
        self.published.contacts[method] += 1;
        self.emit(Observation::Contacts(ContactEstimates {
            t_ns,
            method: METHODS[method].into(),
            contacts,
        }));
    }

    fn step(&mut self, v: &StepView<'_>) {
        if self.error.is_some() {
            return;
        }
        let t_ns = (v.t_s * 1e9).round() as u64;
        let v3 = |x: &nalgebra::Vector3<f64>| [x.x, x.y, x.z];
        let intrinsic = v
            .intrinsic
            .iter()
            .map(|e| ContactEstimate {
                link: e.link.clone(),
                point_m: v3(&e.point_m),
                force_n: v3(&e.force_n),
            })
            .collect();
        self.contacts(0, t_ns, intrinsic);
        if let Some(skin) = v.skin {
            let skin = skin
                .iter()
                .map(|e| ContactEstimate {
                    link: e.link.clone(),
                    point_m: v3(&e.point_m),
                    force_n: v3(&e.force_n),
                })
                .collect();
            self.contacts(1, t_ns, skin);
        }
        if self.last_world.is_none_or(|l| t_ns >= l + WORLD_PERIOD_NS) {
            self.last_world = Some(t_ns);
            self.published.world += 1;
            let poses = self.robot.link_poses(v.q_rad);
            let world = WorldState {
                t_ns,
                robot: self.robot.name.clone(),
                joint_names: self.joint_names.clone(),
                q_rad: v.q_rad.to_vec(),
                qd_rad_s: v.qd_rad_s.to_vec(),
                link_names: self.link_names.clone(),
                link_poses: poses.iter().map(Pose::from_isometry).collect(),
                cell_poses: Vec::new(),
                cell_force_n: Vec::new(),
                cell_proximity_m: Vec::new(),
                objects: Vec::new(),
                contacts: v
                    .contacts
                    .iter()
                    .map(|c| ContactState {
                        link: self.link_names[c.link].clone(),
                        point_m: v3(&c.point_m),
                        force_n: v3(&c.force_n),
                    })
                    .collect(),
            };
            self.emit(Observation::World(world));
        }
    }

    fn finish(self) -> Result<Published, CliError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.published),
        }
    }
}

fn mm(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x:.1}"))
}

fn pct(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{:.0} %", 100.0 * x))
}

fn human(r: &Report, args: &Args, trajectories: usize) -> String {
    let mut s = format!(
        "{} touches on sara ({}), skin vs intrinsic sense of touch (sensors {}: {} measurements; model error {})\n\n",
        r.touches,
        if args.moving { "moving" } else { "at rest" },
        r.sensors,
        r.measurements,
        r.model_error
    );
    s += "method     detected  misplaced  loc p50/p95 mm  force p50/p95 N  latency ms  false/min\n";
    for (name, m) in [
        ("skin", &r.methods.skin),
        ("intrinsic", &r.methods.intrinsic),
    ] {
        s += &format!(
            "{name:<10} {:>8}  {:>9}  {:>6} / {:<6}  {:>6} / {:<6}  {:>6}  {:>9}\n",
            pct(m.detection_rate),
            pct(m.false_localization_rate),
            mm(m.loc_err_mm.p50),
            mm(m.loc_err_mm.p95),
            mm(m.force_err_n.p50),
            mm(m.force_err_n.p95),
            mm(m.latency_ms),
            mm(m.false_alarms_per_min)
        );
    }
    s += "\nby force    skin: detected, loc p95 mm | intrinsic: detected, loc p95 mm\n";
    let bins = |m: &MethodReport| m.by_force.clone();
    for (a, b) in bins(&r.methods.skin)
        .iter()
        .zip(bins(&r.methods.intrinsic).iter())
    {
        let range = match a.hi_n {
            Some(h) => format!("{}–{} N", a.lo_n, h),
            None => format!("> {} N", a.lo_n),
        };
        s += &format!(
            "{range:<11} ({:>3})  {:>6}, {:>6} | {:>6}, {:>6}\n",
            a.touches,
            pct(a.detection_rate),
            mm(a.loc_err_mm.p95),
            pct(b.detection_rate),
            mm(b.loc_err_mm.p95)
        );
    }
    if args.trajectories.is_some() {
        s += &format!("\n{trajectories} touch trajectories written\n");
    }
    s
}
