//! `trussclimb verify`: one *case* (a world's steps, one step or a climb, with a seed; or a
//! plan file) in stages: resolve the inputs, obtain the plan (plan it or read it), check
//! everything that is bad input, then execute (record and simulate) and summarise. A plan
//! the checks refuse exits 2 before a recording is created. Several worlds, `--seeds` or any
//! other suite option run many cases in parallel instead ([`super::suite`]).

use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::{Value, json};

use super::plan::{Selection, plan_all, plan_file, requests};
use super::recording::{Recording, Trees};
use super::suite::{self, SuiteArgs};
use super::trajectory::{ImportArgs, describe, import, rate_violation_line};
use super::{PlannerArgs, Select, load, number, print_json};
use trussclimb::collision::{Checker, CoherentChecker, DEFAULT_HEADROOM};
use trussclimb::plan::{PlanError, PlanOptions, StepPlan};
use trussclimb::planfile::{PlanFile, PlanStep, Pose};
use trussclimb::robot::Robot;
use trussclimb::sim::climb::{
    ClimbEvent, ClimbLeg, PlannerVerdict, SWITCH_HOLD_S, SwitchReport, check_legs, verify_climb,
};
use trussclimb::sim::verify::{StepFrame, VerifyReport, check_start, verify_step};
use trussclimb::sim::{SimConfig, contacts::Other};
use trussclimb::trajectory::Import;
use trussclimb::world::{Gripper, World};

#[derive(Args, Debug, Clone)]
pub struct VerifyArgs {
    /// World TOML files, built-in worlds (paper-5d, paper-6d, climb-5d, climb-6d),
    /// directories of world files or glob patterns [default: paper-5d]. More than one world,
    /// a directory, a pattern or any suite option runs a suite of cases.
    #[arg(value_name = "WORLD")]
    pub worlds: Vec<String>,
    /// Verify this plan file instead of planning (the world defaults to the plan's `world`).
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,
    #[command(flatten)]
    pub import: ImportArgs,
    #[command(flatten)]
    pub select: Select,
    #[command(flatten)]
    pub planner: PlannerArgs,
    /// Record the run to this MCAP file (default: <world name>.mcap, or <climb>.mcap).
    #[arg(long, value_name = "FILE.mcap")]
    pub record: Option<PathBuf>,
    /// Also record the two Bi-RRT trees of every planned step on /plan/path.
    #[arg(long)]
    pub record_trees: bool,
    /// Also write the run's report page here, from its recording (docs/report.md).
    #[arg(long, value_name = "OUT.html")]
    pub html: Option<PathBuf>,
    /// Print one JSON document on stdout instead of the human report.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub suite: SuiteArgs,
}

/// Where a case's plan comes from.
pub enum PlanSource {
    /// Planned here: the selection's requests with this seed.
    Planned { sel: Selection, seed: u64 },
    /// Read from a file (`--plan`): all its steps, or the one named; `import` says how a
    /// trajectory in another tool's format became the plan.
    File {
        plan: PlanFile,
        step: Option<String>,
        import: Option<Import>,
    },
}

/// A case's resolved inputs: the world and robot loaded, the options checked.
pub struct CaseInput<'a> {
    pub world: &'a World,
    pub robot: &'a Robot,
    pub opts: &'a PlanOptions,
    pub source: &'a PlanSource,
    pub record_trees: bool,
}

/// The plan of a case and, with `--record-trees`, the Bi-RRT trees of its planned steps.
pub struct Obtained {
    pub plan: PlanFile,
    pub trees: HashMap<String, Trees>,
}

/// One step as it will run: its base gripper and footholds, found by their frames.
pub struct StepRun<'p> {
    pub step: &'p PlanStep,
    pub base: Gripper,
    pub base_foothold: usize,
    pub target_foothold: usize,
    pub gait: &'static str,
}

/// A plan checked against the world and robot: what will run.
pub struct Checked<'p> {
    pub plan: &'p PlanFile,
    pub steps: Vec<StepRun<'p>>,
    /// The whole climb as one physics run with base switches (else each step afresh).
    pub whole_climb: bool,
}

/// What a case's execution produced.
pub struct Executed {
    pub reports: Vec<VerifyReport>,
    /// The base switches of a whole climb.
    pub switches: Option<Vec<SwitchReport>>,
    pub interrupted: bool,
}

/// What watches a case run: the human report of each step and switch as it ends, and the
/// physics steps for a progress bar.
pub trait Monitor {
    fn step_start(&mut self, _step: &str) {}
    fn physics_step(&mut self) {}
    /// A step's or a switch's report, as the human report prints it (lines with newlines).
    fn report(&mut self, text: &str);
}

/// The foothold whose frame is `pose` (within 1e-6 m and 1e-6 rad).
fn foothold_at(world: &World, pose: &Pose, what: &str, step: &str) -> Result<usize> {
    let iso = pose
        .to_isometry()
        .with_context(|| format!("plan step \"{step}\": {what} is not a finite pose"))?;
    world
        .footholds
        .iter()
        .position(|f| {
            (f.frame.translation.vector - iso.translation.vector).norm() < 1e-6
                && f.frame.rotation.angle_to(&iso.rotation) < 1e-6
        })
        .with_context(|| {
            format!(
                "plan step \"{step}\": {what} is not the frame of any foothold of {}",
                world.path
            )
        })
}

/// Reads and validates a plan file against the robot (bad input: exit 2).
pub fn read_plan(path: &Path, robot: &Robot) -> Result<PlanFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read plan {}", path.display()))?;
    PlanFile::from_json(&text, robot).with_context(|| path.display().to_string())
}

/// The `world` a plan file names, if it has one (its format and the rest are checked by
/// [`read_plan`] once the world is loaded).
fn plan_world(path: &Path) -> Option<String> {
    #[derive(serde::Deserialize)]
    struct WorldField {
        world: Option<String>,
    }
    let text = std::fs::read_to_string(path).ok()?;
    serde_json::from_str::<WorldField>(&text).ok()?.world
}

/// The world to verify in: the one named, else a plan file's own `world`, else the default.
/// A plan made in another world than the one named is verified there with a warning (its
/// footholds must still be that world's, which [`check`] enforces).
pub fn world_spec(named: Option<&str>, plan: Option<&Path>) -> Option<String> {
    let planned_in = plan.and_then(plan_world);
    match (named, planned_in) {
        (None, p) => p,
        (Some(w), Some(p)) if !same_world(w, &p) => {
            eprintln!(
                "warning: the plan {} was made in world \"{p}\"; verifying it in \"{w}\"",
                plan.map(|p| p.display().to_string()).unwrap_or_default()
            );
            Some(w.to_string())
        }
        (Some(w), _) => Some(w.to_string()),
    }
}

/// Two world specs name the same world: equal as written, or loading to the same TOML.
fn same_world(a: &str, b: &str) -> bool {
    a == b
        || match (World::load(a), World::load(b)) {
            (Ok(x), Ok(y)) => x.text == y.text,
            _ => false,
        }
}

/// The plan source of a case: `--plan` read and validated, or the selection to plan.
pub fn plan_source(
    plan: Option<&Path>,
    import_args: &ImportArgs,
    select: &Select,
    world: &World,
    robot: &Robot,
    seed: u64,
) -> Result<PlanSource> {
    let step = select.step.clone();
    Ok(match plan {
        Some(p) => match import(p, world, robot, select, import_args)? {
            Some((plan, note)) => PlanSource::File {
                plan,
                step,
                import: Some(note),
            },
            None => PlanSource::File {
                plan: read_plan(p, robot)?,
                step,
                import: None,
            },
        },
        None => PlanSource::Planned {
            sel: requests(world, select)?,
            seed,
        },
    })
}

/// The case's plan: planned by `plan_steps` (the selection's requests and seed), or the file's.
pub fn obtain(
    input: &CaseInput,
    plan_steps: impl FnOnce(&Selection, u64) -> Result<Vec<StepPlan>, PlanError>,
) -> Result<Obtained, PlanError> {
    let (world, robot) = (input.world, input.robot);
    match input.source {
        PlanSource::File { plan, .. } => Ok(Obtained {
            plan: plan.clone(),
            trees: HashMap::new(),
        }),
        PlanSource::Planned { sel, seed } => {
            let plans = plan_steps(sel, *seed)?;
            let trees = if input.record_trees {
                plans
                    .iter()
                    .map(|p| (p.step.id.clone(), p.tree_edges_world.clone()))
                    .collect()
            } else {
                HashMap::new()
            };
            Ok(Obtained {
                plan: plan_file(world, robot, *seed, sel.climb.clone(), &plans),
                trees,
            })
        }
    }
}

fn base_of(step: &PlanStep) -> Result<Gripper> {
    match step.base_link.as_str() {
        "g1_grasp" => Ok(Gripper::G1),
        "g2_grasp" => Ok(Gripper::G2),
        other => bail!(
            "plan step \"{}\": base_link \"{other}\" is not g1_grasp or g2_grasp",
            step.id
        ),
    }
}

/// One step checked: its base gripper, its base and to poses footholds of the world, and its
/// first sample holding `from_pose` (the simulation starts there as it is). `from_pose` need
/// not be a foothold; the step's gait is then "unknown".
fn check_step<'p>(
    world: &World,
    robot: &Robot,
    step: &'p PlanStep,
    cfg: &SimConfig,
) -> Result<StepRun<'p>> {
    let base = base_of(step)?;
    let base_foothold = foothold_at(world, &step.base_pose, "base_pose", &step.id)?;
    let target_foothold = foothold_at(world, &step.to_pose, "to_pose", &step.id)?;
    let base_frame = world.footholds[base_foothold].frame;
    check_start(robot, base, &base_frame, step, cfg)?;
    let gait = match foothold_at(world, &step.from_pose, "from_pose", &step.id) {
        Ok(from) => super::plan::gait(
            world,
            &trussclimb::plan::StepRequest {
                id: step.id.clone(),
                base: Gripper::G1,
                base_foothold,
                from,
                to: target_foothold,
                start_q: None,
                avoid_goal_q: Vec::new(),
            },
        ),
        Err(_) => "unknown",
    };
    Ok(StepRun {
        step,
        base,
        base_foothold,
        target_foothold,
        gait,
    })
}

/// Everything about the plan that is bad input, checked before anything runs: the selected
/// step exists, every step passes [`check_step`], and a whole climb's legs chain
/// ([`ClimbLeg::from_plan`], [`check_legs`]: each base is the gripper that arrived, on its
/// foothold, each leg starting where the one before ended).
pub fn check<'p>(input: &CaseInput, plan: &'p PlanFile, cfg: &SimConfig) -> Result<Checked<'p>> {
    let only = match input.source {
        PlanSource::File { step, .. } => step.as_deref(),
        PlanSource::Planned { .. } => None,
    };
    let selected: Vec<&PlanStep> = match only {
        Some(id) => {
            let s: Vec<_> = plan.steps.iter().filter(|s| s.id == id).collect();
            if s.is_empty() {
                bail!("the plan has no step \"{id}\"");
            }
            s
        }
        None => plan.steps.iter().collect(),
    };
    let steps = selected
        .into_iter()
        .map(|s| check_step(input.world, input.robot, s, cfg))
        .collect::<Result<Vec<_>>>()?;
    let whole_climb = plan.climb.is_some() && steps.len() == plan.steps.len();
    if whole_climb {
        let legs = ClimbLeg::from_plan(input.world, plan)?;
        check_legs(input.robot, input.world, &legs, cfg)?;
    }
    Ok(Checked {
        plan,
        steps,
        whole_climb,
    })
}

fn other_name(o: &Other) -> String {
    match o {
        Other::Pole(id) => format!("pole {id}"),
        Other::Link(l) => format!("link {l}"),
    }
}

/// The human report of one step.
pub fn report_text(r: &VerifyReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "step {}: {}",
        r.step,
        if r.pass { "PASS" } else { "FAIL" }
    );
    if r.contacts.is_empty() {
        let _ = writeln!(s, "  contacts: none");
    }
    for c in &r.contacts {
        let _ = writeln!(
            s,
            "  CONTACT {} vs {}: t = {:.3}..{:.3} s, {} steps, depth {:.1} mm",
            c.link,
            other_name(&c.other),
            c.first_time,
            c.last_time,
            c.steps,
            c.max_depth_m * 1e3
        );
    }
    for v in &r.joint_limit_violations {
        let _ = writeln!(
            s,
            "  JOINT LIMIT {}: {} plan samples outside [{:.2}°, {:.2}°], first at t = {:.3} s ({}°)",
            v.joint,
            v.samples,
            v.lower_rad.to_degrees(),
            v.upper_rad.to_degrees(),
            v.first_time,
            number(v.first_q_rad.to_degrees(), 2)
        );
    }
    for v in &r.rate_limit_violations {
        let _ = writeln!(s, "  {}", rate_violation_line(v));
    }
    let t = &r.tracking;
    let _ = writeln!(
        s,
        "  tracking: max joint error {}°, grasp {:.2} mm / {:.3}°; final {:.2} mm / {:.3}° (pass ≤ 2 mm, ≤ 1°)",
        number(t.max_joint_error_rad.to_degrees(), 3),
        t.max_grasp_position_error_m * 1e3,
        t.max_grasp_orientation_error_rad.to_degrees(),
        t.final_position_error_m * 1e3,
        t.final_orientation_error_rad.to_degrees()
    );
    s.push_str(&clearance_text(r));
    let c = &r.cross_check;
    let _ = writeln!(
        s,
        "  cross-check (planner vs rapier, per step): both free {}, both collision {}, UNSAFE {}, conservative {}",
        c.both_free, c.both_collision, c.unsafe_steps, c.conservative
    );
    let _ = writeln!(
        s,
        "  simulated {:.2} s in {} steps, {:.2} s wall: {:.0}x real time",
        r.sim_time_s, r.steps, r.wall_time_s, r.realtime_factor
    );
    s
}

/// The clearance line of a step's report.
fn clearance_text(r: &VerifyReport) -> String {
    let worst_pole = r
        .clearance
        .per_pole
        .iter()
        .min_by(|a, b| a.min_m.total_cmp(&b.min_m));
    // At or above the margin a minimum is a lower bound.
    let mm = |m: f64| {
        if m >= r.clearance.exact_below_m {
            format!("≥ {:.1} mm", r.clearance.exact_below_m * 1e3)
        } else {
            format!("{:.1} mm", m * 1e3)
        }
    };
    format!(
        "  clearance: min {}{}; near misses {} (min gap {})\n",
        mm(r.clearance.min_m),
        worst_pole
            .map(|p| format!(" (closest pole {} at {})", p.name, mm(p.min_m)))
            .unwrap_or_default(),
        r.near_misses.len(),
        r.near_miss_min_gap_m
            .map(|g| format!("{:.1} mm", g * 1e3))
            .unwrap_or("-".into())
    )
}

/// The human report of one base switch.
pub fn switch_text(s: &SwitchReport) -> String {
    format!(
        "switch {} -> {} (base {}): links move {:.3} mm / {:.4}° (worst {}), dropped joint speed {:.3} rad/s; hold {} s: {} contacts, released gripper {:.2} mm off its foothold: {}\n",
        s.from_step,
        s.to_step,
        s.new_base,
        s.max_link_jump_m * 1e3,
        s.max_link_rotation_jump_rad.to_degrees(),
        s.worst_link,
        s.dropped_joint_speed_rad_s,
        s.hold.sim_time_s,
        s.hold.contacts.len(),
        s.hold.tracking.final_position_error_m * 1e3,
        if s.pass { "PASS" } else { "FAIL" }
    )
}

/// The planner's checker as the verdict on every simulated configuration: a full check only
/// where the motion bounds since the last one cannot prove the configuration free.
fn planner_verdict<'a>(
    robot: &'a Robot,
    world: &World,
    base: Gripper,
    base_foothold: usize,
    margin: f64,
) -> PlannerVerdict<'a> {
    let checker = Checker::new(robot, world, base, base_foothold, margin);
    let c = RefCell::new(CoherentChecker::new(checker, DEFAULT_HEADROOM));
    Box::new(move |q: &[f64]| c.borrow_mut().in_collision(robot, q))
}

/// The swinging gripper's planned path in the world, for `/plan/path`.
fn swing_path(world: &World, robot: &Robot, run: &StepRun) -> Vec<nalgebra::Point3<f64>> {
    let base_frame = world.footholds[run.base_foothold].frame;
    run.step
        .samples
        .iter()
        .map(|s| {
            (base_frame * robot.swing_pose(run.base, &s.q))
                .translation
                .vector
                .into()
        })
        .collect()
}

/// Executes the checked plan: a whole climb as one physics run, else each step afresh.
pub fn execute(
    input: &CaseInput,
    checked: &Checked,
    cfg: &SimConfig,
    rec: &mut Recording,
    monitor: &mut dyn Monitor,
    interrupt: &AtomicBool,
) -> Result<Executed> {
    if checked.whole_climb {
        return run_climb(input, checked, cfg, rec, monitor, interrupt);
    }
    let mut reports = Vec::new();
    for (index, run) in checked.steps.iter().enumerate() {
        let report = run_step(input, run, index, cfg, rec, monitor)?;
        let stop = interrupt.load(Ordering::SeqCst) || rec.failed();
        if !stop {
            monitor.report(&report_text(&report));
        }
        reports.push(report);
        if stop {
            break;
        }
    }
    Ok(Executed {
        reports,
        switches: None,
        interrupted: interrupt.load(Ordering::SeqCst),
    })
}

/// One step from its first sample, recorded as step `index` of the recording.
fn run_step(
    input: &CaseInput,
    run: &StepRun,
    index: usize,
    cfg: &SimConfig,
    rec: &mut Recording,
    monitor: &mut dyn Monitor,
) -> Result<VerifyReport> {
    let (world, robot, step) = (input.world, input.robot, run.step);
    let verdict = planner_verdict(robot, world, run.base, run.base_foothold, input.opts.margin);
    let base_frame = world.footholds[run.base_foothold].frame;
    rec.step_start(index, step, run.gait, &swing_path(world, robot, run));
    monitor.step_start(&step.id);
    let mut sim_step = 0u64;
    let report = verify_step(
        robot,
        world,
        step,
        run.base,
        run.base_foothold,
        run.target_foothold,
        &verdict,
        cfg,
        &mut |f| {
            sim_step += 1;
            rec.frame(f, &step.id, sim_step, robot, run.base, &base_frame);
            monitor.physics_step();
        },
    )
    .with_context(|| format!("step \"{}\": cannot simulate", step.id))?;
    rec.step_end(index, step, run.gait, report.pass, report.sim_time_s);
    Ok(report)
}

/// A climb plan as one physics run ([`verify_climb`]): the recording's time and `/tf` run on
/// across base switches, and every `/climb/step` mark names the holding gripper and foothold.
fn run_climb(
    input: &CaseInput,
    checked: &Checked,
    cfg: &SimConfig,
    rec: &mut Recording,
    monitor: &mut dyn Monitor,
    interrupt: &AtomicBool,
) -> Result<Executed> {
    let (world, robot) = (input.world, input.robot);
    let legs = ClimbLeg::from_plan(world, checked.plan)?;
    let margin = input.opts.margin;
    let checkers =
        |k: usize| planner_verdict(robot, world, legs[k].base, legs[k].base_foothold, margin);
    let marks: Vec<String> = checked
        .steps
        .iter()
        .map(|l| {
            format!(
                "{}; {} swings, {} holds {}",
                l.gait,
                l.base.other().name(),
                l.base.name(),
                world.footholds[l.base_foothold].id
            )
        })
        .collect();
    let (mut leg_start, mut sim_step, mut switch_pass) = (0.0, 0u64, true);
    let report = verify_climb(robot, world, &legs, &checkers, cfg, &mut |e| {
        match e {
            ClimbEvent::LegStart { index, time } => {
                let run = &checked.steps[*index];
                (leg_start, sim_step, switch_pass) = (*time, 0, true);
                monitor.step_start(&run.step.id);
                rec.offset = *time;
                rec.step_start(
                    *index,
                    run.step,
                    &marks[*index],
                    &swing_path(world, robot, run),
                );
            }
            ClimbEvent::Switch { report, .. } => {
                switch_pass = report.pass;
                monitor.report(&switch_text(report));
            }
            ClimbEvent::Frame { index, frame, .. } => {
                let l = &legs[*index];
                sim_step += 1;
                let local = StepFrame {
                    time: frame.time - leg_start,
                    ..**frame
                };
                let base_frame = world.footholds[l.base_foothold].frame;
                rec.frame(&local, &l.step.id, sim_step, robot, l.base, &base_frame);
                monitor.physics_step();
            }
            ClimbEvent::LegEnd {
                index,
                time,
                report,
            } => {
                rec.offset = leg_start;
                let pass = report.pass && switch_pass;
                let step = legs[*index].step;
                rec.step_end(*index, step, &marks[*index], pass, time - leg_start);
                monitor.report(&report_text(report));
            }
        }
        if interrupt.load(Ordering::SeqCst) || rec.failed() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    Ok(Executed {
        reports: report.steps,
        switches: Some(report.switches),
        interrupted: interrupt.load(Ordering::SeqCst),
    })
}

/// A case's verdict as `verify --json` prints it (without `recording`), and the same without
/// wall-clock fields, as the recording keeps it.
pub struct Summary {
    pub pass: bool,
    pub doc: Value,
    pub recorded_verdict: Value,
}

/// The verdict of an executed case: it passes when it was not interrupted, every selected
/// step ran and passed, and every base switch passed.
pub fn summarise(input: &CaseInput, checked: &Checked, executed: &Executed) -> Summary {
    let reports = &executed.reports;
    let pass = !executed.interrupted
        && reports.len() == checked.steps.len()
        && reports.iter().all(|r| r.pass)
        && executed.switches.iter().flatten().all(|s| s.pass);
    let mut doc = json!({"pass": pass, "world": input.world.path, "robot": input.robot.name,
        "seed": checked.plan.seed, "climb": checked.plan.climb, "interrupted": executed.interrupted,
        "steps": reports});
    if let Some(sw) = &executed.switches {
        doc["switches"] = json!(sw);
    }
    if let PlanSource::File {
        import: Some(note), ..
    } = input.source
    {
        doc["import"] = json!(note);
    }
    // The recording holds nothing wall-clock, so equal inputs give byte-identical files.
    let mut recorded_verdict = doc.clone();
    let strip = |r: &mut Value| {
        if let Some(r) = r.as_object_mut() {
            r.remove("wall_time_s");
            r.remove("realtime_factor");
        }
    };
    if let Some(steps) = recorded_verdict["steps"].as_array_mut() {
        steps.iter_mut().for_each(strip);
    }
    if let Some(sw) = recorded_verdict["switches"].as_array_mut() {
        sw.iter_mut().for_each(|s| strip(&mut s["hold"]));
    }
    Summary {
        pass,
        doc,
        recorded_verdict,
    }
}

/// Where a single run records: `--record`, else `<world>.mcap` or `<climb>.mcap`.
fn record_path(record: Option<&Path>, world: &World, plan: &PlanFile) -> PathBuf {
    let default = format!(
        "{}.mcap",
        plan.climb
            .clone()
            .unwrap_or_else(|| world.name.clone())
            .replace('/', "_")
    );
    record.map(Path::to_path_buf).unwrap_or(default.into())
}

/// Opens the recording of a checked plan.
pub fn create_recording(
    path: &Path,
    input: &CaseInput,
    checked: &Checked,
    interrupt: Arc<AtomicBool>,
) -> Result<Recording> {
    let ids: Vec<String> = checked.steps.iter().map(|s| s.step.id.clone()).collect();
    let plan = without_wall_clock(checked.plan);
    Recording::create(
        path,
        input.world,
        input.robot,
        &serde_json::to_string_pretty(&plan)?,
        plan.seed,
        &ids,
        interrupt,
    )
}

/// The plan as attached to the recording: planning time is wall-clock, so it is zeroed to
/// keep recordings of equal inputs byte-identical (everything else is kept).
fn without_wall_clock(plan: &PlanFile) -> PlanFile {
    let mut p = plan.clone();
    for s in &mut p.steps {
        s.stats.planning_time_s = 0.0;
    }
    p
}

/// The simulation's settings: the defaults, with the acceleration limit every plan is held to.
pub fn sim_config(opts: &PlanOptions) -> SimConfig {
    SimConfig {
        accel_limit: opts.accel_limit,
        ..SimConfig::default()
    }
}

/// The flag Ctrl-C sets: a run stops cleanly at the next check and keeps its partial
/// recording.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    let interrupt = Arc::new(AtomicBool::new(false));
    let flag = interrupt.clone();
    // A second Ctrl-C (or a handler already installed by a test harness) is not an error.
    let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    interrupt
}

/// `trussclimb verify`: a suite when asked for one, else one case with the human report (or
/// `--json`) as it runs.
pub fn run(args: &VerifyArgs) -> Result<ExitCode> {
    if suite::wanted(args) {
        return suite::run(args);
    }
    let spec = world_spec(
        args.worlds.first().map(String::as_str),
        args.plan.as_deref(),
    );
    let (world, robot) = load(&spec)?;
    let opts = args.planner.options()?;
    if args.record_trees && args.plan.is_some() {
        eprintln!("note: --record-trees: a plan file carries no trees; recording the paths only");
    }
    let source = plan_source(
        args.plan.as_deref(),
        &args.import,
        &args.select,
        &world,
        &robot,
        args.planner.seed,
    )?;
    let input = CaseInput {
        world: &world,
        robot: &robot,
        opts: &opts,
        source: &source,
        record_trees: args.record_trees,
    };
    let out = Output {
        record: args.record.as_deref(),
        html: args.html.as_deref(),
        json: args.json,
    };
    let single = run_single(&input, &out, args.plan.as_deref())?;
    if args.json {
        print_json(&single.doc);
    }
    Ok(single.code())
}

/// Where a single run's results go.
pub struct Output<'a> {
    pub record: Option<&'a Path>,
    pub html: Option<&'a Path>,
    /// No human report (the caller prints the JSON document).
    pub json: bool,
}

/// A single run's verdict: `pass`, or `interrupted`; its JSON document.
pub struct Single {
    pub pass: bool,
    pub interrupted: bool,
    pub doc: Value,
}

impl Single {
    pub fn code(&self) -> ExitCode {
        if self.pass && !self.interrupted {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        }
    }
}

/// One case: obtain the plan, check it, record and simulate it, judge it; the human report
/// on stdout as it runs (unless `out.json`). `plan_path` names an imported trajectory's file.
pub fn run_single(input: &CaseInput, out: &Output, plan_path: Option<&Path>) -> Result<Single> {
    let (world, robot, opts) = (input.world, input.robot, input.opts);
    let obtained = match obtain(input, |sel, seed| plan_all(world, robot, sel, opts, seed)) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("FAIL: {e}");
            return Ok(Single {
                pass: false,
                interrupted: false,
                doc: json!({"pass": false, "error": e.to_string()}),
            });
        }
    };
    let cfg = sim_config(opts);
    let checked = check(input, &obtained.plan, &cfg)?;
    if let (
        Some(p),
        PlanSource::File {
            import: Some(note), ..
        },
        false,
    ) = (plan_path, input.source, out.json)
    {
        println!("{}", describe(p, note));
    }
    let interrupt = interrupt_flag();
    let path = record_path(out.record, world, &obtained.plan);
    let mut rec = create_recording(&path, input, &checked, interrupt.clone())?;
    rec.trees = obtained.trees;
    let mut progress = SimProgress::new(&checked, &cfg, out.json);
    let executed = execute(input, &checked, &cfg, &mut rec, &mut progress, &interrupt)?;
    progress.bar.finish_and_clear();
    let summary = summarise(input, &checked, &executed);
    finish_single(rec, summary, &executed, out)
}

/// Closes a single run's recording and prints its verdict (unless `out.json`).
fn finish_single(
    rec: Recording,
    summary: Summary,
    executed: &Executed,
    out: &Output,
) -> Result<Single> {
    let recorded = rec.finish(&summary.recorded_verdict);
    if executed.interrupted {
        let what = match &recorded {
            Ok(p) => p.display().to_string(),
            Err(e) => format!("{e:#}"),
        };
        eprintln!("interrupted: {what}");
        return Ok(Single {
            pass: false,
            interrupted: true,
            doc: json!({"pass": false, "interrupted": true}),
        });
    }
    let recorded = recorded?;
    if let Some(page) = out.html {
        super::html::write_page(&recorded, page)?;
    }
    let mut doc = summary.doc;
    doc["recording"] = json!(recorded.display().to_string());
    if !out.json {
        let reports = &executed.reports;
        println!(
            "{}: {} of {} steps pass; recorded {}",
            if summary.pass { "PASS" } else { "FAIL" },
            reports.iter().filter(|r| r.pass).count(),
            reports.len(),
            recorded.display()
        );
    }
    Ok(Single {
        pass: summary.pass,
        interrupted: false,
        doc,
    })
}

/// Simulated time as a progress bar on stderr (drawn only on a terminal, so CI logs and
/// pipes stay clean): a long step or climb shows how far it is. It advances every 100
/// physics steps, which keeps its cost far below a step's. The reports print through it
/// (unless `--json`).
struct SimProgress {
    bar: ProgressBar,
    pending: u64,
    quiet: bool,
}

impl SimProgress {
    const EVERY: u64 = 100;

    /// For the checked steps, with a base-switch hold between the legs of a whole climb.
    fn new(checked: &Checked, cfg: &SimConfig, quiet: bool) -> SimProgress {
        let switches = if checked.whole_climb {
            checked.steps.len() - 1
        } else {
            0
        };
        let simulated_s: f64 = checked
            .steps
            .iter()
            .map(|r| match (r.step.samples.first(), r.step.samples.last()) {
                (Some(a), Some(b)) => b.t - a.t + cfg.settle_s,
                _ => 0.0,
            })
            .sum::<f64>()
            + switches as f64 * SWITCH_HOLD_S;
        let bar = ProgressBar::new((simulated_s / cfg.dt).ceil() as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:30} {pos}/{len} physics steps, step {msg} [{elapsed_precise}, {eta} left]",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        SimProgress {
            bar,
            pending: 0,
            quiet,
        }
    }
}

impl Monitor for SimProgress {
    fn step_start(&mut self, step: &str) {
        self.bar.set_message(step.to_string());
    }

    fn physics_step(&mut self) {
        self.pending += 1;
        if self.pending == Self::EVERY {
            self.bar.inc(Self::EVERY);
            self.pending = 0;
        }
    }

    fn report(&mut self, text: &str) {
        if !self.quiet {
            self.bar.suspend(|| print!("{text}"));
        }
    }
}
