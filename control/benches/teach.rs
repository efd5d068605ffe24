//! Inference time of the touch interpreter with and without the subset rule (003 §2.2: "a great
//! speed-up … slightly over 2000 %"), on the examples the simulated teachers collect: one teacher
//! per abstraction level teaches the walk and then the kick (500 touches per motion, as
//! `hexskin teach --simulate`); every example is then a query against that teacher's own set
//! (a user's own mapping, as in the seeds), and against the pool of all three teachers' examples.
//! The work ratio (distance evaluations without / with the rule) is printed beside the timings.
//!
//! `cargo bench -p control --bench teach`

use control::teach::{Example, InterpreterConfig, TouchInterpreter};
use criterion::{Criterion, black_box, criterion_group, criterion_main};

fn teach(level: control::teach::Level, seed: u64) -> Vec<Example> {
    let h = body::humanoid::Humanoid::vision4g().expect("vision4g");
    let names = h.robot.dof_names();
    let mut teacher = control::teach::Teacher::new("bench", level, &h, seed).expect("teacher");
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
        let taught =
            control::teach::simulate::teach_motion(session, &mut teacher, name, &target, 500, 1.0)
                .expect("teach");
        session = taught.session;
    }
    session.interpreter().examples().to_vec()
}

fn interpreters(examples: &[Example]) -> (TouchInterpreter, TouchInterpreter) {
    let h = body::humanoid::Humanoid::vision4g().expect("vision4g");
    let with_rule = TouchInterpreter::with_examples(
        h.sensors.len(),
        h.robot.dof(),
        InterpreterConfig::default(),
        examples.to_vec(),
    )
    .expect("interpreter");
    let without = with_rule.with_config(InterpreterConfig {
        subset_rule: false,
        ..InterpreterConfig::default()
    });
    (with_rule, without)
}

fn bench(c: &mut Criterion) {
    let mut sets: Vec<(String, Vec<Example>)> = control::teach::Level::ALL
        .iter()
        .enumerate()
        .map(|(i, level)| {
            (
                format!("{level:?}").to_lowercase(),
                teach(*level, 100 + i as u64),
            )
        })
        .collect();
    let pooled: Vec<Example> = sets.iter().flat_map(|(_, e)| e.iter().cloned()).collect();
    sets.push(("pooled".into(), pooled));
    let mut g = c.benchmark_group("teach_infer_all_examples_as_queries");
    for (name, examples) in &sets {
        let (with_rule, without) = interpreters(examples);
        let work = |i: &TouchInterpreter| -> usize {
            examples
                .iter()
                .map(|q| i.infer(&q.touch, &q.context).expect("infer").evaluated)
                .sum()
        };
        let distinct: std::collections::BTreeSet<Vec<usize>> =
            examples.iter().map(|e| e.touch.pushed()).collect();
        eprintln!(
            "{name}: {} examples, {} distinct pushed sets, work ratio {:.2}",
            examples.len(),
            distinct.len(),
            work(&without) as f64 / work(&with_rule).max(1) as f64
        );
        g.bench_function(format!("{name}/subset_rule"), |b| {
            b.iter(|| {
                for q in examples {
                    black_box(with_rule.infer(&q.touch, &q.context).expect("infer"));
                }
            })
        });
        g.bench_function(format!("{name}/no_subset_rule"), |b| {
            b.iter(|| {
                for q in examples {
                    black_box(without.infer(&q.touch, &q.context).expect("infer"));
                }
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
