//! `trussclimb plan`: plan the selected steps and write the plan file atomically.

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;

use super::{PlannerArgs, Select, load, print_json, write_atomic};
use trussclimb::plan::step::OffsetCut;
use trussclimb::plan::{PlanError, PlanOptions, SpaceKind, StepPlan, StepRequest, plan_step};
use trussclimb::planfile::{FORMAT, PlanFile};
use trussclimb::robot::Robot;
use trussclimb::world::World;

/// The RNG of step `k` of a run with `seed`: independent streams, reproducible bit for bit.
pub fn step_rng(seed: u64, k: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k as u64);
    rng
}

/// The steps to plan: `--climb` (a chained sequence, grippers alternating), `--step`, or
/// every step of the world.
pub struct Selection {
    pub climb: Option<String>,
    pub reqs: Vec<StepRequest>,
}

pub fn requests(world: &World, select: &Select) -> Result<Selection> {
    if let Some(id) = &select.climb {
        let Some(c) = world.climb(id) else {
            let ids: Vec<_> = world.climbs.iter().map(|c| c.id.as_str()).collect();
            bail!(
                "{}: no climb \"{id}\" (climbs: {})",
                world.path,
                ids.join(", ")
            )
        };
        world.check_sequence(c).map_err(anyhow::Error::new)?;
        let mut base = c.base_gripper;
        let mut reqs = Vec::new();
        for (k, s) in c.steps.iter().enumerate() {
            reqs.push(StepRequest {
                id: format!("{}/{}", c.id, k + 1),
                base,
                base_foothold: s.base,
                from: s.from,
                to: s.to,
                start_q: None,
                avoid_goal_q: Vec::new(),
            });
            // The gripper that arrived holds; the other one swings next.
            base = base.other();
        }
        return Ok(Selection {
            climb: Some(c.id.clone()),
            reqs,
        });
    }
    let steps: Vec<_> = match &select.step {
        Some(id) => match world.step(id) {
            Some(s) => vec![s],
            None => {
                let ids: Vec<_> = world.steps.iter().map(|s| s.id.as_str()).collect();
                bail!(
                    "{}: no step \"{id}\" (steps: {})",
                    world.path,
                    ids.join(", ")
                )
            }
        },
        None => world.steps.iter().collect(),
    };
    if steps.is_empty() {
        let climbs: Vec<_> = world
            .climbs
            .iter()
            .map(|c| format!("--climb {}", c.id))
            .collect();
        if climbs.is_empty() {
            bail!(
                "{}: the world has no [[steps]] and no [[climbs]] to plan",
                world.path
            );
        }
        bail!(
            "{}: the world has no [[steps]]; select a climb: {}",
            world.path,
            climbs.join(", ")
        );
    }
    let reqs = steps.into_iter().map(StepRequest::from_step).collect();
    Ok(Selection { climb: None, reqs })
}

/// The gait of a planning request (see `trussclimb::plan::gait`).
pub fn gait(world: &World, r: &StepRequest) -> &'static str {
    let f = |i: usize| world.footholds[i].frame;
    trussclimb::plan::gait::classify(&f(r.base_foothold), &f(r.from), &f(r.to)).name()
}

/// Plans every request; in a climb each step starts where the previous one ended (the same
/// joint vector: plan samples are in URDF joint order whichever gripper is the base). The
/// first failure ends the run, except that a climb step with no path from where the step
/// before it ended sends that step back to another IK branch of its target (with a warning),
/// up to [`MAX_BACKTRACKS`] times; the error is then the one of the furthest step reached.
/// On lattice climbs (`tests/generated_trusses.rs`) the previous step's branch choice was
/// why 2 of 5 climbs that found no path failed: their failing step plans on its own.
pub fn plan_all(
    world: &World,
    robot: &Robot,
    sel: &Selection,
    opts: &PlanOptions,
    seed: u64,
) -> Result<Vec<StepPlan>, PlanError> {
    let mut out: Vec<StepPlan> = Vec::new();
    // Per step, the target configurations it must not end in again.
    let mut avoid: Vec<Vec<Vec<f64>>> = vec![Vec::new(); sel.reqs.len()];
    let mut furthest: Option<(usize, PlanError)> = None;
    let mut backtracks = 0;
    while out.len() < sel.reqs.len() {
        let k = out.len();
        let mut r = sel.reqs[k].clone();
        if sel.climb.is_some() {
            r.start_q = out
                .last()
                .and_then(|p| p.step.samples.last())
                .map(|s| s.q.clone());
        }
        r.avoid_goal_q = avoid[k].clone();
        match plan_step_in_either_space(world, robot, &r, opts, seed, k) {
            Ok(p) => out.push(p),
            Err(e) => {
                if furthest.as_ref().is_none_or(|(f, _)| k >= *f) {
                    furthest = Some((k, e.clone()));
                }
                let retry = matches!(
                    e,
                    PlanError::NoPath { .. } | PlanError::TargetBranchesRuledOut { .. }
                );
                let Some(previous) = out.last().filter(|_| retry && backtracks < MAX_BACKTRACKS)
                else {
                    return Err(furthest.map_or(e, |(_, f)| f));
                };
                eprintln!(
                    "warning: step {}: no path from where step {} ends; planning {} again to \
                     another IK branch of its target",
                    r.id, previous.step.id, previous.step.id
                );
                if let Some(end) = previous.step.samples.last() {
                    avoid[k - 1].push(end.q.clone());
                }
                avoid[k].clear();
                out.pop();
                backtracks += 1;
            }
        }
    }
    Ok(out)
}

/// Climb steps planned again after the step after them found no path (see [`plan_all`]).
const MAX_BACKTRACKS: usize = 4;

/// One step in the requested space; a step that finds no path in task space is planned
/// again in joint space (with a warning): the 5D task-space state carries the approach sign
/// by continuity and cannot reach every configuration the joints can. Measured on generated
/// trusses (`tests/generated_trusses.rs`, 30 per robot and base): joint space planned 5 of
/// the 7 steps that task space could not. Warns where the retreat or approach was shortened
/// or turned.
fn plan_step_in_either_space(
    world: &World,
    robot: &Robot,
    r: &StepRequest,
    opts: &PlanOptions,
    seed: u64,
    k: usize,
) -> Result<StepPlan, PlanError> {
    let spinner = Spinner::new(&r.id, opts.space);
    let p = match plan_step(robot, world, r, opts, &mut step_rng(seed, k)) {
        Err(PlanError::NoPath { .. }) if opts.space == SpaceKind::Task => {
            spinner.0.suspend(|| {
                eprintln!(
                    "warning: step {}: no path found in task space; planning in joint space",
                    r.id
                )
            });
            spinner
                .0
                .set_message(Spinner::message(&r.id, SpaceKind::Joint));
            let joint = PlanOptions {
                space: SpaceKind::Joint,
                ..*opts
            };
            plan_step(robot, world, r, &joint, &mut step_rng(seed, k))?
        }
        p => p?,
    };
    let requested = opts.retreat_dx.hypot(opts.retreat_dz);
    for (what, used, tilt, cut) in [
        ("retreat", p.retreat_m, p.retreat_tilt_deg, p.retreat_cut),
        (
            "approach",
            p.approach_m,
            p.approach_tilt_deg,
            p.approach_cut,
        ),
    ] {
        if let Some(cut) = cut {
            let turned = if tilt != 0.0 {
                format!(", turned {tilt:+.0}° toward the pole's axis")
            } else {
                String::new()
            };
            spinner.0.suspend(|| {
                eprintln!(
                    "warning: step {}: the {:.0} mm straight {what} is {}; {:.0} mm used{turned}",
                    r.id,
                    requested * 1e3,
                    cut.describe(robot),
                    used * 1e3
                )
            });
        }
    }
    Ok(p)
}

/// A spinner on stderr while a step is planned (drawn only on a terminal): a hard step can
/// search for seconds, up to `--time-limit`, before it is found or given up. Cleared when
/// dropped, also on an early return.
struct Spinner(ProgressBar);

impl Spinner {
    fn new(id: &str, space: SpaceKind) -> Spinner {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} planning {msg} [{elapsed}]")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.set_message(Spinner::message(id, space));
        bar.enable_steady_tick(Duration::from_millis(100));
        Spinner(bar)
    }

    fn message(id: &str, space: SpaceKind) -> String {
        let space = match space {
            SpaceKind::Task => "task",
            SpaceKind::Joint => "joint",
        };
        format!("step {id} in {space} space")
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

pub fn plan_file(
    world: &World,
    robot: &Robot,
    seed: u64,
    climb: Option<String>,
    plans: &[StepPlan],
) -> PlanFile {
    PlanFile {
        format: FORMAT.into(),
        robot: robot.name.clone(),
        urdf: match &world.robot {
            trussclimb::world::RobotSource::Builtin(n) => format!("urdf/{n}.urdf"),
            trussclimb::world::RobotSource::File(p) => p.display().to_string(),
        },
        world: world.path.clone(),
        seed,
        climb,
        steps: plans.iter().map(|p| p.step.clone()).collect(),
    }
}

pub fn summary_json(p: &StepPlan, gait: &str, robot: &Robot) -> serde_json::Value {
    // Why the straight retreat/approach was not used, as the warning says it; null if it was.
    let cut = |c: Option<OffsetCut>| c.map(|c| c.describe(robot));
    json!({
        "id": p.step.id,
        "gait": gait,
        "stats": p.step.stats,
        "samples": p.step.samples.len(),
        "duration_s": p.step.samples.last().map(|s| s.t).unwrap_or(0.0),
        "raw_length_m": p.raw_length_m,
        "shortcut_length_m": p.shortcut_length_m,
        "smoothed_length_m": p.smoothed_length_m,
        "space": p.space,
        "retreat_m": p.retreat_m,
        "approach_m": p.approach_m,
        "retreat_tilt_deg": p.retreat_tilt_deg,
        "approach_tilt_deg": p.approach_tilt_deg,
        "retreat_cut": cut(p.retreat_cut),
        "approach_cut": cut(p.approach_cut),
        "motion": p.motion,
    })
}

pub fn run(
    world: &Option<String>,
    select: &Select,
    args: &PlannerArgs,
    out: Option<&Path>,
    json_out: bool,
) -> Result<ExitCode> {
    let (world, robot) = load(world)?;
    let opts = args.options()?;
    let sel = requests(&world, select)?;
    let plans = match plan_all(&world, &robot, &sel, &opts, args.seed) {
        Ok(p) => p,
        Err(e) => {
            if json_out {
                print_json(&json!({"ok": false, "error": e.to_string()}));
            }
            eprintln!("plan failed: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    let file = plan_file(&world, &robot, args.seed, sel.climb.clone(), &plans);
    if let Some(path) = out {
        write_atomic(path, serde_json::to_string_pretty(&file)?.as_bytes())?;
    }
    if json_out {
        print_json(
            &json!({"ok": true, "out": out.map(|p| p.display().to_string()), "steps": plans.iter().zip(&sel.reqs).map(|(p, r)| summary_json(p, gait(&world, r), &robot)).collect::<Vec<_>>()}),
        );
    } else {
        for (p, r) in plans.iter().zip(&sel.reqs) {
            let s = &p.step.stats;
            println!(
                "{} ({}): planned in {:.2} ms, {} iterations, {} nodes, swing path {:.3} m, {:.2} s of motion, {} samples",
                p.step.id,
                gait(&world, r),
                s.planning_time_s * 1e3,
                s.iterations,
                s.tree_nodes,
                s.path_length_m,
                p.step.samples.last().map(|x| x.t).unwrap_or(0.0),
                p.step.samples.len()
            );
        }
        if let Some(path) = out {
            println!("wrote {}", path.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}
