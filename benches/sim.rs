//! Cost of one simulated millisecond: the rapier step alone, the exact clearance alone, and
//! what `trussclimb verify` does for one planned step (paper-5d and paper-6d S1, seed 1):
//! the plan executed by joint-position tracking plus 0.5 s of settling, with the planner's
//! checker judging every simulated configuration and parry's clearances, with no observer
//! (no recording) and with one that reads the frames as the recorder does (100 Hz).

use criterion::{Criterion, criterion_group, criterion_main};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::cell::RefCell;
use std::hint::black_box;
use trussclimb::collision::{Checker, CoherentChecker, DEFAULT_HEADROOM};
use trussclimb::plan::{PlanOptions, StepRequest, plan_step};
use trussclimb::robot::Robot;
use trussclimb::sim::{SimConfig, Simulation, verify_samples, verify_samples_with};
use trussclimb::world::World;

fn bench(c: &mut Criterion) {
    let cfg = SimConfig::default();
    for (world_name, robot_name) in [("paper-5d", "climbot5d"), ("paper-6d", "climbot6d")] {
        let world = World::load(world_name).unwrap();
        let robot = Robot::builtin(robot_name).unwrap();
        let step = world.step("S1").unwrap().clone();
        let req = StepRequest::from_step(&step);
        let opts = PlanOptions::default();
        let plan = plan_step(
            &robot,
            &world,
            &req,
            &opts,
            &mut ChaCha8Rng::seed_from_u64(1),
        )
        .expect("S1 plans");
        let samples = plan.step.samples;
        let target = world.footholds[req.to].frame;
        let checker = Checker::new(&robot, &world, req.base, req.base_foothold, opts.margin);
        // As `verify`: a fresh verdict per run, since it carries the last full check.
        let robot = &robot;
        let verdict = || {
            let c = RefCell::new(CoherentChecker::new(checker.clone(), DEFAULT_HEADROOM));
            move |q: &[f64]| c.borrow_mut().in_collision(robot, q)
        };
        let new_sim = || Simulation::new(robot, &world, req.base, req.base_foothold, &cfg).unwrap();
        let simulated_s = samples.last().unwrap().t + cfg.settle_s;

        let mut sim = new_sim();
        let q = &samples[samples.len() / 2].q;
        sim.set_configuration(q).unwrap();
        let zero = vec![0.0; q.len()];
        c.bench_function(&format!("{world_name}/sim_step_1ms"), |b| {
            b.iter(|| sim.step(black_box(q), &zero).unwrap())
        });
        // At a pose held still every bound carries over from the query before: this is the
        // floor of a clearance query; `verify` below pays what motion adds.
        c.bench_function(&format!("{world_name}/sim_clearance"), |b| {
            b.iter(|| black_box(sim.clearance()))
        });
        let mut group = c.benchmark_group(format!("{world_name}/verify_S1_{simulated_s:.2}s"));
        group.sample_size(10);
        group.bench_function("scene_setup", |b| b.iter(new_sim));
        group.bench_function("unobserved", |b| {
            b.iter(|| {
                let mut sim = new_sim();
                verify_samples_with(&mut sim, "S1", &samples, &target, &verdict(), None).unwrap()
            })
        });
        // As the recorder: joint states, efforts and link poses at 100 Hz.
        group.bench_function("observed", |b| {
            b.iter(|| {
                let mut sim = new_sim();
                let mut frames = 0usize;
                verify_samples(&mut sim, "S1", &samples, &target, &verdict(), &mut |f| {
                    if frames.is_multiple_of(10) {
                        black_box((f.qd(), f.effort(), f.link_poses()));
                    }
                    frames += 1;
                })
                .unwrap()
            })
        });
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
