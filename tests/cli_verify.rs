//! `trussclimb verify` end to end, as a user runs it.

mod common;

use std::process::Command;

fn trussclimb(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn verify_passes_records_and_gives_byte_identical_recordings_for_equal_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "verify", "paper-6d", "--step", "S1", "--seed", "4", "--record", "run.mcap",
    ];
    let first = trussclimb(&args, dir.path());
    assert_eq!(
        first.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let a = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let second = trussclimb(&args, dir.path());
    assert_eq!(second.status.code(), Some(0));
    let b = std::fs::read(dir.path().join("run.mcap")).unwrap();
    assert!(
        a == b,
        "recordings differ ({} vs {} bytes)",
        a.len(),
        b.len()
    );
    let replay = trussclimb(&["replay", "run.mcap", "--json"], dir.path());
    let v: serde_json::Value = serde_json::from_slice(&replay.stdout).unwrap();
    assert_eq!(v["verdict"]["pass"], serde_json::json!(true));
    assert_eq!(v["contact_count"], serde_json::json!(0));
}

#[test]
fn verify_of_a_hand_made_plan_through_a_pole_fails_with_exit_1_and_bad_plans_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    common::straight_plan(dir.path());
    let text = std::fs::read_to_string(dir.path().join("plan.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let out = trussclimb(
        &[
            "verify",
            "paper-5d",
            "--plan",
            "straight.json",
            "--json",
            "--record",
            "s.mcap",
        ],
        dir.path(),
    );
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["pass"], serde_json::json!(false));
    assert!(!r["steps"][0]["contacts"].as_array().unwrap().is_empty());
    // Malformed plans are bad input.
    std::fs::write(dir.path().join("bad.json"), &text[..text.len() / 2]).unwrap();
    let out = trussclimb(&["verify", "paper-5d", "--plan", "bad.json"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    // Each edited plan is bad input (exit 2), and stderr says why.
    let bad = |plan: &serde_json::Value, why: &str| {
        std::fs::write(dir.path().join("edited.json"), plan.to_string()).unwrap();
        let out = trussclimb(&["verify", "paper-5d", "--plan", "edited.json"], dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{why}: {stderr}");
        assert!(stderr.contains(why), "{why}: {stderr}");
    };
    let mut nan = v.clone();
    nan["steps"][0]["samples"][3]["q"][0] = serde_json::json!("NaN");
    bad(&nan, "not a valid trussclimb.plan/1 plan");
    // A first sample off the from-foothold: the simulation would start where the robot
    // never was (it ran, and passed where it met no pole).
    let mut off = v.clone();
    let q0: Vec<f64> = serde_json::from_value(off["steps"][0]["samples"][0]["q"].clone()).unwrap();
    off["steps"][0]["samples"][0]["q"] =
        serde_json::json!(q0.iter().map(|x| x + 0.2).collect::<Vec<_>>());
    bad(&off, "does not start holding its from-foothold");
    // A last sample past the longest step simulated (its step count overflowed before and
    // the motion went unsimulated): bad input, whatever the size.
    for t in [1e6, 1e300] {
        let mut long = v.clone();
        let last = long["steps"][0]["samples"].as_array().unwrap().len() - 1;
        long["steps"][0]["samples"][last]["t"] = serde_json::json!(t);
        bad(&long, "at most 3600 s");
    }
}

#[test]
fn a_plan_sample_outside_a_joint_limit_fails_and_names_the_joint() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["plan", "paper-5d", "--step", "S1", "--out", "plan.json"];
    assert_eq!(trussclimb(&args, dir.path()).status.code(), Some(0));
    let text = std::fs::read_to_string(dir.path().join("plan.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let verify = |v: &serde_json::Value| {
        std::fs::write(dir.path().join("p.json"), serde_json::to_string(v).unwrap()).unwrap();
        let args = ["verify", "paper-5d", "--plan", "p.json", "--json"];
        let out = trussclimb(&args, dir.path());
        let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (out.status.code(), r["steps"][0].clone())
    };
    let (code, step) = verify(&v);
    assert_eq!(code, Some(0), "{step}");
    assert_eq!(step["joint_limit_violations"], serde_json::json!([]));
    // Joint t1 (index 1 of i1 t1 t2 t3 i2) is limited to ±120° in climbot5d.urdf: one sample
    // in the middle of the plan goes 1 mrad past the upper limit.
    let samples = v["steps"][0]["samples"].as_array_mut().unwrap();
    let mid = samples.len() / 2;
    let t = samples[mid]["t"].as_f64().unwrap();
    samples[mid]["q"][1] = serde_json::json!(120f64.to_radians() + 1e-3);
    let (code, step) = verify(&v);
    assert_eq!(code, Some(1), "{step}");
    assert_eq!(step["pass"], serde_json::json!(false));
    let violation = &step["joint_limit_violations"][0];
    assert_eq!(violation["joint"], serde_json::json!("t1"));
    assert_eq!(violation["samples"], serde_json::json!(1));
    let t0 = v["steps"][0]["samples"][0]["t"].as_f64().unwrap();
    assert!((violation["first_time"].as_f64().unwrap() - (t - t0)).abs() < 1e-12);
}

#[test]
fn broken_urdfs_and_truncated_recordings_are_bad_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let world = std::fs::read_to_string(root.join("worlds/paper-5d.toml")).unwrap();
    std::fs::write(
        dir.path().join("w.toml"),
        world.replace("robot = \"climbot5d\"", "robot = \"bot.urdf\""),
    )
    .unwrap();
    let urdf = std::fs::read_to_string(root.join("urdf/climbot5d.urdf")).unwrap();
    for (what, text) in [
        ("cut", urdf[..urdf.len() / 3].to_string()),
        (
            "NaN effort",
            urdf.replace("effort=\"80\"", "effort=\"nan\""),
        ),
        (
            // (Another axis is another robot, solved by the numerical IK: not bad input.)
            "zero axis",
            urdf.replace("<axis xyz=\"1 0 0\"/>", "<axis xyz=\"0 0 0\"/>"),
        ),
        ("no grasp frame", urdf.replace("g2_grasp", "g2_tip")),
        // Past f64's precision in the segment distances (it was judged clear of every pole).
        (
            "1e30 m tube",
            urdf.replace("length=\"0.3\"", "length=\"1e30\""),
        ),
        (
            "negative mass",
            urdf.replace("<mass value=\"1.0\"/>", "<mass value=\"-1\"/>"),
        ),
        ("NaN inertia", urdf.replace("ixx=\"0.01\"", "ixx=\"nan\"")),
        (
            "negative damping",
            urdf.replace("damping=\"0.1\"", "damping=\"-1\""),
        ),
        (
            "NaN friction",
            urdf.replace("friction=\"0\"", "friction=\"nan\""),
        ),
        (
            "NaN visual",
            urdf.replace(
                "<visual name=\"tube\">\n      <origin xyz=\"0 0 0.15\" rpy=\"0 0 0\"/>",
                "<visual name=\"tube\">\n      <origin xyz=\"0 0 0.15\" rpy=\"0 nan 0\"/>",
            ),
        ),
    ] {
        assert_ne!(text, urdf, "{what}: the edit applies");
        std::fs::write(dir.path().join("bot.urdf"), text).unwrap();
        let out = trussclimb(&["check", "w.toml"], dir.path());
        assert_eq!(out.status.code(), Some(2), "{what}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains("bot.urdf"),
            "{what}: names the file"
        );
    }
    // A recording cut short: what is there is shown, and the cut is bad input.
    let rec = trussclimb(
        &["verify", "paper-6d", "--step", "S1", "--record", "r.mcap"],
        dir.path(),
    );
    assert_eq!(rec.status.code(), Some(0));
    let bytes = std::fs::read(dir.path().join("r.mcap")).unwrap();
    std::fs::write(dir.path().join("cut.mcap"), &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = trussclimb(&["replay", "cut.mcap"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stdout).contains("TRUNCATED"));
    assert!(String::from_utf8_lossy(&out.stderr).contains("truncated"));
    // Corrupt bytes: bad input, never a panic. The first chunk's uncompressed size made
    // huge (mcap's ChunkReader allocated it and aborted), then bytes flipped here and there
    // (caught by the chunk and data-section CRCs).
    let mut at = mcap::MAGIC.len();
    while bytes[at] != mcap::records::op::CHUNK {
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    let mut huge = bytes.clone();
    // opcode, record length, message start and end time, then the uncompressed size.
    huge[at + 25..at + 33].copy_from_slice(&(u64::MAX / 3).to_le_bytes());
    let flips = [3, 5, 7, 11].map(|k| {
        let mut b = bytes.clone();
        let i = b.len() * k / 13;
        b[i] ^= 0x55;
        b
    });
    for (k, corrupt) in std::iter::once(huge).chain(flips).enumerate() {
        std::fs::write(dir.path().join("bad.mcap"), &corrupt).unwrap();
        let out = trussclimb(&["replay", "bad.mcap"], dir.path());
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "case {k}: {stderr}");
        assert!(stderr.contains("corrupt"), "case {k}: {stderr}");
    }
}

#[test]
fn planner_options_out_of_range_are_bad_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    for (option, value) in [
        ("--max-nodes", "1"),
        ("--time-limit", "0"),
        ("--time-limit", "nan"),
        // Past what a Duration holds (it panicked converting it).
        ("--time-limit", "1e300"),
        ("--margin", "nan"),
        ("--retreat", "inf"),
        ("--accel-limit", "0"),
    ] {
        let out = trussclimb(
            &["plan", "paper-5d", "--step", "S1", option, value],
            dir.path(),
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{option} {value}: {stderr}");
        assert!(stderr.contains(option), "{option} {value}: {stderr}");
    }
}

#[test]
fn a_climb_plan_whose_step_starts_off_where_the_last_ended_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let out = trussclimb(
        &["plan", "paper-5d", "--climb", "C1", "--out", "climb.json"],
        dir.path(),
    );
    assert_eq!(out.status.code(), Some(0));
    let text = std::fs::read_to_string(dir.path().join("climb.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // One joint of the second leg's first sample 1 mrad off: the leg would start from the
    // simulated joints and jump to its plan.
    let q = &mut v["steps"][1]["samples"][0]["q"][2];
    *q = serde_json::json!(q.as_f64().unwrap() + 1e-3);
    std::fs::write(
        dir.path().join("jump.json"),
        serde_json::to_string(&v).unwrap(),
    )
    .unwrap();
    let out = trussclimb(&["verify", "paper-5d", "--plan", "jump.json"], dir.path());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("does not start where the climb's step before it ended"),
        "{stderr}"
    );
    // The plan as written passes.
    let out = trussclimb(&["verify", "paper-5d", "--plan", "climb.json"], dir.path());
    assert_eq!(out.status.code(), Some(0));
}
