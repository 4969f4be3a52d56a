//! The planner on the shipped paper worlds, checked against independent references: FK for
//! the footholds, finite differences for the limits, parry's exact distance between the
//! URDF collision shapes (not the planner's capsules) at 1 mm resolution.

use nalgebra::Isometry3;
use parry3d_f64::shape::Shape as PShape;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use trussclimb::plan::step::OffsetCut;
use trussclimb::plan::{PlanOptions, SpaceKind, StepPlan, StepRequest, plan_step};
use trussclimb::robot::Robot;
use trussclimb::world::World;

mod common;
use common::{load, pole_shape, robot_shapes, to_ppose};

fn pole_shapes(w: &World) -> Vec<(Box<dyn PShape>, Isometry3<f64>)> {
    w.poles.iter().map(pole_shape).collect()
}

fn requests(w: &World) -> Vec<StepRequest> {
    w.steps.iter().map(StepRequest::from_step).collect()
}

fn plan(w: &World, r: &Robot, req: &StepRequest, space: SpaceKind, seed: u64) -> Option<StepPlan> {
    let opts = PlanOptions {
        space,
        ..PlanOptions::default()
    };
    plan_step(r, w, req, &opts, &mut ChaCha8Rng::seed_from_u64(seed)).ok()
}

/// Smallest exact distance between robot shapes and poles (the held pole excepted for the
/// base gripper), in the world, at configuration q.
fn exact_clearance(
    r: &Robot,
    w: &World,
    req: &StepRequest,
    shapes: &[(usize, Box<dyn PShape>, Isometry3<f64>)],
    poles: &[(Box<dyn PShape>, Isometry3<f64>)],
    q: &[f64],
) -> f64 {
    let base_frame = w.footholds[req.base_foothold].frame;
    let held = w.footholds[req.base_foothold].pole;
    let base_group = r.links[r.grasp_link(req.base)].group;
    let poses = r.link_poses(req.base, q);
    let mut best = f64::INFINITY;
    for (link, s, o) in shapes {
        let pose = to_ppose(&(base_frame * poses[*link] * o));
        for (k, (ps, pp)) in poles.iter().enumerate() {
            if k == held && r.links[*link].group == base_group {
                continue;
            }
            let d = parry3d_f64::query::distance(&pose, s.as_ref(), &to_ppose(pp), ps.as_ref())
                .unwrap();
            best = best.min(d.distance);
        }
    }
    best
}

fn check_trajectory(w: &World, r: &Robot, req: &StepRequest, p: &StepPlan, exact: bool) {
    let s = &p.step.samples;
    assert!(s.len() >= 2);
    let base_frame = w.footholds[req.base_foothold].frame;
    for (end, fh, q) in [
        ("start", req.from, &s[0].q),
        ("end", req.to, &s[s.len() - 1].q),
    ] {
        let got = base_frame * r.swing_pose(req.base, q);
        let want = w.footholds[fh].frame;
        let dp = (got.translation.vector - want.translation.vector).norm();
        let dr = got.rotation.angle_to(&want.rotation);
        assert!(
            dp < 1e-6 && dr < 1e-6,
            "{}: {end} off the foothold by {dp} m, {dr} rad",
            req.id
        );
    }
    assert_eq!(s[0].t, 0.0);
    let amax = 120f64.to_radians();
    let mut prev_v: Option<(Vec<f64>, f64)> = None;
    for win in s.windows(2) {
        let dt = win[1].t - win[0].t;
        assert!(dt > 0.0, "time not increasing");
        assert!(r.within_limits(&win[1].q));
        let v: Vec<f64> = win[0]
            .q
            .iter()
            .zip(&win[1].q)
            .map(|(a, b)| (b - a) / dt)
            .collect();
        for (vi, j) in v.iter().zip(&r.joints) {
            assert!(
                vi.abs() <= j.velocity * (1.0 + 1e-6),
                "{}: joint {} at {vi} rad/s",
                req.id,
                j.name
            );
        }
        let step_max = win[0]
            .q
            .iter()
            .zip(&win[1].q)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            step_max <= 1f64.to_radians() + 1e-9,
            "joint step {step_max}"
        );
        let tip = |q: &[f64]| r.swing_pose(req.base, q).translation.vector;
        assert!((tip(&win[0].q) - tip(&win[1].q)).norm() <= 0.010 + 1e-9);
        if let Some((pv, pdt)) = &prev_v {
            for (a, b) in pv.iter().zip(&v) {
                let acc = (b - a) / (0.5 * (pdt + dt));
                assert!(acc.abs() <= amax * 1.01, "{}: acceleration {acc}", req.id);
            }
        }
        prev_v = Some((v, dt));
    }
    if exact {
        let shapes = robot_shapes(r);
        let poles = pole_shapes(w);
        for win in s.windows(2) {
            let sweep = win[0]
                .q
                .iter()
                .zip(&win[1].q)
                .map(|(a, b)| (a - b).abs())
                .sum::<f64>()
                * 1.3;
            let n = (sweep / 0.001).ceil().max(1.0) as usize;
            for k in 0..n {
                let f = k as f64 / n as f64;
                let q: Vec<f64> = win[0]
                    .q
                    .iter()
                    .zip(&win[1].q)
                    .map(|(a, b)| a + (b - a) * f)
                    .collect();
                let d = exact_clearance(r, w, req, &shapes, &poles, &q);
                assert!(
                    d > 0.0,
                    "{}: URDF shapes touch a pole (distance {d}) at t = {}",
                    req.id,
                    win[0].t
                );
            }
        }
    }
}

/// Every step of the world over 200 seeds; the exact parry re-check on 3 seeds per step.
fn planner_on(world: &str, space: SpaceKind, exact_seeds: u64) {
    let (w, r) = load(world);
    let reqs = requests(&w);
    assert!(reqs.len() >= 2, "{world} has steps");
    let seeds = 200;
    for req in &reqs {
        let mut ok = 0;
        let (mut raw, mut smooth) = (0.0, 0.0);
        for seed in 0..seeds {
            let Some(p) = plan(&w, &r, req, space, seed) else {
                continue;
            };
            ok += 1;
            // Every stage proves what it emits: the final safety net finds nothing to check.
            assert_eq!(
                p.motion.unproven_segments, 0,
                "{} seed {seed}: unproven segments",
                req.id
            );
            raw += p.raw_length_m;
            smooth += p.smoothed_length_m;
            assert!(
                p.smoothed_length_m <= p.shortcut_length_m * 1.05 + 1e-9,
                "{}: smoothed {} vs shortcut {}",
                req.id,
                p.smoothed_length_m,
                p.shortcut_length_m
            );
            check_trajectory(&w, &r, req, &p, seed < exact_seeds);
        }
        println!(
            "{world} {:?} {}: {ok}/{seeds} planned, mean raw {:.3} m, smoothed {:.3} m",
            space,
            req.id,
            raw / ok as f64,
            smooth / ok as f64
        );
        assert!(
            ok as f64 >= 0.99 * seeds as f64,
            "{world} {}: only {ok}/{seeds} planned",
            req.id
        );
        assert!(
            smooth <= raw,
            "{}: smoothing made the path longer on average",
            req.id
        );
    }
}

#[test]
fn paper_5d_task_space_plans_99_percent_exact_ends_within_limits_and_free_by_parry() {
    planner_on("paper-5d", SpaceKind::Task, 3);
}

#[test]
fn paper_6d_task_space_plans_99_percent_exact_ends_within_limits_and_free_by_parry() {
    planner_on("paper-6d", SpaceKind::Task, 3);
}

#[test]
fn paper_5d_joint_space_plans_99_percent_exact_ends_within_limits_and_free_by_parry() {
    planner_on("paper-5d", SpaceKind::Joint, 3);
}

#[test]
fn paper_6d_joint_space_plans_99_percent_exact_ends_within_limits_and_free_by_parry() {
    planner_on("paper-6d", SpaceKind::Joint, 3);
}

/// The exact parry re-check of every one of the 200 trajectories per step (slow: run with
/// `cargo test --release --test planner -- --ignored`).
#[test]
#[ignore]
fn every_planned_trajectory_of_both_paper_worlds_is_free_by_parry_at_1_mm() {
    for world in ["paper-5d", "paper-6d"] {
        for space in [SpaceKind::Task, SpaceKind::Joint] {
            planner_on(world, space, 200);
        }
    }
}

#[test]
fn same_seed_gives_the_same_plan_bit_for_bit() {
    let (w, r) = load("paper-5d");
    let req = &requests(&w)[0];
    let a = plan(&w, &r, req, SpaceKind::Task, 3).unwrap();
    let b = plan(&w, &r, req, SpaceKind::Task, 3).unwrap();
    assert_eq!(a.step.samples, b.step.samples);
}

/// A straight retreat the arm cannot make (2 m) falls back to a shorter one, down to none
/// (the search starts at the foothold), and says which it used; the default one is used
/// whole where it is free.
#[test]
fn a_blocked_retreat_falls_back_to_a_shorter_one() {
    let (w, r) = load("paper-5d");
    let req = &requests(&w)[0];
    let p = plan_step(
        &r,
        &w,
        req,
        &PlanOptions::default(),
        &mut ChaCha8Rng::seed_from_u64(1),
    )
    .unwrap();
    assert_eq!((p.retreat_m, p.approach_m), (0.08, 0.08));
    let opts = PlanOptions {
        retreat_dz: 2.0,
        ..PlanOptions::default()
    };
    let p = plan_step(&r, &w, req, &opts, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
    for used in [p.retreat_m, p.approach_m] {
        assert!([1.0, 0.5, 0.0].contains(&used), "{used}");
    }
    assert_eq!(
        p.retreat_m, 0.0,
        "no straight 0.5 m retreat is in reach here"
    );
    assert!(
        matches!(p.retreat_cut, Some(OffsetCut::OutOfReach { .. })),
        "{:?}",
        p.retreat_cut
    );
}

/// Where a foothold is held at a joint's limit (a generated lattice step,
/// `tests/data/approach_at_joint_limit.toml`), the straight approach is out of reach, and the
/// planner says so and names the joint: in the no-path error, or in the plan if one is found.
/// The claim is checked against IK itself: no straight approach pose of 20, 40 or 80 mm has a
/// solution, and every solution at the foothold has that joint within 5° of its limit.
#[test]
fn an_approach_out_of_reach_at_a_joint_limit_is_reported_with_the_joint() {
    let (w, r) = load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/approach_at_joint_limit.toml"
    ));
    let req = &requests(&w)[0];
    let base_inv = w.footholds[req.base_foothold].frame.inverse();
    let at = base_inv * w.footholds[req.to].frame;
    let sols = r.ik_all(req.base, &at);
    assert!(!sols.is_empty());
    let t2 = r.joints.iter().position(|j| j.name == "t2").unwrap();
    for q in &sols {
        let (joint, margin) = r.nearest_limit(q);
        assert_eq!(joint, t2);
        assert!(margin.to_degrees() < 5.0, "{margin}");
    }
    for d in [0.02, 0.04, 0.08] {
        let approach = at * nalgebra::Translation3::new(0.0, 0.0, d);
        assert!(
            r.ik_all(req.base, &approach).is_empty(),
            "{d} m is in reach"
        );
    }
    let opts = PlanOptions::default();
    match plan_step(&r, &w, req, &opts, &mut ChaCha8Rng::seed_from_u64(1)) {
        Ok(p) => assert!(
            matches!(p.approach_cut, Some(OffsetCut::OutOfReach { joint, .. }) if joint == t2),
            "{:?}",
            p.approach_cut
        ),
        Err(e) => {
            let text = e.to_string();
            assert!(
                text.contains(
                    "the straight 80 mm approach at the target foothold \"F2\" is out of \
                     reach: joint t2 is 0.2° from its limit at the foothold (0 mm used)"
                ),
                "{text}"
            );
        }
    }
}

/// Where the straight retreat is blocked but one turned toward the pole's axis is free at
/// full length (a generated truss, `tests/data/tilted_retreat.toml`), the plan takes that
/// one: by FK, the swing gripper's samples up to 80 mm from the foothold lie on the turned
/// line, in the foothold's frame, along the same pole direction (a 5-DoF state, eq. 13).
#[test]
fn a_blocked_straight_retreat_turns_toward_the_pole_before_it_shortens() {
    let (w, r) = load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/tilted_retreat.toml"
    ));
    let req = &requests(&w)[0];
    let p = plan(&w, &r, req, SpaceKind::Task, 1).unwrap();
    assert_eq!(p.retreat_m, 0.08);
    assert_ne!(p.retreat_tilt_deg, 0.0);
    assert_eq!(p.retreat_cut, Some(OffsetCut::Blocked));
    let tilt = p.retreat_tilt_deg.to_radians();
    let dir = nalgebra::Vector3::new(tilt.sin(), 0.0, tilt.cos());
    let to_foothold = w.footholds[req.from].frame.inverse() * w.footholds[req.base_foothold].frame;
    let mut farthest: f64 = 0.0;
    for s in &p.step.samples {
        let g = to_foothold * r.swing_pose(req.base, &s.q);
        let d = g.translation.vector;
        if d.norm() >= 0.0795 {
            break; // the retreat's end: the search's path starts here
        }
        let off_line = (d - dir * d.dot(&dir)).norm();
        assert!(
            off_line < 2e-3,
            "t = {}: {off_line} m off the turned line",
            s.t
        );
        let x = nalgebra::Vector3::x();
        let turned = (g.rotation * x).angle(&x);
        assert!(
            turned < 5e-3,
            "t = {}: the pole axis turned {turned} rad",
            s.t
        );
        farthest = farthest.max(d.norm());
    }
    assert!(farthest > 0.07, "the samples left the line at {farthest} m");
}

/// Shortcut and spline never swing the gripper farther than the path they replace, by the
/// executed arc (joint segments followed at 0.1 rad), on every step of both paper worlds.
#[test]
fn simplification_never_lengthens_the_executed_swing_path() {
    for world in ["paper-5d", "paper-6d"] {
        let (w, r) = load(world);
        for req in &requests(&w) {
            for space in [SpaceKind::Task, SpaceKind::Joint] {
                for seed in 1..=3 {
                    let p = plan(&w, &r, req, space, seed).expect("plans");
                    let ctx = format!("{world} {} {space:?} seed {seed}", req.id);
                    assert!(p.shortcut_length_m <= p.raw_length_m + 1e-9, "{ctx}");
                    assert!(p.smoothed_length_m <= p.shortcut_length_m + 1e-9, "{ctx}");
                }
            }
        }
    }
}

/// On paper-6d S1 both footholds have mirror wrist solutions exactly as near each other;
/// the pair at the i2 limit (±π) cannot follow the straight task-space line and flips the
/// wrist twice on the way. The pair away from the limits is tried first: well under 2 m of
/// swing path on every seed.
#[test]
fn paper_6d_s1_does_not_flip_the_wrist() {
    let (w, r) = load("paper-6d");
    let req = requests(&w).into_iter().find(|q| q.id == "S1").unwrap();
    for seed in 1..=10 {
        let p = plan(&w, &r, &req, SpaceKind::Task, seed).expect("plans");
        assert!(
            p.step.stats.path_length_m < 2.0,
            "seed {seed}: {} m",
            p.step.stats.path_length_m
        );
    }
}

/// A tree that swings the gripper around is searched again and the shorter path kept:
/// `trussclimb plan climb-5d --step C1-2 --seed 1` (task space) has such a first tree, where
/// every other seed of that step stays under 1.1 m.
#[test]
fn a_long_swing_is_searched_again() {
    let (w, r) = load("climb-5d");
    let req = requests(&w).into_iter().find(|q| q.id == "C1-2").unwrap();
    let opts = PlanOptions::default();
    let mut warnings = trussclimb::plan::climb::Warnings::default();
    let plans = trussclimb::plan::climb::plan_steps(&w, &r, &[req], false, &opts, 1, &mut warnings)
        .unwrap();
    let length = plans[0].step.stats.path_length_m;
    assert!(length < 2.0, "{length} m");
}

/// A step the task-space planner cannot connect is planned in joint space instead, with a
/// warning, and passes physics (`verify`, the default task space).
#[test]
fn a_task_space_dead_end_falls_back_to_joint_space() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args([
            "verify",
            "tests/data/task_space_dead_end.toml",
            "--json",
            "--record",
        ])
        .arg(dir.path().join("x.mcap"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("planning in joint space"), "{stderr}");
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["pass"], true);
}

/// A target foothold where the swinging gripper would sit inside another pole, on every IK
/// branch, is refused before any search, naming that end (the branches are checked lazily,
/// but one free branch per end is found first).
#[test]
fn a_target_foothold_inside_another_pole_is_refused() {
    let (mut w, r) = load("paper-5d");
    let req = requests(&w)[0].clone();
    let frame = w.footholds[req.to].frame;
    let dir = nalgebra::Unit::new_normalize(frame.rotation * nalgebra::Vector3::y());
    let centre = frame * nalgebra::Point3::new(0.0, 0.0, 0.05);
    let mut intruder = w.poles[0].clone();
    intruder.id = "intruder".into();
    intruder.shape = trussclimb::world::PoleShape::Cylinder;
    intruder.size = 0.04;
    intruder.roll = 0.0;
    intruder.length = 0.3;
    intruder.p0 = centre - dir.into_inner() * 0.15;
    intruder.dir = dir;
    w.poles.push(intruder);
    let e = plan_step(
        &r,
        &w,
        &req,
        &PlanOptions::default(),
        &mut ChaCha8Rng::seed_from_u64(1),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            trussclimb::plan::PlanError::EndInCollision { end: "target", .. }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("intruder"), "{e}");
}

/// A target configuration ruled out (`StepRequest::avoid_goal_q`, a climb backtracking) is
/// not ended in again: the plan ends in another IK branch, still on the target foothold by
/// FK; with every branch ruled out the step is refused.
#[test]
fn a_ruled_out_target_branch_is_not_ended_in_again() {
    let (w, r) = load("paper-6d");
    let mut req = requests(&w)[0].clone();
    let target = w.footholds[req.base_foothold].frame.inverse() * w.footholds[req.to].frame;
    let branches = r.ik_all(req.base, &target);
    assert!(branches.len() > 2);
    let mut ends: Vec<Vec<f64>> = Vec::new();
    while let Some(p) = plan(&w, &r, &req, SpaceKind::Joint, 1) {
        let end = p.step.samples.last().unwrap().q.clone();
        let at = r.swing_pose(req.base, &end);
        assert!((at.translation.vector - target.translation.vector).norm() < 1e-6);
        assert!(at.rotation.angle_to(&target.rotation) < 1e-6);
        for ruled_out in &ends {
            assert!(trussclimb::robot::joint_distance_inf(ruled_out, &end) > 1e-3);
        }
        ends.push(end.clone());
        req.avoid_goal_q.push(end);
    }
    assert!(ends.len() >= 2, "only {} branches planned", ends.len());
    req.avoid_goal_q = branches;
    let opts = PlanOptions::default();
    let refused = plan_step(&r, &w, &req, &opts, &mut ChaCha8Rng::seed_from_u64(1));
    assert!(
        matches!(
            refused,
            Err(trussclimb::plan::PlanError::TargetBranchesRuledOut { .. })
        ),
        "{:?}",
        refused.err()
    );
}
