//! Building the scene of one step, stage by stage: the physics world, the robot's bodies from
//! its re-rooted URDF (one compound collider each), its joints (one multibody with motors),
//! the poles, the collision filter, and last the multibody's settled dof layout. The rapier
//! objects are inserted in this order, so the scene is the same on every run.

use super::super::clearance::ClearanceModel;
use super::super::contacts::Owner;
use super::super::convert::to_pose;
use super::super::inertia::mass_properties;
use super::super::{SimConfig, SimError};
use super::{BodySlot, JointLimits, JointSlot, Simulation};
use crate::robot::capsule::Shape;
use crate::robot::{RerootedUrdf, Robot};
use crate::world::{Gripper, Pole, PoleShape};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLinkHandle, UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use std::collections::HashMap;
use std::path::Path;

/// The robot's rigid bodies as inserted, with what the later stages need of them.
struct RobotBodies {
    bodies: Vec<BodySlot>,
    /// Per body, the URDF link it was built from.
    body_links: Vec<usize>,
    /// Per body, the owner of its collider.
    owners: HashMap<ColliderHandle, Owner>,
    /// Every collision shape with its body and its pose in the body frame.
    colliders: Vec<(usize, SharedShape, Pose)>,
    /// The body of the base gripper.
    base_body: usize,
}

/// The moving joints in URDF order, driven by motors of one multibody.
struct Motors {
    joints: Vec<JointSlot>,
    limits: Vec<JointLimits>,
    multibody: MultibodyJointHandle,
}

impl Simulation {
    /// The scene of `robot` with gripper `base`'s grasp frame at `base_frame` and every joint
    /// at 0, among `poles`. `held_pole` (index into `poles`) is the pole the base gripper
    /// holds: the only pair exempt from contact reporting.
    pub(in crate::sim) fn build(
        robot: &Robot,
        base: Gripper,
        poles: &[Pole],
        base_frame: Isometry3<f64>,
        held_pole: Option<usize>,
        cfg: &SimConfig,
    ) -> Result<Simulation, SimError> {
        cfg.validate()?;
        if held_pole.is_some_and(|p| p >= poles.len()) {
            return Err(SimError::Model("held pole index out of range".into()));
        }
        let model = robot.rerooted_urdf(base);
        let base_link = robot.grasp_link(base);
        let root_world = base_frame * model.zero[base_link].inverse();
        let mut pipeline = physics_world(cfg);
        let (
            RobotBodies {
                bodies,
                body_links,
                mut owners,
                colliders,
                base_body,
            },
            motors,
        ) = insert_robot(&mut pipeline, robot, &model, &root_world, base_link, cfg)?;
        let pole_colliders = insert_poles(&mut pipeline, poles, &mut owners);
        let links = reported_links(robot, &model, &bodies, &body_links)?;
        let swing_link = robot.grasp_link(base.other());
        let swing_chain = robot.swing_chain(base).clone();
        let adjacent = body_adjacency(robot, &bodies);
        let in_base: Vec<bool> = bodies
            .iter()
            .map(|b| b.group == bodies[base_body].group)
            .collect();
        set_collision_groups(&mut pipeline, &owners, &adjacent, &in_base, held_pole);
        let clearance = ClearanceModel::new(
            colliders,
            pole_colliders,
            &adjacent,
            &in_base,
            held_pole,
            cfg.clearance_margin,
        )
        .with_tolerance(cfg.clearance_tolerance);
        let mut sim = Simulation {
            pipeline,
            mb_handle: motors.multibody,
            joints: motors.joints,
            limits: motors.limits,
            bodies,
            links,
            link_names: robot.links.iter().map(|l| l.name.clone()).collect(),
            swing_link,
            root_world,
            swing_chain,
            poles: poles.iter().map(|p| p.id.clone()).collect(),
            owners,
            adjacent,
            base_body,
            held_pole,
            clearance,
            cfg: cfg.clone(),
            time: 0.0,
            contacts: Vec::new(),
            near_misses: Vec::new(),
            started_events: 0,
            motor_q: Vec::new(),
            motor_qd: Vec::new(),
        };
        sim.settle_multibody()?;
        let zeros = vec![0.0; sim.joints.len()];
        sim.set_configuration(&zeros)?;
        Ok(sim)
    }

    /// A fresh multibody believes its root is free (6 dofs) until forward kinematics sees
    /// the fixed root body: settle it first, then read the joints' dof offsets and give each
    /// dof its URDF damping and friction.
    fn settle_multibody(&mut self) -> Result<(), SimError> {
        let pipeline = &mut self.pipeline;
        if let Some((mb, _)) = pipeline.multibody_joints.get_mut(self.mb_handle) {
            mb.forward_kinematics(&pipeline.bodies, true);
        }
        let (mb, _) = self
            .pipeline
            .multibody_joints
            .get(self.mb_handle)
            .ok_or_else(|| SimError::Model("multibody vanished".into()))?;
        let ids: Vec<usize> = self
            .joints
            .iter()
            .map(|j| {
                mb.link(j.link_id)
                    .map(|l| l.assembly_id())
                    .unwrap_or(usize::MAX)
            })
            .collect();
        if ids.iter().any(|&a| a >= mb.ndofs()) {
            return Err(SimError::Model("joint dof outside the multibody".into()));
        }
        for (j, a) in self.joints.iter_mut().zip(ids) {
            j.assembly_id = a;
        }
        let dynamics: Vec<(usize, f32, f32)> = self
            .joints
            .iter()
            .map(|j| (j.assembly_id, j.damping as f32, j.friction as f32))
            .collect();
        let (mb, _) = self.multibody_mut();
        for (dof, damping, friction) in dynamics {
            mb.damping_mut()[dof] = damping;
            mb.frictions_mut()[dof] = friction;
        }
        Ok(())
    }
}

/// The physics world: gravity along −z, the configured step, solver iterations and
/// prediction distance.
fn physics_world(cfg: &SimConfig) -> PhysicsWorld {
    let mut pipeline = PhysicsWorld {
        gravity: Vector::new(0.0, 0.0, -9.81),
        ..PhysicsWorld::default()
    };
    let ip = &mut pipeline.integration_parameters;
    ip.dt = cfg.dt as f32;
    ip.num_solver_iterations = cfg.solver_iterations;
    // Recycled pairs keep last update's contact distances; the CONTACT test needs fresh ones.
    ip.contact_recycling = false;
    ip.normalized_prediction_distance = cfg.prediction_distance as f32;
    pipeline
}

/// The robot from the re-rooted URDF: its bodies ([`insert_robot_bodies`]) and its joints
/// as one multibody ([`motor_joints`]).
fn insert_robot(
    pipeline: &mut PhysicsWorld,
    robot: &Robot,
    model: &RerootedUrdf,
    root_world: &Isometry3<f64>,
    base_link: usize,
    cfg: &SimConfig,
) -> Result<(RobotBodies, Motors), SimError> {
    let loaded = load_urdf(model, root_world);
    let handles = loaded.robot.insert_using_multibody_joints(
        &mut pipeline.bodies,
        &mut pipeline.colliders,
        &mut pipeline.multibody_joints,
        UrdfMultibodyOptions::empty(),
    );
    let bodies = insert_robot_bodies(
        pipeline,
        &handles.links,
        loaded.body_links,
        robot,
        model,
        base_link,
    )?;
    let joint_handles: Vec<_> = handles.joints.iter().map(|j| j.joint).collect();
    let motors = motor_joints(
        pipeline,
        robot,
        model,
        &loaded.joint_sources,
        &joint_handles,
        cfg,
    )?;
    Ok((bodies, motors))
}

/// The robot as rapier3d-urdf reads it, before insertion.
struct LoadedUrdf {
    robot: UrdfRobot,
    /// Per rapier body, the URDF link it is built from.
    body_links: Vec<usize>,
    /// Per rapier joint, the URDF joint it is built from.
    joint_sources: Vec<usize>,
}

/// rapier3d-urdf's robot from the re-rooted URDF, its root fixed, every body at its
/// zero-configuration world pose (`root_world` · zero frame) with the URDF's mass properties.
fn load_urdf(model: &RerootedUrdf, root_world: &Isometry3<f64>) -> LoadedUrdf {
    let options = UrdfLoaderOptions {
        make_roots_fixed: true,
        // Set below from the URDF by `inertia::mass_properties` (see there why).
        apply_imported_mass_props: false,
        // A sleeping multibody ignores new motor targets.
        rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
        collider_blueprint: ColliderBuilder::default()
            .density(0.0)
            .active_events(ActiveEvents::COLLISION_EVENTS | ActiveEvents::CONTACT_FORCE_EVENTS),
        ..UrdfLoaderOptions::default()
    };
    // Meshes are added by `insert_robot_bodies` as their convex hulls, read once with the
    // robot (rapier3d-urdf would read the files again, at every step's scene).
    let mut urdf = model.urdf.clone();
    for link in &mut urdf.links {
        link.collision
            .retain(|c| !matches!(c.geometry, urdf_rs::Geometry::Mesh { .. }));
    }
    let mut urdf_robot = UrdfRobot::from_robot(&urdf, options, Path::new("."));
    // The joint limits are the plan's to keep: `verify` fails a plan with a sample outside
    // them (see `JointLimits`). Within them rapier's limit constraints are inert but cost an
    // LU solve per joint per step, so they are not given to rapier.
    for joint in &mut urdf_robot.joints {
        joint.joint.limit_axes = JointAxesMask::empty();
    }
    // Poses from the URDF: rapier3d-urdf drops the offset of a squeezed empty root.
    for link in &mut urdf_robot.links {
        let t = link.urdf_link_index;
        link.body
            .set_position(to_pose(&(root_world * model.zero[t])), false);
        link.body
            .set_additional_mass_properties(mass_properties(&model.urdf.links[t].inertial), false);
    }
    LoadedUrdf {
        body_links: urdf_robot.links.iter().map(|l| l.urdf_link_index).collect(),
        joint_sources: urdf_robot
            .joints
            .iter()
            .map(|j| j.source_urdf_joint_index())
            .collect(),
        robot: urdf_robot,
    }
}

/// One compound collider per body in place of rapier3d-urdf's one collider per shape: the
/// same shapes and each collision mesh's convex hull, with less broad-phase and AABB work. A compound against a compound (the
/// poles' pieces are compounds too) rejects a pair by its parts' cached boxes, where parry's
/// compound–shape pair recomputes the shape's box every step. The base gripper's bodies are
/// fixed like the poles, so their fixed–fixed pairs are enabled.
fn insert_robot_bodies(
    pipeline: &mut PhysicsWorld,
    links: &[UrdfLinkHandle],
    body_links: Vec<usize>,
    robot: &Robot,
    model: &RerootedUrdf,
    base_link: usize,
) -> Result<RobotBodies, SimError> {
    let base_group = robot.links[base_link].group;
    let mut out = RobotBodies {
        bodies: Vec::new(),
        body_links,
        owners: HashMap::new(),
        colliders: Vec::new(),
        base_body: 0,
    };
    for (k, lh) in links.iter().enumerate() {
        let t = out.body_links[k];
        let group = robot.links[t].group;
        let mut parts = Vec::new();
        for ch in &lh.colliders {
            let co = &pipeline.colliders[ch.handle];
            let local = co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            out.colliders.push((k, co.shared_shape().clone(), local));
            parts.push((local, co.shared_shape().clone()));
        }
        for (shape, local) in mesh_hulls(robot, model, t)? {
            out.colliders.push((k, shape.clone(), local));
            parts.push((local, shape));
        }
        if !parts.is_empty() {
            for ch in &lh.colliders {
                pipeline.colliders.remove(
                    ch.handle,
                    &mut pipeline.islands,
                    &mut pipeline.bodies,
                    &mut pipeline.soft_bodies,
                    false,
                );
            }
            let co = ColliderBuilder::compound(parts)
                .density(0.0)
                .active_events(ActiveEvents::COLLISION_EVENTS | ActiveEvents::CONTACT_FORCE_EVENTS)
                .build();
            let h = pipeline
                .colliders
                .insert_with_parent(co, lh.body, &mut pipeline.bodies);
            out.owners.insert(h, Owner::Body(k));
            if group == base_group {
                pipeline.colliders[h].set_active_collision_types(
                    ActiveCollisionTypes::default() | ActiveCollisionTypes::FIXED_FIXED,
                );
            }
        }
        out.bodies.push(BodySlot {
            name: robot.links[t].name.clone(),
            handle: lh.body,
            group,
        });
    }
    out.base_body = out
        .bodies
        .iter()
        .position(|b| b.group == base_group)
        .ok_or_else(|| SimError::Model("the base gripper has no rigid body".into()))?;
    if !pipeline.bodies[out.bodies[out.base_body].handle].is_fixed() {
        return Err(SimError::Model(format!(
            "the URDF must be rooted at the base gripper (`{}`)",
            robot.links[base_link].name
        )));
    }
    Ok(out)
}

/// The convex hulls of link `t`'s collision meshes, each with its pose in the link's body
/// (its re-rooted frame: URDF frame · offset, so a URDF-frame pose is offset⁻¹ · origin).
fn mesh_hulls(
    robot: &Robot,
    model: &RerootedUrdf,
    t: usize,
) -> Result<Vec<(SharedShape, Pose)>, SimError> {
    let link = &robot.links[t];
    link.shapes
        .iter()
        .filter_map(|(shape, origin)| match shape {
            Shape::Mesh(mesh) => Some((mesh, origin)),
            _ => None,
        })
        .map(|(mesh, origin)| {
            let points: Vec<Vector> = mesh
                .hull
                .iter()
                .map(|p| Vector::new(p.x as f32, p.y as f32, p.z as f32))
                .collect();
            let hull = SharedShape::convex_hull(&points).ok_or_else(|| {
                SimError::Model(format!(
                    "link `{}`: no convex hull of mesh {}",
                    link.name, mesh.filename
                ))
            })?;
            Ok((hull, to_pose(&(model.offsets[t].inverse() * origin))))
        })
        .collect()
}

/// The robot's moving joints in URDF order as rapier built them: each a 1-dof link of one
/// multibody, with its URDF effort limit (times the configured scale), damping, friction and
/// position limits (validated when the robot was loaded).
fn motor_joints(
    pipeline: &PhysicsWorld,
    robot: &Robot,
    model: &RerootedUrdf,
    joint_sources: &[usize],
    joint_handles: &[Option<MultibodyJointHandle>],
    cfg: &SimConfig,
) -> Result<Motors, SimError> {
    let mut joints = Vec::new();
    let mut limits = Vec::new();
    let mut multibody = None;
    for joint in &robot.joints {
        let name = &joint.name;
        let k = joint_sources
            .iter()
            .position(|&src| {
                let j = &model.urdf.joints[src];
                &j.name == name && j.joint_type != urdf_rs::JointType::Fixed
            })
            .ok_or_else(|| SimError::Model(format!("no moving joint `{name}` in the URDF")))?;
        let handle = joint_handles[k]
            .ok_or_else(|| SimError::Model(format!("joint `{name}` closes a loop")))?;
        let (mb, link_id) = pipeline
            .multibody_joints
            .get(handle)
            .ok_or_else(|| SimError::Model(format!("joint `{name}` is not in a multibody")))?;
        let link = mb
            .link(link_id)
            .ok_or_else(|| SimError::Model(name.clone()))?;
        if link.joint().ndofs() != 1 {
            return Err(SimError::Model(format!(
                "joint `{name}` is not a 1-dof joint"
            )));
        }
        // rapier gives every multibody dof a damping of 0.1 N·m·s/rad unless told: the
        // URDF's `<dynamics damping>` and `friction` (none: 0) are what the robot has.
        joints.push(JointSlot {
            link_id,
            assembly_id: 0,
            effort: joint.effort * cfg.effort_scale,
            damping: joint.damping,
            friction: joint.friction,
        });
        limits.push(JointLimits {
            name: name.clone(),
            lower: joint.lower,
            upper: joint.upper,
            velocity: joint.velocity,
        });
        multibody = Some(handle);
    }
    let multibody =
        multibody.ok_or_else(|| SimError::Model("the robot has no moving joint".into()))?;
    Ok(Motors {
        joints,
        limits,
        multibody,
    })
}

/// The rapier shape of a length `2 half_length` of `pole` whose section frame (x = pole axis)
/// is `frame`, and the shape's pose: a cylinder (axis local y, turned onto x by Rz(−π/2)) or
/// a cuboid with half extents (half_length, s/2, s/2) in the section frame.
fn pole_collider(
    pole: &Pole,
    frame: Isometry3<f64>,
    half_length: f64,
) -> (SharedShape, Isometry3<f64>) {
    match pole.shape {
        PoleShape::Cylinder => {
            let y_to_x =
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -std::f64::consts::FRAC_PI_2);
            let radius = pole.size / 2.0;
            (
                SharedShape::cylinder(half_length as f32, radius as f32),
                frame * y_to_x,
            )
        }
        PoleShape::Square => {
            let h = (pole.size / 2.0) as f32;
            (SharedShape::cuboid(half_length as f32, h, h), frame)
        }
    }
}

/// Every pole as fixed colliders placed by its solid frame, and per pole its whole shape and
/// pose (for the clearance model). rapier sees each pole as pieces of at most 0.4 m: a long
/// brace's one AABB would overlap most of the robot's bodies and make the narrow phase test
/// them every step. The pieces are the pole exactly, and contacts with any of them are the
/// pole's. Each is a compound of one shape (see [`insert_robot_bodies`] for why).
fn insert_poles(
    pipeline: &mut PhysicsWorld,
    poles: &[Pole],
    owners: &mut HashMap<ColliderHandle, Owner>,
) -> Vec<(usize, SharedShape, Pose)> {
    let mut whole = Vec::new();
    for (p, pole) in poles.iter().enumerate() {
        let frame = pole.solid_frame();
        let half_length = pole.length / 2.0;
        let pieces = (half_length / 0.2).ceil().max(1.0) as usize;
        let piece_half_length = half_length / pieces as f64;
        for i in 0..pieces {
            let along = -half_length + piece_half_length * (2 * i + 1) as f64;
            let (shape, pose) = pole_collider(
                pole,
                frame * Translation3::new(along, 0.0, 0.0),
                piece_half_length,
            );
            let h = pipeline.colliders.insert(
                ColliderBuilder::compound(vec![(Pose::IDENTITY, shape)])
                    .position(to_pose(&pose))
                    .build(),
            );
            owners.insert(h, Owner::Pole(p));
        }
        let (shape, pose) = pole_collider(pole, frame, half_length);
        whole.push((p, shape, to_pose(&pose)));
    }
    whole
}

/// Per URDF link, the body that carries it and the link frame in the body frame: its own
/// body, or the body of its rigid group (a link without a body of its own).
fn reported_links(
    robot: &Robot,
    model: &RerootedUrdf,
    bodies: &[BodySlot],
    body_links: &[usize],
) -> Result<Vec<(usize, Isometry3<f64>)>, SimError> {
    robot
        .links
        .iter()
        .enumerate()
        .map(|(t, link)| {
            let k = (0..bodies.len())
                .find(|&k| body_links[k] == t)
                .or_else(|| (0..bodies.len()).find(|&k| bodies[k].group == link.group))
                .ok_or_else(|| {
                    SimError::Model(format!("link `{}` has no rigid body", link.name))
                })?;
            // URDF frame = re-rooted frame · offset⁻¹.
            let correction = model.offsets[t].inverse();
            Ok((
                k,
                model.zero[body_links[k]].inverse() * model.zero[t] * correction,
            ))
        })
        .collect()
}

/// `adjacent[a][b]`: bodies a and b are one rigid group or joined directly by a joint.
fn body_adjacency(robot: &Robot, bodies: &[BodySlot]) -> Vec<Vec<bool>> {
    bodies
        .iter()
        .map(|a| {
            bodies
                .iter()
                .map(|b| robot.groups_adjacent(a.group, b.group))
                .collect()
        })
        .collect()
}

/// Bodies past this many share the default groups (rapier then drops their adjacent pairs
/// itself, a little later): groups 4..32 are one body's each.
const MAX_BODY_GROUPS: usize = 28;

/// The collision group of body `k` (< [`MAX_BODY_GROUPS`]).
fn body_group(k: usize) -> Group {
    Group::from_bits_truncate(1 << (4 + k))
}

/// The collision filter: every robot collider and the held pole's get the groups of
/// [`collision_groups`].
fn set_collision_groups(
    pipeline: &mut PhysicsWorld,
    owners: &HashMap<ColliderHandle, Owner>,
    adjacent: &[Vec<bool>],
    in_base: &[bool],
    held_pole: Option<usize>,
) {
    for (&h, &owner) in owners {
        if let Some(groups) = collision_groups(owner, adjacent, |k| in_base[k], held_pole) {
            pipeline.colliders[h].set_collision_groups(groups);
        }
    }
}

/// The collision groups of a robot body or of the held pole (`None`: the default groups).
/// The base gripper and the pole it holds never form a narrow-phase pair (they are exempt
/// from contact reporting, and both are fixed): the held pole is in group 3 only and ignores
/// the base gripper's group, which ignores group 3. With at most [`MAX_BODY_GROUPS`] bodies,
/// body k is in `body_group(k)` only and ignores its neighbours' groups, so adjacent bodies
/// never form a pair either (rapier would test and drop each such pair every step); past
/// that, the base gripper's bodies are in group 2 and the others in the default groups.
fn collision_groups(
    owner: Owner,
    adjacent: &[Vec<bool>],
    in_base: impl Fn(usize) -> bool,
    held_pole: Option<usize>,
) -> Option<InteractionGroups> {
    let per_body = adjacent.len() <= MAX_BODY_GROUPS;
    let membership = |k: usize| match (per_body, in_base(k)) {
        (true, _) => body_group(k),
        (false, true) => Group::GROUP_2,
        (false, false) => Group::ALL,
    };
    let groups =
        |membership, filter| InteractionGroups::new(membership, filter, InteractionTestMode::And);
    match owner {
        Owner::Body(k) => {
            let mut filter = Group::ALL;
            if per_body {
                for (b, &adj) in adjacent[k].iter().enumerate() {
                    if adj && b != k {
                        filter -= body_group(b);
                    }
                }
            }
            if in_base(k) {
                filter -= Group::GROUP_3;
            }
            Some(groups(membership(k), filter))
        }
        Owner::Pole(p) if held_pole == Some(p) => {
            let base = (0..adjacent.len())
                .filter(|&k| in_base(k))
                .fold(Group::empty(), |g, k| g | membership(k));
            Some(groups(Group::GROUP_3, Group::ALL - base))
        }
        Owner::Pole(_) => None,
    }
}
