//! The `record` module end to end: a synthetic run written by `Recorder`, read back with the
//! `mcap` crate's own readers (independent of `replay_summary`) and foxglove's decoders.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use foxglove::Decode;
use foxglove::schemas::{FrameTransforms, JointStates, Log, SceneUpdate};
use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use trussclimb::record::{
    ClimbStepEvent, ContactEvent, FramePose, JointSample, LinkGeometry, LinkShape, PlanTrees,
    RecordError, Recorder, RecordingMeta, SIM_EPOCH_NS, ShapeKind, StepPhase, TrackingSample,
    partial_path, replay_summary,
};
use trussclimb::world::{Pole, PoleShape};

const URDF: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/urdf/climbot5d.urdf");
const WORLD_TOML: &str = "name = \"test\"\nrobot = \"climbot5d\"\n";
const PLAN_JSON: &str = r#"{"format": "trussclimb.plan/1", "steps": []}"#;
/// Simulated duration of the synthetic run, s.
const DURATION_S: f64 = 3.25;

fn links_from_urdf() -> Vec<LinkGeometry> {
    let robot = urdf_rs::read_file(URDF).expect("URDF parses");
    robot
        .links
        .iter()
        .map(|l| LinkGeometry {
            name: l.name.clone(),
            shapes: l
                .collision
                .iter()
                .map(|c| {
                    let (x, r) = (c.origin.xyz.0, c.origin.rpy.0);
                    let origin = Isometry3::from_parts(
                        Translation3::new(x[0], x[1], x[2]),
                        UnitQuaternion::from_euler_angles(r[0], r[1], r[2]),
                    );
                    let kind = match &c.geometry {
                        urdf_rs::Geometry::Box { size } => ShapeKind::Box {
                            size: Vector3::from(size.0),
                        },
                        urdf_rs::Geometry::Cylinder { radius, length } => ShapeKind::Cylinder {
                            radius: *radius,
                            length: *length,
                        },
                        urdf_rs::Geometry::Sphere { radius } => {
                            ShapeKind::Sphere { radius: *radius }
                        }
                        g => panic!("unexpected URDF geometry {g:?}"),
                    };
                    LinkShape { kind, origin }
                })
                .collect(),
        })
        .collect()
}

fn poles() -> Vec<Pole> {
    let pole = |id: &str, shape, p0: [f64; 3], dir: Vector3<f64>| Pole {
        id: id.into(),
        shape,
        p0: Point3::from(p0),
        dir: Unit::new_normalize(dir),
        length: 2.0,
        size: 0.06,
        roll: 0.0,
        line: 1,
    };
    vec![
        pole("A", PoleShape::Cylinder, [0.0, 0.0, 0.0], Vector3::z()),
        pole("B", PoleShape::Square, [0.5, 0.0, 0.0], Vector3::z()),
        pole("C", PoleShape::Cylinder, [0.0, -1.0, 1.0], Vector3::y()),
    ]
}

/// Writes a synthetic run of [`DURATION_S`] seconds to `path`; `seed` varies the motion.
/// Returns the recorder unfinished so tests decide how it ends.
fn record(path: &Path, seed: u64) -> Recorder {
    let meta = RecordingMeta {
        command_line: "trussclimb verify --seed 1".into(),
        seed,
        world: "test".into(),
        robot: "climbot5d".into(),
        steps: vec!["S1".into(), "S2".into()],
    };
    let mut rec = Recorder::create(path, &meta).expect("create");
    let urdf = std::fs::read_to_string(URDF).unwrap();
    rec.attach("climbot5d.urdf", "application/xml", urdf.as_bytes())
        .unwrap();
    rec.attach("world.toml", "application/toml", WORLD_TOML.as_bytes())
        .unwrap();
    rec.attach("plan.json", "application/json", PLAN_JSON.as_bytes())
        .unwrap();
    rec.log_robot_description(&urdf).unwrap();
    rec.log_truss(&poles()).unwrap();
    let links = links_from_urdf();
    rec.log_robot_geometry(&links).unwrap();
    let names: Vec<String> = ["i1", "t1", "t2", "t3", "i2"].map(String::from).into();
    let path_pts: Vec<_> = (0..20)
        .map(|i| Point3::new(0.0, 0.02 * i as f64, 1.0))
        .collect();
    let edges = [(Point3::origin(), Point3::new(0.1, 0.0, 0.0))];
    let trees = PlanTrees {
        start: &edges,
        goal: &edges,
    };
    let k = seed as f64 * 1e-3;
    let steps = (DURATION_S / 0.002) as usize;
    let mut step_no = 0;
    for i in 0..=steps {
        let t = i as f64 * 0.002;
        if i == 0 || i == steps / 2 {
            let id = format!("S{}", step_no + 1);
            rec.log_plan_path(t, &path_pts, (i == 0).then_some(trees))
                .unwrap();
            rec.log_climb_step(
                t,
                &ClimbStepEvent {
                    step: id,
                    index: step_no,
                    phase: StepPhase::Start,
                    gait: "g2 swings".into(),
                    verdict: None,
                },
            )
            .unwrap();
            step_no += 1;
        }
        if i == 700 || i == 1200 {
            rec.log_contact(
                t,
                &ContactEvent {
                    step: "S1".into(),
                    sim_step: i as u64,
                    link: "g2_palm".into(),
                    other: "B".into(),
                    depth: 1e-3,
                    point: Point3::new(0.5, 0.0, 1.0),
                },
            )
            .unwrap();
        }
        if rec.tf_due(t) {
            let frames: Vec<_> = links
                .iter()
                .enumerate()
                .map(|(j, l)| FramePose {
                    parent: "world",
                    child: &l.name,
                    pose: Isometry3::translation(0.0, 0.0, 0.1 * j as f64 + k * t),
                })
                .collect();
            rec.log_tf(t, &frames).unwrap();
            let q: Vec<f64> = (0..5).map(|j| (t + j as f64 + k).sin()).collect();
            let err: Vec<f64> = q.iter().map(|x| 1e-3 * x).collect();
            rec.log_joint_states(
                t,
                &JointSample {
                    names: &names,
                    planned: &q,
                    actual: &q,
                    velocity: &q,
                    effort: &q,
                },
            )
            .unwrap();
            rec.log_tracking(
                t,
                &TrackingSample {
                    names: &names,
                    joint_error: &err,
                    grasp_frame: "g2_grasp",
                    position_error: Vector3::new(1e-3, 0.0, -2e-3),
                    orientation_error_rad: 1e-3,
                },
            )
            .unwrap();
        }
    }
    for (n, id) in ["S1", "S2"].iter().enumerate() {
        rec.log_climb_step(
            DURATION_S,
            &ClimbStepEvent {
                step: id.to_string(),
                index: n,
                phase: StepPhase::End,
                gait: "g2 swings".into(),
                verdict: Some("fail".into()),
            },
        )
        .unwrap();
    }
    let verdict = serde_json::json!({"pass": false, "contacts": 2, "confusion": [[1, 0], [1, 0]]});
    rec.log_verdict(DURATION_S, &verdict).unwrap();
    rec
}

fn finished(dir: &Path, name: &str, seed: u64) -> PathBuf {
    record(&dir.join(name), seed).finish().expect("finish")
}

/// topic → (schema name, schema encoding, message encoding).
fn expected_topics() -> BTreeMap<&'static str, (&'static str, &'static str, &'static str)> {
    let pb = |s| (s, "protobuf", "protobuf");
    let js = |s| (s, "jsonschema", "json");
    BTreeMap::from([
        ("/truss", pb("foxglove.SceneUpdate")),
        ("/robot", pb("foxglove.SceneUpdate")),
        ("/plan/path", pb("foxglove.SceneUpdate")),
        ("/contacts/markers", pb("foxglove.SceneUpdate")),
        ("/tf", pb("foxglove.FrameTransforms")),
        ("/log", pb("foxglove.Log")),
        (
            "/robot_description",
            ("std_msgs/msg/String", "ros2msg", "cdr"),
        ),
        ("/joint_states", js("trussclimb.JointStates")),
        ("/joint_states/actual", pb("foxglove.JointStates")),
        ("/tracking_error", js("trussclimb.TrackingError")),
        ("/contacts", js("trussclimb.Contact")),
        ("/climb/step", js("trussclimb.ClimbStep")),
        ("/verdict", js("trussclimb.Verdict")),
    ])
}

#[test]
fn every_topic_has_its_schema_encoding_and_non_decreasing_log_times() {
    let dir = tempfile::tempdir().unwrap();
    let path = finished(dir.path(), "run.mcap", 1);
    assert!(
        !partial_path(&path).exists(),
        "the partial file was renamed"
    );
    let data = std::fs::read(&path).unwrap();
    let mut last: BTreeMap<String, u64> = BTreeMap::new();
    let mut seen = BTreeMap::new();
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        let s = m
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        let kind = (
            s.name.clone(),
            s.encoding.clone(),
            m.channel.message_encoding.clone(),
        );
        seen.insert(m.channel.topic.clone(), kind);
        assert_eq!(m.publish_time, m.log_time);
        assert!(m.log_time >= SIM_EPOCH_NS);
        let prev = last.insert(m.channel.topic.clone(), m.log_time);
        assert!(
            prev.is_none_or(|p| p <= m.log_time),
            "{} went back",
            m.channel.topic
        );
    }
    let expected: BTreeMap<String, _> = expected_topics()
        .into_iter()
        .map(|(t, (a, b, c))| (t.to_string(), (a.to_string(), b.to_string(), c.to_string())))
        .collect();
    assert_eq!(seen, expected);
    // /tf at 100 Hz over the whole run.
    let summary = mcap::Summary::read(&data).unwrap().expect("summary");
    let stats = summary.stats.unwrap();
    let tf_id = summary
        .channels
        .values()
        .find(|c| c.topic == "/tf")
        .unwrap()
        .id;
    assert_eq!(stats.channel_message_counts[&tf_id], 326);
}

/// The timestamp stamped inside a decoded message, which must equal its log time.
fn own_timestamps(topic: &str, data: &[u8]) -> Vec<u64> {
    let ns = |t: &Option<foxglove::schemas::Timestamp>| t.as_ref().unwrap().total_nanos();
    match topic {
        "/tf" => FrameTransforms::decode(data)
            .unwrap()
            .transforms
            .iter()
            .map(|t| ns(&t.timestamp))
            .collect(),
        "/log" => vec![ns(&Log::decode(data).unwrap().timestamp)],
        "/joint_states/actual" => vec![ns(&JointStates::decode(data).unwrap().timestamp)],
        "/truss" | "/robot" | "/plan/path" | "/contacts/markers" => {
            let u = SceneUpdate::decode(data).unwrap();
            let d = u.deletions.iter().map(|d| ns(&d.timestamp));
            d.chain(u.entities.iter().map(|e| ns(&e.timestamp)))
                .collect()
        }
        "/robot_description" => vec![],
        _ => {
            let v: serde_json::Value = serde_json::from_slice(data).unwrap();
            let t = &v["timestamp"];
            vec![t["sec"].as_u64().unwrap() * 1_000_000_000 + t["nsec"].as_u64().unwrap()]
        }
    }
}

#[test]
fn every_message_decodes_and_its_own_timestamp_equals_its_log_time() {
    let dir = tempfile::tempdir().unwrap();
    let path = finished(dir.path(), "run.mcap", 1);
    let data = std::fs::read(&path).unwrap();
    let mut checked = 0;
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        let stamps = own_timestamps(&m.channel.topic, &m.data);
        assert!(
            stamps.iter().all(|&t| t == m.log_time),
            "{}",
            m.channel.topic
        );
        checked += stamps.len();
        // JSON messages carry every field their schema requires.
        if m.channel.message_encoding == "json" {
            let schema: serde_json::Value =
                serde_json::from_slice(&m.channel.schema.as_ref().unwrap().data).unwrap();
            let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            for r in schema["required"].as_array().unwrap() {
                assert!(
                    v.get(r.as_str().unwrap()).is_some(),
                    "{}: {r}",
                    m.channel.topic
                );
            }
        }
    }
    assert!(checked > 1000);
}

#[test]
fn scene_entities_are_the_poles_and_the_urdf_links() {
    let dir = tempfile::tempdir().unwrap();
    let path = finished(dir.path(), "run.mcap", 1);
    let data = std::fs::read(&path).unwrap();
    let links = links_from_urdf();
    let link_names: BTreeSet<_> = links.iter().map(|l| l.name.clone()).collect();
    let mut seen = BTreeSet::new();
    for m in mcap::MessageStream::new(&data).unwrap() {
        let m = m.unwrap();
        seen.insert(m.channel.topic.clone());
        match m.channel.topic.as_str() {
            "/truss" => {
                let u = SceneUpdate::decode(&m.data[..]).unwrap();
                let ids: Vec<_> = u.entities.iter().map(|e| e.id.as_str()).collect();
                assert_eq!(ids, ["A", "B", "C"]);
                assert!(u.entities.iter().all(|e| e.frame_id == "world"));
                assert_eq!(u.entities[1].cubes.len(), 1, "B is square");
                assert_eq!(u.entities[0].cylinders.len(), 1, "A is round");
            }
            "/robot" => {
                let u = SceneUpdate::decode(&m.data[..]).unwrap();
                for (e, l) in u.entities.iter().zip(&links) {
                    assert!(e.frame_locked);
                    assert_eq!((&e.frame_id, &e.id), (&l.name, &l.name));
                    let n = e.cubes.len() + e.cylinders.len() + e.spheres.len();
                    assert_eq!(n, l.shapes.len());
                }
                assert_eq!(u.entities.len(), links.len());
            }
            "/tf" => {
                let f = FrameTransforms::decode(&m.data[..]).unwrap();
                let children: BTreeSet<_> = f
                    .transforms
                    .iter()
                    .map(|t| t.child_frame_id.clone())
                    .collect();
                assert_eq!(children, link_names);
                assert!(f.transforms.iter().all(|t| t.parent_frame_id == "world"));
            }
            "/robot_description" => {
                let urdf = std::fs::read_to_string(URDF).unwrap();
                // A CDR decoder gets the URDF text back ...
                #[derive(serde::Deserialize)]
                struct RosString {
                    data: String,
                }
                let decoded: RosString = cdr::deserialize(&m.data).unwrap();
                assert_eq!(decoded.data, urdf);
                // ... and the bytes are CDR's: the little-endian encapsulation header, the
                // string's length with its terminating NUL, the text, the NUL.
                let n = urdf.len() + 1;
                assert_eq!(m.data[..4], [0, 1, 0, 0]);
                assert_eq!(m.data[4..8], (n as u32).to_le_bytes());
                assert_eq!(&m.data[8..8 + urdf.len()], urdf.as_bytes());
                assert_eq!(m.data[8 + urdf.len()..], [0]);
            }
            "/joint_states/actual" => {
                let j = JointStates::decode(&m.data[..]).unwrap();
                assert!(!j.joints.is_empty());
                assert!(
                    j.joints
                        .iter()
                        .all(|s| s.position.is_some_and(f64::is_finite))
                );
            }
            _ => {}
        }
    }
    for t in ["/truss", "/robot", "/tf", "/robot_description"] {
        assert!(seen.contains(t), "{t} missing");
    }
}

#[test]
fn replay_summary_agrees_with_the_mcap_index_and_names_attachments_and_metadata() {
    let dir = tempfile::tempdir().unwrap();
    let path = finished(dir.path(), "run.mcap", 7);
    let r = replay_summary(&path).unwrap();
    assert!(!r.truncated && r.complete && r.stopped_by.is_none());
    // The header names the writer only (no date, host or wall-clock time).
    assert!(r.library.starts_with("foxglove-sdk-rust/"), "{}", r.library);
    assert_eq!(r.profile, "");
    // Independent reference: the summary section's statistics.
    let data = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&data).unwrap().unwrap();
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(r.message_count, stats.message_count);
    assert_eq!(r.chunk_count, summary.chunk_indexes.len() as u64);
    for t in &r.topics {
        let c = summary
            .channels
            .values()
            .find(|c| c.topic == t.topic)
            .unwrap();
        assert_eq!(t.message_count, stats.channel_message_counts[&c.id]);
    }
    let topics: Vec<_> = r.topics.iter().map(|t| t.topic.as_str()).collect();
    assert_eq!(
        topics,
        expected_topics().keys().copied().collect::<Vec<_>>()
    );
    let tf = r.topics.iter().find(|t| t.topic == "/tf").unwrap();
    assert_eq!((tf.first_time_s, tf.last_time_s), (0.0, 3.25));
    assert_eq!(r.contact_count, 2);
    assert_eq!(r.verdict.as_ref().unwrap()["pass"], false);
    let names: Vec<_> = r.attachments.iter().map(|a| a.name.as_str()).collect();
    assert_eq!(names, ["climbot5d.urdf", "world.toml", "plan.json"]);
    let meta = &r.metadata["trussclimb"];
    assert_eq!(meta["seed"], "7");
    assert_eq!(meta["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(meta["steps"], "S1,S2");
    assert_eq!(meta["command_line"], "trussclimb verify --seed 1");
    // The summary is what `replay --json` prints.
    assert!(
        serde_json::to_string(&r)
            .unwrap()
            .contains("\"/joint_states\"")
    );
}

#[test]
fn equal_inputs_give_byte_identical_recordings_even_written_in_parallel() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_path_buf();
    let runs: Vec<_> = [("a.mcap", 3), ("b.mcap", 3), ("c.mcap", 4)]
        .into_iter()
        .map(|(name, seed)| {
            let d = d.clone();
            std::thread::spawn(move || finished(&d, name, seed))
        })
        .collect();
    let files: Vec<_> = runs
        .into_iter()
        .map(|h| std::fs::read(h.join().unwrap()).unwrap())
        .collect();
    assert!(files[0] == files[1], "same seed, same bytes");
    assert!(files[0] != files[2], "another seed, other bytes");
    // Nothing from one recording leaked into another (separate SDK contexts).
    let n = |f: &[u8]| {
        mcap::Summary::read(f)
            .unwrap()
            .unwrap()
            .stats
            .unwrap()
            .message_count
    };
    assert_eq!(n(&files[0]), n(&files[2]));
}

/// Messages in the chunks that end at or before byte `cut`, from the chunk index.
fn messages_before(data: &[u8], summary: &mcap::Summary, cut: usize) -> u64 {
    summary
        .chunk_indexes
        .iter()
        .filter(|c| (c.chunk_start_offset + c.chunk_length) as usize <= cut)
        .map(|c| summary.stream_chunk(data, c).unwrap().count() as u64)
        .sum()
}

#[test]
fn recording_cut_at_any_offset_replays_up_to_its_last_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = finished(dir.path(), "run.mcap", 1);
    let data = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&data).unwrap().unwrap();
    assert!(
        summary.chunk_indexes.len() >= 3,
        "flushed about once per second"
    );
    // Every chunk boundary ± 1 byte, and a stride through the whole file.
    let mut cuts: BTreeSet<usize> = (0..data.len()).step_by(263).collect();
    for c in &summary.chunk_indexes {
        let end = (c.chunk_start_offset + c.chunk_length) as usize;
        cuts.extend([end - 1, end, end + 1, c.chunk_start_offset as usize + 1]);
    }
    cuts.extend([1, 7, 8, 9, data.len() - 1]);
    let cut_path = dir.path().join("cut.mcap");
    for &cut in &cuts {
        std::fs::write(&cut_path, &data[..cut]).unwrap();
        let r = replay_summary(&cut_path).unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
        assert!(r.truncated, "cut at {cut}");
        assert_eq!(
            r.message_count,
            messages_before(&data, &summary, cut),
            "cut at {cut}"
        );
    }
}

#[test]
fn drop_without_finish_leaves_a_readable_partial_recording() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("run.mcap");
    drop(record(&target, 1));
    assert!(!target.exists());
    let partial = dir.path().join("run.partial.mcap");
    let r = replay_summary(&partial).unwrap();
    assert!(!r.complete && !r.truncated);
    assert_eq!(r.metadata["trussclimb.end"]["status"], "abandoned");
    assert_eq!(r.contact_count, 2);
}

#[test]
fn a_crashed_recorder_leaves_a_partial_file_readable_up_to_the_last_flush() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("run.mcap");
    // Forgetting the recorder writes nothing more, like a killed process.
    std::mem::forget(record(&target, 1));
    let r = replay_summary(&partial_path(&target)).unwrap();
    assert!(r.truncated && !r.complete);
    let tf = r.topics.iter().find(|t| t.topic == "/tf").unwrap();
    // The last flush was at t = 3 s; the 0.25 s after it were still buffered.
    assert!((3.0..3.25).contains(&tf.last_time_s), "{}", tf.last_time_s);
    assert_eq!(r.metadata["trussclimb"]["seed"], "1");
}

#[test]
fn interrupt_flag_stops_logging_and_keeps_the_partial_recording() {
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("run.mcap");
    let mut rec = Recorder::create(&target, &RecordingMeta::default()).unwrap();
    let flag = Arc::new(AtomicBool::new(false));
    rec.set_interrupt(flag.clone());
    rec.log_truss(&poles()).unwrap();
    flag.store(true, Ordering::Relaxed);
    let err = rec.log_tf(0.01, &[]).unwrap_err();
    assert!(matches!(err, RecordError::Interrupted { .. }));
    let Err(RecordError::Interrupted { partial }) = rec.finish() else {
        panic!("finish must report the interrupt");
    };
    assert!(!target.exists());
    let r = replay_summary(&partial).unwrap();
    assert_eq!(r.message_count, 1);
}

#[test]
fn log_time_going_back_on_a_topic_and_bad_times_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let mut rec = Recorder::create(&dir.path().join("r.mcap"), &RecordingMeta::default()).unwrap();
    rec.log_tf(1.0, &[]).unwrap();
    assert!(matches!(
        rec.log_tf(0.5, &[]),
        Err(RecordError::TimeWentBack { topic: "/tf", .. })
    ));
    assert!(matches!(
        rec.log_tf(f64::NAN, &[]),
        Err(RecordError::BadTime(_))
    ));
    // Another topic keeps its own clock.
    rec.log_message(0.5, foxglove::schemas::log::Level::Info, "hi")
        .unwrap();
    let names = ["a".to_string()];
    let bad = JointSample {
        names: &names,
        planned: &[0.0],
        actual: &[],
        velocity: &[0.0],
        effort: &[0.0],
    };
    assert!(matches!(
        rec.log_joint_states(2.0, &bad),
        Err(RecordError::Input(_))
    ));
    rec.finish().unwrap();
}

#[test]
fn a_file_that_is_not_mcap_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("x.mcap");
    std::fs::write(&p, "name = \"not a recording\"\n").unwrap();
    let e = replay_summary(&p).unwrap_err();
    assert!(matches!(e, RecordError::NotMcap { .. }));
    assert!(e.to_string().contains("x.mcap"));
    let e = replay_summary(&dir.path().join("missing.mcap")).unwrap_err();
    assert!(matches!(e, RecordError::Io { .. }));
}

#[test]
fn tf_due_gives_one_tf_per_10_ms_slot_at_any_physics_step() {
    let dir = tempfile::tempdir().unwrap();
    for hz in [60u32, 240, 1000] {
        let path = dir.path().join(format!("tf{hz}.mcap"));
        let mut rec = Recorder::create(&path, &RecordingMeta::default()).unwrap();
        let steps = 2 * hz;
        for i in 0..=steps {
            let t = i as f64 / hz as f64;
            if rec.tf_due(t) {
                rec.log_tf(t, &[]).unwrap();
            }
        }
        let r = replay_summary(&rec.finish().unwrap()).unwrap();
        let tf = r.topics.iter().find(|t| t.topic == "/tf").unwrap();
        // 2 s hold 200 slots of 10 ms, plus t = 2 s itself; slower physics logs every step.
        assert_eq!(
            tf.message_count,
            201.min(steps as u64 + 1),
            "{hz} Hz physics"
        );
    }
}
