//! A climb: steps planned in a row, each starting where the one before it ended.
//!
//! Two recoveries make a climb more than a loop over [`plan_step`]:
//! - **The task→joint fallback.** A step that finds no path in task space is planned again
//!   in joint space: the 5D task-space state carries the approach sign by continuity and
//!   cannot reach every configuration the joints can.
//! - **Backtracking.** A climb step with no path from where the step before it ended sends
//!   that step back to another IK branch of its target (its end configuration is added to
//!   the step's `avoid_goal_q`), up to [`MAX_BACKTRACKS`] times: the previous step's branch
//!   choice, not the step itself, is often what leaves no path.
//!
//! Every step `k` of a run with seed `s` draws from its own RNG stream ([`step_rng`]), so a
//! step planned again draws the same numbers and a run is reproducible bit for bit.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::step::OffsetCut;
use super::{PlanError, PlanOptions, SpaceKind, StepPlan, StepRequest, plan_step};
use crate::robot::Robot;
use crate::world::{Climb, World};

/// Climb steps planned again after the step after them found no path.
pub const MAX_BACKTRACKS: usize = 4;

/// The RNG of step `k` of a run with `seed`: independent streams, reproducible bit for bit.
pub fn step_rng(seed: u64, k: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k as u64);
    rng
}

/// The planning requests of a climb's steps. Where a step's base is the foothold the step
/// before it grasped, the gripper that arrived holds and the other swings; else the same
/// gripper swings again. The caller checks the sequence first (`World::check_sequence`).
pub fn requests(climb: &Climb) -> Vec<StepRequest> {
    let mut base = climb.base_gripper;
    let mut reqs = Vec::new();
    for (k, s) in climb.steps.iter().enumerate() {
        if k > 0 && s.base == climb.steps[k - 1].to {
            base = base.other();
        }
        reqs.push(StepRequest {
            id: format!("{}/{}", climb.id, k + 1),
            base,
            base_foothold: s.base,
            from: s.from,
            to: s.to,
            start_q: None,
            avoid_goal_q: Vec::new(),
        });
    }
    reqs
}

/// Something a user should know about a planned climb: the plan is valid, but not the one
/// asked for in every detail.
#[derive(Clone, Debug, PartialEq)]
pub enum Warning {
    /// The step found no path in task space and is planned in joint space.
    JointSpaceFallback { step: String },
    /// `step` found no path from where `previous` ends: `previous` is planned again to
    /// another IK branch of its target.
    Backtrack { step: String, previous: String },
    /// The straight retreat or approach of `step` was not used.
    OffsetCut {
        step: String,
        /// "retreat" or "approach".
        what: &'static str,
        requested_m: f64,
        used_m: f64,
        /// Its direction's turn toward the pole's axis (degrees, 0: not turned).
        tilt_deg: f64,
        /// Why ([`OffsetCut::describe`]).
        why: String,
    },
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Warning::JointSpaceFallback { step } => write!(
                f,
                "step {step}: no path found in task space; planning in joint space"
            ),
            Warning::Backtrack { step, previous } => write!(
                f,
                "step {step}: no path from where step {previous} ends; planning {previous} \
                 again to another IK branch of its target"
            ),
            Warning::OffsetCut {
                step,
                what,
                requested_m,
                used_m,
                tilt_deg,
                why,
            } => {
                let turned = if *tilt_deg != 0.0 {
                    format!(", turned {tilt_deg:+.0}° toward the pole's axis")
                } else {
                    String::new()
                };
                write!(
                    f,
                    "step {step}: the {:.0} mm straight {what} is {why}; {:.0} mm used{turned}",
                    requested_m * 1e3,
                    used_m * 1e3
                )
            }
        }
    }
}

/// What a climb reports while it plans; the command line draws a spinner per step and
/// prints the warnings, a test may collect them.
pub trait Observer {
    /// Planning `step` in `space` begins (again in joint space after a task-space dead end).
    fn planning(&mut self, _step: &str, _space: SpaceKind) {}
    /// The step being planned is done, planned or not.
    fn done(&mut self) {}
    fn warn(&mut self, _warning: Warning) {}
}

/// An observer that keeps the warnings and ignores the rest.
#[derive(Default, Debug)]
pub struct Warnings(pub Vec<Warning>);

impl Observer for Warnings {
    fn warn(&mut self, warning: Warning) {
        self.0.push(warning);
    }
}

/// Plans every request; with `chained` (a climb) each step starts where the previous one
/// ended (the same joint vector: plan samples are in URDF joint order whichever gripper is
/// the base). The first failure ends the run, except that a step with no path sends the
/// step before it back to another IK branch of its target, up to [`MAX_BACKTRACKS`] times;
/// the error is then the one of the furthest step reached.
pub fn plan_steps(
    world: &World,
    robot: &Robot,
    reqs: &[StepRequest],
    chained: bool,
    opts: &PlanOptions,
    seed: u64,
    observer: &mut dyn Observer,
) -> Result<Vec<StepPlan>, PlanError> {
    let mut out: Vec<StepPlan> = Vec::new();
    // Per step, the target configurations it must not end in again.
    let mut avoid: Vec<Vec<Vec<f64>>> = vec![Vec::new(); reqs.len()];
    let mut furthest: Option<(usize, PlanError)> = None;
    let mut backtracks = 0;
    while out.len() < reqs.len() {
        let k = out.len();
        let mut r = reqs[k].clone();
        if chained {
            r.start_q = out
                .last()
                .and_then(|p| p.step.samples.last())
                .map(|s| s.q.clone());
        }
        r.avoid_goal_q = avoid[k].clone();
        let e = match plan_step_in_either_space(world, robot, &r, opts, seed, k, observer) {
            Ok(p) => {
                out.push(p);
                continue;
            }
            Err(e) => e,
        };
        if furthest.as_ref().is_none_or(|(f, _)| k >= *f) {
            furthest = Some((k, e.clone()));
        }
        let retry = matches!(
            e,
            PlanError::NoPath { .. } | PlanError::TargetBranchesRuledOut { .. }
        );
        let Some(previous) = out.last().filter(|_| retry && backtracks < MAX_BACKTRACKS) else {
            return Err(furthest.map_or(e, |(_, f)| f));
        };
        observer.warn(Warning::Backtrack {
            step: r.id.clone(),
            previous: previous.step.id.clone(),
        });
        if let Some(end) = previous.step.samples.last() {
            avoid[k - 1].push(end.q.clone());
        }
        avoid[k].clear();
        out.pop();
        backtracks += 1;
    }
    Ok(out)
}

/// Step `k` in the requested space, and in joint space where task space finds no path (with
/// a warning). Warns where the retreat or approach was shortened or turned.
pub fn plan_step_in_either_space(
    world: &World,
    robot: &Robot,
    r: &StepRequest,
    opts: &PlanOptions,
    seed: u64,
    k: usize,
    observer: &mut dyn Observer,
) -> Result<StepPlan, PlanError> {
    observer.planning(&r.id, opts.space);
    let planned = match plan_step(robot, world, r, opts, &mut step_rng(seed, k)) {
        Err(PlanError::NoPath { .. }) if opts.space == SpaceKind::Task => {
            observer.warn(Warning::JointSpaceFallback { step: r.id.clone() });
            observer.planning(&r.id, SpaceKind::Joint);
            let joint = PlanOptions {
                space: SpaceKind::Joint,
                ..*opts
            };
            plan_step(robot, world, r, &joint, &mut step_rng(seed, k))
        }
        p => p,
    };
    let p = match planned {
        Ok(p) => p,
        Err(e) => {
            observer.done();
            return Err(e);
        }
    };
    let requested_m = opts.retreat_dx.hypot(opts.retreat_dz);
    let ends: [(&'static str, f64, f64, Option<OffsetCut>); 2] = [
        ("retreat", p.retreat_m, p.retreat_tilt_deg, p.retreat_cut),
        (
            "approach",
            p.approach_m,
            p.approach_tilt_deg,
            p.approach_cut,
        ),
    ];
    for (what, used_m, tilt_deg, cut) in ends {
        if let Some(cut) = cut {
            observer.warn(Warning::OffsetCut {
                step: r.id.clone(),
                what,
                requested_m,
                used_m,
                tilt_deg,
                why: cut.describe(robot),
            });
        }
    }
    observer.done();
    Ok(p)
}
