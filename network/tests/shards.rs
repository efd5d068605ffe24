//! A skin split into shards gives the run of one process: the same report, events and windows.
//! The shards here run in this process behind an in-memory [`ShardLink`]; the zenoh transport
//! between processes is tested in `tests/tests/shards.rs`.

use network::config::*;
use network::sim::shard::{
    self, ShardFinal, ShardLink, ShardLost, ShardSide, ShardStimuli, WindowDone, WindowMsg,
};
use network::stimulus::{AtRest, SharedStimulus};
use network::{Sim, Topology};

fn skin(mode: cells::Mode) -> NetworkConfig {
    NetworkConfig {
        patches: vec![
            PatchConfig::rect("a", 6, 7),
            PatchConfig::rect("b", 3, 4),
            PatchConfig::rect("c", 8, 5),
            PatchConfig::rect("d", 2, 2),
            PatchConfig::rect("e", 5, 6),
        ],
        joins: vec![],
        interfaces: InterfacesConfig {
            ports: vec![],
            auto: Some(10),
        },
        link: LinkConfig::default(),
        stream: StreamConfig {
            mode,
            duration_s: 0.05,
            ..StreamConfig::default()
        },
        faults: vec![],
        load: LoadConfig::default(),
    }
}

/// The shards in this process, each window run when collected.
struct InMemory {
    sides: Vec<Option<ShardSide>>,
    sent: Vec<(usize, WindowMsg)>,
    topo: Topology,
    stimuli: ShardStimuli,
    /// Die (answer nothing) at this shard's window number.
    dies: Option<(usize, u64)>,
}

impl ShardLink for InMemory {
    fn send(&mut self, msgs: Vec<(usize, WindowMsg)>) -> Result<(), ShardLost> {
        self.sent = msgs;
        Ok(())
    }

    fn collect(
        &mut self,
        shards: &[usize],
        src: &dyn SharedStimulus,
    ) -> Result<Vec<WindowDone>, ShardLost> {
        let mut out = Vec::new();
        for ((k, w), &asked) in std::mem::take(&mut self.sent).into_iter().zip(shards) {
            assert_eq!(k, asked);
            if self.dies == Some((k, w.seq)) {
                return Err(ShardLost {
                    shard: k,
                    why: "gone".into(),
                });
            }
            let side = self.sides[k].as_mut().unwrap();
            side.check(&w).unwrap();
            let stim = self.stimuli.source(w.stimulus, &self.topo, src);
            let done = side.run(w, stim);
            out.push(done);
        }
        Ok(out)
    }

    fn finish(&mut self) -> Result<Vec<ShardFinal>, ShardLost> {
        FINISHED.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(self
            .sides
            .iter_mut()
            .map(|s| s.take().unwrap().finish())
            .collect())
    }
}

/// Sharded runs that reached their end through the link (so a comparison is not one process
/// against itself).
static FINISHED: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

fn booted(c: &NetworkConfig, seed: u64) -> Sim {
    let topo = Topology::from_config(c, seed).unwrap();
    let mut sim = Sim::new(topo, c, seed);
    sim.boot();
    sim
}

/// Report JSON, events served and windows run, in `n` shards (0: one process, no shards).
fn run(c: &NetworkConfig, seed: u64, n: usize, dies: Option<(usize, u64)>) -> (String, u64, u64) {
    let topo = Topology::from_config(c, seed).unwrap();
    let mut sim = Sim::new(topo.clone(), c, seed);
    if n > 0 {
        let shares = shard::shares(&sim, n).unwrap();
        let sides = (0..n)
            .map(|k| Some(ShardSide::new(booted(c, seed), &shares, k).unwrap()))
            .collect();
        let link = InMemory {
            sides,
            sent: Vec::new(),
            topo,
            stimuli: ShardStimuli::default(),
            dies,
        };
        sim.attach_shards(shares, Box::new(link)).unwrap();
    }
    let before = FINISHED.load(std::sync::atomic::Ordering::Relaxed);
    let r = network::report::run_sim(&mut sim, c, seed);
    if n > 0 {
        assert!(FINISHED.load(std::sync::atomic::Ordering::Relaxed) > before);
    }
    let json = serde_json::to_string(&r).unwrap();
    (json, sim.events_processed(), sim.windows())
}

#[test]
fn periodic_in_shards_is_the_run_of_one_process() {
    let c = skin(cells::Mode::Periodic);
    let one = run(&c, 3, 0, None);
    let r: serde_json::Value = serde_json::from_str(&one.0).unwrap();
    assert!(r["delivered"].as_u64() > Some(1000), "{r}");
    for n in [1, 2, 3, 5] {
        assert_eq!(run(&c, 3, n, None), one, "{n} shards");
    }
}

#[test]
fn presses_in_event_mode_in_shards_are_the_run_of_one_process() {
    let mut c = skin(cells::Mode::Events);
    c.load.presses_per_s = 400.0;
    c.load.press_duration_s = 0.01;
    let one = run(&c, 5, 0, None);
    assert_eq!(run(&c, 5, 3, None), one);
    assert_ne!(run(&c, 6, 3, None).0, one.0, "a different seed differs");
}

#[test]
fn a_lost_shard_stops_the_run_and_says_which() {
    let c = skin(cells::Mode::Periodic);
    let topo = Topology::from_config(&c, 1).unwrap();
    let mut sim = Sim::new(topo.clone(), &c, 1);
    let shares = shard::shares(&sim, 3).unwrap();
    let sides = (0..3)
        .map(|k| Some(ShardSide::new(booted(&c, 1), &shares, k).unwrap()))
        .collect();
    let link = InMemory {
        sides,
        sent: Vec::new(),
        topo,
        stimuli: ShardStimuli::default(),
        dies: Some((1, 40)),
    };
    sim.attach_shards(shares, Box::new(link)).unwrap();
    sim.boot();
    sim.run_until(20_000_000, &mut AtRest);
    let lost = sim.shard_lost().expect("shard 2 was lost");
    assert_eq!(lost.shard, 1);
    let now = sim.now_ns();
    sim.run_until(40_000_000, &mut AtRest);
    assert_eq!(sim.now_ns(), now, "nothing runs after a lost shard");
    assert!(!sim.shard_patches(1).is_empty());
    assert!(sim.finish_shards().is_err());
}

#[test]
fn more_shards_than_parts_or_faults_are_refused() {
    let mut c = skin(cells::Mode::Periodic);
    let sim = booted(&c, 1);
    assert!(shard::shares(&sim, 6).unwrap_err().contains("5 part(s)"));
    assert!(shard::shares(&sim, 0).is_err());
    c.faults.push(FaultConfig {
        at_s: 0.02,
        cut_links: vec![],
        kill_cells: vec![],
        fail_links: Some(0.05),
        kill_fraction: None,
        power_on_after_s: None,
    });
    let sim = booted(&c, 1);
    let shares = shard::shares(&sim, 2).unwrap();
    assert!(ShardSide::new(booted(&c, 1), &shares, 0).is_err());
}
