//! Whole simulated teaching sessions (003 §3.2–4): every teacher teaches a walk and then a kick
//! with one interpreter, correcting wrong guesses; the report gives the examples/touches ratio
//! over time (003 Fig. 12), the final motion error, k-NN against ridge regression across data sets
//! (003 Table 1, 004 Table I), the subset rule's saving, and the MDS layout of the learned
//! mappings (003 Fig. 16).

use body::humanoid::Humanoid;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::teach::{
    Example, InterpreterConfig, Level, Motion, Ridge, Session, TeachError, Teacher,
    TouchInterpreter, mds,
    ridge::{RIDGE_ALPHA, rmsd_deg},
    targets,
};

/// Sampling step of the final motion error.
pub const ERROR_STEP_S: f64 = 0.02;

/// What to simulate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationConfig {
    pub seed: u64,
    /// Teachers per abstraction level (each with its own variant).
    pub teachers_per_level: usize,
    /// Touch budget for each motion.
    pub max_touches_per_motion: usize,
    /// A keyframe is done when its RMS joint error is below this (degrees).
    pub goal_deg: f64,
}

impl Default for SimulationConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            teachers_per_level: 2,
            max_touches_per_motion: 400,
            goal_deg: 1.0,
        }
    }
}

/// One motion taught by one teacher.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MotionReport {
    pub name: String,
    pub touches: usize,
    pub examples: usize,
    /// RMS joint error to the target over the whole motion, degrees.
    pub final_error: f64,
}

/// One teacher's session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeacherReport {
    pub name: String,
    pub level: String,
    pub touches: usize,
    pub examples: usize,
    /// examples/touches after every touch (walk first, then kick).
    pub ratio_curve: Vec<f64>,
    /// The larger final error (degrees) of the two motions.
    pub final_error: f64,
    pub motions: Vec<MotionReport>,
}

/// One row of the k-NN vs ridge table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRow {
    pub train: String,
    pub test: String,
    pub knn_rmsd: f64,
    pub ridge_rmsd: f64,
}

/// A teacher's mapping in the MDS plane.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MdsPoint {
    pub name: String,
    pub x: f64,
    pub y: f64,
}

/// The subset rule's work ratio for one teacher's example set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubsetSpeedup {
    pub name: String,
    pub examples: usize,
    /// Distinct sets of pushed sensors among the examples.
    pub pushed_sets: usize,
    pub speedup: f64,
}

/// Distance evaluations without / with the subset rule, every example a query against `examples`.
fn work_ratio(
    examples: &[Example],
    n_sensors: usize,
    dof: usize,
) -> Result<f64, crate::teach::TeachError> {
    let with_rule = TouchInterpreter::with_examples(
        n_sensors,
        dof,
        InterpreterConfig::default(),
        examples.to_vec(),
    )?;
    let without = with_rule.with_config(InterpreterConfig {
        subset_rule: false,
        ..InterpreterConfig::default()
    });
    let (mut work_with, mut work_without) = (0usize, 0usize);
    for e in examples {
        work_with += with_rule.infer(&e.touch, &e.context)?.evaluated;
        work_without += without.infer(&e.touch, &e.context)?.evaluated;
    }
    Ok(if work_with == 0 {
        1.0
    } else {
        work_without as f64 / work_with as f64
    })
}

/// The simulation report (the `hexskin teach --simulate --json` object).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationReport {
    pub teachers: Vec<TeacherReport>,
    pub knn_vs_ridge: Vec<TableRow>,
    /// Distance evaluations without the subset rule / with it, over all teachers' examples as
    /// both the example set and the queries (a work ratio; wall time is in `benches/teach.rs`).
    pub subset_speedup: f64,
    /// The same ratio per teacher on its own examples (one user's mapping, as in 003 §2.2).
    pub subset_speedup_by_teacher: Vec<SubsetSpeedup>,
    pub mds: Vec<MdsPoint>,
    /// Teacher names in matrix order and the mapping distances −log|corr| between them.
    pub mapping_distances: Vec<Vec<f64>>,
}

/// The result of teaching one motion.
#[derive(Debug, Clone)]
pub struct Taught {
    pub session: Session,
    pub ratio_curve: Vec<f64>,
    pub report: MotionReport,
}

fn rms_deg(a: &[f64], b: &[f64]) -> f64 {
    (a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>() / a.len().max(1) as f64)
        .sqrt()
        .to_degrees()
}

/// Teach `target` (named `name`) in `session` with `teacher`: repeatedly touch at the target
/// keyframe with the largest error until every keyframe is within `goal_deg` or `budget` touches
/// are spent. Touch and correction counts continue those already in the session.
pub fn teach_motion(
    mut session: Session,
    teacher: &mut Teacher,
    name: &str,
    target: &Motion,
    budget: usize,
    goal_deg: f64,
) -> Result<Taught, TeachError> {
    let (touches0, examples0) = (session.touches(), session.corrections());
    session.set_label(name);
    let times: Vec<f64> = target.keyframes().iter().map(|k| k.time_s).collect();
    // The robot starts from the straight posture held at the target's key times.
    session.set_motion(Motion::hold(&vec![0.0; target.dof()], &times)?)?;
    let mut curve = Vec::new();
    let mut stuck = vec![false; times.len()];
    while session.touches() - touches0 < budget {
        let worst = times
            .iter()
            .enumerate()
            .filter(|(k, _)| !stuck[*k])
            .map(|(k, &t)| {
                (
                    k,
                    t,
                    rms_deg(&target.posture_at(t), &session.motion().posture_at(t)),
                )
            })
            .max_by(|a, b| a.2.total_cmp(&b.2));
        let Some((k, t, err)) = worst else { break };
        if err <= goal_deg {
            break;
        }
        let context = session.context_at(t)?;
        let error: Vec<f64> = target
            .posture_at(t)
            .iter()
            .zip(&context.joints_rad)
            .map(|(a, b)| a - b)
            .collect();
        let Some(intention) = teacher.intend(session.humanoid(), &context.joints_rad, &error)?
        else {
            stuck[k] = true;
            continue;
        };
        let guess = session.touch(t, intention.touch)?;
        if !teacher.accepts(&guess.modification_rad, &intention.modification_rad) {
            let corrected = context
                .joints_rad
                .iter()
                .zip(&intention.modification_rad)
                .map(|(q, m)| q + m)
                .collect();
            session.correct(corrected)?;
        }
        curve.push(session.corrections() as f64 / session.touches() as f64);
    }
    let final_error = session.motion().rms_error_deg(target, ERROR_STEP_S)?;
    let report = MotionReport {
        name: name.into(),
        touches: session.touches() - touches0,
        examples: session.corrections() - examples0,
        final_error,
    };
    Ok(Taught {
        session,
        ratio_curve: curve,
        report,
    })
}

/// Run every teacher on the walk and then the kick, and analyse what they taught.
pub fn simulate(config: &SimulationConfig) -> Result<SimulationReport, TeachError> {
    if config.teachers_per_level == 0 || config.max_touches_per_motion == 0 {
        return Err(TeachError::Value(
            "simulation needs at least one teacher per level and one touch".into(),
        ));
    }
    if !(config.goal_deg > 0.0 && config.goal_deg.is_finite()) {
        return Err(TeachError::Value(format!(
            "goal {} deg must be positive",
            config.goal_deg
        )));
    }
    let h = Humanoid::vision4g()?;
    let names = h.robot.dof_names();
    let motions = [
        ("walk", targets::walk(&names)?),
        ("kick", targets::kick(&names)?),
    ];
    let (n_sensors, dof) = (h.sensors.len(), h.robot.dof());
    let mut seeds = ChaCha8Rng::seed_from_u64(config.seed);
    let mut reports = Vec::new();
    let mut learned: Vec<TouchInterpreter> = Vec::new();
    for level in Level::ALL {
        for v in 0..config.teachers_per_level {
            let name = format!("{}-{}", level.name(), v + 1);
            let mut teacher = Teacher::new(&name, level, &h, seeds.random())?;
            let interp = TouchInterpreter::new(n_sensors, dof, InterpreterConfig::default());
            let mut session = Session::new(h.clone(), motions[0].1.clone(), interp, motions[0].0)?;
            let mut curve = Vec::new();
            let mut per_motion = Vec::new();
            for (mname, target) in &motions {
                let taught = teach_motion(
                    session,
                    &mut teacher,
                    mname,
                    target,
                    config.max_touches_per_motion,
                    config.goal_deg,
                )?;
                curve.extend(taught.ratio_curve);
                per_motion.push(taught.report);
                session = taught.session;
            }
            reports.push(TeacherReport {
                name,
                level: level.name().into(),
                touches: session.touches(),
                examples: session.corrections(),
                ratio_curve: curve,
                final_error: per_motion.iter().map(|m| m.final_error).fold(0.0, f64::max),
                motions: per_motion,
            });
            learned.push(session.into_interpreter());
        }
    }

    // k-NN vs ridge across data sets, per teacher (003 Table 1).
    let mut table = Vec::new();
    for (r, interp) in reports.iter().zip(&learned) {
        for (train, _) in &motions {
            let train_set: Vec<Example> = interp
                .examples()
                .iter()
                .filter(|e| e.label == *train)
                .cloned()
                .collect();
            if train_set.is_empty() {
                continue;
            }
            let knn = TouchInterpreter::with_examples(
                n_sensors,
                dof,
                InterpreterConfig::default(),
                train_set.clone(),
            )?;
            let ridge = Ridge::fit(&train_set, RIDGE_ALPHA)?;
            for (test, _) in &motions {
                let test_set: Vec<Example> = interp
                    .examples()
                    .iter()
                    .filter(|e| e.label == *test)
                    .cloned()
                    .collect();
                if test_set.is_empty() {
                    continue;
                }
                let mut k_pred = Vec::new();
                let mut r_pred = Vec::new();
                for e in &test_set {
                    k_pred.push(knn.infer(&e.touch, &e.context)?.modification_rad);
                    r_pred.push(ridge.predict(&e.touch, &e.context)?);
                }
                table.push(TableRow {
                    train: format!("{}/{}", r.name, train),
                    test: format!("{}/{}", r.name, test),
                    knn_rmsd: rmsd_deg(&k_pred, &test_set),
                    ridge_rmsd: rmsd_deg(&r_pred, &test_set),
                });
            }
        }
    }

    // Subset rule: work with and without it, on the pooled examples.
    let pooled: Vec<Example> = learned
        .iter()
        .flat_map(|i| i.examples().iter().cloned())
        .collect();
    let subset_speedup = work_ratio(&pooled, n_sensors, dof)?;
    let subset_speedup_by_teacher = reports
        .iter()
        .zip(&learned)
        .map(|(r, i)| {
            let sets: std::collections::BTreeSet<Vec<usize>> =
                i.examples().iter().map(|e| e.touch.pushed()).collect();
            Ok(SubsetSpeedup {
                name: r.name.clone(),
                examples: i.examples().len(),
                pushed_sets: sets.len(),
                speedup: work_ratio(i.examples(), n_sensors, dof)?,
            })
        })
        .collect::<Result<Vec<_>, crate::teach::TeachError>>()?;

    // Mapping distances and MDS (003 Fig. 16): every teacher's mapping on the pooled inputs.
    let outputs: Vec<Vec<Vec<f64>>> = learned
        .iter()
        .map(|i| {
            pooled
                .iter()
                .map(|e| i.infer(&e.touch, &e.context).map(|x| x.modification_rad))
                .collect()
        })
        .collect::<Result<_, _>>()?;
    let dist = mds::mapping_distances(&outputs);
    let coords = mds::classical_mds(&dist, 2)?;
    let mds_points = reports
        .iter()
        .zip(&coords)
        .map(|(r, c)| MdsPoint {
            name: r.name.clone(),
            x: c[0],
            y: c[1],
        })
        .collect();
    let mapping_distances = (0..dist.nrows())
        .map(|a| dist.row(a).iter().copied().collect())
        .collect();
    Ok(SimulationReport {
        teachers: reports,
        knn_vs_ridge: table,
        subset_speedup,
        subset_speedup_by_teacher,
        mds: mds_points,
        mapping_distances,
    })
}
