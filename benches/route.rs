//! `trussclimb route` on the shipped tower: from the start at the bottom panel to the top
//! panel's leg (the search, its hop estimate and the full plans of the route's moves), and
//! the route's physics verification as one climb.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use trussclimb::collision::grips::GripOptions;
use trussclimb::plan::PlanOptions;
use trussclimb::robot::Robot;
use trussclimb::route::{self, Goal, Problem};
use trussclimb::sim::SimConfig;
use trussclimb::sim::climb::{ClimbLeg, verify_climb};
use trussclimb::world::World;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds/tower-6d.toml");
    let world = World::load(path.to_str().expect("utf-8 path")).expect("the shipped tower");
    let robot = Robot::builtin("climbot6d").expect("built-in robot");
    let fh = |id: &str| world.foothold_index(id).expect("a start foothold");
    let goal = world.pole_index("LA11").expect("the top panel's leg");
    let p = Problem {
        world: &world,
        robot: &robot,
        start: [fh("S_A"), fh("S_B")],
        first_base: None,
        goal: Goal::Member {
            pole: goal,
            t0: 0.0,
            t1: world.poles[goal].length,
        },
        max_moves: 30,
        max_states: 200_000,
        opts: PlanOptions::default(),
        grips: GripOptions::default(),
        seed: 1,
    };
    let (found, written) = route::find(&p, &mut ()).expect("a route up the tower");
    eprintln!(
        "route: {} moves, swing {:.3} m; {:?}",
        found.moves.len(),
        found.swing_m(),
        found.stats
    );
    let mut g = c.benchmark_group("route");
    g.sample_size(10);
    g.bench_function("tower-6d bottom to top: search and plans", |b| {
        b.iter(|| black_box(route::find(&p, &mut ()).expect("a route")))
    });
    let routed = World::from_str(&written.text, "route.toml", path.parent().expect("worlds/"))
        .expect("the route's world");
    let plans: Vec<_> = found.moves.iter().map(|m| m.plan.clone()).collect();
    let file = trussclimb::planfile::PlanFile {
        format: trussclimb::planfile::FORMAT.into(),
        robot: robot.name.clone(),
        urdf: "urdf/climbot6d.urdf".into(),
        world: "route.toml".into(),
        seed: 1,
        climb: Some(written.climb.clone()),
        steps: plans.into_iter().map(|p| p.step).collect(),
    };
    let legs = ClimbLeg::from_plan(&routed, &file).expect("the route's legs");
    let cfg = SimConfig::default();
    let motion_s: f64 = file
        .steps
        .iter()
        .filter_map(|s| s.samples.last())
        .map(|s| s.t)
        .sum();
    eprintln!("route: {motion_s:.1} s of motion");
    g.bench_function("tower-6d bottom to top: physics verification", |b| {
        b.iter(|| {
            let never = |_k: usize| -> trussclimb::sim::climb::PlannerVerdict {
                Box::new(|_q: &[f64]| false)
            };
            let r = verify_climb(&robot, &routed, &legs, &never, &cfg, &mut |_| {
                std::ops::ControlFlow::Continue(())
            })
            .expect("a climb run");
            assert!(r.pass);
            black_box(r)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
