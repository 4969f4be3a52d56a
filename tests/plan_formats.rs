//! Plans from other tools: a plan trussclimb made, written as a ROS 2 bag (MCAP, CDR
//! `JointTrajectory`), CSV and JSON `JointTrajectory`, verifies like the plan itself; the bag
//! is decoded here byte by byte without the CDR crate; bad inputs exit 2 naming the row or
//! the message; a trajectory through a pole fails naming the contact.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Serialize;
use serde_json::Value;
use trussclimb::planfile::{PlanFile, PlanStep, Sample};
use trussclimb::trajectory::bag;
use trussclimb::trajectory::ros::{
    DisplayTrajectoryHead, Header, JointTrajectory, JointTrajectoryPoint, RobotTrajectory, Stamp,
};

fn trussclimb(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(args)
        .output()
        .expect("run trussclimb");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `plan paper-5d --step STEP --format FORMAT --out FILE` (plus `extra`).
fn plan(dir: &Path, step: &str, format: &str, name: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let mut args = vec![
        "plan",
        "paper-5d",
        "--step",
        step,
        "--format",
        format,
        "--out",
        s(&out),
    ];
    args.extend_from_slice(extra);
    let (code, _, err) = trussclimb(&args);
    assert_eq!(code, 0, "plan --format {format}: {err}");
    out
}

/// `verify paper-5d --plan FILE --step STEP --json` (plus `extra`): exit code and verdict.
fn verify(dir: &Path, file: &Path, step: &str, extra: &[&str]) -> (i32, Value) {
    let rec = dir.join("run.mcap");
    let mut args = vec![
        "verify",
        "paper-5d",
        "--plan",
        s(file),
        "--step",
        step,
        "--json",
        "--record",
        s(&rec),
    ];
    args.extend_from_slice(extra);
    let (code, out, err) = trussclimb(&args);
    let v = serde_json::from_str(&out).unwrap_or_else(|_| panic!("verify JSON: {out} {err}"));
    (code, v)
}

/// Bad input: exit 2, and stderr's one line.
fn refused(dir: &Path, file: &Path, step: &str, extra: &[&str]) -> String {
    let rec = dir.join("bad.mcap");
    let mut args = vec![
        "verify",
        "paper-5d",
        "--plan",
        s(file),
        "--step",
        step,
        "--record",
        s(&rec),
    ];
    args.extend_from_slice(extra);
    let (code, _, err) = trussclimb(&args);
    assert_eq!(code, 2, "{}: {err}", file.display());
    err
}

/// The verdict's steps without the wall-clock fields.
fn steps(v: &Value) -> Value {
    let mut steps = v["steps"].clone();
    for st in steps.as_array_mut().unwrap() {
        let m = st.as_object_mut().unwrap();
        m.remove("wall_time_s");
        m.remove("realtime_factor");
    }
    steps
}

fn read_plan(path: &Path) -> PlanFile {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_plan_as_bag_csv_and_joint_trajectory_json_verifies_like_the_plan() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let json = plan(d, "S1", "trussclimb", "s1.json", &[]);
    let (code, reference) = verify(d, &json, "S1", &[]);
    assert_eq!((code, &reference["pass"]), (0, &Value::Bool(true)));
    let reference = steps(&reference);
    // CSV keeps every f64 (radians, or degrees and back): the very same run.
    for (name, units) in [("s1.csv", "rad"), ("s1-deg.csv", "deg")] {
        let csv = plan(d, "S1", "csv", name, &["--units", units]);
        let (code, v) = verify(d, &csv, "S1", &["--units", units]);
        assert_eq!(code, 0, "{name}");
        assert_eq!(steps(&v), reference, "{name}");
        assert_eq!(
            v["import"]["segments_split"], 0,
            "{name}: a plan is dense already"
        );
    }
    // Bags and JSON JointTrajectory round the times to the nanosecond: the same verdict,
    // contacts and cross-check counts, every figure within f32 rounding of the physics.
    for (format, name) in [
        ("ros2-bag", "s1.mcap"),
        ("joint-trajectory-json", "s1.jt.json"),
    ] {
        let file = plan(d, "S1", format, name, &[]);
        let (code, v) = verify(d, &file, "S1", &[]);
        assert_eq!(code, 0, "{name}");
        let got = steps(&v);
        assert_eq!(got[0]["pass"], reference[0]["pass"]);
        assert_eq!(got[0]["contacts"], reference[0]["contacts"]);
        assert_eq!(got[0]["cross_check"], reference[0]["cross_check"]);
        assert_eq!(got[0]["steps"], reference[0]["steps"]);
        common::assert_json_close(&got, &reference, 1e-6, name);
        let n = read_plan(&json).steps[0].samples.len();
        assert_eq!(v["import"]["points"], n);
    }
}

/// A little-endian CDR reader written from the XCDR1 rules (4-byte encapsulation header,
/// then each primitive aligned to its size from the end of the header; a string is its
/// length with the NUL, its bytes and the NUL; a sequence its length and its elements).
struct Cdr<'a> {
    data: &'a [u8],
    at: usize,
}

impl Cdr<'_> {
    fn new(data: &[u8]) -> Cdr<'_> {
        assert_eq!(&data[..4], &[0, 1, 0, 0], "CDR little endian, no options");
        Cdr { data, at: 4 }
    }
    fn take(&mut self, n: usize) -> &[u8] {
        while !(self.at - 4).is_multiple_of(n.min(8)) {
            self.at += 1;
        }
        self.at += n;
        &self.data[self.at - n..self.at]
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take(8).try_into().unwrap())
    }
    fn string(&mut self) -> String {
        let n = self.u32() as usize;
        let bytes = &self.data[self.at..self.at + n];
        self.at += n;
        assert_eq!(bytes[n - 1], 0, "a CDR string ends in NUL");
        String::from_utf8(bytes[..n - 1].to_vec()).unwrap()
    }
    fn f64s(&mut self) -> Vec<f64> {
        let n = self.u32();
        (0..n).map(|_| self.f64()).collect()
    }
}

#[test]
fn the_bag_is_a_ros2_bag_of_cdr_joint_trajectories_decoded_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let json = plan(d, "S2", "trussclimb", "s2.json", &[]);
    let bag_path = plan(d, "S2", "ros2-bag", "s2.mcap", &["--topic", "/climb/plan"]);
    let step = read_plan(&json).steps.remove(0);
    let bytes = std::fs::read(&bag_path).unwrap();
    let messages: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(messages.len(), 1);
    let m = &messages[0];
    let schema = m.channel.schema.as_ref().unwrap();
    assert_eq!(
        (
            m.channel.topic.as_str(),
            m.channel.message_encoding.as_str()
        ),
        ("/climb/plan", "cdr")
    );
    assert_eq!(
        (schema.name.as_str(), schema.encoding.as_str()),
        ("trajectory_msgs/msg/JointTrajectory", "ros2msg")
    );
    let text = std::str::from_utf8(&schema.data).unwrap();
    let sep = format!("{}\n", "=".repeat(80));
    let sections: Vec<&str> = text.split(&sep).collect();
    assert_eq!(
        sections[0],
        "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n"
    );
    for dep in [
        "MSG: std_msgs/Header\n",
        "MSG: builtin_interfaces/Time\n",
        "MSG: trajectory_msgs/JointTrajectoryPoint\nfloat64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\nbuiltin_interfaces/Duration time_from_start\n",
        "MSG: builtin_interfaces/Duration\n",
    ] {
        assert!(sections.iter().any(|s| s.starts_with(dep)), "{dep}");
    }
    let mut r = Cdr::new(&m.data);
    assert_eq!((r.u32(), r.u32(), r.string()), (0, 0, String::new()));
    let names: Vec<String> = (0..r.u32()).map(|_| r.string()).collect();
    assert_eq!(names, step.joint_names);
    let n = r.u32() as usize;
    assert_eq!(n, step.samples.len());
    for sample in &step.samples {
        let positions = r.f64s();
        let rest: Vec<Vec<f64>> = (0..3).map(|_| r.f64s()).collect();
        let (sec, nanosec) = (r.u32(), r.u32());
        assert_eq!(positions, sample.q, "positions bit for bit");
        assert!(rest.iter().all(Vec::is_empty));
        let t = f64::from(sec) + f64::from(nanosec) / 1e9;
        assert!((t - sample.t).abs() <= 0.5e-9, "{t} vs {}", sample.t);
    }
    assert_eq!(r.at, m.data.len(), "nothing after the last point");
}

#[test]
fn one_tiny_message_has_the_cdr_bytes_worked_out_by_hand() {
    let msg = JointTrajectory {
        header: Header {
            stamp: Stamp { sec: 1, nanosec: 2 },
            frame_id: "w".into(),
        },
        joint_names: vec!["a".into()],
        points: vec![JointTrajectoryPoint {
            positions: vec![0.5],
            time_from_start: Stamp { sec: 3, nanosec: 4 },
            ..JointTrajectoryPoint::default()
        }],
    };
    #[rustfmt::skip]
    let expected: Vec<u8> = vec![
        0, 1, 0, 0,             // encapsulation: CDR little endian, no options
        1, 0, 0, 0, 2, 0, 0, 0, // header.stamp: sec, nanosec
        2, 0, 0, 0, b'w', 0,    // header.frame_id: length with NUL, "w", NUL
        0, 0,                   // padding to 4
        1, 0, 0, 0,             // joint_names: 1
        2, 0, 0, 0, b'a', 0,    // "a"
        0, 0,                   // padding to 4
        1, 0, 0, 0,             // points: 1
        1, 0, 0, 0,             // positions: 1
        0, 0, 0, 0,             // padding to 8 (offset 36 → 40 after the header)
        0, 0, 0, 0, 0, 0, 0xe0, 0x3f, // 0.5
        0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, // velocities, accelerations, effort: empty
        3, 0, 0, 0, 4, 0, 0, 0, // time_from_start: sec, nanosec
    ];
    assert_eq!(bag::encode(&msg).unwrap(), expected);
}

/// The step's samples as CSV with the columns in `order` (indices into the joints).
fn csv_in_order(step: &PlanStep, order: &[usize]) -> String {
    let mut out = String::from("time");
    for &k in order {
        out += &format!(",{}", step.joint_names[k]);
    }
    out.push('\n');
    for s in &step.samples {
        out += &s.t.to_string();
        for &k in order {
            out += &format!(",{}", s.q[k]);
        }
        out.push('\n');
    }
    out
}

#[test]
fn joints_are_matched_by_name_in_any_order() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let json = plan(d, "S1", "trussclimb", "s1.json", &[]);
    let (_, reference) = verify(d, &json, "S1", &[]);
    let step = read_plan(&json).steps.remove(0);
    let file = d.join("shuffled.csv");
    std::fs::write(&file, csv_in_order(&step, &[4, 2, 0, 3, 1])).unwrap();
    let (code, v) = verify(d, &file, "S1", &["--plan-format", "csv"]);
    assert_eq!(code, 0);
    assert_eq!(steps(&v), steps(&reference));
}

/// A plan step of `samples` for step `id` of paper-5d, from a plan of it (for the poses).
fn with_samples(template: &PlanStep, samples: Vec<Sample>) -> PlanStep {
    PlanStep {
        samples,
        ..template.clone()
    }
}

#[test]
fn a_bag_of_a_trajectory_through_poles_fails_naming_the_contacts() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let json = plan(d, "S1", "trussclimb", "s1.json", &[]);
    let step = read_plan(&json).steps.remove(0);
    // Straight in joint space from the start to the goal, slowly (a smooth cubic in 12 s,
    // well within the rate limits): the swinging gripper sweeps through poles A and XF0.
    let (a, b) = (&step.samples[0].q, &step.samples[step.samples.len() - 1].q);
    let samples = (0..=400)
        .map(|k| {
            let u = k as f64 / 400.0;
            let w = 3.0 * u * u - 2.0 * u * u * u;
            Sample {
                t: 12.0 * u,
                q: a.iter().zip(b).map(|(x, y)| x + w * (y - x)).collect(),
            }
        })
        .collect();
    let file = d.join("straight.mcap");
    std::fs::write(
        &file,
        bag::write(&with_samples(&step, samples), "/joint_trajectory").unwrap(),
    )
    .unwrap();
    let (code, v) = verify(d, &file, "S1", &[]);
    assert_eq!(code, 1);
    let st = &v["steps"][0];
    assert_eq!(st["rate_limit_violations"], Value::Array(vec![]));
    let contacts: Vec<(String, String)> = st["contacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["link"].as_str().unwrap().to_string(),
                c["other"]["pole"].as_str().unwrap_or("-").to_string(),
            )
        })
        .collect();
    assert!(
        contacts.contains(&("g2".into(), "A".into())),
        "{contacts:?}"
    );
    assert!(
        contacts.contains(&("g2".into(), "XF0".into())),
        "{contacts:?}"
    );
    let rec = d.join("h.mcap");
    let (_, out, _) = trussclimb(&[
        "verify",
        "paper-5d",
        "--plan",
        s(&file),
        "--step",
        "S1",
        "--record",
        s(&rec),
    ]);
    assert!(out.contains("CONTACT g2 vs pole A"), "{out}");
}

#[test]
fn a_moveit_display_trajectory_is_read_as_its_joint_trajectories_in_turn() {
    // DisplayTrajectory's trailing RobotState, empty: JointState, MultiDOFJointState, no
    // attached objects, is_diff.
    #[derive(Serialize)]
    struct JointState {
        header: Header,
        name: Vec<String>,
        position: Vec<f64>,
        velocity: Vec<f64>,
        effort: Vec<f64>,
    }
    #[derive(Serialize)]
    struct MultiDofJointState {
        header: Header,
        joint_names: Vec<String>,
        transforms: Vec<f64>,
        twist: Vec<f64>,
        wrench: Vec<f64>,
    }
    #[derive(Serialize)]
    struct RobotState {
        joint_state: JointState,
        multi_dof_joint_state: MultiDofJointState,
        attached_collision_objects: Vec<u8>,
        is_diff: bool,
    }
    #[derive(Serialize)]
    struct DisplayTrajectory {
        head: DisplayTrajectoryHead,
        trajectory_start: RobotState,
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let json = plan(d, "S1", "trussclimb", "s1.json", &[]);
    let (_, reference) = verify(d, &json, "S1", &[]);
    let step = read_plan(&json).steps.remove(0);
    // The plan cut in two trajectories, the second starting at its own time 0 with the
    // first one's last point.
    let cut = step.samples.len() / 2;
    let part = |samples: &[Sample], t0: f64| RobotTrajectory {
        joint_trajectory: JointTrajectory {
            joint_names: step.joint_names.clone(),
            points: samples
                .iter()
                .map(|x| JointTrajectoryPoint {
                    positions: x.q.clone(),
                    time_from_start: Stamp::from_seconds(x.t - t0).unwrap(),
                    ..JointTrajectoryPoint::default()
                })
                .collect(),
            ..JointTrajectory::default()
        },
        ..RobotTrajectory::default()
    };
    let msg = DisplayTrajectory {
        head: DisplayTrajectoryHead {
            model_id: "climbot5d".into(),
            trajectory: vec![
                part(&step.samples[..=cut], 0.0),
                part(&step.samples[cut..], step.samples[cut].t),
            ],
        },
        trajectory_start: RobotState {
            joint_state: JointState {
                header: Header::default(),
                name: vec![],
                position: vec![],
                velocity: vec![],
                effort: vec![],
            },
            multi_dof_joint_state: MultiDofJointState {
                header: Header::default(),
                joint_names: vec![],
                transforms: vec![],
                twist: vec![],
                wrench: vec![],
            },
            attached_collision_objects: vec![],
            is_diff: false,
        },
    };
    let data = cdr::serialize::<_, _, cdr::CdrLe>(&msg, cdr::Infinite).unwrap();
    let file = d.join("display.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(
        std::fs::File::create(&file).unwrap(),
    ))
    .unwrap();
    let schema = w
        .add_schema(
            "moveit_msgs/msg/DisplayTrajectory",
            "ros2msg",
            b"string model_id\n",
        )
        .unwrap();
    let channel = w
        .add_channel(schema, "/display_planned_path", "cdr", &BTreeMap::new())
        .unwrap();
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    w.write_to_known_channel(&header, &data).unwrap();
    w.finish().unwrap();
    drop(w);
    let (code, v) = verify(d, &file, "S1", &["--topic", "/display_planned_path"]);
    assert_eq!(code, 0);
    assert_eq!(v["import"]["points"], step.samples.len());
    let got = steps(&v);
    assert_eq!(got[0]["contacts"], steps(&reference)[0]["contacts"]);
    common::assert_json_close(&got, &steps(&reference), 1e-6, "display");
}

#[test]
fn a_sparse_trajectory_is_densified_and_judged_as_given() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let json = plan(d, "S2", "trussclimb", "s2.json", &[]);
    let step = read_plan(&json).steps.remove(0);
    let n = step.samples.len();
    let sparse: Vec<Sample> = step
        .samples
        .iter()
        .enumerate()
        .filter(|(k, _)| k % 20 == 0 || *k == n - 1)
        .map(|(_, x)| x.clone())
        .collect();
    let points = sparse.len();
    let csv = d.join("sparse.csv");
    std::fs::write(
        &csv,
        csv_in_order(&with_samples(&step, sparse.clone()), &[0, 1, 2, 3, 4]),
    )
    .unwrap();
    let (code, v) = verify(d, &csv, "S2", &[]);
    let import = &v["import"];
    assert_eq!(import["points"], points);
    assert!(import["segments_split"].as_u64().unwrap() > 0);
    assert!(import["samples"].as_u64().unwrap() > points as u64);
    assert!(import["max_joint_step_rad"].as_f64().unwrap() > 1f64.to_radians());
    // The same points as a trussclimb plan (not densified): the same rate verdict.
    let mut plan_file = read_plan(&json);
    plan_file.steps[0].samples = sparse;
    let sparse_json = d.join("sparse.json");
    std::fs::write(&sparse_json, serde_json::to_string(&plan_file).unwrap()).unwrap();
    let (code_json, v_json) = verify(d, &sparse_json, "S2", &[]);
    assert_eq!(
        v["steps"][0]["rate_limit_violations"],
        v_json["steps"][0]["rate_limit_violations"]
    );
    assert_eq!((code, code_json), (0, 0));
    let rec = d.join("h.mcap");
    let (_, out, _) = trussclimb(&[
        "verify",
        "paper-5d",
        "--plan",
        s(&csv),
        "--step",
        "S2",
        "--record",
        s(&rec),
    ]);
    assert!(out.contains("densified by joint interpolation"), "{out}");
}

#[test]
fn bad_trajectories_exit_2_naming_the_row_or_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let json = plan(d, "S2", "trussclimb", "s2.json", &[]);
    let step = read_plan(&json).steps.remove(0);
    let good = csv_in_order(&step, &[0, 1, 2, 3, 4]);
    let lines: Vec<&str> = good.lines().collect();
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let with_line = |k: usize, line: &str| {
        let mut l = lines.clone();
        l[k] = line;
        l.join("\n") + "\n"
    };
    let row4: Vec<&str> = lines[4].split(',').collect();
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "unknown.csv",
            good.replacen("i2", "i9", 1),
            "unknown joint \"i9\"",
        ),
        (
            "missing.csv",
            lines
                .iter()
                .map(|l| l.rsplit_once(',').unwrap().0)
                .collect::<Vec<_>>()
                .join("\n"),
            "joint \"i2\" is missing",
        ),
        (
            "time.csv",
            with_line(4, &format!("0.01,{}", row4[1..].join(","))),
            "line 5: time 0.01 s is not after",
        ),
        (
            "nan.csv",
            with_line(4, &format!("{},NaN,{}", row4[0], row4[2..].join(","))),
            "line 5: the position of joint \"i1\" is not a finite number",
        ),
        (
            "word.csv",
            with_line(3, &format!("{},x,{}", row4[0], row4[2..].join(","))),
            "line 4: `x` in column `i1` is not a number",
        ),
        ("short.csv", with_line(3, "0.1,1,2"), "line 4:"),
        (
            "start.csv",
            lines[0].to_string() + "\n" + &lines[lines.len() - 1..].join("\n") + "\n",
            "line 2: the first point does not hold step \"S2\"'s from-foothold",
        ),
    ];
    for (name, text, expected) in cases {
        let err = refused(d, &write(name, &text), "S2", &[]);
        assert!(err.contains(name), "{name}: {err}");
        assert!(err.contains(expected), "{name}: {err}");
    }
    // JSON JointTrajectory: a point's time going back, and a null (JSON has no NaN).
    let jt = plan(d, "S2", "joint-trajectory-json", "s2.jt.json", &[]);
    let mut msg: Value = serde_json::from_str(&std::fs::read_to_string(&jt).unwrap()).unwrap();
    msg["points"][3]["time_from_start"] = serde_json::json!({"sec": 0, "nanosec": 0});
    let back = write("back.json", &msg.to_string());
    let err = refused(d, &back, "S2", &[]);
    assert!(err.contains("points[3]: time 0 s is not after"), "{err}");
    msg["points"][3]["positions"][0] = Value::Null;
    let err = refused(d, &write("null.json", &msg.to_string()), "S2", &[]);
    assert!(
        err.contains("not a JointTrajectory in JSON: invalid type: null"),
        "{err}"
    );
    // Bags: a time going back is named by topic, message and point; topics are checked.
    let mut late = step.clone();
    late.samples[7].t = late.samples[6].t;
    let bag_file = d.join("late.mcap");
    std::fs::write(&bag_file, bag::write(&late, "/a").unwrap()).unwrap();
    let err = refused(d, &bag_file, "S2", &[]);
    assert!(
        err.contains("/a, message 1 of 1 (trajectory_msgs/msg/JointTrajectory): points[7]: time"),
        "{err}"
    );
    let err = refused(d, &bag_file, "S2", &["--topic", "/b"]);
    assert!(
        err.contains("no trajectory topic \"/b\" in the bag (trajectory topics: /a)"),
        "{err}"
    );
    let recording = d.join("run.mcap");
    let (code, _, _) = trussclimb(&[
        "verify",
        "paper-5d",
        "--step",
        "S2",
        "--record",
        s(&recording),
    ]);
    assert_eq!(code, 0);
    let err = refused(d, &recording, "S2", &[]);
    assert!(
        err.contains("no CDR message of type trajectory_msgs/msg/JointTrajectory"),
        "{err}"
    );
    // One step only, and the world's step named.
    let err = refused(d, &csv_file(d, &good), "S9", &[]);
    assert!(err.contains("no step \"S9\""), "{err}");
    let (code, _, err) = trussclimb(&[
        "plan", "paper-5d", "--climb", "C1", "--format", "csv", "--out", "x.csv",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--format csv: the file holds one step"),
        "{err}"
    );
}

fn csv_file(d: &Path, text: &str) -> PathBuf {
    let p = d.join("good.csv");
    std::fs::write(&p, text).unwrap();
    p
}

/// The plan with every sample's time scaled by `scale` (times from its first sample).
fn time_scaled(plan: &PlanFile, scale: f64) -> PlanFile {
    let mut p = plan.clone();
    for st in &mut p.steps {
        let t0 = st.samples[0].t;
        for x in &mut st.samples {
            x.t = t0 + (x.t - t0) * scale;
        }
    }
    p
}

/// The largest |Δq/Δt| over the plan's segments, as a fraction of the joint's velocity
/// limit (60°/s for every Climbot-5D joint in its URDF).
fn peak_velocity_fraction(step: &PlanStep) -> f64 {
    let limit = 60f64.to_radians();
    step.samples
        .windows(2)
        .flat_map(|w| {
            let dt = w[1].t - w[0].t;
            w[0].q
                .iter()
                .zip(&w[1].q)
                .map(move |(a, b)| (b - a).abs() / dt)
        })
        .fold(0.0, f64::max)
        / limit
}

#[test]
fn a_plan_faster_than_the_joints_fails_naming_the_joint() {
    let dir = tempfile::tempdir().unwrap();
    let file = plan(dir.path(), "S2", "trussclimb", "s2.json", &["--seed", "1"]);
    let planned = read_plan(&file);
    let peak = peak_velocity_fraction(&planned.steps[0]);
    // The planner times its paths at the limits: some joint moves at more than 80 % of its
    // limit, so at 0.8 of the time it is over.
    assert!(peak > 0.8 && peak <= 1.0 + 1e-4, "peak {peak}");
    let (code, v) = verify(dir.path(), &file, "S2", &[]);
    assert_eq!(code, 0, "the plan as written passes: {v}");
    for scale in [0.2, 0.8] {
        let fast = dir.path().join(format!("s2-x{scale}.json"));
        let text = serde_json::to_string(&time_scaled(&planned, scale)).unwrap();
        std::fs::write(&fast, text).unwrap();
        let (code, v) = verify(dir.path(), &fast, "S2", &[]);
        assert_eq!(code, 1, "scale {scale}: {v}");
        let step = &v["steps"][0];
        assert_eq!(step["pass"], false);
        let violations = step["rate_limit_violations"].as_array().unwrap();
        let velocity = violations
            .iter()
            .find(|r| r["rate"] == "velocity")
            .unwrap_or_else(|| panic!("scale {scale}: no velocity violation in {violations:?}"));
        assert!(
            planned.steps[0]
                .joint_names
                .iter()
                .any(|j| velocity["joint"] == j.as_str()),
            "scale {scale}: {velocity}"
        );
        let over =
            velocity["max_abs_value"].as_f64().unwrap() / velocity["limit"].as_f64().unwrap();
        assert!(
            (over - peak / scale).abs() < 1e-3 * over,
            "scale {scale}: {over} vs {}",
            peak / scale
        );
    }
}
