//! `trussclimb check --json` as a user runs it, its pole clearances against parry's exact
//! distance between the URDF shapes and the poles.

use std::process::Command;

use parry3d_f64::shape::Shape as PShape;

mod common;
use common::{load, pole_shape, robot_shapes, to_ppose};

/// Every end reports a pole clearance that is a capsule-model lower bound of parry's exact
/// distance (best IK solution vs best IK solution), names a pole, and is no smaller than the
/// clearance over all pairs (which includes the structural self pairs).
#[test]
fn check_reports_pole_clearances_below_the_exact_distance() {
    let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(["check", "paper-5d", "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let (w, r) = load("paper-5d");
    let shapes = robot_shapes(&r);
    let poles: Vec<(Box<dyn PShape>, _)> = w.poles.iter().map(pole_shape).collect();
    for (s, js) in w.steps.iter().zip(v["steps"].as_array().unwrap()) {
        let base_frame = w.footholds[s.base].frame;
        let held = w.footholds[s.base].pole;
        let base_group = r.links[r.grasp_link(s.base_gripper)].group;
        for ((_, fh), je) in [("from", s.from), ("to", s.to)]
            .iter()
            .zip(js["ends"].as_array().unwrap())
        {
            let capsule = je["best_pole_clearance_m"].as_f64().unwrap();
            let all = je["best_clearance_m"].as_f64().unwrap();
            assert!(capsule >= all, "{}: {capsule} < {all}", s.id);
            assert!(je["closest_pole_pair"].as_str().unwrap().contains("pole"));
            let target = base_frame.inverse() * w.footholds[*fh].frame;
            let exact = r
                .ik_all(s.base_gripper, &target)
                .iter()
                .map(|q| {
                    let poses = r.link_poses(s.base_gripper, q);
                    let mut best = f64::INFINITY;
                    for (link, shape, o) in &shapes {
                        let pose = to_ppose(&(base_frame * poses[*link] * o));
                        for (k, (ps, pp)) in poles.iter().enumerate() {
                            if k == held && r.links[*link].group == base_group {
                                continue;
                            }
                            let d = parry3d_f64::query::distance(
                                &pose,
                                shape.as_ref(),
                                &to_ppose(pp),
                                ps.as_ref(),
                            )
                            .unwrap();
                            best = best.min(d.distance);
                        }
                    }
                    best
                })
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                capsule <= exact + 1e-9,
                "{}: capsules {capsule} > exact {exact}",
                s.id
            );
        }
    }
}

/// A Climbot-5D foothold turned 10° about its pole is out of the robot's reach (a 5-DoF
/// robot holds a foothold at two γ only): `check` says so with the γ that reaches it (the
/// file's own 37°), and `plan` names it in the error.
#[test]
fn an_unreachable_5d_foothold_is_reported_with_the_gamma_that_reaches_it() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("worlds/paper-5d.toml")).unwrap();
    let at = text.find("id = \"P2\"").unwrap();
    let g = at + text[at..].find("gamma_deg = 37.000000000000").unwrap();
    let turned = format!("{}gamma_deg = 47.0{}", &text[..g], &text[g + 27..]);
    let world = dir.path().join("turned.toml");
    std::fs::write(&world, turned).unwrap();
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_trussclimb"))
            .args(args)
            .arg(&world)
            .output()
            .unwrap()
    };
    let out = run(&["check", "--json"]);
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let s1 = &v["steps"][0];
    assert_eq!(s1["id"], "S1");
    let to = &s1["ends"][1];
    assert_eq!(
        (to["foothold"].as_str(), to["ik_solutions"].as_u64()),
        (Some("P2"), Some(0))
    );
    let gammas: Vec<f64> = to["reaching_gamma_deg"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| g.as_f64().unwrap())
        .collect();
    assert!(gammas.iter().any(|g| (g - 37.0).abs() < 1e-6), "{gammas:?}");
    let out = run(&["plan", "--step", "S1"]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("is reached at gamma_deg = 37.000"),
        "{stderr}"
    );
}

/// `check` says, before any planning, where the planner cannot take the requested straight
/// retreat or approach and why: at a foothold held 0.2° from joint t2's limit (a generated
/// lattice step) the straight approach is out of reach and none is left; on the shipped worlds
/// every end's straight retreat and approach is free.
#[test]
fn check_reports_an_approach_out_of_reach_at_a_joint_limit() {
    let run = |world: &str, json: bool| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_trussclimb"));
        c.args(["check", world]);
        if json {
            c.arg("--json");
        }
        let out = c.output().unwrap();
        assert!(out.status.success(), "{world}");
        String::from_utf8(out.stdout).unwrap()
    };
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/approach_at_joint_limit.toml"
    );
    let text = run(fixture, false);
    assert!(
        text.contains(
            "approach 0 mm (the straight 80 mm one is out of reach: joint t2 is 0.2° from its \
             limit at the foothold)"
        ),
        "{text}"
    );
    let js: serde_json::Value = serde_json::from_str(&run(fixture, true)).unwrap();
    let ends = js["steps"][0]["ends"].as_array().unwrap();
    assert_eq!(ends[0]["offset"]["kind"], "retreat");
    assert_eq!(ends[0]["offset"]["length_m"], 0.04);
    assert_eq!(ends[0]["offset"]["cut"], "out of reach");
    assert_eq!(ends[1]["offset"]["kind"], "approach");
    assert_eq!(ends[1]["offset"]["length_m"], 0.0);
    for world in ["paper-5d", "paper-6d", "climb-5d", "climb-6d"] {
        let js: serde_json::Value = serde_json::from_str(&run(world, true)).unwrap();
        for s in js["steps"].as_array().unwrap() {
            for e in s["ends"].as_array().unwrap() {
                assert_eq!(e["offset"]["length_m"], 0.08, "{world} {}", s["id"]);
                assert!(e["offset"]["cut"].is_null(), "{world} {}", s["id"]);
            }
        }
    }
}

/// A climb's steps are checked even where the world does not list them as `[[steps]]`: a
/// climb step whose target no IK solution reaches fails `check` (exit 1), named by the
/// climb's id and the step's place in it, and the reachable one reports the same ends as the
/// listed step with the same footholds.
#[test]
fn check_checks_the_footholds_of_unlisted_climb_steps() {
    let text = std::fs::read_to_string("worlds/paper-5d.toml").unwrap();
    let head = &text[..text.find("[[steps]]").unwrap()];
    let dir = std::env::temp_dir().join(format!("trussclimb-check-climb-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("w.toml");
    std::fs::write(
        &path,
        format!(
            "{head}[[climbs]]\nid = \"C1\"\nsteps = [[\"P1\", \"P0\", \"P2\"], [\"P2\", \"P1\", \"P4\"]]\n"
        ),
    )
    .unwrap();
    let run = |world: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
            .args(["check", world, "--json"])
            .output()
            .unwrap();
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (out.status.code(), v)
    };
    let (code, v) = run(path.to_str().unwrap());
    assert_eq!(code, Some(1));
    let steps = v["steps"].as_array().unwrap();
    let ids: Vec<&str> = steps.iter().map(|s| s["id"].as_str().unwrap()).collect();
    assert_eq!(ids, ["C1/1", "C1/2"]);
    assert_eq!(steps[0]["feasible"], true);
    assert_eq!(steps[1]["feasible"], false);
    assert_eq!(steps[1]["ends"][1]["foothold"], "P4");
    assert_eq!(steps[1]["ends"][1]["ik_solutions"], 0);
    // C1/1 is paper-5d's S1 (base P1, from P0 to P2, held by g1).
    let (_, listed) = run("paper-5d");
    let s1 = &listed["steps"][0];
    assert_eq!(s1["id"], "S1");
    assert_eq!(s1["ends"], steps[0]["ends"]);
    std::fs::remove_dir_all(&dir).unwrap();
}
