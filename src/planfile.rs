//! The plan file `trussclimb.plan/1`: what the planner writes and the physics verifier
//! reads, the only thing they share besides the world and the robot model. Its JSON form is
//! these structs as serde writes them, field for field.

pub mod limits;

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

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
