//! Speed of the whole co-simulation (world physics, cell stimuli, the emulated network, the host)
//! on the shipped `hrp2_touch` scenario: hrp2-upper with its 74-cell skin at default rates. One
//! iteration steps one simulated second (1,000 world steps, the first presses included) from a
//! freshly built co-simulation; building it is outside the measurement, the network's
//! self-organization (the first ~7.5 ms of simulated time) inside it.
//! Run: `cargo bench -p engine --bench cosim`. Real-time factor = 1 s / the time per iteration.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use engine::cosim::CoSim;
use engine::observe::NullSink;

fn hrp2_touch(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/configs/hrp2_touch.toml");
    let loaded = engine::scenario::load(&path).expect("the shipped scenario loads");
    let mut g = c.benchmark_group("cosim");
    g.sample_size(10);
    g.bench_function("hrp2_touch_1s", |b| {
        b.iter_batched(
            || CoSim::from_scenario(&loaded, 1).expect("builds"),
            |mut cosim| {
                let dof = cosim.world.robot().dof();
                let zero = vec![0.0; dof];
                let steps = (1e9 / cosim.step_ns() as f64).round() as u64;
                for _ in 0..steps {
                    cosim.step(&zero, &mut NullSink).expect("steps");
                }
                cosim.received().samples
            },
            criterion::BatchSize::LargeInput,
        )
    });
    g.finish();
}

criterion_group!(benches, hrp2_touch);
criterion_main!(benches);
