//! Simulated teachers (003 §3.2–4): the examples/touches ratio falls, the taught motions reach
//! their targets, k-NN beats ridge regression across data sets, and the run is deterministic.

use control::teach::{SimulationConfig, SimulationReport, simulate};

fn config() -> SimulationConfig {
    SimulationConfig {
        seed: 7,
        teachers_per_level: 2,
        max_touches_per_motion: 500,
        goal_deg: 1.0,
    }
}

fn report() -> SimulationReport {
    simulate(&config()).expect("simulation runs")
}

#[test]
fn simulated_teaching_meets_the_seed_findings_and_is_deterministic() {
    let r = report();
    assert_eq!(r.teachers.len(), 6);

    for t in &r.teachers {
        let c = &t.ratio_curve;
        assert_eq!(c.len(), t.touches);
        assert_eq!(
            c[0], 1.0,
            "{}: the first touch always needs a correction",
            t.name
        );
        // 003 Fig. 12: the need to correct falls as teaching goes on.
        assert!(
            c[c.len() - 1] < c[9],
            "{}: ratio {} at the end vs {} after 10 touches",
            t.name,
            c[c.len() - 1],
            c[9]
        );
        assert!(
            c[c.len() - 1] < 0.5,
            "{}: final ratio {}",
            t.name,
            c[c.len() - 1]
        );
        assert_eq!(
            t.examples,
            t.motions.iter().map(|m| m.examples).sum::<usize>()
        );
        // Stated bounds (docs/TEACHING.md): fixed and primitive teachers within 1.5°, elastic within 2°.
        let bound = if t.level == "elastic" { 2.0 } else { 1.5 };
        assert!(
            t.final_error < bound,
            "{}: final error {}°",
            t.name,
            t.final_error
        );
    }

    // 003 Table 1: k-NN beats ridge regression on the other data set.
    let cross: Vec<_> = r
        .knn_vs_ridge
        .iter()
        .filter(|row| row.train != row.test)
        .collect();
    assert!(!cross.is_empty());
    let knn: f64 = cross.iter().map(|row| row.knn_rmsd).sum::<f64>() / cross.len() as f64;
    let ridge: f64 = cross.iter().map(|row| row.ridge_rmsd).sum::<f64>() / cross.len() as f64;
    assert!(
        knn < ridge,
        "cross-dataset RMSD: k-NN {knn}° vs ridge {ridge}°"
    );
    let wins = cross
        .iter()
        .filter(|row| row.knn_rmsd < row.ridge_rmsd)
        .count();
    assert!(
        2 * wins > cross.len(),
        "k-NN wins {wins} of {} cross-dataset rows",
        cross.len()
    );

    // The subset rule saves distance evaluations without changing answers (see teach_interpreter).
    assert!(r.subset_speedup > 2.0, "speed-up {}", r.subset_speedup);

    // MDS: one point per teacher; teachers of the same level and variant family sit together:
    // each elastic teacher's nearest mapping is the other elastic one.
    assert_eq!(r.mds.len(), 6);
    assert!(r.mds.iter().all(|p| p.x.is_finite() && p.y.is_finite()));
    let idx = |n: &str| r.teachers.iter().position(|t| t.name == n).unwrap();
    for (a, b) in [("elastic-1", "elastic-2"), ("elastic-2", "elastic-1")] {
        let row = &r.mapping_distances[idx(a)];
        let nearest = (0..row.len())
            .filter(|&j| j != idx(a))
            .min_by(|&x, &y| row[x].total_cmp(&row[y]))
            .unwrap();
        assert_eq!(r.teachers[nearest].name, b, "distances from {a}: {row:?}");
    }

    let again = report();
    assert_eq!(
        serde_json::to_string(&r).unwrap(),
        serde_json::to_string(&again).unwrap()
    );
}

#[test]
fn a_different_seed_gives_different_teachers() {
    let a = simulate(&SimulationConfig {
        max_touches_per_motion: 40,
        ..config()
    })
    .unwrap();
    let b = simulate(&SimulationConfig {
        seed: 8,
        max_touches_per_motion: 40,
        ..config()
    })
    .unwrap();
    assert_ne!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
    assert!(
        simulate(&SimulationConfig {
            teachers_per_level: 0,
            ..config()
        })
        .is_err()
    );
}
