//! One climbing step end to end (eq. 4–7): IK of both footholds, the pre-process retreat
//! P → P′ and post-process approach Q′ → Q along the gripper's z axis (and Δx along the
//! pole), Bi-RRT between P′ and Q′, shortcut + B-spline smoothing, time parameterisation
//! with the URDF velocity limits and the acceleration limit, and the plan-file step.

use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Rotation3, Translation3, Vector3};
use rand::Rng;

use super::birrt::{self, BiRrtConfig, BiRrtFailure, BiRrtStats};
use super::file::{PlanStep, Pose, Sample, Stats};
use super::motion::{Motion, MotionConfig, MotionStats};
use super::simplify;
use super::space::{Space, SpaceKind, State, Target};
use super::timing;
use crate::collision::{Checker, DEFAULT_MARGIN, Hit};
use crate::robot::{MAX_DOF, Robot, joint_distance_inf, reached_at_gammas_text};
use crate::world::{Gripper, World};

/// Fresh Bi-RRT attempts per start/goal branch pair within the time limit.
const MAX_RESTARTS: usize = 4;

/// Everything that shapes a plan (all defaults are the paper's or DESIGN.md's).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct PlanOptions {
    pub space: SpaceKind,
    pub rrt: BiRrtConfig,
    pub motion: MotionConfig,
    /// Safety margin added to the sum of radii (m).
    pub margin: f64,
    /// Retreat / approach along +z of the gripper frame (eq. 5).
    pub retreat_dz: f64,
    /// Offset along the pole (x of the gripper frame) of the retreat (eq. 5).
    pub retreat_dx: f64,
    /// Joint acceleration limit (rad/s²); the URDF has no field for it.
    pub accel_limit: f64,
    /// Output resolution: max joint motion between samples (rad).
    pub sample_joint_step: f64,
    /// Output resolution: max swing-gripper motion between samples (m).
    pub sample_tip_step: f64,
    /// Measure the IK and collision time split (`Motion::timed`; two clock reads per call).
    pub timed: bool,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            space: SpaceKind::Task,
            rrt: BiRrtConfig::default(),
            motion: MotionConfig::default(),
            margin: DEFAULT_MARGIN,
            retreat_dz: 0.08,
            retreat_dx: 0.0,
            accel_limit: 120f64.to_radians(),
            sample_joint_step: 1f64.to_radians(),
            sample_tip_step: 0.010,
            timed: false,
        }
    }
}

/// One step to plan: which gripper holds which foothold, and where the other one goes.
#[derive(Clone, Debug)]
pub struct StepRequest {
    pub id: String,
    pub base: Gripper,
    pub base_foothold: usize,
    pub from: usize,
    pub to: usize,
    /// The robot's configuration at the start (a climb carries it over); otherwise the
    /// planner chooses among the IK solutions of the initial foothold.
    pub start_q: Option<Vec<f64>>,
    /// Target configurations the step must not end in: a climb that found no path for the
    /// next step from one plans this step again to another IK branch of the target.
    pub avoid_goal_q: Vec<Vec<f64>>,
}

impl StepRequest {
    /// The planning request of a world's `[[steps]]` entry (the planner chooses the start).
    pub fn from_step(s: &crate::world::Step) -> StepRequest {
        StepRequest {
            id: s.id.clone(),
            base: s.base_gripper,
            base_foothold: s.base,
            from: s.from,
            to: s.to,
            start_q: None,
            avoid_goal_q: Vec::new(),
        }
    }
}

/// Why a step could not be planned (exit code 1: the input was fine, the check failed).
#[derive(thiserror::Error, Debug, Clone)]
pub enum PlanError {
    #[error(
        "step \"{step}\": {end} foothold \"{foothold}\" is unreachable (no IK solution within joint limits){hint}"
    )]
    Unreachable {
        step: String,
        end: &'static str,
        foothold: String,
        /// Empty, or the γ at which a 5-DoF robot would reach it.
        hint: String,
    },
    #[error(
        "step \"{step}\": every IK solution at the {end} foothold \"{foothold}\" is in collision ({hit})"
    )]
    EndInCollision {
        step: String,
        end: &'static str,
        foothold: String,
        hit: String,
    },
    #[error(
        "step \"{step}\": no path found ({reason} after {iterations} iterations, {nodes} tree nodes; \
         edge interpolation failed {unreachable}× unreachable, {branch_jumps}× IK branch jump; \
         {colliding} edges colliding){notes}; another --seed, more \
         --max-iterations or the other --space may find one"
    )]
    NoPath {
        step: String,
        reason: &'static str,
        iterations: u64,
        nodes: u64,
        unreachable: u64,
        branch_jumps: u64,
        colliding: u64,
        /// Empty, or `"; …"` notes: which end's tree never grew (`hemmed_in`), and which
        /// end's straight retreat or approach was not used, and why (`offsets_cut`).
        notes: String,
    },
    #[error("step \"{step}\": internal error: {message}")]
    Internal { step: String, message: String },
    #[error(
        "step \"{step}\": the given start configuration does not hold the initial foothold (off by {error_m:.2e} m)"
    )]
    BadStart { step: String, error_m: f64 },
    #[error(
        "step \"{step}\": every IK solution at the target foothold \"{foothold}\" is ruled out \
         (the next step of the climb found no path from it)"
    )]
    TargetBranchesRuledOut { step: String, foothold: String },
}

/// The planned step with everything reports and benchmarks want.
#[derive(Clone, Debug)]
pub struct StepPlan {
    pub step: PlanStep,
    pub rrt: BiRrtStats,
    pub motion: MotionStats,
    /// Swing-gripper path lengths (m) of the Bi-RRT path, the shortcut and the smoothed one,
    /// by the executed arc (`Motion::tip_arc`), not the chords between waypoints.
    pub raw_length_m: f64,
    pub shortcut_length_m: f64,
    pub smoothed_length_m: f64,
    pub smoothing_time_s: f64,
    /// The space the step was planned in.
    pub space: SpaceKind,
    /// Lengths (m) of the straight retreat and approach used: the requested one, or a
    /// shorter one where it was blocked (`OFFSET_FRACTIONS`).
    pub retreat_m: f64,
    pub approach_m: f64,
    /// Their directions' turn toward the pole's axis from the requested one, degrees
    /// (`OFFSET_TILTS_DEG`; 0 unless that direction was blocked).
    pub retreat_tilt_deg: f64,
    pub approach_tilt_deg: f64,
    /// Why the requested straight retreat and approach were not used (`None`: they were).
    pub retreat_cut: Option<OffsetCut>,
    pub approach_cut: Option<OffsetCut>,
    /// World positions of the swing gripper along the executed plan.
    pub path_world: Vec<Vector3<f64>>,
    /// World positions of the start and goal trees' edges (swing gripper, parent → child).
    pub tree_edges_world: [Vec<(nalgebra::Point3<f64>, nalgebra::Point3<f64>)>; 2],
}

fn hit_text(robot: &Robot, world: &World, hit: &Option<Hit>) -> String {
    match hit {
        Some(Hit::Pole {
            link,
            pole,
            clearance,
        }) => {
            format!(
                "link {} vs pole \"{}\", clearance {:.1} mm",
                robot.links[*link].name,
                world.poles[*pole].id,
                clearance * 1e3
            )
        }
        Some(Hit::SelfContact {
            link_a,
            link_b,
            clearance,
        }) => format!(
            "link {} vs link {}, clearance {:.1} mm",
            robot.links[*link_a].name,
            robot.links[*link_b].name,
            clearance * 1e3
        ),
        None => "no pair".into(),
    }
}

/// The offset pose (eq. 5–6) of `at` by `fraction` of `offset`, its direction turned by
/// `tilt_deg` about the gripper's y axis (from z toward x, along the pole).
fn offset_target(
    at: &State,
    offset: &Isometry3<f64>,
    fraction: f64,
    tilt_deg: f64,
) -> Isometry3<f64> {
    let tilt = Rotation3::from_axis_angle(&Vector3::y_axis(), tilt_deg.to_radians());
    let d = tilt * offset.translation.vector * fraction;
    Isometry3::from_parts(Translation3::from(at.p), at.rot) * Translation3::from(d)
}

/// The straight pre/post-process segment from the foothold state to its offset pose
/// (eq. 5–7), validated like any edge: the longest of `OFFSET_FRACTIONS` that is free, in
/// the first direction of `OFFSET_TILTS_DEG` that is free at that length.
fn offset_segment(motion: &mut Motion<'_>, at: &State, offset: &Isometry3<f64>) -> Option<Offset> {
    let target = |f: f64, tilt_deg: f64| {
        let frame = offset_target(at, offset, f, tilt_deg);
        Target::Pose {
            p: frame.translation.vector,
            n: nalgebra::Unit::new_unchecked(frame.rotation * Vector3::x()),
            rot: Some(frame.rotation),
        }
    };
    // At length 0 there is no direction to turn.
    let mut tries = OFFSET_FRACTIONS.iter().flat_map(|&f| {
        let tilts: &[f64] = if f == 0.0 { &[0.0] } else { &OFFSET_TILTS_DEG };
        tilts.iter().map(move |&t| (f, t))
    });
    let mut cut = None;
    tries.find_map(|(f, tilt_deg)| {
        if f == 0.0 {
            // No offset: IK would only add rounding.
            return Some(Offset {
                state: *at,
                waypoints: vec![at.q],
                length_m: 0.0,
                tilt_deg,
                cut,
            });
        }
        let t = target(f, tilt_deg);
        let mut waypoints = vec![at.q];
        let Some(state) = motion.edge(at, &t, &mut waypoints) else {
            if cut.is_none() {
                cut = Some(if motion.realize(&t, at).is_none() {
                    let (joint, margin_rad) = motion.robot.nearest_limit(&at.q[..motion.space.dof]);
                    OffsetCut::OutOfReach { joint, margin_rad }
                } else {
                    OffsetCut::Blocked
                });
            }
            return None;
        };
        Some(Offset {
            state,
            waypoints,
            length_m: offset.translation.vector.norm() * f,
            tilt_deg,
            cut,
        })
    })
}

/// The state of IK solution `q` at a foothold whose grasp frame (in the base frame) is
/// `frame`: the frame itself rather than the FK of `q`, which differs in the last bits.
fn foothold_state(motion: &Motion<'_>, frame: &Isometry3<f64>, q: &[f64]) -> State {
    State {
        rot: frame.rotation,
        p: frame.translation.vector,
        ..motion.state_from_q(q)
    }
}

/// The retreat or approach `plan_step` would take at a foothold, as `check` reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffsetUsed {
    /// Its length (m).
    pub length_m: f64,
    /// Its direction's turn from the requested one toward the pole's axis (degrees).
    pub tilt_deg: f64,
    /// Why the requested straight one was not used (`None`: it was).
    pub cut: Option<OffsetCut>,
}

/// The longest retreat (`end` 0, at `req.from`) or approach (`end` 1, at `req.to`) over the
/// collision-free IK branches of that foothold, each planned as `plan_step` plans it;
/// `None` where no branch is free.
pub fn longest_offset(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    opts: &PlanOptions,
    end: usize,
) -> Option<OffsetUsed> {
    let checker = Checker::new(robot, world, req.base, req.base_foothold, opts.margin);
    let mut motion = Motion::new(robot, checker, Space::new(robot, opts.space), opts.motion);
    let offset = Isometry3::translation(opts.retreat_dx, 0.0, opts.retreat_dz);
    let fh = if end == 0 { req.from } else { req.to };
    let frame = world.footholds[req.base_foothold].frame.inverse() * world.footholds[fh].frame;
    robot
        .ik_all(req.base, &frame)
        .iter()
        .filter_map(|q| {
            if !motion.collision_free(q) {
                return None;
            }
            let at = foothold_state(&motion, &frame, q);
            offset_segment(&mut motion, &at, &offset)
        })
        .max_by(Offset::cmp_usefulness)
        .map(|o| OffsetUsed {
            length_m: o.length_m,
            tilt_deg: o.tilt_deg,
            cut: o.cut,
        })
}

/// A retreat or approach (eq. 5–7): the offset state, the waypoints from the foothold to it.
#[derive(Clone)]
struct Offset {
    state: State,
    waypoints: Vec<[f64; MAX_DOF]>,
    /// Its length (m).
    length_m: f64,
    /// Its direction's turn from the requested one toward the pole's axis (degrees).
    tilt_deg: f64,
    /// Why the requested straight one was not used (`None`: it was).
    cut: Option<OffsetCut>,
}

impl Offset {
    /// Longer first, then the requested straight one before a turned one of that length.
    fn cmp_usefulness(a: &Offset, b: &Offset) -> std::cmp::Ordering {
        a.length_m
            .total_cmp(&b.length_m)
            .then(a.cut.is_none().cmp(&b.cut.is_none()))
    }
}

/// Why the requested straight retreat or approach of an IK branch was not used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OffsetCut {
    /// Its end pose has no IK solution within the joint limits. `joint` is the one nearest
    /// its limit at the foothold, `margin_rad` how far it is from it there: a foothold held
    /// at a joint's limit cannot be left along the gripper axis.
    OutOfReach { joint: usize, margin_rad: f64 },
    /// It collides, or its IK chain breaks, on the way.
    Blocked,
}

/// A joint within this of its limit at the foothold is named as the likely reason an offset
/// is out of reach (degrees).
const LIMIT_NOTE_DEG: f64 = 5.0;

impl OffsetCut {
    /// `"out of reach: joint t2 is 0.2° from its limit at the foothold"`, `"out of reach"`
    /// or `"blocked"`.
    pub fn describe(&self, robot: &Robot) -> String {
        match *self {
            OffsetCut::OutOfReach { joint, margin_rad } => {
                let deg = margin_rad.to_degrees();
                if deg < LIMIT_NOTE_DEG {
                    format!(
                        "out of reach: joint {} is {deg:.1}° from its limit at the foothold",
                        robot.joints[joint].name
                    )
                } else {
                    "out of reach".into()
                }
            }
            OffsetCut::Blocked => "blocked".into(),
        }
    }
}

/// Fractions of the requested retreat/approach tried in turn. Where the full straight offset
/// is blocked (a folded arm, the workspace's edge, or a pole within Δz of the gripper), a
/// shorter one still guides the gripper off its pole, and at 0 the Bi-RRT starts at the
/// foothold itself (no pre-process). Everything after the offset is checked like any
/// motion, the swing gripper against its own pole included, so a shorter offset is no less
/// safe; it only gives the search less of a head start (the paper's reason for eq. 5–7).
const OFFSET_FRACTIONS: [f64; 4] = [1.0, 0.5, 0.25, 0.0];

/// Directions tried at each length of `OFFSET_FRACTIONS`: the requested one, then turned
/// toward either end of the pole (about the gripper's y axis). A gripper leaves its pole
/// along any direction in its x–z half-plane: z comes out of the jaw, x slides along the
/// pole, and only y runs the fingers into it. A tree rooted at the foothold itself rarely
/// grows (its random extensions run the jaw into the pole), and a turned offset often leaves
/// where the straight one is blocked.
const OFFSET_TILTS_DEG: [f64; 5] = [0.0, 30.0, -30.0, 60.0, -60.0];

/// Every IK branch at the two footholds (end 0: initial, end 1: target), whether it is
/// collision-free, and its retreat (end 0) or approach (end 1), each checked or planned when
/// a branch pair first needs it (`None`: not yet).
struct Offsets {
    ends: [Vec<State>; 2],
    free: [Vec<Option<bool>>; 2],
    segments: [Vec<Option<Option<Offset>>>; 2],
    offset: Isometry3<f64>,
}

impl Offsets {
    /// Whether branch `i` of end `k` is collision-free (checked once).
    fn is_free(&mut self, motion: &mut Motion<'_>, k: usize, i: usize) -> bool {
        let q = self.ends[k][i].q;
        *self.free[k][i].get_or_insert_with(|| motion.collision_free(&q[..motion.space.dof]))
    }

    /// Branch `i` of end `k`: its offset state and waypoints, or `None` if it collides or its
    /// offset is blocked.
    fn get(&mut self, motion: &mut Motion<'_>, k: usize, i: usize) -> Option<&Offset> {
        if !self.is_free(motion, k, i) {
            return None;
        }
        let (offset, end) = (&self.offset, &self.ends[k][i]);
        self.segments[k][i]
            .get_or_insert_with(|| offset_segment(motion, end, offset))
            .as_ref()
    }

    /// The offset of a branch already planned free by [`Self::get`].
    fn planned(&self, k: usize, i: usize) -> &Offset {
        match &self.segments[k][i] {
            Some(Some(o)) => o,
            _ => unreachable!("a branch pair is planned only after both of its offsets"),
        }
    }
}

/// A path found by the Bi-RRT is searched again (fresh trees, the next branch pair) when its
/// smoothed swing arc exceeds both `LONG_PATH_RATIO` times the straight distance between the
/// two offset poses and `LONG_PATH_TURNS` half-turns of the arm at full reach (l234·π), up
/// to `LONG_PATH_RETRIES` times, and the shortest is kept: where a tree swings the gripper
/// around and no shortcut between its vertices is valid, another tree usually does not
/// (climb-5d C1-2 seed 1, task space). The reach term keeps the retries to such outliers:
/// with the ratio alone, ordinary flips and inchworm steps would be searched again too.
const LONG_PATH_RATIO: f64 = 3.0;
const LONG_PATH_TURNS: f64 = 1.5;
const LONG_PATH_RETRIES: usize = 2;

/// A Bi-RRT result after the shortcut and the spline, with the arcs of each stage.
struct Smoothed {
    result: birrt::BiRrtResult,
    raw_length_m: f64,
    shortcut_length_m: f64,
    middle: Vec<[f64; MAX_DOF]>,
    smoothed_length_m: f64,
}

/// The shortcut's candidates in task space are probed at the 2^3 − 1 points that cut their
/// sweep into eighths (`Motion::with_edge_probes`), not proven: the spline, proven itself,
/// usually replaces the shortcut polyline, and where it does not, a probed edge the polyline
/// kept rarely collides (the shortcut is then made again, proven).
const SHORTCUT_PROBES: u32 = 3;

/// Smoothing: shortcut, then the B-spline, which replaces the shortcut polyline unless it
/// swings the gripper farther (its edges may fall back to joint segments too). A polyline
/// kept is proven first; where a probed shortcut edge of it collides, the shortcut is made
/// again with every edge proven. `None` when a kept tree edge collides.
fn smooth_path(motion: &mut Motion<'_>, result: birrt::BiRrtResult) -> Option<Smoothed> {
    let raw_arc = motion.tip_arc_cumulative(&result.joint_path);
    let raw_length_m = raw_arc.last().copied().unwrap_or(0.0);
    let mut probes = match motion.space.kind {
        SpaceKind::Task => SHORTCUT_PROBES,
        SpaceKind::Joint => 0,
    };
    loop {
        // A tree path (more than the two roots) means the Bi-RRT's first edge, the straight
        // one between the roots, failed: the shortcut's first candidate is that same edge
        // (the same IK chain, or the same joint segment where the chain ends on another
        // branch), so it is skipped.
        let sc = simplify::shortcut(
            motion,
            &result.vertices,
            &result.joint_path,
            &result.vertex_path_index,
            &raw_arc,
            result.vertices.len() > 2,
            probes,
        )?;
        let shortcut_length_m = sc.arc_m;
        let spline = simplify::smooth(motion, &sc)
            .map(|spline| {
                let len = motion.tip_arc(&spline);
                (spline, len)
            })
            .filter(|(_, len)| *len <= shortcut_length_m);
        let (middle, smoothed_length_m) = match spline {
            Some(s) => s,
            None if motion.prove_polyline(&sc.joint_path) => (sc.joint_path, shortcut_length_m),
            None if probes > 0 => {
                probes = 0;
                continue;
            }
            None => return None,
        };
        return Some(Smoothed {
            result,
            raw_length_m,
            shortcut_length_m,
            middle,
            smoothed_length_m,
        });
    }
}

/// One Bi-RRT search between `start` and `goal` (given what is left before `deadline`) and
/// its smoothing. The search proves tree edges lazily (`BiRrtConfig::lazy_edges`); where the
/// path keeps one that then collides, the pair is searched again with every tree edge proven
/// as it is added. Each search's counters are added to `total`, and the smoothing's time to
/// `smoothing_time_s`.
#[allow(clippy::too_many_arguments)]
fn search<R: Rng>(
    motion: &mut Motion<'_>,
    start: State,
    goal: State,
    cfg: &BiRrtConfig,
    deadline: Instant,
    rng: &mut R,
    total: &mut BiRrtStats,
    smoothing_time_s: &mut f64,
) -> Result<Smoothed, BiRrtFailure> {
    let mut cfg = *cfg;
    loop {
        cfg.time_limit = deadline.saturating_duration_since(Instant::now());
        let searched = birrt::plan(motion, start, goal, &cfg, rng);
        let stats = match &searched {
            Ok(r) => r.stats,
            Err((_, s)) => *s,
        };
        total.iterations += stats.iterations;
        total.tree_nodes = stats.tree_nodes;
        for (largest, now) in total.largest_trees.iter_mut().zip(stats.largest_trees) {
            *largest = (*largest).max(now);
        }
        total.sampling_time_s += stats.sampling_time_s;
        total.nearest_time_s += stats.nearest_time_s;
        let r = searched.map_err(|(f, _)| f)?;
        let t_smooth = Instant::now();
        let smoothed = smooth_path(motion, r);
        *smoothing_time_s += t_smooth.elapsed().as_secs_f64();
        match smoothed {
            Some(s) => return Ok(s),
            None if cfg.lazy_edges => cfg.lazy_edges = false,
            None => {
                debug_assert!(false, "a proven tree edge failed its proof");
                return Err(BiRrtFailure::NodeLimit);
            }
        }
    }
}

/// A tree that never grew past a tenth of the other, which reached at least 100 nodes, in
/// any attempt, is named in the no-path error: on generated trusses such a tree (1–45 nodes
/// against ~500) sat behind a cramped or shortened retreat, where nearly every extension
/// collides; another seed rarely helps, a look at that foothold does.
const HEMMED_IN_RATIO: u64 = 10;
const HEMMED_IN_OTHER: u64 = 100;

/// `"; the … tree never grew past N nodes: …"` for a no-path error whose search was stuck at
/// one end, else empty.
fn hemmed_in(world: &World, req: &StepRequest, stats: &BiRrtStats) -> String {
    let [start, goal] = stats.largest_trees;
    let ends = [
        (start, goal, "start", "initial", req.from),
        (goal, start, "goal", "target", req.to),
    ];
    ends.iter()
        .find(|(mine, other, ..)| *other >= HEMMED_IN_OTHER && *other >= HEMMED_IN_RATIO * *mine)
        .map(|&(mine, other, tree, end, foothold)| {
            format!(
                "; the {tree} tree never grew past {mine} node{} (the other reached {other}): the \
                 robot is hemmed in at the {end} foothold {:?}",
                if mine == 1 { "" } else { "s" },
                world.footholds[foothold].id
            )
        })
        .unwrap_or_default()
}

/// `"; the straight 80 mm approach at the target foothold \"F2\" is out of reach (…; 0 mm
/// used)"` for each end whose searched branches all had their straight offset refused, else
/// empty. A foothold held at a joint's limit cannot be left along the gripper axis: another
/// seed rarely helps there, moving the foothold does.
fn offsets_cut(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    offsets: &Offsets,
    requested_m: f64,
) -> String {
    let ends = [
        ("retreat from", "initial", req.from),
        ("approach at", "target", req.to),
    ];
    let mut text = String::new();
    for (k, (what, end, foothold)) in ends.into_iter().enumerate() {
        let planned = offsets.segments[k].iter().flatten().flatten();
        // The longest offset of the end's searched branches, and why it is not the straight one.
        let Some(o) = planned.max_by(|a, b| Offset::cmp_usefulness(a, b)) else {
            continue;
        };
        let Some(cut) = o.cut else { continue };
        let turned = if o.tilt_deg != 0.0 {
            format!(", turned {:+.0}°", o.tilt_deg)
        } else {
            String::new()
        };
        text += &format!(
            "; the straight {:.0} mm {what} the {end} foothold {:?} is {} ({:.0} mm used{turned})",
            requested_m * 1e3,
            world.footholds[foothold].id,
            cut.describe(robot),
            o.length_m * 1e3,
        );
    }
    text
}

/// Plans one step. Deterministic for a given `rng` state.
pub fn plan_step<R: Rng>(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    opts: &PlanOptions,
    rng: &mut R,
) -> Result<StepPlan, PlanError> {
    let t_start = Instant::now();
    let dof = robot.dof();
    let base_frame = world.footholds[req.base_foothold].frame;
    let inv = base_frame.inverse();
    let p_frame = inv * world.footholds[req.from].frame;
    let q_frame = inv * world.footholds[req.to].frame;
    let checker = Checker::new(robot, world, req.base, req.base_foothold, opts.margin);
    let space = Space::new(robot, opts.space);
    let mut motion = Motion::new(robot, checker, space, opts.motion);
    motion.timed = opts.timed;
    let offset = Isometry3::translation(opts.retreat_dx, 0.0, opts.retreat_dz);

    // Initial and goal configurations (eq. 4): the collision-free IK solutions at both ends.
    // Each end needs one found free before the search (else it is in collision); the others
    // are checked when a branch pair first needs them (most branches are never tried).
    let mut offsets = Offsets {
        ends: [Vec::new(), Vec::new()],
        free: [Vec::new(), Vec::new()],
        segments: [Vec::new(), Vec::new()],
        offset,
    };
    for (k, (frame, fh)) in [(p_frame, req.from), (q_frame, req.to)]
        .into_iter()
        .enumerate()
    {
        let end = if k == 0 { "initial" } else { "target" };
        let foothold = world.footholds[fh].id.clone();
        let sols: Vec<Vec<f64>> = match (&req.start_q, k) {
            (Some(q), 0) => {
                let err = (robot.swing_pose(req.base, q).translation.vector
                    - frame.translation.vector)
                    .norm();
                if q.len() != dof || err > 1e-6 {
                    return Err(PlanError::BadStart {
                        step: req.id.clone(),
                        error_m: err,
                    });
                }
                vec![q.clone()]
            }
            (_, 0) => robot.ik_all(req.base, &frame),
            _ => {
                let sols = robot.ik_all(req.base, &frame);
                let ruled_out = |q: &[f64]| {
                    req.avoid_goal_q
                        .iter()
                        .any(|a| joint_distance_inf(a, q) < 1e-6)
                };
                if !sols.is_empty() && sols.iter().all(|q| ruled_out(q)) {
                    return Err(PlanError::TargetBranchesRuledOut {
                        step: req.id.clone(),
                        foothold,
                    });
                }
                sols.into_iter().filter(|q| !ruled_out(q)).collect()
            }
        };
        if sols.is_empty() {
            let f = &world.footholds;
            let hint = reached_at_gammas_text(&robot.reaching_gammas_deg(
                req.base,
                &f[req.base_foothold].frame,
                &f[fh].frame,
            ))
            .map_or(String::new(), |h| format!("; {h}"));
            return Err(PlanError::Unreachable {
                step: req.id.clone(),
                end,
                foothold,
                hint,
            });
        }
        for q in &sols {
            offsets.ends[k].push(foothold_state(&motion, &frame, q));
        }
        offsets.free[k] = vec![None; sols.len()];
        offsets.segments[k] = vec![None; sols.len()];
        if !(0..sols.len()).any(|i| offsets.is_free(&mut motion, k, i)) {
            // What it hits is measured only for the error (a full clearance is costly).
            let last_hit = sols
                .last()
                .and_then(|q| motion.checker.clearance(robot, q).1);
            let hit = hit_text(robot, world, &last_hit);
            return Err(PlanError::EndInCollision {
                step: req.id.clone(),
                end,
                foothold,
                hit,
            });
        }
    }
    // Try start/goal branch pairs, nearest in joint space first; among equally near pairs
    // (the wrist's mirror solutions are exactly as far apart) the one farthest from the
    // joint limits first: a branch at a limit (an i-joint at ±π) cannot follow the straight
    // task-space line and flips its wrist on the way (on paper-6d S1 that swings the gripper
    // several times as far as the mirror branch). The straight retreat P → P′ and approach
    // Q′ → Q of a branch are planned only when a pair first needs them.
    let limit_margin = |q: &[f64; MAX_DOF]| robot.nearest_limit(&q[..dof]).1;
    let mut pairs: Vec<(usize, usize, f64, f64)> = Vec::new();
    for (i, s) in offsets.ends[0].iter().enumerate() {
        for (j, g) in offsets.ends[1].iter().enumerate() {
            let d = (0..dof)
                .map(|k| (s.q[k] - g.q[k]).abs())
                .fold(0.0, f64::max);
            let margin = limit_margin(&s.q).min(limit_margin(&g.q));
            pairs.push((i, j, (d * 1e6).round(), margin));
        }
    }
    pairs.sort_by(|a, b| a.2.total_cmp(&b.2).then(b.3.total_cmp(&a.3)));
    let mut total = BiRrtStats::default();
    let mut failure = BiRrtFailure::NodeLimit;
    let mut found = None;
    // A tree pair that hits the node limit is restarted afresh (random restarts keep the
    // paper's 500-node trees but not its failure rate), cycling through the branch pairs.
    let attempts = pairs.iter().cycle().take(pairs.len() * MAX_RESTARTS);
    let mut smoothing_time_s = 0.0;
    let mut retries = 0;
    for (i, j, _, _) in attempts {
        let (Some(start), Some(goal)) = (
            offsets.get(&mut motion, 0, *i).map(|o| o.state),
            offsets.get(&mut motion, 1, *j).map(|o| o.state),
        ) else {
            continue;
        };
        let mut cfg = opts.rrt;
        // Joint-space tree edges are proven as they are added: there, a lazily accepted edge
        // that a path keeps often collides, and each such plan searches again.
        cfg.lazy_edges &= motion.space.kind == SpaceKind::Task;
        // A limit past what an Instant can hold is no limit (`+` would panic).
        let deadline = t_start
            .checked_add(opts.rrt.time_limit)
            .unwrap_or_else(|| t_start + Duration::from_secs(u32::MAX.into()));
        if Instant::now() >= deadline {
            failure = BiRrtFailure::TimeLimit;
            break;
        }
        let searched = search(
            &mut motion,
            start,
            goal,
            &cfg,
            deadline,
            rng,
            &mut total,
            &mut smoothing_time_s,
        );
        match searched {
            Ok(path) => {
                let long = path.smoothed_length_m
                    > (LONG_PATH_RATIO * (goal.p - start.p).norm())
                        .max(LONG_PATH_TURNS * std::f64::consts::PI * robot.dims.l234());
                if found
                    .as_ref()
                    .is_none_or(|(_, _, b): &(usize, usize, Smoothed)| {
                        path.smoothed_length_m < b.smoothed_length_m
                    })
                {
                    found = Some((*i, *j, path));
                }
                if !long || retries == LONG_PATH_RETRIES {
                    break;
                }
                retries += 1;
            }
            Err(f) => failure = f,
        }
    }
    let Some((i, j, smoothed)) = found else {
        let reason = match failure {
            BiRrtFailure::NodeLimit => "node limit reached",
            BiRrtFailure::IterationLimit => "iteration limit reached",
            BiRrtFailure::TimeLimit => "time limit reached",
        };
        return Err(PlanError::NoPath {
            step: req.id.clone(),
            reason,
            iterations: total.iterations,
            nodes: total.tree_nodes,
            unreachable: motion.stats.edges_unreachable,
            branch_jumps: motion.stats.edges_branch_jump,
            colliding: motion.stats.edges_colliding,
            notes: hemmed_in(world, req, &total)
                + &offsets_cut(
                    robot,
                    world,
                    req,
                    &offsets,
                    offset.translation.vector.norm(),
                ),
        });
    };
    let Smoothed {
        result,
        raw_length_m,
        shortcut_length_m,
        middle,
        smoothed_length_m,
    } = smoothed;
    // Splice P → P′, the middle, Q′ → Q.
    let mut path: Vec<[f64; MAX_DOF]> = offsets.planned(0, i).waypoints.clone();
    path.extend(middle.iter().skip(1));
    path.extend(offsets.planned(1, j).waypoints.iter().rev().skip(1));

    // Time parameterisation with the URDF velocity limits and the acceleration limit.
    let jp: Vec<Vec<f64>> = path.iter().map(|q| q[..dof].to_vec()).collect();
    let vmax: Vec<f64> = robot.joints.iter().map(|j| j.velocity).collect();
    let amax = vec![opts.accel_limit; dof];
    let base = req.base;
    let tip = |q: &[f64]| robot.swing_pose(base, q).translation.vector;
    let internal = |e: timing::TimingError| PlanError::Internal {
        step: req.id.clone(),
        message: e.to_string(),
    };
    let dense = timing::densify(&jp, opts.sample_joint_step, opts.sample_tip_step, &tip)
        .map_err(internal)?;
    let times = timing::time_parameterize(&dense.path, &vmax, &amax).map_err(internal)?;
    // Safety net: every segment of the assembled path must have been proven free by an edge
    // or polyline check (a segment that was not is checked now), so a defect upstream yields
    // a failed plan, never an unsafe one. The executed samples are linear subdivisions of
    // these segments (densify keeps every waypoint), so they are covered too.
    if !motion.proven_path_free(&path) {
        return Err(PlanError::Internal {
            step: req.id.clone(),
            message: "the final trajectory failed re-validation".into(),
        });
    }
    // The swing gripper's path at the samples: the tips of the dense path, less the repeated
    // waypoints that timed_samples merged.
    let path_world: Vec<Vector3<f64>> = (0..dense.path.len())
        .filter(|&i| !timing::is_repeat(&dense.path, i))
        .map(|i| (base_frame * nalgebra::Point3::from(dense.tips[i])).coords)
        .collect();
    let samples = timing::timed_samples(dense.path, &times).map_err(internal)?;
    debug_assert_eq!(path_world.len(), samples.len());
    let path_length_m: f64 = path_world.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let to_world =
        |edges: &Vec<[Vector3<f64>; 2]>| -> Vec<(nalgebra::Point3<f64>, nalgebra::Point3<f64>)> {
            edges
                .iter()
                .map(|[a, b]| {
                    (
                        base_frame * nalgebra::Point3::from(*a),
                        base_frame * nalgebra::Point3::from(*b),
                    )
                })
                .collect()
        };
    let tree_edges_world = [
        to_world(&result.tree_edges[0]),
        to_world(&result.tree_edges[1]),
    ];
    let stats = Stats {
        planning_time_s: t_start.elapsed().as_secs_f64(),
        iterations: total.iterations,
        tree_nodes: total.tree_nodes,
        path_length_m,
        state_checks: motion.stats.state_checks,
    };
    let step = PlanStep {
        id: req.id.clone(),
        base_link: base.grasp_link().into(),
        swing_link: base.other().grasp_link().into(),
        base_pose: Pose::from_isometry(&base_frame),
        from_pose: Pose::from_isometry(&world.footholds[req.from].frame),
        to_pose: Pose::from_isometry(&world.footholds[req.to].frame),
        joint_names: robot.joints.iter().map(|j| j.name.clone()).collect(),
        samples: samples.into_iter().map(|(t, q)| Sample { t, q }).collect(),
        stats,
    };
    Ok(StepPlan {
        step,
        rrt: total,
        motion: motion.stats,
        raw_length_m,
        shortcut_length_m,
        smoothed_length_m,
        smoothing_time_s,
        space: opts.space,
        retreat_m: offsets.planned(0, i).length_m,
        approach_m: offsets.planned(1, j).length_m,
        retreat_tilt_deg: offsets.planned(0, i).tilt_deg,
        approach_tilt_deg: offsets.planned(1, j).tilt_deg,
        retreat_cut: offsets.planned(0, i).cut,
        approach_cut: offsets.planned(1, j).cut,
        path_world,
        tree_edges_world,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The no-path error names the end whose tree stayed small against a large other one,
    /// and says nothing where both grew (a narrow passage between them) or neither did.
    #[test]
    fn a_no_path_error_names_the_end_whose_tree_never_grew() {
        let world = World::load("paper-5d").unwrap();
        let req = StepRequest::from_step(&world.steps[0]);
        let with = |trees: [u64; 2]| {
            hemmed_in(
                &world,
                &req,
                &BiRrtStats {
                    largest_trees: trees,
                    ..BiRrtStats::default()
                },
            )
        };
        let from = &world.footholds[req.from].id;
        let to = &world.footholds[req.to].id;
        assert_eq!(
            with([1, 499]),
            format!(
                "; the start tree never grew past 1 node (the other reached 499): the robot is \
                 hemmed in at the initial foothold {from:?}"
            )
        );
        assert!(with([499, 24]).contains("goal tree never grew past 24 nodes"));
        assert!(with([499, 24]).ends_with(&format!("the target foothold {to:?}")));
        for balanced in [[250, 249], [76, 429], [3, 20], [1, 1]] {
            assert_eq!(with(balanced), "", "{balanced:?}");
        }
    }
}
