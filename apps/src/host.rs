//! The host's side of the skin as the robot sees it: decoded samples become readings corrected by
//! a learnt baseline and host-side tactile events ([`HostView`]); a [`Ticker`] numbers the ticks
//! of one stage over a [`RobotLink`]; [`wait_for_network`] waits for the skin to organize and
//! checks the calibration against what the host found.

use std::collections::BTreeMap;

use cells::events::{FORCE_THRESHOLDS, LevelTracker, Modality, PROXIMITY_THRESHOLDS};
use cells::sensors::force_normalized;
use control::grasp::LevelEvent;
use control::reaction::CellReading;
use files::CliError;
use robot::{
    OperatorRequest, RobotCommand, RobotInfo, RobotInput, RobotLink, RobotOutput, SkinCalibration,
    Stage, StateChange,
};

/// What the host has decoded so far: the latest normalized readings and the new tactile events,
/// by cell ID. Readings are corrected by a per-cell baseline (what the cell reads of the robot
/// itself with nothing around, learnt during the self-exploration), and the events are made
/// host-side from the corrected readings with the levels and hysteresis of 001 Table 3 — 001 §5.2:
/// "currently, this is still done on the computer".
#[derive(Debug, Default)]
pub struct HostView {
    pub readings: BTreeMap<u16, CellReading>,
    pub events: Vec<LevelEvent>,
    /// Latest force level per cell.
    pub force_level: BTreeMap<u16, u8>,
    /// Latest decoded samples (force per sensor, N), by ID.
    pub force_n: BTreeMap<u16, [f64; 3]>,
    /// Baseline (force ρ, proximity ρ) per cell, subtracted from the readings.
    pub baseline: BTreeMap<u16, (f64, f64)>,
    /// Smallest raw (force ρ, proximity ρ) seen per cell while `learning` (to learn a baseline).
    pub minimum: BTreeMap<u16, (f64, f64)>,
    /// Record `minimum`: only while the robot stands still in a key pose, not while it travels
    /// between poses (the travel's readings belong to other poses) nor during the patterns.
    pub learning: bool,
    /// Baselines per key pose (the cells see other parts of the robot differently in each), and
    /// the key pose they are taken from now (the nearest tile of the map).
    pub tile_baseline: BTreeMap<String, BTreeMap<u16, (f64, f64)>>,
    pub tile: Option<String>,
    /// Calibrated cells that never streamed when the network came up (left out, see
    /// [`wait_for_network`]).
    pub silent: Vec<u16>,
    /// Calibrated cells the host's map lacks (left out, see [`wait_for_network`]); also in
    /// `silent`.
    pub unreachable: Vec<u16>,
    trackers: BTreeMap<u16, (LevelTracker, LevelTracker)>,
}

impl HostView {
    /// A fresh view that corrects readings by the baselines `learnt` (from an exploration).
    pub fn with_baselines_of(learnt: HostView) -> Self {
        Self {
            baseline: learnt.baseline,
            tile_baseline: learnt.tile_baseline,
            ..Default::default()
        }
    }

    /// Take in one decoded sample of cell `id` (force per sensor, N; proximity ρ).
    pub fn sample(&mut self, id: u16, force_n: [f64; 3], proximity: f64) {
        // ρ_F of a cell: its largest sensor, normalized (001 §5.3 calibration points)
        let force_raw = force_n
            .iter()
            .map(|&f| force_normalized(f))
            .fold(0.0, f64::max);
        if self.learning {
            let m = self.minimum.entry(id).or_insert((force_raw, proximity));
            m.0 = m.0.min(force_raw);
            m.1 = m.1.min(proximity);
        }
        let (b_f, b_p) = self
            .tile
            .as_ref()
            .and_then(|t| self.tile_baseline.get(t))
            .and_then(|b| b.get(&id))
            .or_else(|| self.baseline.get(&id))
            .copied()
            .unwrap_or((0.0, 0.0));
        let force_rho = (force_raw - b_f).max(0.0);
        let proximity_rho = (proximity - b_p).max(0.0);
        self.readings.insert(
            id,
            CellReading {
                cell_id: id,
                force_rho,
                proximity_rho,
            },
        );
        self.force_n.insert(id, force_n);
        let (tf, tp) = self.trackers.entry(id).or_insert_with(|| {
            (
                LevelTracker::new(FORCE_THRESHOLDS),
                LevelTracker::new(PROXIMITY_THRESHOLDS),
            )
        });
        if let Some(level) = tf.update(force_rho) {
            self.force_level.insert(id, level);
            self.events.push(LevelEvent {
                cell_id: id,
                modality: Modality::Force,
                level,
            });
        }
        if let Some(level) = tp.update(proximity_rho) {
            self.events.push(LevelEvent {
                cell_id: id,
                modality: Modality::Proximity,
                level,
            });
        }
    }
}

/// The robot side's handle on a [`RobotLink`] for one stage: numbers the ticks, turns link
/// errors into CLI errors.
pub struct Ticker<'l> {
    pub link: &'l mut dyn RobotLink,
    pub info: RobotInfo,
    tick: u64,
    /// The robot's clock at the last input (s).
    t_s: f64,
}

impl<'l> Ticker<'l> {
    /// Start `stage` on `link`.
    pub fn start(link: &'l mut dyn RobotLink, stage: Stage) -> Result<Self, CliError> {
        let info = link.start(stage).map_err(link_error)?;
        Ok(Self {
            link,
            info,
            tick: 0,
            t_s: 0.0,
        })
    }

    pub fn dof(&self) -> usize {
        self.info.dof
    }

    /// The robot's clock at the last input (s).
    pub fn time_s(&self) -> f64 {
        self.t_s
    }

    /// The control period (s).
    pub fn period_s(&self) -> f64 {
        self.info.tick_ns as f64 * 1e-9
    }

    /// One tick with joint velocities `v`.
    pub fn velocity(&mut self, v: &[f64]) -> Result<RobotInput, CliError> {
        self.command(v, None)
    }

    /// One tick with joint velocities `v`, after asking the operator for `request`.
    pub fn command(
        &mut self,
        v: &[f64],
        request: Option<OperatorRequest>,
    ) -> Result<RobotInput, CliError> {
        // a stop asked for from outside ends the stage at this tick (what is open gets finished)
        files::interrupt::check(self.t_s)?;
        let mut cmd = RobotCommand::velocity(self.tick, v.to_vec());
        cmd.operator = request;
        let input = self.link.exchange(&cmd).map_err(link_error)?;
        self.tick += 1;
        self.t_s = input.time_s();
        Ok(input)
    }

    /// Tell the recording about the robot side.
    pub fn publish(&mut self, o: impl Into<RobotOutput>) -> Result<(), CliError> {
        self.link.publish(&o.into()).map_err(link_error)
    }
}

fn link_error(e: robot::LinkError) -> CliError {
    CliError::runtime(format!("robot link: {e}"))
}

impl HostView {
    /// Take in a tick's decoded samples (force and proximity).
    pub fn take(&mut self, input: &RobotInput) {
        for s in &input.skin.samples {
            if s.fresh & 0b11 != 0 {
                self.sample(s.cell_id, s.force_n, s.proximity);
            }
        }
    }
}

/// Tell the recording and the bus, at the start of a stage, what the robot knows besides its
/// sensors: the skin calibration it locates its cells by (source `calibration`, the file's TOML)
/// and, when it explored itself, its sensory-motor map (source `selforg`, state `map`, the map's
/// versioned JSON). The bus keeps both for late subscribers (`skin/calibration`, `selforg/map`).
pub fn publish_knowledge(
    t: &mut Ticker,
    cal: &SkinCalibration,
    map: Option<&selforg::SensoryMotorMap>,
) -> Result<(), CliError> {
    t.publish(StateChange {
        t_ns: 0,
        source: "calibration".into(),
        state: "skin".into(),
        detail: cal.to_toml(),
    })?;
    if let Some(m) = map {
        t.publish(StateChange {
            t_ns: 0,
            source: "selforg".into(),
            state: "map".into(),
            detail: m.to_json(),
        })?;
    }
    Ok(())
}

/// Tick at rest until the host's view is complete and every cell the calibration lists has sent
/// a sample (at most 5 s of the robot's clock). Once the host's neighbour map is complete the
/// calibration is checked against it ([`SkinCalibration::check_map`]): a cell of the map the
/// calibration lacks, or a map that lacks half the calibrated cells or more, is a one-line error
/// naming the calibration's line (the file is not this skin's). Degrade, don't die: calibrated
/// cells the map lacks (a dead patch, or one cut off from every interface: the host cannot tell
/// which) are named in [`HostView::unreachable`], and calibrated cells of the map that never
/// streamed in [`HostView::silent`] (which lists both), each with a warning; the robot goes on
/// with the others. No calibrated cell heard at all is an error.
pub fn wait_for_network(
    t: &mut Ticker,
    view: &mut HostView,
    cal: &SkinCalibration,
) -> Result<RobotInput, CliError> {
    let zero = vec![0.0; t.dof()];
    let mut known: Vec<u16> = Vec::new();
    let mut checked = false;
    let mut unreachable: Vec<u16> = Vec::new();
    loop {
        let input = t.velocity(&zero)?;
        view.take(&input);
        if let Some(topo) = &input.skin.topology {
            known = topo.cells.iter().map(|c| c.cell_id).collect();
        }
        if input.skin.host.organized && !checked && !known.is_empty() {
            unreachable = cal.check_map(&known).map_err(|e| CliError::input(e.0))?;
            if !unreachable.is_empty() {
                tracing::warn!(
                    target: "hexskin::skin",
                    "{} of {} calibrated cells are not in the host's map (a dead patch, or one \
                     without a path to an interface); going on without them: {unreachable:?}",
                    unreachable.len(),
                    cal.len()
                );
            }
            checked = true;
        }
        let silent: Vec<u16> = cal
            .cells()
            .iter()
            .map(|c| c.id)
            .filter(|id| !view.readings.contains_key(id) && !unreachable.contains(id))
            .collect();
        view.unreachable = unreachable.clone();
        if checked && silent.is_empty() {
            view.silent = unreachable;
            return Ok(input);
        }
        if input.time_s() > 5.0 {
            let heard = cal.len() - silent.len() - unreachable.len();
            if !checked || heard == 0 {
                return Err(CliError::runtime(format!(
                    "the skin network did not organize within 5 s: {heard} of {} cells streamed",
                    cal.len()
                )));
            }
            tracing::warn!(
                target: "hexskin::skin",
                "{} of {} calibrated cells never streamed within 5 s; going on without them: {silent:?}",
                silent.len(),
                cal.len()
            );
            let mut left_out = silent;
            left_out.extend(&unreachable);
            left_out.sort_unstable();
            view.silent = left_out;
            return Ok(input);
        }
    }
}
