//! Climb planning through the library (`plan::climb`): the backtrack to another IK branch of
//! the step before a dead end, and the task→joint space fallback.

use trussclimb::plan::climb::{self, Warning, Warnings};
use trussclimb::plan::{PlanOptions, SpaceKind, StepPlan, StepRequest};
use trussclimb::robot::Robot;
use trussclimb::world::{RobotSource, World};

fn load(path: &str) -> (World, Robot) {
    let world = World::load(&format!("{}/{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let robot = match &world.robot {
        RobotSource::Builtin(n) => Robot::builtin(n).unwrap(),
        RobotSource::File(p) => Robot::from_urdf_file(p).unwrap(),
    };
    (world, robot)
}

/// Each step of a chained plan starts exactly where the one before it ends.
fn assert_chained(plans: &[StepPlan]) {
    for w in plans.windows(2) {
        let end = &w[0].step.samples.last().unwrap().q;
        let start = &w[1].step.samples.first().unwrap().q;
        assert_eq!(end, start, "{} → {}", w[0].step.id, w[1].step.id);
    }
}

/// The third step of climb C has no path from where the second one first ends: the second
/// step is planned again to another IK branch of its target, and the climb completes.
#[test]
fn a_climb_step_without_a_path_sends_the_step_before_it_to_another_target_branch() {
    let (world, robot) = load("tests/data/lattice_climb_backtrack.toml");
    let c = world.climb("C").unwrap();
    world.check_sequence(c).unwrap();
    let reqs = climb::requests(c);
    let mut warnings = Warnings::default();
    let opts = PlanOptions::default();
    let plans = climb::plan_steps(&world, &robot, &reqs, true, &opts, 1, &mut warnings).unwrap();
    assert_eq!(plans.len(), 3);
    assert!(
        warnings.0.contains(&Warning::Backtrack {
            step: "C/3".into(),
            previous: "C/2".into(),
        }),
        "{:?}",
        warnings.0
    );
    assert_chained(&plans);

    // Planned on its own from the second step's first end, the third step finds no path:
    // the backtrack is what made the climb.
    let first = climb::plan_steps(
        &world,
        &robot,
        &reqs[..2],
        true,
        &opts,
        1,
        &mut Warnings::default(),
    )
    .unwrap();
    let mut third = reqs[2].clone();
    third.start_q = Some(first[1].step.samples.last().unwrap().q.clone());
    let alone = climb::plan_step_in_either_space(
        &world,
        &robot,
        &third,
        &opts,
        1,
        2,
        &mut Warnings::default(),
    );
    assert!(alone.is_err());
}

/// A step the task-space planner cannot connect is planned in joint space instead, with a
/// warning naming it.
#[test]
fn a_task_space_dead_end_falls_back_to_joint_space() {
    let (world, robot) = load("tests/data/task_space_dead_end.toml");
    let reqs: Vec<StepRequest> = world.steps.iter().map(StepRequest::from_step).collect();
    let mut warnings = Warnings::default();
    let opts = PlanOptions::default();
    assert_eq!(opts.space, SpaceKind::Task);
    let plans = climb::plan_steps(&world, &robot, &reqs, false, &opts, 1, &mut warnings).unwrap();
    assert_eq!(plans.len(), reqs.len());
    let fell_back: Vec<_> = plans
        .iter()
        .filter(|p| p.space == SpaceKind::Joint)
        .map(|p| p.step.id.clone())
        .collect();
    assert!(!fell_back.is_empty());
    for id in fell_back {
        assert!(
            warnings
                .0
                .contains(&Warning::JointSpaceFallback { step: id.clone() }),
            "{id}: {:?}",
            warnings.0
        );
    }
}

/// With the fallback's joint space requested outright, nothing falls back.
#[test]
fn a_joint_space_plan_has_no_fallback() {
    let (world, robot) = load("tests/data/task_space_dead_end.toml");
    let reqs: Vec<StepRequest> = world.steps.iter().map(StepRequest::from_step).collect();
    let mut warnings = Warnings::default();
    let opts = PlanOptions {
        space: SpaceKind::Joint,
        ..PlanOptions::default()
    };
    climb::plan_steps(&world, &robot, &reqs, false, &opts, 1, &mut warnings).unwrap();
    assert!(
        !warnings
            .0
            .iter()
            .any(|w| matches!(w, Warning::JointSpaceFallback { .. })),
        "{:?}",
        warnings.0
    );
}
