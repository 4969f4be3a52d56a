//! State realisation: task states ↔ joint configurations of one step. A task target becomes
//! a configuration by IK on the branch nearest a neighbouring state (eq. 13 completes a 5D
//! target's frame); a configuration becomes a state, and a joint polyline the swing
//! gripper's executed arc, by forward kinematics.

use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Translation3, Unit, Vector3};

use super::space::{State, Target, frame_5d};
use crate::robot::{MAX_DOF, Robot, RobotKind};
use crate::world::Gripper;

/// Largest joint step (rad) between the FK points of [`Realizer::tip_arc_cumulative`]: the
/// chord of a 0.2 rad circular arc is within 0.17 % of the arc, and the 10° waypoint
/// segments of a task-space edge take one point each.
const ARC_JOINT_STEP: f64 = 0.2;

/// IK and FK of the swing gripper for one step (base gripper fixed), with a count of the IK
/// solutions asked for and their time.
pub struct Realizer<'a> {
    pub robot: &'a Robot,
    pub base: Gripper,
    pub dof: usize,
    robot_kind: RobotKind,
    /// The shoulder, about which eq. 13 orients a 5D grasp frame.
    shoulder: Point3<f64>,
    pub ik_calls: u64,
    /// Time spent in IK, when `timed`.
    pub ik_time: Duration,
    /// Measure `ik_time` (costs two clock reads per call).
    pub timed: bool,
}

/// max_j |a_j − b_j|
pub fn jump(a: &[f64; MAX_DOF], b: &[f64; MAX_DOF], dof: usize) -> f64 {
    (0..dof).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

impl<'a> Realizer<'a> {
    pub fn new(robot: &'a Robot, base: Gripper, robot_kind: RobotKind) -> Realizer<'a> {
        Realizer {
            robot,
            base,
            dof: robot.dof(),
            robot_kind,
            shoulder: robot.reach_centre(),
            ik_calls: 0,
            ik_time: Duration::ZERO,
            timed: false,
        }
    }

    /// A state from joints (FK for the pose).
    pub fn state_from_q(&self, q: &[f64]) -> State {
        let mut qa = [0.0; MAX_DOF];
        qa[..q.len()].copy_from_slice(q);
        let t = self.robot.swing_pose(self.base, q);
        State {
            p: t.translation.vector,
            rot: t.rotation,
            n: Unit::new_unchecked(t.rotation * Vector3::x()),
            q: qa,
        }
    }

    /// The grasp frame a target asks for, given the neighbouring state (eq. 13 in 5D).
    pub fn target_pose(&self, t: &Target, prev: &State) -> Option<Isometry3<f64>> {
        match t {
            Target::Joints(_) => None,
            Target::Pose { p, n, rot } => {
                let r = match (rot, self.robot_kind) {
                    (Some(r), _) => *r,
                    (None, RobotKind::Climbot6D) => prev.rot,
                    (None, RobotKind::Climbot5D) => {
                        frame_5d(p, n, &(prev.rot * Vector3::z()), &self.shoulder)
                    }
                };
                Some(Isometry3::from_parts(Translation3::from(*p), r))
            }
        }
    }

    /// The state for `t` on the IK branch nearest `prev` (None when unreachable there).
    pub fn realize(&mut self, t: &Target, prev: &State) -> Option<State> {
        match t {
            Target::Joints(q) => {
                if !self.robot.within_limits(&q[..self.dof]) {
                    return None;
                }
                Some(self.state_from_q(&q[..self.dof]))
            }
            Target::Pose { .. } => {
                let pose = self.target_pose(t, prev)?;
                let t0 = self.timed.then(Instant::now);
                let q = self.robot.ik_nearest(self.base, &pose, &prev.q[..self.dof]);
                self.ik_calls += 1;
                if let Some(t0) = t0 {
                    self.ik_time += t0.elapsed();
                }
                let q = q?;
                let n = match t {
                    Target::Pose { n, .. } if self.robot_kind == RobotKind::Climbot5D => *n,
                    _ => Unit::new_unchecked(pose.rotation * Vector3::x()),
                };
                Some(State {
                    p: pose.translation.vector,
                    rot: pose.rotation,
                    n,
                    q,
                })
            }
        }
    }

    /// The swing gripper's path length (base frame) along the joint polyline `path` at every
    /// waypoint, from 0: each straight joint segment is followed at ARC_JOINT_STEP, so this
    /// is the executed arc, not the chords between waypoints (a joint-space segment between
    /// waypoints 0.1 m apart can swing the gripper through 2 m).
    pub fn tip_arc_cumulative(&self, path: &[[f64; MAX_DOF]]) -> Vec<f64> {
        let dof = self.dof;
        let tip = |q: &[f64]| self.robot.swing_pose(self.base, q).translation.vector;
        let mut out = Vec::with_capacity(path.len());
        let Some(first) = path.first() else {
            return out;
        };
        out.push(0.0);
        let (mut len, mut prev) = (0.0, tip(&first[..dof]));
        for w in path.windows(2) {
            let n = (jump(&w[0], &w[1], dof) / ARC_JOINT_STEP).ceil().max(1.0) as usize;
            for k in 1..=n {
                let f = k as f64 / n as f64;
                let mut q = w[1];
                if k < n {
                    for j in 0..dof {
                        q[j] = w[0][j] + (w[1][j] - w[0][j]) * f;
                    }
                }
                let p = tip(&q[..dof]);
                len += (p - prev).norm();
                prev = p;
            }
            out.push(len);
        }
        out
    }

    /// [`Self::tip_arc_cumulative`]'s total.
    pub fn tip_arc(&self, path: &[[f64; MAX_DOF]]) -> f64 {
        self.tip_arc_cumulative(path).last().copied().unwrap_or(0.0)
    }
}
