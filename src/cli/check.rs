//! `trussclimb check`: the world loads, and every step's footholds are reachable and free.

use std::process::ExitCode;

use anyhow::Result;
use serde_json::json;

use super::{load, print_json};
use trussclimb::collision::{Checker, DEFAULT_MARGIN, Hit};
use trussclimb::plan::step::longest_offset;
use trussclimb::plan::{PlanOptions, StepRequest};
use trussclimb::robot::reached_at_gammas_text;

pub fn run(world: &Option<String>, json_out: bool) -> Result<ExitCode> {
    let (world, robot) = load(world)?;
    for c in &world.climbs {
        world.check_sequence(c).map_err(anyhow::Error::new)?;
    }
    let mut steps = Vec::new();
    let mut all_ok = true;
    let opts = PlanOptions::default();
    for s in &world.steps {
        let mut checker = Checker::new(&robot, &world, s.base_gripper, s.base, DEFAULT_MARGIN);
        let req = StepRequest::from_step(s);
        let inv = world.footholds[s.base].frame.inverse();
        let mut ends = Vec::new();
        let mut step_ok = true;
        for (k, (end, fh)) in [("from", s.from), ("to", s.to)].into_iter().enumerate() {
            let target = inv * world.footholds[fh].frame;
            let sols = robot.ik_all(s.base_gripper, &target);
            let free = sols
                .iter()
                .filter(|q| !checker.in_collision(&robot, q))
                .count();
            // The best IK solution's clearance and the pair that limits it; and the same
            // against the poles only (a structural self pair often limits the first).
            let name = |hit: Option<&Hit>| match hit {
                Some(Hit::Pole { link, pole, .. }) => format!(
                    "{} vs pole {}",
                    robot.links[*link].name, world.poles[*pole].id
                ),
                Some(Hit::SelfContact { link_a, link_b, .. }) => {
                    format!(
                        "{} vs {}",
                        robot.links[*link_a].name, robot.links[*link_b].name
                    )
                }
                None => String::new(),
            };
            let best_of = |c: Vec<(f64, Option<Hit>)>| {
                c.into_iter()
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(d, hit)| (d, name(hit.as_ref())))
                    .unzip()
            };
            let (best, pair): (Option<f64>, Option<String>) =
                best_of(sols.iter().map(|q| checker.clearance(&robot, q)).collect());
            let (best_pole, pole_pair): (Option<f64>, Option<String>) = best_of(
                sols.iter()
                    .map(|q| checker.pole_clearance(&robot, q))
                    .collect(),
            );
            if free == 0 {
                step_ok = false;
            }
            // A 5-DoF robot reaches a foothold only at two γ: where the file's is not one of
            // them, name the ones that reach.
            let reaching_gammas = (sols.is_empty() && robot.dof() == 5).then(|| {
                let f = &world.footholds;
                robot.reaching_gammas_deg(s.base_gripper, &f[s.base].frame, &f[fh].frame)
            });
            // The retreat (from) or approach (to) the planner would take, where it is not the
            // requested straight one: a foothold held at a joint's limit shows here.
            let offset = longest_offset(&robot, &world, &req, &opts, k).map(|o| {
                json!({"kind": if k == 0 { "retreat" } else { "approach" }, "length_m": o.length_m,
                "tilt_deg": o.tilt_deg, "cut": o.cut.map(|c| c.describe(&robot))})
            });
            ends.push(
                json!({"end": end, "foothold": world.footholds[fh].id, "ik_solutions": sols.len(),
                "collision_free": free, "best_clearance_m": best, "closest_pair": pair.unwrap_or_default(),
                "best_pole_clearance_m": best_pole, "closest_pole_pair": pole_pair.unwrap_or_default(),
                "reaching_gamma_deg": reaching_gammas, "offset": offset}),
            );
        }
        all_ok &= step_ok;
        steps.push(json!({"id": s.id, "base": world.footholds[s.base].id, "base_gripper": s.base_gripper.name(),
            "feasible": step_ok, "ends": ends}));
    }
    if json_out {
        print_json(
            &json!({"world": world.path, "name": world.name, "robot": robot.name, "poles": world.poles.len(),
            "footholds": world.footholds.len(), "climbs": world.climbs.len(), "ok": all_ok, "steps": steps}),
        );
    } else {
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
        for s in &steps {
            let ends: Vec<String> = s["ends"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|e| {
                    let mm = |c: &str, pair: &str| {
                        e[c].as_f64()
                            .map(|c| {
                                format!("{:.1} mm ({})", c * 1e3, e[pair].as_str().unwrap_or(""))
                            })
                            .unwrap_or("-".into())
                    };
                    let gammas: Vec<f64> = e["reaching_gamma_deg"]
                        .as_array()
                        .into_iter()
                        .flatten()
                        .filter_map(|g| g.as_f64())
                        .collect();
                    let hint = reached_at_gammas_text(&gammas)
                        .map_or(String::new(), |h| format!(" ({h})"));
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
                })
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
    Ok(if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
