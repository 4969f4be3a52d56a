//! One climbing step end to end (eq. 4–7), as a pipeline of stages: the IK branches of both
//! footholds → the pre-process retreat P → P′ and post-process approach Q′ → Q (`offset`) →
//! Bi-RRT between P′ and Q′ → shortcut → B-spline smoothing → time parameterisation with the
//! URDF velocity limits and the acceleration limit → the proof of every segment → the
//! plan-file step.

use std::time::{Duration, Instant};

use nalgebra::{Isometry3, Point3, Vector3};
use rand::Rng;

use super::birrt::{self, BiRrtConfig, BiRrtFailure, BiRrtStats};
use super::motion::{Motion, MotionConfig, MotionStats};
use super::offset::{Offset, Offsets, foothold_state};
pub use super::offset::{OffsetCut, OffsetUsed, longest_offset};
use super::simplify;
use super::space::{Space, SpaceKind, State};
use super::timing;
use crate::collision::{Checker, DEFAULT_MARGIN, Hit};
use crate::planfile::{PlanStep, Pose, Sample, Stats};
use crate::robot::{MAX_DOF, Robot, joint_distance_inf, reached_at_gammas_text};
use crate::world::{Gripper, World};

/// Fresh Bi-RRT attempts per start/goal branch pair within the time limit.
const MAX_RESTARTS: usize = 4;

/// Everything that shapes a plan (defaults: the paper's values, docs/planner.md otherwise).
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
    /// Measure the IK and collision time split (`Motion::set_timed`; two clock reads per call).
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
    /// by the executed arc (`Realizer::tip_arc`), not the chords between waypoints.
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
    let raw_arc = motion.realizer.tip_arc_cumulative(&result.joint_path);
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
                let len = motion.realizer.tip_arc(&spline);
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

/// What the searches of one step have cost: the Bi-RRT's counters over every attempt, and
/// the time spent smoothing.
#[derive(Default)]
struct SearchTotals {
    rrt: BiRrtStats,
    smoothing_time_s: f64,
}

impl SearchTotals {
    /// Adds one search's counters (the node count is the last search's).
    fn add(&mut self, stats: &BiRrtStats) {
        let total = &mut self.rrt;
        total.iterations += stats.iterations;
        total.tree_nodes = stats.tree_nodes;
        for (largest, now) in total.largest_trees.iter_mut().zip(stats.largest_trees) {
            *largest = (*largest).max(now);
        }
        total.sampling_time_s += stats.sampling_time_s;
        total.nearest_time_s += stats.nearest_time_s;
    }
}

/// One Bi-RRT search between `start` and `goal` (given what is left before `deadline`) and
/// its smoothing. The search proves tree edges lazily (`BiRrtConfig::lazy_edges`); where the
/// path keeps one that then collides, the pair is searched again with every tree edge proven
/// as it is added.
fn search<R: Rng>(
    motion: &mut Motion<'_>,
    (start, goal): (State, State),
    cfg: &BiRrtConfig,
    deadline: Instant,
    rng: &mut R,
    totals: &mut SearchTotals,
) -> Result<Smoothed, BiRrtFailure> {
    let mut cfg = *cfg;
    loop {
        cfg.time_limit = deadline.saturating_duration_since(Instant::now());
        let searched = birrt::plan(motion, start, goal, &cfg, rng);
        totals.add(match &searched {
            Ok(r) => &r.stats,
            Err((_, s)) => s,
        });
        let r = searched.map_err(|(f, _)| f)?;
        let t_smooth = Instant::now();
        let smoothed = smooth_path(motion, r);
        totals.smoothing_time_s += t_smooth.elapsed().as_secs_f64();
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
        let planned = offsets.planned_at(k);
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

/// Plans one step. Deterministic for a given `rng` state. The stages: the IK branches of
/// both footholds ([`footholds`]), then per branch pair its retreat and approach
/// (`offset`) and a search with its shortcut and spline ([`search_pairs`]), the splice of
/// the three ([`splice`]), time parameterisation ([`time`]), the final proof of every segment
/// ([`prove`]) and the plan-file step ([`assemble`]).
pub fn plan_step<R: Rng>(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    opts: &PlanOptions,
    rng: &mut R,
) -> Result<StepPlan, PlanError> {
    let t_start = Instant::now();
    let checker = Checker::new(robot, world, req.base, req.base_foothold, opts.margin);
    let space = Space::new(robot, opts.space);
    let mut motion = Motion::new(robot, checker, space, opts.motion);
    motion.set_timed(opts.timed);
    let offset = Isometry3::translation(opts.retreat_dx, 0.0, opts.retreat_dz);
    let mut offsets = footholds(robot, world, req, &mut motion, offset)?;
    let mut totals = SearchTotals::default();
    let found = search_pairs(
        robot,
        opts,
        &mut motion,
        &mut offsets,
        t_start,
        rng,
        &mut totals,
    )
    .map_err(|failure| no_path(robot, world, req, &motion, &offsets, &totals, failure))?;
    let path = splice(&offsets, &found);
    let timed = time(robot, req, opts, &path)?;
    prove(&mut motion, req, &path)?;
    assemble(
        Planned {
            robot,
            world,
            req,
            opts,
            motion: &motion,
            offsets: &offsets,
            found,
            totals,
            t_start,
        },
        timed,
    )
}

/// The grasp frame of foothold `fh` in the base gripper's frame.
fn frame_in_base(world: &World, req: &StepRequest, fh: usize) -> Isometry3<f64> {
    world.footholds[req.base_foothold].frame.inverse() * world.footholds[fh].frame
}

/// Stage 1, the footholds (eq. 4): the IK solutions at both ends, each end with at least one
/// found collision-free (else it is in collision); the others are checked when a branch pair
/// first needs them (most branches are never tried).
fn footholds(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    motion: &mut Motion<'_>,
    offset: Isometry3<f64>,
) -> Result<Offsets, PlanError> {
    let mut offsets = Offsets::new(offset);
    for (k, fh) in [req.from, req.to].into_iter().enumerate() {
        let end = if k == 0 { "initial" } else { "target" };
        let frame = frame_in_base(world, req, fh);
        let sols = end_solutions(robot, world, req, k, &frame)?;
        let states = sols
            .iter()
            .map(|q| foothold_state(motion, &frame, q))
            .collect();
        offsets.set_end(k, states);
        if !(0..sols.len()).any(|i| offsets.is_free(motion, k, i)) {
            // What it hits is measured only for the error (a full clearance is costly).
            let last_hit = sols
                .last()
                .and_then(|q| motion.validity.checker.clearance(robot, q).1);
            return Err(PlanError::EndInCollision {
                step: req.id.clone(),
                end,
                foothold: world.footholds[fh].id.clone(),
                hit: hit_text(robot, world, &last_hit),
            });
        }
    }
    Ok(offsets)
}

/// The IK solutions at end `k` (0: the initial foothold, or the given start configuration;
/// 1: the target, less the configurations the request rules out), none of them checked yet.
fn end_solutions(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    k: usize,
    frame: &Isometry3<f64>,
) -> Result<Vec<Vec<f64>>, PlanError> {
    let fh = if k == 0 { req.from } else { req.to };
    let foothold = world.footholds[fh].id.clone();
    let sols: Vec<Vec<f64>> = match (&req.start_q, k) {
        (Some(q), 0) => {
            let err = (robot.swing_pose(req.base, q).translation.vector - frame.translation.vector)
                .norm();
            if q.len() != robot.dof() || err > 1e-6 {
                return Err(PlanError::BadStart {
                    step: req.id.clone(),
                    error_m: err,
                });
            }
            vec![q.clone()]
        }
        (_, 0) => robot.ik_all(req.base, frame),
        _ => {
            let sols = robot.ik_all(req.base, frame);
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
        let gammas = robot.reaching_gammas_deg(req.base, &f[req.base_foothold].frame, &f[fh].frame);
        let hint = reached_at_gammas_text(&gammas).map_or(String::new(), |h| format!("; {h}"));
        return Err(PlanError::Unreachable {
            step: req.id.clone(),
            end: if k == 0 { "initial" } else { "target" },
            foothold,
            hint,
        });
    }
    Ok(sols)
}

/// A start branch and a goal branch (indices into `Offsets::ends`).
#[derive(Clone, Copy)]
struct BranchPair {
    start: usize,
    goal: usize,
}

/// Start/goal branch pairs, nearest in joint space first; among equally near pairs (the
/// wrist's mirror solutions are exactly as far apart) the one farthest from the joint limits
/// first: a branch at a limit (an i-joint at ±π) cannot follow the straight task-space line
/// and flips its wrist on the way (on paper-6d S1 that swings the gripper several times as
/// far as the mirror branch).
fn branch_pairs(robot: &Robot, offsets: &Offsets) -> Vec<BranchPair> {
    let dof = robot.dof();
    let limit_margin = |q: &[f64; MAX_DOF]| robot.nearest_limit(&q[..dof]).1;
    let mut pairs: Vec<(BranchPair, f64, f64)> = Vec::new();
    for (start, s) in offsets.ends[0].iter().enumerate() {
        for (goal, g) in offsets.ends[1].iter().enumerate() {
            let d = (0..dof)
                .map(|k| (s.q[k] - g.q[k]).abs())
                .fold(0.0, f64::max);
            let margin = limit_margin(&s.q).min(limit_margin(&g.q));
            pairs.push((BranchPair { start, goal }, (d * 1e6).round(), margin));
        }
    }
    pairs.sort_by(|a, b| a.1.total_cmp(&b.1).then(b.2.total_cmp(&a.2)));
    pairs.into_iter().map(|(p, ..)| p).collect()
}

/// The path a branch pair's search found, smoothed.
struct Found {
    pair: BranchPair,
    smoothed: Smoothed,
}

/// Stages 2–5, offsets → search → simplify → smooth, over the branch pairs
/// ([`branch_pairs`]): a pair's retreat P → P′ and approach Q′ → Q are planned only when it
/// is first tried, then a search between P′ and Q′ and its smoothing ([`search`]). A tree pair
/// that hits the node limit is restarted afresh (random restarts keep the paper's 500-node
/// trees but not its failure rate), cycling through the pairs up to `MAX_RESTARTS` times; a
/// long swing is searched again (`LONG_PATH_RATIO`) and the shortest path kept.
fn search_pairs<R: Rng>(
    robot: &Robot,
    opts: &PlanOptions,
    motion: &mut Motion<'_>,
    offsets: &mut Offsets,
    t_start: Instant,
    rng: &mut R,
    totals: &mut SearchTotals,
) -> Result<Found, BiRrtFailure> {
    let pairs = branch_pairs(robot, offsets);
    let mut cfg = opts.rrt;
    // Joint-space tree edges are proven as they are added: there, a lazily accepted edge
    // that a path keeps often collides, and each such plan searches again.
    cfg.lazy_edges &= motion.space.kind == SpaceKind::Task;
    // A limit past what an Instant can hold is no limit (`+` would panic).
    let deadline = t_start
        .checked_add(opts.rrt.time_limit)
        .unwrap_or_else(|| t_start + Duration::from_secs(u32::MAX.into()));
    let mut failure = BiRrtFailure::NodeLimit;
    let mut found: Option<Found> = None;
    let mut retries = 0;
    for &pair in pairs.iter().cycle().take(pairs.len() * MAX_RESTARTS) {
        let (Some(start), Some(goal)) = (
            offsets.get(motion, 0, pair.start).map(|o| o.state),
            offsets.get(motion, 1, pair.goal).map(|o| o.state),
        ) else {
            continue;
        };
        if Instant::now() >= deadline {
            failure = BiRrtFailure::TimeLimit;
            break;
        }
        let smoothed = match search(motion, (start, goal), &cfg, deadline, rng, totals) {
            Ok(s) => s,
            Err(f) => {
                failure = f;
                continue;
            }
        };
        let long = smoothed.smoothed_length_m
            > (LONG_PATH_RATIO * (goal.p - start.p).norm())
                .max(LONG_PATH_TURNS * std::f64::consts::PI * robot.dims.l234());
        if found
            .as_ref()
            .is_none_or(|b| smoothed.smoothed_length_m < b.smoothed.smoothed_length_m)
        {
            found = Some(Found { pair, smoothed });
        }
        if !long || retries == LONG_PATH_RETRIES {
            break;
        }
        retries += 1;
    }
    found.ok_or(failure)
}

/// The no-path error of a step whose searches all failed, last with `failure`.
fn no_path(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    motion: &Motion<'_>,
    offsets: &Offsets,
    totals: &SearchTotals,
    failure: BiRrtFailure,
) -> PlanError {
    let reason = match failure {
        BiRrtFailure::NodeLimit => "node limit reached",
        BiRrtFailure::IterationLimit => "iteration limit reached",
        BiRrtFailure::TimeLimit => "time limit reached",
    };
    let stats = motion.stats();
    let requested_m = offsets.offset_length_m();
    PlanError::NoPath {
        step: req.id.clone(),
        reason,
        iterations: totals.rrt.iterations,
        nodes: totals.rrt.tree_nodes,
        unreachable: stats.edges_unreachable,
        branch_jumps: stats.edges_branch_jump,
        colliding: stats.edges_colliding,
        notes: hemmed_in(world, req, &totals.rrt)
            + &offsets_cut(robot, world, req, offsets, requested_m),
    }
}

/// Stage 6, the splice: P → P′, the smoothed middle, Q′ → Q.
fn splice(offsets: &Offsets, found: &Found) -> Vec<[f64; MAX_DOF]> {
    let mut path: Vec<[f64; MAX_DOF]> = offsets.planned(0, found.pair.start).waypoints.clone();
    path.extend(found.smoothed.middle.iter().skip(1));
    path.extend(
        offsets
            .planned(1, found.pair.goal)
            .waypoints
            .iter()
            .rev()
            .skip(1),
    );
    path
}

/// The path at the output resolution and its time stamps.
struct Timed {
    dense: timing::Densified,
    times: Vec<f64>,
}

fn internal(req: &StepRequest) -> impl Fn(timing::TimingError) -> PlanError + '_ {
    |e| PlanError::Internal {
        step: req.id.clone(),
        message: e.to_string(),
    }
}

/// Stage 7, time parameterisation with the URDF velocity limits and the acceleration limit,
/// on the path put at the output resolution first.
fn time(
    robot: &Robot,
    req: &StepRequest,
    opts: &PlanOptions,
    path: &[[f64; MAX_DOF]],
) -> Result<Timed, PlanError> {
    let dof = robot.dof();
    let jp: Vec<Vec<f64>> = path.iter().map(|q| q[..dof].to_vec()).collect();
    let vmax: Vec<f64> = robot.joints.iter().map(|j| j.velocity).collect();
    let amax = vec![opts.accel_limit; dof];
    let tip = |q: &[f64]| robot.swing_pose(req.base, q).translation.vector;
    let dense = timing::densify(&jp, opts.sample_joint_step, opts.sample_tip_step, &tip)
        .map_err(internal(req))?;
    let times = timing::time_parameterize(&dense.path, &vmax, &amax).map_err(internal(req))?;
    Ok(Timed { dense, times })
}

/// Stage 8, the proof: every segment of the assembled path must have been proven free by an
/// edge or polyline check (a segment that was not is checked now), so a defect upstream
/// yields a failed plan, never an unsafe one. The executed samples are linear subdivisions
/// of these segments (densify keeps every waypoint), so they are covered too.
fn prove(
    motion: &mut Motion<'_>,
    req: &StepRequest,
    path: &[[f64; MAX_DOF]],
) -> Result<(), PlanError> {
    if motion.proven_path_free(path) {
        return Ok(());
    }
    Err(PlanError::Internal {
        step: req.id.clone(),
        message: "the final trajectory failed re-validation".into(),
    })
}

/// Everything a planned step is assembled from.
struct Planned<'p, 'm> {
    robot: &'p Robot,
    world: &'p World,
    req: &'p StepRequest,
    opts: &'p PlanOptions,
    motion: &'p Motion<'m>,
    offsets: &'p Offsets,
    found: Found,
    totals: SearchTotals,
    t_start: Instant,
}

/// The plan-file step and the figures reports and benchmarks want.
fn assemble(p: Planned<'_, '_>, timed: Timed) -> Result<StepPlan, PlanError> {
    let (robot, world, req) = (p.robot, p.world, p.req);
    let base_frame = world.footholds[req.base_foothold].frame;
    let to_world = |v: &Vector3<f64>| base_frame * Point3::from(*v);
    // The swing gripper's path at the samples: the tips of the dense path, less the repeated
    // waypoints that timed_samples merged.
    let dense = &timed.dense;
    let path_world: Vec<Vector3<f64>> = (0..dense.path.len())
        .filter(|&i| !timing::is_repeat(&dense.path, i))
        .map(|i| to_world(&dense.tips[i]).coords)
        .collect();
    let samples = timing::timed_samples(timed.dense.path, &timed.times).map_err(internal(req))?;
    debug_assert_eq!(path_world.len(), samples.len());
    let path_length_m: f64 = path_world.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    let smoothed = p.found.smoothed;
    let tree_edges_world = smoothed.result.tree_edges.map(|edges| {
        edges
            .iter()
            .map(|[a, b]| (to_world(a), to_world(b)))
            .collect()
    });
    let motion = p.motion.stats();
    let stats = Stats {
        planning_time_s: p.t_start.elapsed().as_secs_f64(),
        iterations: p.totals.rrt.iterations,
        tree_nodes: p.totals.rrt.tree_nodes,
        path_length_m,
        state_checks: motion.state_checks,
    };
    let step = PlanStep {
        id: req.id.clone(),
        base_link: req.base.grasp_link().into(),
        swing_link: req.base.other().grasp_link().into(),
        base_pose: Pose::from_isometry(&base_frame),
        from_pose: Pose::from_isometry(&world.footholds[req.from].frame),
        to_pose: Pose::from_isometry(&world.footholds[req.to].frame),
        joint_names: robot.joints.iter().map(|j| j.name.clone()).collect(),
        samples: samples.into_iter().map(|(t, q)| Sample { t, q }).collect(),
        stats,
    };
    let (retreat, approach) = (
        p.offsets.planned(0, p.found.pair.start),
        p.offsets.planned(1, p.found.pair.goal),
    );
    Ok(StepPlan {
        step,
        rrt: p.totals.rrt,
        motion,
        raw_length_m: smoothed.raw_length_m,
        shortcut_length_m: smoothed.shortcut_length_m,
        smoothed_length_m: smoothed.smoothed_length_m,
        smoothing_time_s: p.totals.smoothing_time_s,
        space: p.opts.space,
        retreat_m: retreat.length_m,
        approach_m: approach.length_m,
        retreat_tilt_deg: retreat.tilt_deg,
        approach_tilt_deg: approach.tilt_deg,
        retreat_cut: retreat.cut,
        approach_cut: approach.cut,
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
