//! The rapier scene: the robot as one multibody rooted at the base gripper (fixed in the
//! world with its grasp frame on the base foothold), every pole a fixed collider of its true
//! shape, joint-position motors bounded by the URDF effort, and the per-step contact reading.

use super::clearance::{ClearanceModel, RunClearance};
use super::contacts::{Contact, EventLog, NearMiss, Other, Owner, classify};
use super::convert::{to_isometry, to_pose};
use super::model::{LinkChain, UrdfTree, mass_properties};
use super::{SimConfig, SimError};
use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};
use std::collections::HashMap;
use std::path::Path;

/// The robot as `sim` loads it: a URDF whose root link is the base gripper's rigid group
/// (e.g. `robot.rerooted_urdf(base)`), and the names it reports in.
#[derive(Clone, Debug)]
pub struct SimModel {
    pub urdf: urdf_rs::Robot,
    /// The base gripper's grasp frame (`g1_grasp` or `g2_grasp`), placed on the base foothold.
    pub base_grasp_link: String,
    /// The swinging gripper's grasp frame, whose tracking is measured.
    pub swing_grasp_link: String,
    /// Actuated joints in plan order (URDF order of the original file).
    pub joint_names: Vec<String>,
    /// Links reported by [`Simulation::link_poses_world`], in this order.
    pub link_names: Vec<String>,
    /// Per `link_names`: the link's reporting frame in the frame `urdf` gives it (identity
    /// unless re-rooting moved the frame).
    pub frame_corrections: Vec<Isometry3<f64>>,
}

/// A pole's cross-section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PoleSection {
    Cylinder { radius: f64 },
    Square { side: f64 },
}

/// A pole as a solid: `center` is the section frame (x = pole axis, y and z the square's
/// face normals) at the middle of the pole.
#[derive(Clone, Debug)]
pub struct PoleGeom {
    pub id: String,
    pub section: PoleSection,
    pub center: Isometry3<f64>,
    pub half_length: f64,
}

impl PoleGeom {
    /// The rapier shape and its pose: a cylinder (axis local y, turned onto x of the section
    /// frame by Rz(−π/2)) or a cuboid with half extents (L/2, s/2, s/2) in the section frame.
    fn collider(&self) -> (SharedShape, Isometry3<f64>) {
        match self.section {
            PoleSection::Cylinder { radius } => {
                let y_to_x = UnitQuaternion::from_axis_angle(
                    &Vector3::z_axis(),
                    -std::f64::consts::FRAC_PI_2,
                );
                (
                    SharedShape::cylinder(self.half_length as f32, radius as f32),
                    self.center * y_to_x,
                )
            }
            PoleSection::Square { side } => {
                let h = (side / 2.0) as f32;
                (
                    SharedShape::cuboid(self.half_length as f32, h, h),
                    self.center,
                )
            }
        }
    }
}

/// Bodies past this many share the default groups (rapier then drops their adjacent pairs
/// itself, a little later): groups 4..32 are one body's each.
const MAX_BODY_GROUPS: usize = 28;

/// The collision group of body `k` (< [`MAX_BODY_GROUPS`]).
fn body_group(k: usize) -> Group {
    Group::from_bits_truncate(1 << (4 + k))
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

struct JointSlot {
    link_id: usize,
    assembly_id: usize,
    effort: f64,
    /// The URDF's joint damping, N·m·s/rad.
    damping: f64,
    /// The URDF's joint (dry, Coulomb) friction, N·m.
    friction: f64,
}

/// A moving joint's URDF name and position limits (radians; ±∞ for a continuous joint).
#[derive(Clone, Debug, PartialEq)]
pub struct JointLimits {
    pub name: String,
    pub lower: f64,
    pub upper: f64,
}

/// A rigid body of the robot (one per non-empty URDF link).
pub(crate) struct BodySlot {
    pub name: String,
    pub handle: RigidBodyHandle,
    pub group: usize,
}

/// The physics scene of one step.
pub struct Simulation {
    pipeline: PhysicsWorld,
    mb_handle: MultibodyJointHandle,
    joints: Vec<JointSlot>,
    limits: Vec<JointLimits>,
    pub(crate) bodies: Vec<BodySlot>,
    /// Per reported link: (body index, body frame → link frame).
    links: Vec<(usize, Isometry3<f64>)>,
    link_names: Vec<String>,
    swing_link: usize,
    /// World pose of the root link, and the chain to the swinging gripper's body: the URDF
    /// model's swing pose at a planned q.
    root_world: Isometry3<f64>,
    swing_chain: LinkChain,
    pub(crate) poles: Vec<String>,
    owners: HashMap<ColliderHandle, Owner>,
    /// `adjacent[a][b]` over body groups.
    adjacent: Vec<Vec<bool>>,
    base_body: usize,
    held_pole: Option<usize>,
    clearance: ClearanceModel,
    cfg: SimConfig,
    time: f64,
    contacts: Vec<Contact>,
    near_misses: Vec<NearMiss>,
    started_events: usize,
}

impl Simulation {
    /// Builds the scene with the base grasp frame at `base_frame` and every joint at 0.
    /// `held_pole` (index into `poles`) is the pole the base gripper holds: the only pair
    /// exempt from contact reporting.
    pub fn from_model(
        model: &SimModel,
        poles: &[PoleGeom],
        base_frame: Isometry3<f64>,
        held_pole: Option<usize>,
        cfg: &SimConfig,
    ) -> Result<Simulation, SimError> {
        cfg.validate()?;
        let tree = UrdfTree::new(&model.urdf)?;
        let base_link = tree.link(&model.base_grasp_link)?;
        let root_world = base_frame * tree.zero[base_link].inverse();

        let options = UrdfLoaderOptions {
            make_roots_fixed: true,
            // Set below from the URDF by `model::mass_properties` (see there why).
            apply_imported_mass_props: false,
            // A sleeping multibody ignores new motor targets.
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .active_events(ActiveEvents::COLLISION_EVENTS | ActiveEvents::CONTACT_FORCE_EVENTS),
            ..UrdfLoaderOptions::default()
        };
        let mut urdf_robot = UrdfRobot::from_robot(&model.urdf, options, Path::new("."));
        // The joint limits are the plan's to keep: `verify` fails a plan with a sample outside
        // them (see `JointLimits`). Within them rapier's limit constraints are inert but cost
        // an LU solve per joint per step (callgrind, verify paper-5d/6d S1: −5 % instructions
        // without them, the same tracking to the last digit).
        for joint in &mut urdf_robot.joints {
            joint.joint.limit_axes = JointAxesMask::empty();
        }
        // Every body at its true zero-configuration world pose (rapier3d-urdf drops the
        // offset of a squeezed empty root, so the poses are set here, from the URDF).
        let body_links: Vec<usize> = urdf_robot.links.iter().map(|l| l.urdf_link_index).collect();
        for (link, &t) in urdf_robot.links.iter_mut().zip(&body_links) {
            link.body
                .set_position(to_pose(&(root_world * tree.zero[t])), false);
            link.body.set_additional_mass_properties(
                mass_properties(&model.urdf.links[t].inertial),
                false,
            );
        }
        let joint_info: Vec<(String, bool)> = urdf_robot
            .joints
            .iter()
            .map(|j| {
                let src = &model.urdf.joints[j.source_urdf_joint_index()];
                (
                    src.name.clone(),
                    src.joint_type != urdf_rs::JointType::Fixed,
                )
            })
            .collect();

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

        let handles = urdf_robot.insert_using_multibody_joints(
            &mut pipeline.bodies,
            &mut pipeline.colliders,
            &mut pipeline.multibody_joints,
            UrdfMultibodyOptions::empty(),
        );

        let mut bodies = Vec::new();
        let mut owners = HashMap::new();
        let mut robot_colliders = Vec::new();
        for (k, lh) in handles.links.iter().enumerate() {
            let t = body_links[k];
            let group = tree.group[t];
            let mut parts = Vec::new();
            for ch in &lh.colliders {
                let co = &pipeline.colliders[ch.handle];
                let local = co.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
                robot_colliders.push((k, co.shared_shape().clone(), local));
                parts.push((local, co.shared_shape().clone()));
            }
            // One compound collider per body, even of one shape: the same shapes, less
            // broad-phase and AABB work for rapier (measured: ~10% of a Climbot-5D step). A
            // compound against a compound (the poles' pieces are compounds too) rejects a pair
            // by its parts' cached boxes, where parry's compound–shape pair computed the
            // shape's box by six support points every step (callgrind, verify paper-6d S1:
            // rapier 659 M → 630 M instructions; paper-5d 589 M → 569 M).
            let handles_k: Vec<ColliderHandle> = if !parts.is_empty() {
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
                    .active_events(
                        ActiveEvents::COLLISION_EVENTS | ActiveEvents::CONTACT_FORCE_EVENTS,
                    )
                    .build();
                vec![
                    pipeline
                        .colliders
                        .insert_with_parent(co, lh.body, &mut pipeline.bodies),
                ]
            } else {
                Vec::new() // a body without collision shapes
            };
            for h in handles_k {
                owners.insert(h, Owner::Body(k));
                let co = &mut pipeline.colliders[h];
                if group == tree.group[base_link] {
                    // The base gripper is fixed like the poles: fixed–fixed pairs must be seen.
                    co.set_active_collision_types(
                        ActiveCollisionTypes::default() | ActiveCollisionTypes::FIXED_FIXED,
                    );
                }
            }
            bodies.push(BodySlot {
                name: tree.names[t].clone(),
                handle: lh.body,
                group,
            });
        }
        let base_body = bodies
            .iter()
            .position(|b| b.group == tree.group[base_link])
            .ok_or_else(|| SimError::Model("the base gripper has no rigid body".into()))?;
        if !pipeline.bodies[bodies[base_body].handle].is_fixed() {
            return Err(SimError::Model(format!(
                "the URDF must be rooted at the base gripper (`{}`)",
                model.base_grasp_link
            )));
        }

        let mut joints = Vec::new();
        let mut limits = Vec::new();
        let mut mb_handle = None;
        for name in &model.joint_names {
            let k = joint_info
                .iter()
                .position(|(n, moving)| n == name && *moving)
                .ok_or_else(|| SimError::Model(format!("no moving joint `{name}` in the URDF")))?;
            let handle = handles.joints[k]
                .joint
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
            let urdf_joint = model.urdf.joints.iter().find(|j| &j.name == name);
            let effort = urdf_joint.map(|j| j.limit.effort).unwrap_or(0.0) * cfg.effort_scale;
            if effort.is_nan() || effort <= 0.0 {
                return Err(SimError::Model(format!(
                    "joint `{name}` has no effort limit"
                )));
            }
            // rapier gives every multibody dof a damping of 0.1 N·m·s/rad unless told: the
            // URDF's `<dynamics damping>` and `friction` (none: 0) are what the robot has.
            let dynamics = urdf_joint.and_then(|j| j.dynamics.as_ref());
            let damping = dynamics.map_or(0.0, |d| d.damping);
            let friction = dynamics.map_or(0.0, |d| d.friction);
            for (what, value) in [("damping", damping), ("friction", friction)] {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(SimError::Model(format!(
                        "joint `{name}` has a {what} of {value} (needs a finite value >= 0)"
                    )));
                }
            }
            joints.push(JointSlot {
                link_id,
                assembly_id: 0,
                effort,
                damping,
                friction,
            });
            let (lower, upper) = match urdf_joint {
                Some(j) if j.joint_type != urdf_rs::JointType::Continuous => {
                    (j.limit.lower, j.limit.upper)
                }
                _ => (f64::NEG_INFINITY, f64::INFINITY),
            };
            if lower.is_nan() || upper.is_nan() || lower > upper {
                return Err(SimError::Model(format!(
                    "joint `{name}` has no valid position limits"
                )));
            }
            limits.push(JointLimits {
                name: name.clone(),
                lower,
                upper,
            });
            mb_handle = Some(handle);
        }
        let mb_handle =
            mb_handle.ok_or_else(|| SimError::Model("the robot has no moving joint".into()))?;

        let mut pole_colliders = Vec::new();
        for (p, pole) in poles.iter().enumerate() {
            let (shape, pose) = pole.collider();
            let pose = to_pose(&pose);
            // rapier sees each pole as pieces of at most 0.4 m: a long brace's one AABB would
            // overlap most of the robot's bodies and make the narrow phase test them every
            // step (measured by callgrind on verify paper-6d S1: narrow phase 242 M → 147 M
            // instructions, the whole run −6 %; pieces of 0.2 m or 0.7 m do no better). The
            // pieces are the pole exactly, and contacts with any of them are the pole's. Each
            // is a compound of one shape (see the robot's compounds above for why).
            let pieces = (pole.half_length / 0.2).ceil().max(1.0) as usize;
            let piece = PoleGeom {
                half_length: pole.half_length / pieces as f64,
                ..pole.clone()
            };
            for i in 0..pieces {
                let along = -pole.half_length + piece.half_length * (2 * i + 1) as f64;
                let (ps, pp) = PoleGeom {
                    center: pole.center * nalgebra::Translation3::new(along, 0.0, 0.0),
                    ..piece.clone()
                }
                .collider();
                let h = pipeline.colliders.insert(
                    ColliderBuilder::compound(vec![(Pose::IDENTITY, ps)])
                        .position(to_pose(&pp))
                        .build(),
                );
                owners.insert(h, Owner::Pole(p));
            }
            pole_colliders.push((p, shape, pose));
        }

        // Reported link frames: the body of the link's rigid group, times a constant offset.
        let mut links = Vec::new();
        for (name, corr) in model.link_names.iter().zip(&model.frame_corrections) {
            let t = tree.link(name)?;
            let k = (0..bodies.len())
                .find(|&k| body_links[k] == t)
                .or_else(|| (0..bodies.len()).find(|&k| bodies[k].group == tree.group[t]))
                .ok_or_else(|| SimError::Model(format!("link `{name}` has no rigid body")))?;
            links.push((k, tree.zero[body_links[k]].inverse() * tree.zero[t] * corr));
        }
        if model.frame_corrections.len() != model.link_names.len() {
            return Err(SimError::Model(
                "one frame correction per link is needed".into(),
            ));
        }
        let swing_link = model
            .link_names
            .iter()
            .position(|n| n == &model.swing_grasp_link)
            .ok_or_else(|| SimError::Model(format!("no link `{}`", model.swing_grasp_link)))?;
        let swing_chain = LinkChain::new(
            &model.urdf,
            &tree,
            body_links[links[swing_link].0],
            &model.joint_names,
        )?;

        let mut adjacent = vec![vec![false; bodies.len()]; bodies.len()];
        for (a, row) in adjacent.iter_mut().enumerate() {
            for (b, cell) in row.iter_mut().enumerate() {
                *cell = tree.adjacent[bodies[a].group][bodies[b].group];
            }
        }
        if held_pole.is_some_and(|p| p >= poles.len()) {
            return Err(SimError::Model("held pole index out of range".into()));
        }
        let in_base = |k: usize| bodies[k].group == bodies[base_body].group;
        for (&h, &owner) in &owners {
            if let Some(groups) = collision_groups(owner, &adjacent, in_base, held_pole) {
                pipeline.colliders[h].set_collision_groups(groups);
            }
        }
        let clearance = ClearanceModel::new(
            robot_colliders,
            pole_colliders,
            &adjacent,
            &bodies
                .iter()
                .map(|b| b.group == bodies[base_body].group)
                .collect::<Vec<_>>(),
            held_pole,
            cfg.clearance_margin,
        )
        .with_tolerance(cfg.clearance_tolerance);
        let mut sim = Simulation {
            pipeline,
            mb_handle,
            joints,
            limits,
            bodies,
            links,
            link_names: model.link_names.clone(),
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
        };
        // A fresh multibody believes its root is free (6 dofs) until forward kinematics
        // sees the fixed root body: settle it first, then read the joints' dof offsets.
        let pipeline = &mut sim.pipeline;
        if let Some((mb, _)) = pipeline.multibody_joints.get_mut(sim.mb_handle) {
            mb.forward_kinematics(&pipeline.bodies, true);
        }
        let (mb, _) = sim
            .pipeline
            .multibody_joints
            .get(sim.mb_handle)
            .ok_or_else(|| SimError::Model("multibody vanished".into()))?;
        let ids: Vec<usize> = sim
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
        for (j, a) in sim.joints.iter_mut().zip(ids) {
            j.assembly_id = a;
        }
        let dynamics: Vec<(usize, f32, f32)> = sim
            .joints
            .iter()
            .map(|j| (j.assembly_id, j.damping as f32, j.friction as f32))
            .collect();
        let (mb, _) = sim.multibody_mut();
        for (dof, damping, friction) in dynamics {
            mb.damping_mut()[dof] = damping;
            mb.frictions_mut()[dof] = friction;
        }
        let zeros = vec![0.0; sim.joints.len()];
        sim.set_configuration(&zeros)?;
        Ok(sim)
    }

    fn multibody_mut(&mut self) -> (&mut Multibody, usize) {
        self.pipeline
            .multibody_joints
            .get_mut(self.mb_handle)
            .expect("the multibody handle is checked at construction")
    }

    fn multibody(&self) -> &Multibody {
        self.pipeline
            .multibody_joints
            .get(self.mb_handle)
            .expect("the multibody handle is checked at construction")
            .0
    }

    fn check_len(&self, v: &[f64]) -> Result<(), SimError> {
        if v.len() != self.joints.len() {
            return Err(SimError::Dimension {
                expected: self.joints.len(),
                got: v.len(),
            });
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(SimError::NotFinite);
        }
        Ok(())
    }

    /// Teleports the robot to `q` (URDF joint order) at rest: displacements q − q_now on the
    /// multibody coordinates, then forward kinematics onto the rigid bodies.
    pub fn set_configuration(&mut self, q: &[f64]) -> Result<(), SimError> {
        self.check_len(q)?;
        let now = self.joint_positions();
        let ndofs = self.multibody().ndofs();
        let mut disp = vec![0.0f32; ndofs];
        for (j, slot) in self.joints.iter().enumerate() {
            disp[slot.assembly_id] = (q[j] - now[j]) as f32;
        }
        let (mb, _) = self.multibody_mut();
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        let Simulation {
            pipeline,
            mb_handle,
            ..
        } = self;
        let (mb, _) = pipeline
            .multibody_joints
            .get_mut(*mb_handle)
            .expect("the multibody handle is checked at construction");
        mb.forward_kinematics(&pipeline.bodies, true);
        // `set_position` (unlike `update_rigid_bodies`) flags the move, so the next step's
        // collision detection sees the colliders at the new poses and not the old ones.
        for link in mb.links() {
            if let Some(rb) = pipeline.bodies.get_mut(link.rigid_body_handle()) {
                rb.set_position(*link.local_to_world(), true);
            }
        }
        for slot in &self.bodies {
            if let Some(rb) = pipeline.bodies.get_mut(slot.handle)
                && rb.is_dynamic()
            {
                rb.set_linvel(Vector::ZERO, true);
                rb.set_angvel(AngVector::ZERO, true);
            }
        }
        Ok(())
    }

    /// One physics step of `dt`: every joint motor driven to `q_target` with velocity
    /// feed-forward `qd_ff`, acceleration-based stiffness and damping, torque bounded by the
    /// URDF effort limit. Then reads this step's contacts from the narrow phase.
    pub fn step(&mut self, q_target: &[f64], qd_ff: &[f64]) -> Result<(), SimError> {
        self.check_len(q_target)?;
        self.check_len(qd_ff)?;
        let (k, c) = (self.cfg.stiffness as f32, self.cfg.damping as f32);
        let Simulation {
            pipeline,
            mb_handle,
            joints,
            ..
        } = self;
        let (mb, _) = pipeline
            .multibody_joints
            .get_mut(*mb_handle)
            .expect("the multibody handle is checked at construction");
        for (j, slot) in joints.iter().enumerate() {
            if let Some(link) = mb.link_mut(slot.link_id) {
                link.joint
                    .data
                    .set_motor(JointAxis::AngX, q_target[j] as f32, qd_ff[j] as f32, k, c)
                    .set_motor_max_force(JointAxis::AngX, slot.effort as f32);
            }
        }
        let log = EventLog::default();
        self.pipeline.step_with_events(&(), &log);
        self.time += self.cfg.dt;
        self.started_events += log.started();
        let (contacts, near) = classify(
            &self.pipeline.narrow_phase,
            &self.pipeline.colliders,
            &self.owners,
            &log.forced_pairs(),
            |a, b| self.adjacent[a][b],
            |k| self.bodies[k].group == self.bodies[self.base_body].group,
            self.held_pole,
            |o| self.owner_name(o),
            self.time,
        );
        self.contacts = contacts;
        self.near_misses = near;
        Ok(())
    }

    fn owner_name(&self, o: Owner) -> Other {
        match o {
            Owner::Body(k) => Other::Link(self.bodies[k].name.clone()),
            Owner::Pole(p) => Other::Pole(self.poles[p].clone()),
        }
    }

    /// The moving joints' names and position limits, plan order.
    pub fn joint_limits(&self) -> &[JointLimits] {
        &self.limits
    }

    /// Simulated time since construction, seconds.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Joint positions, radians, plan order.
    pub fn joint_positions(&self) -> Vec<f64> {
        let mb = self.multibody();
        self.joints
            .iter()
            .map(|j| {
                mb.link(j.link_id)
                    .map_or(0.0, |l| l.joint().coords()[3] as f64)
            })
            .collect()
    }

    /// [`Self::joint_positions`] into `out` (one value per joint).
    pub fn joint_positions_into(&self, out: &mut [f64]) {
        let mb = self.multibody();
        for (o, j) in out.iter_mut().zip(&self.joints) {
            *o = mb
                .link(j.link_id)
                .map_or(0.0, |l| l.joint().coords()[3] as f64);
        }
    }

    /// Joint velocities, rad/s, plan order.
    pub fn joint_velocities(&self) -> Vec<f64> {
        let v = self.multibody().generalized_velocity();
        self.joints
            .iter()
            .map(|j| v[j.assembly_id] as f64)
            .collect()
    }

    /// The motor torque the soft motor asks for, M_eff (k e + c ė) clamped to the effort limit,
    /// with M_eff = 1 / (M⁻¹)_ii of the last step (rapier does not write back multibody motor
    /// impulses, so this is an estimate).
    pub fn motor_efforts(&self, q_target: &[f64], qd_ff: &[f64]) -> Vec<f64> {
        let mb = self.multibody();
        let (q, qd) = (self.joint_positions(), self.joint_velocities());
        let n = mb.ndofs();
        self.joints
            .iter()
            .enumerate()
            .map(|(j, slot)| {
                let mut e = nalgebra::DVector::<f32>::zeros(n);
                e[slot.assembly_id] = 1.0;
                let solved = mb.inv_augmented_mass().solve_mut(&mut e);
                let inv_m = e[slot.assembly_id] as f64;
                let m_eff = if solved && inv_m > 0.0 {
                    1.0 / inv_m
                } else {
                    0.0
                };
                let a = self.cfg.stiffness * (q_target.get(j).copied().unwrap_or(q[j]) - q[j])
                    + self.cfg.damping * (qd_ff.get(j).copied().unwrap_or(0.0) - qd[j]);
                (m_eff * a).clamp(-slot.effort, slot.effort)
            })
            .collect()
    }

    /// The joint-space inertia M(q) at the current configuration (URDF joint order), as
    /// rapier's multibody assembles it: the inverse of its factored mass matrix at dt = 0 (no
    /// damping term). For checking rapier's dynamics against an independent model; the next
    /// step assembles its own.
    pub fn joint_space_inertia(&mut self) -> Result<nalgebra::DMatrix<f64>, SimError> {
        let (mb, _) = self
            .pipeline
            .multibody_joints
            .get_mut(self.mb_handle)
            .expect("the multibody handle is checked at construction");
        // Forward kinematics, then the mass matrix and its LU at dt = 0.
        mb.dof_inverse_inertia(&self.pipeline.bodies);
        let joints = &self.joints;
        let n = joints.len();
        let mut inverse = nalgebra::DMatrix::<f64>::zeros(n, n);
        for (a, slot) in joints.iter().enumerate() {
            let mut e = nalgebra::DVector::<f32>::zeros(mb.ndofs());
            e[slot.assembly_id] = 1.0;
            if !mb.inv_augmented_mass().solve_mut(&mut e) {
                return Err(SimError::Model(
                    "the multibody's mass matrix is singular".into(),
                ));
            }
            for (b, other) in joints.iter().enumerate() {
                inverse[(b, a)] = e[other.assembly_id] as f64;
            }
        }
        inverse
            .try_inverse()
            .ok_or_else(|| SimError::Model("the multibody's mass matrix is singular".into()))
    }

    /// World poses of the reported links (original URDF frames), in `link_names` order.
    pub fn link_poses(&self) -> Vec<Isometry3<f64>> {
        let body: Vec<Isometry3<f64>> = self
            .bodies
            .iter()
            .map(|b| to_isometry(self.pipeline.bodies[b.handle].position()))
            .collect();
        self.links.iter().map(|(k, off)| body[*k] * off).collect()
    }

    /// Names of the reported links, in the order of [`Self::link_poses`].
    pub fn link_names(&self) -> &[String] {
        &self.link_names
    }

    /// (name, world pose) of every reported link.
    pub fn link_poses_world(&self) -> Vec<(String, Isometry3<f64>)> {
        self.link_names
            .iter()
            .cloned()
            .zip(self.link_poses())
            .collect()
    }

    /// World pose of the swinging gripper's grasp frame.
    pub fn swing_grasp_pose(&self) -> Isometry3<f64> {
        let (k, off) = &self.links[self.swing_link];
        to_isometry(self.pipeline.bodies[self.bodies[*k].handle].position()) * off
    }

    /// The swinging grasp frame the URDF model puts at `q` (the base is fixed).
    pub fn swing_grasp_pose_at(&self, q: &[f64]) -> Result<Isometry3<f64>, SimError> {
        self.check_len(q)?;
        Ok(self.root_world * self.swing_chain.pose(q) * self.links[self.swing_link].1)
    }

    /// Contacts (penetrating or force-carrying) found by the last step.
    pub fn contacts_this_step(&self) -> &[Contact] {
        &self.contacts
    }

    /// Speculative contacts at a positive gap found by the last step.
    pub fn near_misses(&self) -> &[NearMiss] {
        &self.near_misses
    }

    /// `CollisionEvent::Started` events so far (they fire at a positive gap: informative only).
    pub fn collision_events_started(&self) -> usize {
        self.started_events
    }

    /// The minimum parry clearance between the URDF collision shapes and the poles at the
    /// current poses (non-adjacent link pairs and link–pole pairs; the held pair excluded): a
    /// lower bound, exact where ≤ 0 (see [`ClearanceModel::compute`]).
    pub fn clearance(&self) -> f64 {
        let bodies = &self.pipeline.bodies;
        self.clearance
            .compute(self.bodies.iter().map(|b| *bodies[b.handle].position()))
    }

    /// Per body and per pole, the minimum of [`Self::clearance`] queries since
    /// [`Self::reset_clearance_minima`]: exact below the clearance margin, else lower bounds.
    pub fn clearance_run_minima(&self) -> RunClearance {
        self.clearance.run_minima()
    }

    /// Starts a new run of [`Self::clearance`] queries: the minima that decide which pairs
    /// need exact distances are forgotten.
    pub fn reset_clearance_minima(&self) {
        self.clearance.reset_minima();
    }

    /// Exact parry distance queries made by [`Self::clearance`] so far (the other pairs got
    /// AABB or motion bounds).
    pub fn exact_clearance_queries(&self) -> usize {
        self.clearance.exact_queries()
    }

    /// Body names, in the order of [`RunClearance::per_body`].
    pub fn body_names(&self) -> Vec<String> {
        self.bodies.iter().map(|b| b.name.clone()).collect()
    }

    /// Pole ids, in the order of [`RunClearance::per_pole`].
    pub fn pole_ids(&self) -> &[String] {
        &self.poles
    }

    pub fn config(&self) -> &SimConfig {
        &self.cfg
    }
}
