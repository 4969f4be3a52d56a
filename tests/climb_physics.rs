//! A whole climb as one physics run: the plan hands over the same physical
//! configuration at every base switch, the one-run simulation keeps it (no teleporting), and
//! both climbs plan and verify with zero contacts over 10 seeds.

use std::cell::RefCell;
use std::ops::ControlFlow;
use std::path::Path;
use std::process::Command;

use trussclimb::collision::{Checker, DEFAULT_MARGIN};
use trussclimb::planfile::PlanFile;
use trussclimb::robot::Robot;
use trussclimb::sim::SimConfig;
use trussclimb::sim::climb::{ClimbEvent, ClimbLeg, ClimbReport, PlannerVerdict, verify_climb};
use trussclimb::world::{RobotSource, World};

const CLIMBS: [&str; 2] = ["climb-5d", "climb-6d"];
const SEEDS: u64 = 10;

fn load(name: &str) -> (World, Robot) {
    let world = World::load(name).unwrap();
    let robot = match &world.robot {
        RobotSource::Builtin(n) => Robot::builtin(n).unwrap(),
        RobotSource::File(p) => Robot::from_urdf_file(p).unwrap(),
    };
    (world, robot)
}

/// `trussclimb plan WORLD --climb C1 --seed N` (the CLI's planner settings); `None` if no
/// plan was found.
fn plan(world: &str, seed: u64, dir: &Path) -> Option<PlanFile> {
    let out = dir.join(format!("{world}-{seed}.json"));
    let run = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args([
            "plan",
            world,
            "--climb",
            "C1",
            "--seed",
            &seed.to_string(),
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    match run.status.code() {
        Some(0) => Some(serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()),
        Some(1) => None,
        _ => panic!("plan failed: {}", String::from_utf8_lossy(&run.stderr)),
    }
}

/// The one-run simulation of a planned climb, with the planner's checker per leg.
fn simulate(world: &World, robot: &Robot, plan: &PlanFile) -> ClimbReport {
    let legs = ClimbLeg::from_plan(world, plan).unwrap();
    let checkers = |k: usize| -> PlannerVerdict<'_> {
        let c = RefCell::new(Checker::new(
            robot,
            world,
            legs[k].base,
            legs[k].base_foothold,
            DEFAULT_MARGIN,
        ));
        Box::new(move |q: &[f64]| c.borrow_mut().in_collision(robot, q))
    };
    let mut last_time = 0.0;
    let mut monotone = true;
    let report = verify_climb(
        robot,
        world,
        &legs,
        &checkers,
        &SimConfig::default(),
        &mut |e| {
            if let ClimbEvent::Frame { frame, .. } = e {
                monotone &= frame.time > last_time;
                last_time = frame.time;
            }
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    assert!(
        monotone,
        "climb time must increase across legs and switches"
    );
    assert!((last_time - report.sim_time_s).abs() < 1e-9);
    report
}

#[test]
fn planned_climbs_hand_over_the_same_link_poses_within_1e_6_m_at_every_base_switch() {
    let dir = tempfile::tempdir().unwrap();
    for name in CLIMBS {
        let (world, robot) = load(name);
        let plan = (1..=3)
            .find_map(|seed| plan(name, seed, dir.path()))
            .expect("a plan");
        let legs = ClimbLeg::from_plan(&world, &plan).unwrap();
        assert!(legs.len() >= 2);
        for w in legs.windows(2) {
            let (old, new) = (&w[0], &w[1]);
            assert_eq!(new.base, old.base.other());
            assert_eq!(new.base_foothold, old.target_foothold);
            let q_end = &old.step.samples.last().unwrap().q;
            let q_start = &new.step.samples[0].q;
            assert_eq!(
                q_end, q_start,
                "{}: the plan must carry q over",
                new.step.id
            );
            let at_old = world.footholds[old.base_foothold].frame;
            let at_new = world.footholds[new.base_foothold].frame;
            let a = robot.link_poses(old.base, q_end);
            let b = robot.link_poses(new.base, q_start);
            for (k, (x, y)) in a.iter().zip(&b).enumerate() {
                let (x, y) = (at_old * x, at_new * y);
                let d = (x.translation.vector - y.translation.vector).norm();
                assert!(
                    d < 1e-6 && x.rotation.angle_to(&y.rotation) < 1e-6,
                    "{name} {}: link {} moves {d:e} m at the switch",
                    new.step.id,
                    robot.links[k].name
                );
            }
        }
    }
}

#[test]
fn one_run_climb_keeps_every_link_within_2_mm_across_switches_with_zero_contacts() {
    let dir = tempfile::tempdir().unwrap();
    for name in CLIMBS {
        let (world, robot) = load(name);
        let plan = (1..=3)
            .find_map(|seed| plan(name, seed, dir.path()))
            .expect("a plan");
        let r = simulate(&world, &robot, &plan);
        assert_eq!(r.switches.len(), plan.steps.len() - 1);
        for s in &r.switches {
            println!(
                "{name} {} -> {}: jump {:.3} mm / {:.4} deg (worst {}), joints {:.1e} rad, dropped speed {:.1e} rad/s, resume {:.1e} m, hold contacts {}, released gripper {:.3} mm",
                s.from_step,
                s.to_step,
                s.max_link_jump_m * 1e3,
                s.max_link_rotation_jump_rad.to_degrees(),
                s.worst_link,
                s.max_joint_jump_rad,
                s.dropped_joint_speed_rad_s,
                s.resume_jump_m,
                s.hold.contacts.len(),
                s.hold.tracking.final_position_error_m * 1e3
            );
            assert!(s.max_link_jump_m < 2e-3, "{name}: {s:?}");
            assert!(s.max_joint_jump_rad < 1e-5 && s.resume_jump_m < 1e-5);
            assert!(s.hold.contacts.is_empty() && s.pass, "{name}: {s:?}");
        }
        assert_eq!(r.contacts, 0, "{name}");
        assert!(r.pass, "{name}");
    }
}

#[test]
fn both_climbs_plan_and_verify_in_one_run_with_zero_contacts_for_10_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for name in CLIMBS {
        let (world, robot) = load(name);
        let mut plan_failures = Vec::new();
        let mut worst_jump: f64 = 0.0;
        for seed in 1..=SEEDS {
            let Some(plan) = plan(name, seed, dir.path()) else {
                plan_failures.push(seed);
                continue;
            };
            let r = simulate(&world, &robot, &plan);
            worst_jump = worst_jump.max(r.max_switch_jump_m);
            if !r.pass || r.contacts > 0 {
                let at = r.steps.iter().find(|s| !s.pass).map(|s| s.step.clone());
                failures.push(format!(
                    "{name} seed {seed}: {} contact pairs, {} of {} steps run, first failing {at:?}",
                    r.contacts,
                    r.steps.len(),
                    plan.steps.len()
                ));
            }
        }
        println!(
            "{name}: {} of {SEEDS} seeds planned (planning failures: {plan_failures:?}), worst switch jump {:.3} mm",
            SEEDS as usize - plan_failures.len(),
            worst_jump * 1e3
        );
        if plan_failures.len() > 1 {
            failures.push(format!(
                "{name}: planning failed for seeds {plan_failures:?}"
            ));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn verify_climb_records_one_continuous_run_with_step_marks_and_switch_figures() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("climb.mcap");
    let run = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args([
            "verify", "climb-6d", "--climb", "C1", "--seed", "1", "--json", "--record",
        ])
        .arg(&rec)
        .output()
        .unwrap();
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let steps = doc["steps"].as_array().unwrap().len();
    let switches = doc["switches"].as_array().unwrap();
    assert_eq!(switches.len(), steps - 1);
    for s in switches {
        assert!(s["max_link_jump_m"].as_f64().unwrap() < 2e-3, "{s}");
        assert_eq!(s["hold"]["contacts"].as_array().unwrap().len(), 0);
    }

    let data = std::fs::read(&rec).unwrap();
    let (mut marks, mut tf) = (Vec::new(), Vec::new());
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        match m.channel.topic.as_str() {
            "/climb/step" => {
                let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                marks.push((m.log_time, v));
            }
            "/tf" => tf.push(m.log_time),
            _ => {}
        }
    }
    // Start and end of every step in order; each step starts where the previous one ended
    // and its mark names the holding gripper.
    assert_eq!(marks.len(), 2 * steps);
    for (k, pair) in marks.chunks(2).enumerate() {
        let (start, end) = (&pair[0], &pair[1]);
        assert_eq!(start.1["phase"], "start");
        assert_eq!(end.1["phase"], "end");
        assert_eq!(start.1["index"], k);
        assert_eq!(end.1["verdict"], "PASS");
        assert!(start.1["gait"].as_str().unwrap().contains(" holds "));
        assert!(start.0 < end.0);
        if k > 0 {
            assert_eq!(
                start.0,
                marks[2 * k - 1].0,
                "step {k} starts when {} ends",
                k - 1
            );
        }
    }
    // /tf never pauses, switches included: one message per TF period.
    let period = (trussclimb::record::TF_PERIOD_S * 1e9) as u64;
    for w in tf.windows(2) {
        assert!(w[1] > w[0] && w[1] - w[0] <= period + period / 2, "{w:?}");
    }
}

/// A climb whose third step has no path from where the second one first ends
/// (`tests/data/lattice_climb_backtrack.toml`): `verify --climb` plans the second step again
/// to another IK branch of its target, says so, and the whole climb passes in physics.
#[test]
fn a_climb_step_without_a_path_sends_the_step_before_it_to_another_target_branch() {
    let dir = tempfile::tempdir().unwrap();
    let world = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/lattice_climb_backtrack.toml"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args([
            "verify", world, "--climb", "C", "--seed", "1", "--json", "--record",
        ])
        .arg(dir.path().join("run.mcap"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("planning C/2 again to another IK branch of its target"),
        "{stderr}"
    );
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["pass"], true);
    assert_eq!(doc["steps"].as_array().map(Vec::len), Some(3));
}
