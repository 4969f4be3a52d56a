//! The schemas of the topics that are not Foxglove's: trussclimb's JSON topics (schema names,
//! hand-written JSON Schemas and the message bodies) and the ROS 2 robot description. These
//! are a contract for readers written by others; change them only with a new name.
//!
//! Every message has `timestamp` (`{sec, nsec}`, Foxglove's JSON time) equal to its log time.

use serde::Serialize;

/// Schema encoding of every JSON topic.
pub const JSON_SCHEMA_ENCODING: &str = "jsonschema";
/// Message encoding of every JSON topic.
pub const JSON_ENCODING: &str = "json";

/// `/robot_description`: ROS 2's `std_msgs/msg/String`, ros2msg schema, CDR messages (the
/// encoding Foxglove's URDF layer and Rerun's MCAP importer read a robot description in).
pub const ROS2_STRING_NAME: &str = "std_msgs/msg/String";
/// Schema encoding of a ROS 2 message definition.
pub const ROS2MSG_SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of ROS 2 messages (little-endian CDR with its encapsulation header).
pub const CDR_ENCODING: &str = "cdr";
/// The `.msg` definition of `std_msgs/msg/String`.
pub const ROS2_STRING_DEFINITION: &str = "string data\n";
/// `/joint_states`.
pub const JOINT_STATES_NAME: &str = "trussclimb.JointStates";
/// `/tracking_error`.
pub const TRACKING_ERROR_NAME: &str = "trussclimb.TrackingError";
/// `/contacts`.
pub const CONTACT_NAME: &str = "trussclimb.Contact";
/// `/climb/step`.
pub const CLIMB_STEP_NAME: &str = "trussclimb.ClimbStep";
/// `/verdict`.
pub const VERDICT_NAME: &str = "trussclimb.Verdict";

/// JSON Schema of `/joint_states`.
pub const JOINT_STATES_SCHEMA: &str = r#"{
  "title": "trussclimb.JointStates",
  "description": "Actuated joints in URDF order: planned and actual position (rad), velocity (rad/s), motor effort (N m).",
  "type": "object",
  "properties": {
    "timestamp": { "title": "time", "type": "object", "properties": { "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 } }, "required": ["sec", "nsec"] },
    "name": { "type": "array", "items": { "type": "string" } },
    "planned": { "type": "array", "items": { "type": "number" } },
    "actual": { "type": "array", "items": { "type": "number" } },
    "velocity": { "type": "array", "items": { "type": "number" } },
    "effort": { "type": "array", "items": { "type": "number" } }
  },
  "required": ["timestamp", "name", "planned", "actual", "velocity", "effort"]
}"#;

/// JSON Schema of `/tracking_error`.
pub const TRACKING_ERROR_SCHEMA: &str = r#"{
  "title": "trussclimb.TrackingError",
  "description": "Tracking error: per joint planned minus actual (rad); the swinging gripper's grasp frame, actual minus planned (position in m, world frame; orientation as a rotation angle in rad).",
  "type": "object",
  "properties": {
    "timestamp": { "title": "time", "type": "object", "properties": { "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 } }, "required": ["sec", "nsec"] },
    "name": { "type": "array", "items": { "type": "string" } },
    "joint_error": { "type": "array", "items": { "type": "number" } },
    "max_abs_joint_error": { "type": "number" },
    "grasp_frame": { "type": "string" },
    "position_error": {
      "type": "object",
      "properties": { "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" } },
      "required": ["x", "y", "z"]
    },
    "position_error_norm": { "type": "number" },
    "orientation_error": { "type": "number" }
  },
  "required": ["timestamp", "name", "joint_error", "max_abs_joint_error", "grasp_frame", "position_error", "position_error_norm", "orientation_error"]
}"#;

/// JSON Schema of `/contacts`.
pub const CONTACT_SCHEMA: &str = r#"{
  "title": "trussclimb.Contact",
  "description": "One contact event from the physics: the robot link, the other collider (pole id or link name), penetration depth (m) and contact point (world frame, m).",
  "type": "object",
  "properties": {
    "timestamp": { "title": "time", "type": "object", "properties": { "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 } }, "required": ["sec", "nsec"] },
    "index": { "type": "integer", "minimum": 0 },
    "step": { "type": "string" },
    "sim_step": { "type": "integer", "minimum": 0 },
    "time_s": { "type": "number" },
    "link": { "type": "string" },
    "other": { "type": "string" },
    "depth": { "type": "number" },
    "point": {
      "type": "object",
      "properties": { "x": { "type": "number" }, "y": { "type": "number" }, "z": { "type": "number" } },
      "required": ["x", "y", "z"]
    }
  },
  "required": ["timestamp", "index", "step", "sim_step", "time_s", "link", "other", "depth", "point"]
}"#;

/// JSON Schema of `/climb/step`.
pub const CLIMB_STEP_SCHEMA: &str = r#"{
  "title": "trussclimb.ClimbStep",
  "description": "Marks the start or the end of one step of a climb; the verdict is set at the end.",
  "type": "object",
  "properties": {
    "timestamp": { "title": "time", "type": "object", "properties": { "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 } }, "required": ["sec", "nsec"] },
    "step": { "type": "string" },
    "index": { "type": "integer", "minimum": 0 },
    "phase": { "enum": ["start", "end"] },
    "gait": { "type": "string" },
    "verdict": { "type": ["string", "null"] }
  },
  "required": ["timestamp", "step", "index", "phase", "gait", "verdict"]
}"#;

/// JSON Schema of `/verdict`.
pub const VERDICT_SCHEMA: &str = r#"{
  "title": "trussclimb.Verdict",
  "description": "The run's verdict, once at the end: pass/fail, counts, the planner-vs-physics confusion matrix and tracking figures, as reported by `trussclimb verify --json`.",
  "type": "object",
  "properties": {
    "timestamp": { "title": "time", "type": "object", "properties": { "sec": { "type": "integer", "minimum": 0 }, "nsec": { "type": "integer", "minimum": 0, "maximum": 999999999 } }, "required": ["sec", "nsec"] },
    "verdict": { "type": "object" }
  },
  "required": ["timestamp", "verdict"]
}"#;

/// Foxglove's JSON time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

impl Time {
    /// The time of a log time in ns since the Unix epoch.
    pub fn from_ns(ns: u64) -> Self {
        Self {
            sec: (ns / 1_000_000_000) as u32,
            nsec: (ns % 1_000_000_000) as u32,
        }
    }
}

/// `std_msgs/msg/String`, serialised as CDR.
#[derive(Serialize)]
pub(crate) struct StringMsg<'a> {
    pub data: &'a str,
}

#[derive(Serialize)]
pub(crate) struct JointStatesMsg<'a> {
    pub timestamp: Time,
    pub name: &'a [String],
    pub planned: &'a [f64],
    pub actual: &'a [f64],
    pub velocity: &'a [f64],
    pub effort: &'a [f64],
}

#[derive(Serialize)]
pub(crate) struct Xyz {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Serialize)]
pub(crate) struct TrackingErrorMsg<'a> {
    pub timestamp: Time,
    pub name: &'a [String],
    pub joint_error: &'a [f64],
    pub max_abs_joint_error: f64,
    pub grasp_frame: &'a str,
    pub position_error: Xyz,
    pub position_error_norm: f64,
    pub orientation_error: f64,
}

#[derive(Serialize)]
pub(crate) struct ContactMsg<'a> {
    pub timestamp: Time,
    pub index: u64,
    pub step: &'a str,
    pub sim_step: u64,
    pub time_s: f64,
    pub link: &'a str,
    pub other: &'a str,
    pub depth: f64,
    pub point: Xyz,
}

#[derive(Serialize)]
pub(crate) struct ClimbStepMsg<'a> {
    pub timestamp: Time,
    pub step: &'a str,
    pub index: usize,
    pub phase: &'static str,
    pub gait: &'a str,
    pub verdict: Option<&'a str>,
}

#[derive(Serialize)]
pub(crate) struct VerdictMsg<'a> {
    pub timestamp: Time,
    pub verdict: &'a serde_json::Value,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_json_schema_parses_and_names_its_title() {
        for (name, text) in [
            (JOINT_STATES_NAME, JOINT_STATES_SCHEMA),
            (TRACKING_ERROR_NAME, TRACKING_ERROR_SCHEMA),
            (CONTACT_NAME, CONTACT_SCHEMA),
            (CLIMB_STEP_NAME, CLIMB_STEP_SCHEMA),
            (VERDICT_NAME, VERDICT_SCHEMA),
        ] {
            let v: serde_json::Value = serde_json::from_str(text).expect(name);
            assert_eq!(v["title"], name);
            // Every required field is a declared property.
            for r in v["required"].as_array().unwrap() {
                assert!(
                    v["properties"].get(r.as_str().unwrap()).is_some(),
                    "{name}: {r}"
                );
            }
        }
    }
}
