//! Each gait on a small world, for both robots: the step is classified as that gait, plans,
//! and passes in physics (zero contacts, target reached).

use std::cell::RefCell;
use std::path::Path;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use trussclimb::collision::{Checker, DEFAULT_MARGIN};
use trussclimb::plan::gait::{Gait, classify};
use trussclimb::plan::{PlanOptions, StepRequest, plan_step};
use trussclimb::robot::Robot;
use trussclimb::sim::SimConfig;
use trussclimb::sim::verify::verify_step;
use trussclimb::world::{Gripper, World};

/// A vertical pole A with footholds at t = 1.05, 1.35, 1.5, 1.6, 1.95 (TOP turned by `to_extra`),
/// a second vertical pole 0.8 m behind the robot as a distractor, and one step.
fn world(robot: &str, base: &str, from: &str, to: &str, to_extra: &str) -> World {
    let text = format!(
        r#"
name = "gaits"
robot = "{robot}"

[[poles]]
id = "A"
shape = "cylinder"
p0 = [0.0, 0.0, 0.0]
dir = [0.0, 0.0, 1.0]
length = 3.0
size = 0.06

[[poles]]
id = "B"
shape = "square"
p0 = [-0.9, 0.4, 0.0]
dir = [0.0, 0.0, 1.0]
length = 3.0
size = 0.06
roll_deg = 30.0

[[footholds]]
id = "LOW"
pole = "A"
t = 1.05
gamma_deg = 0.0

[[footholds]]
id = "MID"
pole = "A"
t = 1.5
gamma_deg = 0.0

[[footholds]]
id = "HIGH"
pole = "A"
t = 1.95
gamma_deg = 0.0

[[footholds]]
id = "Q1"
pole = "A"
t = 1.35
gamma_deg = 0.0

[[footholds]]
id = "Q2"
pole = "A"
t = 1.6
gamma_deg = 0.0

[[footholds]]
id = "TOP"
pole = "A"
t = 1.95
{to_extra}

[[steps]]
id = "S"
base = "{base}"
from = "{from}"
to = "{to}"
"#
    );
    World::from_str(&text, "gaits.toml", Path::new(".")).unwrap()
}

/// `gamma_deg`/`flip` of a foothold at HIGH whose frame is LOW's turned by π about MID's z.
fn turned_foothold(robot: &str) -> String {
    for flip in [false, true] {
        for gamma in [0.0, 90.0, 180.0, 270.0] {
            let extra = format!("gamma_deg = {gamma}\nflip = {flip}");
            let w = world(robot, "MID", "LOW", "TOP", &extra);
            let f = |id: &str| w.footholds[w.foothold_index(id).unwrap()].frame;
            if classify(&f("MID"), &f("LOW"), &f("TOP")) == Gait::TurningAround {
                let (zl, zt) = (
                    f("LOW").rotation * Vector3::z(),
                    f("TOP").rotation * Vector3::z(),
                );
                if (zl - zt).norm() < 1e-9 {
                    return extra;
                }
            }
        }
    }
    panic!("no turned foothold");
}

fn gait_plans_and_passes(robot_name: &str, gait: Gait) {
    let robot = Robot::builtin(robot_name).unwrap();
    let plain = "gamma_deg = 0.0";
    let w = match gait {
        // The base at an end: the swing moves from just above the base to further up (two
        // grippers with the same approach reach at most about 0.55 m apart).
        Gait::Inchworm => world(robot_name, "LOW", "Q1", "Q2", plain),
        Gait::FlippingOver => world(robot_name, "MID", "LOW", "HIGH", plain),
        Gait::TurningAround => world(
            robot_name,
            "MID",
            "LOW",
            "TOP",
            &turned_foothold(robot_name),
        ),
    };
    let step = &w.steps[0];
    let f = |i: usize| w.footholds[i].frame;
    assert_eq!(classify(&f(step.base), &f(step.from), &f(step.to)), gait);
    for base in [Gripper::G1, Gripper::G2] {
        let req = StepRequest {
            base,
            ..StepRequest::from_step(step)
        };
        let plan = plan_step(
            &robot,
            &w,
            &req,
            &PlanOptions::default(),
            &mut ChaCha8Rng::seed_from_u64(1),
        )
        .unwrap_or_else(|e| panic!("{robot_name} {gait:?} base {base:?}: {e}"));
        let checker = RefCell::new(Checker::new(&robot, &w, base, step.base, DEFAULT_MARGIN));
        let verdict = |q: &[f64]| checker.borrow_mut().in_collision(&robot, q);
        let report = verify_step(
            &robot,
            &w,
            &plan.step,
            base,
            step.base,
            step.to,
            &verdict,
            &SimConfig::default(),
            &mut |_| {},
        )
        .unwrap();
        assert!(
            report.pass && report.contacts.is_empty(),
            "{robot_name} {gait:?} base {base:?}: {:?}",
            report.contacts
        );
    }
}

#[test]
fn inchworm_step_plans_and_passes_for_both_robots_and_bases() {
    gait_plans_and_passes("climbot5d", Gait::Inchworm);
    gait_plans_and_passes("climbot6d", Gait::Inchworm);
}

#[test]
fn flipping_over_step_plans_and_passes_for_both_robots_and_bases() {
    gait_plans_and_passes("climbot5d", Gait::FlippingOver);
    gait_plans_and_passes("climbot6d", Gait::FlippingOver);
}

#[test]
fn turning_around_step_plans_and_passes_for_both_robots_and_bases() {
    gait_plans_and_passes("climbot5d", Gait::TurningAround);
    gait_plans_and_passes("climbot6d", Gait::TurningAround);
}
