//! Fault injection and clean runs: rapier's narrow phase and parry's exact distances name the
//! link and pole that touch, stay silent on a clear trajectory, catch a base gripper placed
//! into a second pole, and repeat bit for bit.

use std::path::Path;
mod common;
use common::SWING_WORLD;
use trussclimb::planfile::Sample;
use trussclimb::robot::Robot;
use trussclimb::sim::{Other, SimConfig, Simulation, VerifyReport, verify_samples};
use trussclimb::world::{Gripper, World};

fn run(world_text: &str, t1_end: f64, duration: f64) -> (VerifyReport, Vec<f64>) {
    let world = World::from_str(world_text, "swing.toml", Path::new(".")).unwrap();
    let robot = Robot::builtin("climbot5d").unwrap();
    let n = 100;
    let samples: Vec<Sample> = (0..=n)
        .map(|i| {
            let u = i as f64 / n as f64;
            Sample {
                t: u * duration,
                q: vec![0.0, t1_end * u, 0.0, 0.0, 0.0],
            }
        })
        .collect();
    let frame = world.footholds[0].frame;
    let target = frame * robot.link_poses(Gripper::G1, &samples[n].q)[7];
    let cfg = SimConfig {
        settle_s: 0.2,
        ..SimConfig::default()
    };
    let mut sim = Simulation::new(&robot, &world, Gripper::G1, 0, &cfg).unwrap();
    let report = verify_samples(&mut sim, "S", &samples, &target, &|_| false, &mut |_| {}).unwrap();
    (report, sim.joint_positions())
}

#[test]
fn swinging_a_link_through_a_pole_reports_that_link_and_pole_and_an_unsafe_disagreement() {
    let (report, _) = run(SWING_WORLD, -1.0, 1.0);
    println!(
        "{}",
        serde_json::to_string_pretty(&report.contacts).unwrap()
    );
    let hit = report
        .contacts
        .iter()
        .find(|c| c.other == Other::Pole("X".into()))
        .expect("a contact with pole X");
    // The pole lies 0.5 m from the t1 axis: on m3 (0.30..0.60 m from t1).
    assert_eq!(hit.link, "m3");
    assert!(hit.first_time > 0.3 && hit.first_time < 0.6, "{hit:?}");
    assert!(
        report
            .contacts
            .iter()
            .all(|c| c.other == Other::Pole("X".into()))
    );
    assert!(report.cross_check.unsafe_steps > 0);
    assert!(!report.pass);
    // parry agrees: the link came within a few millimetres of pole X or into it.
    let x = report
        .clearance
        .per_pole
        .iter()
        .find(|p| p.name == "X")
        .unwrap();
    assert!(x.min_m < 2e-3, "{x:?}");
}

#[test]
fn a_trajectory_that_stays_clear_gives_no_contact_and_passes() {
    let (report, _) = run(SWING_WORLD, 0.5, 1.0);
    println!(
        "clear run: rtf {:.0}x, wall {:.3} s for {:.2} s, min clearance {:.3} m, tracking {:?}",
        report.realtime_factor,
        report.wall_time_s,
        report.sim_time_s,
        report.clearance.min_m,
        report.tracking
    );
    assert!(report.contacts.is_empty(), "{:?}", report.contacts);
    assert_eq!(report.cross_check.unsafe_steps, 0);
    assert!(report.clearance.min_m > 0.05);
    assert!(report.pass, "{report:?}");
}

#[test]
fn a_base_gripper_placed_into_a_second_pole_gives_a_contact() {
    // Pole Y runs vertically through the base gripper's palm (0.09 m from the grasp centre
    // along its approach axis, −y).
    let world = format!(
        "{SWING_WORLD}\n[[poles]]\nid = \"Y\"\nshape = \"cylinder\"\np0 = [0.0, -0.09, 0.5]\n\
         dir = [0.0, 0.0, 1.0]\nlength = 1.0\nsize = 0.03\n"
    );
    let (report, _) = run(&world, 0.0, 0.1);
    let hit = report
        .contacts
        .iter()
        .find(|c| c.other == Other::Pole("Y".into()))
        .expect("a contact with pole Y");
    assert_eq!(hit.link, "g1");
    assert!(hit.max_depth_m > 0.01, "{hit:?}");
    // The held pole H is exempt: no contact names it.
    assert!(
        report
            .contacts
            .iter()
            .all(|c| c.other != Other::Pole("H".into()))
    );
}

#[test]
fn two_identical_contact_rich_runs_are_bit_identical() {
    let (a, qa) = run(SWING_WORLD, -1.0, 1.0);
    let (b, qb) = run(SWING_WORLD, -1.0, 1.0);
    let bits = |q: &[f64]| q.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&qa), bits(&qb));
    assert_eq!(a.contacts, b.contacts);
    assert_eq!(a.tracking, b.tracking);
}
