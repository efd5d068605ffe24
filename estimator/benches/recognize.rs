//! Speed of recognition: one forward pass of the group CNN and of the plain CNN (inference per
//! symbol), one training step (forward + backward) of each, and reading one unfolded symbol with
//! the committed weights (ink frame, raster, network).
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

/// What reading one unfolded symbol costs with the committed weights: the ink frame (principal
/// axis), rasterizing to 28 × 28 and the forward pass, beside the forward pass alone.
fn read_flat(c: &mut Criterion) {
    use estimator::recognize::eval::WriterSet;
    use estimator::recognize::{Charset, Recognizer};
    let rec = Recognizer::builtin().expect("committed weights");
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let flat = WriterSet::HeldOutA.design(4, &mut rng).flat();
    c.bench_function("gcnn_read_flat_symbol", |b| {
        b.iter(|| {
            let img = rec.image_of(black_box(&flat)).expect("ink");
            black_box(rec.classify(&img, Charset::Digits))
        })
    });
    let img = rec.image_of(&flat).expect("ink");
    c.bench_function("gcnn_classify_image", |b| {
        b.iter(|| black_box(rec.classify(black_box(&img), Charset::Digits)))
    });
}

criterion_group!(benches, nets, read_flat);
criterion_main!(benches);
