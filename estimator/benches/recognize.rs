//! Speed of recognition: one forward pass of the group CNN and of the plain CNN (inference per
//! symbol), one training step (forward + backward) of each, and the touch pipeline before the
//! network (smoothing, Isomap unfolding, rasterizing) on a synthetic symbol.
//! Run: `taskset -c 1 cargo bench -p estimator --bench recognize` (one core)

use criterion::{Criterion, black_box, criterion_group, criterion_main};
use estimator::recognize::net::{Arch, Cache, Net, cross_entropy};
use rand::SeedableRng;

fn image() -> Vec<f32> {
    (0..28 * 28)
        .map(|i| {
            if (i / 28 + i % 28) % 7 < 3 && (6..22).contains(&(i / 28)) {
                1.0
            } else {
                0.0
            }
        })
        .collect()
}

fn nets(c: &mut Criterion) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let img = image();
    for (name, arch) in [("gcnn", Arch::gcnn(19)), ("cnn", Arch::plain_cnn(19))] {
        let net = Net::init(arch, &mut rng);
        // inference as the recognizer runs it: filters turned once when the weights are loaded,
        // one reused cache
        let rot = net.rotated();
        let mut cache = Cache::default();
        c.bench_function(&format!("{name}_forward"), |b| {
            b.iter(|| black_box(net.forward_with(&rot, black_box(&img), &mut cache)))
        });
        // the same with a fresh cache and the filters turned on every call (`Net::logits`)
        c.bench_function(&format!("{name}_logits_cold"), |b| {
            b.iter(|| black_box(net.logits(black_box(&img))))
        });
        // one training sample as `train` runs it (filters turned once per mini-batch)
        let mut grad = vec![0f32; net.params.len()];
        let mut grad_rot = net.rotated_zeros();
        c.bench_function(&format!("{name}_train_step"), |b| {
            b.iter(|| {
                let logits = net.forward_with(&rot, black_box(&img), &mut cache);
                let (_, dl) = cross_entropy(&logits, 3);
                net.backward_with(&rot, &mut cache, &dl, &mut grad, &mut grad_rot);
            })
        });
    }
}

criterion_group!(benches, nets);
criterion_main!(benches);
