//! `trussclimb grips`: the grasp candidates along every member (or pole) of a world that the
//! open gripper can take without coming within the margin of another pole.

use std::process::ExitCode;

use anyhow::{Result, bail};
use clap::Args;
use serde_json::{Value, json};

use super::{load, print_json};
use trussclimb::collision::grips::{
    Candidate, GripCounts, GripOptions, GripperModel, Verdict, candidate_count, candidates, counts,
};
use trussclimb::robot::{Robot, RobotKind};
use trussclimb::world::World;

/// More candidates than this are refused (a spacing or γ step far too fine).
const MAX_CANDIDATES: f64 = 5e6;

const EXAMPLE: &str = "Examples:
  trussclimb grips climb-6d
  trussclimb grips truss.toml --member M3 --grasp-spacing 0.1 --gamma-step 45
  trussclimb grips truss.toml --json > grips.json

Each kept line is a foothold as it can be written into the world:
  [[footholds]]
  id = \"G1\"
  pole = \"M3\"          # the member
  t = 0.35
  gamma_deg = 90.0
  flip = false

A candidate is kept where both grippers' capsules, the grasp frame on the pole, keep the
planner's margin (5 mm) from every other pole. For Climbot-5D a route must also keep the
grasp axes in the robot's plane from its base: that filter is not applied here
(docs/world-format.md, \"Grasp candidates\").";

#[derive(Args, Debug)]
#[command(after_help = EXAMPLE)]
pub struct GripsArgs {
    /// World TOML file or built-in world (paper-5d, paper-6d, climb-5d, climb-6d).
    pub world: String,
    /// Only the candidates on this member (or pole) id; the others still count as obstacles.
    #[arg(long, value_name = "ID")]
    pub member: Option<String>,
    /// Distance between stations along a member, metres (at least 0.001).
    #[arg(long, value_name = "M", default_value_t = 0.05)]
    pub grasp_spacing: f64,
    /// Step between the grasp directions γ on a round member, degrees, in [0.1, 360]
    /// (square members are grasped face-on: four γ).
    #[arg(long, value_name = "DEG", default_value_t = 30.0)]
    pub gamma_step: f64,
    /// Print one JSON document on stdout instead of the tables.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: &GripsArgs) -> Result<ExitCode> {
    if !(args.grasp_spacing.is_finite() && args.grasp_spacing >= 0.001) {
        bail!(
            "--grasp-spacing must be at least 0.001 m, got {}",
            args.grasp_spacing
        );
    }
    if !(args.gamma_step.is_finite() && (0.1..=360.0).contains(&args.gamma_step)) {
        bail!(
            "--gamma-step must be between 0.1 and 360 degrees, got {}",
            args.gamma_step
        );
    }
    let (world, robot) = load(&Some(args.world.clone()))?;
    let poles: Vec<usize> = match &args.member {
        Some(id) => match world.pole_index(id) {
            Some(k) => vec![k],
            None => bail!("{}: no member or pole {id:?}", world.path),
        },
        None => (0..world.poles.len()).collect(),
    };
    let opts = GripOptions {
        spacing: args.grasp_spacing,
        gamma_step_deg: args.gamma_step,
        ..GripOptions::default()
    };
    let gripper = GripperModel::new(&robot);
    let n = candidate_count(&world, &poles, gripper.half_width, &opts);
    if n > MAX_CANDIDATES {
        bail!(
            "{n:.0} candidates requested (at most {MAX_CANDIDATES:.0}): raise --grasp-spacing or --gamma-step"
        );
    }
    let cands = candidates(&world, &gripper, &poles, &opts);
    let c = counts(&world, &gripper, &poles, &cands);
    if args.json {
        print_json(&document(&world, &robot, &opts, &cands, &c));
    } else {
        print_tables(&world, &robot, &poles, &cands, &c, &opts);
    }
    Ok(ExitCode::SUCCESS)
}

fn counts_json(c: &GripCounts) -> Value {
    json!({"generated": c.generated, "kept": c.kept,
    "rejected": {"overlap": c.overlap, "within_margin": c.within_margin},
    "short_members": c.short_poles})
}

fn verdict_name(v: Verdict) -> &'static str {
    match v {
        Verdict::Kept => "kept",
        Verdict::Overlap => "overlap",
        Verdict::WithinMargin => "within_margin",
    }
}

fn candidate_json(world: &World, c: &Candidate) -> Value {
    let p = c.frame.translation.vector;
    let q = c.frame.rotation.coords;
    json!({"member": world.poles[c.pole].id, "t": c.t, "gamma_deg": c.gamma_deg,
    "flip": c.flip, "position": [p.x, p.y, p.z], "rotation_xyzw": [q.x, q.y, q.z, q.w],
    "clearance_m": c.nearest.map(|n| n.0),
    "nearest_member": c.nearest.map(|n| world.poles[n.1].id.clone()),
    "kept": c.verdict == Verdict::Kept, "verdict": verdict_name(c.verdict)})
}

fn document(
    world: &World,
    robot: &Robot,
    o: &GripOptions,
    cands: &[Candidate],
    c: &GripCounts,
) -> Value {
    json!({"world": world.path, "robot": robot.name,
    "grasp_spacing_m": o.spacing, "gamma_step_deg": o.gamma_step_deg, "margin_m": o.margin,
    "plane_constraint_applied": false, "plane_constraint_needed": robot.kind == RobotKind::Climbot5D,
    "counts": counts_json(c),
    "candidates": cands.iter().map(|x| candidate_json(world, x)).collect::<Vec<_>>()})
}

fn print_tables(
    world: &World,
    robot: &Robot,
    poles: &[usize],
    cands: &[Candidate],
    c: &GripCounts,
    o: &GripOptions,
) {
    println!(
        "{} ({}): robot {}, grasp spacing {} mm, γ step {}° on round members, margin {} mm",
        world.path,
        world.name,
        robot.name,
        o.spacing * 1e3,
        o.gamma_step_deg,
        o.margin * 1e3
    );
    for &k in poles {
        let kept: Vec<&Candidate> = cands
            .iter()
            .filter(|x| x.pole == k && x.verdict == Verdict::Kept)
            .collect();
        let all = cands.iter().filter(|x| x.pole == k).count();
        println!(
            "\nmember {} ({} of {} kept)",
            world.poles[k].id,
            kept.len(),
            all
        );
        if kept.is_empty() {
            continue;
        }
        println!(
            "  {:>8}  {:>8}  {:<5}  {:>26}  {:>10}",
            "t m", "γ deg", "flip", "grasp frame x, y, z (m)", "clear mm"
        );
        for x in kept {
            let p = x.frame.translation.vector;
            let clear = x
                .nearest
                .map_or("-".to_string(), |n| format!("{:.1}", n.0 * 1e3));
            println!(
                "  {:>8.3}  {:>8.2}  {:<5}  {:>8.3} {:>8.3} {:>8.3}  {:>10}",
                x.t, x.gamma_deg, x.flip, p.x, p.y, p.z, clear
            );
        }
    }
    println!(
        "\n{} candidates, {} kept, {} rejected ({} reach into another member, {} within the margin), {} members shorter than the gripper",
        c.generated,
        c.kept,
        c.overlap + c.within_margin,
        c.overlap,
        c.within_margin,
        c.short_poles
    );
    if robot.kind == RobotKind::Climbot5D {
        println!(
            "note: Climbot-5D holds a foothold only at the γ that keep both grasp axes in its plane; a route must filter these candidates by that constraint from its base"
        );
    }
}
