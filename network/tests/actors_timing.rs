//! The actors runtime keeps the wire's timing: at a time scale the machine keeps up with, a
//! 100-cell skin organizes live as it does in `sim` — the same set of IDs and the same neighbour
//! maps up to which cell got which ID — and its hop latencies and organizing time agree with
//! `sim`'s within stated tolerances. (Which cell gets which ID depends on how events at the same
//! nanosecond are ordered: `sim` serves them in the order the whole simulation pushed them, which
//! separate tasks cannot know.) The test runs in wall time: 0.02 simulated seconds per wall
//! second, about 2 s.

use network::config::*;

fn hundred_cells() -> NetworkConfig {
    NetworkConfig {
        patches: vec![PatchConfig::rect("p", 10, 10)],
        joins: vec![],
        interfaces: InterfacesConfig {
            ports: vec![],
            auto: Some(2),
        },
        link: LinkConfig::default(),
        stream: StreamConfig {
            duration_s: 0.02,
            ..StreamConfig::default()
        },
        faults: vec![],
        load: LoadConfig::default(),
    }
}

/// The same skin and seed live at 0.02 and in `sim`: (the live report, the sim and its report).
fn live_and_sim(
    c: &NetworkConfig,
    seed: u64,
) -> (
    network::actors::ActorsReport,
    network::Sim,
    network::NetworkReport,
) {
    let topo = network::Topology::from_config(c, seed).unwrap();
    let opts = network::actors::ActorsOptions { time_scale: 0.02 };
    let live = network::actors::run_blocking(topo.clone(), c, seed, opts).unwrap();
    let mut sim = network::Sim::new(topo, c, seed);
    let r = network::report::run_sim(&mut sim, c, seed);
    (live, sim, r)
}

#[test]
fn actors_at_a_slow_time_scale_agree_with_sim() {
    let (live, sim, r) = live_and_sim(&hundred_cells(), 3);
    assert!(r.organized && live.organized, "sim {r:?}\nactors {live:?}");
    let sim_ids: Vec<u16> = sim.cells.iter().map(|c| c.id()).collect();
    let (mut a, mut b) = (sim_ids.clone(), live.ids.clone());
    a.sort_unstable();
    b.sort_unstable();
    assert_eq!(a, b, "the same set of IDs");
    // the neighbour maps, mapped back to cell indices through each run's own IDs, are equal
    let graph = |ids: &[u16], nbrs: &dyn Fn(usize) -> [u16; 4]| {
        let mut edges: Vec<(usize, usize, Option<usize>)> = (0..ids.len())
            .flat_map(|i| {
                let n = nbrs(i);
                (0..4).map(move |p| (i, p, n[p]))
            })
            .map(|(i, p, id)| (i, p, ids.iter().position(|&x| x == id)))
            .collect();
        edges.sort_unstable();
        edges
    };
    let sim_graph = graph(&sim_ids, &|i| sim.host.reports()[&sim_ids[i]].neighbors);
    let live_graph = graph(&live.ids, &|i| live.reported_neighbors[i]);
    assert_eq!(sim_graph, live_graph);
    assert_eq!(live.max_depth, r.max_depth);
    assert_eq!(live.dropped, 0);
    // hops: an uncontended hop is one processing time plus one airtime in both
    assert_eq!(live.per_hop_min_us, Some(r.per_hop_min_us));
    let p50 = (live.per_hop_p50_us.unwrap(), r.per_hop_p50_us);
    assert!((p50.0 - p50.1).abs() <= 0.05 * p50.1, "hop p50 {p50:?} µs");
    // end to end: creation to the host, within 10 % at the median, 25 % at the 99th percentile
    let (e, f) = (live.e2e_latency_us, r.e2e_latency_us);
    assert!(
        (e.p50 - f.p50).abs() <= 0.10 * f.p50,
        "e2e p50 live {e:?} sim {f:?}"
    );
    assert!(
        (e.p99 - f.p99).abs() <= 0.25 * f.p99,
        "e2e p99 live {e:?} sim {f:?}"
    );
    let organize = (live.organize_time_us.unwrap(), r.organize_time_us.unwrap());
    assert!(
        (organize.0 - organize.1).abs() <= 0.15 * organize.1,
        "organize {organize:?} µs"
    );
    assert!(live.delivered_samples > 0);
}

/// Links cut while streaming: the live run loses the same cells as `sim` (none reachable are
/// left without an intact path), the host organizes again once in both, and the neighbour maps
/// of the reachable cells match the links still intact.
#[test]
fn actors_cut_links_as_sim_does() {
    let mut c = hundred_cells();
    c.stream.duration_s = 0.03;
    c.faults = vec![FaultConfig {
        at_s: 0.005,
        cut_links: vec![],
        kill_cells: vec![],
        fail_links: Some(0.1),
        kill_fraction: None,
        power_on_after_s: None,
    }];
    let (live, _, r) = live_and_sim(&c, 5);
    let topo = network::Topology::from_config(&c, 5).unwrap();
    assert!(!topo.faults.is_empty() && !topo.faults[0].cut_links.is_empty());
    assert_eq!(
        live.reorganizations, r.reorganizations,
        "sim {r:?}\nactors {live:?}"
    );
    assert!(live.reorganizations >= 1);
    assert_eq!(live.unreachable_cells, r.unreachable_cells);
    assert!(live.ids_unique && live.adjacency_correct, "{live:?}");
    assert!(r.ids_unique && r.adjacency_correct);
    assert_eq!(live.organized, r.organized);
    let (a, b) = (live.recovery_time_us.unwrap(), r.recovery_time_us.unwrap());
    assert!(
        a >= 0.75 * b && a <= b + 4_000.0 + 0.25 * b,
        "live {a} µs, sim {b} µs"
    );
}

/// Cells killed while streaming and switched on again: the live run sees what `sim` sees — the
/// same number of reorganizations, the cells back (none dead, none unreachable), their maps right.
#[test]
fn actors_kill_and_power_cycle_cells_as_sim_does() {
    let mut c = hundred_cells();
    c.stream.duration_s = 0.04;
    c.faults = vec![FaultConfig {
        at_s: 0.005,
        cut_links: vec![],
        kill_cells: vec![],
        fail_links: None,
        kill_fraction: Some(0.05),
        power_on_after_s: Some(0.01),
    }];
    let (live, _, r) = live_and_sim(&c, 6);
    let topo = network::Topology::from_config(&c, 6).unwrap();
    assert!(!topo.faults[0].kill_cells.is_empty());
    assert_eq!(
        live.reorganizations, r.reorganizations,
        "sim {r:?}\nactors {live:?}"
    );
    assert!(live.reorganizations >= 1);
    assert_eq!(
        (live.dead_cells, live.unreachable_cells),
        (0, 0),
        "{live:?}"
    );
    assert_eq!((r.dead_cells, r.unreachable_cells), (0, 0));
    assert_eq!(live.organized, r.organized, "sim {r:?}\nactors {live:?}");
    // heard from again, as sim counts them, after about as long
    assert_eq!(live.rejoined_cells, r.rejoined_cells);
    assert_eq!(live.rejoined_cells, topo.faults[0].kill_cells.len());
    let (a, b) = (live.rejoin_time_us.unwrap(), r.rejoin_time_us.unwrap());
    assert!((a - b).abs() <= 0.25 * b, "rejoin live {a} µs, sim {b} µs");
    // the others' recovery: live waits for every cell, sim for the affected ones
    let (a, b) = (live.recovery_time_us.unwrap(), r.recovery_time_us.unwrap());
    assert!(
        a >= 0.75 * b && a <= b + 4_000.0 + 0.25 * b,
        "live {a} µs, sim {b} µs"
    );
    // and streaming again, after the host's repeated start
    assert_eq!(live.rejoined_streaming, live.rejoined_cells, "{live:?}");
    assert_eq!(r.rejoined_streaming, r.rejoined_cells, "{r:?}");
}

/// A skin organized before keeps its IDs: live cells booted with the IDs a `sim` organization of
/// the same seed gave them get the same IDs again, and the same neighbour map.
#[test]
fn actors_with_remembered_ids_keep_sims_ids() {
    let c = hundred_cells();
    let topo = network::Topology::from_config(&c, 4).unwrap();
    let mut sim = network::Sim::new(topo.clone(), &c, 4);
    let r = network::report::run_sim(&mut sim, &c, 4);
    assert!(r.organized);
    let ids: Vec<u16> = sim.cells.iter().map(|c| c.id()).collect();
    let live = network::actors::run_live_blocking(
        topo.clone(),
        &c,
        4,
        network::actors::ActorsOptions { time_scale: 0.05 },
        network::actors::Live {
            ids: Some(ids.clone()),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(live.organized, "{live:?}");
    assert_eq!(live.ids, ids);
    for (i, id) in ids.iter().enumerate() {
        assert_eq!(live.reported_neighbors[i], sim.host.reports()[id].neighbors);
    }
    // and the same trees up to ties: every cell at the same hop count, its master a neighbour
    // one hop nearer (which of two equally near neighbours a cell took depends on which
    // advertisement came first, so it may differ from sim's)
    let hops: Vec<u16> = sim.cells.iter().map(|c| c.hops()).collect();
    let live_hops: Vec<u16> = live.trees.iter().map(|t| t.0).collect();
    assert_eq!(live_hops, hops);
    let mut ties = 0;
    for (i, &(h, master)) in live.trees.iter().enumerate() {
        let p = master.expect("every cell has a master") as usize;
        match topo.peers[i][p] {
            network::topology::Peer::Cell { cell, .. } => {
                assert_eq!(
                    hops[cell as usize] + 1,
                    h,
                    "cell {i}'s master is not nearer"
                )
            }
            network::topology::Peer::Interface(_) => assert_eq!(h, 1),
            network::topology::Peer::None => panic!("cell {i}'s master port leads nowhere"),
        }
        ties += usize::from(sim.cells[i].master() != master);
    }
    assert!(
        ties < ids.len() / 2,
        "{ties} of {} masters differ",
        ids.len()
    );
}
