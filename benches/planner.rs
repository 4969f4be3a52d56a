//! The planner's building blocks on step S1 of each paper world: FK, IK, one state check
//! (IK + collision), one edge check (a 40 mm task-space edge: IK along it and the swept
//! collision checks), nearest neighbour (the Bi-RRT's linear scan of `Space::distance` over
//! a 500-node tree) and a whole step plan per robot and space.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use trussclimb::collision::Checker;
use trussclimb::plan::motion::Motion;
use trussclimb::plan::space::{Space, State, Target};
use trussclimb::plan::{PlanOptions, SpaceKind, StepRequest, plan_step};
use trussclimb::robot::{IkSolutions, Robot};
use trussclimb::world::World;

/// World, robot, the S1 request and a collision-free start configuration.
fn setup(name: &str) -> (World, Robot, StepRequest, Vec<f64>) {
    let world = World::load(name).expect("built-in world");
    let robot = Robot::builtin(match name {
        "paper-5d" => "climbot5d",
        _ => "climbot6d",
    })
    .expect("built-in robot");
    let s = world.steps.first().expect("a step").clone();
    let req = StepRequest::from_step(&s);
    let mut checker = Checker::new(&robot, &world, req.base, req.base_foothold, 0.005);
    let frame =
        world.footholds[req.base_foothold].frame.inverse() * world.footholds[req.from].frame;
    let q = robot
        .ik_all(req.base, &frame)
        .into_iter()
        .find(|q| !checker.in_collision(&robot, q))
        .expect("a free start configuration");
    (world, robot, req, q)
}

fn bench(c: &mut Criterion) {
    for name in ["paper-5d", "paper-6d"] {
        let (world, robot, req, q0) = setup(name);
        let opts = PlanOptions::default();
        let checker = Checker::new(&robot, &world, req.base, req.base_foothold, opts.margin);
        let mut motion = Motion::new(
            &robot,
            checker,
            Space::new(&robot, SpaceKind::Task),
            opts.motion,
        );
        let start = motion.realizer.state_from_q(&q0);
        // A target 40 mm (the paper's step) up and back from the start, same orientation.
        let up = start.p + start.rot * Vector3::new(0.0, 0.0, 0.04);
        let near = Target::Pose {
            p: up,
            n: start.n,
            rot: Some(start.rot),
        };
        let pose = nalgebra::Isometry3::from_parts(up.into(), start.rot);

        let mut g = c.benchmark_group(name);
        g.bench_function("fk_link_poses", |b| {
            b.iter(|| robot.link_poses(req.base, black_box(&q0)))
        });
        let mut sols = IkSolutions::default();
        g.bench_function("ik_all_branches", |b| {
            b.iter(|| {
                robot.ik(req.base, black_box(&pose), &mut sols);
                sols.len()
            })
        });
        g.bench_function("state_check_ik_and_collision", |b| {
            b.iter(|| {
                let s = motion.realizer.realize(black_box(&near), &start);
                s.map(|s| motion.validity.free(&s.q[..robot.dof()]))
            })
        });
        let mut out = Vec::new();
        g.bench_function("edge_check_40mm_task", |b| {
            b.iter(|| {
                out.clear();
                motion.edge(&start, black_box(&near), &mut out).is_some()
            })
        });
        // Nearest neighbour: 500 task states sampled uniformly, realised by IK when possible.
        let space = Space::new(&robot, SpaceKind::Task);
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut tree: Vec<State> = Vec::with_capacity(500);
        while tree.len() < 500 {
            let t = space.sample(&mut rng);
            if let Some(s) = motion.realizer.realize(&t, &start) {
                tree.push(s);
            }
        }
        let queries: Vec<Target> = (0..64).map(|_| space.sample(&mut rng)).collect();
        g.bench_function("nearest_500_nodes_x64_queries", |b| {
            b.iter(|| {
                queries
                    .iter()
                    .map(|t| {
                        tree.iter()
                            .map(|n| space.distance(n, t))
                            .fold(f64::INFINITY, f64::min)
                    })
                    .sum::<f64>()
            })
        });
        g.sample_size(10);
        for kind in [SpaceKind::Task, SpaceKind::Joint] {
            let o = PlanOptions {
                space: kind,
                ..PlanOptions::default()
            };
            let mut seed = 0u64;
            g.bench_function(format!("plan_step_S1_{kind:?}"), |b| {
                b.iter(|| {
                    seed += 1;
                    plan_step(
                        &robot,
                        &world,
                        &req,
                        &o,
                        &mut ChaCha8Rng::seed_from_u64(seed),
                    )
                    .is_ok()
                })
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
