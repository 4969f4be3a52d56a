//! `trussclimb verify` as a suite and `trussclimb report merge`, end to end as CI runs them:
//! bad input refused before anything runs, shards that partition the case list, JUnit that
//! validates against a JUnit XSD, JSON Lines and recordings that survive a SIGKILL.

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};

use proptest::prelude::*;
use serde_json::Value;

fn trussclimb(args: &[&str], dir: &Path) -> Output {
    trussclimb_env(args, dir, &[])
}

fn trussclimb_env(args: &[&str], dir: &Path, env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trussclimb"));
    c.args(args).current_dir(dir);
    for k in [
        "TRUSSCLIMB_SHARD",
        "TRUSSCLIMB_SHARDS",
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "SLURM_ARRAY_TASK_MIN",
        "SLURM_ARRAY_TASK_STEP",
        "JOB_COMPLETION_INDEX",
    ] {
        c.env_remove(k);
    }
    c.envs(env.iter().copied());
    c.output().unwrap()
}

fn code(out: &Output) -> Option<i32> {
    out.status.code()
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn lines(out: &Output) -> Vec<String> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

/// Files under `dir`, recursively, relative to it.
fn files_under(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

/// Validates `xml` against tests/data/junit-10.xsd with xmllint (Debian's libxml2-utils).
/// Without xmllint the check is skipped with a note, except in CI (`CI=true`), which must
/// have it (.ci/run installs it).
fn validate_junit(xml: &Path) {
    let xsd = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/junit-10.xsd");
    let run = Command::new("xmllint")
        .arg("--noout")
        .arg("--schema")
        .arg(&xsd)
        .arg(xml)
        .output();
    match run {
        Ok(out) => assert!(
            out.status.success(),
            "{} does not validate against {}: {}",
            xml.display(),
            xsd.display(),
            stderr(&out)
        ),
        Err(e) => {
            assert!(
                std::env::var("CI").as_deref() != Ok("true"),
                "xmllint is needed in CI to validate the JUnit report: {e}"
            );
            eprintln!("note: xmllint not found ({e}); JUnit schema validation skipped");
        }
    }
}

/// An edit of a plan step.
type Edit = fn(&mut Value);

#[test]
fn a_refused_plan_exits_2_before_recording_anything() {
    let dir = tempfile::tempdir().unwrap();
    let out = trussclimb(&["plan", "paper-5d", "--out", "plan.json"], dir.path());
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    let text = std::fs::read_to_string(dir.path().join("plan.json")).unwrap();
    let plan: Value = serde_json::from_str(&text).unwrap();
    // Each edit is in the plan's third step: the two steps before it would have been
    // simulated and recorded before the edit was found.
    let edits: [(&str, Edit); 3] = [
        ("base_link", |s| s["base_link"] = "g3_grasp".into()),
        ("to_pose", |s| {
            s["to_pose"]["position"][2] =
                (s["to_pose"]["position"][2].as_f64().unwrap() + 0.1).into()
        }),
        ("does not start holding its from-foothold", |s| {
            let q = &mut s["samples"][0]["q"][0];
            *q = (q.as_f64().unwrap() + 0.2).into()
        }),
    ];
    for (why, edit) in edits {
        let mut p = plan.clone();
        edit(&mut p["steps"][2]);
        std::fs::write(dir.path().join("edited.json"), p.to_string()).unwrap();
        let out = trussclimb(
            &[
                "verify",
                "paper-5d",
                "--plan",
                "edited.json",
                "--record",
                "r.mcap",
            ],
            dir.path(),
        );
        assert_eq!(code(&out), Some(2), "{why}: {}", stderr(&out));
        assert!(stderr(&out).contains(why), "{why}: {}", stderr(&out));
        assert_eq!(
            files_under(dir.path()),
            ["edited.json", "plan.json"],
            "{why}: no recording, partial or whole"
        );
    }
    // The plan as planned passes, and is recorded.
    let out = trussclimb(
        &[
            "verify",
            "paper-5d",
            "--plan",
            "plan.json",
            "--record",
            "r.mcap",
        ],
        dir.path(),
    );
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    assert!(dir.path().join("r.mcap").exists());
}

#[test]
fn a_plan_verified_in_another_world_than_its_own_warns_and_without_a_world_uses_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let out = trussclimb(
        &["plan", "paper-6d", "--step", "S1", "--out", "p.json"],
        dir.path(),
    );
    assert_eq!(code(&out), Some(0));
    // No world named: the plan's (paper-6d), so the robot matches and it passes.
    let out = trussclimb(
        &["verify", "--plan", "p.json", "--record", "r.mcap"],
        dir.path(),
    );
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    // The same world spelt as its file: no warning.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds/paper-6d.toml");
    let file = file.to_str().unwrap();
    let out = trussclimb(
        &["verify", file, "--plan", "p.json", "--record", "r.mcap"],
        dir.path(),
    );
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    // Another world: a warning naming both, then the robot check refuses it.
    let out = trussclimb(&["verify", "paper-5d", "--plan", "p.json"], dir.path());
    assert_eq!(code(&out), Some(2));
    assert!(
        stderr(&out).contains("was made in world \"paper-6d\"; verifying it in \"paper-5d\""),
        "{}",
        stderr(&out)
    );
}

#[test]
fn bad_input_anywhere_in_a_suite_exits_2_before_any_case_runs() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("broken.toml"),
        "name = \"x\"\n[[poles]]\nid = 3\n",
    )
    .unwrap();
    std::fs::create_dir(dir.path().join("empty")).unwrap();
    for (args, why) in [
        (vec!["paper-5d", "broken.toml"], "broken.toml"),
        (vec!["paper-5d", "missing.toml"], "missing.toml"),
        (
            vec!["paper-5d", "paper-6d", "--step", "S9"],
            "no step \"S9\"",
        ),
        (vec!["paper-5d", "paper-5d"], "given twice"),
        (vec!["empty"], "no world file"),
        (vec!["nothing-*.toml"], "no world file"),
        (vec!["paper-5d", "--seeds", "5..2"], "is empty"),
        (vec!["paper-5d", "--seeds", "1..x"], "--seeds"),
        (vec!["paper-5d", "--shard", "3/3"], "shard 3/3"),
        (
            vec!["paper-5d", "paper-6d", "--record", "r.mcap"],
            "--record-dir",
        ),
    ] {
        let mut a = vec!["verify"];
        a.extend(args.iter().copied());
        a.extend(["--jsonl", "out.jsonl"]);
        let out = trussclimb(&a, dir.path());
        assert_eq!(code(&out), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(why), "{args:?}: {}", stderr(&out));
        assert!(
            !dir.path().join("out.jsonl").exists(),
            "{args:?}: nothing ran, nothing written"
        );
        assert!(lines(&out).is_empty(), "{args:?}: {:?}", lines(&out));
    }
}

/// The case ids `verify --list` prints for `args` (and `env`).
fn list(args: &[&str], env: &[(&str, &str)]) -> Vec<String> {
    let dir = std::env::temp_dir();
    let mut a = vec!["verify", "--list"];
    a.extend_from_slice(args);
    let out = trussclimb_env(&a, &dir, env);
    assert_eq!(code(&out), Some(0), "{a:?}: {}", stderr(&out));
    lines(&out)
}

const WORLDS: [&str; 4] = ["paper-5d", "paper-6d", "climb-5d", "climb-6d"];

#[test]
fn the_case_list_has_stable_ids_for_every_step_and_climb_of_every_world_and_seed() {
    let ids = list(&["paper-5d", "climb-6d", "--seeds", "2..3"], &[]);
    let expected: Vec<String> = ["S1", "S2", "C1-1", "C1-2", "C1-3", "C1"]
        .iter()
        .flat_map(|s| [2, 3].map(|k| format!("paper-5d/{s}/seed{k}")))
        .chain(
            ["C1-1", "C1-2", "C1-3", "C1-4", "C1-5", "C1-6", "C1"]
                .iter()
                .flat_map(|s| [2, 3].map(|k| format!("climb-6d/{s}/seed{k}"))),
        )
        .collect();
    assert_eq!(ids, expected);
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds");
    let from_dir = list(&[dir.to_str().unwrap(), "--climb", "C1"], &[]);
    let pattern = dir.join("*-5d.toml");
    let from_glob = list(&[pattern.to_str().unwrap(), "--climb", "C1"], &[]);
    assert_eq!(
        from_dir,
        [
            "bridge-5d",
            "climb-5d",
            "climb-6d",
            "paper-5d",
            "paper-6d-mesh",
            "paper-6d",
            "tower-6d"
        ]
        .map(|w| format!("{w}/C1/seed1"))
    );
    assert_eq!(
        from_glob,
        [
            "bridge-5d/C1/seed1",
            "climb-5d/C1/seed1",
            "paper-5d/C1/seed1"
        ]
    );
}

#[test]
fn the_shard_is_taken_from_each_engines_environment() {
    let args = ["paper-5d", "paper-6d", "--seeds", "1..4"];
    let by_option = list(&[&args[..], &["--shard", "2/3"]].concat(), &[]);
    assert!(!by_option.is_empty());
    let slurm = [
        ("SLURM_ARRAY_TASK_ID", "12"),
        ("SLURM_ARRAY_TASK_MIN", "10"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    assert_eq!(list(&args, &slurm), by_option);
    let k8s = [("JOB_COMPLETION_INDEX", "2"), ("TRUSSCLIMB_SHARDS", "3")];
    assert_eq!(list(&args, &k8s), by_option);
    let k8s = [("JOB_COMPLETION_INDEX", "2")];
    assert_eq!(
        list(&[&args[..], &["--shard-count", "3"]].concat(), &k8s),
        by_option
    );
    assert_eq!(list(&args, &[("TRUSSCLIMB_SHARD", "2/3")]), by_option);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4))]

    /// The shards 0/n … n−1/n of any ordering of the same worlds and seeds are disjoint and
    /// together are the unsharded case list.
    #[test]
    fn shards_partition_the_case_list_whatever_the_argument_order(
        worlds in Just(WORLDS.to_vec()).prop_shuffle(),
        seeds in Just((1..=5).collect::<Vec<u32>>()).prop_shuffle(),
    ) {
        let seeds = seeds.iter().map(u32::to_string).collect::<Vec<_>>().join(",");
        let mut args: Vec<&str> = worlds.clone();
        args.extend(["--seeds", &seeds]);
        let mut whole = list(&args, &[]);
        let mut reference = list(&[&WORLDS[..], &["--seeds", "1..5"]].concat(), &[]);
        whole.sort();
        reference.sort();
        prop_assert_eq!(&whole, &reference);
        // 6 + 6 + 7 + 7 steps and climbs, 5 seeds.
        prop_assert_eq!(whole.len(), 26 * 5);
        for n in [1usize, 2, 3, 7] {
            let mut union = Vec::new();
            for i in 0..n {
                let shard = format!("{i}/{n}");
                union.extend(list(&[&args[..], &["--shard", &shard]].concat(), &[]));
            }
            union.sort();
            prop_assert_eq!(&union, &whole, "n = {}", n);
        }
    }
}

#[test]
fn a_suite_runs_cases_in_parallel_with_junit_that_validates_and_verify_json_fields() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "verify",
        "paper-6d",
        "--step",
        "S1",
        "--seeds",
        "1..2",
        "-j",
        "2",
        "--junit",
        "ok.xml",
        "--jsonl",
        "ok.jsonl",
        "--record-dir",
        "rec",
    ];
    let out = trussclimb(&args, dir.path());
    assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    let stdout = lines(&out);
    assert!(
        stdout
            .iter()
            .any(|l| l.starts_with("PASS paper-6d/S1/seed1 ("))
    );
    assert!(
        stdout
            .iter()
            .any(|l| l.starts_with("PASS paper-6d/S1/seed2 ("))
    );
    assert!(
        stdout
            .iter()
            .any(|l| l.starts_with("PASS: 2 of 2 cases pass"))
    );
    validate_junit(&dir.path().join("ok.xml"));
    assert!(
        files_under(&dir.path().join("rec")).is_empty(),
        "passing cases are not recorded by default"
    );
    let jsonl = std::fs::read_to_string(dir.path().join("ok.jsonl")).unwrap();
    let rows: Vec<Value> = jsonl
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(rows[0]["format"], "trussclimb.cases/1");
    assert_eq!(rows.len(), 3);
    let case = rows
        .iter()
        .find(|r| r["id"] == "paper-6d/S1/seed1")
        .unwrap();
    // The same fields as `verify --json` for the case.
    let single = trussclimb(
        &[
            "verify", "paper-6d", "--step", "S1", "--seed", "1", "--json", "--record", "s.mcap",
        ],
        dir.path(),
    );
    let single: Value = serde_json::from_slice(&single.stdout).unwrap();
    for field in ["pass", "world", "robot", "seed", "climb", "interrupted"] {
        assert_eq!(case[field], single[field], "{field}");
    }
    assert_eq!(
        case["steps"][0]["cross_check"],
        single["steps"][0]["cross_check"]
    );
    assert_eq!(
        case["steps"][0]["clearance"],
        single["steps"][0]["clearance"]
    );
}

#[test]
fn a_failing_case_in_junit_names_the_contact_and_its_recording() {
    let dir = tempfile::tempdir().unwrap();
    common::straight_plan(dir.path());
    let args = [
        "verify",
        "paper-5d",
        "--plan",
        "straight.json",
        "--junit",
        "fail.xml",
        "--jsonl",
        "fail.jsonl",
        "--record-dir",
        "rec",
    ];
    let out = trussclimb(&args, dir.path());
    assert_eq!(code(&out), Some(1), "{}", stderr(&out));
    let xml_path = dir.path().join("fail.xml");
    validate_junit(&xml_path);
    let xml = std::fs::read_to_string(&xml_path).unwrap();
    let report = quick_junit::Report::deserialize_from_str(&xml).unwrap();
    let case = &report.test_suites[0].test_cases[0];
    assert_eq!(case.name.as_str(), "paper-5d/straight.json");
    let quick_junit::TestCaseStatus::NonSuccess {
        kind,
        message,
        ty,
        description,
        ..
    } = &case.status
    else {
        panic!("the case fails: {xml}");
    };
    assert_eq!(*kind, quick_junit::NonSuccessKind::Failure);
    assert!(
        ty.as_ref().unwrap().as_str().starts_with("contact"),
        "{xml}"
    );
    let message = message.as_ref().unwrap().as_str();
    assert!(message.starts_with("step S1: CONTACT "), "{message}");
    assert!(
        message.contains(" vs pole ") && message.contains("depth ") && message.contains("t = "),
        "{message}"
    );
    let text = description.as_ref().unwrap().as_str();
    assert!(
        text.contains("recording: rec/paper-5d/straight.json.mcap"),
        "{text}"
    );
    assert_eq!(
        files_under(&dir.path().join("rec")),
        ["paper-5d/straight.json.mcap"]
    );
    let replay = trussclimb(
        &["replay", "rec/paper-5d/straight.json.mcap", "--json"],
        dir.path(),
    );
    assert_eq!(code(&replay), Some(0), "{}", stderr(&replay));
}

#[test]
fn report_merge_joins_shards_and_refuses_a_missing_or_duplicated_one() {
    let dir = tempfile::tempdir().unwrap();
    let suite = [
        "verify", "paper-6d", "--step", "S2", "--seeds", "1..3", "-j", "1",
    ];
    for i in 0..2 {
        let shard = format!("{i}/2");
        let jsonl = format!("s{i}.jsonl");
        let out = trussclimb(
            &[&suite[..], &["--shard", &shard, "--jsonl", &jsonl]].concat(),
            dir.path(),
        );
        assert_eq!(code(&out), Some(0), "{}", stderr(&out));
    }
    let out = trussclimb(
        &[&suite[..], &["--jsonl", "whole.jsonl"]].concat(),
        dir.path(),
    );
    assert_eq!(code(&out), Some(0));
    let merged = trussclimb(
        &[
            "report", "merge", "s1.jsonl", "s0.jsonl", "--junit", "all.xml", "--json",
        ],
        dir.path(),
    );
    assert_eq!(code(&merged), Some(0), "{}", stderr(&merged));
    validate_junit(&dir.path().join("all.xml"));
    let m: Value = serde_json::from_slice(&merged.stdout).unwrap();
    let ids: Vec<&str> = m["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["id"].as_str().unwrap())
        .collect();
    assert_eq!(
        ids,
        [
            "paper-6d/S2/seed1",
            "paper-6d/S2/seed2",
            "paper-6d/S2/seed3"
        ],
        "in suite order"
    );
    let whole = trussclimb(&["report", "merge", "whole.jsonl", "--json"], dir.path());
    let w: Value = serde_json::from_slice(&whole.stdout).unwrap();
    for (a, b) in m["cases"]
        .as_array()
        .unwrap()
        .iter()
        .zip(w["cases"].as_array().unwrap())
    {
        assert_eq!(
            a["steps"][0]["cross_check"], b["steps"][0]["cross_check"],
            "{}",
            a["id"]
        );
        assert_eq!(a["exit_code"], b["exit_code"]);
    }
    for (files, why) in [
        (vec!["s0.jsonl"], "shard 1/2 missing"),
        (vec!["s0.jsonl", "s1.jsonl", "s1.jsonl"], "given twice"),
        (vec!["s0.jsonl", "whole.jsonl"], "is not of the suite"),
    ] {
        let out = trussclimb(&[&["report", "merge"][..], &files].concat(), dir.path());
        assert_eq!(code(&out), Some(2), "{files:?}");
        assert!(stderr(&out).contains(why), "{files:?}: {}", stderr(&out));
    }
}

#[test]
fn report_merge_refuses_a_shard_cut_short_or_with_a_case_twice() {
    let dir = tempfile::tempdir().unwrap();
    let suite = [
        "verify", "paper-6d", "--step", "S2", "--seeds", "1..3", "-j", "1",
    ];
    for i in 0..2 {
        let shard = format!("{i}/2");
        let jsonl = format!("s{i}.jsonl");
        let args = [&suite[..], &["--shard", &shard, "--jsonl", &jsonl]].concat();
        assert_eq!(code(&trussclimb(&args, dir.path())), Some(0));
    }
    // A shard cut short (its last case lost) and one with a case twice.
    let s0 = std::fs::read_to_string(dir.path().join("s0.jsonl")).unwrap();
    let s1 = std::fs::read_to_string(dir.path().join("s1.jsonl")).unwrap();
    let (longer, other) = if s0.lines().count() > s1.lines().count() {
        (&s0, "s1.jsonl")
    } else {
        (&s1, "s0.jsonl")
    };
    let kept: Vec<&str> = longer.lines().collect();
    std::fs::write(
        dir.path().join("cut.jsonl"),
        kept[..kept.len() - 1].join("\n"),
    )
    .unwrap();
    let twice = format!("{longer}{}\n", kept[kept.len() - 1]);
    std::fs::write(dir.path().join("twice.jsonl"), twice).unwrap();
    for (file, why) in [
        ("cut.jsonl", "has no result"),
        ("twice.jsonl", "is there twice"),
    ] {
        let out = trussclimb(&["report", "merge", file, other], dir.path());
        assert_eq!(code(&out), Some(2), "{file}");
        assert!(stderr(&out).contains(why), "{file}: {}", stderr(&out));
    }
}

#[test]
fn a_suite_killed_midway_leaves_parsable_json_lines_and_no_half_written_recording() {
    let dir = tempfile::tempdir().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args([
            "verify",
            "paper-5d",
            "paper-6d",
            "--seeds",
            "1..3",
            "-j",
            "2",
            "--jsonl",
            "k.jsonl",
            "--record-dir",
            "rec",
            "--record-all",
        ])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let jsonl = dir.path().join("k.jsonl");
    // Until two cases have finished (the header and two lines), then SIGKILL.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(300);
    while std::fs::read_to_string(&jsonl).map_or(0, |t| t.lines().count()) < 3 {
        assert!(std::time::Instant::now() < deadline, "no case finished");
        assert!(
            child.try_wait().unwrap().is_none(),
            "the suite ended before it was killed"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let text = std::fs::read_to_string(&jsonl).unwrap();
    let rows: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).expect("every line parses"))
        .collect();
    assert!(
        rows.len() >= 3 && rows.len() < 1 + 36,
        "killed midway: {} lines",
        rows.len()
    );
    let finished: Vec<String> = files_under(&dir.path().join("rec"))
        .into_iter()
        .filter(|f| !f.ends_with(".partial.mcap"))
        .collect();
    assert!(!finished.is_empty());
    for f in &finished {
        let out = trussclimb(&["replay", &format!("rec/{f}"), "--json"], dir.path());
        assert_eq!(code(&out), Some(0), "{f}: {}", stderr(&out));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["verdict"]["pass"], true, "{f} is whole, with its verdict");
    }
    for r in &rows[1..] {
        let rec = r["recording"].as_str().unwrap();
        assert!(dir.path().join(rec).exists(), "{rec}");
    }
}
