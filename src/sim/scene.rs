//! The rapier scene: the robot as one multibody rooted at the base gripper (fixed in the
//! world with its grasp frame on the base foothold), every pole a fixed collider of its true
//! shape, joint-position motors bounded by the URDF effort, and the per-step contact reading.

mod build;

use super::clearance::{ClearanceModel, RunClearance};
use super::contacts::{Contact, EventLog, NearMiss, Other, Owner, classify};
use super::convert::to_isometry;
use super::{SimConfig, SimError};
use crate::robot::TreeChain;
use nalgebra::Isometry3;
use rapier3d::prelude::*;
use std::collections::HashMap;

/// A moving joint as the multibody drives it.
struct JointSlot {
    link_id: usize,
    assembly_id: usize,
    effort: f64,
    /// The URDF's joint damping, N·m·s/rad.
    damping: f64,
    /// The URDF's joint (dry, Coulomb) friction, N·m.
    friction: f64,
}

/// A moving joint's URDF name, position limits (radians) and velocity limit (rad/s).
#[derive(Clone, Debug, PartialEq)]
pub struct JointLimits {
    pub name: String,
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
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
    /// World pose of the root link, and the robot's forward kinematics of the swinging grasp
    /// frame from it: the URDF model's swing pose at a planned q.
    root_world: Isometry3<f64>,
    swing_chain: TreeChain,
    pub(crate) poles: Vec<String>,
    owners: HashMap<ColliderHandle, Owner>,
    /// `adjacent[a][b]`: bodies a and b are one rigid group or joined by a joint.
    adjacent: Vec<Vec<bool>>,
    base_body: usize,
    held_pole: Option<usize>,
    clearance: ClearanceModel,
    cfg: SimConfig,
    time: f64,
    contacts: Vec<Contact>,
    near_misses: Vec<NearMiss>,
    started_events: usize,
    /// The motors' last position target and feed-forward: the commanded targets limited to
    /// the URDF velocity limits (see [`Simulation::step`]).
    motor_q: Vec<f64>,
    motor_qd: Vec<f64>,
}

impl Simulation {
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
        self.motor_q = q.to_vec();
        self.motor_qd = vec![0.0; q.len()];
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

    /// The motors honour the URDF velocity limits: the position target moves at most
    /// `velocity · dt` per step from the last one (from the configuration set by
    /// [`Self::set_configuration`] at first) and the feed-forward is clamped to ±`velocity`,
    /// so the physics never executes a motion faster than the robot's joints can make. A
    /// target within the limit is taken as it is, bit for bit.
    fn limit_motor_target(&mut self, q_target: &[f64], qd_ff: &[f64]) {
        let dt = self.cfg.dt;
        for (j, l) in self.limits.iter().enumerate() {
            let step = l.velocity * dt;
            let last = self.motor_q[j];
            self.motor_q[j] = if (q_target[j] - last).abs() > step {
                last + step.copysign(q_target[j] - last)
            } else {
                q_target[j]
            };
            self.motor_qd[j] = qd_ff[j].clamp(-l.velocity, l.velocity);
        }
    }

    /// One physics step of `dt`: every joint motor driven to `q_target` with velocity
    /// feed-forward `qd_ff`, both limited to the URDF velocity limit
    /// ([`Self::limit_motor_target`]), acceleration-based stiffness and damping, torque
    /// bounded by the URDF effort limit. Then reads this step's contacts from the narrow
    /// phase.
    pub fn step(&mut self, q_target: &[f64], qd_ff: &[f64]) -> Result<(), SimError> {
        self.check_len(q_target)?;
        self.check_len(qd_ff)?;
        self.limit_motor_target(q_target, qd_ff);
        let (k, c) = (self.cfg.stiffness as f32, self.cfg.damping as f32);
        let Simulation {
            pipeline,
            mb_handle,
            joints,
            motor_q,
            motor_qd,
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
                    .set_motor(JointAxis::AngX, motor_q[j] as f32, motor_qd[j] as f32, k, c)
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
        Ok(self.root_world * self.swing_chain.pose(q))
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
