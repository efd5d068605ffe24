//! Speed of the discrete-event runtime: simulated hop events per wall second, and the real-time
//! factor of periodic streaming at 250 Hz for 1,000 and 10,000 cells on one and two threads
//! (organization done once in setup, outside the measurement). Run: `cargo bench -p network
//! --bench sim`; ids are `stream_250hz/CELLS/THREADS`.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use network::config::*;
use network::stimulus::AtRest;

/// `cells` cells in compact patches of 64, one interface each (as `hexskin topology --cells N`).
fn skin(cells: i64) -> NetworkConfig {
    let patches = (cells + 63) / 64;
    NetworkConfig {
        patches: (0..patches)
            .map(|i| PatchConfig {
                name: format!("patch{i}"),
                shape: PatchShape::Compact,
                rows: None,
                cols: None,
                cells: Some(if i + 1 == patches {
                    cells - 64 * (patches - 1)
                } else {
                    64
                }),
                holes: vec![],
            })
            .collect(),
        joins: vec![],
        interfaces: InterfacesConfig {
            ports: vec![],
            auto: Some(patches),
        },
        link: LinkConfig::default(),
        stream: StreamConfig::default(),
        faults: vec![],
        load: LoadConfig::default(),
    }
}

fn streaming(c: &mut Criterion) {
    let mut g = c.benchmark_group("stream_250hz");
    g.sample_size(10);
    for cells in [1_000i64, 10_000] {
        let cfg = skin(cells);
        let topo = network::Topology::from_config(&cfg, 1).expect("valid");
        let mut base = network::Sim::new(topo, &cfg, 1);
        base.boot();
        let start = base.organize(2_000_000_000).expect("organizes");
        // warm up one sample period so every cell is streaming
        base.run_until(start + 4_000_000, &mut AtRest);
        let slice_ns = 20_000_000; // 20 ms of simulated time per iteration
        g.throughput(Throughput::Elements(slice_ns / 1000)); // simulated µs per iteration
        for threads in [1usize, 2] {
            let id = BenchmarkId::new(cells.to_string(), threads);
            g.bench_with_input(id, &threads, |b, &threads| {
                b.iter_batched(
                    || {
                        let mut sim = base.clone();
                        sim.set_threads(threads);
                        sim
                    },
                    |mut sim| {
                        let t = sim.now_ns();
                        sim.run_until(t + slice_ns, &mut AtRest);
                        sim.events_processed()
                    },
                    criterion::BatchSize::LargeInput,
                )
            });
        }
    }
    g.finish();
}

criterion_group!(benches, streaming);
criterion_main!(benches);
