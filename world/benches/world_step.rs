//! Speed of one physics step plus reading every cell's stimuli, at the default 1 kHz.
//!
//! Real-time factor = 1 ms / (time per iteration). Targets (issue 3): `hrp2-upper` with 74 cells
//! ≥ 50×, a 1,000-cell skin ≥ 5×. Run: `cargo bench -p world --bench world_step`; the CPU-time
//! version (robust on a loaded machine) is `cargo bench -p world --bench realtime_factor`.

mod common;

use body::builtin::hrp2::hrp2_skin_config;
use body::skin::SkinConfig;
use criterion::{Criterion, criterion_group, criterion_main};
use world::physics::CellStimulus;

fn run(c: &mut Criterion, name: &str, skin: SkinConfig) {
    let mut world = common::hrp2_world(&skin);
    let cells = world.skin().cell_count();
    let mut out: Vec<CellStimulus> = Vec::with_capacity(cells);
    let mut k = 0u64;
    c.bench_function(
        &format!("{name} ({cells} cells): step 1 ms + all stimuli"),
        |b| {
            b.iter(|| {
                k += 1;
                common::step(&mut world, k);
                world.cell_stimuli(&mut out);
                std::hint::black_box(&out);
            })
        },
    );
}

fn benches(c: &mut Criterion) {
    run(c, "hrp2-upper", hrp2_skin_config());
    run(c, "hrp2-upper dense", common::skin_1000());
}

criterion_group!(body_benches, benches);
criterion_main!(body_benches);
