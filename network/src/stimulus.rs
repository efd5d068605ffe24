//! Sensor input for a network run without a world: a trait the runtimes sample, and scripted
//! presses (a finger approaching, pressing and leaving) for event-mode experiments. The `world`
//! crate's physics provides the real thing in a co-simulation.

use cells::Stimulus;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::topology::{Peer, Topology};

/// Where a runtime gets each cell's physical input at a sampling instant.
pub trait StimulusSource {
    fn stimulus(&mut self, cell: u32, now_ns: u64) -> Stimulus;

    /// The same source, if it can be read from several threads at once (it keeps no state
    /// between calls): then the sim may run the skin's patches in parallel.
    fn shared(&self) -> Option<&dyn SharedStimulus> {
        None
    }

    /// What another process needs to give the same stimuli ([`crate::sim::shard`]): a
    /// description to rebuild the source from, or [`StimulusSpec::PerStep`] for a source only
    /// this process can evaluate. `None`: the run cannot be split over processes.
    fn describe(&self) -> Option<StimulusSpec> {
        None
    }
}

/// A stimulus source as it crosses to a shard.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum StimulusSpec {
    /// [`AtRest`].
    AtRest,
    /// [`ScriptedPresses`] with these parameters (the shard rebuilds it from its own topology).
    Presses(PressPlan),
    /// A function of the cell alone until the next `run_until` (the co-simulation's world
    /// step, sample-and-hold): the shard asks the coordinator for the cells it needs.
    PerStep,
}

/// The parameters [`ScriptedPresses::new`] draws its presses from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PressPlan {
    pub seed: u64,
    pub rate_per_s: f64,
    pub duration_s: f64,
    pub force_n: f64,
    pub from_ns: u64,
    pub to_ns: u64,
}

/// A stimulus source that is a pure function of cell and time, readable from any thread.
pub trait SharedStimulus: Sync {
    fn stimulus_at(&self, cell: u32, now_ns: u64) -> Stimulus;
}

/// Every cell at rest, nothing touching.
pub struct AtRest;

impl SharedStimulus for AtRest {
    fn stimulus_at(&self, _cell: u32, _now_ns: u64) -> Stimulus {
        Stimulus::at_rest()
    }
}

impl StimulusSource for AtRest {
    fn stimulus(&mut self, cell: u32, now_ns: u64) -> Stimulus {
        self.stimulus_at(cell, now_ns)
    }
    fn shared(&self) -> Option<&dyn SharedStimulus> {
        Some(self)
    }
    fn describe(&self) -> Option<StimulusSpec> {
        Some(StimulusSpec::AtRest)
    }
}

/// One scripted press: a finger approaches a cell over 200 ms, presses for `duration`, and leaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Press {
    pub cell: u32,
    pub start_ns: u64,
    pub duration_ns: u64,
    pub force_n: f64,
}

const APPROACH_NS: u64 = 200_000_000;

/// Seeded random presses over a topology; neighbours of the pressed cell feel half the force.
pub struct ScriptedPresses {
    by_cell: Vec<Vec<(Press, f64)>>,
    plan: PressPlan,
}

impl ScriptedPresses {
    /// `rate_per_s` presses per second between `from_ns` and `to_ns`.
    pub fn new(
        topo: &Topology,
        seed: u64,
        rate_per_s: f64,
        duration_s: f64,
        force_n: f64,
        from_ns: u64,
        to_ns: u64,
    ) -> Self {
        let plan = PressPlan {
            seed,
            rate_per_s,
            duration_s,
            force_n,
            from_ns,
            to_ns,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x7077);
        let n = topo.cell_count() as u32;
        let mut by_cell = vec![Vec::new(); n as usize];
        if n == 0 || rate_per_s <= 0.0 {
            return Self { by_cell, plan };
        }
        let mut t = from_ns as f64;
        loop {
            let gap: f64 = -(1.0 - rng.random::<f64>()).ln() / rate_per_s * 1e9;
            t += gap;
            if t >= to_ns as f64 {
                break;
            }
            let cell = rng.random_range(0..n);
            let dur = (duration_s * (0.5 + rng.random::<f64>()) * 1e9) as u64;
            let press = Press {
                cell,
                start_ns: t as u64,
                duration_ns: dur,
                force_n: force_n * (0.5 + rng.random::<f64>()),
            };
            by_cell[cell as usize].push((press, 1.0));
            for peer in &topo.peers[cell as usize] {
                if let Peer::Cell { cell: c, .. } = *peer {
                    by_cell[c as usize].push((press, 0.5));
                }
            }
        }
        Self { by_cell, plan }
    }

    /// The same presses over `topo`, from their parameters.
    pub fn from_plan(topo: &Topology, p: &PressPlan) -> Self {
        Self::new(
            topo,
            p.seed,
            p.rate_per_s,
            p.duration_s,
            p.force_n,
            p.from_ns,
            p.to_ns,
        )
    }

    pub fn presses(&self) -> usize {
        self.by_cell
            .iter()
            .flatten()
            .filter(|(_, w)| *w == 1.0)
            .count()
    }
}

impl StimulusSource for ScriptedPresses {
    fn stimulus(&mut self, cell: u32, now_ns: u64) -> Stimulus {
        self.stimulus_at(cell, now_ns)
    }
    fn shared(&self) -> Option<&dyn SharedStimulus> {
        Some(self)
    }
    fn describe(&self) -> Option<StimulusSpec> {
        Some(StimulusSpec::Presses(self.plan))
    }
}

impl SharedStimulus for ScriptedPresses {
    fn stimulus_at(&self, cell: u32, now_ns: u64) -> Stimulus {
        let mut s = Stimulus::at_rest();
        let mut nearest: Option<f64> = None;
        for (p, w) in self
            .by_cell
            .get(cell as usize)
            .map(|v| v.as_slice())
            .unwrap_or(&[])
        {
            let end = p.start_ns + p.duration_ns;
            if now_ns + APPROACH_NS < p.start_ns || now_ns > end + APPROACH_NS {
                continue;
            }
            let d = if now_ns < p.start_ns {
                (p.start_ns - now_ns) as f64 / APPROACH_NS as f64 * 0.1
            } else if now_ns <= end {
                for f in &mut s.force_n {
                    *f += p.force_n * w / 3.0;
                }
                0.0
            } else {
                (now_ns - end) as f64 / APPROACH_NS as f64 * 0.1
            };
            let d = d + if *w < 1.0 { 0.01 } else { 0.0 };
            nearest = Some(nearest.map_or(d, |x: f64| x.min(d)));
        }
        s.proximity_signal = cells::sensors::proximity_normalized(nearest);
        s
    }
}
