//! Self-organization and streaming on small networks, end to end in the discrete-event runtime.

use network::config::*;

pub fn rect(rows: i64, cols: i64, auto: i64) -> NetworkConfig {
    NetworkConfig {
        patches: vec![PatchConfig {
            name: "p".into(),
            shape: PatchShape::Rect,
            rows: Some(rows),
            cols: Some(cols),
            cells: None,
            holes: vec![],
        }],
        joins: vec![],
        interfaces: InterfacesConfig { ports: vec![], auto: Some(auto) },
        link: LinkConfig::default(),
        stream: StreamConfig { duration_s: 0.2, ..StreamConfig::default() },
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
}

#[test]
fn debug_drops() {
    let cfg = rect(4, 5, 1);
    let topo = network::Topology::from_config(&cfg, 1).unwrap();
    let mut sim = network::Sim::new(topo, &cfg, 1);
    let r = network::report::run_sim(&mut sim, &cfg, 1);
    for (i, c) in sim.cells.iter().enumerate() {
        let s = c.stats();
        if s.queue_drops.iter().sum::<u64>() + s.no_route_drops + s.purged > 0 {
            println!("cell {i}: {:?} hops {}", s, c.hops());
        }
    }
    println!("lost {}", sim.m.lost_in_flight);
    let _ = r;
}
