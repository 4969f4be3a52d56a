//! The numerical IK (damped least squares from many seeds) against the analytic IK of the
//! built-in robots: at random reachable poses it finds every analytic solution, and every
//! solution it returns reproduces the pose by forward kinematics.

mod common;

use rand::SeedableRng;
use trussclimb::robot::{Robot, joint_distance_inf};
use trussclimb::world::Gripper;

/// Random poses per robot and base.
const POSES: usize = 150;

fn check(name: &str) {
    let robot = Robot::builtin(name).unwrap();
    assert!(robot.has_analytic_ik());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut analytic_total, mut numeric_total, mut missed) = (0, 0, 0);
    for _ in 0..POSES {
        let q = common::random_q(&robot, &mut rng);
        for base in [Gripper::G1, Gripper::G2] {
            let target = robot.swing_pose(base, &q);
            let analytic = robot.ik_all(base, &target);
            let numeric = robot.ik_numeric(base, &target);
            for s in &numeric {
                let got = robot.swing_pose(base, s);
                assert!(
                    (got.translation.vector - target.translation.vector).norm() < 1e-6
                        && got.rotation.angle_to(&target.rotation) < 1e-6,
                    "{name}: a numerical solution {s:?} does not reproduce the pose"
                );
                assert!(robot.within_limits(s));
            }
            for a in &analytic {
                if !numeric.iter().any(|s| joint_distance_inf(s, a) < 1e-6) {
                    missed += 1;
                    eprintln!(
                        "{name} {base:?} q {q:?}: analytic solution {a:?} not found among {numeric:?}"
                    );
                }
            }
            analytic_total += analytic.len();
            numeric_total += numeric.len();
        }
    }
    assert!(analytic_total >= 2 * POSES, "{analytic_total}");
    eprintln!(
        "{name}: {analytic_total} analytic solutions, {numeric_total} numerical, {missed} missed"
    );
    assert_eq!(missed, 0);
}

#[test]
fn numerical_ik_finds_climbot5d_analytic_solutions() {
    check("climbot5d");
}

#[test]
fn numerical_ik_finds_climbot6d_analytic_solutions() {
    check("climbot6d");
}
