//! A whole climb as one physics run: the grippers take turns as the base, and at every base
//! switch the robot's state is carried over instead of being restarted from the plan.
//!
//! rapier 0.36 cannot re-root a live multibody (the root is the first body of the first
//! inserted joint, and `Multibody` has no re-rooting call), so the equivalent is used: at a
//! switch a new [`Simulation`] is rooted at the arriving gripper, its grasp frame exactly on
//! its foothold, and started from the *simulated* joint positions the previous leg ended with
//! (reduced coordinates: the joint values are the whole configuration). The world pose of
//! every link then moves by the rigid transform that takes the arriving grasp frame onto its
//! foothold: the arrival error, measured and reported per switch as the switch's jump. The
//! joint velocities, ~0 after the settle time, are zeroed; the dropped speed is reported too.
//! Right after the switch the configuration is held for [`SWITCH_HOLD_S`] with contacts
//! counted, the released gripper expected to stay on its foothold.

use super::scene::{JointLimits, Simulation};
use super::verify::{
    StepFrame, VerifyReport, check_start, plan_rate_violations, pose_error, verify_samples,
    with_rate_violations,
};
use super::{SimConfig, SimError};
use crate::planfile::{PlanFile, PlanStep, Pose, Sample};
use crate::robot::Robot;
use crate::world::{Gripper, World};
use nalgebra::Isometry3;
use serde::Serialize;
use std::ops::ControlFlow;

/// Hold time of the configuration right after a base switch, seconds.
pub const SWITCH_HOLD_S: f64 = 0.1;

/// Largest |Δq| (rad) between a leg's last sample and the next leg's first: the planner
/// writes the same vector, a hand-made plan may round it.
const CONTINUITY_RAD: f64 = 1e-6;

/// The planner's collision verdict on a configuration, for one leg's base.
pub type PlannerVerdict<'a> = Box<dyn Fn(&[f64]) -> bool + 'a>;

/// One step of a climb as the simulation runs it.
#[derive(Clone, Copy, Debug)]
pub struct ClimbLeg<'a> {
    pub step: &'a PlanStep,
    pub base: Gripper,
    /// Index into `World::footholds` of the base gripper's foothold.
    pub base_foothold: usize,
    /// Index into `World::footholds` where the swinging gripper must arrive.
    pub target_foothold: usize,
}

impl<'a> ClimbLeg<'a> {
    /// The legs of a climb plan, in order: each step's base from its `base_link`, its
    /// footholds found by their frames (`base_pose`, `to_pose`; within 1e-6 m and rad).
    pub fn from_plan(world: &World, plan: &'a PlanFile) -> Result<Vec<ClimbLeg<'a>>, ClimbError> {
        let foothold = |pose: &Pose, what: &'static str, step: &str| {
            let iso = pose.to_isometry();
            world
                .footholds
                .iter()
                .position(|f| {
                    iso.is_some_and(|i| {
                        (f.frame.translation.vector - i.translation.vector).norm() < 1e-6
                            && f.frame.rotation.angle_to(&i.rotation) < 1e-6
                    })
                })
                .ok_or_else(|| ClimbError::Foothold {
                    step: step.to_string(),
                    what,
                })
        };
        plan.steps
            .iter()
            .map(|step| {
                let base = match step.base_link.as_str() {
                    "g1_grasp" => Gripper::G1,
                    "g2_grasp" => Gripper::G2,
                    _ => return Err(ClimbError::BaseLink(step.id.clone())),
                };
                Ok(ClimbLeg {
                    step,
                    base,
                    base_foothold: foothold(&step.base_pose, "base_pose", &step.id)?,
                    target_foothold: foothold(&step.to_pose, "to_pose", &step.id)?,
                })
            })
            .collect()
    }
}

/// What the observer of a climb run is told, in order: per leg `LegStart`, (`Switch` for
/// legs after the first), `Frame`s, `LegEnd`.
pub enum ClimbEvent<'a> {
    /// Leg `index` begins at climb time `time`, seconds (its switch hold, then its motion).
    LegStart { index: usize, time: f64 },
    /// The base switched to leg `index`'s base gripper.
    Switch {
        index: usize,
        report: &'a SwitchReport,
    },
    /// One physics step of leg `index`; `frame.time` is climb time (continuous across legs).
    Frame {
        index: usize,
        frame: &'a StepFrame<'a>,
        /// The step belongs to the hold right after the base switch.
        switching: bool,
    },
    /// Leg `index` ended at climb time `time` with the verdict of its motion.
    LegEnd {
        index: usize,
        time: f64,
        report: &'a VerifyReport,
    },
}

/// The continuity figures and the contact check of one base switch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SwitchReport {
    /// The leg that arrived and the leg that starts.
    pub from_step: String,
    pub to_step: String,
    /// The new base's grasp link.
    pub new_base: String,
    /// Climb time of the switch, seconds.
    pub time: f64,
    /// Largest change of a link's world position across the switch, metres.
    pub max_link_jump_m: f64,
    /// Largest change of a link's world orientation across the switch, radians.
    pub max_link_rotation_jump_rad: f64,
    /// The link with the largest position jump.
    pub worst_link: String,
    /// Joint values carried over: largest |Δq| between the old run's end and the new start
    /// (0 up to f32 rounding: the state is the joint vector).
    pub max_joint_jump_rad: f64,
    /// Largest joint speed at the end of the arriving leg, zeroed by the switch, rad/s.
    pub dropped_joint_speed_rad_s: f64,
    /// Largest link position change between the end of the hold and the start of the leg's
    /// motion (same base, same joints: f32 rounding only), metres.
    pub resume_jump_m: f64,
    /// The hold right after the switch: contacts, clearance, and the released gripper's
    /// final error against the foothold it let go of.
    pub hold: VerifyReport,
    /// Jumps within the final-position tolerance and the hold passed.
    pub pass: bool,
}

/// The verdict on a whole climb.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ClimbReport {
    /// Every leg ran, every leg and every switch passed.
    pub pass: bool,
    /// Per leg, its motion (the switch hold is in `switches`).
    pub steps: Vec<VerifyReport>,
    /// Per leg after the first, the switch into it.
    pub switches: Vec<SwitchReport>,
    /// (link, other) contact pairs, summed over the legs and the switch holds.
    pub contacts: usize,
    /// Largest `max_link_jump_m` over the switches, metres.
    pub max_switch_jump_m: f64,
    /// Simulated time of the whole climb, seconds.
    pub sim_time_s: f64,
}

/// Why a climb could not be run.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum ClimbError {
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("the climb has no steps")]
    Empty,
    #[error(
        "step \"{0}\" does not continue the climb: its base must be the gripper that arrived, on the foothold it arrived at, or the base of the step before it"
    )]
    Chain(String),
    #[error("step \"{step}\": {what} is not the frame of a foothold of the world")]
    Foothold { step: String, what: &'static str },
    #[error("step \"{0}\": base_link is not g1_grasp or g2_grasp")]
    BaseLink(String),
}

/// Largest position and rotation change of corresponding poses, and the index of the worst.
fn max_jump(a: &[Isometry3<f64>], b: &[Isometry3<f64>]) -> (f64, f64, usize) {
    let mut out = (0.0, 0.0, 0);
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        let (dp, da) = pose_error(x, y);
        if dp > out.0 {
            out.0 = dp;
            out.2 = k;
        }
        out.1 = f64::max(out.1, da);
    }
    out
}

/// The legs must chain (each base is the gripper that arrived, on the foothold it arrived
/// at, or the base of the leg before it, on the same foothold), each plan must start where the leg before it ended (the next leg starts from the
/// simulated joints; the planner writes the same vector), and each leg must start holding
/// its from-foothold.
pub fn check_legs(
    robot: &Robot,
    world: &World,
    legs: &[ClimbLeg],
    cfg: &SimConfig,
) -> Result<(), ClimbError> {
    if legs.is_empty() {
        return Err(ClimbError::Empty);
    }
    for w in legs.windows(2) {
        let switches = w[1].base == w[0].base.other() && w[1].base_foothold == w[0].target_foothold;
        let keeps = w[1].base == w[0].base && w[1].base_foothold == w[0].base_foothold;
        if !(switches || keeps) {
            return Err(ClimbError::Chain(w[1].step.id.clone()));
        }
        let (end, start) = (w[0].step.samples.last(), w[1].step.samples.first());
        if let (Some(end), Some(start)) = (end, start) {
            let jump_rad = end
                .q
                .iter()
                .zip(&start.q)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if jump_rad > CONTINUITY_RAD || end.q.len() != start.q.len() {
                return Err(SimError::Continuity {
                    step: w[1].step.id.clone(),
                    jump_rad,
                }
                .into());
            }
        }
    }
    for leg in legs {
        let base_frame = foothold_frame(world, leg.base_foothold)?;
        check_start(robot, leg.base, &base_frame, leg.step, cfg)?;
    }
    Ok(())
}

fn foothold_frame(world: &World, i: usize) -> Result<Isometry3<f64>, SimError> {
    world
        .footholds
        .get(i)
        .map(|f| f.frame)
        .ok_or(SimError::Foothold(i))
}

/// A climb being run: the climb clock and the observer, which may ask to stop.
struct ClimbRun<'r, 'o> {
    robot: &'r Robot,
    world: &'r World,
    cfg: &'r SimConfig,
    observer: &'o mut dyn FnMut(&ClimbEvent) -> ControlFlow<()>,
    /// Climb time so far, seconds.
    time: f64,
    /// The observer returned `Break`.
    stop: bool,
}

impl ClimbRun<'_, '_> {
    fn tell(&mut self, event: &ClimbEvent) {
        self.stop |= (self.observer)(event).is_break();
    }

    /// `verify_samples` from the climb clock on, with every frame forwarded to the observer
    /// on that clock as part of leg `index` (`switching`: its switch hold); the clock then
    /// advances by the run's time.
    fn run_leg(
        &mut self,
        sim: &mut Simulation,
        (step_id, samples): (&str, &[Sample]),
        target: &Isometry3<f64>,
        verdict: &dyn Fn(&[f64]) -> bool,
        (index, switching): (usize, bool),
    ) -> Result<VerifyReport, SimError> {
        let t0 = self.time;
        let (observer, stop) = (&mut *self.observer, &mut self.stop);
        let report = verify_samples(sim, step_id, samples, target, verdict, &mut |f| {
            let g = StepFrame {
                time: t0 + f.time,
                ..*f
            };
            *stop |= observer(&ClimbEvent::Frame {
                index,
                frame: &g,
                switching,
            })
            .is_break();
        })?;
        self.time += report.sim_time_s;
        Ok(report)
    }

    /// The switch from `prev` (the simulation leg `prev_index` ended in) to leg `index`: a
    /// simulation rooted at the new base takes the joint state over and holds it for
    /// [`SWITCH_HOLD_S`]; then `sim` (the leg's) is set to the state the hold ended in, and
    /// so is the first motor target in `samples`.
    fn switch(
        &mut self,
        legs: &[ClimbLeg],
        (index, prev_index): (usize, usize),
        prev: &Simulation,
        sim: &mut Simulation,
        samples: &mut [Sample],
        verdict: &dyn Fn(&[f64]) -> bool,
    ) -> Result<SwitchReport, ClimbError> {
        let (leg, cfg) = (&legs[index], self.cfg);
        let q_end = prev.joint_positions();
        let dropped = prev
            .joint_velocities()
            .iter()
            .fold(0.0, |m, v| v.abs().max(m));
        let hold_cfg = SimConfig {
            settle_s: SWITCH_HOLD_S,
            ..cfg.clone()
        };
        let mut hold_sim = Simulation::new(
            self.robot,
            self.world,
            leg.base,
            leg.base_foothold,
            &hold_cfg,
        )?;
        hold_sim.set_configuration(&q_end)?;
        let (jump, rot, worst) = max_jump(&prev.link_poses(), &hold_sim.link_poses());
        let q_new = hold_sim.joint_positions();
        let joint_jump = q_end
            .iter()
            .zip(&q_new)
            .fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()));
        // Simulated states become motor targets here, inside the joint limits: where the
        // plan touches a limit the simulated joint can be past it by the tracking error.
        let hold_samples = [Sample {
            t: 0.0,
            q: clamped_into_limits(&q_end, hold_sim.joint_limits()),
        }];
        let released = foothold_frame(self.world, legs[prev_index].base_foothold)?;
        let t0 = self.time;
        let hold = self.run_leg(
            &mut hold_sim,
            (&leg.step.id, &hold_samples),
            &released,
            verdict,
            (index, true),
        )?;
        let q_hold = hold_sim.joint_positions();
        sim.set_configuration(&q_hold)?;
        let (resume_jump_m, _, _) = max_jump(&hold_sim.link_poses(), &sim.link_poses());
        samples[0].q = clamped_into_limits(&q_hold, sim.joint_limits());
        Ok(SwitchReport {
            from_step: legs[prev_index].step.id.clone(),
            to_step: leg.step.id.clone(),
            new_base: leg.base.grasp_link().to_string(),
            time: t0,
            max_link_jump_m: jump,
            max_link_rotation_jump_rad: rot,
            worst_link: sim.link_names().get(worst).cloned().unwrap_or_default(),
            max_joint_jump_rad: joint_jump,
            dropped_joint_speed_rad_s: dropped,
            resume_jump_m,
            pass: hold.pass
                && jump.max(resume_jump_m) <= cfg.final_position_tol
                && rot <= cfg.final_orientation_tol,
            hold,
        })
    }
}

/// Runs `legs` as one climb: leg 0 from its plan's first sample at rest, every later leg in a
/// simulation rooted at its base gripper and started from the joint state the previous leg
/// (and its switch hold) ended in; the leg's motor targets start there and join its plan at
/// the second sample. `planner_in_collision(k)` is the planner's checker for leg k's base.
/// Times handed to `observer` continue across legs. The run stops at the end of a leg that
/// failed (its motion or its switch: a gripper that did not arrive cannot take the base) or
/// once `observer` returned `Break`; the report then has fewer steps and does not pass.
pub fn verify_climb<'a>(
    robot: &Robot,
    world: &World,
    legs: &[ClimbLeg],
    planner_in_collision: &dyn Fn(usize) -> PlannerVerdict<'a>,
    cfg: &SimConfig,
    observer: &mut dyn FnMut(&ClimbEvent) -> ControlFlow<()>,
) -> Result<ClimbReport, ClimbError> {
    check_legs(robot, world, legs, cfg)?;
    let mut run = ClimbRun {
        robot,
        world,
        cfg,
        observer,
        time: 0.0,
        stop: false,
    };
    let mut steps = Vec::new();
    let mut switches = Vec::new();
    // The previous leg's end: its simulation (for the link poses) and its index.
    let mut last: Option<(Simulation, usize)> = None;
    for (index, leg) in legs.iter().enumerate() {
        run.stop = false;
        run.tell(&ClimbEvent::LegStart {
            index,
            time: run.time,
        });
        let verdict = planner_in_collision(index);
        let target = foothold_frame(world, leg.target_foothold)?;
        let mut samples: Vec<Sample> = leg.step.samples.clone();
        let mut sim = Simulation::new(robot, world, leg.base, leg.base_foothold, cfg)?;
        let mut switch_pass = true;
        let previous = last.take();
        if let Some((prev, _)) = previous.as_ref().filter(|(_, i)| legs[*i].base == leg.base) {
            // The same gripper swings again: no switch, the motion goes on from the state
            // the previous leg settled in.
            let q = prev.joint_positions();
            sim.set_configuration(&q)?;
            samples[0].q = clamped_into_limits(&q, sim.joint_limits());
        } else if let Some((prev, prev_index)) = previous {
            let report = run.switch(
                legs,
                (index, prev_index),
                &prev,
                &mut sim,
                &mut samples,
                verdict.as_ref(),
            )?;
            run.tell(&ClimbEvent::Switch {
                index,
                report: &report,
            });
            switch_pass = report.pass;
            switches.push(report);
        }
        // The plan as written is held to the rates, not its first target moved to the
        // configuration the switch held.
        let rates = plan_rate_violations(&leg.step.samples, sim.joint_limits(), cfg.accel_limit);
        let report = run.run_leg(
            &mut sim,
            (&leg.step.id, &samples),
            &target,
            verdict.as_ref(),
            (index, false),
        )?;
        let report = with_rate_violations(report, rates);
        run.tell(&ClimbEvent::LegEnd {
            index,
            time: run.time,
            report: &report,
        });
        // A gripper that did not arrive cannot take the base: the climb ends at a failure.
        let failed = !report.pass || !switch_pass;
        steps.push(report);
        last = Some((sim, index));
        if run.stop || failed {
            break;
        }
    }
    Ok(climb_report(legs.len(), steps, switches, run.time))
}

/// The verdict on a climb of `n_legs` legs from the legs and switches that ran.
fn climb_report(
    n_legs: usize,
    steps: Vec<VerifyReport>,
    switches: Vec<SwitchReport>,
    sim_time_s: f64,
) -> ClimbReport {
    let contacts = steps
        .iter()
        .chain(switches.iter().map(|s| &s.hold))
        .map(|r| r.contacts.len())
        .sum();
    ClimbReport {
        pass: steps.len() == n_legs
            && steps.iter().all(|r| r.pass)
            && switches.iter().all(|s| s.pass),
        contacts,
        max_switch_jump_m: switches
            .iter()
            .map(|s| s.max_link_jump_m)
            .fold(0.0, f64::max),
        steps,
        switches,
        sim_time_s,
    }
}

/// `q` clamped into the joint limits.
fn clamped_into_limits(q: &[f64], limits: &[JointLimits]) -> Vec<f64> {
    q.iter()
        .zip(limits)
        .map(|(v, l)| v.clamp(l.lower, l.upper))
        .collect()
}
