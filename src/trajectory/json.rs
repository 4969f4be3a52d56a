//! JSON shaped like `trajectory_msgs/msg/JointTrajectory`: `joint_names`, and `points` each
//! with `positions` (radians) and `time_from_start` `{sec, nanosec}`; `header` and the
//! points' `velocities`, `accelerations` and `effort` may be given and are not used.

use super::ros::{JointTrajectory, JointTrajectoryPoint, Stamp};
use super::{Point, Trajectory, TrajectoryError, bad};
use crate::planfile::PlanStep;

pub fn read(text: &str) -> Result<Trajectory, TrajectoryError> {
    let msg: JointTrajectory = serde_json::from_str(text)
        .map_err(|e| bad(format!("not a JointTrajectory in JSON: {e}")))?;
    Ok(from_message(&msg, "points", None))
}

/// A `JointTrajectory` message as a trajectory; its points are named `{prefix}[k]`.
pub fn from_message(msg: &JointTrajectory, prefix: &str, origin: Option<String>) -> Trajectory {
    Trajectory {
        joint_names: msg.joint_names.clone(),
        points: msg
            .points
            .iter()
            .enumerate()
            .map(|(k, p)| Point {
                t: p.time_from_start.seconds(),
                q: p.positions.clone(),
                place: format!("{prefix}[{k}]"),
            })
            .collect(),
        origin,
    }
}

/// The step as a `JointTrajectory` message: positions only, times rounded to the
/// nanosecond.
pub fn to_message(step: &PlanStep) -> Result<JointTrajectory, TrajectoryError> {
    let points = step
        .samples
        .iter()
        .map(|s| {
            let time_from_start = Stamp::from_seconds(s.t)
                .ok_or_else(|| bad(format!("time {} s does not fit a ROS duration", s.t)))?;
            Ok(JointTrajectoryPoint {
                positions: s.q.clone(),
                time_from_start,
                ..JointTrajectoryPoint::default()
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(JointTrajectory {
        joint_names: step.joint_names.clone(),
        points,
        ..JointTrajectory::default()
    })
}

pub fn write(step: &PlanStep) -> Result<String, TrajectoryError> {
    serde_json::to_string_pretty(&to_message(step)?).map_err(|e| bad(e.to_string()))
}
