//! Plain input structs: what the integrator hands the recorder, independent of the sim and
//! plan modules' internals. Poles come as they are in the world (`world::Pole`).

use nalgebra::{Isometry3, Point3, Vector3};

/// Who made the recording and from what (written as MCAP metadata `trussclimb`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RecordingMeta {
    /// The command line, e.g. `trussclimb verify worlds/cell.toml --seed 1`.
    pub command_line: String,
    /// The seed of the run's RNG.
    pub seed: u64,
    /// The world's name (or file).
    pub world: String,
    /// The robot model, e.g. `climbot5d`.
    pub robot: String,
    /// The step ids recorded, in order.
    pub steps: Vec<String>,
}

/// A URDF collision shape, in the URDF's own conventions (cylinder axis along z).
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeKind {
    /// Full side lengths.
    Box {
        size: Vector3<f64>,
    },
    Cylinder {
        radius: f64,
        length: f64,
    },
    Sphere {
        radius: f64,
    },
    /// A triangle list (a mesh's convex hull, the solid that collides): vertices and
    /// triangles as indices into them.
    Triangles {
        points: Vec<Point3<f64>>,
        triangles: Vec<[u32; 3]>,
    },
}

/// One collision shape of a link, placed by its URDF `<origin>` in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkShape {
    pub kind: ShapeKind,
    pub origin: Isometry3<f64>,
}

/// The collision geometry of one URDF link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkGeometry {
    /// URDF link name; also the frame id on `/tf` and the scene entity id.
    pub name: String,
    pub shapes: Vec<LinkShape>,
}

/// One transform on `/tf`: the pose of `child` in `parent`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FramePose<'a> {
    pub parent: &'a str,
    pub child: &'a str,
    pub pose: Isometry3<f64>,
}

/// The two Bi-RRT trees as edges between swinging-gripper positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanTrees<'a> {
    pub start: &'a [(Point3<f64>, Point3<f64>)],
    pub goal: &'a [(Point3<f64>, Point3<f64>)],
}

/// Joint states at one instant; all slices have the length of `names`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSample<'a> {
    /// Actuated joint names in URDF order.
    pub names: &'a [String],
    /// Planned position, rad.
    pub planned: &'a [f64],
    /// Actual (simulated) position, rad.
    pub actual: &'a [f64],
    /// Actual velocity, rad/s.
    pub velocity: &'a [f64],
    /// Motor effort, N·m.
    pub effort: &'a [f64],
}

/// Tracking errors at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingSample<'a> {
    /// Actuated joint names in URDF order.
    pub names: &'a [String],
    /// Planned − actual joint position, rad, per joint.
    pub joint_error: &'a [f64],
    /// The grasp frame compared (the swinging gripper's), e.g. `g2_grasp`.
    pub grasp_frame: &'a str,
    /// Planned − actual grasp-frame origin, world frame, metres.
    pub position_error: Vector3<f64>,
    /// Angle of the rotation between planned and actual grasp frame, rad.
    pub orientation_error_rad: f64,
}

/// One contact event reported by the physics.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactEvent {
    /// Step id during which it happened.
    pub step: String,
    /// Physics step index.
    pub sim_step: u64,
    /// URDF link name of the robot's collider.
    pub link: String,
    /// The other collider: a pole id or another link name.
    pub other: String,
    /// Penetration depth, metres (≥ 0).
    pub depth: f64,
    /// Contact point, world frame.
    pub point: Point3<f64>,
}

/// Start or end of a step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepPhase {
    Start,
    End,
}

/// A mark on `/climb/step`.
#[derive(Debug, Clone, PartialEq)]
pub struct ClimbStepEvent {
    /// Step id, e.g. `S1` or `C1/2`.
    pub step: String,
    /// Position of the step in the climb, from 0.
    pub index: usize,
    pub phase: StepPhase,
    /// Which gripper swings, e.g. `g2 swings, g1 holds F1`.
    pub gait: String,
    /// The step's verdict (`pass`/`fail`), at its end.
    pub verdict: Option<String>,
}
