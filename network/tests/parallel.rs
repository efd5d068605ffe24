//! The sim's patches on several threads give the same run as on one: the same report, byte for
//! byte, the same events and windows — with faults, power cycles and presses in the run.

use network::config::*;

/// Five patches of different sizes (so that the groups are uneven), two interfaces each.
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
            duration_s: 0.06,
            ..StreamConfig::default()
        },
        faults: vec![],
        load: LoadConfig::default(),
    }
}

/// Report JSON, events served and windows run with `threads` threads.
fn run(c: &NetworkConfig, seed: u64, threads: usize) -> (String, u64, u64) {
    let topo = network::Topology::from_config(c, seed).unwrap();
    let mut sim = network::Sim::new(topo, c, seed);
    sim.set_threads(threads);
    assert!(sim.part_count() >= 5, "one part per patch at least");
    let r = network::report::run_sim(&mut sim, c, seed);
    assert!(r.ids_unique && r.delivered > 0, "{r:?}");
    let json = serde_json::to_string(&r).unwrap();
    (json, sim.events_processed(), sim.windows())
}

#[test]
fn periodic_with_faults_and_power_cycles_is_the_same_on_any_number_of_threads() {
    let mut c = skin(cells::Mode::Periodic);
    c.faults.push(FaultConfig {
        at_s: 0.02,
        cut_links: vec![],
        kill_cells: vec![],
        fail_links: Some(0.05),
        kill_fraction: Some(0.03),
        power_on_after_s: Some(0.015),
    });
    let one = run(&c, 21, 1);
    let r: serde_json::Value = serde_json::from_str(&one.0).unwrap();
    assert!(r["rejoined_cells"].as_u64() > Some(0), "{r}");
    assert!(r["affected_cells"].as_u64() > Some(0), "{r}");
    for threads in [2, 3, 7] {
        assert_eq!(run(&c, 21, threads), one, "{threads} threads");
    }
}

#[test]
fn presses_in_event_mode_are_the_same_on_any_number_of_threads() {
    let mut c = skin(cells::Mode::Events);
    c.load.presses_per_s = 400.0;
    c.load.press_duration_s = 0.01;
    let one = run(&c, 5, 1);
    assert_eq!(run(&c, 5, 2), one);
    assert_eq!(run(&c, 5, 4), one);
    // and a different seed is a different run, so the comparison can fail
    assert_ne!(run(&c, 6, 2).0, one.0);
}

/// Panics when the last cell samples: a fault in the firmware's input, on a worker thread.
struct BreaksAtLastCell(u32);

impl network::stimulus::SharedStimulus for BreaksAtLastCell {
    fn stimulus_at(&self, cell: u32, _now_ns: u64) -> cells::Stimulus {
        assert!(cell != self.0, "stimulus of cell {cell} cannot be computed");
        cells::Stimulus::at_rest()
    }
}

impl network::stimulus::StimulusSource for BreaksAtLastCell {
    fn stimulus(&mut self, cell: u32, now_ns: u64) -> cells::Stimulus {
        network::stimulus::SharedStimulus::stimulus_at(self, cell, now_ns)
    }
    fn shared(&self) -> Option<&dyn network::stimulus::SharedStimulus> {
        Some(self)
    }
}

/// A panic on a worker thread reaches the caller as a panic; the run does not hang waiting for
/// the window that thread never finished.
#[test]
fn a_panic_on_a_worker_thread_ends_the_run() {
    let c = skin(cells::Mode::Periodic);
    let topo = network::Topology::from_config(&c, 3).unwrap();
    let last = topo.cell_count() as u32 - 1;
    let mut sim = network::Sim::new(topo, &c, 3);
    sim.set_threads(2);
    sim.boot();
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        sim.run_until(50_000_000, &mut BreaksAtLastCell(last));
    }));
    assert!(run.is_err(), "the panic was not passed on");
}
