//! The simulated robot holds configurations under gravity, and its frames agree with the
//! robot module's independent forward kinematics for either base gripper.

use nalgebra::Isometry3;
use std::path::Path;
use trussclimb::robot::Robot;
use trussclimb::sim::{SimConfig, Simulation, verify};
use trussclimb::world::{Gripper, World};

mod common;
use common::random_q;

/// A horizontal pole along x at z = 1 with a grasp whose approach axis points along −y:
/// at q = 0 the robot sticks out horizontally, the worst gravity load on the T joints.
const WORLD: &str = r#"
name = "hold"
robot = "climbot5d"

[[poles]]
id = "H"
shape = "cylinder"
p0 = [-1.0, 0.0, 1.0]
dir = [1.0, 0.0, 0.0]
length = 2.0
size = 0.06

[[footholds]]
id = "B"
pole = "H"
t = 1.0
gamma_deg = 90.0
"#;

fn world() -> World {
    World::from_str(WORLD, "hold.toml", Path::new(".")).unwrap()
}

fn hold(robot: &Robot, base: Gripper, q: &[f64]) -> (f64, f64) {
    let world = world();
    let cfg = SimConfig::default();
    let mut sim = Simulation::new(robot, &world, base, 0, &cfg).unwrap();
    sim.set_configuration(q).unwrap();
    let frame = world.footholds[0].frame;
    let expected: Vec<Isometry3<f64>> = robot
        .link_poses(base, q)
        .iter()
        .map(|p| frame * p)
        .collect();
    let mut max_err: f64 = 0.0;
    let mut max_joint: f64 = 0.0;
    for _ in 0..1000 {
        sim.step(q, &vec![0.0; q.len()]).unwrap();
        for (a, b) in sim.link_poses().iter().zip(&expected) {
            max_err = max_err.max(verify::pose_error(a, b).0);
        }
        let qa = sim.joint_positions();
        for (a, b) in qa.iter().zip(q) {
            max_joint = max_joint.max((a - b).abs());
        }
        assert!(
            sim.contacts_this_step().is_empty(),
            "{:?}",
            sim.contacts_this_step()
        );
    }
    (max_err, max_joint)
}

#[test]
fn robot_held_under_gravity_for_one_second_tracks_within_2mm_on_every_link_frame() {
    let robot = Robot::builtin("climbot5d").unwrap();
    for q in [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [0.3, 0.9, -0.6, 0.4, -0.5],
        [0.0, 1.2, 0.8, -0.9, 0.2],
    ] {
        for base in [Gripper::G1, Gripper::G2] {
            let (pos, joint) = hold(&robot, base, &q);
            println!("{base:?} q={q:?}: max link-frame error {pos:.2e} m, joint {joint:.2e} rad");
            assert!(pos < 2e-3, "{base:?} {q:?}: {pos}");
        }
    }
}

#[test]
fn climbot6d_held_under_gravity_tracks_within_2mm_for_either_base() {
    let robot = Robot::builtin("climbot6d").unwrap();
    let q = [0.2, 0.7, -0.4, 0.5, 0.3, -0.2];
    for base in [Gripper::G1, Gripper::G2] {
        let (pos, joint) = hold(&robot, base, &q);
        println!("6d {base:?}: max link-frame error {pos:.2e} m, joint {joint:.2e} rad");
        assert!(pos < 2e-3, "{base:?}: {pos}");
    }
}

#[test]
fn planned_swing_pose_matches_rapiers_kinematics_and_the_robot_fk_for_random_q() {
    use rand::SeedableRng;
    let world = world();
    let frame = world.footholds[0].frame;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut worst: f64 = 0.0;
    for name in ["climbot5d", "climbot6d"] {
        let robot = Robot::builtin(name).unwrap();
        for base in [Gripper::G1, Gripper::G2] {
            let mut sim = Simulation::new(&robot, &world, base, 0, &SimConfig::default()).unwrap();
            for _ in 0..50 {
                let q = random_q(&robot, &mut rng);
                // Set kinematically: rapier's multibody FK places the bodies.
                sim.set_configuration(&q).unwrap();
                let planned = sim.swing_grasp_pose_at(&q).unwrap();
                let (dp, da) = verify::pose_error(&sim.swing_grasp_pose(), &planned);
                let swing = robot.grasp_link(base.other());
                let fk = frame * robot.link_poses(base, &q)[swing];
                let (fp, fa) = verify::pose_error(&fk, &planned);
                worst = worst.max(dp).max(fp);
                assert!(
                    dp < 2e-5 && da < 1e-4,
                    "{name} {base:?} {q:?}: {dp} m {da} rad"
                );
                assert!(
                    fp < 1e-9 && fa < 1e-9,
                    "{name} {base:?} {q:?}: {fp} m {fa} rad"
                );
            }
        }
    }
    println!("worst planned-pose difference {worst:.2e} m");
}
