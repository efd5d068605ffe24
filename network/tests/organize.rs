//! Self-organization and streaming on small networks, end to end in the discrete-event runtime.

use network::config::*;

pub fn rect(rows: i64, cols: i64, auto: i64) -> NetworkConfig {
    NetworkConfig {
        patches: vec![PatchConfig::rect("p", rows, cols)],
        joins: vec![],
        interfaces: InterfacesConfig {
            ports: vec![],
            auto: Some(auto),
        },
        link: LinkConfig::default(),
        stream: StreamConfig {
            duration_s: 0.2,
            ..StreamConfig::default()
        },
        faults: vec![],
        load: LoadConfig::default(),
    }
}

#[test]
fn small_rect_organizes() {
    let r = network::run(&rect(4, 5, 1), 1).unwrap();
    println!("{}", serde_json::to_string_pretty(&r).unwrap());
    assert!(r.ids_unique);
    assert!(r.adjacency_correct);
    assert!(r.trees_shortest);
    assert!(r.organized);
    assert_eq!(r.unreachable_cells, 0);
    assert!(r.delivered > 0);
    assert_eq!(r.trees.len(), 1);
    assert_eq!(r.trees[0].cells, 20);
    assert_eq!(r.trees[0].depth, r.max_depth);
}

#[test]
fn faults_leave_a_correct_organized_map() {
    let mut cfg = rect(12, 17, 4);
    cfg.stream.duration_s = 1.0;
    cfg.faults.push(FaultConfig {
        at_s: 0.5,
        cut_links: vec![],
        kill_cells: vec![],
        fail_links: Some(0.05),
        kill_fraction: Some(0.01),
        power_on_after_s: None,
    });
    let r = network::run(&cfg, 1).unwrap();
    assert!(r.reorganizations >= 1, "{r:?}");
    assert_eq!(r.dead_cells, 2);
    assert!(r.adjacency_correct && r.ids_unique, "{r:?}");
    assert!(r.organized, "the host's map is complete again: {r:?}");
    assert!(r.recovery_time_us.is_some(), "{r:?}");
    assert!(!r.overloaded, "{r:?}");
}

/// Power cycles (001 §2.2.2: the ID lives in non-volatile memory): cells switched off and on
/// again boot with the ID they had, the host hands out no new one, their data reaches the host
/// again, and the map is whole again.
#[test]
fn power_cycled_cells_come_back_with_their_ids() {
    let mut cfg = rect(6, 8, 2);
    cfg.stream.duration_s = 0.6;
    cfg.faults.push(FaultConfig {
        at_s: 0.1,
        cut_links: vec![],
        kill_cells: vec![],
        fail_links: None,
        kill_fraction: Some(0.1),
        power_on_after_s: Some(0.1),
    });
    let topo = network::Topology::from_config(&cfg, 3).unwrap();
    let killed = topo.faults[0].kill_cells.clone();
    assert_eq!(killed.len(), 5);
    let mut sim = network::Sim::new(topo, &cfg, 3);
    let r = network::report::run_sim(&mut sim, &cfg, 3);
    assert_eq!(r.dead_cells, 0, "{r:?}");
    assert_eq!(r.rejoined_cells, killed.len(), "{r:?}");
    let rejoin_us = r.rejoin_time_us.expect("every cycled cell delivered again");
    assert!(rejoin_us > 0.0 && rejoin_us < 100_000.0, "{rejoin_us} µs");
    // the IDs came from NVM: the host assigned one per cell, once
    assert_eq!(sim.host.stats().ids_assigned, 48, "{r:?}");
    for (id, _, _) in &sim.measurements().rejoins {
        assert!(killed.iter().any(|&c| sim.cells[c as usize].id() == *id));
    }
    assert!(r.ids_unique && r.adjacency_correct, "{r:?}");
    assert!(r.organized, "the host's map is whole again: {r:?}");
}

#[test]
fn a_power_cycle_without_killed_cells_is_refused() {
    let mut cfg = rect(4, 4, 1);
    cfg.faults.push(FaultConfig {
        at_s: 0.1,
        cut_links: vec![],
        kill_cells: vec![],
        fail_links: Some(0.1),
        kill_fraction: None,
        power_on_after_s: Some(0.1),
    });
    let e = network::Topology::from_config(&cfg, 1).unwrap_err();
    assert!(e.path.ends_with("power_on_after_s"), "{e:?}");
}
