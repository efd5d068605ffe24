//! Real-time factor of the body physics measured in thread CPU time (Linux
//! `/proc/thread-self/schedstat`), so that other processes on a busy machine do not count, and in
//! wall time for comparison. Each world: 5 s of simulated time at 1 kHz, stepping and reading all
//! cell stimuli every step. Run: `cargo bench -p world --bench realtime_factor`.

mod common;

use body::builtin::hrp2::hrp2_skin_config;
use body::skin::SkinConfig;
use world::physics::CellStimulus;

fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn measure(name: &str, skin: SkinConfig, target: f64) {
    let mut world = common::hrp2_world(&skin);
    let cells = world.skin().cell_count();
    let mut out: Vec<CellStimulus> = Vec::with_capacity(cells);
    let steps = 5000u64;
    let (cpu0, wall0) = (cpu_ns(), std::time::Instant::now());
    for k in 1..=steps {
        common::step(&mut world, k);
        world.cell_stimuli(&mut out);
        std::hint::black_box(&out);
    }
    let wall = wall0.elapsed().as_secs_f64();
    let sim = steps as f64 * 0.001;
    let cpu = match (cpu0, cpu_ns()) {
        (Some(a), Some(b)) => format!(
            "{:.1}x real time in CPU time ({:.1} us/step)",
            sim / ((b - a) as f64 * 1e-9),
            (b - a) as f64 / 1e3 / steps as f64
        ),
        _ => "CPU time unavailable".into(),
    };
    println!(
        "{name}: {cells} cells, {cpu}; {:.1}x in wall time; target >= {target}x",
        sim / wall
    );
}

fn main() {
    // `cargo bench` passes `--bench`; nothing to parse.
    measure("hrp2-upper", hrp2_skin_config(), 50.0);
    measure("hrp2-upper dense", common::skin_1000(), 5.0);
}
