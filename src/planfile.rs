//! The plan file `trussclimb.plan/1`: what the planner writes and the physics verifier
//! reads, the only thing they share besides the world and the robot model. Its JSON form is
//! these structs as serde writes them, field for field.

pub mod limits;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use crate::robot::Robot;

/// The longest plan step that is simulated (s). Planned steps take seconds; a hand-made one
/// lasting over an hour is taken for a unit slip (ms written as s), not simulated for hours
/// (and a time past ~1e19 steps would overflow the step count).
pub const MAX_STEP_DURATION_S: f64 = 3600.0;

/// Format tag written into and required from every plan file.
pub const FORMAT: &str = "trussclimb.plan/1";

/// A whole plan: one step, or every step of a climb in order.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanFile {
    pub format: String,
    pub robot: String,
    pub urdf: String,
    pub world: String,
    pub seed: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub climb: Option<String>,
    pub steps: Vec<PlanStep>,
}

/// One climbing step: the base and swinging grasp links, the footholds, and the trajectory.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlanStep {
    pub id: String,
    pub base_link: String,
    pub swing_link: String,
    pub base_pose: Pose,
    pub from_pose: Pose,
    pub to_pose: Pose,
    pub joint_names: Vec<String>,
    pub samples: Vec<Sample>,
    pub stats: Stats,
}

/// A world pose of a URDF frame.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    pub position: [f64; 3],
    pub quaternion_xyzw: [f64; 4],
}

/// A time-stamped joint configuration (radians, URDF joint order).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sample {
    pub t: f64,
    pub q: Vec<f64>,
}

/// The paper's Table 1 columns for one step.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Stats {
    pub planning_time_s: f64,
    pub iterations: u64,
    pub tree_nodes: u64,
    pub path_length_m: f64,
    pub state_checks: u64,
}

impl Pose {
    pub fn from_isometry(iso: &Isometry3<f64>) -> Pose {
        let t = iso.translation.vector;
        let q = iso.rotation.coords; // (x, y, z, w)
        Pose {
            position: [t.x, t.y, t.z],
            quaternion_xyzw: [q.x, q.y, q.z, q.w],
        }
    }

    /// The pose as an isometry; `None` if a number is not finite or the quaternion is zero.
    pub fn to_isometry(&self) -> Option<Isometry3<f64>> {
        let [x, y, z] = self.position;
        let [qx, qy, qz, qw] = self.quaternion_xyzw;
        let all = [x, y, z, qx, qy, qz, qw];
        if all.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let q = Quaternion::new(qw, qx, qy, qz);
        if q.norm() < 1e-9 {
            return None;
        }
        Some(Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_quaternion(q),
        ))
    }
}

/// Why a plan file is not a plan for this robot (bad input).
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
#[error("{0}")]
pub struct PlanFileError(pub String);

impl PlanFile {
    /// Parses a `trussclimb.plan/1` document and checks it against `robot`: the format tag,
    /// the robot's name, at least one step, and every step's joints and samples
    /// ([`PlanStep::check_samples`]).
    pub fn from_json(text: &str, robot: &Robot) -> Result<PlanFile, PlanFileError> {
        let plan: PlanFile = serde_json::from_str(text)
            .map_err(|e| PlanFileError(format!("not a valid {FORMAT} plan: {e}")))?;
        if plan.format != FORMAT {
            return Err(PlanFileError(format!(
                "format \"{}\" is not {FORMAT}",
                plan.format
            )));
        }
        if plan.robot != robot.name {
            return Err(PlanFileError(format!(
                "plan is for robot \"{}\" but the world uses \"{}\"",
                plan.robot, robot.name
            )));
        }
        if plan.steps.is_empty() {
            return Err(PlanFileError("the plan has no steps".into()));
        }
        for s in &plan.steps {
            s.check_samples(robot)?;
        }
        Ok(plan)
    }
}

impl PlanStep {
    /// The step's joint names are the robot's and its samples finite, timed in increasing
    /// order, and at most [`MAX_STEP_DURATION_S`] long.
    pub fn check_samples(&self, robot: &Robot) -> Result<(), PlanFileError> {
        let bad = |msg: String| Err(PlanFileError(format!("step \"{}\"{msg}", self.id)));
        let names: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
        if self
            .joint_names
            .iter()
            .map(String::as_str)
            .ne(names.iter().copied())
        {
            return bad(format!(
                ": joint_names {:?} are not the robot's {:?}",
                self.joint_names, names
            ));
        }
        let Some(first) = self.samples.first() else {
            return bad(" has no samples".into());
        };
        let mut prev = f64::NEG_INFINITY;
        for (k, x) in self.samples.iter().enumerate() {
            if x.q.len() != names.len()
                || !x.q.iter().all(|v| v.is_finite())
                || !x.t.is_finite()
                || x.t <= prev
            {
                return bad(format!(
                    " sample {k}: needs {} finite joint values and a time after the previous one",
                    names.len()
                ));
            }
            prev = x.t;
        }
        let duration = prev - first.t;
        if duration > MAX_STEP_DURATION_S {
            return bad(format!(
                " lasts {duration:.3} s; at most {MAX_STEP_DURATION_S} s are simulated (are the times in seconds?)"
            ));
        }
        Ok(())
    }
}
