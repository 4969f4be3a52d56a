//! Climbot-5D/6D from URDF: the link tree rooted at either gripper, forward kinematics of
//! every link, analytic inverse kinematics, joint limits and the links' collision shapes.
//!
//! The URDF is the only place robot geometry lives; every length used here is read from it.

pub mod capsule;
mod ik;
pub mod mesh;
mod numik;
mod tree;

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use nalgebra::{Isometry3, Matrix3, Point3, Unit, UnitQuaternion, Vector3};

pub use ik::{IkSolutions, MAX_DOF};
pub use tree::{RerootedUrdf, TreeChain};
use tree::{RootedTree, TreeJoint};

use crate::world::{Gripper, RobotConfig, RobotSource};
use capsule::{Capsule, Shape};
use mesh::MeshPaths;

/// How a URDF is read beyond its text: the world's grasp frames and held joints, and where
/// its meshes are found.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub config: RobotConfig,
    pub meshes: MeshPaths,
}

/// The built-in robot models, embedded in the binary.
pub const BUILTIN: &[(&str, &str)] = &[
    ("climbot5d", include_str!("../../urdf/climbot5d.urdf")),
    ("climbot6d", include_str!("../../urdf/climbot6d.urdf")),
];

/// Which kinematic family a URDF belongs to (decides the IK and the task-space state).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotKind {
    /// I–T–T–T–I: all links in one plane (eq. 13), orientation limited.
    Climbot5D,
    /// I–T–T–I–T–I: spherical wrist at t3, any orientation.
    Climbot6D,
}

#[derive(thiserror::Error, Debug)]
pub enum RobotError {
    #[error("unknown robot \"{0}\" (built-in robots: climbot5d, climbot6d)")]
    UnknownBuiltin(String),
    #[error("{path}: cannot read URDF: {message}")]
    Read { path: String, message: String },
    #[error("{path}: {message}")]
    Model { path: String, message: String },
}

/// An actuated joint (URDF order), with its URDF limits.
#[derive(Clone, Debug)]
pub struct JointInfo {
    pub name: String,
    pub lower: f64,
    pub upper: f64,
    /// rad/s
    pub velocity: f64,
    /// N·m
    pub effort: f64,
    /// Viscous damping of `<dynamics damping>`, N·m·s/rad (0 if absent).
    pub damping: f64,
    /// Dry (Coulomb) friction of `<dynamics friction>`, N·m (0 if absent).
    pub friction: f64,
    pub parent_link: usize,
    pub child_link: usize,
}

/// A URDF link with its collision shapes (in the link frame) and their bounding capsules.
#[derive(Clone, Debug)]
pub struct LinkInfo {
    pub name: String,
    pub shapes: Vec<(Shape, Isometry3<f64>)>,
    /// Capsules that together contain every collision shape (link frame).
    pub capsules: Vec<Capsule>,
    /// Rigid group: links joined by fixed joints share one.
    pub group: usize,
}

/// Arm lengths read from the URDF at zero configuration (the paper's l1..l4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dims {
    /// g1_grasp → t1 axis
    pub l1: f64,
    pub l2: f64,
    pub l3: f64,
    /// t3 axis → g2_grasp
    pub l4: f64,
}

impl Dims {
    /// Radius of the simplified reach sphere (eq. 8–9): l2 + l3 + l4.
    pub fn l234(&self) -> f64 {
        self.l2 + self.l3 + self.l4
    }
}

/// A robot loaded from URDF.
#[derive(Clone, Debug)]
pub struct Robot {
    pub name: String,
    pub kind: RobotKind,
    /// The URDF as loaded, with the held joints made fixed at their positions.
    pub urdf: urdf_rs::Robot,
    /// The URDF text as given.
    pub urdf_text: String,
    /// The climbing joints: the revolute joints on the path between the grasp frames, in
    /// URDF order (the plan's joints).
    pub joints: Vec<JointInfo>,
    /// The joints off that path, held rigid: name and position (rad or m).
    pub held: Vec<(String, f64)>,
    pub links: Vec<LinkInfo>,
    pub dims: Dims,
    /// Indices of the grasp links of g1 and g2.
    grasp_links: [usize; 2],
    /// The tree rooted at g1's grasp link and at g2's.
    trees: [RootedTree; 2],
    /// The swinging grasp link's chain in each tree.
    swing_chains: [TreeChain; 2],
    /// Pairs of rigid groups joined directly by a joint (never checked against each other).
    adjacent_groups: Vec<(usize, usize)>,
    /// The analytic IK, where the chain is Climbot-5D's or Climbot-6D's.
    analytic: Option<ik::IkModel>,
    /// The numerical IK (used where there is no analytic one).
    numeric: numik::NumericIk,
    /// `collision::structural`'s proven self clearances, computed on first use.
    self_clearances: OnceLock<Vec<f64>>,
}

fn gi(g: Gripper) -> usize {
    match g {
        Gripper::G1 => 0,
        Gripper::G2 => 1,
    }
}

/// A URDF `<origin>` as an isometry, if it is finite and within [`capsule::MAX_URDF_LENGTH_M`].
fn check_origin(pose: &urdf_rs::Pose) -> Result<Isometry3<f64>, String> {
    let finite = pose.xyz.0.iter().chain(&pose.rpy.0).all(|v| v.is_finite());
    let iso = capsule::isometry_from_urdf(pose);
    if !finite || iso.translation.vector.norm() > capsule::MAX_URDF_LENGTH_M {
        return Err(format!(
            "origin {:?} {:?} is not finite or is over {} m away",
            pose.xyz.0,
            pose.rpy.0,
            capsule::MAX_URDF_LENGTH_M
        ));
    }
    Ok(iso)
}

/// rapier takes a link's `<inertial>` as it is: a negative or NaN mass or inertia would be
/// simulated as nonsense, so it is bad input. A zero mass (a massless frame) is the URDF
/// default and allowed.
fn check_inertial(inertial: &urdf_rs::Inertial) -> Result<(), String> {
    let i = &inertial.inertia;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let finite = tensor.iter().all(|v| v.is_finite());
    let psd = finite
        && tensor
            .symmetric_eigenvalues()
            .iter()
            .all(|&e| e >= -1e-9 * tensor.norm());
    let mass = inertial.mass.value;
    if !(mass.is_finite() && mass >= 0.0 && psd) {
        return Err(format!(
            "inertial needs a finite mass >= 0 and a finite, positive semi-definite inertia (mass {mass}, inertia {:?})",
            [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz]
        ));
    }
    check_origin(&inertial.origin).map(|_| ())
}

/// A `<visual>` goes into the recording as the URDF text Foxglove draws: its sizes must be
/// finite and non-negative (meshes are passed on as they are).
fn check_visual(visual: &urdf_rs::Visual) -> Result<(), String> {
    use urdf_rs::Geometry as G;
    let sizes: Vec<f64> = match &visual.geometry {
        G::Box { size } => size.0.to_vec(),
        G::Cylinder { radius, length } | G::Capsule { radius, length } => vec![*radius, *length],
        G::Sphere { radius } => vec![*radius],
        G::Mesh { scale, .. } => scale.map(|s| s.0.to_vec()).unwrap_or_default(),
    };
    if !sizes.iter().all(|v| v.is_finite() && *v >= 0.0) {
        return Err(format!(
            "visual geometry has sizes {sizes:?}: they must be finite and >= 0"
        ));
    }
    check_origin(&visual.origin).map(|_| ())
}

/// A URDF link checked and with its collision shapes (meshes read through `meshes`) and their
/// bounding capsules; an error names the link (and the mesh file).
fn link_info(l: &urdf_rs::Link, meshes: &MeshPaths) -> Result<LinkInfo, String> {
    let mut shapes = Vec::new();
    let mut capsules = Vec::new();
    check_inertial(&l.inertial)
        .and_then(|()| l.visual.iter().try_for_each(check_visual))
        .map_err(|m| format!("link \"{}\": {m}", l.name))?;
    for c in &l.collision {
        let origin =
            check_origin(&c.origin).map_err(|m| format!("link \"{}\": collision {m}", l.name))?;
        let shape = match &c.geometry {
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let scale = scale.map_or([1.0; 3], |s| s.0);
                let m = mesh::load(filename, scale, meshes).map_err(|m| {
                    format!("link \"{}\": collision mesh \"{filename}\": {m}", l.name)
                })?;
                Shape::Mesh(Arc::new(m))
            }
            geometry => capsule::shape_from_urdf(geometry).ok_or_else(|| {
                format!(
                    "link \"{}\": collision geometry must be a box, cylinder, sphere or mesh with finite sizes from 0 to {} m",
                    l.name,
                    capsule::MAX_URDF_LENGTH_M
                )
            })?,
        };
        capsules.extend(capsule::bounding_capsules(&shape, &origin));
        shapes.push((shape, origin));
    }
    Ok(LinkInfo {
        name: l.name.clone(),
        shapes,
        capsules,
        group: 0,
    })
}

/// The URDF's links and joints as an undirected graph, checked to be one tree.
struct LinkGraph {
    /// Per URDF joint, its (parent, child) link indices.
    ends: Vec<(usize, usize)>,
    n_links: usize,
}

impl LinkGraph {
    fn new(urdf: &urdf_rs::Robot) -> Result<LinkGraph, String> {
        let link_index = |name: &str| urdf.links.iter().position(|l| l.name == name);
        let ends = urdf
            .joints
            .iter()
            .map(|j| {
                let end = |what: &str, name: &str| {
                    link_index(name).ok_or_else(|| {
                        format!("joint \"{}\": unknown {what} link \"{name}\"", j.name)
                    })
                };
                Ok((end("parent", &j.parent.link)?, end("child", &j.child.link)?))
            })
            .collect::<Result<Vec<_>, String>>()?;
        let n_links = urdf.links.len();
        if ends.len() + 1 != n_links {
            return Err(format!(
                "{n_links} links and {} joints do not form a tree",
                ends.len()
            ));
        }
        let graph = LinkGraph { ends, n_links };
        if graph.path_joints(0).iter().any(Option::is_none) {
            return Err("the links are not connected into one tree".into());
        }
        Ok(graph)
    }

    /// Per link, the joints on the path from `from` to it (`None` where it is not reached).
    fn path_joints(&self, from: usize) -> Vec<Option<Vec<usize>>> {
        let mut paths = vec![None; self.n_links];
        paths[from] = Some(Vec::new());
        let mut queue = std::collections::VecDeque::from([from]);
        while let Some(link) = queue.pop_front() {
            for (j, &(p, c)) in self.ends.iter().enumerate() {
                let next = if p == link {
                    c
                } else if c == link {
                    p
                } else {
                    continue;
                };
                if paths[next].is_none() {
                    let mut path = paths[link].clone().unwrap_or_default();
                    path.push(j);
                    paths[next] = Some(path);
                    queue.push_back(next);
                }
            }
        }
        paths
    }
}

/// The grasp links the world names, by index.
fn grasp_links(urdf: &urdf_rs::Robot, frames: &[String; 2]) -> Result<[usize; 2], String> {
    let find = |name: &String| {
        urdf.links
            .iter()
            .position(|l| &l.name == name)
            .ok_or_else(|| format!("no link \"{name}\" (a grasp frame)"))
    };
    Ok([find(&frames[0])?, find(&frames[1])?])
}

/// Turns every moving joint off the path between the grasp links into a fixed joint at its
/// held position: origin · R(axis, θ) for a revolute or continuous joint, origin ·
/// T(d · axis) for a prismatic one, so the planner's chain and the physics both see it
/// rigid. The position is the world's `hold` (degrees or metres), else 0, or the middle of
/// the joint's limits where they exclude 0. Returns the held joints with their positions (rad or m). An error names
/// the joint: a `hold` of an unknown, fixed or climbing joint, one outside the limits, a
/// floating or planar joint off the path.
fn hold_joints_off_path(
    urdf: &mut urdf_rs::Robot,
    graph: &LinkGraph,
    grasp: [usize; 2],
    hold: &[(String, f64)],
) -> Result<Vec<(String, f64)>, String> {
    let on_path = graph.path_joints(grasp[0])[grasp[1]]
        .clone()
        .unwrap_or_default();
    for (name, _) in hold {
        let j = urdf.joints.iter().position(|j| &j.name == name);
        let problem = match j {
            None => Some("is not a joint of the URDF"),
            Some(j) if on_path.contains(&j) => {
                Some("is on the path between the grasp frames (a climbing joint)")
            }
            Some(j) if urdf.joints[j].joint_type == urdf_rs::JointType::Fixed => {
                Some("is a fixed joint")
            }
            Some(_) => None,
        };
        if let Some(problem) = problem {
            return Err(format!("[robot] hold: joint \"{name}\" {problem}"));
        }
    }
    let mut held = Vec::new();
    for (j, joint) in urdf.joints.iter_mut().enumerate() {
        if on_path.contains(&j) || joint.joint_type == urdf_rs::JointType::Fixed {
            continue;
        }
        let given = hold.iter().find(|(n, _)| n == &joint.name).map(|h| h.1);
        let value =
            hold_joint(joint, given).map_err(|m| format!("joint \"{}\": {m}", joint.name))?;
        held.push((joint.name.clone(), value));
    }
    Ok(held)
}

/// [`hold_joints_off_path`] for one joint: its position in URDF units, the joint made fixed.
fn hold_joint(joint: &mut urdf_rs::Joint, given: Option<f64>) -> Result<f64, String> {
    use urdf_rs::JointType as T;
    let a = Vector3::from(joint.axis.xyz.0);
    let axis = Unit::try_new(a, 1e-9)
        .filter(|_| a.iter().all(|v| v.is_finite()))
        .ok_or("axis is zero or not finite")?;
    let (lower, upper) = (joint.limit.lower, joint.limit.upper);
    let limited = match joint.joint_type {
        T::Revolute | T::Prismatic => true,
        T::Continuous => false,
        ref other => {
            return Err(format!(
                "type {other:?} off the climbing path cannot be held"
            ));
        }
    };
    if limited && !(lower.is_finite() && upper.is_finite() && lower <= upper) {
        return Err("needs finite limits with lower <= upper to be held".into());
    }
    let value = match (given, &joint.joint_type) {
        (Some(v), T::Prismatic) => v,
        (Some(v), _) => v.to_radians(),
        (None, _) if limited && !(lower..=upper).contains(&0.0) => (lower + upper) / 2.0,
        (None, _) => 0.0,
    };
    if limited && !(lower..=upper).contains(&value) {
        return Err(format!(
            "held at {value} outside its limits [{lower}, {upper}] (URDF units)"
        ));
    }
    let motion = match joint.joint_type {
        T::Prismatic => {
            Isometry3::from_parts((axis.into_inner() * value).into(), Default::default())
        }
        _ => Isometry3::from_parts(
            Default::default(),
            UnitQuaternion::from_axis_angle(&axis, value),
        ),
    };
    let origin = check_origin(&joint.origin)?;
    joint.origin = tree::isometry_to_urdf_pose(&(origin * motion));
    joint.joint_type = T::Fixed;
    Ok(value)
}

/// Every URDF joint as the link tree needs it, and the actuated (revolute) ones with their
/// limits, in URDF order; an error names the joint.
fn tree_joints(
    urdf: &urdf_rs::Robot,
    graph: &LinkGraph,
) -> Result<(Vec<JointInfo>, Vec<TreeJoint>), String> {
    let mut joints = Vec::new();
    let mut tree_joints = Vec::new();
    for (j, &(parent, child)) in urdf.joints.iter().zip(&graph.ends) {
        let origin = check_origin(&j.origin).map_err(|m| format!("joint \"{}\": {m}", j.name))?;
        let actuated = actuated_joint(j, parent, child)?.map(|Actuated { info, axis }| {
            joints.push(info);
            (joints.len() - 1, axis)
        });
        tree_joints.push(TreeJoint {
            parent,
            child,
            origin,
            actuated,
        });
    }
    Ok((joints, tree_joints))
}

/// A revolute joint as an actuated joint with its unit axis (`None` for a fixed joint),
/// checked: a finite non-zero axis, finite limits with lower < upper, a positive velocity and
/// effort, and a finite `<dynamics>` damping and friction of at least 0 (the simulation gives
/// them to rapier as the joint's viscous damping and dry, Coulomb, friction). Other joint
/// types are not supported. An error names the joint.
fn actuated_joint(
    j: &urdf_rs::Joint,
    parent_link: usize,
    child_link: usize,
) -> Result<Option<Actuated>, String> {
    match j.joint_type {
        urdf_rs::JointType::Fixed => return Ok(None),
        urdf_rs::JointType::Revolute => {}
        ref other => {
            return Err(format!(
                "joint \"{}\": type {other:?} between the grasp frames is not supported (the climbing joints are revolute)",
                j.name
            ));
        }
    }
    let a = Vector3::from(j.axis.xyz.0);
    let axis = Unit::try_new(a, 1e-9)
        .filter(|_| a.iter().all(|v| v.is_finite()))
        .ok_or_else(|| format!("joint \"{}\": axis is zero or not finite", j.name))?;
    let lim = &j.limit;
    let ok = [lim.lower, lim.upper, lim.velocity, lim.effort]
        .iter()
        .all(|v| v.is_finite())
        && lim.lower < lim.upper
        && lim.velocity > 0.0
        && lim.effort > 0.0;
    if !ok {
        return Err(format!(
            "joint \"{}\": needs finite limits with lower < upper, velocity > 0 and effort > 0",
            j.name
        ));
    }
    let dynamics = j.dynamics.as_ref();
    let damping = dynamics.map_or(0.0, |d| d.damping);
    let friction = dynamics.map_or(0.0, |d| d.friction);
    for (what, value) in [("damping", damping), ("friction", friction)] {
        if !(value.is_finite() && value >= 0.0) {
            return Err(format!(
                "joint \"{}\": <dynamics {what}> must be finite and >= 0 (got {value})",
                j.name
            ));
        }
    }
    let info = JointInfo {
        name: j.name.clone(),
        lower: lim.lower,
        upper: lim.upper,
        velocity: lim.velocity,
        effort: lim.effort,
        damping,
        friction,
        parent_link,
        child_link,
    };
    Ok(Some(Actuated { info, axis }))
}

/// A revolute joint and its unit axis (in the child link's frame).
struct Actuated {
    info: JointInfo,
    axis: Unit<Vector3<f64>>,
}

/// The IK of the chain between the grasp frames (`g2` the swinging one from a g1 base) and
/// the kinematic family and arm lengths the planner uses: the analytic IK's where the chain
/// is Climbot-5D's or -6D's, else none, the family by the number of joints and the lengths
/// `l1 = l2 = l3 = 0`, `l4` = [`numik::reach_bound`] from either end (a sphere about the base
/// grasp frame that holds the arm in every configuration). A chain of other than 5 or 6
/// revolute joints is refused.
fn solvers(
    trees: &[RootedTree; 2],
    links: &[LinkInfo],
    joints: &[JointInfo],
    g2: usize,
) -> Result<(Option<ik::IkModel>, RobotKind, Dims), String> {
    let on_path = trees[0].chain(g2).joints().count();
    if on_path != joints.len() {
        return Err(format!(
            "{} actuated joints but {on_path} between the grasp frames",
            joints.len()
        ));
    }
    let kind = match joints.len() {
        5 => RobotKind::Climbot5D,
        6 => RobotKind::Climbot6D,
        n => {
            return Err(format!(
                "{n} revolute joints between the grasp frames: a chain of 5 or 6 is supported"
            ));
        }
    };
    if let Ok(ik) = ik::IkModel::from_tree(&trees[0], links.len(), joints.len(), g2) {
        let (kind, dims) = (ik.kind, ik.dims);
        return Ok((Some(ik), kind, dims));
    }
    let reach = trees
        .iter()
        .map(|t| numik::reach_bound(t, links))
        .fold(0.0, f64::max);
    let dims = Dims {
        l1: 0.0,
        l2: 0.0,
        l3: 0.0,
        l4: reach,
    };
    Ok((None, kind, dims))
}

/// Sets every link's rigid group (the union of links joined by fixed joints, named by its
/// smallest link index) and returns the pairs of groups a moving joint joins, each as
/// (smaller, larger).
fn rigid_groups(links: &mut [LinkInfo], tree_joints: &[TreeJoint]) -> Vec<(usize, usize)> {
    let mut group: Vec<usize> = (0..links.len()).collect();
    fn find(g: &mut [usize], i: usize) -> usize {
        let mut r = i;
        while g[r] != r {
            r = g[r];
        }
        g[i] = r;
        r
    }
    for tj in tree_joints.iter().filter(|t| t.actuated.is_none()) {
        let (a, b) = (find(&mut group, tj.parent), find(&mut group, tj.child));
        group[a.max(b)] = a.min(b);
    }
    for (i, link) in links.iter_mut().enumerate() {
        link.group = find(&mut group, i);
    }
    tree_joints
        .iter()
        .filter(|t| t.actuated.is_some())
        .map(|tj| {
            let (a, b) = (links[tj.parent].group, links[tj.child].group);
            (a.min(b), a.max(b))
        })
        .collect()
}

impl Robot {
    /// A built-in model by name (`climbot5d`, `climbot6d`).
    pub fn builtin(name: &str) -> Result<Robot, RobotError> {
        Robot::builtin_with(name, &LoadOptions::default())
    }

    fn builtin_with(name: &str, options: &LoadOptions) -> Result<Robot, RobotError> {
        let (_, text) = BUILTIN
            .iter()
            .find(|(n, _)| *n == name)
            .ok_or_else(|| RobotError::UnknownBuiltin(name.into()))?;
        Robot::from_urdf(text, &format!("urdf/{name}.urdf"), options)
    }

    /// The robot a world names, with its `[robot]` grasp frames and held joints;
    /// `package_paths` are searched for `package://` meshes.
    pub fn load(
        source: &RobotSource,
        config: &RobotConfig,
        package_paths: &[PathBuf],
    ) -> Result<Robot, RobotError> {
        let mut options = LoadOptions {
            config: config.clone(),
            meshes: MeshPaths {
                urdf_dir: None,
                package_paths: package_paths.to_vec(),
            },
        };
        match source {
            RobotSource::Builtin(name) => Robot::builtin_with(name, &options),
            RobotSource::File(path) => {
                options.meshes.urdf_dir = path.parent().map(Path::to_path_buf);
                Robot::from_urdf_file_with(path, &options)
            }
        }
    }

    /// A model from a URDF file (default grasp frames; meshes relative to the file or in the
    /// package holding it).
    pub fn from_urdf_file(path: &Path) -> Result<Robot, RobotError> {
        let options = LoadOptions {
            meshes: MeshPaths {
                urdf_dir: path.parent().map(Path::to_path_buf),
                package_paths: Vec::new(),
            },
            ..LoadOptions::default()
        };
        Robot::from_urdf_file_with(path, &options)
    }

    fn from_urdf_file_with(path: &Path, options: &LoadOptions) -> Result<Robot, RobotError> {
        let text = std::fs::read_to_string(path).map_err(|e| RobotError::Read {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        Robot::from_urdf(&text, &path.display().to_string(), options)
    }

    /// A model from URDF text with the default grasp frames; `path` only names it in errors.
    pub fn from_urdf_str(text: &str, path: &str) -> Result<Robot, RobotError> {
        Robot::from_urdf(text, path, &LoadOptions::default())
    }

    /// A model from URDF text, in stages: parse; the link graph (one tree); the grasp links;
    /// the joints off the path between them held rigid; links with their shapes and capsules;
    /// the climbing joints; the trees rooted at each grasp link, rigid groups and the IK.
    pub fn from_urdf(text: &str, path: &str, options: &LoadOptions) -> Result<Robot, RobotError> {
        let model_err = |message: String| RobotError::Model {
            path: path.into(),
            message,
        };
        let mut urdf = urdf_rs::read_from_string(text).map_err(|e| RobotError::Read {
            path: path.into(),
            message: e.to_string(),
        })?;
        let graph = LinkGraph::new(&urdf).map_err(model_err)?;
        let [g1, g2] = grasp_links(&urdf, &options.config.grasp_frames).map_err(model_err)?;
        let held = hold_joints_off_path(&mut urdf, &graph, [g1, g2], &options.config.hold)
            .map_err(model_err)?;
        let mut links = urdf
            .links
            .iter()
            .map(|l| link_info(l, &options.meshes).map_err(model_err))
            .collect::<Result<Vec<_>, _>>()?;
        let (joints, tree_joints) = tree_joints(&urdf, &graph).map_err(model_err)?;
        let trees = [
            RootedTree::new(links.len(), &tree_joints, g1),
            RootedTree::new(links.len(), &tree_joints, g2),
        ];
        let adjacent_groups = rigid_groups(&mut links, &tree_joints);
        let (analytic, kind, dims) = solvers(&trees, &links, &joints, g2).map_err(model_err)?;
        let swing_chains = [trees[0].chain(g2), trees[1].chain(g1)];
        let numeric = numik::NumericIk::new(swing_chains[0].clone(), &joints);
        Ok(Robot {
            name: urdf.name.clone(),
            kind,
            dims,
            urdf,
            urdf_text: text.to_string(),
            joints,
            held,
            links,
            grasp_links: [g1, g2],
            swing_chains,
            trees,
            adjacent_groups,
            analytic,
            numeric,
            self_clearances: OnceLock::new(),
        })
    }

    /// Number of actuated joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Index of a link by URDF name.
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// The grasp link of a gripper.
    pub fn grasp_link(&self, g: Gripper) -> usize {
        self.grasp_links[gi(g)]
    }

    /// The cache of `collision::structural::proven_self_clearance`.
    pub(crate) fn self_clearances(&self) -> &OnceLock<Vec<f64>> {
        &self.self_clearances
    }

    /// Whether two rigid groups are joined directly by a joint (or are the same group).
    pub fn groups_adjacent(&self, a: usize, b: usize) -> bool {
        a == b || self.adjacent_groups.contains(&(a.min(b), a.max(b)))
    }

    /// Forward kinematics of every link frame (original URDF frames), expressed in the base
    /// gripper's grasp frame, indexed like `self.links`. `q` in URDF joint order.
    pub fn link_poses(&self, base: Gripper, q: &[f64]) -> Vec<Isometry3<f64>> {
        let mut out = vec![Isometry3::identity(); self.links.len()];
        self.link_poses_into(base, q, &mut out);
        out
    }

    /// `link_poses` into a caller-owned buffer of `links.len()` poses (no allocation).
    pub fn link_poses_into(&self, base: Gripper, q: &[f64], out: &mut [Isometry3<f64>]) {
        self.trees[gi(base)].poses_into(q, out);
    }

    /// The swinging gripper's grasp frame in the base gripper's grasp frame.
    pub fn swing_pose(&self, base: Gripper, q: &[f64]) -> Isometry3<f64> {
        self.swing_chains[gi(base)].pose(q)
    }

    /// The forward kinematics of the swinging gripper's grasp frame from `base`'s.
    pub fn swing_chain(&self, base: Gripper) -> &TreeChain {
        &self.swing_chains[gi(base)]
    }

    /// Every IK solution within joint limits for the swinging gripper's grasp frame at
    /// `target` (in the base grasp frame). For a g2 base this is the g1-base IK of the
    /// inverted transform: the same joints, seen from the other end.
    pub fn ik(&self, base: Gripper, target: &Isometry3<f64>, out: &mut IkSolutions) {
        let t = match base {
            Gripper::G1 => *target,
            Gripper::G2 => target.inverse(),
        };
        match &self.analytic {
            Some(ik) => ik.solve(&t, &self.joints, out),
            None => self.numeric.solve(&t, &self.joints, out),
        }
    }

    /// Every solution the numerical IK finds (see [`Robot::ik`]), also where the analytic IK
    /// applies: for comparing the two.
    pub fn ik_numeric(&self, base: Gripper, target: &Isometry3<f64>) -> Vec<Vec<f64>> {
        let t = match base {
            Gripper::G1 => *target,
            Gripper::G2 => target.inverse(),
        };
        let mut s = IkSolutions::default();
        self.numeric.solve(&t, &self.joints, &mut s);
        s.iter().map(|q| q.to_vec()).collect()
    }

    /// Whether the IK is analytic (Climbot-5D's or -6D's chain) rather than numerical.
    pub fn has_analytic_ik(&self) -> bool {
        self.analytic.is_some()
    }

    /// The IK solution nearest `near` (see [`ik::IkModel::solve_nearest`]).
    pub fn ik_nearest(
        &self,
        base: Gripper,
        target: &Isometry3<f64>,
        near: &[f64],
    ) -> Option<[f64; MAX_DOF]> {
        let t = match base {
            Gripper::G1 => *target,
            Gripper::G2 => target.inverse(),
        };
        match &self.analytic {
            Some(ik) => ik.solve_nearest(&t, &self.joints, near),
            None => self.numeric.solve_nearest(&t, &self.joints, near),
        }
    }

    /// IK solutions as vectors (convenience for non-hot paths).
    pub fn ik_all(&self, base: Gripper, target: &Isometry3<f64>) -> Vec<Vec<f64>> {
        let mut s = IkSolutions::default();
        self.ik(base, target, &mut s);
        s.iter().map(|q| q[..self.dof()].to_vec()).collect()
    }

    /// The joint of `q` nearest its URDF position limit, and how far from it (rad).
    pub fn nearest_limit(&self, q: &[f64]) -> (usize, f64) {
        self.joints
            .iter()
            .zip(q)
            .map(|(j, v)| (v - j.lower).min(j.upper - v))
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap_or((0, f64::INFINITY))
    }

    /// Whether `q` is within the URDF position limits.
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.iter()
            .zip(&self.joints)
            .all(|(v, j)| *v >= j.lower && *v <= j.upper)
    }

    /// The URDF re-rooted at the base gripper's grasp link, for simulators that need the
    /// base as the tree root (joint names and coordinates unchanged), with its link tree.
    pub fn rerooted_urdf(&self, base: Gripper) -> RerootedUrdf {
        RerootedUrdf::new(&self.urdf, &self.trees[gi(base)])
    }

    /// For each joint j, a bound R_j on how far any collision-capsule point beyond j (seen
    /// from `base`) can be from j's axis, so a joint move Δq sweeps no point further than
    /// Σ |Δq_j|·R_j.
    pub fn joint_sweep_radii(&self, base: Gripper) -> [f64; MAX_DOF] {
        let mut radii = [0.0f64; MAX_DOF];
        for per_link in self.link_joint_radii(base) {
            for (r, l) in radii.iter_mut().zip(per_link) {
                *r = r.max(l);
            }
        }
        radii
    }

    /// Per link L and joint j: a bound R_j(L) on the distance of L's capsule points from j's
    /// axis when j lies between the base and L (zero otherwise), so L moves at most
    /// Σ |Δq_j|·R_j(L). Measured along the straight zero configuration: chain distance along
    /// the axis plus the lateral offset bounds the distance in every configuration.
    pub fn link_joint_radii(&self, base: Gripper) -> Vec<[f64; MAX_DOF]> {
        self.joint_radii(base, true)
    }

    /// [`Self::link_joint_radii`] for the capsules' segments (what a segment–segment
    /// clearance moves with; the radii ride along), the motion rates of the collision
    /// checker's conservative advancement.
    pub fn link_segment_rates(&self, base: Gripper) -> Vec<[f64; MAX_DOF]> {
        self.joint_radii(base, false)
    }

    /// Where no moving joint lies between j and L, j's axis is fixed in L's frame and the
    /// largest distance of L's segment ends from it is exact in every configuration (zero for
    /// a link turning about its own axis); otherwise the chain bound above. `surface` adds
    /// the capsule radius (any point of the capsule, not only of its segment).
    fn joint_radii(&self, base: Gripper, surface: bool) -> Vec<[f64; MAX_DOF]> {
        let tree = &self.trees[gi(base)];
        let zero = vec![0.0; self.dof()];
        let poses = self.link_poses(base, &zero);
        let mut screws = [JointScrew::default(); MAX_DOF];
        self.joint_screws_into(base, &poses, &mut screws);
        let chains = self.link_chains(base);
        let mut radii = vec![[0.0; MAX_DOF]; self.links.len()];
        for (link, _, edge, _) in &tree.order {
            let (tree::Edge::Forward { joint, .. } | tree::Edge::Reversed { joint, .. }) = edge
            else {
                continue;
            };
            let joint = *joint;
            // A distance from the axis, whatever its sign.
            let JointScrew { pivot, axis: dir } = screws[joint];
            // Every link in the subtree below `link`.
            let mut beyond = vec![false; self.links.len()];
            beyond[*link] = true;
            for (l, p, ..) in &tree.order {
                if beyond[*p] {
                    beyond[*l] = true;
                }
            }
            let rigid_group = self.links[*link].group;
            let off_axis = |v: Vector3<f64>| (v - dir * v.dot(&dir)).norm();
            // The chain distance of a point `v` away: along the axis plus the lateral offset.
            let chain_of = |v: Vector3<f64>| v.z.abs() + (v.x * v.x + v.y * v.y).sqrt();
            for (i, l) in self.links.iter().enumerate().filter(|(i, _)| beyond[*i]) {
                let rigid = l.group == rigid_group;
                // The next moving joint toward link i: its pivot is fixed relative to this
                // axis, so a point's distance from the axis is at most the pivot's plus the
                // point's chain distance from that pivot (tighter where the pivot lies on
                // the axis, as t1's on i1's).
                let next = chains[i]
                    .iter()
                    .position(|&j| j == joint)
                    .and_then(|k| chains[i].get(k + 1))
                    .map(|&k| screws[k].pivot);
                let mut r: f64 = 0.0;
                for c in &l.capsules {
                    let w = c.transformed(&poses[i]);
                    let extra = if surface { w.radius } else { 0.0 };
                    for e in [w.a, w.b] {
                        let d = e.coords - pivot;
                        let chain = chain_of(d);
                        let from_axis = if rigid {
                            off_axis(d)
                        } else {
                            next.map_or(chain, |p| off_axis(p - pivot) + chain_of(e.coords - p))
                        };
                        r = r.max(chain.min(from_axis) + extra);
                    }
                }
                radii[i][joint] = r;
            }
        }
        radii
    }

    /// Per link, the moving joints between the base and it, nearest the base first.
    pub fn link_chains(&self, base: Gripper) -> Vec<Vec<usize>> {
        let tree = &self.trees[gi(base)];
        let mut chains = vec![Vec::new(); self.links.len()];
        for (link, parent, edge, _) in &tree.order {
            let mut chain = chains[*parent].clone();
            if let tree::Edge::Forward { joint, .. } | tree::Edge::Reversed { joint, .. } = edge {
                chain.push(*joint);
            }
            chains[*link] = chain;
        }
        chains
    }

    /// Every joint's screw at the link poses `poses` (from [`Self::link_poses_into`] with the
    /// same `base`): a point on its axis and the axis, signed so that a point p beyond the
    /// joint (seen from `base`) moves at `Δq_j · axis × (p − pivot)`.
    pub fn joint_screws_into(
        &self,
        base: Gripper,
        poses: &[Isometry3<f64>],
        out: &mut [JointScrew; MAX_DOF],
    ) {
        for (link, parent, edge, _) in &self.trees[gi(base)].order {
            let (joint, frame, axis, sign) = match edge {
                tree::Edge::Forward { joint, axis, .. } => (*joint, &poses[*link], axis, 1.0),
                tree::Edge::Reversed { joint, axis, .. } => (*joint, &poses[*parent], axis, -1.0),
                _ => continue,
            };
            out[joint] = JointScrew {
                pivot: frame.translation.vector,
                axis: frame.rotation * axis.into_inner() * sign,
            };
        }
    }

    /// The centre of the simplified reach sphere in the base frame (eq. 8–9: (0, 0, l1)).
    pub fn reach_centre(&self) -> Point3<f64> {
        Point3::new(0.0, 0.0, self.dims.l1)
    }
}

/// A revolute joint's axis at one configuration: a point on it and its signed unit direction
/// (see [`Robot::joint_screws_into`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct JointScrew {
    pub pivot: Vector3<f64>,
    pub axis: Vector3<f64>,
}

/// The nearest of several configurations to `reference` (largest joint difference).
pub fn nearest<'a>(
    solutions: impl IntoIterator<Item = &'a [f64]>,
    reference: &[f64],
) -> Option<&'a [f64]> {
    solutions.into_iter().min_by(|a, b| {
        let da = joint_distance_inf(a, reference);
        let db = joint_distance_inf(b, reference);
        da.total_cmp(&db)
    })
}

/// The grasp angles γ (eq. 3, world-file convention) at which a 5-DoF robot (I–T–T–T–I) can
/// hold a foothold at `p` whose grasp x axis is `n`, with its base grasp frame at `base` (all
/// in {W}). Its T-joint axes stay normal to one plane through the base z axis, so the
/// swinging gripper's approach axis z lies in the plane through that axis and `p`; with z ⟂ n
/// that leaves z = ±n × (z_B × (p − o_B)): two γ half a turn apart. `None` where the plane is
/// undefined (`p` on the base z axis) or n is normal to it (a pole parallel to the T-joint
/// axes, where every γ keeps z in the plane).
pub fn planar_grasp_gammas(
    base: &Isometry3<f64>,
    p: &Point3<f64>,
    n: &Unit<Vector3<f64>>,
) -> Option<[f64; 2]> {
    let normal = (base.rotation * Vector3::z()).cross(&(p - Point3::from(base.translation.vector)));
    let z = n.cross(&normal).try_normalize(1e-9)?;
    let r0 = crate::world::grasp_rotation(n, 0.0);
    let gamma = (-z.dot(&(r0 * Vector3::y()))).atan2(z.dot(&(r0 * Vector3::z())));
    Some([gamma, gamma + std::f64::consts::PI])
}

impl Robot {
    /// For a 5-DoF robot, the γ of [`planar_grasp_gammas`] (degrees in (−180, 180]) at which
    /// it reaches the foothold whose grasp frame is `foothold`, from its base at `base_frame`
    /// (both in {W}); empty for a 6-DoF robot, which reaches a foothold at a range of γ.
    pub fn reaching_gammas_deg(
        &self,
        base: Gripper,
        base_frame: &Isometry3<f64>,
        foothold: &Isometry3<f64>,
    ) -> Vec<f64> {
        if self.dof() != 5 {
            return Vec::new();
        }
        let p = Point3::from(foothold.translation.vector);
        let n = Unit::new_normalize(foothold.rotation * Vector3::x());
        planar_grasp_gammas(base_frame, &p, &n)
            .into_iter()
            .flatten()
            .filter(|&g| {
                let target = base_frame.inverse() * crate::world::grasp_frame(&p, &n, g);
                !self.ik_all(base, &target).is_empty()
            })
            .map(|g| 180.0 - (180.0 - g.to_degrees()).rem_euclid(360.0))
            .collect()
    }
}

/// "from this base it is reached at gamma_deg = …" for [`Robot::reaching_gammas_deg`], or
/// `None` where there is no such γ: the hint of `check` and of the planner's error.
pub fn reached_at_gammas_text(gammas_deg: &[f64]) -> Option<String> {
    let listed: Vec<String> = gammas_deg.iter().map(|g| format!("{g:.3}")).collect();
    (!listed.is_empty()).then(|| {
        format!(
            "from this base it is reached at gamma_deg = {}",
            listed.join(" or ")
        )
    })
}

/// max |a_i − b_i|
pub fn joint_distance_inf(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}
