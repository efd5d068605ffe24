//! Inference time of the touch interpreter with and without the subset rule (003 §2.2: "a great
//! speed-up … slightly over 2000 %"), on the examples the simulated teachers collect.
//!
//! `CARGO_TARGET_DIR=/work/target-teach cargo bench -p control --bench teach`

use control::teach::{InterpreterConfig, TouchInterpreter};
use criterion::{Criterion, black_box, criterion_group, criterion_main};

fn pooled() -> (TouchInterpreter, Vec<control::teach::Example>) {
    // One teacher per level teaches the walk and the kick; their examples are pooled.
    let h = body::humanoid::Humanoid::vision4g().expect("vision4g");
    let names = h.robot.dof_names();
    let mut examples = Vec::new();
    for (i, level) in control::teach::Level::ALL.iter().enumerate() {
        let mut teacher =
            control::teach::Teacher::new("bench", *level, &h, 100 + i as u64).expect("teacher");
        let interp =
            TouchInterpreter::new(h.sensors.len(), h.robot.dof(), InterpreterConfig::default());
        let mut session = control::teach::Session::new(
            h.clone(),
            control::teach::targets::walk(&names).expect("walk"),
            interp,
            "walk",
        )
        .expect("session");
        for (name, target) in [
            ("walk", control::teach::targets::walk(&names).expect("walk")),
            ("kick", control::teach::targets::kick(&names).expect("kick")),
        ] {
            let taught = control::teach::simulate::teach_motion(
                session,
                &mut teacher,
                name,
                &target,
                500,
                1.0,
            )
            .expect("teach");
            session = taught.session;
        }
        examples.extend(session.interpreter().examples().iter().cloned());
    }
    let interp = TouchInterpreter::with_examples(
        h.sensors.len(),
        h.robot.dof(),
        InterpreterConfig::default(),
        examples.clone(),
    )
    .expect("interpreter");
    (interp, examples)
}

fn bench(c: &mut Criterion) {
    let (with_rule, queries) = pooled();
    let without = with_rule.with_config(InterpreterConfig {
        subset_rule: false,
        ..InterpreterConfig::default()
    });
    eprintln!(
        "{} examples, {} queries",
        with_rule.examples().len(),
        queries.len()
    );
    let mut g = c.benchmark_group("teach_infer_all_examples_as_queries");
    g.bench_function("subset_rule", |b| {
        b.iter(|| {
            for q in &queries {
                black_box(with_rule.infer(&q.touch, &q.context).expect("infer"));
            }
        })
    });
    g.bench_function("no_subset_rule", |b| {
        b.iter(|| {
            for q in &queries {
                black_box(without.infer(&q.touch, &q.context).expect("infer"));
            }
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
