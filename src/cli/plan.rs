//! `trussclimb plan`: plan the selected steps and write the plan file atomically.

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use super::trajectory::ExportArgs;
use super::{PlannerArgs, Select, load, print_json, write_atomic};
use trussclimb::plan::climb;
use trussclimb::plan::step::OffsetCut;
use trussclimb::plan::{PlanError, PlanOptions, SpaceKind, StepPlan, StepRequest};
use trussclimb::planfile::{FORMAT, PlanFile};
use trussclimb::robot::Robot;
use trussclimb::world::World;

/// The steps to plan: `--climb` (a chained sequence), `--step`, or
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
        let reqs = climb::requests(c);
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

/// Plans every request of `sel` (`plan::climb::plan_steps`), a spinner on stderr while each
/// step is planned and its warnings printed.
pub fn plan_all(
    world: &World,
    robot: &Robot,
    sel: &Selection,
    opts: &PlanOptions,
    seed: u64,
) -> Result<Vec<StepPlan>, PlanError> {
    let chained = sel.climb.is_some();
    let mut progress = Progress(None);
    climb::plan_steps(world, robot, &sel.reqs, chained, opts, seed, &mut progress)
}

/// The command line's climb observer: the current step's spinner, and warnings on stderr.
struct Progress(Option<Spinner>);

impl climb::Observer for Progress {
    fn planning(&mut self, step: &str, space: SpaceKind) {
        match &self.0 {
            Some(s) => s.0.set_message(Spinner::message(step, space)),
            None => self.0 = Some(Spinner::new(step, space)),
        }
    }

    fn done(&mut self) {
        self.0 = None;
    }

    fn warn(&mut self, warning: climb::Warning) {
        match &self.0 {
            Some(s) => s.0.suspend(|| eprintln!("warning: {warning}")),
            None => eprintln!("warning: {warning}"),
        }
    }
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
    export: &ExportArgs,
    json_out: bool,
) -> Result<ExitCode> {
    let (world, robot) = load(world)?;
    let opts = args.options()?;
    let sel = requests(&world, select)?;
    export.check(&sel)?;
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
        write_atomic(path, &export.bytes(&file)?)?;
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
