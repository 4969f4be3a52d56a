//! ROS 2 bags in MCAP (rosbag2's default storage): a topic of CDR-encoded
//! `trajectory_msgs/msg/JointTrajectory` or `moveit_msgs/msg/DisplayTrajectory` messages.
//! Reading takes the topic's last message (the latest trajectory published); writing puts
//! one `JointTrajectory` message on one topic, with the `ros2msg` schema rosbag2 writes.

use std::collections::BTreeMap;
use std::io::Cursor;

use std::path::Path;

use super::json::{from_message, to_message};
use super::ros::{
    DISPLAY_TRAJECTORY, DisplayTrajectoryHead, JOINT_TRAJECTORY, JointTrajectory,
    joint_trajectory_schema,
};
use super::{Point, Trajectory, TrajectoryError, bad};
use crate::planfile::PlanStep;
use crate::record::read_recording;

/// The topic `trussclimb plan --format ros2-bag` writes to unless told.
pub const DEFAULT_TOPIC: &str = "/joint_trajectory";

/// The ROS 2 type of a schema name, whether written `pkg/msg/Type` or `pkg/Type`.
fn message_type(schema: &str) -> Option<&'static str> {
    [JOINT_TRAJECTORY, DISPLAY_TRAJECTORY]
        .into_iter()
        .find(|t| *t == schema || t.replace("/msg/", "/") == schema)
}

/// The trajectory of the last message on `topic` (default: the bag's only topic of a
/// trajectory type).
pub fn read(bytes: &[u8], topic: Option<&str>) -> Result<Trajectory, TrajectoryError> {
    // Per trajectory topic: its type, how many messages, and the last one's data.
    let mut topics: BTreeMap<String, (&'static str, usize, Vec<u8>)> = BTreeMap::new();
    // The recording reader: every length bounded, every chunk checked against its CRC.
    let read = read_recording(bytes, Path::new("bag"), |m| {
        let Some(kind) = message_type(m.schema_name) else {
            return Ok(());
        };
        if m.message_encoding == "cdr" {
            let e = topics
                .entry(m.topic.to_string())
                .or_insert((kind, 0, Vec::new()));
            e.1 += 1;
            e.2 = m.data.to_vec();
        }
        Ok(())
    });
    let unreadable = |why: String| bad(format!("not a readable MCAP file: {why}"));
    let summary = read.map_err(|e| match e {
        crate::record::RecordError::NotMcap { reason, .. } => unreadable(reason),
        other => unreadable(other.to_string()),
    })?;
    if summary.truncated {
        let why = summary
            .stopped_by
            .unwrap_or_else(|| "it ends before its footer".into());
        return Err(unreadable(format!(
            "the bag is cut short or corrupt: {why}"
        )));
    }
    if topics.is_empty() {
        return Err(bad(format!(
            "no CDR message of type {JOINT_TRAJECTORY} or {DISPLAY_TRAJECTORY} in the bag"
        )));
    }
    let listed = || topics.keys().cloned().collect::<Vec<_>>().join(", ");
    let name = match topic {
        Some(t) if topics.contains_key(t) => t.to_string(),
        Some(t) => {
            return Err(bad(format!(
                "no trajectory topic \"{t}\" in the bag (trajectory topics: {})",
                listed()
            )));
        }
        None if topics.len() == 1 => listed(),
        None => {
            return Err(bad(format!(
                "the bag has several trajectory topics ({}): choose one with --topic",
                listed()
            )));
        }
    };
    let (kind, count, data) = &topics[&name];
    let origin = format!("{name}, message {count} of {count} ({kind})");
    let decoded = |e: cdr::Error| bad(format!("{origin}: not a CDR {kind}: {e}"));
    if *kind == JOINT_TRAJECTORY {
        let msg: JointTrajectory = cdr::deserialize(data).map_err(decoded)?;
        Ok(from_message(
            &msg,
            &format!("{origin}: points"),
            Some(origin.clone()),
        ))
    } else {
        let msg: DisplayTrajectoryHead = cdr::deserialize(data).map_err(decoded)?;
        display_trajectory(&msg, &origin)
    }
}

/// A `DisplayTrajectory`'s joint trajectories one after the other: each starts when the one
/// before it ends (a point repeating the previous trajectory's last one is dropped).
fn display_trajectory(
    msg: &DisplayTrajectoryHead,
    origin: &str,
) -> Result<Trajectory, TrajectoryError> {
    let mut out = Trajectory {
        joint_names: Vec::new(),
        points: Vec::new(),
        origin: Some(origin.to_string()),
    };
    let mut offset = 0.0;
    for (k, rt) in msg.trajectory.iter().enumerate() {
        let jt = &rt.joint_trajectory;
        let part = from_message(
            jt,
            &format!("{origin}: trajectory[{k}].joint_trajectory.points"),
            None,
        );
        if k == 0 {
            out.joint_names = part.joint_names.clone();
        } else if part.joint_names != out.joint_names {
            return Err(bad(format!(
                "{origin}: trajectory[{k}] has joints {:?}, trajectory[0] {:?}",
                part.joint_names, out.joint_names
            )));
        }
        let t0 = part.points.first().map_or(0.0, |p| p.t);
        for p in part.points {
            let shifted = Point {
                t: p.t - t0 + offset,
                ..p
            };
            let repeat = out
                .points
                .last()
                .is_some_and(|l: &Point| l.t == shifted.t && l.q == shifted.q);
            if !repeat {
                out.points.push(shifted);
            }
        }
        offset = out.points.last().map_or(offset, |p| p.t);
    }
    if out.points.is_empty() {
        return Err(bad(format!(
            "{origin}: the DisplayTrajectory holds no joint trajectory points"
        )));
    }
    Ok(out)
}

/// The CDR encoding of `msg` as ROS 2 sends it: the 4-byte encapsulation header (CDR, little
/// endian), then the fields in order, each aligned to its size.
pub fn encode(msg: &JointTrajectory) -> Result<Vec<u8>, cdr::Error> {
    cdr::serialize::<_, _, cdr::CdrLe>(msg, cdr::Infinite)
}

/// The step as a ROS 2 bag: profile `ros2`, one channel `topic` of
/// `trajectory_msgs/msg/JointTrajectory` (schema encoding `ros2msg`, message encoding `cdr`)
/// with one message.
pub fn write(step: &PlanStep, topic: &str) -> Result<Vec<u8>, TrajectoryError> {
    let msg = to_message(step)?;
    let data =
        encode(&msg).map_err(|e| bad(format!("cannot encode the trajectory in CDR: {e}")))?;
    write_message(&data, topic).map_err(|e| bad(format!("cannot write the bag: {e}")))
}

fn write_message(data: &[u8], topic: &str) -> Result<Vec<u8>, mcap::McapError> {
    let mut buffer = Cursor::new(Vec::new());
    let options = mcap::WriteOptions::new()
        .profile("ros2")
        .library("trussclimb");
    let mut writer = options.create(&mut buffer)?;
    let schema = writer.add_schema(
        JOINT_TRAJECTORY,
        "ros2msg",
        joint_trajectory_schema().as_bytes(),
    )?;
    let channel = writer.add_channel(schema, topic, "cdr", &BTreeMap::new())?;
    let header = mcap::records::MessageHeader {
        channel_id: channel,
        sequence: 1,
        log_time: 0,
        publish_time: 0,
    };
    writer.write_to_known_channel(&header, data)?;
    writer.finish()?;
    drop(writer);
    Ok(buffer.into_inner())
}
