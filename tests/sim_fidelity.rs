//! The simulation's geometric judge against independent references: a plan built to pass
//! 3 mm from a pole (by bisection on parry's exact distance between the URDF shapes, with the
//! robot module's forward kinematics) is reported at 3 mm, and on random configurations of
//! both robots in the paper worlds the planner's checker (5 mm margin) is never free where
//! rapier or parry sees a collision.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cell::RefCell;
use std::path::Path;
use std::time::Instant;
use trussclimb::collision::Checker;
use trussclimb::planfile::Sample;
use trussclimb::robot::Robot;
use trussclimb::sim::{SimConfig, Simulation, verify_samples};
use trussclimb::world::{Gripper, World};

mod common;
use common::{SWING_WORLD, load, pole_shape, robot_shapes, to_ppose};

/// The planner's safety margin in the CLI default, metres.
const MARGIN: f64 = 0.005;

fn swing(theta: f64, u: f64) -> Vec<f64> {
    vec![0.0, theta * u, 0.0, 0.0, 0.0]
}

#[test]
fn a_plan_passing_3mm_from_a_pole_passes_with_a_reported_clearance_of_3mm() {
    let world = World::from_str(SWING_WORLD, "swing.toml", Path::new(".")).unwrap();
    let robot = Robot::builtin("climbot5d").unwrap();
    let frame = world.footholds[0].frame;
    let shapes = robot_shapes(&robot);
    let x = world.pole_index("X").unwrap();
    let (pole, pole_pose) = pole_shape(&world.poles[x]);
    let pole_pose = to_ppose(&pole_pose);
    // Closest approach of any URDF shape to X over the swing 0 → θ (monotone in |θ|).
    let n = 400;
    let closest = |theta: f64| {
        let mut best = f64::INFINITY;
        for i in 0..=n {
            let poses = robot.link_poses(Gripper::G1, &swing(theta, i as f64 / n as f64));
            for (link, s, o) in &shapes {
                let p = to_ppose(&(frame * poses[*link] * o));
                let d = parry3d_f64::query::distance(&p, s.as_ref(), &pole_pose, pole.as_ref())
                    .unwrap();
                best = best.min(d.distance);
            }
        }
        best
    };
    let (mut lo, mut hi) = (0.0f64, -1.0f64); // closest(lo) > 3 mm > closest(hi)
    assert!(closest(lo) > 0.003 && closest(hi) < 0.003);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if closest(mid) > 0.003 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let theta = lo;
    let exact = closest(theta);
    assert!((exact - 0.003).abs() < 1e-5, "{exact}");

    let samples: Vec<Sample> = (0..=100)
        .map(|i| Sample {
            t: i as f64 / 100.0,
            q: swing(theta, i as f64 / 100.0),
        })
        .collect();
    let target =
        frame * robot.link_poses(Gripper::G1, &samples[100].q)[robot.grasp_link(Gripper::G2)];
    let checker = RefCell::new(Checker::new(&robot, &world, Gripper::G1, 0, MARGIN));
    let verdict = |q: &[f64]| checker.borrow_mut().in_collision(&robot, q);
    let mut sim = Simulation::new(&robot, &world, Gripper::G1, 0, &SimConfig::default()).unwrap();
    let report = verify_samples(&mut sim, "S", &samples, &target, &verdict, &mut |_| {}).unwrap();
    let on_x = report
        .clearance
        .per_pole
        .iter()
        .find(|p| p.name == "X")
        .unwrap()
        .min_m;
    println!(
        "t1 = {theta:.5} rad: exact closest approach {:.3} mm; sim min clearance {:.3} mm \
         (pole X {:.3} mm), contacts {}, near misses {} (min gap {:?}), cross-check {:?}, \
         tracking {:?}",
        exact * 1e3,
        report.clearance.min_m * 1e3,
        on_x * 1e3,
        report.contacts.len(),
        report.near_misses.len(),
        report.near_miss_min_gap_m,
        report.cross_check,
        report.tracking
    );
    assert!(report.pass, "{report:?}");
    assert!(report.contacts.is_empty(), "{:?}", report.contacts);
    assert_eq!(report.cross_check.unsafe_steps, 0);
    assert!(
        (report.clearance.min_m - 0.003).abs() <= 0.001,
        "{report:?}"
    );
    assert!((on_x - 0.003).abs() <= 0.001, "{on_x}");
}

/// Per robot, 20k random configurations within the joint limits for every distinct step base
/// of its paper world: set kinematically, one physics step holding them, then the planner's
/// verdict on the simulated configuration against rapier's contacts and parry's clearance.
#[test]
fn planner_free_is_physics_free_on_20k_random_configurations_per_step_base() {
    const PER_BASE: usize = 20_000;
    for name in ["paper-5d", "paper-6d"] {
        let (world, robot) = load(name);
        let mut bases: Vec<(Gripper, usize)> = world
            .steps
            .iter()
            .map(|s| (s.base_gripper, s.base))
            .collect();
        bases.sort_by_key(|&(g, f)| (g == Gripper::G2, f));
        bases.dedup();
        let cfg = SimConfig::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (mut free, mut both, mut unsafe_cases, mut conservative) = (0, 0, 0, 0);
        let (mut n_contact, mut n_negative) = (0, 0);
        let start = Instant::now();
        let zero = vec![0.0; robot.dof()];
        for &(base, fh) in &bases {
            let mut sim = Simulation::new(&robot, &world, base, fh, &cfg).unwrap();
            let mut checker = Checker::new(&robot, &world, base, fh, MARGIN);
            for _ in 0..PER_BASE {
                let q: Vec<f64> = robot
                    .joints
                    .iter()
                    .map(|j| rng.gen_range(j.lower..=j.upper))
                    .collect();
                sim.set_configuration(&q).unwrap();
                sim.step(&q, &zero).unwrap();
                let contact = !sim.contacts_this_step().is_empty();
                let negative = sim.clearance() <= 0.0;
                n_contact += contact as usize;
                n_negative += negative as usize;
                let physics = contact || negative;
                let planner = checker.in_collision(&robot, &sim.joint_positions());
                match (planner, physics) {
                    (false, false) => free += 1,
                    (true, true) => both += 1,
                    (false, true) => {
                        unsafe_cases += 1;
                        eprintln!(
                            "{name} base {base:?}@{fh}: planner free, physics not at {q:?}: {:?}, \
                             clearance {}",
                            sim.contacts_this_step(),
                            sim.clearance()
                        );
                    }
                    (true, false) => conservative += 1,
                }
            }
        }
        let total = PER_BASE * bases.len();
        println!(
            "{name}: {total} configurations over {} bases in {:.1} s: both free {free}, both \
             collision {both}, unsafe {unsafe_cases}, conservative {conservative} \
             (false-alarm rate {:.1} % of all, {:.1} % of planner collisions); rapier contact \
             {n_contact}, parry clearance <= 0 {n_negative}",
            bases.len(),
            start.elapsed().as_secs_f64(),
            100.0 * conservative as f64 / total as f64,
            100.0 * conservative as f64 / (conservative + both).max(1) as f64,
        );
        assert!(free > 0 && both > 0, "the sample must hold both verdicts");
        assert_eq!(unsafe_cases, 0);
    }
}
