//! Speed of the host-side algorithms: tree extraction, pattern evaluation, sample intake.
//! Run: `cargo bench -p selforg`.

use criterion::{BenchmarkId, Criterion, black_box, criterion_group, criterion_main};
use nalgebra::Vector3;
use selforg::{
    ActivityMatrix, ExplorerConfig, PatternTiming, SignMethod, StructuralExplorer,
    evaluate_pattern, extract_tree,
};

/// A binary tree of `parts` body parts, one DoF per joint, `cells_per_part` cells each.
fn tree_matrix(parts: usize, cells_per_part: usize) -> ActivityMatrix {
    let dofs = parts - 1;
    let mut rows = Vec::new();
    for p in 0..parts {
        let mut row = vec![false; dofs];
        let mut q = p;
        while q != 0 {
            row[q - 1] = true;
            q = (q - 1) / 2;
        }
        for c in 0..cells_per_part {
            rows.push(((p * cells_per_part + c) as u16, row.clone()));
        }
    }
    ActivityMatrix::from_rows(dofs, &rows).expect("valid matrix")
}

fn bench_extract(c: &mut Criterion) {
    let mut g = c.benchmark_group("extract_tree");
    for (parts, cells) in [(9, 8), (63, 8), (255, 4)] {
        let am = tree_matrix(parts, cells);
        g.bench_with_input(
            BenchmarkId::from_parameter(format!("{parts}parts_{}cells", parts * cells)),
            &am,
            |b, am| b.iter(|| extract_tree(black_box(am)).expect("a tree")),
        );
    }
    g.finish();
}

fn bench_evaluate(c: &mut Criterion) {
    let w = std::f64::consts::TAU * 2.0;
    // 250 Hz over rest + period + rest = 1.0 s.
    let samples: Vec<(f64, Vector3<f64>)> = (0..250)
        .map(|i| {
            let t = i as f64 / 250.0 - 0.3;
            let a = if (0.0..0.5).contains(&t) {
                (w * t).cos()
            } else {
                0.0
            };
            (t, Vector3::new(0.2 * a, 0.1, 9.8 + a))
        })
        .collect();
    let timing = PatternTiming {
        start_s: 0.0,
        period_s: 0.5,
        evaluation_span_periods: 0.75,
        rest_before_s: 0.3,
        rest_after_s: 0.2,
    };
    c.bench_function("evaluate_pattern_250_samples", |b| {
        b.iter(|| evaluate_pattern(black_box(&samples), &timing, 25.0, SignMethod::EdgeJump, 10))
    });
}

fn bench_samples(c: &mut Criterion) {
    c.bench_function("structural_handle_sample_74_cells", |b| {
        let mut x = StructuralExplorer::new(ExplorerConfig::default(), 14).expect("config");
        x.poll_command(0.0, &[0.0; 14]).expect("positions");
        let mut t = 0.0;
        b.iter(|| {
            t = (t + 0.004) % 57.0;
            for id in 0..74u16 {
                x.handle_sample(t, id, Vector3::new(0.1, 0.2, 9.8))
                    .expect("finite");
            }
        })
    });
}

criterion_group!(benches, bench_extract, bench_evaluate, bench_samples);
criterion_main!(benches);
