//! Every plan the tool writes is valid against the published JSON Schema of
//! `trussclimb.plan/1` (`docs/schemas/plan.schema.json`): every step of every shipped world in
//! task and joint space, and every shipped climb. The schema rejects broken plans, and the
//! example in `docs/plan-format.md` is valid.

use std::path::Path;
use std::process::Command;

use jsonschema::Validator;
use serde_json::{Value, json};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn validator() -> Validator {
    let text = std::fs::read_to_string(root().join("docs/schemas/plan.schema.json")).unwrap();
    let schema: Value = serde_json::from_str(&text).unwrap();
    jsonschema::draft202012::meta::validate(&schema).expect("a valid draft 2020-12 schema");
    jsonschema::draft202012::new(&schema).unwrap()
}

/// The schema's complaints about `plan`, one line each (empty: valid).
fn errors(v: &Validator, plan: &Value) -> Vec<String> {
    v.iter_errors(plan)
        .map(|e| format!("{}: {e}", e.instance_path()))
        .collect()
}

/// `trussclimb plan WORLD ARGS --out FILE`, and the file it wrote.
fn plan(world: &str, args: &[&str]) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("plan.json");
    let run = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .arg("plan")
        .arg(world)
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(
        run.status.code(),
        Some(0),
        "plan {world} {args:?}: {}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

fn shipped_worlds() -> Vec<String> {
    let mut files: Vec<String> = std::fs::read_dir(root().join("worlds"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| p.to_str().unwrap().to_string())
        .collect();
    files.sort();
    assert!(files.len() >= 4, "{files:?}");
    files
}

#[test]
fn every_step_plan_of_the_shipped_worlds_is_valid_in_both_spaces() {
    let v = validator();
    for world in shipped_worlds() {
        for space in ["task", "joint"] {
            let p = plan(&world, &["--space", space, "--seed", "1"]);
            assert!(p.get("climb").is_none());
            assert!(!p["steps"].as_array().unwrap().is_empty());
            let e = errors(&v, &p);
            assert!(e.is_empty(), "{world} {space}: {e:#?}");
        }
    }
}

#[test]
fn every_climb_plan_of_the_shipped_worlds_is_valid() {
    let v = validator();
    let mut climbs = 0;
    for world in shipped_worlds() {
        let w = trussclimb::world::World::load(&world).unwrap();
        for c in &w.climbs {
            let p = plan(&world, &["--climb", &c.id, "--seed", "1"]);
            assert_eq!(p["climb"], json!(c.id));
            let ids: Vec<&str> = p["steps"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s["id"].as_str().unwrap())
                .collect();
            let want: Vec<String> = (1..=c.steps.len())
                .map(|k| format!("{}/{k}", c.id))
                .collect();
            assert_eq!(ids, want, "{world}");
            let e = errors(&v, &p);
            assert!(e.is_empty(), "{world} --climb {}: {e:#?}", c.id);
            climbs += 1;
        }
    }
    assert!(climbs >= 2);
}

#[test]
fn the_example_in_plan_format_is_valid() {
    let doc = std::fs::read_to_string(root().join("docs/plan-format.md")).unwrap();
    let block = doc
        .split("## Example")
        .nth(1)
        .and_then(|s| s.split("```json\n").nth(1))
        .and_then(|s| s.split("```").next())
        .expect("docs/plan-format.md has an Example section with a ```json block");
    let example: Value = serde_json::from_str(block).unwrap();
    let e = errors(&validator(), &example);
    assert!(e.is_empty(), "{e:#?}");
}

/// What a broken plan is broken by, and how.
type Breakage = (&'static str, fn(&mut Value));

#[test]
fn broken_plans_are_rejected() {
    let v = validator();
    let good = plan("paper-6d", &["--step", "S1", "--seed", "1"]);
    assert!(errors(&v, &good).is_empty());
    let broken: [Breakage; 14] = [
        ("another format", |p| {
            p["format"] = json!("trussclimb.plan/2")
        }),
        ("no steps", |p| p["steps"] = json!([])),
        ("a negative seed", |p| p["seed"] = json!(-1)),
        ("an unknown key", |p| p["author"] = json!("me")),
        ("a step without stats", |p| {
            p["steps"][0].as_object_mut().unwrap().remove("stats");
        }),
        ("an unknown step key", |p| p["steps"][0]["note"] = json!(1)),
        ("an unknown base link", |p| {
            p["steps"][0]["base_link"] = json!("g3_grasp")
        }),
        ("the same link as base and swing", |p| {
            p["steps"][0]["swing_link"] = p["steps"][0]["base_link"].clone()
        }),
        ("a three-number quaternion", |p| {
            p["steps"][0]["to_pose"]["quaternion_xyzw"] = json!([0.0, 0.0, 1.0])
        }),
        ("no samples", |p| p["steps"][0]["samples"] = json!([])),
        ("a first sample after 0", |p| {
            p["steps"][0]["samples"][0]["t"] = json!(0.5)
        }),
        ("a joint value that is a string", |p| {
            p["steps"][0]["samples"][1]["q"][2] = json!("0.1")
        }),
        ("a sample with four joints", |p| {
            p["steps"][0]["samples"][1]["q"] = json!([0.0, 0.0, 0.0, 0.0])
        }),
        ("a negative iteration count", |p| {
            p["steps"][0]["stats"]["iterations"] = json!(-3)
        }),
    ];
    for (what, breaks) in broken {
        let mut p = good.clone();
        breaks(&mut p);
        assert!(!errors(&v, &p).is_empty(), "{what} was accepted");
    }
}
