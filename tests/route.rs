//! Routes (`trussclimb::route`): the lazy search against an exhaustive one that plans every
//! move, reproduction as the climb of the world it writes, determinism, and the new climb
//! rule in physics.

mod common;

use std::path::Path;

use nalgebra::{Unit, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trussclimb::collision::grips::GripOptions;
use trussclimb::plan::PlanOptions;
use trussclimb::plan::climb::{self, Warnings};
use trussclimb::robot::Robot;
use trussclimb::route::{self, Goal, Mode, Problem, RouteError};
use trussclimb::world::{World, grasp_rotation};

/// γ (degrees) at which a grasp on a pole along `dir` has its approach axis along `out`.
fn gamma_facing(dir: Vector3<f64>, out: Vector3<f64>) -> f64 {
    let n = Unit::new_normalize(dir);
    let r0 = grasp_rotation(&n, 0.0);
    (-out.dot(&(r0 * Vector3::y())))
        .atan2(out.dot(&(r0 * Vector3::z())))
        .to_degrees()
}

/// A planar ladder of `panels` panels in the plane x = 0 (the robot outside it, on −x):
/// two legs of cylinders split at every level, a square rung at every level and a square
/// diagonal per panel (zig-zag), and a bar in front of it; random panel heights, width,
/// member sizes and bar. Footholds:
/// `S_B` on the first leg member at 0.3 m, and `S_A` options `A<k>` above it.
fn ladder(rng: &mut ChaCha8Rng, robot: &str, panels: usize) -> String {
    let width = rng.gen_range(0.5..0.75);
    let mut z = vec![0.0];
    for _ in 0..panels {
        let h = rng.gen_range(0.55..0.8);
        z.push(z.last().unwrap() + h);
    }
    let mut t = format!("name = \"ladder\"\nrobot = \"{robot}\"\n");
    for (k, zk) in z.iter().enumerate() {
        for (side, y) in [("A", -width / 2.0), ("B", width / 2.0)] {
            t += &format!("[[nodes]]\nid = \"N{side}{k}\"\np = [0.0, {y}, {zk}]\n");
        }
    }
    let roll = |rng: &mut ChaCha8Rng| {
        if robot == "climbot5d" {
            90.0 * rng.gen_range(0..4) as f64
        } else {
            rng.gen_range(0.0..90.0)
        }
    };
    let member = |t: &mut String,
                  id: String,
                  a: String,
                  b: String,
                  square: bool,
                  rng: &mut ChaCha8Rng| {
        let size = if square {
            rng.gen_range(0.045..0.06)
        } else {
            rng.gen_range(0.055..0.065)
        };
        *t += &format!(
            "[[members]]\nid = \"{id}\"\nfrom = \"{a}\"\nto = \"{b}\"\nshape = \"{}\"\nsize = {size}\n",
            if square { "square" } else { "cylinder" }
        );
        if square {
            *t += &format!("roll_deg = {}\n", roll(rng));
        }
    };
    for k in 0..panels {
        for side in ["A", "B"] {
            member(
                &mut t,
                format!("L{side}{k}"),
                format!("N{side}{k}"),
                format!("N{side}{}", k + 1),
                false,
                rng,
            );
        }
        let (a, b) = if k % 2 == 0 { ("A", "B") } else { ("B", "A") };
        member(
            &mut t,
            format!("D{k}"),
            format!("N{a}{k}"),
            format!("N{b}{}", k + 1),
            true,
            rng,
        );
    }
    for k in 0..=panels {
        member(
            &mut t,
            format!("R{k}"),
            format!("NA{k}"),
            format!("NB{k}"),
            true,
            rng,
        );
    }
    // A bar in front of the ladder, where the swinging gripper passes.
    let (bx, bz) = (rng.gen_range(-0.55..-0.35), rng.gen_range(0.4..1.2));
    t += &format!(
        "[[poles]]\nid = \"BAR\"\nshape = \"cylinder\"\np0 = [{bx}, {}, {bz}]\ndir = [0.0, 1.0, 0.0]\nlength = {}\nsize = 0.05\n",
        -width / 2.0 - 0.2,
        width + 0.4
    );
    let g = gamma_facing(Vector3::z(), -Vector3::x());
    t += &format!("[[footholds]]\nid = \"S_B\"\npole = \"LA0\"\nt = 0.3\ngamma_deg = {g}\n");
    // Options for S_A: 0.3 to 0.6 m above S_B on leg A, clear of the node, both flips.
    let mut k = 0;
    for dz in [0.3, 0.4, 0.5, 0.6] {
        let at = 0.3 + dz;
        let (pole, t_at) = if at < z[1] - 0.12 {
            ("LA0", at)
        } else if at > z[1] + 0.12 {
            ("LA1", at - z[1])
        } else {
            continue;
        };
        for flip in [false, true] {
            let gf = gamma_facing(
                if flip { -Vector3::z() } else { Vector3::z() },
                -Vector3::x(),
            );
            t += &format!(
                "[[footholds]]\nid = \"A{k}\"\npole = \"{pole}\"\nt = {t_at}\ngamma_deg = {gf}\nflip = {flip}\n"
            );
            k += 1;
        }
    }
    t
}

/// Coarse grasps and short searches: the exhaustive reference plans every move it meets.
fn small_options() -> (PlanOptions, GripOptions) {
    let mut opts = PlanOptions::default();
    opts.rrt.max_iterations = 1500;
    let grips = GripOptions {
        spacing: 0.25,
        gamma_step_deg: 180.0,
        margin: opts.margin,
    };
    (opts, grips)
}

fn problem<'a>(
    world: &'a World,
    robot: &'a Robot,
    start: [usize; 2],
    goal: Goal,
    max_moves: usize,
) -> Problem<'a> {
    let (opts, grips) = small_options();
    Problem {
        world,
        robot,
        start,
        first_base: None,
        goal,
        max_moves,
        max_states: 200_000,
        opts,
        grips,
        seed: 3,
    }
}

/// The first start option (S_A candidates) that is a state of the robot.
fn start_of(world: &World, robot: &Robot, goal: Goal) -> Option<[usize; 2]> {
    let b = world.foothold_index("S_B")?;
    (0..8).find_map(|k| {
        let a = world.foothold_index(&format!("A{k}"))?;
        let p = problem(world, robot, [a, b], goal, 3);
        match route::prepare(&p) {
            Err(RouteError::Input(_)) => None,
            _ => Some([a, b]),
        }
    })
}

/// The lazy route has exactly as many moves as the exhaustive search, which plans every move
/// out of every state it expands (no cheap tests, no heuristic), over generated ladders of
/// at most 30 members for both robots; and where one finds none, neither does the other.
#[test]
fn the_lazy_route_has_as_few_moves_as_an_exhaustive_search() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut compared = 0;
    let mut with_route = 0;
    let mut replanned = 0;
    for case in 0..22 {
        let robot_name = if case % 2 == 0 {
            "climbot6d"
        } else {
            "climbot5d"
        };
        let text = ladder(&mut rng, robot_name, 2 + case % 3);
        let world = World::from_str(&text, "ladder.toml", Path::new(".")).unwrap();
        assert!(world.poles.len() <= 30);
        let robot = Robot::builtin(robot_name).unwrap();
        let goal_pole = world
            .pole_index(if case % 4 < 2 { "R1" } else { "LB1" })
            .unwrap();
        let goal = Goal::Member {
            pole: goal_pole,
            t0: 0.0,
            t1: world.poles[goal_pole].length,
        };
        let Some(start) = start_of(&world, &robot, goal) else {
            continue;
        };
        let mut p = problem(&world, &robot, start, goal, 2);
        if case % 3 == 2 {
            // A starved planner: many moves fail to plan, and the lazy search must replan.
            p.opts.rrt.max_iterations = 25;
            p.opts.rrt.max_nodes = 12;
        }
        let t0 = std::time::Instant::now();
        let lazy = route::prepare(&p).and_then(|mut s| Ok(s.run(Mode::Lazy, &mut ())?));
        let t1 = std::time::Instant::now();
        let full = route::prepare(&p).and_then(|mut s| Ok(s.run(Mode::Exhaustive, &mut ())?));
        eprintln!(
            "case {case} {robot_name} {} members: lazy {:?} in {:.2?}, exhaustive {:?} in {:.2?}",
            world.poles.len(),
            lazy.as_ref()
                .map(|r| (r.moves.len(), r.stats.full_evaluations)),
            t1 - t0,
            full.as_ref()
                .map(|r| (r.moves.len(), r.stats.full_evaluations)),
            t1.elapsed()
        );
        match (&lazy, &full) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.moves.len(), b.moves.len(), "case {case}");
                assert!(b.stats.full_evaluations >= a.stats.full_evaluations);
                replanned += usize::from(a.stats.full_failed > 0);
                with_route += 1;
            }
            (Err(RouteError::NoRoute(_)), Err(RouteError::NoRoute(_))) => {}
            _ => panic!(
                "case {case}: lazy {:?} vs exhaustive {:?}",
                lazy.map(|r| r.moves.len()),
                full.map(|r| r.moves.len())
            ),
        }
        compared += 1;
    }
    assert!(compared >= 20, "{compared} trusses compared");
    assert!(with_route >= 15, "{with_route} of {compared} with a route");
    assert!(
        replanned >= 2,
        "{replanned} lazy searches met a move that failed to plan"
    );
}

fn tower() -> (World, Robot) {
    common::load(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("worlds/tower-6d.toml")
            .to_str()
            .unwrap(),
    )
}

/// The world a route writes holds it as the climb ROUTE: planning that climb as `plan
/// --climb ROUTE` does gives the route's samples bit for bit; and the same seed gives the
/// same route.
#[test]
fn a_route_is_reproduced_by_the_climb_of_its_world_and_by_its_seed() {
    let (world, robot) = tower();
    let fh = |id: &str| world.foothold_index(id).unwrap();
    let goal_pole = world.pole_index("LB3").unwrap();
    let p = Problem {
        world: &world,
        robot: &robot,
        start: [fh("S_A"), fh("S_B")],
        first_base: None,
        goal: Goal::Member {
            pole: goal_pole,
            t0: 0.0,
            t1: world.poles[goal_pole].length,
        },
        max_moves: 20,
        max_states: 200_000,
        opts: PlanOptions::default(),
        grips: GripOptions::default(),
        seed: 5,
    };
    let (route, written) = route::find(&p, &mut ()).unwrap();
    assert!(route.moves.len() >= 3, "{} moves", route.moves.len());
    let again = route::find(&p, &mut ()).unwrap().0;
    let samples = |r: &route::Route| -> Vec<Vec<f64>> {
        r.moves
            .iter()
            .flat_map(|m| m.plan.step.samples.iter().map(|s| s.q.clone()))
            .collect()
    };
    assert_eq!(samples(&route), samples(&again));
    assert_eq!(written.text, route::find(&p, &mut ()).unwrap().1.text);

    let routed = World::from_str(
        &written.text,
        "route.toml",
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("worlds")
            .as_path(),
    )
    .unwrap();
    let c = routed.climb(&written.climb).unwrap();
    routed.check_sequence(c).unwrap();
    let reqs = climb::requests(c);
    let plans = climb::plan_steps(
        &routed,
        &robot,
        &reqs,
        true,
        &p.opts,
        p.seed,
        &mut Warnings::default(),
    )
    .unwrap();
    assert_eq!(plans.len(), route.moves.len());
    for (a, b) in plans.iter().zip(&route.moves) {
        assert_eq!(a.step.samples, b.plan.step.samples);
        assert_eq!(a.step.base_link, b.plan.step.base_link);
    }
}
