//! Cost of one simulated millisecond: the rapier step, the exact clearance, and a whole
//! verified step (planned swing of 1 s + settling), with an observer (the per-step recorder
//! data is computed) and without.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use trussclimb::plan::file::Sample;
use trussclimb::robot::Robot;
use trussclimb::sim::{SimConfig, Simulation, verify_samples, verify_samples_with};
use trussclimb::world::{Gripper, World};

fn bench(c: &mut Criterion) {
    let world = World::load("paper-5d").unwrap();
    let robot = Robot::builtin("climbot5d").unwrap();
    let cfg = SimConfig::default();
    let base = world.step("S1").map(|s| s.base).unwrap_or(0);
    let q = [0.2, 0.6, -0.4, 0.3, 0.1];
    let mut sim = Simulation::new(&robot, &world, Gripper::G1, base, &cfg).unwrap();
    sim.set_configuration(&q).unwrap();
    let zero = [0.0; 5];
    c.bench_function("sim_step_1ms", |b| {
        b.iter(|| sim.step(black_box(&q), &zero).unwrap())
    });
    c.bench_function("sim_clearance", |b| b.iter(|| black_box(sim.clearance())));
    let samples: Vec<Sample> = (0..=100)
        .map(|i| Sample {
            t: i as f64 / 100.0,
            q: q.iter().map(|v| v * i as f64 / 100.0).collect(),
        })
        .collect();
    let target = world.footholds[base].frame * robot.link_poses(Gripper::G1, &q)[7];
    let mut group = c.benchmark_group("sim_verify");
    group.sample_size(10);
    group.bench_function("verify_1s_plus_settle", |b| {
        b.iter(|| {
            let mut sim = Simulation::new(&robot, &world, Gripper::G1, base, &cfg).unwrap();
            verify_samples(&mut sim, "S", &samples, &target, &|_| false, &mut |_| {}).unwrap()
        })
    });
    group.bench_function("scene_setup", |b| {
        b.iter(|| Simulation::new(&robot, &world, Gripper::G1, base, &cfg).unwrap())
    });
    group.bench_function("verify_1s_plus_settle_unobserved", |b| {
        b.iter(|| {
            let mut sim = Simulation::new(&robot, &world, Gripper::G1, base, &cfg).unwrap();
            verify_samples_with(&mut sim, "S", &samples, &target, &|_| false, None).unwrap()
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
