//! `trussclimb check`: the world loads, and the footholds of every step (listed, or in a
//! climb) are reachable and free.

use std::process::ExitCode;

use anyhow::Result;
use serde_json::{Value, json};

use super::{load, print_json};
use trussclimb::collision::{Checker, DEFAULT_MARGIN, Hit};
use trussclimb::plan::step::longest_offset;
use trussclimb::plan::{PlanOptions, StepRequest, climb};
use trussclimb::robot::{Robot, reached_at_gammas_text};
use trussclimb::world::World;

pub fn run(world: &Option<String>, json_out: bool) -> Result<ExitCode> {
    let (world, robot) = load(world)?;
    for c in &world.climbs {
        world.check_sequence(c).map_err(anyhow::Error::new)?;
    }
    let opts = PlanOptions::default();
    let steps: Vec<Value> = requests(&world)
        .iter()
        .map(|req| check_step(&world, &robot, req, &opts))
        .collect();
    let all_ok = steps.iter().all(|s| s["feasible"] == json!(true));
    if json_out {
        print_json(
            &json!({"world": world.path, "name": world.name, "robot": robot.name, "poles": world.poles.len(),
            "footholds": world.footholds.len(), "climbs": world.climbs.len(), "ok": all_ok, "steps": steps}),
        );
    } else {
        print_text(&world, &robot, &steps, &opts);
    }
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// Every `[[steps]]` entry, then every climb step that is not one of them (same base
/// gripper, base, from and to), named `C1/2` for the climb's second step.
fn requests(world: &World) -> Vec<StepRequest> {
    let mut reqs: Vec<StepRequest> = world.steps.iter().map(StepRequest::from_step).collect();
    let same = |a: &StepRequest, b: &StepRequest| {
        (a.base, a.base_foothold, a.from, a.to) == (b.base, b.base_foothold, b.from, b.to)
    };
    for c in &world.climbs {
        for r in climb::requests(c) {
            if !reqs.iter().any(|x| same(x, &r)) {
                reqs.push(r);
            }
        }
    }
    reqs
}

/// One step's verdict: both ends reachable by at least one collision-free IK solution.
fn check_step(world: &World, robot: &Robot, req: &StepRequest, opts: &PlanOptions) -> Value {
    let mut checker = Checker::new(robot, world, req.base, req.base_foothold, DEFAULT_MARGIN);
    let ends: Vec<Value> = [("from", req.from), ("to", req.to)]
        .into_iter()
        .enumerate()
        .map(|(k, (end, fh))| check_end(world, robot, &mut checker, req, opts, (k, end, fh)))
        .collect();
    let feasible = ends.iter().all(|e| e["collision_free"].as_u64() > Some(0));
    json!({"id": req.id, "base": world.footholds[req.base_foothold].id, "base_gripper": req.base.name(),
        "feasible": feasible, "ends": ends})
}

/// One end of a step (`k` 0: from, 1: to, foothold `fh`): its IK solutions, how many are
/// free, the best clearance and the pair that limits it, and the planner's offset there.
fn check_end(
    world: &World,
    robot: &Robot,
    checker: &mut Checker,
    req: &StepRequest,
    opts: &PlanOptions,
    (k, end, fh): (usize, &str, usize),
) -> Value {
    let base_frame = world.footholds[req.base_foothold].frame;
    let target = base_frame.inverse() * world.footholds[fh].frame;
    let sols = robot.ik_all(req.base, &target);
    let free = sols
        .iter()
        .filter(|q| !checker.in_collision(robot, q))
        .count();
    // The best IK solution's clearance and the pair that limits it; and the same against
    // the poles only (a structural self pair often limits the first).
    let best_of = |c: Vec<(f64, Option<Hit>)>| {
        c.into_iter()
            .max_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(d, hit)| (d, hit_name(world, robot, hit.as_ref())))
            .unzip()
    };
    let (best, pair): (Option<f64>, Option<String>) =
        best_of(sols.iter().map(|q| checker.clearance(robot, q)).collect());
    let (best_pole, pole_pair): (Option<f64>, Option<String>) = best_of(
        sols.iter()
            .map(|q| checker.pole_clearance(robot, q))
            .collect(),
    );
    // A 5-DoF robot reaches a foothold only at two γ: where the file's is not one of them,
    // name the ones that reach.
    let reaching_gammas = (sols.is_empty() && robot.dof() == 5)
        .then(|| robot.reaching_gammas_deg(req.base, &base_frame, &world.footholds[fh].frame));
    // The retreat (from) or approach (to) the planner would take, where it is not the
    // requested straight one: a foothold held at a joint's limit shows here.
    let offset = longest_offset(robot, world, req, opts, k).map(|o| {
        json!({"kind": if k == 0 { "retreat" } else { "approach" }, "length_m": o.length_m,
        "tilt_deg": o.tilt_deg, "cut": o.cut.map(|c| c.describe(robot))})
    });
    json!({"end": end, "foothold": world.footholds[fh].id, "ik_solutions": sols.len(),
    "collision_free": free, "best_clearance_m": best, "closest_pair": pair.unwrap_or_default(),
    "best_pole_clearance_m": best_pole, "closest_pole_pair": pole_pair.unwrap_or_default(),
    "reaching_gamma_deg": reaching_gammas, "offset": offset})
}

fn hit_name(world: &World, robot: &Robot, hit: Option<&Hit>) -> String {
    match hit {
        Some(Hit::Pole { link, pole, .. }) => format!(
            "{} vs pole {}",
            robot.links[*link].name, world.poles[*pole].id
        ),
        Some(Hit::SelfContact { link_a, link_b, .. }) => format!(
            "{} vs {}",
            robot.links[*link_a].name, robot.links[*link_b].name
        ),
        None => String::new(),
    }
}

fn print_text(world: &World, robot: &Robot, steps: &[Value], opts: &PlanOptions) {
    println!(
        "{} ({}): robot {}, {} poles, {} footholds, {} steps, {} climbs",
        world.path,
        world.name,
        robot.name,
        world.poles.len(),
        world.footholds.len(),
        world.steps.len(),
        world.climbs.len()
    );
    if let Some(fit) = trussclimb::robot::mesh::fit(&robot.links) {
        println!(
            "  meshes: {} collision meshes in {} capsules of {:.2}× their convex hulls' volume (most: {:.2}×, link {} {})",
            fit.meshes,
            fit.capsules,
            fit.ratio(),
            fit.worst.2,
            fit.worst.0,
            fit.worst.1
        );
    }
    if !robot.has_analytic_ik() {
        println!(
            "  IK: numerical (the analytic IK needs Climbot-5D's or -6D's joint order, every joint on the base z axis at zero)"
        );
    }
    for s in steps {
        let ends: Vec<String> = s["ends"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|e| end_line(e, opts))
            .collect();
        println!(
            "  step {} (base {} by {}): {} — {}",
            s["id"].as_str().unwrap_or(""),
            s["base"].as_str().unwrap_or(""),
            s["base_gripper"].as_str().unwrap_or(""),
            if s["feasible"].as_bool() == Some(true) {
                "ok"
            } else {
                "INFEASIBLE"
            },
            ends.join("; ")
        );
    }
}

/// One end of a step as text, from its JSON report.
fn end_line(e: &Value, opts: &PlanOptions) -> String {
    let mm = |c: &str, pair: &str| {
        e[c].as_f64()
            .map(|c| format!("{:.1} mm ({})", c * 1e3, e[pair].as_str().unwrap_or("")))
            .unwrap_or("-".into())
    };
    let gammas: Vec<f64> = e["reaching_gamma_deg"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|g| g.as_f64())
        .collect();
    let hint = reached_at_gammas_text(&gammas).map_or(String::new(), |h| format!(" ({h})"));
    let o = &e["offset"];
    let cut = match o["cut"].as_str() {
        Some(cut) => format!(
            ", {} {:.0} mm{} (the straight {:.0} mm one is {cut})",
            o["kind"].as_str().unwrap_or(""),
            o["length_m"].as_f64().unwrap_or(0.0) * 1e3,
            match o["tilt_deg"].as_f64() {
                Some(t) if t != 0.0 => format!(" turned {t:+.0}°"),
                _ => String::new(),
            },
            opts.retreat_dx.hypot(opts.retreat_dz) * 1e3,
        ),
        None => String::new(),
    };
    format!(
        "{} {}: {} IK, {} free, clearance {}, to the poles {}{cut}{hint}",
        e["end"].as_str().unwrap_or(""),
        e["foothold"].as_str().unwrap_or(""),
        e["ik_solutions"],
        e["collision_free"],
        mm("best_clearance_m", "closest_pair"),
        mm("best_pole_clearance_m", "closest_pole_pair"),
    )
}
