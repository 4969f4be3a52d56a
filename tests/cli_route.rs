//! `trussclimb route` as a user runs it: a route on the shipped tower that changes faces,
//! written as a world and verified in physics, then verified again from that world; a climb
//! that keeps its base; bad input and no route.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("trussclimb-route-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tower() -> String {
    repo().join("worlds/tower-6d.toml").display().to_string()
}

#[test]
fn a_route_that_changes_faces_verifies_and_is_verified_again_from_its_world() {
    let dir = tmp("faces");
    let out = run(
        &[
            "route",
            &tower(),
            "--start",
            "S_A,S_B",
            "--goal",
            "LB6",
            "--out-world",
            "r.toml",
            "--out",
            "r.json",
            "--verify",
            "--record",
            "r.mcap",
            "--json",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(doc["ok"], true);
    let moves = doc["moves"].as_array().unwrap();
    // Leg A is on faces AB and DA, leg B on AB and BC: a route onto LB leaves leg A.
    assert!(moves.len() >= 5, "{} moves", moves.len());
    assert_eq!(
        moves.last().unwrap()["to"],
        doc["added_footholds"]
            .as_array()
            .unwrap()
            .last()
            .unwrap()
            .clone()
    );
    assert_eq!(doc["verify"]["pass"], true, "{}", doc["verify"]);
    let steps = doc["verify"]["steps"].as_array().unwrap();
    assert_eq!(steps.len(), moves.len());
    assert!(
        steps
            .iter()
            .all(|s| s["contacts"].as_array().is_some_and(|c| c.is_empty()))
    );
    assert!(dir.join("r.mcap").exists() && dir.join("r.json").exists());
    let world = std::fs::read_to_string(dir.join("r.toml")).unwrap();
    assert!(world.contains("[[climbs]]\nid = \"ROUTE\""));

    let again = run(
        &[
            "verify",
            "r.toml",
            "--climb",
            "ROUTE",
            "--record",
            "again.mcap",
            "--json",
        ],
        &dir,
    );
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let v: Value = serde_json::from_slice(&again.stdout).unwrap();
    assert_eq!(v["pass"], true);
    assert_eq!(v["steps"].as_array().unwrap().len(), moves.len());
    let plan: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("r.json")).unwrap()).unwrap();
    assert_eq!(plan["climb"], "ROUTE");
    assert_eq!(plan["steps"].as_array().unwrap().len(), moves.len());
}

#[test]
fn a_climb_that_keeps_its_base_runs_in_physics_without_a_switch() {
    let dir = tmp("keep");
    let mut world = std::fs::read_to_string(tower()).unwrap();
    world += "\n[[climbs]]\nid = \"K\"\nsteps = [[\"S_A\", \"S_B\", \"T1\"], [\"S_A\", \"T1\", \"S_B\"]]\n";
    std::fs::write(dir.join("k.toml"), world).unwrap();
    let out = run(
        &[
            "verify", "k.toml", "--climb", "K", "--record", "k.mcap", "--json",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["pass"], true);
    assert_eq!(v["steps"].as_array().unwrap().len(), 2);
    assert_eq!(v["switches"].as_array().map(Vec::len), Some(0));
}

#[test]
fn bad_input_is_exit_2_and_no_route_is_exit_1_with_a_reason() {
    let dir = tmp("bad");
    let mut world = std::fs::read_to_string(tower()).unwrap();
    world += "\n[[footholds]]\nid = \"FAR\"\npole = \"LA11\"\nt = 0.3\ngamma_deg = 0\n";
    // At the level-1 node, where the struts and the diagonal meet the leg.
    world += "\n[[footholds]]\nid = \"NODE\"\npole = \"LA0\"\nt = 0.69\ngamma_deg = 0\n";
    std::fs::write(dir.join("w.toml"), world).unwrap();
    let cases: [(&[&str], u8, &str); 9] = [
        (
            &["--start", "NODE,S_B", "--goal", "LA3"],
            2,
            "the start state is in collision",
        ),
        (
            &["--start", "S_A,NOPE", "--goal", "LA3"],
            2,
            "no foothold \"NOPE\"",
        ),
        (&["--start", "S_A", "--goal", "LA3"], 2, "as FA,FB"),
        (
            &["--start", "S_A,S_B", "--goal", "NOPE"],
            2,
            "no member and no foothold \"NOPE\"",
        ),
        (
            &["--start", "S_A,S_B", "--goal", "LA3@0.5..9"],
            2,
            "is not within member",
        ),
        (
            &["--start", "S_A,S_B", "--goal", "LA3", "--max-moves", "0"],
            2,
            "--max-moves must be at least 1",
        ),
        (&["--start", "S_A,FAR", "--goal", "LA3"], 2, "out of reach"),
        (
            &["--start", "S_A,S_B", "--goal", "LA1"],
            2,
            "already holds the goal",
        ),
        (
            &["--start", "S_A,S_B", "--goal", "LA8", "--max-moves", "2"],
            1,
            "no route within 2 moves",
        ),
    ];
    for (args, code, text) in cases {
        let mut all = vec!["route", "w.toml"];
        all.extend_from_slice(args);
        let out = run(&all, &dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code.into()), "{args:?}: {err}");
        assert!(err.contains(text), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
}
