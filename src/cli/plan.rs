//! `trussclimb plan`: plan the selected steps and write the plan file atomically.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{Result, bail};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde_json::json;

use super::{PlannerArgs, Select, load, print_json, write_atomic};
use trussclimb::plan::file::{FORMAT, PlanFile};
use trussclimb::plan::{PlanError, PlanOptions, StepPlan, StepRequest, plan_step};
use trussclimb::robot::Robot;
use trussclimb::world::World;

/// The RNG of step `k` of a run with `seed`: independent streams, reproducible bit for bit.
pub fn step_rng(seed: u64, k: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(k as u64);
    rng
}

/// The world's steps selected by `--step` (all when absent), as planning requests.
pub fn requests(world: &World, select: &Select) -> Result<Vec<StepRequest>> {
    if let Some(c) = &select.climb {
        bail!("--climb {c}: whole climbs are not built yet (single steps only)");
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
        bail!("{}: the world has no [[steps]] to plan", world.path);
    }
    Ok(steps
        .into_iter()
        .map(|s| StepRequest {
            id: s.id.clone(),
            base: s.base_gripper,
            base_foothold: s.base,
            from: s.from,
            to: s.to,
            start_q: None,
        })
        .collect())
}

/// Plans every request; the first failure ends the run.
pub fn plan_all(
    world: &World,
    robot: &Robot,
    reqs: &[StepRequest],
    opts: &PlanOptions,
    seed: u64,
) -> Result<Vec<StepPlan>, PlanError> {
    reqs.iter()
        .enumerate()
        .map(|(k, r)| plan_step(robot, world, r, opts, &mut step_rng(seed, k)))
        .collect()
}

pub fn plan_file(world: &World, robot: &Robot, seed: u64, plans: &[StepPlan]) -> PlanFile {
    PlanFile {
        format: FORMAT.into(),
        robot: robot.name.clone(),
        urdf: match &world.robot {
            trussclimb::world::RobotSource::Builtin(n) => format!("urdf/{n}.urdf"),
            trussclimb::world::RobotSource::File(p) => p.display().to_string(),
        },
        world: world.path.clone(),
        seed,
        climb: None,
        steps: plans.iter().map(|p| p.step.clone()).collect(),
    }
}

pub fn summary_json(p: &StepPlan) -> serde_json::Value {
    json!({
        "id": p.step.id,
        "stats": p.step.stats,
        "samples": p.step.samples.len(),
        "duration_s": p.step.samples.last().map(|s| s.t).unwrap_or(0.0),
        "raw_length_m": p.raw_length_m,
        "shortcut_length_m": p.shortcut_length_m,
        "smoothed_length_m": p.smoothed_length_m,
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
    let reqs = requests(&world, select)?;
    let plans = match plan_all(&world, &robot, &reqs, &opts, args.seed) {
        Ok(p) => p,
        Err(e) => {
            if json_out {
                print_json(&json!({"ok": false, "error": e.to_string()}));
            }
            eprintln!("plan failed: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    let file = plan_file(&world, &robot, args.seed, &plans);
    if let Some(path) = out {
        write_atomic(path, serde_json::to_string_pretty(&file)?.as_bytes())?;
    }
    if json_out {
        print_json(
            &json!({"ok": true, "out": out.map(|p| p.display().to_string()), "steps": plans.iter().map(summary_json).collect::<Vec<_>>()}),
        );
    } else {
        for p in &plans {
            let s = &p.step.stats;
            println!(
                "{}: planned in {:.2} ms, {} iterations, {} nodes, swing path {:.3} m, {:.2} s of motion, {} samples",
                p.step.id,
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
