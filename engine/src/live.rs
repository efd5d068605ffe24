//! The co-simulation's world beside the live runtime (`hexskin run FILE --runtime actors`): the
//! world steps on its own thread at the run's scaled wall clock, and after every step publishes
//! each cell's stimulus; the cell tasks of `network::actors` sample the latest set.
//!
//! What differs from the discrete-event co-simulation ([`crate::cosim`]): there a cell that
//! samples at t ∈ (tₖ₋₁, tₖ] sees the world as stepped to tₖ, because the world steps first and
//! the network catches up. Live, nothing runs ahead of the clock, so a cell sees the world of the
//! last step finished before its sampling instant: one step older, plus however late the world
//! thread is (counted: `late_steps`, `max_late_s`). The live run is not reproducible; its figures
//! are what the wall clock allowed.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::{Duration, Instant};

use cells::Stimulus;
use network::stimulus::SharedStimulus;
use serde::Serialize;
use world::physics::{StimulusCache, World};

use crate::cosim::to_cell_stimulus;

/// Every cell's stimulus as of the last world step.
pub struct WorldFeed {
    current: RwLock<Arc<Vec<Stimulus>>>,
}

impl WorldFeed {
    /// All cells at rest until the first step.
    pub fn new(cells: usize) -> Self {
        Self {
            current: RwLock::new(Arc::new(vec![Stimulus::at_rest(); cells])),
        }
    }

    fn publish(&self, v: Vec<Stimulus>) {
        let mut g = self.current.write().unwrap_or_else(|e| e.into_inner());
        *g = Arc::new(v);
    }
}

impl SharedStimulus for WorldFeed {
    fn stimulus_at(&self, cell: u32, _now_ns: u64) -> Stimulus {
        let g = self.current.read().unwrap_or_else(|e| e.into_inner());
        g.get(cell as usize)
            .copied()
            .unwrap_or_else(Stimulus::at_rest)
    }
}

/// What the world thread did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct WorldPace {
    pub steps: u64,
    /// Steps begun after the wall clock had passed their instant.
    pub late_steps: u64,
    pub max_late_s: f64,
    pub sim_time_s: f64,
}

/// What drives the world's joints, and what sees it after every step.
pub struct Drive {
    /// Joint velocity commands (rad/s), read before every step; zero when `None`.
    pub velocity: Option<Arc<Mutex<Vec<f64>>>>,
    /// Called after every step, on the world thread (a robot's encoders, a report's truth).
    pub after_step: Box<dyn FnMut(&World) + Send>,
    /// A base pose to put the robot in before the next step (an operator laying it down or
    /// standing it up), taken when applied.
    pub base_pose: Option<Arc<Mutex<Option<nalgebra::Isometry3<f64>>>>>,
}

impl Default for Drive {
    fn default() -> Self {
        Self {
            velocity: None,
            after_step: Box::new(|_| {}),
            base_pose: None,
        }
    }
}

/// Step `world` from `start` on, step k at `start + k·dt/scale`, with `drive`'s joint
/// velocities, publishing into `feed`, until `stop` is set. Returns the world and its pace.
pub fn step_world(
    mut world: World,
    feed: &WorldFeed,
    (start, time_scale): (Instant, f64),
    stop: &AtomicBool,
    drive: &mut Drive,
) -> Result<(World, WorldPace), String> {
    let dt = world.config().step_s;
    let mut cmd = vec![0.0; world.robot().dof()];
    let mut cache = StimulusCache::new();
    let mut pace = WorldPace::default();
    let n = world.cell_poses().len();
    while !stop.load(Ordering::Relaxed) {
        let due = start + Duration::from_secs_f64(pace.steps as f64 * dt / time_scale);
        let now = Instant::now();
        match due.checked_duration_since(now) {
            Some(wait) => std::thread::sleep(wait.min(Duration::from_millis(50))),
            None => {
                if now.duration_since(due) > Duration::from_secs_f64(dt / time_scale) {
                    pace.late_steps += 1;
                    pace.max_late_s = pace.max_late_s.max(now.duration_since(due).as_secs_f64());
                }
            }
        }
        if Instant::now() < due {
            continue;
        }
        if let Some(p) = &drive.base_pose
            && let Some(pose) = p.lock().unwrap_or_else(|e| e.into_inner()).take()
        {
            world.set_base_pose(pose);
        }
        if let Some(v) = &drive.velocity {
            let v = v.lock().unwrap_or_else(|e| e.into_inner());
            if v.len() == cmd.len() {
                cmd.copy_from_slice(&v);
            }
        }
        world.step(dt, &cmd).map_err(|e| e.to_string())?;
        cache.invalidate();
        world.prepare_stimulus_cache(&mut cache);
        let v = (0..n)
            .map(|c| to_cell_stimulus(&world.cached_stimulus_shared(&cache, c)))
            .collect();
        feed.publish(v);
        (drive.after_step)(&world);
        pace.steps += 1;
    }
    pace.sim_time_s = world.time_s();
    Ok((world, pace))
}

/// A handle to [`step_world`] on its own thread.
pub struct WorldThread {
    stop: Arc<AtomicBool>,
    handle: std::thread::JoinHandle<Result<(World, WorldPace), String>>,
}

impl WorldThread {
    pub fn spawn(world: World, feed: Arc<WorldFeed>, start: Instant, time_scale: f64) -> Self {
        Self::spawn_driven(world, feed, (start, time_scale), Drive::default())
    }

    /// [`Self::spawn`] with joint commands and a hook after every step.
    pub fn spawn_driven(
        world: World,
        feed: Arc<WorldFeed>,
        clock: (Instant, f64),
        mut drive: Drive,
    ) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let s = stop.clone();
        let handle = std::thread::spawn(move || step_world(world, &feed, clock, &s, &mut drive));
        Self { stop, handle }
    }

    /// Stop stepping and take the world back.
    pub fn finish(self) -> Result<(World, WorldPace), String> {
        self.stop.store(true, Ordering::Relaxed);
        self.handle
            .join()
            .map_err(|_| "the world thread panicked".to_string())?
    }
}
