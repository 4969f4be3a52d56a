//! Joint trajectories from other tools, and back: a ROS 2 bag (MCAP, CDR
//! `trajectory_msgs/msg/JointTrajectory` or `moveit_msgs/msg/DisplayTrajectory`), CSV
//! (`time,<joint names…>`) and JSON shaped like `JointTrajectory`. Reading turns such a
//! trajectory and a step of the world (base, from and to footholds) into a
//! [`PlanStep`](crate::planfile::PlanStep), so `verify` runs it like any plan: the
//! simulator sees only the plan file type. The contract is docs/plan-format.md
//! ("Trajectories from other tools").

pub mod bag;
pub mod csv;
pub mod json;
pub mod ros;

use crate::plan::PlanOptions;
use crate::planfile::{FORMAT, MAX_STEP_DURATION_S, PlanFile, PlanStep, Pose, Sample, Stats};
use crate::robot::Robot;
use crate::world::{RobotSource, Step, World};
use nalgebra::{Isometry3, Vector3};
use serde::Serialize;

/// A plan file's format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// trussclimb's own `trussclimb.plan/1` JSON.
    Trussclimb,
    Csv,
    JointTrajectoryJson,
    Ros2Bag,
}

/// Positions' unit in CSV.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Units {
    Rad,
    Deg,
}

/// Bad input in a trajectory file: what and where (a line, a point, a message).
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
#[error("{0}")]
pub struct TrajectoryError(pub String);

fn bad(msg: impl Into<String>) -> TrajectoryError {
    TrajectoryError(msg.into())
}

/// A trajectory as read, before it is matched to the robot: joint names in the file's
/// order, and per point its time (seconds), positions (radians, that order) and where it is
/// in the file (for messages).
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub joint_names: Vec<String>,
    pub points: Vec<Point>,
    /// Where the trajectory came from within the file (a bag's topic and message), if the
    /// file holds more than one thing.
    pub origin: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    pub t: f64,
    pub q: Vec<f64>,
    /// `line 5`, `points[3]`, …
    pub place: String,
}

/// The format of a plan file from its first bytes: the MCAP magic, a JSON object with
/// `format` (trussclimb) or with `joint_names` and `points`, or a CSV header starting with
/// `time`.
pub fn sniff(bytes: &[u8]) -> Option<Format> {
    if bytes.starts_with(mcap::MAGIC) {
        return Some(Format::Ros2Bag);
    }
    let text = std::str::from_utf8(bytes)
        .ok()?
        .trim_start_matches('\u{feff}');
    let text = text.trim_start();
    if text.starts_with('{') {
        let v: serde_json::Value = serde_json::from_str(text).ok()?;
        return if v.get("format").is_some() {
            Some(Format::Trussclimb)
        } else if v.get("joint_names").is_some() && v.get("points").is_some() {
            Some(Format::JointTrajectoryJson)
        } else {
            None
        };
    }
    let first = text.lines().next()?;
    (first.split(',').next()?.trim() == "time").then_some(Format::Csv)
}

/// What [`to_plan`] did to the samples, for the report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Import {
    pub format: &'static str,
    /// The bag topic and message, where the file holds more than one trajectory.
    pub origin: Option<String>,
    pub points: usize,
    /// Samples after densification (`points` when none was needed).
    pub samples: usize,
    /// Segments that were split, and the largest joint move and grasp-frame move between two
    /// points of the file (rad, m).
    pub segments_split: usize,
    pub max_joint_step_rad: f64,
    pub max_grasp_step_m: f64,
}

/// The tolerance within which the first point must hold the step's `from` foothold, as for
/// any plan (docs/plan-format.md, "What verify --plan requires", item 5).
pub const START_POSITION_TOL_M: f64 = 2e-3;
pub const START_ORIENTATION_TOL_RAD: f64 = std::f64::consts::PI / 180.0;

/// `traj` as a one-step plan of `step` of `world` for `robot`: joints matched by name, times
/// from the first point, the first point checked to hold the `from` foothold, and segments
/// longer than the plan file's density (1° per joint, 10 mm of the swinging grasp frame)
/// split by joint interpolation at constant velocity (the motion the simulator executes is
/// the same; only the samples are denser).
pub fn to_plan(
    traj: &Trajectory,
    format: Format,
    world: &World,
    robot: &Robot,
    step: &Step,
) -> Result<(PlanFile, Import), TrajectoryError> {
    let order = joint_order(&traj.joint_names, robot)?;
    let raw = samples(traj, &order)?;
    let base_frame = world.footholds[step.base].frame;
    let grasp = |q: &[f64]| {
        (base_frame * robot.swing_pose(step.base_gripper, q))
            .translation
            .vector
    };
    check_start(
        &raw[0],
        &traj.points[0].place,
        &world.footholds[step.from].frame,
        &base_frame,
        robot,
        step,
    )?;
    let dense = densify(&raw, &grasp);
    let import = Import {
        format: format.name(),
        origin: traj.origin.clone(),
        points: raw.len(),
        samples: dense.samples.len(),
        segments_split: dense.segments_split,
        max_joint_step_rad: dense.max_joint_step,
        max_grasp_step_m: dense.max_grasp_step,
    };
    let name = |g| robot.links[robot.grasp_link(g)].name.clone();
    let pose = |i: usize| Pose::from_isometry(&world.footholds[i].frame);
    let plan_step = PlanStep {
        id: step.id.clone(),
        base_link: name(step.base_gripper),
        swing_link: name(step.base_gripper.other()),
        base_pose: pose(step.base),
        from_pose: pose(step.from),
        to_pose: pose(step.to),
        joint_names: robot.joints.iter().map(|j| j.name.clone()).collect(),
        samples: dense.samples,
        stats: Stats {
            path_length_m: dense.path_length_m,
            ..Stats::default()
        },
    };
    let plan = PlanFile {
        format: FORMAT.into(),
        robot: robot.name.clone(),
        urdf: match &world.robot {
            RobotSource::Builtin(n) => format!("urdf/{n}.urdf"),
            RobotSource::File(p) => p.display().to_string(),
        },
        world: world.path.clone(),
        seed: 0,
        climb: None,
        steps: vec![plan_step],
    };
    Ok((plan, import))
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Trussclimb => "trussclimb",
            Format::Csv => "csv",
            Format::JointTrajectoryJson => "joint-trajectory-json",
            Format::Ros2Bag => "ros2-bag",
        }
    }
}

/// For each of the robot's joints (URDF order), its column in the file's `names`.
fn joint_order(names: &[String], robot: &Robot) -> Result<Vec<usize>, TrajectoryError> {
    let robot_names: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
    for (k, n) in names.iter().enumerate() {
        if !robot_names.contains(&n.as_str()) {
            return Err(bad(format!(
                "unknown joint \"{n}\" (the robot's joints are {})",
                robot_names.join(", ")
            )));
        }
        if names[..k].contains(n) {
            return Err(bad(format!("joint \"{n}\" is given twice")));
        }
    }
    robot_names
        .iter()
        .map(|r| {
            names.iter().position(|n| n == r).ok_or_else(|| {
                bad(format!(
                    "joint \"{r}\" is missing (the robot's joints are {})",
                    robot_names.join(", ")
                ))
            })
        })
        .collect()
}

/// The points as samples in URDF joint order, times from the first point; every value
/// finite, times strictly increasing, at most an hour.
fn samples(traj: &Trajectory, order: &[usize]) -> Result<Vec<Sample>, TrajectoryError> {
    let Some(first) = traj.points.first() else {
        return Err(bad("the trajectory has no points"));
    };
    let n = traj.joint_names.len();
    let mut out: Vec<Sample> = Vec::with_capacity(traj.points.len());
    for p in &traj.points {
        if p.q.len() != n {
            return Err(bad(format!(
                "{}: {} positions for {n} joints",
                p.place,
                p.q.len()
            )));
        }
        if let Some(k) = p.q.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!(
                "{}: the position of joint \"{}\" is not a finite number",
                p.place, traj.joint_names[k]
            )));
        }
        let t = p.t - first.t;
        if !t.is_finite() {
            return Err(bad(format!("{}: the time is not a finite number", p.place)));
        }
        if let Some(prev) = out.last()
            && t <= prev.t
        {
            return Err(bad(format!(
                "{}: time {} s is not after the previous point's {} s (times must increase)",
                p.place,
                p.t,
                prev.t + first.t
            )));
        }
        if t > MAX_STEP_DURATION_S {
            return Err(bad(format!(
                "{}: the trajectory lasts {t:.3} s by here; at most {MAX_STEP_DURATION_S} s are simulated (are the times in seconds?)",
                p.place
            )));
        }
        out.push(Sample {
            t,
            q: order.iter().map(|&k| p.q[k]).collect(),
        });
    }
    Ok(out)
}

/// The first point must put the swinging grasp frame on the `from` foothold (FK from the
/// base foothold), within [`START_POSITION_TOL_M`] and [`START_ORIENTATION_TOL_RAD`].
fn check_start(
    first: &Sample,
    place: &str,
    from: &Isometry3<f64>,
    base_frame: &Isometry3<f64>,
    robot: &Robot,
    step: &Step,
) -> Result<(), TrajectoryError> {
    let at = base_frame * robot.swing_pose(step.base_gripper, &first.q);
    let dp = (at.translation.vector - from.translation.vector).norm();
    let da = at.rotation.angle_to(&from.rotation);
    if dp > START_POSITION_TOL_M || da > START_ORIENTATION_TOL_RAD {
        return Err(bad(format!(
            "{place}: the first point does not hold step \"{}\"'s from-foothold: it puts the swinging grasp frame {:.1} mm / {:.2}° from it (at most {} mm / {}°)",
            step.id,
            dp * 1e3,
            da.to_degrees(),
            START_POSITION_TOL_M * 1e3,
            START_ORIENTATION_TOL_RAD.to_degrees()
        )));
    }
    Ok(())
}

/// Samples at the plan file's density.
struct Dense {
    samples: Vec<Sample>,
    segments_split: usize,
    max_joint_step: f64,
    max_grasp_step: f64,
    path_length_m: f64,
}

/// Relative slack on the density, so that a plan written and read back (rounded to the
/// nanosecond, or to degrees and back) is not split over a rounding error.
const DENSITY_SLACK: f64 = 1e-9;

/// Splits every segment on which a joint moves more than the plan file's joint step or the
/// grasp frame's origin more than its tip step (`PlanOptions`' sample resolution, the one the
/// planner writes) into `n` equal parts in joint space and in time, `n` doubled until every
/// part's grasp move is within the step.
fn densify(raw: &[Sample], grasp: &dyn Fn(&[f64]) -> Vector3<f64>) -> Dense {
    let opts = PlanOptions::default();
    let (joint_step, tip_step) = (
        opts.sample_joint_step * (1.0 + DENSITY_SLACK),
        opts.sample_tip_step * (1.0 + DENSITY_SLACK),
    );
    let mut out = Dense {
        samples: vec![raw[0].clone()],
        segments_split: 0,
        max_joint_step: 0.0,
        max_grasp_step: 0.0,
        path_length_m: 0.0,
    };
    let mut tip_a = grasp(&raw[0].q);
    for w in raw.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        let joint =
            a.q.iter()
                .zip(&b.q)
                .map(|(x, y)| (y - x).abs())
                .fold(0.0, f64::max);
        let tip_b = grasp(&b.q);
        out.max_joint_step = out.max_joint_step.max(joint);
        out.max_grasp_step = out.max_grasp_step.max((tip_b - tip_a).norm());
        let at = |s: f64| Sample {
            t: a.t + s * (b.t - a.t),
            q: a.q.iter().zip(&b.q).map(|(x, y)| x + s * (y - x)).collect(),
        };
        let mut n = (joint / joint_step).ceil().max(1.0) as usize;
        let parts = loop {
            let parts: Vec<Sample> = (1..n)
                .map(|k| at(k as f64 / n as f64))
                .chain([b.clone()])
                .collect();
            let tips: Vec<Vector3<f64>> = parts.iter().map(|s| grasp(&s.q)).collect();
            let mut prev = tip_a;
            let moves: Vec<f64> = tips
                .iter()
                .map(|p| {
                    let d = (p - prev).norm();
                    prev = *p;
                    d
                })
                .collect();
            let fits = moves.iter().all(|d| *d <= tip_step);
            // A grasp frame that jumps within a segment (it cannot, FK is continuous) would
            // double forever: 2^20 parts of a segment is far below any motion's resolution.
            if fits || n > 1 << 20 {
                out.path_length_m += moves.iter().sum::<f64>();
                break parts;
            }
            n *= 2;
        };
        out.segments_split += usize::from(parts.len() > 1);
        out.samples.extend(parts);
        tip_a = tip_b;
    }
    out
}
