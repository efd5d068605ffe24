//! `hexskin recognize`: read symbols written on the robot surface (000, issue 7).
//!
//! `hexskin recognize FILE.json… [--charset digits|letters|all] [--json]` prints, per file,
//! `{file, label, confidence, top3, symbols}` (with several files, one JSON object per line, in
//! order). `--evaluate N` scores the committed networks on a held-out synthetic test of rotated
//! touch trajectories on curved parts (N symbols per class) and `--distortion N` compares Isomap
//! with a plane projection.

use std::path::{Path, PathBuf};

use estimator::recognize::eval::{TestConfig, distortion_study, score, test_set};
use estimator::recognize::{Charset, Recognizer};
use estimator::touch::{NoBuiltinLinks, TouchFile};
use serde_json::{Value, json};

use crate::{CliError, Common, Output};
use files::config;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CharsetArg {
    Digits,
    Letters,
    All,
}

impl From<CharsetArg> for Charset {
    fn from(c: CharsetArg) -> Self {
        match c {
            CharsetArg::Digits => Charset::Digits,
            CharsetArg::Letters => Charset::Letters,
            CharsetArg::All => Charset::All,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelArg {
    Gcnn,
    Cnn,
}

#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Touch trajectory files (docs/ARCHITECTURE.md, "Files a user writes").
    pub files: Vec<PathBuf>,
    /// Which answers are allowed.
    #[arg(long, value_enum, default_value = "all")]
    pub charset: CharsetArg,
    /// Use these weights instead of the built-in ones.
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// The built-in network to use.
    #[arg(long, value_enum, default_value = "gcnn")]
    pub model: ModelArg,
    /// With --evaluate: the baseline's weights instead of the built-in plain CNN.
    #[arg(long)]
    pub baseline_weights: Option<PathBuf>,
    /// Score both built-in networks on a held-out rotated touch test, N symbols per class.
    #[arg(long)]
    pub evaluate: Option<usize>,
    /// Compare Isomap with plane projection on N noise-free symbols per part.
    #[arg(long)]
    pub distortion: Option<usize>,
    /// Write random symbols on the `sara` arm and read them end to end through the intrinsic
    /// sense of touch (joint torques + F/T → momentum observer → localization → touch
    /// trajectory → recognition); prints truth and reading per symbol.
    #[arg(long)]
    pub demo: bool,
    /// With --demo: how many symbols to write.
    #[arg(long, default_value_t = 6)]
    pub symbols: usize,
    /// With --demo: key poses (e.g. `scenarios/configs/keypose_digits.toml`); digits only are
    /// written, and after each one the arm moves to the key pose named by the digit it read.
    #[arg(long)]
    pub keyposes: Option<PathBuf>,
    /// With --demo: record the recognized symbols (`/touch/symbols`) to an MCAP file.
    #[arg(long)]
    pub record: Option<PathBuf>,
    #[command(flatten)]
    pub bus: adapters::bus::BusArgs,
}

fn recognizer(args: &Args) -> Result<Recognizer, CliError> {
    match &args.weights {
        Some(p) => {
            let bytes = std::fs::read(p).map_err(|e| {
                CliError::input(format!("{}: cannot read weights: {e}", p.display()))
            })?;
            Recognizer::from_safetensors(&bytes)
                .map_err(|e| CliError::input(format!("{}: {e}", p.display())))
        }
        None => match args.model {
            ModelArg::Gcnn => Recognizer::builtin(),
            ModelArg::Cnn => Recognizer::builtin_plain(),
        }
        .map_err(|e| CliError::runtime(format!("built-in weights: {e}"))),
    }
}

/// Read a touch file; a JSON error names file, line and column, and says when a number is NaN or
/// infinite (which JSON cannot hold).
pub fn load_touch(path: &Path) -> Result<TouchFile, CliError> {
    let text = config::read_text(path)?;
    let origin = path.display().to_string();
    let file: TouchFile = serde_json::from_str(&text).map_err(|e| {
        let (line, col) = (e.line(), e.column());
        let at = text.lines().nth(line.saturating_sub(1)).map(|l| l.chars().skip(col.saturating_sub(1)).collect::<String>());
        let at = at.unwrap_or_default();
        let bad = ["NaN", "nan", "-NaN", "Infinity", "-Infinity", "inf", "-inf"].iter().find(|t| at.starts_with(*t));
        match bad {
            Some(t) => CliError::input(format!("{origin}:{line}:{col}: `{t}` is not a number (coordinates and forces must be finite)")),
            None if e.is_syntax() || e.is_eof() => CliError::input(format!("{origin}:{line}:{col}: not valid JSON: {e}")),
            None => CliError::input(format!("{origin}:{line}:{col}: {e}")),
        }
    })?;
    file.validate()
        .map_err(|e| CliError::input(format!("{origin}: {e}")))?;
    Ok(file)
}

pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
    crate::cmd::at_most("symbols", args.symbols, 10_000)?;
    crate::cmd::at_most("evaluate", args.evaluate.unwrap_or(0), 10_000)?;
    crate::cmd::at_most("distortion", args.distortion.unwrap_or(0), 10_000)?;
    if args.demo {
        return demo::run(args, common);
    }
    if args.evaluate.is_some() || args.distortion.is_some() {
        return evaluate(args, common);
    }
    if args.files.is_empty() {
        return Err(CliError::input(
            "no touch trajectory file given (or use --evaluate N / --distortion N)",
        ));
    }
    let rec = recognizer(args)?;
    let charset: Charset = args.charset.into();
    let mut objects = Vec::new();
    let mut human = String::new();
    for path in &args.files {
        let file = load_touch(path)?;
        let found = rec
            .recognize(&file, &NoBuiltinLinks, charset)
            .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        let Some(first) = found.first() else {
            return Err(CliError::input(format!(
                "{}: no symbol found",
                path.display()
            )));
        };
        human.push_str(&format!(
            "{}: {} ({:.0} %; then {})\n",
            path.display(),
            first.label,
            100.0 * first.confidence,
            first
                .top3
                .iter()
                .skip(1)
                .map(|c| format!("{} {:.0} %", c.label, 100.0 * c.confidence))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        objects.push(json!({
            "file": path.display().to_string(),
            "label": first.label,
            "confidence": first.confidence,
            "top3": first.top3,
            "symbols": found.len(),
        }));
    }
    let json = if objects.len() == 1 {
        objects.remove(0)
    } else {
        Value::Array(objects)
    };
    Ok(Output { json, human })
}

fn evaluate(args: &Args, common: &Common) -> Result<Output, CliError> {
    let mut out = json!({});
    let mut human = String::new();
    if let Some(n) = args.evaluate {
        let gcnn = recognizer(&Args {
            model: ModelArg::Gcnn,
            ..args.clone()
        })?;
        let cnn = match &args.baseline_weights {
            Some(p) => recognizer(&Args {
                weights: Some(p.clone()),
                ..args.clone()
            })?,
            None => Recognizer::builtin_plain()
                .map_err(|e| CliError::runtime(format!("built-in weights: {e}")))?,
        };
        let cfg = TestConfig {
            per_class: n,
            seed: common.seed,
            ..TestConfig::default()
        };
        let mut results = Vec::new();
        for cs in [Charset::Digits, Charset::Letters] {
            // the images depend only on the pipeline, which both networks share
            let set = test_set(&cfg, cs, &gcnn);
            for (name, rec) in [("gcnn", &gcnn), ("cnn", &cnn)] {
                let sc = score(rec, &set, cs);
                human.push_str(&format!(
                    "{name} {:?}: {:.1} % of {} (cylinder {:.1} %, sphere {:.1} %, refused {})\n",
                    cs,
                    100.0 * sc.accuracy,
                    sc.samples,
                    100.0 * sc.accuracy_cylinder,
                    100.0 * sc.accuracy_sphere,
                    sc.refused
                ));
                human.push_str(&confusion_text(&sc.labels, &sc.confusion));
                results.push(json!({ "model": name, "score": sc }));
            }
        }
        out["evaluation"] = json!(results);
    }
    if let Some(n) = args.distortion {
        let rows = distortion_study(n, common.seed, 0.05, 0.04);
        for r in &rows {
            human.push_str(&format!(
                "{} {}: stroke length error {:.2} %, angle error {:.2}°, scale {:.3} ({} symbols)\n",
                r.part,
                r.method,
                100.0 * r.stroke_length_error,
                r.angle_error_deg,
                r.scale,
                r.symbols
            ));
        }
        out["distortion"] = json!(rows);
    }
    Ok(Output { json: out, human })
}

fn confusion_text(labels: &[String], m: &[Vec<u32>]) -> String {
    let mut s = String::from("  true\\pred");
    for l in labels {
        s.push_str(&format!("{l:>5}"));
    }
    s.push('\n');
    for (l, row) in labels.iter().zip(m) {
        s.push_str(&format!("  {l:>9}"));
        for v in row {
            s.push_str(&format!("{v:>5}"));
        }
        s.push('\n');
    }
    s
}

/// `--demo`: symbols written on the simulated `sara` arm, sensed intrinsically and read.
pub mod demo {
    use std::collections::BTreeMap;
    use std::path::Path;

    use body::Robot;
    use body::builtin::sara::{FtSensorFrames, HOME_Q_RAD, sara};
    use body::dynamics::PointForce;
    use body::robot::Shape;
    use control::trajectory::{KeyPoses, MoveSpec, TrajectoryEvent, TrajectoryGenerator};
    use estimator::intrinsic::{
        ContactEstimate, ContactRegion, IntrinsicConfig, IntrinsicSensors, IntrinsicTouch,
        SensorConfig, SensorLayout,
    };
    use estimator::recognize::synth::{Part, TouchNoise, Variation, design, touch_trajectory};
    use estimator::recognize::{Charset, font};
    use estimator::touch::{NoBuiltinLinks, SurfaceMesh, TouchFile, TouchSample};
    use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use serde::{Deserialize, Serialize};
    use serde_json::json;

    use super::Args;

    use crate::{CliError, Common, Output};
    use engine::observe::{LabelScore, Observation, ObservationSink, RecognizedSymbol};
    use files::config;

    /// The links written on: the three middle capsules of the arm (radius 65, 65 and 55 mm).
    pub const LINKS: [&str; 3] = ["sara/link3", "sara/link4", "sara/link5"];
    /// The intrinsic sensors are tared over this window while nothing touches the arm.
    const TARE_S: [f64; 2] = [0.1, 0.3];
    /// Writing starts after the tare.
    const FIRST_SYMBOL_S: f64 = 0.4;
    /// Quiet time after a symbol (longer than the recognizer's 0.8 s end-of-symbol pause).
    const PAUSE_S: f64 = 1.0;
    /// The touch file keeps one sample per this many seconds (as the contact tracker does).
    const SAMPLE_PERIOD_S: f64 = 0.001;
    /// A move to a key pose gives up after this long.
    const MOVE_TIMEOUT_S: f64 = 15.0;

    /// The key-pose file: joint-space targets named by the digit that sends the arm there.
    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct KeyPoseFile {
        /// Peak joint speed of a move (rad/s).
        pub omega_max_rad_s: f64,
        /// A move has arrived when every joint is this close (rad).
        pub accuracy_rad: f64,
        /// Pose per label (`"0"` … `"8"`), one value per joint of `sara` (rad).
        pub poses: BTreeMap<String, Vec<f64>>,
    }

    /// One written symbol and what was read.
    #[derive(Debug, Clone, PartialEq, Serialize)]
    pub struct DemoSymbol {
        pub truth: String,
        /// `None` when the pipeline refused the trajectory (`error` says why).
        pub read: Option<String>,
        pub confidence: f64,
        pub top3: Vec<LabelScore>,
        pub error: Option<String>,
        /// The link written on (the writer's truth).
        pub link: String,
        /// The link the robot's estimates named most often: the surface it read the symbol on.
        pub read_link: Option<String>,
        pub rotation_deg: f64,
        pub height_mm: f64,
        /// When writing started and the symbol was read (simulated time).
        pub t_start_s: f64,
        pub t_read_s: f64,
        /// Samples in the touch trajectory built from the intrinsic contact estimates, and how
        /// many of them carried a contact estimate.
        pub samples: usize,
        pub estimated: usize,
        /// Mean distance of the estimated contact points from the true ones (mm).
        pub loc_err_mm: Option<f64>,
        /// With key poses: the pose the arm moved to after reading, and whether it arrived.
        pub moved_to: Option<String>,
        pub arrived: Option<bool>,
    }

    fn rt(e: impl std::fmt::Display) -> CliError {
        CliError::runtime(e.to_string())
    }

    /// The simulated arm with its intrinsic sensors and estimator, stepped at the sensor rate.
    struct Sim {
        sensors: IntrinsicSensors,
        intrinsic: IntrinsicTouch,
        q: Vec<f64>,
        qd: Vec<f64>,
        qdd: Vec<f64>,
        k: u64,
        dt: f64,
    }

    impl Sim {
        fn t(&self) -> f64 {
            self.k as f64 * self.dt
        }

        fn step(&mut self, contacts: &[PointForce]) -> Result<Vec<ContactEstimate>, CliError> {
            let t = self.t();
            if (t - TARE_S[0]).abs() < 0.5 * self.dt {
                self.intrinsic.observer.begin_tare();
            }
            if (t - TARE_S[1]).abs() < 0.5 * self.dt {
                self.intrinsic.observer.end_tare();
            }
            let m = self
                .sensors
                .sample(t, &self.q, &self.qd, &self.qdd, contacts)
                .map_err(rt)?;
            let est = self.intrinsic.step(&m);
            self.k += 1;
            Ok(est)
        }

        /// Stand still (no contact) for `seconds`.
        fn rest(&mut self, seconds: f64) -> Result<(), CliError> {
            self.qd.iter_mut().for_each(|v| *v = 0.0);
            self.qdd.iter_mut().for_each(|v| *v = 0.0);
            let end = self.t() + seconds;
            while self.t() < end {
                self.step(&[])?;
            }
            Ok(())
        }

        /// Move to a key pose with the trajectory generator (joint velocities integrated at the
        /// sensor rate); true when the pose was reached.
        fn move_to(
            &mut self,
            traj: &mut TrajectoryGenerator,
            spec: MoveSpec,
        ) -> Result<bool, CliError> {
            traj.start(spec).map_err(rt)?;
            let end = self.t() + MOVE_TIMEOUT_S;
            let mut reached = false;
            while self.t() < end && !reached {
                let st = traj.step(&self.q).map_err(rt)?;
                reached = matches!(st.event, Some(TrajectoryEvent::Reached { .. }));
                for i in 0..self.q.len() {
                    let w = st.omega_rad_s[i];
                    self.qdd[i] = (w - self.qd[i]) / self.dt;
                    self.qd[i] = w;
                    self.q[i] += w * self.dt;
                }
                self.step(&[])?;
            }
            traj.cancel();
            Ok(reached)
        }
    }

    /// Where a flat symbol coordinate lands on a link: the link's capsule, its cylinder part
    /// unrolled (u around, v along the axis), turned to azimuth `azimuth` and centred on the
    /// capsule's middle. Returns the frame (link → geometry → azimuth) and the radius.
    fn writing_frame(
        robot: &Robot,
        li: usize,
        azimuth: f64,
    ) -> Result<(Isometry3<f64>, f64), CliError> {
        let g = robot.links[li]
            .collision
            .first()
            .ok_or_else(|| rt(format!("{} has no surface", robot.links[li].name)))?;
        let radius = match g.shape {
            Shape::Capsule { radius_m, .. } | Shape::Cylinder { radius_m, .. } => radius_m,
            _ => return Err(rt(format!("{} is not a cylinder", robot.links[li].name))),
        };
        let turn = Isometry3::from_parts(
            Translation3::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), azimuth),
        );
        Ok((g.origin * turn, radius))
    }

    /// The robot's own model of where it was written on: the surface of link `name` (its capsule
    /// in the robot's model) around the estimated contact points `points` (base frame), at joint
    /// positions `q` from the encoders. The writer's choice of where on the link is not used.
    fn surface_around(
        robot: &Robot,
        q: &[f64],
        name: &str,
        points: &[[f64; 3]],
    ) -> Result<SurfaceMesh, String> {
        let li = robot
            .link_index(name)
            .ok_or_else(|| format!("the estimates name `{name}`, which the model lacks"))?;
        let (frame, radius) = writing_frame(robot, li, 0.0).map_err(|e| e.msg)?;
        let to_geom = robot.link_poses(q)[li] * frame;
        let local: Vec<Point3<f64>> = points
            .iter()
            .map(|p| to_geom.inverse_transform_point(&Point3::from(*p)))
            .collect();
        if local.is_empty() {
            return Err("no contact was located on the structure".into());
        }
        // centred on the estimates' mean direction around the axis, so the unrolled strip
        // does not wrap
        let (sx, sy) = local
            .iter()
            .fold((0.0, 0.0), |(x, y), p| (x + p.x, y + p.y));
        let (frame, _) = writing_frame(robot, li, sy.atan2(sx)).map_err(|e| e.msg)?;
        let to_world = robot.link_poses(q)[li] * frame;
        let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
        for p in points {
            let l = to_world.inverse_transform_point(&Point3::from(*p));
            let flat = Vector2::new(radius * l.y.atan2(l.x), l.z);
            lo = lo.inf(&flat);
            hi = hi.sup(&flat);
        }
        let margin = Vector2::repeat(0.012);
        let mesh = Part::Cylinder { radius_m: radius }.mesh(lo - margin, hi + margin, 0.003);
        Ok(SurfaceMesh {
            vertices: mesh
                .vertices
                .iter()
                .map(|v| {
                    let p = to_world * Point3::from(*v);
                    [p.x, p.y, p.z]
                })
                .collect(),
            triangles: mesh.triangles,
        })
    }

    fn sink_observe(
        sink: &mut Option<&mut dyn ObservationSink>,
        o: &Observation,
    ) -> Result<(), CliError> {
        match sink {
            Some(s) => s.observe(o),
            None => Ok(()),
        }
    }

    pub fn run(args: &Args, common: &Common) -> Result<Output, CliError> {
        let mut outputs =
            adapters::outputs::Outputs::open(args.record.as_deref(), &args.bus, "sara")?;
        if outputs.is_empty() {
            return run_with_sink(args, common, None);
        }
        let out = run_with_sink(args, common, Some(&mut outputs))?;
        outputs.finish()?;
        Ok(out)
    }

    fn load_keyposes(path: &Path, dof: usize) -> Result<(KeyPoses, f64, f64), CliError> {
        let f: KeyPoseFile = config::load_toml(path)?;
        let poses = KeyPoses::new(dof, f.poses)
            .map_err(|e| CliError::input(format!("{}: {e}", path.display())))?;
        for (what, v) in [
            ("omega_max_rad_s", f.omega_max_rad_s),
            ("accuracy_rad", f.accuracy_rad),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CliError::input(format!(
                    "{}: {what} must be a positive number, not {v}",
                    path.display()
                )));
            }
        }
        Ok((poses, f.omega_max_rad_s, f.accuracy_rad))
    }

    /// [`run`] with the recognized symbols going to `sink`.
    pub fn run_with_sink(
        args: &Args,
        common: &Common,
        mut sink: Option<&mut dyn ObservationSink>,
    ) -> Result<Output, CliError> {
        let robot = sara().map_err(rt)?;
        let frames = FtSensorFrames::sara();
        let keyposes = match &args.keyposes {
            Some(p) => Some(load_keyposes(p, robot.dof())?),
            None => None,
        };
        let rec = super::recognizer(args)?;
        let charset: Charset = args.charset.into();
        // the classes to write: digits only with key poses, else those of --charset
        let classes: Vec<usize> = (0..font::CLASSES.len())
            .filter(|&c| {
                if keyposes.is_some() {
                    Charset::Digits.allows(c)
                } else {
                    charset.allows(c)
                }
            })
            .collect();
        let sensor_cfg = SensorConfig::default();
        // 000's 16 measurements, as `hexskin localize` has them by default
        let layout = SensorLayout::new(&robot, &frames)
            .and_then(|l| l.with_joint_sensors("sara"))
            .map_err(rt)?;
        let mut sim = Sim {
            intrinsic: IntrinsicTouch::with_layout(
                &layout,
                IntrinsicConfig::default(),
                sensor_cfg.rate_hz,
            )
            .map_err(rt)?,
            sensors: IntrinsicSensors::new(layout, sensor_cfg.clone(), common.seed).map_err(rt)?,
            q: HOME_Q_RAD.to_vec(),
            qd: vec![0.0; robot.dof()],
            qdd: vec![0.0; robot.dof()],
            k: 0,
            dt: sensor_cfg.dt_s(),
        };
        let mut traj = keyposes
            .as_ref()
            .map(|(p, _, _)| TrajectoryGenerator::new(p.clone()));
        let mut rng = ChaCha8Rng::seed_from_u64(common.seed ^ 0xde30_5a7a);
        // the touch of the writer: no sensor noise in the path itself (the noise is in the
        // intrinsic sensors), sampled at the sensor rate
        let noise = TouchNoise {
            rate_hz: sensor_cfg.rate_hz,
            localization_m: 0.0,
            bias_m: 0.0,
            force_n: 0.0,
            ..TouchNoise::default()
        };
        let var = Variation {
            height_m: (0.04, 0.06),
            ..Variation::default()
        };
        let thin = ((SAMPLE_PERIOD_S / sim.dt).round() as u64).max(1);
        sim.rest(FIRST_SYMBOL_S)?;
        let mut out = Vec::new();
        for _ in 0..args.symbols {
            let class = classes[rng.random_range(0..classes.len())];
            let link = LINKS[rng.random_range(0..LINKS.len())];
            let li = robot
                .link_index(link)
                .ok_or_else(|| rt(format!("sara has no {link}")))?;
            let azimuth = rng.random_range(0.0..std::f64::consts::TAU);
            let rotation = rng.random_range(0.0..std::f64::consts::TAU);
            let (frame, radius) = writing_frame(&robot, li, azimuth)?;
            let part = Part::Cylinder { radius_m: radius };
            let d = design(class, &var, &mut rng);
            let path = touch_trajectory(&d, part, rotation, &noise, &mut rng);
            // the writer's finger: the path on the link (it moves with the link), pushing along
            // the inward normal with the path's force
            let poses = robot.link_poses(&sim.q);
            let to_world = poses[li] * frame;
            let t_start = sim.t();
            let (mut samples, mut estimated, mut err_sum) = (Vec::new(), 0usize, 0.0);
            let mut named_links: BTreeMap<String, usize> = BTreeMap::new();
            let mut last_p = [0.0; 3];
            for (sample, q) in path.file.samples.iter().zip(&path.intended) {
                let (p, n) = part.map(*q);
                let mag = Vector3::from(sample.f).norm();
                let pw = to_world * p;
                let nw = to_world.rotation * n;
                let contact = PointForce {
                    link: li,
                    point_m: pw.coords,
                    force_n: -nw * mag,
                };
                let thinned = sim.k % thin == 0;
                let t = sim.t();
                let est = sim.step(if mag > 0.0 {
                    std::slice::from_ref(&contact)
                } else {
                    &[]
                })?;
                if !thinned {
                    continue;
                }
                // the intrinsic estimate on the structure becomes a touch sample; no estimate,
                // no force (the pen is up)
                match est.iter().find(|e| e.region == ContactRegion::Structure) {
                    Some(e) => {
                        *named_links.entry(e.link.clone()).or_default() += 1;
                        last_p = [e.point_m.x, e.point_m.y, e.point_m.z];
                        samples.push(TouchSample {
                            t,
                            p: last_p,
                            f: [e.force_n.x, e.force_n.y, e.force_n.z],
                        });
                        estimated += 1;
                        err_sum += (e.point_m - pw.coords).norm();
                    }
                    None => samples.push(TouchSample {
                        t,
                        p: last_p,
                        f: [0.0; 3],
                    }),
                }
            }
            // samples before the first estimate have no position yet: drop them
            let first = samples
                .iter()
                .position(|s| s.f != [0.0; 3])
                .unwrap_or(samples.len());
            samples.drain(..first);
            // the quiet pause ends the symbol; the robot knows its own link surface
            let end = sim.t() + PAUSE_S;
            while sim.t() < end {
                let t = sim.t();
                let thinned = sim.k % thin == 0;
                let est = sim.step(&[])?;
                if thinned && !samples.is_empty() && t < end - PAUSE_S + 0.05 {
                    let f = est
                        .iter()
                        .find(|e| e.region == ContactRegion::Structure)
                        .map_or([0.0; 3], |e| [e.force_n.x, e.force_n.y, e.force_n.z]);
                    samples.push(TouchSample { t, p: last_p, f });
                }
            }
            // the symbol's size, for the report (the writer's truth)
            let (mut lo, mut hi) = (Vector2::repeat(f64::MAX), Vector2::repeat(f64::MIN));
            for q in &path.intended {
                lo = lo.inf(q);
                hi = hi.sup(q);
            }
            // what the robot reads from: its estimates, on the link they name most often, whose
            // surface it knows from its own model; which set was written it does not know
            // unless --charset says so
            let read_link = named_links
                .iter()
                .max_by_key(|(_, n)| **n)
                .map(|(l, _)| l.clone());
            let read_charset = charset;
            let t_read = sim.t();
            let points: Vec<[f64; 3]> = samples
                .iter()
                .filter(|s| s.f != [0.0; 3])
                .map(|s| s.p)
                .collect();
            let result = match &read_link {
                None => Err("no contact was located on the structure".to_string()),
                Some(l) => surface_around(&robot, &sim.q, l, &points).map(|surface| {
                    let file = TouchFile {
                        frame: "base".into(),
                        samples,
                        surface: Some(surface),
                        link: Some(l.clone()),
                    };
                    let n = file.samples.len();
                    (rec.recognize(&file, &NoBuiltinLinks, read_charset), n)
                }),
            };
            let mut item = DemoSymbol {
                truth: font::CLASSES[class].to_string(),
                read: None,
                confidence: 0.0,
                top3: Vec::new(),
                error: None,
                link: link.to_string(),
                read_link: read_link.clone(),
                rotation_deg: rotation.to_degrees(),
                height_mm: 1e3 * (hi.y - lo.y).max(hi.x - lo.x),
                t_start_s: t_start,
                t_read_s: t_read,
                samples: result.as_ref().map_or(0, |(_, n)| *n),
                estimated,
                loc_err_mm: (estimated > 0).then(|| 1e3 * err_sum / estimated as f64),
                moved_to: None,
                arrived: None,
            };
            match result.map(|(r, _)| r.map_err(|e| e.to_string())) {
                Ok(Ok(found)) if !found.is_empty() => {
                    // a symbol split by a long pause: the longest part is the symbol
                    let r = &found[0];
                    item.read = Some(r.label.clone());
                    item.confidence = r.confidence as f64;
                    item.top3 = r
                        .top3
                        .iter()
                        .map(|c| LabelScore {
                            label: c.label.clone(),
                            confidence: c.confidence as f64,
                        })
                        .collect();
                    sink_observe(
                        &mut sink,
                        &Observation::Symbol(RecognizedSymbol {
                            t_ns: (t_read * 1e9).round() as u64,
                            label: r.label.clone(),
                            confidence: r.confidence as f64,
                            top3: item.top3.clone(),
                            charset: format!("{read_charset:?}").to_lowercase(),
                        }),
                    )?;
                }
                Ok(Ok(_)) => item.error = Some("no symbol found".into()),
                Ok(Err(e)) | Err(e) => item.error = Some(e),
            }
            if let (Some(g), Some((poses, omega, acc)), Some(label)) =
                (traj.as_mut(), keyposes.as_ref(), item.read.as_ref())
                && poses.poses.contains_key(label)
            {
                let reached = sim.move_to(g, MoveSpec::new(label, *omega, *acc))?;
                item.moved_to = Some(label.clone());
                item.arrived = Some(reached);
                sim.rest(0.3)?;
            }
            out.push(item);
        }
        let correct = out
            .iter()
            .filter(|s| s.read.as_deref() == Some(s.truth.as_str()))
            .count();
        let mut human = format!(
            "{} symbols written on sara, read through the intrinsic sense of touch: {correct} right\n",
            out.len()
        );
        for s in &out {
            human.push_str(&format!(
                "  {:<11} truth {}  read {}  ({:.0} %, rotated {:.0}°, {} mm, contact error {})",
                s.link,
                s.truth,
                s.read.as_deref().unwrap_or("-"),
                100.0 * s.confidence,
                s.rotation_deg,
                s.height_mm.round(),
                s.loc_err_mm
                    .map_or("-".to_string(), |e| format!("{e:.1} mm")),
            ));
            if s.read_link.as_deref() != Some(s.link.as_str()) {
                let on = s.read_link.as_deref().unwrap_or("no link");
                human.push_str(&format!("  [read on {on}]"));
            }
            if let Some(e) = &s.error {
                human.push_str(&format!("  [{e}]"));
            }
            if let Some(m) = &s.moved_to {
                human.push_str(&format!(
                    "  → key pose {m}{}",
                    if s.arrived == Some(true) {
                        ""
                    } else {
                        " (not reached)"
                    }
                ));
            }
            human.push('\n');
        }
        let final_q = sim.q.clone();
        Ok(Output {
            json: json!({
                "symbols": out,
                "correct": correct,
                "final_q_rad": final_q,
                "simulated_s": sim.t(),
            }),
            human,
        })
    }
}
