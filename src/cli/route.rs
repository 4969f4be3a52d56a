//! `trussclimb route`: the fewest-move climb from a start to a goal member or foothold
//! (`trussclimb::route`), written as a plan and as a world with the route as a climb, and
//! optionally verified in physics as one run.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};

use super::plan::plan_file;
use super::verify::{CaseInput, Output, PlanSource, run_single};
use super::{PlannerArgs, load, load_robot, print_json, write_atomic};
use trussclimb::collision::grips::GripOptions;
use trussclimb::plan::StepPlan;
use trussclimb::route::{self, Goal, Problem, Route, RouteError, RouteStats};
use trussclimb::world::{Gripper, World};

#[derive(Args, Debug)]
pub struct RouteArgs {
    /// World TOML file or built-in world (paper-5d, paper-6d, climb-5d, climb-6d).
    pub world: String,
    /// The start: the footholds of the world held by g1 and by g2, as `FA,FB`.
    #[arg(long, value_name = "FA,FB")]
    pub start: String,
    /// The base gripper of the first move (default: whichever gives the best route).
    #[arg(long, value_enum)]
    pub base: Option<GripperArg>,
    /// The goal: a member (`MEMBER`, or `MEMBER@T0..T1` for the part of it T0 to T1 metres
    /// from its first node) or a foothold of the world (an id that is not a member's).
    #[arg(long, value_name = "MEMBER[@T0..T1]|FOOTHOLD")]
    pub goal: String,
    /// The most moves a route may have.
    #[arg(long, default_value_t = 30)]
    pub max_moves: usize,
    /// The most states one search pass may expand before it gives up.
    #[arg(long, default_value_t = 200_000)]
    pub max_states: usize,
    /// Distance between grasp stations along a member (metres).
    #[arg(long, default_value_t = 0.05, value_name = "M")]
    pub grasp_spacing: f64,
    /// Step between grasp directions on a cylinder member (degrees; Climbot-6D).
    #[arg(long, default_value_t = 30.0, value_name = "DEG")]
    pub gamma_step: f64,
    #[command(flatten)]
    pub planner: PlannerArgs,
    /// Write the route's plan here (trussclimb.plan/1, a climb).
    #[arg(long, value_name = "PLAN.json")]
    pub out: Option<PathBuf>,
    /// Write the world plus the route's footholds (R1, R2, …) and the climb ROUTE here, for
    /// `trussclimb verify ROUTE.toml --climb ROUTE`.
    #[arg(long, value_name = "ROUTE.toml")]
    pub out_world: Option<PathBuf>,
    /// Verify the whole route in physics (one run with base switches); the exit code is
    /// that verdict.
    #[arg(long)]
    pub verify: bool,
    /// With --verify: record the run here (default ROUTE.mcap).
    #[arg(long, value_name = "FILE.mcap", requires = "verify")]
    pub record: Option<PathBuf>,
    /// Print one JSON document on stdout instead of the human report.
    #[arg(long)]
    pub json: bool,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum GripperArg {
    G1,
    G2,
}

/// The goal named on the command line.
fn parse_goal(world: &World, text: &str) -> Result<Goal> {
    let (name, range) = match text.split_once('@') {
        Some((n, r)) => (n, Some(r)),
        None => (text, None),
    };
    if let Some(pole) = world.pole_index(name) {
        let length = world.poles[pole].length;
        let (t0, t1) = match range {
            None => (0.0, length),
            Some(r) => {
                let parsed = r.split_once("..").and_then(|(a, b)| {
                    Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?))
                });
                match parsed {
                    Some((a, b)) if a.is_finite() && b.is_finite() => (a, b),
                    _ => bail!(
                        "--goal {text}: the range must read T0..T1 in metres, e.g. {name}@0.2..0.8"
                    ),
                }
            }
        };
        return Ok(Goal::Member { pole, t0, t1 });
    }
    if range.is_some() {
        bail!("--goal {text}: the world has no member \"{name}\"");
    }
    match world.foothold_index(name) {
        Some(i) => Ok(Goal::Foothold(i)),
        None => bail!(
            "--goal {text}: the world has no member and no foothold \"{name}\" ({} members, {} footholds)",
            world.poles.len(),
            world.footholds.len()
        ),
    }
}

/// The start footholds `FA,FB`.
fn parse_start(world: &World, text: &str) -> Result<[usize; 2]> {
    let Some((a, b)) = text.split_once(',') else {
        bail!("--start {text}: give the footholds held by g1 and g2 as FA,FB");
    };
    let find = |id: &str| {
        world.foothold_index(id.trim()).ok_or_else(|| {
            let ids: Vec<_> = world
                .footholds
                .iter()
                .take(12)
                .map(|f| f.id.as_str())
                .collect();
            anyhow::anyhow!(
                "--start {text}: the world has no foothold \"{}\" (footholds: {})",
                id.trim(),
                ids.join(", ")
            )
        })
    };
    Ok([find(a)?, find(b)?])
}

fn grip_options(args: &RouteArgs, margin: f64) -> Result<GripOptions> {
    if !(args.grasp_spacing.is_finite() && args.grasp_spacing >= 0.001) {
        bail!("--grasp-spacing must be at least 0.001 m");
    }
    if !(args.gamma_step.is_finite() && (0.1..=360.0).contains(&args.gamma_step)) {
        bail!("--gamma-step must be between 0.1 and 360 degrees");
    }
    Ok(GripOptions {
        spacing: args.grasp_spacing,
        gamma_step_deg: args.gamma_step,
        margin,
    })
}

pub fn run(args: &RouteArgs) -> Result<ExitCode> {
    let (world, robot) = load(&Some(args.world.clone()))?;
    let opts = args.planner.options()?;
    let problem = Problem {
        world: &world,
        robot: &robot,
        start: parse_start(&world, &args.start)?,
        first_base: args.base.map(|b| match b {
            GripperArg::G1 => Gripper::G1,
            GripperArg::G2 => Gripper::G2,
        }),
        goal: parse_goal(&world, &args.goal)?,
        max_moves: args.max_moves,
        max_states: args.max_states,
        opts,
        grips: grip_options(args, opts.margin)?,
        seed: args.planner.seed,
    };
    let mut progress = Progress::new();
    let found = route::find(&problem, &mut progress);
    progress.0.finish_and_clear();
    let (route, search_world) = match found {
        Ok(r) => r,
        Err(RouteError::Input(e)) => bail!("{}: {e}", world.path),
        Err(RouteError::NoRoute(e)) => {
            if args.json {
                print_json(&json!({"ok": false, "error": e.to_string()}));
            }
            eprintln!("no route: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    let rw = search_world;
    let spec = args.out_world.as_ref().map_or_else(
        || format!("{} (route)", world.path),
        |p| p.display().to_string(),
    );
    let base_dir = Path::new(&world.path).parent().unwrap_or(Path::new("."));
    let routed = World::from_str(&rw.text, &spec, base_dir).map_err(anyhow::Error::new)?;
    let plans: Vec<StepPlan> = route
        .moves
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let mut p = m.plan.clone();
            p.step.id = format!("{}/{}", rw.climb, k + 1);
            p
        })
        .collect();
    let file = plan_file(
        &routed,
        &robot,
        args.planner.seed,
        Some(rw.climb.clone()),
        &plans,
    );
    if let Some(path) = &args.out_world {
        write_atomic(path, rw.text.as_bytes())?;
    }
    if let Some(path) = &args.out {
        write_atomic(path, serde_json::to_string_pretty(&file)?.as_bytes())?;
    }
    let mut doc = route_json(&routed, &rw, &route, args);
    if !args.json {
        print_route(&routed, &rw, &route, args);
    }
    let mut code = ExitCode::SUCCESS;
    if args.verify {
        let robot = load_robot(&routed)?;
        let source = PlanSource::File {
            plan: file,
            step: None,
            import: None,
        };
        let input = CaseInput {
            world: &routed,
            robot: &robot,
            opts: &opts,
            source: &source,
            record_trees: false,
        };
        let out = Output {
            record: args.record.as_deref(),
            html: None,
            json: args.json,
        };
        let single = run_single(&input, &out, None)?;
        code = single.code();
        doc["verify"] = single.doc;
    }
    if args.json {
        print_json(&doc);
    }
    Ok(code)
}

fn route_json(
    world: &World,
    rw: &route::output::RouteWorld,
    route: &Route,
    args: &RouteArgs,
) -> Value {
    let moves: Vec<Value> = route
        .moves
        .iter()
        .zip(&rw.steps)
        .map(|(m, s)| {
            json!({"base_gripper": m.base.name(), "base": s[0], "from": s[1], "to": s[2],
            "gait": gait(world, s), "swing_m": m.swing_m, "duration_s": m.plan.step.samples.last().map_or(0.0, |x| x.t),
            "planning_time_s": m.plan.step.stats.planning_time_s})
        })
        .collect();
    json!({"ok": true, "world": args.world, "climb": rw.climb, "moves": moves,
        "swing_m": route.swing_m(), "added_footholds": rw.added, "stats": route.stats,
        "out": args.out.as_ref().map(|p| p.display().to_string()),
        "out_world": args.out_world.as_ref().map(|p| p.display().to_string())})
}

fn gait(world: &World, s: &[String; 3]) -> &'static str {
    let f = |id: &str| {
        world
            .foothold_index(id)
            .map(|i| world.footholds[i].frame)
            .unwrap_or_default()
    };
    trussclimb::plan::gait::classify(&f(&s[0]), &f(&s[1]), &f(&s[2])).name()
}

fn print_route(world: &World, rw: &route::output::RouteWorld, route: &Route, args: &RouteArgs) {
    println!(
        "route {}: {} moves from {} to {}, swing {:.3} m",
        args.world,
        route.moves.len(),
        args.start,
        args.goal,
        route.swing_m()
    );
    for (k, (m, s)) in route.moves.iter().zip(&rw.steps).enumerate() {
        println!(
            "  {:>2}. {} holds {}, {} swings {} -> {} ({}, swing {:.3} m, {:.2} s)",
            k + 1,
            m.base.name(),
            s[0],
            m.base.other().name(),
            s[1],
            s[2],
            gait(world, s),
            m.swing_m,
            m.plan.step.samples.last().map_or(0.0, |x| x.t)
        );
    }
    println!("search: {}", stats_text(&route.stats));
    for (what, path) in [("plan", &args.out), ("world", &args.out_world)] {
        if let Some(p) = path {
            println!("wrote the {what} {}", p.display());
        }
    }
}

fn stats_text(s: &RouteStats) -> String {
    format!(
        "{} passes, {} states expanded, {} grasps in reach listed, {} IK and collision tests, \
         {} moves planned ({} failed), {:.2} s",
        s.passes,
        s.states_expanded,
        s.reach_tests,
        s.cheap_evaluations,
        s.full_evaluations,
        s.full_failed,
        s.planning_time_s
    )
}

/// A spinner on stderr with the search's figures (drawn only on a terminal).
struct Progress(ProgressBar);

impl Progress {
    fn new() -> Progress {
        let bar = ProgressBar::new_spinner();
        bar.set_style(
            ProgressStyle::with_template("{spinner} routing: {msg} [{elapsed}]")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.enable_steady_tick(Duration::from_millis(100));
        Progress(bar)
    }
}

impl route::Observer for Progress {
    fn progress(&mut self, s: &RouteStats, best: Option<usize>) {
        self.0.set_message(format!(
            "pass {}, {} states expanded, {} moves planned ({} failed), best route so far {} moves",
            s.passes,
            s.states_expanded,
            s.full_evaluations,
            s.full_failed,
            best.map_or("-".into(), |b| b.to_string())
        ));
    }
}
