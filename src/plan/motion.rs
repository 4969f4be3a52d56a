//! State validity and motion validation (OMPL's StateValidityChecker + MotionValidator).
//!
//! A state is valid when IK has a solution within limits on the same branch as its
//! neighbour (no jump between IK branches) and the collision model is free. An edge is
//! interpolated in its own space at most `task_step` metres / `angle_step` radians apart
//! (the paper's 40 mm), each intermediate state solved by IK nearest the previous one with
//! at most `max_joint_jump` of motion per joint. Where that straight task-space line leaves
//! the workspace or crosses a singularity, the edge becomes a straight joint-space segment
//! to the target's IK solution nearest the start (`joint_fallback`). The resulting joint
//! polyline is what the robot executes; it is collision-checked by conservative
//! advancement, so that no robot point moves between two checks further than the
//! clearances allow (never more than `sweep` = 2 × margin near obstacles): the motion is
//! proven free in the capsule model, not only at samples.

use foldhash::fast::FixedState;
use std::collections::HashSet;
use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Translation3, Vector3};

use super::space::{Space, State, Target, frame_5d};
use crate::collision::Checker;
use crate::robot::{MAX_DOF, Robot, RobotKind};
use crate::world::Gripper;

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

/// Validates states and edges of one step.
pub struct Motion<'a> {
    pub robot: &'a Robot,
    pub checker: Checker,
    pub space: Space,
    pub cfg: MotionConfig,
    pub stats: MotionStats,
    base: Gripper,
    sweep_radii: [f64; MAX_DOF],
    shoulder: Point3<f64>,
    waypoints: Vec<[f64; MAX_DOF]>,
    /// Conservative advancement: clearances at the last check (A) and the next (B), and
    /// each entry's allowed motion.
    clear_a: Vec<f64>,
    clear_b: Vec<f64>,
    clear_end: Vec<f64>,
    allow: Vec<f64>,
    /// Scratch of `reach`, each entry's motion along each polyline segment, and each
    /// segment's sweep (`end_and_probes_free`).
    left: Vec<f64>,
    seg_motion: Vec<f64>,
    seg_sweep: Vec<f64>,
    /// `Checker::motion_bound` at the walk's last checked position for the rest of its
    /// segment: over a fraction Δ of it, entry k moves at most `Δ·v + Δ²·w/2` with
    /// `(v, w) = near[k]`, computed only where the static bound does not suffice (NaN until).
    near: Vec<(f64, f64)>,
    /// Every joint segment a polyline check has proven free (exact endpoints, either order).
    proven: HashSet<SegmentKey, FixedState>,
    /// The last free edge ends' clearances (see `refill_end_clearances`).
    clearance_cache: ClearanceCache,
    /// After `advance_along_polyline` found a collision: the segment of `waypoints` holding
    /// the colliding check.
    failed_segment: usize,
    /// Measure IK and collision time (costs two clock reads per call).
    pub timed: bool,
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

/// A joint segment by the bits of its endpoints, the smaller end first.
type SegmentKey = [u64; 2 * MAX_DOF];

fn segment_key(a: &[f64; MAX_DOF], b: &[f64; MAX_DOF]) -> SegmentKey {
    let bits = |q: &[f64; MAX_DOF]| q.map(f64::to_bits);
    let (a, b) = (bits(a), bits(b));
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let mut key = [0; 2 * MAX_DOF];
    key[..MAX_DOF].copy_from_slice(&lo);
    key[MAX_DOF..].copy_from_slice(&hi);
    key
}

/// Clearances of the last `CLEARANCE_CACHE` free edge ends, by the bits of `q` and
/// the cap (unused joints are 0), replaced round-robin.
#[derive(Default)]
struct ClearanceCache {
    keys: Vec<[u64; MAX_DOF + 1]>,
    values: Vec<Vec<f64>>,
    next: usize,
}

const CLEARANCE_CACHE: usize = 8;

impl ClearanceCache {
    fn key(q: &[f64; MAX_DOF], cap: f64) -> [u64; MAX_DOF + 1] {
        let mut key = [cap.to_bits(); MAX_DOF + 1];
        for (k, x) in key.iter_mut().zip(q) {
            *k = x.to_bits();
        }
        key
    }

    fn get(&self, key: &[u64; MAX_DOF + 1]) -> Option<&Vec<f64>> {
        self.keys
            .iter()
            .position(|k| k == key)
            .map(|i| &self.values[i])
    }

    fn put(&mut self, key: [u64; MAX_DOF + 1], value: &[f64]) {
        if self.keys.len() < CLEARANCE_CACHE {
            self.keys.push(key);
            self.values.push(value.to_vec());
        } else {
            self.keys[self.next] = key;
            self.values[self.next].clear();
            self.values[self.next].extend_from_slice(value);
            self.next = (self.next + 1) % CLEARANCE_CACHE;
        }
    }
}

/// Clearances are computed up to this (m): beyond it the sphere bounds suffice, and a
/// stride is bounded by the motion budget anyway.
const CLEARANCE_CAP: f64 = 0.04;

/// Largest joint step (rad) between the FK points of `Motion::tip_arc_cumulative`: the
/// chord of a 0.2 rad circular arc is within 0.17 % of the arc, and the 10° waypoint
/// segments of a task-space edge take one point each.
const ARC_JOINT_STEP: f64 = 0.2;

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

/// max_j |a_j − b_j|
fn jump(a: &[f64; MAX_DOF], b: &[f64; MAX_DOF], dof: usize) -> f64 {
    (0..dof).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

impl<'a> Motion<'a> {
    pub fn new(robot: &'a Robot, checker: Checker, space: Space, cfg: MotionConfig) -> Motion<'a> {
        let base = checker.base;
        Motion {
            robot,
            sweep_radii: robot.joint_sweep_radii(base),
            shoulder: robot.reach_centre(),
            checker,
            space,
            cfg,
            stats: MotionStats::default(),
            base,
            waypoints: Vec::new(),
            clear_a: Vec::new(),
            clear_b: Vec::new(),
            clear_end: Vec::new(),
            allow: Vec::new(),
            left: Vec::new(),
            seg_motion: Vec::new(),
            seg_sweep: Vec::new(),
            near: Vec::new(),
            proven: HashSet::default(),
            clearance_cache: ClearanceCache::default(),
            failed_segment: 0,
            timed: false,
            edge_probes: 0,
        }
    }

    pub fn base(&self) -> Gripper {
        self.base
    }

    /// The swing gripper's path length (base frame) along the joint polyline `path` at every
    /// waypoint, from 0: each straight joint segment is followed at ARC_JOINT_STEP, so this
    /// is the executed arc, not the chords between waypoints (a joint-space segment between
    /// waypoints 0.1 m apart can swing the gripper through 2 m).
    pub fn tip_arc_cumulative(&self, path: &[[f64; MAX_DOF]]) -> Vec<f64> {
        let dof = self.space.dof;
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

    /// A state from joints (FK for the pose).
    pub fn state_from_q(&self, q: &[f64]) -> State {
        let mut qa = [0.0; MAX_DOF];
        qa[..q.len()].copy_from_slice(q);
        let t = self.robot.swing_pose(self.base, q);
        State {
            p: t.translation.vector,
            rot: t.rotation,
            n: nalgebra::Unit::new_unchecked(t.rotation * Vector3::x()),
            q: qa,
        }
    }

    /// The grasp frame a target asks for, given the neighbouring state (eq. 13 in 5D).
    fn target_pose(&self, t: &Target, prev: &State) -> Option<Isometry3<f64>> {
        match t {
            Target::Joints(_) => None,
            Target::Pose { p, n, rot } => {
                let r = match (rot, self.space.robot_kind) {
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
                if !self.robot.within_limits(&q[..self.space.dof]) {
                    return None;
                }
                Some(self.state_from_q(&q[..self.space.dof]))
            }
            Target::Pose { .. } => {
                let pose = self.target_pose(t, prev)?;
                let t0 = self.timed.then(Instant::now);
                let q = self
                    .robot
                    .ik_nearest(self.base, &pose, &prev.q[..self.space.dof]);
                self.stats.ik_calls += 1;
                if let Some(t0) = t0 {
                    self.stats.ik_time += t0.elapsed();
                }
                let q = q?;
                let n = match t {
                    Target::Pose { n, .. } if self.space.robot_kind == RobotKind::Climbot5D => *n,
                    _ => nalgebra::Unit::new_unchecked(pose.rotation * Vector3::x()),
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

    /// Collision check of one configuration (counts as a state check).
    pub fn collision_free(&mut self, q: &[f64]) -> bool {
        let t0 = self.timed.then(Instant::now);
        let free = !self.checker.in_collision(self.robot, q);
        self.stats.state_checks += 1;
        if let Some(t0) = t0 {
            self.stats.collision_time += t0.elapsed();
        }
        free
    }

    /// Σ |Δq_j|·R_j: how far any robot point can move along a straight joint segment.
    pub fn sweep_bound(&self, a: &[f64; MAX_DOF], b: &[f64; MAX_DOF]) -> f64 {
        (0..self.space.dof)
            .map(|j| (a[j] - b[j]).abs() * self.sweep_radii[j])
            .sum()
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
                self.end_and_probes_free(self.edge_probes)
            } else {
                self.advance_along_polyline()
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
                self.remember_proven();
            }
            out.extend_from_slice(&self.waypoints[1..]);
            return Some(self.state_from_q(&q[..dof]));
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
        if !self.refill_end_clearances(&end.q, CLEARANCE_CAP) {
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
            return Some(self.state_from_q(&q[..dof]));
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
        self.waypoints.clear();
        self.waypoints.extend_from_slice(path);
        if self.polyline_free() {
            Ok(())
        } else {
            self.stats.edges_colliding += 1;
            Err(self.failed_segment)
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
            self.target_pose(&t, from)
                .is_none_or(|pose| self.checker.swing_gripper_free(&pose))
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
        let st = self.realize(to, from)?;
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
        self.tip_arc(scratch)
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
            None => self.realize(&self.space.interpolate(from, to, s1), prev),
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

    /// An edge's polyline check: [`Self::polyline_free`], or its probes (`edge_probes`).
    fn edge_polyline_free(&mut self) -> bool {
        if self.edge_probes > 0 {
            self.end_and_probes_free(self.edge_probes)
        } else {
            self.polyline_free()
        }
    }

    /// Proves the joint polyline `path` free (its first point known free) unless each of its
    /// segments already is: the edges that [`Self::edge_probes`] left unproven.
    pub fn prove_polyline(&mut self, path: &[[f64; MAX_DOF]]) -> bool {
        let proven = path
            .windows(2)
            .all(|w| w[0] == w[1] || self.proven.contains(&segment_key(&w[0], &w[1])));
        if proven {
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

    /// [`Self::advance_along_polyline`], remembering the segments it proves free.
    fn polyline_free(&mut self) -> bool {
        if !self.advance_along_polyline() {
            return false;
        }
        self.remember_proven();
        true
    }

    /// Records every segment of `waypoints` as proven free (`proven_path_free`).
    fn remember_proven(&mut self) {
        for w in self.waypoints.windows(2) {
            self.proven.insert(segment_key(&w[0], &w[1]));
        }
    }

    /// Checks the joint polyline in `self.waypoints` (its first point is known valid):
    /// the end and the middle first (where collisions are likely), then conservative
    /// advancement from the start, per link (against the poles) and per self pair, with
    /// motion bounded by its own joints' radii (`Checker::rates`); see the proof inside. In
    /// open space strides are long; near obstacles they shrink to 2m of motion.
    fn advance_along_polyline(&mut self) -> bool {
        if self.waypoints.len() < 2 {
            return true;
        }
        if !self.end_and_probes_free(1) {
            return false;
        }
        let cap = CLEARANCE_CAP;
        // Conservative advancement with a budget per link (vs the poles) and per self pair.
        // Two checked configurations A and B with clearances c_A, c_B (per entry k) prove
        // the stretch between them free (clearance ≥ 0 throughout) when entry k's points
        // travel at most c_A + c_B on it (bounded by its joints' static rates, and on the
        // rest of A's segment also by `measure_near`'s bound at A): at a point s along,
        // clearance ≥ max(c_A − s, c_B − (L − s)) ≥ (c_A + c_B − L)/2. The next check is
        // placed optimistically at c_A + m + (c_A − m)/2 (as if B were half as far beyond
        // the margin as A), and where B turns out nearer an obstacle than that, at c_A + m,
        // which is always enough (a free B has c_B ≥ m). B is rarely as clear as A, so a
        // bolder 2·c_A wastes more checks than it saves.
        let first = self.waypoints[0];
        self.failed_segment = 0;
        if !self.refill_end_clearances(&first, cap) {
            return false;
        }
        std::mem::swap(&mut self.clear_a, &mut self.clear_b);
        self.measure_segments();
        let mut at = (0usize, 0.0f64);
        self.measure_near(at);
        loop {
            let optimistic = self.reach_with(at, 0.5);
            let mut safe = None;
            let b = match optimistic {
                Some(b) => {
                    if !self.refill_clearances(&self.point_on(b), cap) {
                        self.failed_segment = b.0;
                        return false;
                    }
                    b
                }
                None => {
                    // The end was checked first: reaching it within c_A + m needs no check.
                    match self.reach_with(at, 0.0) {
                        None => return true,
                        s => safe = s,
                    }
                    self.clear_b.clone_from(&self.clear_end);
                    self.end_point()
                }
            };
            if self.proves(at, b) {
                if optimistic.is_none() {
                    return true;
                }
                std::mem::swap(&mut self.clear_a, &mut self.clear_b);
                at = b;
                self.measure_near(at);
                continue;
            }
            // B is nearer an obstacle than A: the safe stride c_A + m (never beyond B).
            let Some(s) = safe.or_else(|| self.reach_with(at, 0.0)) else {
                return true; // the checked end is within the safe stride
            };
            if !self.refill_clearances(&self.point_on(s), cap) {
                self.failed_segment = s.0;
                return false;
            }
            std::mem::swap(&mut self.clear_a, &mut self.clear_b);
            at = s;
            self.measure_near(at);
        }
    }

    /// The polyline's end (its clearances kept in `clear_end` for the last stride of
    /// [`Self::advance_along_polyline`], whose first checks these are with `depth` 1), then,
    /// where it sweeps farther than `cfg.sweep`, the 2^depth − 1 points that cut its sweep
    /// into equal parts, the middle first, then the quarters, and so on.
    fn end_and_probes_free(&mut self, depth: u32) -> bool {
        let n = self.waypoints.len();
        if n < 2 {
            return true;
        }
        let last = self.waypoints[n - 1];
        self.failed_segment = n - 2;
        if !self.refill_end_clearances(&last, CLEARANCE_CAP) {
            return false;
        }
        std::mem::swap(&mut self.clear_end, &mut self.clear_b);
        let mut seg_sweep = std::mem::take(&mut self.seg_sweep);
        seg_sweep.clear();
        seg_sweep
            .extend((1..n).map(|i| self.sweep_bound(&self.waypoints[i - 1], &self.waypoints[i])));
        let total: f64 = seg_sweep.iter().sum();
        let mut free = true;
        if total > self.cfg.sweep {
            'probes: for level in 1..=depth {
                let parts = 1u32 << level;
                for k in (1..parts).step_by(2) {
                    let p = self.point_at(&seg_sweep, total * k as f64 / parts as f64);
                    self.failed_segment = p.0;
                    if !self.collision_free(&self.point_on(p)[..self.space.dof]) {
                        free = false;
                        break 'probes;
                    }
                }
            }
        }
        self.seg_sweep = seg_sweep;
        free
    }

    /// `f` with edges checked by `probes` (see [`Self::edge_probes`]), proven again after.
    pub fn with_edge_probes<T>(&mut self, probes: u32, f: impl FnOnce(&mut Self) -> T) -> T {
        self.edge_probes = probes;
        let out = f(self);
        self.edge_probes = 0;
        out
    }

    /// [`Self::reach`] with every entry allowed c_A + m + boldness·(c_A − m) of motion
    /// (boldness 0: the stride a free next check always proves).
    fn reach_with(&mut self, at: (usize, f64), boldness: f64) -> Option<(usize, f64)> {
        let margin = self.checker.margin;
        self.allow.clear();
        self.allow.extend(
            self.clear_a
                .iter()
                .map(|c| c + margin + boldness * (c - margin)),
        );
        self.reach(at)
    }

    /// The polyline's end as a walk position.
    fn end_point(&self) -> (usize, f64) {
        (self.waypoints.len() - 2, 1.0)
    }

    /// The configuration at walk position `(segment, fraction)`.
    fn point_on(&self, (seg, f): (usize, f64)) -> [f64; MAX_DOF] {
        let (a, b) = (self.waypoints[seg], self.waypoints[seg + 1]);
        if f >= 1.0 {
            return b;
        }
        let mut q = [0.0; MAX_DOF];
        for j in 0..self.space.dof {
            q[j] = a[j] + (b[j] - a[j]) * f;
        }
        q
    }

    /// How far every entry moves along each whole segment of the polyline (its joints'
    /// rates), into `seg_motion` (segment-major).
    fn measure_segments(&mut self) {
        let rates = self.checker.rates();
        self.seg_motion.clear();
        for w in self.waypoints.windows(2) {
            for row in rates {
                self.seg_motion.push(
                    (0..self.space.dof)
                        .map(|j| (w[1][j] - w[0][j]).abs() * row[j])
                        .sum(),
                );
            }
        }
    }

    /// Entry `k`'s motion along the whole of segment `seg`.
    fn segment_motion(&self, seg: usize, k: usize) -> f64 {
        self.seg_motion[seg * self.checker.rates().len() + k]
    }

    /// The configuration-dependent motion bounds at walk position `at`, just checked (its
    /// link poses are the checker's), for the rest of its segment. Each entry's bound is
    /// computed only where its static one would end a stride or fail a proof.
    fn measure_near(&mut self, at: (usize, f64)) {
        let q = self.point_on(at);
        let (a, b) = (self.waypoints[at.0], self.waypoints[at.0 + 1]);
        let dof = self.space.dof;
        let mut dq = [0.0; MAX_DOF];
        for j in 0..dof {
            dq[j] = b[j] - a[j];
        }
        self.checker
            .prepare_motion(self.robot, &q[..dof], &dq[..dof]);
        self.near.clear();
        self.near
            .resize(self.checker.rates().len(), (f64::NAN, f64::NAN));
    }

    /// Entry `k`'s configuration-dependent bound at the walk's last checked position.
    fn near_bound(&mut self, k: usize) -> (f64, f64) {
        if self.near[k].0.is_nan() {
            self.near[k] = self.checker.motion_bound(k);
        }
        self.near[k]
    }

    /// Entry `k`'s motion over a fraction `span` of segment `seg` from the walk's last
    /// checked position in it: the static bound, or where it exceeds `enough` the smaller of
    /// it and the configuration-dependent one (computed then). `enough` = ∞: the smaller of
    /// the two where the latter is already computed, else the static one.
    fn near_motion(&mut self, seg: usize, k: usize, span: f64, enough: f64) -> f64 {
        let fixed = span * self.segment_motion(seg, k);
        if fixed <= enough && (enough.is_finite() || self.near[k].0.is_nan()) {
            return fixed;
        }
        let (v, w) = self.near_bound(k);
        (span * v + 0.5 * span * span * w).min(fixed)
    }

    /// The largest fraction of segment `seg` from the walk's last checked position over
    /// which entry `k` moves at most `allow` (the larger of the two bounds' spans, since the
    /// motion is the smaller of two increasing bounds); the static span alone where it is
    /// already `enough` (the configuration-dependent one can only be longer).
    fn near_span(&mut self, seg: usize, k: usize, allow: f64, enough: f64) -> f64 {
        let fixed = self.segment_motion(seg, k);
        let by_fixed = if fixed > 0.0 {
            allow / fixed
        } else {
            f64::INFINITY
        };
        if by_fixed >= enough {
            return by_fixed;
        }
        let (v, w) = self.near_bound(k);
        // The root of w·Δ²/2 + v·Δ = allow, in the form without cancellation.
        let by_near = if v > 0.0 || w > 0.0 {
            2.0 * allow / (v + (v * v + 2.0 * w * allow).sqrt())
        } else {
            f64::INFINITY
        };
        by_fixed.max(by_near)
    }

    /// Walking from `at`, the first position where some entry `k` has moved `allow[k]`, or
    /// `None` when the end comes first.
    fn reach(&mut self, (mut seg, mut f): (usize, f64)) -> Option<(usize, f64)> {
        let n_seg = self.waypoints.len() - 1;
        let mut left = std::mem::take(&mut self.left);
        left.clear();
        left.extend_from_slice(&self.allow);
        let first = seg;
        let found = loop {
            let mut df = f64::INFINITY;
            for (k, &l) in left.iter().enumerate() {
                if seg == first {
                    // An entry whose static span is already longer than the shortest so
                    // far cannot end the stride: its bound is not needed.
                    df = df.min(self.near_span(seg, k, l, df));
                } else {
                    let m = self.segment_motion(seg, k);
                    if m > 0.0 {
                        df = df.min(l / m);
                    }
                }
            }
            if f + df < 1.0 {
                break Some((seg, f + df));
            }
            for (k, l) in left.iter_mut().enumerate() {
                *l -= if seg == first {
                    // The bound where it was computed (the entries that could end the stride).
                    self.near_motion(seg, k, 1.0 - f, f64::INFINITY)
                } else {
                    (1.0 - f) * self.segment_motion(seg, k)
                };
            }
            seg += 1;
            f = 0.0;
            if seg == n_seg {
                break None;
            }
        };
        self.left = left;
        found
    }

    /// Whether every entry moves at most `clear_a + clear_b` between walk positions `a` ≤ `b`.
    fn proves(&mut self, (sa, fa): (usize, f64), (sb, fb): (usize, f64)) -> bool {
        for k in 0..self.clear_a.len() {
            let budget = self.clear_a[k] + self.clear_b[k];
            let (span, rest) = if sa == sb {
                (fb - fa, 0.0)
            } else {
                let whole: f64 = (sa + 1..sb).map(|s| self.segment_motion(s, k)).sum();
                (1.0 - fa, whole + fb * self.segment_motion(sb, k))
            };
            if self.near_motion(sa, k, span, budget - rest) + rest > budget {
                return false;
            }
        }
        true
    }

    /// [`Self::refill_clearances`] for an edge's ends. An edge starts where an earlier one
    /// ended (RRT-Connect's chain, the shortcut's repeated start, the spline's pieces), so
    /// the clearances of the last free ends are kept: they are a function of `q` alone
    /// (exact distances, capped; the checker's culling only skips pairs that cannot be the
    /// minimum), so the plans are the same.
    fn refill_end_clearances(&mut self, q: &[f64; MAX_DOF], cap: f64) -> bool {
        let key = ClearanceCache::key(q, cap);
        if let Some(c) = self.clearance_cache.get(&key) {
            self.clear_b.clone_from(c);
            return true;
        }
        if !self.refill_clearances(q, cap) {
            return false;
        }
        self.clearance_cache.put(key, &self.clear_b);
        true
    }

    /// Checks `q` and puts its clearances (capped at `cap`) into `clear_b`; false on
    /// collision.
    fn refill_clearances(&mut self, q: &[f64; MAX_DOF], cap: f64) -> bool {
        let t0 = self.timed.then(Instant::now);
        let free = match self
            .checker
            .clearances(self.robot, &q[..self.space.dof], cap)
        {
            Some(c) => {
                self.clear_b.clear();
                self.clear_b.extend_from_slice(c);
                true
            }
            None => false,
        };
        self.stats.state_checks += 1;
        if let Some(t0) = t0 {
            self.stats.collision_time += t0.elapsed();
        }
        free
    }

    /// The walk position `d` metres of sweep along the waypoint polyline.
    fn point_at(&self, seg_sweep: &[f64], mut d: f64) -> (usize, f64) {
        for (i, s) in seg_sweep.iter().enumerate() {
            if d <= *s || i + 1 == seg_sweep.len() {
                let f = if *s > 0.0 {
                    (d / s).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                return (i, f);
            }
            d -= s;
        }
        self.end_point()
    }

    /// The safety net on an assembled path: every segment must be one that an edge or
    /// polyline check of this step proved free (same endpoints); any other segment — a defect
    /// upstream, such as a splice nobody checked — is validated now. Cheap where the stages
    /// before are right, and as sound as a full re-validation where they are not.
    pub fn proven_path_free(&mut self, path: &[[f64; MAX_DOF]]) -> bool {
        for w in path.windows(2) {
            if w[0] == w[1] || self.proven.contains(&segment_key(&w[0], &w[1])) {
                continue;
            }
            self.stats.unproven_segments += 1;
            if !self.joint_path_free(w) {
                return false;
            }
        }
        path.len() != 1 || self.collision_free(&path[0][..self.space.dof])
    }

    /// Validates an arbitrary joint polyline (its first point included).
    pub fn joint_path_free(&mut self, path: &[[f64; MAX_DOF]]) -> bool {
        let Some(first) = path.first() else {
            return true;
        };
        if !self.collision_free(&first[..self.space.dof]) {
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

    /// The final safety net passes segments that a polyline check proved free without new
    /// checks, and checks (and rejects) a segment nobody proved: here the straight joint
    /// segment between free foothold configurations of S1, which runs through a pole.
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
                .find(|q| motion.collision_free(q))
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

    #[test]
    fn proven_path_check_skips_proven_segments_and_rejects_an_unchecked_colliding_one() {
        let robot = Robot::builtin("climbot5d").unwrap();
        let (mut motion, s, g) = s1_motion(&robot);
        assert!(!motion.proven_path_free(&[s, g]));
        assert_eq!(motion.stats.unproven_segments, 1);

        // A short free segment, proven once, passes again without a single new check.
        let mut near = s;
        near[0] += 0.01;
        assert!(motion.joint_path_free(&[s, near]));
        let checks = motion.stats.state_checks;
        assert!(motion.proven_path_free(&[near, s]));
        assert_eq!(motion.stats.state_checks, checks);
        assert_eq!(motion.stats.unproven_segments, 1);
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
            .find(|t| !motion.collision_free(&at(*t)[..robot.dof()]))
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
                !motion.collision_free(&q)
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
            if !motion.collision_free(&qa) {
                continue;
            }
            let pose = robot.swing_pose(req.base, &qa);
            let from = motion.state_from_q(&qa);
            let Some(qb) = robot.ik_all(req.base, &pose).into_iter().find(|qb| {
                let b = motion.state_from_q(qb);
                jump(&from.q, &b.q, dof) > 0.1 && motion.joint_path_free(&[from.q, b.q])
            }) else {
                continue;
            };
            let node = motion.state_from_q(&qb);
            let mut out = Vec::new();
            let own = motion.edge(&from, &motion.space.target_of(&node), &mut out);
            assert!(own.is_none_or(|st| jump(&st.q, &node.q, dof) > 1e-6));
            out.clear();
            let fallbacks = motion.stats.joint_fallbacks;
            let st = motion.edge_onto(&from, &node, &mut out).unwrap();
            assert_eq!(st.q, node.q);
            assert_eq!(out.last(), Some(&node.q));
            assert_eq!(motion.stats.joint_fallbacks, fallbacks + 1);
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
