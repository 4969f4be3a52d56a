//! Every step the planner produces for the paper worlds passes in physics: no contact, no
//! parry clearance ≤ 0, no step where the planner's checker was free and physics was not,
//! and the swinging gripper settles on its target foothold. Both robots, both base grippers
//! (S2 and C1-2 hold the truss with g2), 20 seeds per step.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::cell::RefCell;
use std::time::Instant;
use trussclimb::collision::Checker;
use trussclimb::plan::{PlanOptions, StepRequest, plan_step};
use trussclimb::robot::Robot;
use trussclimb::sim::{SimConfig, verify_step};
use trussclimb::world::{RobotSource, World};

const SEEDS: u64 = 20;

fn check_world(name: &str) {
    let world = World::load(name).unwrap();
    let robot = match &world.robot {
        RobotSource::Builtin(n) => Robot::builtin(n).unwrap(),
        RobotSource::File(p) => Robot::from_urdf_file(p).unwrap(),
    };
    let opts = PlanOptions::default();
    let cfg = SimConfig::default();
    let (mut planned, mut unplanned) = (0, 0);
    let mut failures = Vec::new();
    let (mut plan_s, mut sim_s, mut sim_time) = (0.0, 0.0, 0.0);
    for step in &world.steps {
        let req = StepRequest::from_step(step);
        let (mut min_clearance, mut max_grasp, mut max_final) = (f64::INFINITY, 0.0f64, 0.0f64);
        let mut step_planned = 0;
        for seed in 0..SEEDS {
            let t = Instant::now();
            let plan = plan_step(
                &robot,
                &world,
                &req,
                &opts,
                &mut ChaCha8Rng::seed_from_u64(seed),
            );
            plan_s += t.elapsed().as_secs_f64();
            let Ok(plan) = plan else {
                unplanned += 1;
                continue;
            };
            planned += 1;
            step_planned += 1;
            let checker = RefCell::new(Checker::new(
                &robot,
                &world,
                step.base_gripper,
                step.base,
                opts.margin,
            ));
            let verdict = |q: &[f64]| checker.borrow_mut().in_collision(&robot, q);
            let t = Instant::now();
            let r = verify_step(
                &robot,
                &world,
                &plan.step,
                step.base_gripper,
                step.base,
                step.to,
                &verdict,
                &cfg,
                &mut |_| {},
            )
            .unwrap();
            sim_s += t.elapsed().as_secs_f64();
            sim_time += r.sim_time_s;
            min_clearance = min_clearance.min(r.clearance.min_m);
            max_grasp = max_grasp.max(r.tracking.max_grasp_position_error_m);
            max_final = max_final.max(r.tracking.final_position_error_m);
            if !r.pass {
                failures.push(format!(
                    "{name} {} seed {seed}: contacts {:?}, clearance {:.4} m, cross-check {:?}, \
                     tracking {:?}",
                    step.id, r.contacts, r.clearance.min_m, r.cross_check, r.tracking
                ));
            }
        }
        println!(
            "{name} {} ({:?} base): {step_planned}/{SEEDS} planned; min clearance {:.1} mm, \
             max grasp tracking error {:.2} mm, max final error {:.2} mm",
            step.id,
            step.base_gripper,
            min_clearance * 1e3,
            max_grasp * 1e3,
            max_final * 1e3
        );
    }
    println!(
        "{name}: {planned} planned steps verified ({unplanned} seeds did not plan); planning \
         {plan_s:.1} s, simulating {sim_time:.1} s took {sim_s:.1} s ({:.0}x real time)",
        sim_time / sim_s
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(planned > 0);
}

#[test]
fn every_planned_paper_5d_step_passes_physics_for_20_seeds() {
    check_world("paper-5d");
}

#[test]
fn every_planned_paper_6d_step_passes_physics_for_20_seeds() {
    check_world("paper-6d");
}
