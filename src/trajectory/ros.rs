//! The ROS 2 messages a joint trajectory travels in, as serde structs whose field order is
//! the `.msg` definitions' (CDR is the fields in order, so these structs are the wire
//! format), and the `.msg` texts a rosbag2 MCAP file carries as its `ros2msg` schema.
//!
//! The same structs read the JSON form of `trajectory_msgs/msg/JointTrajectory`, where the
//! fields trussclimb does not need may be left out.

use serde::{Deserialize, Serialize};

/// `builtin_interfaces/msg/Time` and `builtin_interfaces/msg/Duration` (the same fields).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stamp {
    pub sec: i32,
    pub nanosec: u32,
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Header {
    pub stamp: Stamp,
    pub frame_id: String,
}

/// `trajectory_msgs/msg/JointTrajectoryPoint`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointTrajectoryPoint {
    pub positions: Vec<f64>,
    #[serde(default)]
    pub velocities: Vec<f64>,
    #[serde(default)]
    pub accelerations: Vec<f64>,
    #[serde(default)]
    pub effort: Vec<f64>,
    pub time_from_start: Stamp,
}

/// `trajectory_msgs/msg/JointTrajectory`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointTrajectory {
    #[serde(default)]
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<JointTrajectoryPoint>,
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

/// `geometry_msgs/msg/Transform`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    pub translation: Vector3,
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/Twist`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

/// `trajectory_msgs/msg/MultiDOFJointTrajectoryPoint`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiDofJointTrajectoryPoint {
    pub transforms: Vec<Transform>,
    pub velocities: Vec<Twist>,
    pub accelerations: Vec<Twist>,
    pub time_from_start: Stamp,
}

/// `trajectory_msgs/msg/MultiDOFJointTrajectory` (decoded to step over it; a climbing
/// robot has no multi-dof joints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MultiDofJointTrajectory {
    pub header: Header,
    pub joint_names: Vec<String>,
    pub points: Vec<MultiDofJointTrajectoryPoint>,
}

/// `moveit_msgs/msg/RobotTrajectory`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RobotTrajectory {
    pub joint_trajectory: JointTrajectory,
    pub multi_dof_joint_trajectory: MultiDofJointTrajectory,
}

/// The leading fields of `moveit_msgs/msg/DisplayTrajectory`. Its last field,
/// `moveit_msgs/RobotState trajectory_start`, follows them on the wire and is not decoded
/// (CDR is read in field order, so it is simply not read).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DisplayTrajectoryHead {
    pub model_id: String,
    pub trajectory: Vec<RobotTrajectory>,
}

/// The ROS 2 type names of the messages read from a bag.
pub const JOINT_TRAJECTORY: &str = "trajectory_msgs/msg/JointTrajectory";
pub const DISPLAY_TRAJECTORY: &str = "moveit_msgs/msg/DisplayTrajectory";

/// The line rosbag2 puts between a `.msg` text and each of its dependencies.
const SEPARATOR: &str =
    "================================================================================\n";

/// The `ros2msg` schema of `trajectory_msgs/msg/JointTrajectory`: its `.msg` text followed
/// by those of its dependencies, each after a separator line and `MSG: package/Type`, as
/// rosbag2 writes it.
pub fn joint_trajectory_schema() -> String {
    let parts: [(&str, &str); 5] = [
        (
            "",
            "std_msgs/Header header\nstring[] joint_names\nJointTrajectoryPoint[] points\n",
        ),
        (
            "std_msgs/Header",
            "builtin_interfaces/Time stamp\nstring frame_id\n",
        ),
        ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
        (
            "trajectory_msgs/JointTrajectoryPoint",
            "float64[] positions\nfloat64[] velocities\nfloat64[] accelerations\nfloat64[] effort\nbuiltin_interfaces/Duration time_from_start\n",
        ),
        ("builtin_interfaces/Duration", "int32 sec\nuint32 nanosec\n"),
    ];
    let mut out = String::new();
    for (name, text) in parts {
        if !name.is_empty() {
            out.push_str(SEPARATOR);
            out.push_str(&format!("MSG: {name}\n"));
        }
        out.push_str(text);
    }
    out
}

impl Stamp {
    /// Seconds.
    pub fn seconds(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) / 1e9
    }

    /// `t` seconds rounded to the nearest nanosecond; `None` outside the `int32` seconds.
    pub fn from_seconds(t: f64) -> Option<Stamp> {
        let ns = (t * 1e9).round();
        if !ns.is_finite() || ns.abs() > 2.1e18 {
            return None;
        }
        let ns = ns as i64;
        let sec = i32::try_from(ns.div_euclid(1_000_000_000)).ok()?;
        let nanosec = ns.rem_euclid(1_000_000_000) as u32;
        Some(Stamp { sec, nanosec })
    }
}
