//! The motion validator (OMPL's MotionValidator): edges of one step at a resolution.
//!
//! An edge is interpolated in its own space at most `task_step` metres / `angle_step` radians
//! apart (the paper's 40 mm), each intermediate state realised by IK nearest the previous one
//! (`realize`) with at most `max_joint_jump` of motion per joint: a state is valid when IK has
//! a solution within limits on the same branch as its neighbour (no jump between IK branches)
//! and the collision model is free. Where that straight task-space line leaves the workspace
//! or crosses a singularity, the edge becomes a straight joint-space segment to the target's
//! IK solution nearest the start (`joint_fallback`). The resulting joint polyline is what the
//! robot executes; it is proven free by conservative advancement (`collision::advance`), so
//! that no robot point moves between two checks further than the clearances allow: the
//! motion is proven free in the capsule model, not only at samples. Every segment proven is
//! kept in the step's proof cache (`proof`).

use std::time::Duration;

use super::proof::ProofCache;
use super::realize::{Realizer, jump};
use super::space::{Space, State, Target};
use crate::collision::Checker;
use crate::collision::advance::Advancement;
use crate::collision::validity::ValidityChecker;
use crate::robot::{MAX_DOF, Robot, RobotKind};

/// Resolutions of the motion validator.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct MotionConfig {
    /// Max swing-gripper translation between interpolated task states (m); the paper's 40 mm.
    pub task_step: f64,
    /// Max orientation change between interpolated task states (rad).
    pub angle_step: f64,
    /// Max joint motion between consecutive IK solutions along an edge (rad); more is
    /// bisected (4 levels) to tell fast continuous motion from a jump to another IK branch.
    /// The branches differ by far more (the shoulder and the 6D wrist by π), and the
    /// executed joint polyline is checked as it is, so this bounds only how closely it
    /// follows the task-space line (a 10° chord bows about 2 mm at 0.5 m).
    pub max_joint_jump: f64,
    /// Max motion of any robot point between two collision checks (m).
    pub sweep: f64,
    /// Fall back to a joint-space segment where task-space interpolation fails.
    pub joint_fallback: bool,
}

impl Default for MotionConfig {
    fn default() -> Self {
        MotionConfig {
            task_step: 0.04,
            angle_step: 8f64.to_radians(),
            max_joint_jump: 10f64.to_radians(),
            sweep: 0.01,
            joint_fallback: true,
        }
    }
}

/// Counters and the time split reported by `plan` and `bench`.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct MotionStats {
    pub state_checks: u64,
    pub ik_calls: u64,
    /// Task-space interpolations that failed because IK had no solution within limits.
    pub edges_unreachable: u64,
    /// Task-space interpolations that failed because the IK branch jumped (or the 5D
    /// approach sign flipped).
    pub edges_branch_jump: u64,
    /// Edges rejected by the collision model.
    pub edges_colliding: u64,
    /// Edges whose task-space interpolation failed and that were joint-space segments instead.
    pub joint_fallbacks: u64,
    /// Segments of the final path that no earlier check had proven (0 unless a stage is
    /// defective; they are checked then).
    pub unproven_segments: u64,
    #[serde(skip)]
    pub ik_time: Duration,
    #[serde(skip)]
    pub collision_time: Duration,
}

/// Validates the edges of one step.
pub struct Motion<'a> {
    pub robot: &'a Robot,
    pub space: Space,
    pub cfg: MotionConfig,
    /// Task state ↔ configuration (IK and FK), with the IK counters.
    pub realizer: Realizer<'a>,
    /// The collision checker of the step, with the check counters.
    pub validity: ValidityChecker<'a>,
    advance: Advancement,
    proof: ProofCache,
    /// The validator's own counters (the checks and IK calls are `validity`'s and
    /// `realizer`'s; [`Self::stats`] has them all).
    stats: MotionStats,
    /// The joint polyline of the edge being validated, from its start.
    waypoints: Vec<[f64; MAX_DOF]>,
    /// 0: edges are proven (conservative advancement). d > 0: an edge is checked at its end
    /// and, where it sweeps farther than `cfg.sweep`, at the 2^d − 1 points that cut its
    /// sweep into equal parts (middle first), and is not recorded as proven: the Bi-RRT's tree
    /// edges (d = 1, see `birrt`) and the shortcut's candidates (`simplify::shortcut`).
    /// [`Self::prove_polyline`] completes a proof. Set by [`Self::with_edge_probes`].
    edge_probes: u32,
}

/// Whether `f` holds at every index `1..k` (k − 1 of them), tried level by level of the
/// halving of [0, k] (the middle, then the quarters…: each index is the middle of one
/// interval), stopping at the first where it does not.
fn halving_order_all(k: usize, mut f: impl FnMut(usize) -> bool) -> bool {
    let mut level = 0;
    while (1usize << level) < k {
        for m in 0..1usize << level {
            let (mut lo, mut hi) = (0, k);
            for b in (0..level).rev() {
                let mid = (lo + hi) / 2;
                if (m >> b) & 1 == 1 {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            if hi - lo >= 2 && !f((lo + hi) / 2) {
                return false;
            }
        }
        level += 1;
    }
    true
}

/// The points `a + (i/k)(b − a)`, `i = 1..=k` (exactly `b` last), into `out`.
fn push_joint_waypoints(
    a: &[f64; MAX_DOF],
    b: &[f64; MAX_DOF],
    k: usize,
    dof: usize,
    out: &mut Vec<[f64; MAX_DOF]>,
) {
    for i in 1..=k {
        let s = i as f64 / k as f64;
        let mut w = *a;
        for j in 0..dof {
            w[j] = if s >= 1.0 {
                b[j]
            } else {
                a[j] + (b[j] - a[j]) * s
            };
        }
        out.push(w);
    }
}

impl<'a> Motion<'a> {
    pub fn new(robot: &'a Robot, checker: Checker, space: Space, cfg: MotionConfig) -> Motion<'a> {
        let base = checker.base;
        Motion {
            robot,
            realizer: Realizer::new(robot, base, space.robot_kind),
            advance: Advancement::new(robot, base),
            validity: ValidityChecker::new(robot, checker),
            space,
            cfg,
            proof: ProofCache::default(),
            stats: MotionStats::default(),
            waypoints: Vec::new(),
            edge_probes: 0,
        }
    }

    /// Measure the IK and collision time split (two clock reads per call).
    pub fn set_timed(&mut self, timed: bool) {
        self.realizer.timed = timed;
        self.validity.timed = timed;
    }

    /// Every counter of the step so far.
    pub fn stats(&self) -> MotionStats {
        MotionStats {
            state_checks: self.validity.checks,
            ik_calls: self.realizer.ik_calls,
            ik_time: self.realizer.ik_time,
            collision_time: self.validity.time,
            ..self.stats
        }
    }

    /// Validates the edge `from → to` and returns the state reached, appending the joint
    /// waypoints after `from` to `out`. `None` if IK fails or jumps, or a check collides.
    pub fn edge(
        &mut self,
        from: &State,
        to: &Target,
        out: &mut Vec<[f64; MAX_DOF]>,
    ) -> Option<State> {
        let dof = self.space.dof;
        if let Target::Joints(q) = to {
            self.reachable_joints(q)?;
            // Advanced along as the one straight segment it is, then cut into its waypoints.
            self.waypoints.clear();
            self.waypoints.push(from.q);
            self.waypoints.push(*q);
            let free = if self.edge_probes > 0 {
                self.probes_free(self.edge_probes)
            } else {
                self.advance_free()
            };
            if !free {
                self.stats.edges_colliding += 1;
                return None;
            }
            self.waypoints.truncate(1);
            push_joint_waypoints(
                &from.q,
                q,
                self.joint_pieces(&from.q, q),
                dof,
                &mut self.waypoints,
            );
            if self.edge_probes == 0 {
                self.proof.remember(&self.waypoints);
            }
            out.extend_from_slice(&self.waypoints[1..]);
            return Some(self.realizer.state_from_q(&q[..dof]));
        }
        // The end first: its IK solution nearest the start, and its check. Most failing
        // extensions end in collision, so the IK chain along the line is solved only to a
        // free end. It nearly always ends on that same solution; where it does not, the edge
        // is the straight joint segment to it, as where the chain breaks.
        if !self.line_gripper_free(from, to) {
            self.stats.edges_colliding += 1;
            return None;
        }
        let end = self.task_end(to, from)?;
        if !self.advance.end_free(&mut self.validity, &end.q) {
            self.stats.edges_colliding += 1;
            return None;
        }
        let mut st = self.task_waypoints(from, to, Some(&end))?;
        if jump(&st.q, &end.q, dof) > 0.0 {
            if !self.cfg.joint_fallback {
                self.stats.edges_branch_jump += 1;
                return None;
            }
            self.waypoints.truncate(1);
            self.waypoints.push(end.q);
            self.stats.joint_fallbacks += 1;
            st = end;
        }
        if !self.edge_polyline_free() {
            self.stats.edges_colliding += 1;
            return None;
        }
        out.extend_from_slice(&self.waypoints[1..]);
        Some(st)
    }

    /// [`Self::edge`] onto the state `exact` (RRT-Connect connecting to the other tree's
    /// node), which it returns as it is. Where the task-space interpolation ends on another
    /// IK branch (the two trees grew on different branches), the edge is the straight joint
    /// segment to `exact.q` instead, the joint fallback: decided before any check, so a
    /// branch mismatch costs no check and does not trap the connection.
    pub fn edge_onto(
        &mut self,
        from: &State,
        exact: &State,
        out: &mut Vec<[f64; MAX_DOF]>,
    ) -> Option<State> {
        let to = self.space.target_of(exact);
        if let Target::Pose { .. } = to {
            let st = self.task_waypoints(from, &to, Some(exact))?;
            if jump(&st.q, &exact.q, self.space.dof) <= 1e-6 {
                // Validated as ending on the node itself, so the path through it has no
                // segment left unproven (IK of the node's pose may differ in the last bits).
                if let Some(last) = self.waypoints.last_mut() {
                    *last = exact.q;
                }
                if !self.edge_polyline_free() {
                    self.stats.edges_colliding += 1;
                    return None;
                }
                out.extend_from_slice(&self.waypoints[1..]);
                return Some(*exact);
            }
            if !self.cfg.joint_fallback {
                self.stats.edges_branch_jump += 1;
                return None;
            }
            self.stats.joint_fallbacks += 1;
        }
        self.edge(from, &Target::Joints(exact.q), out)?;
        Some(*exact)
    }

    /// [`Self::edge`] without its checks: appends the waypoints after `from` to `out` and
    /// returns the state reached, or `None` if IK fails or jumps. Check the result with
    /// [`Self::chain_free`].
    pub fn edge_waypoints(
        &mut self,
        from: &State,
        to: &Target,
        out: &mut Vec<[f64; MAX_DOF]>,
    ) -> Option<State> {
        let dof = self.space.dof;
        if let Target::Joints(q) = to {
            self.reachable_joints(q)?;
            push_joint_waypoints(&from.q, q, self.joint_pieces(&from.q, q), dof, out);
            return Some(self.realizer.state_from_q(&q[..dof]));
        }
        let st = self.task_waypoints(from, to, None)?;
        out.extend_from_slice(&self.waypoints[1..]);
        Some(st)
    }

    /// A joint target is reached by a straight joint segment: the lerps of two
    /// configurations within the (box) limits are within them, and only the end needs its
    /// grasp frame (FK). `None` (counted unreachable) outside the limits.
    fn reachable_joints(&mut self, q: &[f64; MAX_DOF]) -> Option<()> {
        let ok = self.robot.within_limits(&q[..self.space.dof]);
        if !ok {
            self.stats.edges_unreachable += 1;
        }
        ok.then_some(())
    }

    /// Conservative advancement along the joint polyline `path` (its first point known free)
    /// as one edge, remembering its segments as proven; `Err(segment)`: the segment of
    /// `path` holding a colliding check.
    pub fn chain_free(&mut self, path: &[[f64; MAX_DOF]]) -> Result<(), usize> {
        match self.advance.prove(&mut self.validity, path, self.cfg.sweep) {
            Ok(()) => {
                self.proof.remember(path);
                Ok(())
            }
            Err(segment) => {
                self.stats.edges_colliding += 1;
                Err(segment)
            }
        }
    }

    /// Whether the swinging gripper alone clears every pole at each waypoint pose of the
    /// straight task-space edge `from → to` (`task_pieces` of them, the end first, then in
    /// halving order): a pose where it does not is a colliding waypoint of that edge,
    /// found without its inverse kinematics. A colliding shortcut candidate is nearly always
    /// stopped by the swinging gripper against a pole, so this saves the IK chain along its
    /// line. Where the chain would have broken and fallen back to a joint segment, the edge
    /// is refused instead (a valid verdict: the line is blocked).
    fn line_gripper_free(&self, from: &State, to: &Target) -> bool {
        let k = self.task_pieces(from, to);
        let free_at = |i: usize| {
            let t = self.space.interpolate(from, to, i as f64 / k as f64);
            self.realizer
                .target_pose(&t, from)
                .is_none_or(|pose| self.validity.checker.swing_gripper_free(&pose))
        };
        free_at(k) && halving_order_all(k, free_at)
    }

    /// How many pieces the IK chain of a task-space edge is solved in (before bisections):
    /// at most `task_step` and `angle_step` apart.
    fn task_pieces(&self, from: &State, to: &Target) -> usize {
        match to {
            Target::Joints(_) => unreachable!("a joint target is a joint segment"),
            Target::Pose { p, n, rot } => {
                let dp = (from.p - p).norm();
                let ang = match rot {
                    Some(r) if self.space.robot_kind == RobotKind::Climbot6D => {
                        from.rot.angle_to(r)
                    }
                    _ => from.n.angle(n),
                };
                (dp / self.cfg.task_step)
                    .max(ang / self.cfg.angle_step)
                    .ceil()
                    .max(1.0) as usize
            }
        }
    }

    /// The IK-continuous joint waypoints of the task-space edge `from → to` into `waypoints`
    /// (from `from.q`), interpolated `task_step` / `angle_step` apart, and the state reached;
    /// `None` if IK fails or jumps (no check).
    fn task_waypoints(&mut self, from: &State, to: &Target, end: Option<&State>) -> Option<State> {
        let k = self.task_pieces(from, to);
        self.waypoints.clear();
        self.waypoints.push(from.q);
        let mut prev = *from;
        let mut chained = true;
        for i in 1..=k {
            let s1 = i as f64 / k as f64;
            let s0 = (i - 1) as f64 / k as f64;
            match self.refine(from, to, (s0, s1), &prev, end, 0) {
                Some(st) => prev = st,
                None => {
                    chained = false;
                    break;
                }
            }
        }
        // The exact end: a task target with a full frame must be reached on the same branch.
        if let (true, Target::Pose { rot: Some(r), .. }, RobotKind::Climbot5D) =
            (chained, to, self.space.robot_kind)
            && prev.rot.angle_to(r) > 1e-6
        {
            self.stats.edges_branch_jump += 1;
            chained = false;
        }
        if !chained {
            // Where the straight task-space line leaves the workspace or crosses a singularity
            // (the IK branch would jump), reach the target on the IK branch nearest the start
            // by a straight joint-space segment instead: continuous, and checked the same way.
            if !self.cfg.joint_fallback {
                return None;
            }
            let st = self.task_end(to, from)?;
            self.waypoints.clear();
            self.waypoints.push(from.q);
            self.waypoints.push(st.q);
            self.stats.joint_fallbacks += 1;
            prev = st;
        }
        Some(prev)
    }

    /// The state for the task target `to` on the IK branch nearest `from`: where a task
    /// edge ends when its IK chain breaks. A 5D target with a full frame must be reached
    /// with that frame.
    fn task_end(&mut self, to: &Target, from: &State) -> Option<State> {
        let st = self.realizer.realize(to, from)?;
        if let (Target::Pose { rot: Some(r), .. }, RobotKind::Climbot5D) =
            (to, self.space.robot_kind)
            && st.rot.angle_to(r) > 1e-6
        {
            return None;
        }
        Some(st)
    }

    /// How many pieces of at most `max_joint_jump` the joint segment `a → b` is cut into.
    fn joint_pieces(&self, a: &[f64; MAX_DOF], b: &[f64; MAX_DOF]) -> usize {
        (jump(a, b, self.space.dof) / self.cfg.max_joint_jump)
            .ceil()
            .max(1.0) as usize
    }

    /// The swing gripper's arc along the joint segment `a → b` as [`Self::edge`] would
    /// return it (the same waypoints), known before any check; `scratch` is overwritten.
    pub fn joint_segment_arc(
        &self,
        a: &[f64; MAX_DOF],
        b: &[f64; MAX_DOF],
        scratch: &mut Vec<[f64; MAX_DOF]>,
    ) -> f64 {
        scratch.clear();
        scratch.push(*a);
        push_joint_waypoints(a, b, self.joint_pieces(a, b), self.space.dof, scratch);
        self.realizer.tip_arc(scratch)
    }

    /// IK-continuous states from s0 (state `prev`) to s1, bisecting where a joint jumps.
    /// `end`: a state already solved for `to` itself, taken as the last one where it is a
    /// continuous step (one IK solution fewer per edge).
    fn refine(
        &mut self,
        from: &State,
        to: &Target,
        (s0, s1): (f64, f64),
        prev: &State,
        end: Option<&State>,
        depth: u32,
    ) -> Option<State> {
        let known = end.filter(|e| {
            s1 >= 1.0 && jump(&e.q, &prev.q, self.space.dof) <= self.cfg.max_joint_jump
        });
        let solved = match known {
            Some(e) => Some(*e),
            None => self
                .realizer
                .realize(&self.space.interpolate(from, to, s1), prev),
        };
        let Some(st) = solved else {
            self.stats.edges_unreachable += 1;
            return None;
        };
        if jump(&st.q, &prev.q, self.space.dof) <= self.cfg.max_joint_jump {
            self.waypoints.push(st.q);
            return Some(st);
        }
        if depth >= 4 {
            self.stats.edges_branch_jump += 1;
            return None;
        }
        let mid = 0.5 * (s0 + s1);
        let m = self.refine(from, to, (s0, mid), prev, end, depth + 1)?;
        self.refine(from, to, (mid, s1), &m, end, depth + 1)
    }

    /// An edge's polyline check: proven ([`Self::polyline_free`]), or its probes
    /// (`edge_probes`).
    fn edge_polyline_free(&mut self) -> bool {
        if self.edge_probes > 0 {
            self.probes_free(self.edge_probes)
        } else {
            self.polyline_free()
        }
    }

    /// The end and the 2^depth − 1 probes of `waypoints` (`Advancement::probe`).
    fn probes_free(&mut self, depth: u32) -> bool {
        self.advance
            .probe(&mut self.validity, &self.waypoints, depth, self.cfg.sweep)
            .is_ok()
    }

    /// Conservative advancement along `waypoints` (`Advancement::prove`).
    fn advance_free(&mut self) -> bool {
        self.advance
            .prove(&mut self.validity, &self.waypoints, self.cfg.sweep)
            .is_ok()
    }

    /// [`Self::advance_free`], remembering the segments it proves free.
    fn polyline_free(&mut self) -> bool {
        if !self.advance_free() {
            return false;
        }
        self.proof.remember(&self.waypoints);
        true
    }

    /// Proves the joint polyline `path` free (its first point known free) unless each of its
    /// segments already is: the edges that [`Self::edge_probes`] left unproven.
    pub fn prove_polyline(&mut self, path: &[[f64; MAX_DOF]]) -> bool {
        if self.proof.all_proven(path) {
            return true;
        }
        self.waypoints.clear();
        self.waypoints.extend_from_slice(path);
        let free = self.polyline_free();
        if !free {
            self.stats.edges_colliding += 1;
        }
        free
    }

    /// `f` with edges checked by `probes` (see [`Self::edge_probes`]), proven again after.
    pub fn with_edge_probes<T>(&mut self, probes: u32, f: impl FnOnce(&mut Self) -> T) -> T {
        self.edge_probes = probes;
        let out = f(self);
        self.edge_probes = 0;
        out
    }

    /// The safety net on an assembled path: every segment must be one that an edge or
    /// polyline check of this step proved free (same endpoints); any other segment — a defect
    /// upstream, such as a splice nobody checked — is validated now. Cheap where the stages
    /// before are right, and as sound as a full re-validation where they are not.
    pub fn proven_path_free(&mut self, path: &[[f64; MAX_DOF]]) -> bool {
        for w in path.windows(2) {
            if self.proof.is_proven(&w[0], &w[1]) {
                continue;
            }
            self.stats.unproven_segments += 1;
            if !self.joint_path_free(w) {
                return false;
            }
        }
        path.len() != 1 || self.validity.free(&path[0][..self.space.dof])
    }

    /// Validates an arbitrary joint polyline (its first point included).
    pub fn joint_path_free(&mut self, path: &[[f64; MAX_DOF]]) -> bool {
        let Some(first) = path.first() else {
            return true;
        };
        if !self.validity.free(&first[..self.space.dof]) {
            return false;
        }
        self.waypoints.clear();
        self.waypoints.extend_from_slice(path);
        path.len() < 2 || self.polyline_free()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{SpaceKind, StepRequest};
    use crate::world::World;

    /// A joint-space motion validator for paper-5d S1 and a free IK solution at each end:
    /// the straight joint segment between them runs through a pole.
    fn s1_motion(robot: &Robot) -> (Motion<'_>, [f64; MAX_DOF], [f64; MAX_DOF]) {
        let world = World::load("paper-5d").unwrap();
        let req = StepRequest::from_step(world.step("S1").unwrap());
        let checker = Checker::new(robot, &world, req.base, req.base_foothold, 0.005);
        let mut motion = Motion::new(
            robot,
            checker,
            Space::new(robot, SpaceKind::Joint),
            MotionConfig::default(),
        );
        let inv = world.footholds[req.base_foothold].frame.inverse();
        let mut free_ik = |fh: usize| -> [f64; MAX_DOF] {
            let q = robot
                .ik_all(req.base, &(inv * world.footholds[fh].frame))
                .into_iter()
                .find(|q| motion.validity.free(q))
                .unwrap();
            let mut a = [0.0; MAX_DOF];
            a[..q.len()].copy_from_slice(&q);
            a
        };
        let (s, g) = (free_ik(req.from), free_ik(req.to));
        (motion, s, g)
    }

    /// The halving order visits every interior index once, the middle first.
    #[test]
    fn halving_order_visits_every_interior_index_once() {
        for k in 0..300 {
            let mut seen = Vec::new();
            assert!(halving_order_all(k, |i| {
                seen.push(i);
                true
            }));
            if k >= 2 {
                assert_eq!(seen[0], k / 2);
            }
            seen.sort_unstable();
            assert_eq!(seen, (1..k.max(1)).collect::<Vec<_>>(), "k = {k}");
        }
        let mut calls = 0;
        assert!(!halving_order_all(9, |i| {
            calls += 1;
            i != 4
        }));
        assert_eq!(calls, 1);
    }

    /// The final safety net passes segments that a polyline check proved free without new
    /// checks, and checks (and rejects) a segment nobody proved: here the straight joint
    /// segment between free foothold configurations of S1, which runs through a pole.
    #[test]
    fn proven_path_check_skips_proven_segments_and_rejects_an_unchecked_colliding_one() {
        let robot = Robot::builtin("climbot5d").unwrap();
        let (mut motion, s, g) = s1_motion(&robot);
        assert!(!motion.proven_path_free(&[s, g]));
        assert_eq!(motion.stats().unproven_segments, 1);

        // A short free segment, proven once, passes again without a single new check.
        let mut near = s;
        near[0] += 0.01;
        assert!(motion.joint_path_free(&[s, near]));
        let checks = motion.stats().state_checks;
        assert!(motion.proven_path_free(&[near, s]));
        assert_eq!(motion.stats().state_checks, checks);
        assert_eq!(motion.stats().unproven_segments, 1);
    }

    /// A chain check that fails names a segment that does hold a colliding configuration,
    /// and not one before the first that collides: the colliding straight segment of S1 cut
    /// into free pieces up to just before its first colliding sample, then four more.
    #[test]
    fn a_failed_chain_check_names_a_segment_that_collides() {
        let robot = Robot::builtin("climbot5d").unwrap();
        let (mut motion, s, g) = s1_motion(&robot);
        let at = |t: f64| {
            let mut q = s;
            for j in 0..MAX_DOF {
                q[j] = s[j] + (g[j] - s[j]) * t;
            }
            q
        };
        let first = (1..=1000)
            .map(|k| k as f64 / 1000.0)
            .find(|t| !motion.validity.free(&at(*t)[..robot.dof()]))
            .unwrap();
        let mut params = vec![0.0, 0.25 * first, 0.5 * first, 0.75 * first, 0.95 * first];
        params.extend((1..=4).map(|k| first + (1.0 - first) * k as f64 / 4.0));
        let path: Vec<[f64; MAX_DOF]> = params.iter().map(|t| at(*t)).collect();
        let n = path.len() - 1;
        let segment = motion.chain_free(&path).unwrap_err();
        let mut collides = |i: usize| {
            (0..=200).any(|k| {
                let f = k as f64 / 200.0;
                let q: Vec<f64> = (0..robot.dof())
                    .map(|j| path[i][j] + (path[i + 1][j] - path[i][j]) * f)
                    .collect();
                !motion.validity.free(&q)
            })
        };
        assert!(collides(segment), "segment {segment} of {n} is free");
        // Every check of the walk before the failing one was free, so it cannot name a
        // segment before the first that collides.
        let first_colliding = (0..n).find(|&i| collides(i)).unwrap();
        assert!(segment >= first_colliding);
    }

    /// RRT-Connect reaching the other tree's node on another IK branch: `edge` lands on its
    /// own branch (the old trap), `edge_onto` returns the node itself, through the straight
    /// joint segment to its configuration. Random free Climbot-6D poses of paper-6d S1 with
    /// two IK solutions joined by a free joint segment.
    #[test]
    fn a_connection_onto_another_ik_branch_is_a_joint_segment_ending_on_the_node() {
        use rand::{Rng, SeedableRng};
        let robot = Robot::builtin("climbot6d").unwrap();
        let world = World::load("paper-6d").unwrap();
        let req = StepRequest::from_step(world.step("S1").unwrap());
        let checker = Checker::new(&robot, &world, req.base, req.base_foothold, 0.005);
        let space = Space::new(&robot, SpaceKind::Task);
        let mut motion = Motion::new(&robot, checker, space, MotionConfig::default());
        let dof = robot.dof();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut cases = 0;
        for _ in 0..4000 {
            let qa: Vec<f64> = robot
                .joints
                .iter()
                .map(|j| rng.gen_range(j.lower..j.upper))
                .collect();
            if !motion.validity.free(&qa) {
                continue;
            }
            let pose = robot.swing_pose(req.base, &qa);
            let from = motion.realizer.state_from_q(&qa);
            let Some(qb) = robot.ik_all(req.base, &pose).into_iter().find(|qb| {
                let b = motion.realizer.state_from_q(qb);
                jump(&from.q, &b.q, dof) > 0.1 && motion.joint_path_free(&[from.q, b.q])
            }) else {
                continue;
            };
            let node = motion.realizer.state_from_q(&qb);
            let mut out = Vec::new();
            let own = motion.edge(&from, &motion.space.target_of(&node), &mut out);
            assert!(own.is_none_or(|st| jump(&st.q, &node.q, dof) > 1e-6));
            out.clear();
            let fallbacks = motion.stats().joint_fallbacks;
            let st = motion.edge_onto(&from, &node, &mut out).unwrap();
            assert_eq!(st.q, node.q);
            assert_eq!(out.last(), Some(&node.q));
            assert_eq!(motion.stats().joint_fallbacks, fallbacks + 1);
            // A straight joint segment: every waypoint is on the line from `from.q`.
            let k = (0..dof)
                .max_by(|&x, &y| {
                    let d = |j: usize| (node.q[j] - from.q[j]).abs();
                    d(x).total_cmp(&d(y))
                })
                .unwrap();
            for w in &out {
                let t = (w[k] - from.q[k]) / (node.q[k] - from.q[k]);
                for (j, x) in w.iter().enumerate().take(dof) {
                    let on_line = from.q[j] + t * (node.q[j] - from.q[j]);
                    assert!((x - on_line).abs() < 1e-9);
                }
            }
            cases += 1;
            if cases == 20 {
                break;
            }
        }
        assert_eq!(cases, 20, "too few poses with two free joined IK branches");
    }
}
