//! Grasp candidates (`trussclimb grips`, `collision::grips`): rejected near a crossing, kept
//! far from it, every kept one clear by parry's exact distance between the gripper's URDF
//! shapes and the other member, and every kept one a foothold the world loads.

use std::path::Path;
use std::process::Command;

use trussclimb::collision::DEFAULT_MARGIN;
use trussclimb::collision::grips::{
    Candidate, GripOptions, GripperModel, Verdict, candidates, counts,
};
use trussclimb::robot::Robot;
use trussclimb::world::{Gripper, World};

mod common;
use common::{pole_shape, robot_shapes, to_ppose};

/// A round member H along x and a square member V along z crossing it at (0, 0, 1).
fn crossing(robot: &str) -> String {
    format!(
        r#"
name = "crossing"
robot = "{robot}"

[[nodes]]
id = "H0"
p = [-1.0, 0.0, 1.0]

[[nodes]]
id = "H1"
p = [1.0, 0.0, 1.0]

[[nodes]]
id = "V0"
p = [0.0, 0.0, 0.0]

[[nodes]]
id = "V1"
p = [0.0, 0.0, 2.0]

[[members]]
id = "H"
from = "H0"
to = "H1"
shape = "cylinder"
size = 0.06

[[members]]
id = "V"
from = "V0"
to = "V1"
shape = "square"
size = 0.06
roll_deg = 15.0
"#
    )
}

fn setup(robot: &str) -> (String, World, Robot, GripperModel) {
    let text = crossing(robot);
    let world = World::from_str(&text, "crossing.toml", Path::new(".")).unwrap();
    let robot = Robot::load(&world.robot, &world.robot_config, &[]).unwrap();
    let gripper = GripperModel::new(&robot);
    (text, world, robot, gripper)
}

fn all_poles(world: &World) -> Vec<usize> {
    (0..world.poles.len()).collect()
}

/// parry's exact distance between both grippers' URDF shapes, grasp frame at `c.frame`, and
/// every pole but the held one.
fn parry_clearance(world: &World, robot: &Robot, c: &Candidate) -> f64 {
    parry_clearance_within(world, robot, c, f64::INFINITY)
}

/// [`parry_clearance`] over the poles whose axis passes within `near` of the grasp point.
fn parry_clearance_within(world: &World, robot: &Robot, c: &Candidate, near: f64) -> f64 {
    let shapes = robot_shapes(robot);
    let zero = vec![0.0; robot.dof()];
    let mut best = f64::INFINITY;
    for g in [Gripper::G1, Gripper::G2] {
        let group = robot.links[robot.grasp_link(g)].group;
        let poses = robot.link_poses(g, &zero);
        for (link, shape, o) in shapes.iter().filter(|s| robot.links[s.0].group == group) {
            let pose = to_ppose(&(c.frame * poses[*link] * o));
            let p = nalgebra::Point3::from(c.frame.translation.vector);
            let close = |pole: &trussclimb::world::Pole| {
                let t = (p - pole.p0).dot(&pole.dir).clamp(0.0, pole.length);
                (p - pole.point(t)).norm() <= near
            };
            for (_, pole) in world
                .poles
                .iter()
                .enumerate()
                .filter(|(k, pole)| *k != c.pole && close(pole))
            {
                let (ps, pp) = pole_shape(pole);
                let d = parry3d_f64::query::distance(
                    &pose,
                    shape.as_ref(),
                    &to_ppose(&pp),
                    ps.as_ref(),
                )
                .unwrap();
                best = best.min(d.distance);
            }
        }
    }
    best
}

#[test]
fn near_the_crossing_rejected_far_kept_and_kept_ones_clear_by_parry() {
    for name in ["climbot6d", "climbot5d"] {
        let (_, world, robot, gripper) = setup(name);
        let cands = candidates(
            &world,
            &gripper,
            &all_poles(&world),
            &GripOptions::default(),
        );
        let c = counts(&world, &gripper, &all_poles(&world), &cands);
        assert_eq!(c.generated, cands.len());
        assert_eq!(c.kept + c.overlap + c.within_margin, c.generated);
        assert!(c.overlap > 0 && c.kept > 0, "{name}: {c:?}");
        // Distance of a candidate's station from the crossing at t = 1 on both members.
        for x in &cands {
            let off = (x.t - 1.0).abs();
            if off < 0.04 {
                assert_ne!(x.verdict, Verdict::Kept, "{name}: {x:?}");
            }
            if off > 0.5 {
                assert_eq!(x.verdict, Verdict::Kept, "{name}: {x:?}");
            }
        }
        for x in cands.iter().filter(|x| x.verdict == Verdict::Kept) {
            let exact = parry_clearance(&world, &robot, x);
            assert!(exact >= DEFAULT_MARGIN, "{name}: parry {exact} for {x:?}");
            assert!(
                exact + 1e-9 >= x.nearest.unwrap().0,
                "{name}: {exact} {x:?}"
            );
        }
    }
}

/// The kept candidates as `[[footholds]]` appended to the world's text.
fn with_footholds(text: &str, world: &World, kept: &[&Candidate]) -> String {
    let mut out = text.to_string();
    for (i, x) in kept.iter().enumerate() {
        out += &format!(
            "\n[[footholds]]\nid = \"G{i}\"\npole = \"{}\"\nt = {:?}\ngamma_deg = {:?}\nflip = {}\n",
            world.poles[x.pole].id, x.t, x.gamma_deg, x.flip
        );
    }
    out
}

#[test]
fn every_kept_candidate_is_a_foothold_the_world_and_check_accept() {
    let (text, world, _, gripper) = setup("climbot6d");
    let cands = candidates(
        &world,
        &gripper,
        &all_poles(&world),
        &GripOptions::default(),
    );
    let kept: Vec<&Candidate> = cands
        .iter()
        .filter(|x| x.verdict == Verdict::Kept)
        .collect();
    let written = with_footholds(&text, &world, &kept);
    let loaded = World::from_str(&written, "crossing.toml", Path::new(".")).unwrap();
    assert_eq!(loaded.footholds.len(), kept.len());
    for (f, x) in loaded.footholds.iter().zip(&kept) {
        assert_eq!(f.pole, x.pole);
        let d = f.frame.inverse() * x.frame;
        assert!(
            d.translation.vector.norm() < 1e-12 && d.rotation.angle() < 1e-9,
            "{}",
            f.id
        );
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("crossing.toml");
    std::fs::write(&file, &written).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(["check", "--json"])
        .arg(&file)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["footholds"].as_u64(), Some(kept.len() as u64));
}

#[test]
fn spacing_and_gamma_step_change_the_counts_as_expected() {
    let (_, world, _, gripper) = setup("climbot6d");
    let h = vec![world.pole_index("H").unwrap()];
    let count = |spacing: f64, step: f64| {
        let o = GripOptions {
            spacing,
            gamma_step_deg: step,
            ..GripOptions::default()
        };
        candidates(&world, &gripper, &h, &o).len()
    };
    let stations =
        |spacing: f64| ((2.0 - 2.0 * gripper.half_width) / spacing + 1e-9).floor() as usize + 1;
    assert_eq!(count(0.05, 30.0), stations(0.05) * 12 * 2);
    assert_eq!(count(0.1, 30.0), stations(0.1) * 12 * 2);
    assert_eq!(count(0.05, 90.0), stations(0.05) * 4 * 2);
    assert_eq!(count(0.05, 45.0), stations(0.05) * 8 * 2);
    // A square member is grasped face-on: four γ whatever the step.
    let v = vec![world.pole_index("V").unwrap()];
    let o = GripOptions {
        gamma_step_deg: 7.0,
        ..GripOptions::default()
    };
    assert_eq!(
        candidates(&world, &gripper, &v, &o).len(),
        stations(0.05) * 4 * 2
    );
}

fn grips(args: &[&str], world: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .arg("grips")
        .arg(world)
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn json_parses_with_every_candidate_and_the_counts() {
    let (text, world, _, gripper) = setup("climbot6d");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("crossing.toml");
    std::fs::write(&file, &text).unwrap();
    let out = grips(&["--json", "--member", "H"], &file);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cands = v["candidates"].as_array().unwrap();
    let h = vec![world.pole_index("H").unwrap()];
    let lib = candidates(&world, &gripper, &h, &GripOptions::default());
    let c = counts(&world, &gripper, &h, &lib);
    assert_eq!(cands.len(), c.generated);
    assert_eq!(v["counts"]["generated"].as_u64(), Some(c.generated as u64));
    assert_eq!(v["counts"]["kept"].as_u64(), Some(c.kept as u64));
    assert_eq!(
        v["counts"]["rejected"]["overlap"].as_u64(),
        Some(c.overlap as u64)
    );
    let kept = cands.iter().filter(|x| x["kept"] == true).count();
    assert_eq!(kept, c.kept);
    for x in cands {
        assert_eq!(x["member"], "H");
        assert_eq!(x["position"].as_array().unwrap().len(), 3);
        assert_eq!(x["rotation_xyzw"].as_array().unwrap().len(), 4);
        assert_eq!(x["nearest_member"], "V");
        assert!(x["clearance_m"].as_f64().is_some() && x["gamma_deg"].as_f64().is_some());
    }
    let human = grips(&[], &file);
    assert_eq!(human.status.code(), Some(0));
    let s = String::from_utf8(human.stdout).unwrap();
    assert!(s.contains("member H (") && s.contains("member V ("), "{s}");
    let all = candidates(
        &world,
        &gripper,
        &all_poles(&world),
        &GripOptions::default(),
    );
    let c = counts(&world, &gripper, &all_poles(&world), &all);
    let summary = format!("{} candidates, {} kept", c.generated, c.kept);
    assert!(s.contains(&summary), "{s}");
}

#[test]
fn bad_input_exits_2_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("crossing.toml");
    std::fs::write(&file, crossing("climbot6d")).unwrap();
    for (args, says) in [
        (&["--member", "Q"][..], "no member or pole \"Q\""),
        (&["--grasp-spacing", "0"][..], "--grasp-spacing"),
        (&["--grasp-spacing=-0.1"][..], "--grasp-spacing"),
        (&["--grasp-spacing", "NaN"][..], "--grasp-spacing"),
        (&["--gamma-step", "0"][..], "--gamma-step"),
        (&["--gamma-step", "400"][..], "--gamma-step"),
        (
            &["--grasp-spacing", "0.001", "--gamma-step", "0.1"][..],
            "candidates requested",
        ),
    ] {
        let out = grips(args, &file);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
    let out = grips(&[], &dir.path().join("missing.toml"));
    assert_eq!(out.status.code(), Some(2));
    let help = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(["grips", "--help"])
        .output()
        .unwrap();
    let h = String::from_utf8(help.stdout).unwrap();
    assert!(
        h.contains("--grasp-spacing") && h.contains("[[footholds]]"),
        "{h}"
    );
}

#[test]
fn the_documented_example_output_is_what_grips_prints() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let doc = std::fs::read_to_string(root.join("docs/world-format.md")).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .current_dir(root)
        .args(["grips", "docs/examples/world.toml", "--member", "X"])
        .args(["--grasp-spacing", "0.1", "--gamma-step", "90"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let summary = lines.iter().find(|l| l.contains(" candidates, ")).unwrap();
    for line in [lines[0], lines[2], lines[4], lines[5], summary] {
        assert!(doc.contains(line), "docs/world-format.md lacks {line:?}");
    }
}

/// A foothold that a step reaches by a collision-free configuration has its gripper clear of
/// every other pole by the margin, so the grips rule keeps it (built-in worlds, both ends and
/// the base of every step).
#[test]
fn footholds_check_reaches_free_pass_the_grips_rule() {
    let mut tested = 0;
    for name in trussclimb::world::builtin_names() {
        let (world, robot) = common::load(name);
        let gripper = GripperModel::new(&robot);
        for s in &world.steps {
            let mut checker = trussclimb::collision::Checker::new(
                &robot,
                &world,
                s.base_gripper,
                s.base,
                DEFAULT_MARGIN,
            );
            let base_frame = world.footholds[s.base].frame;
            for fh in [s.from, s.to] {
                let f = &world.footholds[fh];
                let target = base_frame.inverse() * f.frame;
                let sols = robot.ik_all(s.base_gripper, &target);
                if !sols.iter().any(|q| !checker.in_collision(&robot, q)) {
                    continue;
                }
                for held in [f, &world.footholds[s.base]] {
                    let clear = gripper.clearance(&world, &held.frame, held.pole);
                    assert!(
                        clear.is_none_or(|(d, _)| d >= DEFAULT_MARGIN),
                        "{name} {}: {clear:?}",
                        held.id
                    );
                    tested += 1;
                }
            }
        }
    }
    assert!(tested >= 8, "{tested}");
}

/// What the capsule model costs the grasp candidates of the shipped tower and bridge: of the
/// candidates it rejects, the fraction that parry's exact distance on the URDF shapes keeps
/// clear by the margin (measured over every member within 0.4 m of the grasp, farther than
/// any gripper part reaches).
#[test]
fn few_grasps_the_capsules_reject_are_clear_in_the_exact_shapes() {
    for file in ["worlds/tower-6d.toml", "worlds/bridge-5d.toml"] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let world = World::load(path.to_str().unwrap()).unwrap();
        let robot = Robot::load(&world.robot, &world.robot_config, &[]).unwrap();
        let gripper = GripperModel::new(&robot);
        assert!(gripper.extent() < 0.3);
        let cands = candidates(
            &world,
            &gripper,
            &all_poles(&world),
            &GripOptions::default(),
        );
        let rejected: Vec<&Candidate> = cands
            .iter()
            .filter(|x| x.verdict != Verdict::Kept)
            .collect();
        let within_margin = rejected
            .iter()
            .filter(|x| x.verdict == Verdict::WithinMargin)
            .count();
        let exact_clear = rejected
            .iter()
            .filter(|x| parry_clearance_within(&world, &robot, x, 0.4) >= DEFAULT_MARGIN)
            .count();
        let fraction = exact_clear as f64 / rejected.len() as f64;
        eprintln!(
            "{file}: {} candidates, {} rejected ({within_margin} within the margin), {exact_clear} \
             of them clear in the exact shapes: {:.2} %",
            cands.len(),
            rejected.len(),
            fraction * 100.0
        );
        // The capsules are conservative: they reject about a tenth of the candidates that
        // the exact shapes keep (docs/route.md, "Limits"); this bounds that cost.
        assert!(fraction < 0.125, "{file}: {:.2} %", fraction * 100.0);
    }
}
