//! `trussclimb bench`: the paper's Table 1 (planning time, iterations, tree nodes, swing
//! gripper path length) for each robot and planning space, as median / mean / 95th
//! percentile with success rate, state checks per second and the time split, beside the
//! paper's row; and, on the same steps and seeds, the peer baseline `rrt::dual_rrt_connect`
//! (openrr) in joint space with our collision checker.
//!
//! Run k plans step k mod (number of steps) with the RNG `step_rng(k + 1, step)`; the planners
//! take turns run by run.
//!
//! Baseline choices: start and goal are the collision-free IK solutions of the initial and
//! target footholds nearest each other (max-norm), i.e. the whole step without our retreat
//! and approach; a state is valid when within the joint limits and `Checker::in_collision`
//! is false. `rrt` checks only the states it adds, `extend_length` apart in the Euclidean
//! joint norm, so extend_length = sweep / ‖R‖₂ (R the joint sweep radii): by Cauchy–Schwarz
//! Σ|Δq_j|R_j ≤ ‖Δq‖₂‖R‖₂ ≤ sweep, the same ≤ 10 mm of motion of any robot point between
//! checks as our motion validator. Its limits: our time limit (after it every check fails,
//! so the remaining iterations are cheap) and `RRT_MAX_TRY` iterations, set high enough
//! that the time limit binds, not the iteration count. Its path is not smoothed; its time
//! covers the IK of the footholds and the search.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use rand::Rng;
use serde_json::{Value, json};

use super::plan::requests;
use super::{BenchSpace, Select, print_json};
use trussclimb::collision::Checker;
use trussclimb::plan::climb::step_rng;
use trussclimb::plan::{PlanError, PlanOptions, SpaceKind, StepRequest, plan_step};
use trussclimb::robot::{Robot, RobotKind, joint_distance_inf};
use trussclimb::world::World;

/// The paper's Table 1 row (50 runs in one truss).
struct PaperRow {
    time_s: f64,
    iterations: f64,
    tree_nodes: f64,
    path_length_m: f64,
}

fn paper_row(kind: RobotKind) -> PaperRow {
    match kind {
        RobotKind::Climbot5D => PaperRow {
            time_s: 4.46,
            iterations: 130.0,
            tree_nodes: 104.0,
            path_length_m: 2.93,
        },
        RobotKind::Climbot6D => PaperRow {
            time_s: 0.593,
            iterations: 32.0,
            tree_nodes: 38.0,
            path_length_m: 1.21,
        },
    }
}

/// Iteration cap of the baseline (RRT-Connect iterations: one extend, then a connect).
const RRT_MAX_TRY: usize = 400_000;

/// One run of a planner.
#[derive(Default, Clone, Copy)]
struct Run {
    ok: bool,
    time_s: f64,
    iterations: f64,
    tree_nodes: f64,
    path_length_m: f64,
    raw_length_m: f64,
    state_checks: f64,
    sampling_s: f64,
    nearest_s: f64,
    ik_s: f64,
    collision_s: f64,
    smoothing_s: f64,
}

/// Median, mean and 95th percentile (nearest rank) of the successful runs.
fn summary(runs: &[Run], f: impl Fn(&Run) -> f64) -> Value {
    let mut v: Vec<f64> = runs.iter().filter(|r| r.ok).map(f).collect();
    if v.is_empty() {
        return json!({"median": null, "mean": null, "p95": null});
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    let p95 = v[((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1];
    json!({"median": median, "mean": v.iter().sum::<f64>() / n as f64, "p95": p95})
}

fn median(runs: &[Run], f: impl Fn(&Run) -> f64) -> Option<f64> {
    summary(runs, f)["median"].as_f64()
}

fn success_rate(runs: &[Run]) -> f64 {
    runs.iter().filter(|r| r.ok).count() as f64 / runs.len().max(1) as f64
}

/// Total state checks over total time of the successful runs.
fn checks_per_s(runs: &[Run]) -> Option<f64> {
    let ok = runs.iter().filter(|r| r.ok);
    let (c, t) = ok.fold((0.0, 0.0), |(c, t), r| (c + r.state_checks, t + r.time_s));
    (t > 0.0).then(|| c / t)
}

fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b != 0.0 => Some(a / b),
        _ => None,
    }
}

fn mean_of(runs: &[Run], f: impl Fn(&Run) -> f64) -> Option<f64> {
    summary(runs, f)["mean"].as_f64()
}

fn ours(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    opts: &PlanOptions,
    seed: u64,
    k: usize,
) -> Run {
    let t0 = Instant::now();
    match plan_step(robot, world, req, opts, &mut step_rng(seed, k)) {
        Ok(p) => Run {
            ok: true,
            time_s: p.step.stats.planning_time_s,
            iterations: p.step.stats.iterations as f64,
            tree_nodes: p.step.stats.tree_nodes as f64,
            path_length_m: p.step.stats.path_length_m,
            raw_length_m: p.raw_length_m,
            state_checks: p.step.stats.state_checks as f64,
            sampling_s: p.rrt.sampling_time_s,
            nearest_s: p.rrt.nearest_time_s,
            ik_s: p.motion.ik_time.as_secs_f64(),
            collision_s: p.motion.collision_time.as_secs_f64(),
            smoothing_s: p.smoothing_time_s,
        },
        Err(e) => {
            let (iterations, nodes) = match e {
                PlanError::NoPath {
                    iterations, nodes, ..
                } => (iterations, nodes),
                _ => (0, 0),
            };
            Run {
                ok: false,
                time_s: t0.elapsed().as_secs_f64(),
                iterations: iterations as f64,
                tree_nodes: nodes as f64,
                ..Run::default()
            }
        }
    }
}

/// The baseline's start and goal: free foothold IK solutions nearest each other.
fn baseline_ends(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    checker: &mut Checker,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let inv = world.footholds[req.base_foothold].frame.inverse();
    let mut free = |fh: usize| -> Vec<Vec<f64>> {
        robot
            .ik_all(req.base, &(inv * world.footholds[fh].frame))
            .into_iter()
            .filter(|q| !checker.in_collision(robot, q))
            .collect()
    };
    let (starts, goals) = (free(req.from), free(req.to));
    let mut best: Option<(f64, &Vec<f64>, &Vec<f64>)> = None;
    for s in &starts {
        for g in &goals {
            let d = joint_distance_inf(s, g);
            if best.is_none_or(|(bd, _, _)| d < bd) {
                best = Some((d, s, g));
            }
        }
    }
    best.map(|(_, s, g)| (s.clone(), g.clone()))
}

/// `rrt::dual_rrt_connect` on one step with our checker (module doc).
fn theirs(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    opts: &PlanOptions,
    extend_length: f64,
    seed: u64,
    k: usize,
) -> Run {
    let t0 = Instant::now();
    let mut checker = Checker::new(robot, world, req.base, req.base_foothold, opts.margin);
    let Some((start, goal)) = baseline_ends(robot, world, req, &mut checker) else {
        return Run::default();
    };
    let deadline = opts.rrt.time_limit;
    let mut checks = 0u64;
    let is_free = |q: &[f64]| {
        checks += 1;
        t0.elapsed() < deadline && robot.within_limits(q) && !checker.in_collision(robot, q)
    };
    let rng = std::cell::RefCell::new(step_rng(seed, k));
    let sample = || {
        let mut rng = rng.borrow_mut();
        robot
            .joints
            .iter()
            .map(|j| rng.gen_range(j.lower..=j.upper))
            .collect::<Vec<f64>>()
    };
    let result = rrt::dual_rrt_connect(&start, &goal, is_free, sample, extend_length, RRT_MAX_TRY);
    let time_s = t0.elapsed().as_secs_f64();
    match result {
        Ok(path) => {
            let tip: Vec<_> = path
                .iter()
                .map(|q| robot.swing_pose(req.base, q).translation.vector)
                .collect();
            let len: f64 = tip.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            Run {
                ok: true,
                time_s,
                path_length_m: len,
                raw_length_m: len,
                state_checks: checks as f64,
                ..Run::default()
            }
        }
        _ => Run {
            time_s,
            ..Run::default()
        },
    }
}

fn planner_json(name: &str, runs: &[Run], paper: &PaperRow) -> Value {
    let m = |f: fn(&Run) -> f64| median(runs, f);
    json!({
        "planner": name,
        "runs": runs.len(),
        "successes": runs.iter().filter(|r| r.ok).count(),
        "success_rate": success_rate(runs),
        "planning_time_s": summary(runs, |r| r.time_s),
        "iterations": summary(runs, |r| r.iterations),
        "tree_nodes": summary(runs, |r| r.tree_nodes),
        "path_length_m": summary(runs, |r| r.path_length_m),
        "raw_path_length_m": summary(runs, |r| r.raw_length_m),
        "state_checks": summary(runs, |r| r.state_checks),
        "state_checks_per_s": checks_per_s(runs),
        "time_split_mean_s": {
            "sampling": mean_of(runs, |r| r.sampling_s),
            "nearest": mean_of(runs, |r| r.nearest_s),
            "ik": mean_of(runs, |r| r.ik_s),
            "collision": mean_of(runs, |r| r.collision_s),
            "smoothing": mean_of(runs, |r| r.smoothing_s),
        },
        "paper": {
            "planning_time_s": paper.time_s,
            "iterations": paper.iterations,
            "tree_nodes": paper.tree_nodes,
            "path_length_m": paper.path_length_m,
        },
        "median_over_paper": {
            "planning_time": ratio(m(|r| r.time_s), Some(paper.time_s)),
            "iterations": ratio(m(|r| r.iterations), Some(paper.iterations)),
            "tree_nodes": ratio(m(|r| r.tree_nodes), Some(paper.tree_nodes)),
            "path_length": ratio(m(|r| r.path_length_m), Some(paper.path_length_m)),
        },
    })
}

fn baseline_json(runs: &[Run], extend_length: f64, ours: &[(&str, &[Run])]) -> Value {
    let mut cmp = serde_json::Map::new();
    for (name, o) in ours {
        cmp.insert(
            (*name).into(),
            json!({
                "planning_time": ratio(median(o, |r| r.time_s), median(runs, |r| r.time_s)),
                "success_rate": ratio(Some(success_rate(o)), Some(success_rate(runs))),
                "path_length": ratio(
                    median(o, |r| r.path_length_m),
                    median(runs, |r| r.path_length_m)
                ),
            }),
        );
    }
    json!({
        "planner": "rrt::dual_rrt_connect",
        "crate": "rrt 0.7",
        "space": "joint",
        "extend_length_rad": extend_length,
        "max_try": RRT_MAX_TRY,
        "runs": runs.len(),
        "successes": runs.iter().filter(|r| r.ok).count(),
        "success_rate": success_rate(runs),
        "planning_time_s": summary(runs, |r| r.time_s),
        "path_length_m": summary(runs, |r| r.path_length_m),
        "state_checks": summary(runs, |r| r.state_checks),
        "state_checks_per_s": checks_per_s(runs),
        "ours_over_theirs_median": Value::Object(cmp),
    })
}

fn fmt(v: Option<f64>, scale: f64, prec: usize) -> String {
    v.map(|x| format!("{:.*}", prec, x * scale))
        .unwrap_or_else(|| "-".into())
}

fn print_world(w: &Value) {
    println!(
        "\n{} ({}), steps {}, {} runs per planner",
        w["world"].as_str().unwrap_or(""),
        w["robot"].as_str().unwrap_or(""),
        w["steps"],
        w["runs"]
    );
    println!(
        "  {:<22} {:>5}  {:>26}  {:>16}  {:>16}  {:>19}  {:>9}",
        "planner",
        "ok %",
        "time ms med/mean/p95",
        "iter med/p95",
        "nodes med/p95",
        "path m med/p95",
        "checks/s"
    );
    let empty = Vec::new();
    let planners = w["planners"].as_array().unwrap_or(&empty);
    if let Some(p) = planners.first() {
        print_paper_row(&p["paper"]);
    }
    for p in planners {
        print_planner(p);
    }
    if let Some(b) = w.get("baseline").filter(|b| !b.is_null()) {
        print_baseline(b);
    }
}

/// One planner's statistics as a table row.
fn print_row(name: &str, p: &Value) {
    let g = |k: &str, s: &str| p[k][s].as_f64();
    println!(
        "  {:<22} {:>5.0}  {:>8} {:>8} {:>8}  {:>7} {:>8}  {:>7} {:>8}  {:>9} {:>9}  {:>9}",
        name,
        p["success_rate"].as_f64().unwrap_or(0.0) * 100.0,
        fmt(g("planning_time_s", "median"), 1e3, 1),
        fmt(g("planning_time_s", "mean"), 1e3, 1),
        fmt(g("planning_time_s", "p95"), 1e3, 1),
        fmt(g("iterations", "median"), 1.0, 0),
        fmt(g("iterations", "p95"), 1.0, 0),
        fmt(g("tree_nodes", "median"), 1.0, 0),
        fmt(g("tree_nodes", "p95"), 1.0, 0),
        fmt(g("path_length_m", "median"), 1.0, 3),
        fmt(g("path_length_m", "p95"), 1.0, 3),
        fmt(p["state_checks_per_s"].as_f64(), 1e-3, 0) + "k",
    );
}

/// The paper's Table 1 row in the table's columns.
fn print_paper_row(pp: &Value) {
    println!(
        "  {:<22} {:>5}  {:>8} {:>8} {:>8}  {:>7} {:>8}  {:>7} {:>8}  {:>9} {:>9}",
        "paper Table 1",
        "",
        fmt(pp["planning_time_s"].as_f64(), 1e3, 1),
        "",
        "",
        fmt(pp["iterations"].as_f64(), 1.0, 0),
        "",
        fmt(pp["tree_nodes"].as_f64(), 1.0, 0),
        "",
        fmt(pp["path_length_m"].as_f64(), 1.0, 3),
        "",
    );
}

/// Our planner's row, its medians over the paper's and where its time goes.
fn print_planner(p: &Value) {
    let name = format!("ours, {} space", p["planner"].as_str().unwrap_or(""));
    print_row(&name, p);
    let r = &p["median_over_paper"];
    println!(
        "  {:<22} {:>5}  {:>8}{:>18}  {:>7}{:>9}  {:>7}{:>9}  {:>9}",
        "  median / paper",
        "",
        fmt(r["planning_time"].as_f64(), 1.0, 3),
        "",
        fmt(r["iterations"].as_f64(), 1.0, 2),
        "",
        fmt(r["tree_nodes"].as_f64(), 1.0, 2),
        "",
        fmt(r["path_length"].as_f64(), 1.0, 2),
    );
    let t = &p["time_split_mean_s"];
    let ms = |k: &str| fmt(t[k].as_f64(), 1e3, 2);
    println!(
        "  {:<22} sampling {} ms, nearest {} ms, IK {} ms, collision {} ms, smoothing {} ms (means)",
        "  time split",
        ms("sampling"),
        ms("nearest"),
        ms("ik"),
        ms("collision"),
        ms("smoothing")
    );
}

/// The peer baseline's row and our medians over its.
fn print_baseline(b: &Value) {
    print_row("rrt::dual_rrt_connect", b);
    let Some(m) = b["ours_over_theirs_median"].as_object() else {
        return;
    };
    for (name, r) in m {
        println!(
            "  {:<22} time {}, success {}, path {}",
            format!("  ours {name} / rrt"),
            fmt(r["planning_time"].as_f64(), 1.0, 3),
            fmt(r["success_rate"].as_f64(), 1.0, 2),
            fmt(r["path_length"].as_f64(), 1.0, 2),
        );
    }
}

fn bench_world(spec: &str, runs: usize, space: BenchSpace, bar: &ProgressBar) -> Result<Value> {
    let (world, robot) = super::load(&Some(spec.to_string()))?;
    let reqs = requests(
        &world,
        &Select {
            step: None,
            climb: None,
        },
    )?
    .reqs;
    let spaces: Vec<SpaceKind> = match space {
        BenchSpace::Task => vec![SpaceKind::Task],
        BenchSpace::Joint => vec![SpaceKind::Joint],
        BenchSpace::All => vec![SpaceKind::Task, SpaceKind::Joint],
    };
    let base_opts = PlanOptions {
        timed: true,
        ..PlanOptions::default()
    };
    // Baseline edge resolution (module doc): sweep / ‖R‖₂.
    let r2: f64 = reqs
        .iter()
        .map(|q| {
            robot.joint_sweep_radii(q.base)[..robot.dof()]
                .iter()
                .map(|r| r * r)
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    if r2 <= 0.0 {
        bail!("{spec}: the robot's joint sweep radii are all zero");
    }
    let extend_length = base_opts.motion.sweep / r2.sqrt();
    let mut results: Vec<(&str, Vec<Run>)> = spaces
        .iter()
        .map(|kind| match kind {
            SpaceKind::Task => ("task", Vec::new()),
            SpaceKind::Joint => ("joint", Vec::new()),
        })
        .collect();
    let mut theirs_runs: Vec<Run> = Vec::new();
    // Run k of every planner in turn, so that a slow spell of a shared machine falls on all
    // of them alike and the ratios between them stay side by side.
    for k in 0..runs {
        let i = k % reqs.len();
        let seed = k as u64 + 1;
        bar.set_message(format!("{spec} run {}/{runs}", k + 1));
        for (kind, (_, r)) in spaces.iter().zip(results.iter_mut()) {
            let opts = PlanOptions {
                space: *kind,
                ..base_opts
            };
            r.push(ours(&robot, &world, &reqs[i], &opts, seed, i));
            bar.inc(1);
        }
        theirs_runs.push(theirs(
            &robot,
            &world,
            &reqs[i],
            &base_opts,
            extend_length,
            seed,
            i,
        ));
        bar.inc(1);
    }
    let paper = paper_row(robot.kind);
    let ours_refs: Vec<(&str, &[Run])> = results.iter().map(|(n, r)| (*n, r.as_slice())).collect();
    Ok(json!({
        "world": world.path,
        "robot": robot.name,
        "steps": reqs.iter().map(|r| r.id.clone()).collect::<Vec<_>>(),
        "runs": runs,
        "planners": results.iter().map(|(n, r)| planner_json(n, r, &paper)).collect::<Vec<_>>(),
        "baseline": baseline_json(&theirs_runs, extend_length, &ours_refs),
    }))
}

pub fn run(
    world: &Option<String>,
    runs: usize,
    space: BenchSpace,
    json_out: bool,
) -> Result<ExitCode> {
    if runs == 0 {
        bail!("--runs must be at least 1");
    }
    let specs: Vec<String> = match world {
        Some(w) => vec![w.clone()],
        None => vec!["paper-5d".into(), "paper-6d".into()],
    };
    let per_world = runs * (if space == BenchSpace::All { 3 } else { 2 });
    let bar = ProgressBar::new((per_world * specs.len()) as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} runs {msg} [{elapsed_precise}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.enable_steady_tick(Duration::from_millis(200));
    let t0 = Instant::now();
    let worlds = specs
        .iter()
        .map(|s| bench_world(s, runs, space, &bar))
        .collect::<Result<Vec<_>>>();
    bar.finish_and_clear();
    let worlds = worlds?;
    let doc = json!({
        "format": "trussclimb.bench/1",
        "runs_per_planner": runs,
        "seeds": format!("run k uses seed k+1 (k = 0..{}), step k mod steps", runs - 1),
        "nproc": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "release_build": !cfg!(debug_assertions),
        "wall_time_s": t0.elapsed().as_secs_f64(),
        "worlds": worlds,
    });
    if json_out {
        print_json(&doc);
    } else {
        println!(
            "trussclimb bench: {runs} runs per planner, times are per step (planning + smoothing + timing); \
             paths are the swing gripper's executed path (rrt: its raw path)"
        );
        for w in &worlds {
            print_world(w);
        }
        println!("\nwall time {:.1} s", t0.elapsed().as_secs_f64());
    }
    Ok(ExitCode::SUCCESS)
}
