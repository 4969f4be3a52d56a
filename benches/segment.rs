//! Seg2SegDist (Algorithm 1), the planner's hot path, on a fixed batch of random pairs.

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nalgebra::Point3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trussclimb::collision::segment::{segment_distance, segment_distance_squared};

const PAIRS: usize = 1024;

fn random_pairs() -> Vec<[Point3<f64>; 4]> {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let mut point = || {
        Point3::new(
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
            rng.gen_range(-1.0..1.0),
        )
    };
    (0..PAIRS)
        .map(|_| [point(), point(), point(), point()])
        .collect()
}

fn bench_segment_distance(c: &mut Criterion) {
    let pairs = random_pairs();
    let mut group = c.benchmark_group("segment");
    group.throughput(Throughput::Elements(PAIRS as u64));
    group.bench_function("segment_distance_1024_pairs", |b| {
        b.iter(|| {
            black_box(&pairs)
                .iter()
                .map(|[p0, p1, q0, q1]| segment_distance(p0, p1, q0, q1))
                .sum::<f64>()
        })
    });
    group.bench_function("segment_distance_squared_1024_pairs", |b| {
        b.iter(|| {
            black_box(&pairs)
                .iter()
                .map(|[p0, p1, q0, q1]| segment_distance_squared(p0, p1, q0, q1))
                .sum::<f64>()
        })
    });
    group.finish();
}

criterion_group!(benches, bench_segment_distance);
criterion_main!(benches);
