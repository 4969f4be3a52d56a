//! The messages of a recording, decoded into what the report draws: one function per topic,
//! each returning a reason (naming the topic) for a message it cannot read.

use foxglove::Decode;
use foxglove::schemas::{FrameTransforms, Pose, SceneEntity, SceneUpdate};
use serde::Deserialize;

/// A pose as `[x, y, z, qx, qy, qz, qw]` (metres, unit quaternion).
pub type Pose7 = [f64; 7];

/// One primitive of a scene entity, in its entity's frame.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Solid {
    /// `cube`, `cylinder` (axis along z) or `sphere`.
    pub kind: &'static str,
    /// Pose in the entity's frame.
    pub pose: Pose7,
    /// Full extents along x, y, z (metres): a cylinder's diameters and length.
    pub size: [f64; 3],
}

/// A scene entity's primitives: a pole of `/truss` or a link of `/robot`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Body {
    /// Entity id: the pole id, or the link name (which is also its frame).
    pub id: String,
    pub solids: Vec<Solid>,
}

fn pose7(p: &Option<Pose>) -> Pose7 {
    let p = p.unwrap_or_default();
    let t = p.position.unwrap_or_default();
    let q = p.orientation.unwrap_or_default();
    [t.x, t.y, t.z, q.x, q.y, q.z, q.w]
}

fn size3(v: &Option<foxglove::schemas::Vector3>) -> [f64; 3] {
    let v = v.unwrap_or_default();
    [v.x, v.y, v.z]
}

fn body(e: &SceneEntity) -> Body {
    let mut solids = Vec::new();
    for c in &e.cubes {
        solids.push(Solid {
            kind: "cube",
            pose: pose7(&c.pose),
            size: size3(&c.size),
        });
    }
    for c in &e.cylinders {
        solids.push(Solid {
            kind: "cylinder",
            pose: pose7(&c.pose),
            size: size3(&c.size),
        });
    }
    for s in &e.spheres {
        solids.push(Solid {
            kind: "sphere",
            pose: pose7(&s.pose),
            size: size3(&s.size),
        });
    }
    Body {
        id: e.id.clone(),
        solids,
    }
}

fn scene(topic: &str, data: &[u8]) -> Result<SceneUpdate, String> {
    SceneUpdate::decode(data).map_err(|e| format!("{topic}: bad foxglove.SceneUpdate: {e}"))
}

/// The bodies of a `/truss` or `/robot` scene update.
pub fn bodies(topic: &str, data: &[u8]) -> Result<Vec<Body>, String> {
    Ok(scene(topic, data)?.entities.iter().map(body).collect())
}

/// The planned path's points (world) of a `/plan/path` update, if it has a `path` entity.
pub fn path(topic: &str, data: &[u8]) -> Result<Option<Vec<[f64; 3]>>, String> {
    let update = scene(topic, data)?;
    Ok(update.entities.iter().find(|e| e.id == "path").map(|e| {
        e.lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| [p.x, p.y, p.z]))
            .collect()
    }))
}

/// `/tf`: (child frame, pose in `world`) of every transform whose parent is `world`.
pub fn transforms(topic: &str, data: &[u8]) -> Result<Vec<(String, Pose7)>, String> {
    let tf = FrameTransforms::decode(data)
        .map_err(|e| format!("{topic}: bad foxglove.FrameTransforms: {e}"))?;
    Ok(tf
        .transforms
        .into_iter()
        .filter(|t| t.parent_frame_id == "world")
        .map(|t| {
            let p = t.translation.unwrap_or_default();
            let q = t.rotation.unwrap_or_default();
            (t.child_frame_id, [p.x, p.y, p.z, q.x, q.y, q.z, q.w])
        })
        .collect())
}

fn json<'a, T: Deserialize<'a>>(topic: &str, data: &'a [u8]) -> Result<T, String> {
    serde_json::from_slice(data).map_err(|e| format!("{topic}: bad JSON message: {e}"))
}

/// `/joint_states` (trussclimb.JointStates).
#[derive(Debug, Deserialize)]
pub struct JointStatesMsg {
    pub name: Vec<String>,
    pub planned: Vec<f64>,
    pub actual: Vec<f64>,
}

pub fn joint_states(topic: &str, data: &[u8]) -> Result<JointStatesMsg, String> {
    let m: JointStatesMsg = json(topic, data)?;
    if m.planned.len() != m.name.len() || m.actual.len() != m.name.len() {
        return Err(format!(
            "{topic}: {} joint names but {} planned and {} actual positions",
            m.name.len(),
            m.planned.len(),
            m.actual.len()
        ));
    }
    Ok(m)
}

#[derive(Debug, Deserialize)]
pub struct Xyz {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

/// `/tracking_error` (trussclimb.TrackingError), the fields the report plots.
#[derive(Debug, Deserialize)]
pub struct TrackingMsg {
    pub max_abs_joint_error: f64,
    pub position_error_norm: f64,
    pub orientation_error: f64,
}

pub fn tracking(topic: &str, data: &[u8]) -> Result<TrackingMsg, String> {
    json(topic, data)
}

/// `/contacts` (trussclimb.Contact).
#[derive(Debug, Deserialize)]
pub struct ContactMsg {
    pub index: u64,
    pub step: String,
    pub time_s: f64,
    pub link: String,
    pub other: String,
    pub depth: f64,
    pub point: Xyz,
}

pub fn contact(topic: &str, data: &[u8]) -> Result<ContactMsg, String> {
    json(topic, data)
}

/// `/climb/step` (trussclimb.ClimbStep).
#[derive(Debug, Deserialize)]
pub struct ClimbStepMsg {
    pub step: String,
    pub index: u64,
    pub phase: String,
    pub gait: String,
    pub verdict: Option<String>,
}

pub fn climb_step(topic: &str, data: &[u8]) -> Result<ClimbStepMsg, String> {
    json(topic, data)
}

/// `/verdict` (trussclimb.Verdict): the report of `verify --json`.
pub fn verdict(topic: &str, data: &[u8]) -> Result<serde_json::Value, String> {
    let v: serde_json::Value = json(topic, data)?;
    v.get("verdict")
        .cloned()
        .ok_or_else(|| format!("{topic}: no `verdict` field"))
}
