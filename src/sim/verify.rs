//! Executing one plan step in the simulation and judging it: contacts, the per-step
//! cross-check against the planner's verdict, tracking errors, exact clearances, speed.

use super::contacts::{Contact, NearMiss, Other};
use super::scene::{JointLimits, Simulation};
use super::{MAX_STEP_DURATION_S, SimConfig, SimError};
use crate::planfile::limits::{RateLimits, RateViolation, rate_violations};
use crate::planfile::{PlanStep, Sample};
use crate::robot::Robot;
use crate::world::{Gripper, World};
use nalgebra::{Isometry3, Point3};
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

/// What a recorder gets after every physics step. What only a recorder reads (velocities,
/// motor efforts, link poses) is computed on demand, so a recorder that logs at 100 Hz does
/// not pay for it at 1 kHz.
pub struct StepFrame<'a> {
    /// Simulated time at the end of the step, seconds (0 = the plan's first sample).
    pub time: f64,
    /// The plan's configuration at `time` (the motor target).
    pub q_planned: &'a [f64],
    /// The plan's velocity at `time` (the motor's feed-forward).
    pub qd_planned: &'a [f64],
    pub q: &'a [f64],
    pub contacts: &'a [Contact],
    pub near_misses: &'a [NearMiss],
    /// Minimum parry clearance at this step, metres: a lower bound, exact where ≤ 0.
    pub clearance_m: f64,
    /// The planner's checker says the simulated configuration `q` collides.
    pub planner_in_collision: bool,
    /// The plan has ended and the final configuration is being held.
    pub settling: bool,
    pub sim: &'a Simulation,
}

impl StepFrame<'_> {
    /// Joint velocities, rad/s.
    pub fn qd(&self) -> Vec<f64> {
        self.sim.joint_velocities()
    }

    /// Estimated motor torques, N·m (see [`Simulation::motor_efforts`]).
    pub fn effort(&self) -> Vec<f64> {
        self.sim.motor_efforts(self.q_planned, self.qd_planned)
    }

    /// World poses of [`Self::link_names`] (original URDF frames).
    pub fn link_poses(&self) -> Vec<Isometry3<f64>> {
        self.sim.link_poses()
    }

    pub fn link_names(&self) -> &[String] {
        self.sim.link_names()
    }
}

/// One (link, other) pair that touched, over the whole run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ContactSummary {
    pub link: String,
    pub other: Other,
    pub first_time: f64,
    pub last_time: f64,
    /// Number of steps with this contact.
    pub steps: usize,
    pub max_depth_m: f64,
    /// Contact point at the deepest step, world frame.
    pub point: Point3<f64>,
    pub force_event: bool,
}

/// One (link, other) pair that came within rapier's prediction distance without touching.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NearMissSummary {
    pub link: String,
    pub other: Other,
    pub min_gap_m: f64,
    pub time: f64,
}

/// Per-step confusion matrix: the planner's verdict on the simulated configuration against
/// the physics (a rapier contact or a parry clearance ≤ 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CrossCheck {
    pub both_free: usize,
    pub both_collision: usize,
    /// Planner free, physics in collision: the planner's model is not conservative here.
    #[serde(rename = "unsafe")]
    pub unsafe_steps: usize,
    /// Planner collision, physics free: expected margin of the capsule model.
    pub conservative: usize,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Tracking {
    pub max_joint_error_rad: f64,
    /// Swinging grasp frame, simulated against the URDF model at the planned q.
    pub max_grasp_position_error_m: f64,
    pub max_grasp_orientation_error_rad: f64,
    /// Swinging grasp frame after settling, against the target foothold frame.
    pub final_position_error_m: f64,
    pub final_orientation_error_rad: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NamedClearance {
    pub name: String,
    pub min_m: f64,
}

/// Minimum parry clearances over the run: exact below `exact_below_m` (the clearance
/// margin), lower bounds at or above it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClearanceReport {
    pub min_m: f64,
    pub exact_below_m: f64,
    pub per_link: Vec<NamedClearance>,
    pub per_pole: Vec<NamedClearance>,
}

/// Plan samples outside one joint's URDF position limits (the robot cannot execute them).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LimitViolation {
    pub joint: String,
    pub lower_rad: f64,
    pub upper_rad: f64,
    /// The first such sample: its plan time (seconds from the first sample) and position.
    pub first_time: f64,
    pub first_q_rad: f64,
    /// How many samples of the plan are outside.
    pub samples: usize,
}

/// The verdict on one plan step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct VerifyReport {
    pub step: String,
    /// No contact, no clearance ≤ 0, no unsafe disagreement, no plan sample outside the joint
    /// limits, no joint faster than its velocity or acceleration limit, final error within
    /// tolerance.
    pub pass: bool,
    pub contacts: Vec<ContactSummary>,
    pub joint_limit_violations: Vec<LimitViolation>,
    /// The plan's joint velocities and accelerations over their limits, checked before the
    /// physics runs (`planfile::limits`).
    pub rate_limit_violations: Vec<RateViolation>,
    pub near_misses: Vec<NearMissSummary>,
    pub near_miss_min_gap_m: Option<f64>,
    /// rapier `CollisionEvent::Started` count (fires at a positive gap: not a contact).
    pub collision_events_started: usize,
    pub cross_check: CrossCheck,
    pub tracking: Tracking,
    pub clearance: ClearanceReport,
    pub steps: usize,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub realtime_factor: f64,
}

/// The plan's motor target at time `t`: linear interpolation between samples, and the
/// segment's finite-difference velocity as feed-forward (zero after the last sample).
pub fn plan_target(samples: &[Sample], t: f64) -> (Vec<f64>, Vec<f64>) {
    let dof = samples.first().map_or(0, |s| s.q.len());
    let (mut q, mut qd) = (vec![0.0; dof], vec![0.0; dof]);
    plan_target_into(samples, t, &mut q, &mut qd);
    (q, qd)
}

/// [`plan_target`] into `q` and `qd` (each of the samples' length).
pub fn plan_target_into(samples: &[Sample], t: f64, q: &mut [f64], qd: &mut [f64]) {
    let i = samples.partition_point(|s| s.t <= t);
    if i == 0 || i == samples.len() {
        let s = if i == 0 {
            &samples[0]
        } else {
            &samples[samples.len() - 1]
        };
        q.copy_from_slice(&s.q);
        qd.fill(0.0);
        return;
    }
    let (a, b) = (&samples[i - 1], &samples[i]);
    let h = b.t - a.t;
    let u = (t - a.t) / h;
    for (j, (x, y)) in a.q.iter().zip(&b.q).enumerate() {
        q[j] = x + u * (y - x);
        qd[j] = (y - x) / h;
    }
}

/// The plan's rate violations against the joints' URDF velocity limits and the configured
/// acceleration limit.
pub fn plan_rate_violations(
    samples: &[Sample],
    limits: &[JointLimits],
    accel_limit: f64,
) -> Vec<RateViolation> {
    let names: Vec<String> = limits.iter().map(|l| l.name.clone()).collect();
    let velocity: Vec<f64> = limits.iter().map(|l| l.velocity).collect();
    let limits = RateLimits {
        names: &names,
        velocity: &velocity,
        acceleration: accel_limit,
    };
    rate_violations(samples, &limits)
}

/// `report` with the plan's rate violations (found before it ran) in its verdict. A plan over
/// its rate limits is still executed, by motors that keep the velocity limit, so that the
/// report also shows what the robot would have done.
pub fn with_rate_violations(mut report: VerifyReport, rates: Vec<RateViolation>) -> VerifyReport {
    report.pass &= rates.is_empty();
    report.rate_limit_violations = rates;
    report
}

/// Per joint, the plan's samples outside its limits. The motor targets between samples are
/// linear interpolations, so they stay inside whenever the samples do.
pub fn limit_violations(samples: &[Sample], limits: &[JointLimits]) -> Vec<LimitViolation> {
    let t0 = samples.first().map_or(0.0, |s| s.t);
    let mut out: Vec<LimitViolation> = Vec::new();
    for (j, l) in limits.iter().enumerate() {
        let outside = |s: &&Sample| s.q[j] < l.lower || s.q[j] > l.upper;
        if let Some(first) = samples.iter().find(outside) {
            out.push(LimitViolation {
                joint: l.name.clone(),
                lower_rad: l.lower,
                upper_rad: l.upper,
                first_time: first.t - t0,
                first_q_rad: first.q[j],
                samples: samples.iter().filter(outside).count(),
            });
        }
    }
    out
}

fn check_samples(samples: &[Sample], dof: usize) -> Result<(), SimError> {
    if samples.is_empty() {
        return Err(SimError::Samples);
    }
    for s in samples {
        if s.q.len() != dof {
            return Err(SimError::Dimension {
                expected: dof,
                got: s.q.len(),
            });
        }
        if !s.t.is_finite() || s.q.iter().any(|v| !v.is_finite()) {
            return Err(SimError::NotFinite);
        }
    }
    if samples.windows(2).any(|w| w[1].t <= w[0].t) {
        return Err(SimError::Samples);
    }
    let duration = samples[samples.len() - 1].t - samples[0].t;
    if duration > MAX_STEP_DURATION_S {
        return Err(SimError::Duration(duration));
    }
    Ok(())
}

/// Runs `samples` on `sim` from the first sample at rest, then holds the last for
/// `settle_s`, and judges the run. `planner_in_collision` is the planner's checker, asked
/// about every simulated configuration; `target` is the swinging gripper's foothold frame.
pub fn verify_samples(
    sim: &mut Simulation,
    step_id: &str,
    samples: &[Sample],
    target: &Isometry3<f64>,
    planner_in_collision: &dyn Fn(&[f64]) -> bool,
    observer: &mut dyn FnMut(&StepFrame),
) -> Result<VerifyReport, SimError> {
    verify_samples_with(
        sim,
        step_id,
        samples,
        target,
        planner_in_collision,
        Some(observer),
    )
}

/// [`verify_samples`] with an optional observer.
pub fn verify_samples_with(
    sim: &mut Simulation,
    step_id: &str,
    samples: &[Sample],
    target: &Isometry3<f64>,
    planner_in_collision: &dyn Fn(&[f64]) -> bool,
    mut observer: Option<&mut dyn FnMut(&StepFrame)>,
) -> Result<VerifyReport, SimError> {
    let dof = sim.joint_positions().len();
    check_samples(samples, dof)?;
    let cfg: SimConfig = sim.config().clone();
    let wall = Instant::now();
    sim.set_configuration(&samples[0].q)?;
    sim.reset_clearance_minima();
    let t0 = samples[0].t;
    let duration = samples[samples.len() - 1].t - t0;
    let n_motion = (duration / cfg.dt - 1e-9).ceil().max(0.0) as usize;
    let n_total = n_motion + (cfg.settle_s / cfg.dt - 1e-9).ceil().max(0.0) as usize;

    let mut tally = Tally::default();
    let (mut q_t, mut qd_t, mut q) = (vec![0.0; dof], vec![0.0; dof], vec![0.0; dof]);
    for k in 0..n_total {
        let time = (k + 1) as f64 * cfg.dt;
        plan_target_into(samples, t0 + time, &mut q_t, &mut qd_t);
        sim.step(&q_t, &qd_t)?;
        sim.joint_positions_into(&mut q);
        tally.track(sim, &q, &q_t)?;
        let clearance = sim.clearance();
        let planner = planner_in_collision(&q);
        tally.judge(sim, clearance, planner);
        if let Some(observer) = observer.as_mut() {
            observer(&StepFrame {
                time,
                q_planned: &q_t,
                qd_planned: &qd_t,
                q: &q,
                contacts: sim.contacts_this_step(),
                near_misses: sim.near_misses(),
                clearance_m: clearance,
                planner_in_collision: planner,
                settling: k >= n_motion,
                sim,
            });
        }
    }
    let wall_time_s = wall.elapsed().as_secs_f64();
    Ok(tally.report(sim, step_id, samples, target, n_total, wall_time_s))
}

/// What a run has seen, physics step by physics step.
#[derive(Default)]
struct Tally {
    tracking: Tracking,
    cross: CrossCheck,
    contacts: BTreeMap<(String, Other), ContactSummary>,
    near: BTreeMap<(String, Other), NearMissSummary>,
    any_penetration: bool,
}

impl Tally {
    /// The joint error and the swinging grasp frame's error against the URDF model at the
    /// motor target `q_t`.
    fn track(&mut self, sim: &Simulation, q: &[f64], q_t: &[f64]) -> Result<(), SimError> {
        let err = q
            .iter()
            .zip(q_t)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let t = &mut self.tracking;
        t.max_joint_error_rad = t.max_joint_error_rad.max(err);
        let (dp, da) = pose_error(&sim.swing_grasp_pose(), &sim.swing_grasp_pose_at(q_t)?);
        t.max_grasp_position_error_m = t.max_grasp_position_error_m.max(dp);
        t.max_grasp_orientation_error_rad = t.max_grasp_orientation_error_rad.max(da);
        Ok(())
    }

    /// The step's physics verdict (a contact, or a clearance ≤ 0) against the planner's, and
    /// its contacts and near misses summed per pair.
    fn judge(&mut self, sim: &Simulation, clearance: f64, planner: bool) {
        let step_contacts = sim.contacts_this_step();
        let physics_collision = !step_contacts.is_empty() || clearance <= 0.0;
        self.any_penetration |= clearance <= 0.0;
        let cross = &mut self.cross;
        match (planner, physics_collision) {
            (false, false) => cross.both_free += 1,
            (true, true) => cross.both_collision += 1,
            (false, true) => cross.unsafe_steps += 1,
            (true, false) => cross.conservative += 1,
        }
        for c in step_contacts {
            let e = self
                .contacts
                .entry((c.link.clone(), c.other.clone()))
                .or_insert(ContactSummary {
                    link: c.link.clone(),
                    other: c.other.clone(),
                    first_time: c.time,
                    last_time: c.time,
                    steps: 0,
                    max_depth_m: c.depth,
                    point: c.point,
                    force_event: false,
                });
            e.last_time = c.time;
            e.steps += 1;
            e.force_event |= c.force_event;
            if c.depth >= e.max_depth_m {
                e.max_depth_m = c.depth;
                e.point = c.point;
            }
        }
        for n in sim.near_misses() {
            let e = self
                .near
                .entry((n.link.clone(), n.other.clone()))
                .or_insert(NearMissSummary {
                    link: n.link.clone(),
                    other: n.other.clone(),
                    min_gap_m: n.gap,
                    time: n.time,
                });
            if n.gap < e.min_gap_m {
                e.min_gap_m = n.gap;
                e.time = n.time;
            }
        }
    }

    /// The verdict after `n_steps` physics steps, with the final error against `target`.
    fn report(
        mut self,
        sim: &Simulation,
        step_id: &str,
        samples: &[Sample],
        target: &Isometry3<f64>,
        n_steps: usize,
        wall_time_s: f64,
    ) -> VerifyReport {
        let cfg = sim.config();
        let (dp, da) = pose_error(&sim.swing_grasp_pose(), target);
        self.tracking.final_position_error_m = dp;
        self.tracking.final_orientation_error_rad = da;
        let sim_time_s = n_steps as f64 * cfg.dt;
        let near_misses: Vec<NearMissSummary> = self.near.into_values().collect();
        let near_miss_min_gap_m = near_misses.iter().map(|n| n.min_gap_m).reduce(f64::min);
        let contacts: Vec<ContactSummary> = self.contacts.into_values().collect();
        let joint_limit_violations = limit_violations(samples, sim.joint_limits());
        let pass = contacts.is_empty()
            && joint_limit_violations.is_empty()
            && !self.any_penetration
            && self.cross.unsafe_steps == 0
            && dp <= cfg.final_position_tol
            && da <= cfg.final_orientation_tol;
        let run = sim.clearance_run_minima();
        let named = |names: &[String], v: &[f64]| {
            names
                .iter()
                .zip(v)
                .map(|(n, m)| NamedClearance {
                    name: n.clone(),
                    min_m: *m,
                })
                .collect::<Vec<_>>()
        };
        VerifyReport {
            step: step_id.to_string(),
            pass,
            contacts,
            joint_limit_violations,
            rate_limit_violations: Vec::new(),
            near_misses,
            near_miss_min_gap_m,
            collision_events_started: sim.collision_events_started(),
            cross_check: self.cross,
            tracking: self.tracking,
            clearance: ClearanceReport {
                min_m: run.per_body.iter().copied().fold(f64::INFINITY, f64::min),
                exact_below_m: cfg.clearance_margin,
                per_link: named(&sim.body_names(), &run.per_body),
                per_pole: named(sim.pole_ids(), &run.per_pole),
            },
            steps: n_steps,
            sim_time_s,
            wall_time_s,
            realtime_factor: if wall_time_s > 0.0 {
                sim_time_s / wall_time_s
            } else {
                f64::INFINITY
            },
        }
    }
}

/// Position error, metres, and rotation angle between two frames, radians.
pub fn pose_error(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

/// A step starts holding its `from` foothold: the simulation takes the first sample as it is,
/// so a plan that starts elsewhere would be judged from a pose it never reached. The first
/// sample's swinging grasp frame (FK from the base foothold's frame `base_frame`) must lie on
/// `step.from_pose` within the final tolerances (2 mm and 1° by default).
pub fn check_start(
    robot: &Robot,
    base: Gripper,
    base_frame: &Isometry3<f64>,
    step: &PlanStep,
    cfg: &SimConfig,
) -> Result<(), SimError> {
    let first = step.samples.first().ok_or(SimError::Samples)?;
    if first.q.len() != robot.joints.len() {
        return Err(SimError::Dimension {
            expected: robot.joints.len(),
            got: first.q.len(),
        });
    }
    if first.q.iter().any(|v| !v.is_finite()) {
        return Err(SimError::NotFinite);
    }
    let from = step.from_pose.to_isometry().ok_or(SimError::NotFinite)?;
    let (position_m, orientation_rad) =
        pose_error(&(base_frame * robot.swing_pose(base, &first.q)), &from);
    if position_m > cfg.final_position_tol || orientation_rad > cfg.final_orientation_tol {
        return Err(SimError::Start {
            step: step.id.clone(),
            position_m,
            orientation_rad,
        });
    }
    Ok(())
}

/// Verifies one step of a plan file: `robot` with gripper `base` on foothold `base_foothold`
/// of `world`, the swinging gripper expected on `target_foothold` at the end.
#[allow(clippy::too_many_arguments)]
pub fn verify_step(
    robot: &Robot,
    world: &World,
    step: &PlanStep,
    base: Gripper,
    base_foothold: usize,
    target_foothold: usize,
    planner_in_collision: &dyn Fn(&[f64]) -> bool,
    cfg: &SimConfig,
    observer: &mut dyn FnMut(&StepFrame),
) -> Result<VerifyReport, SimError> {
    let names: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
    if step
        .joint_names
        .iter()
        .map(String::as_str)
        .ne(names.iter().copied())
    {
        return Err(SimError::Model(format!(
            "plan joints {:?} are not the robot's {:?}",
            step.joint_names, names
        )));
    }
    let target = world
        .footholds
        .get(target_foothold)
        .ok_or(SimError::Foothold(target_foothold))?
        .frame;
    let base_frame = world
        .footholds
        .get(base_foothold)
        .ok_or(SimError::Foothold(base_foothold))?
        .frame;
    check_start(robot, base, &base_frame, step, cfg)?;
    let mut sim = Simulation::new(robot, world, base, base_foothold, cfg)?;
    let rates = plan_rate_violations(&step.samples, sim.joint_limits(), cfg.accel_limit);
    let report = verify_samples(
        &mut sim,
        &step.id,
        &step.samples,
        &target,
        planner_in_collision,
        observer,
    )?;
    Ok(with_rate_violations(report, rates))
}
