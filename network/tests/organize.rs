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
    });
    let r = network::run(&cfg, 1).unwrap();
    assert!(r.reorganizations >= 1, "{r:?}");
    assert_eq!(r.dead_cells, 2);
    assert!(r.adjacency_correct && r.ids_unique, "{r:?}");
    assert!(r.organized, "the host's map is complete again: {r:?}");
    assert!(r.recovery_time_us.is_some(), "{r:?}");
    assert!(!r.overloaded, "{r:?}");
}
