//! `trussclimb verify`: plan (or load `--plan`), execute every step in rapier, cross-check
//! the planner's collision verdicts with rapier's contacts, judge, and exit 0/1/2.

use std::cell::RefCell;
use std::ops::ControlFlow;
use std::path::Path;
use std::process::ExitCode;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;

use super::plan::{plan_all, plan_file, requests};
use super::recording::Recording;
use super::trajectory::{ImportArgs, describe, import, rate_violation_line};
use super::{PlannerArgs, Select, load, number, print_json};
use trussclimb::collision::{Checker, CoherentChecker, DEFAULT_HEADROOM};
use trussclimb::planfile::{FORMAT, PlanFile, PlanStep};
use trussclimb::robot::Robot;
use trussclimb::sim::climb::{
    ClimbEvent, ClimbLeg, ClimbReport, PlannerVerdict, SWITCH_HOLD_S, SwitchReport, verify_climb,
};
use trussclimb::sim::verify::{StepFrame, VerifyReport, verify_step};
use trussclimb::sim::{MAX_STEP_DURATION_S, SimConfig, contacts::Other};
use trussclimb::world::{Gripper, World};

/// The foothold whose frame is `pose` (within 1e-6 m and 1e-6 rad).
fn foothold_at(
    world: &World,
    pose: &trussclimb::planfile::Pose,
    what: &str,
    step: &str,
) -> Result<usize> {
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

/// Reads and validates a plan file against the world and robot (bad input: exit 2).
fn read_plan(path: &Path, robot: &Robot) -> Result<PlanFile> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read plan {}", path.display()))?;
    let plan: PlanFile = serde_json::from_str(&text)
        .with_context(|| format!("{}: not a valid {FORMAT} plan", path.display()))?;
    if plan.format != FORMAT {
        bail!(
            "{}: format \"{}\" is not {FORMAT}",
            path.display(),
            plan.format
        );
    }
    if plan.robot != robot.name {
        bail!(
            "{}: plan is for robot \"{}\" but the world uses \"{}\"",
            path.display(),
            plan.robot,
            robot.name
        );
    }
    if plan.steps.is_empty() {
        bail!("{}: the plan has no steps", path.display());
    }
    let names: Vec<&str> = robot.joints.iter().map(|j| j.name.as_str()).collect();
    for s in &plan.steps {
        if s.joint_names
            .iter()
            .map(String::as_str)
            .ne(names.iter().copied())
        {
            bail!(
                "{}: step \"{}\": joint_names {:?} are not the robot's {:?}",
                path.display(),
                s.id,
                s.joint_names,
                names
            );
        }
        if s.samples.is_empty() {
            bail!("{}: step \"{}\" has no samples", path.display(), s.id);
        }
        let mut prev = f64::NEG_INFINITY;
        for (k, x) in s.samples.iter().enumerate() {
            if x.q.len() != names.len()
                || !x.q.iter().all(|v| v.is_finite())
                || !x.t.is_finite()
                || x.t <= prev
            {
                bail!(
                    "{}: step \"{}\" sample {k}: needs {} finite joint values and a time after the previous one",
                    path.display(),
                    s.id,
                    names.len()
                );
            }
            prev = x.t;
        }
        let duration = prev - s.samples[0].t;
        if duration > MAX_STEP_DURATION_S {
            bail!(
                "{}: step \"{}\" lasts {} s; at most {MAX_STEP_DURATION_S} s are simulated (are the times in seconds?)",
                path.display(),
                s.id,
                number(duration, 3)
            );
        }
    }
    Ok(plan)
}

/// The step's gait from its footholds (the `from` foothold is found by its pose).
fn gait_of(world: &World, base_fh: usize, step: &PlanStep) -> &'static str {
    let (Ok(from), Ok(to)) = (
        foothold_at(world, &step.from_pose, "from_pose", &step.id),
        foothold_at(world, &step.to_pose, "to_pose", &step.id),
    ) else {
        return "unknown";
    };
    let r = trussclimb::plan::StepRequest {
        id: step.id.clone(),
        base: Gripper::G1,
        base_foothold: base_fh,
        from,
        to,
        start_q: None,
        avoid_goal_q: Vec::new(),
    };
    super::plan::gait(world, &r)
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

fn other_name(o: &Other) -> String {
    match o {
        Other::Pole(id) => format!("pole {id}"),
        Other::Link(l) => format!("link {l}"),
    }
}

fn print_report(r: &VerifyReport) {
    println!("step {}: {}", r.step, if r.pass { "PASS" } else { "FAIL" });
    if r.contacts.is_empty() {
        println!("  contacts: none");
    }
    for c in &r.contacts {
        println!(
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
        println!(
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
        println!("  {}", rate_violation_line(v));
    }
    let t = &r.tracking;
    println!(
        "  tracking: max joint error {}°, grasp {:.2} mm / {:.3}°; final {:.2} mm / {:.3}° (pass ≤ 2 mm, ≤ 1°)",
        number(t.max_joint_error_rad.to_degrees(), 3),
        t.max_grasp_position_error_m * 1e3,
        t.max_grasp_orientation_error_rad.to_degrees(),
        t.final_position_error_m * 1e3,
        t.final_orientation_error_rad.to_degrees()
    );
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
    println!(
        "  clearance: min {}{}; near misses {} (min gap {})",
        mm(r.clearance.min_m),
        worst_pole
            .map(|p| format!(" (closest pole {} at {})", p.name, mm(p.min_m)))
            .unwrap_or_default(),
        r.near_misses.len(),
        r.near_miss_min_gap_m
            .map(|g| format!("{:.1} mm", g * 1e3))
            .unwrap_or("-".into())
    );
    let c = &r.cross_check;
    println!(
        "  cross-check (planner vs rapier, per step): both free {}, both collision {}, UNSAFE {}, conservative {}",
        c.both_free, c.both_collision, c.unsafe_steps, c.conservative
    );
    println!(
        "  simulated {:.2} s in {} steps, {:.2} s wall: {:.0}x real time",
        r.sim_time_s, r.steps, r.wall_time_s, r.realtime_factor
    );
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

/// A climb plan as one physics run ([`verify_climb`]): the recording's time and `/tf` run on
/// across base switches, and every `/climb/step` mark names the holding gripper and foothold.
#[allow(clippy::too_many_arguments)]
fn run_climb(
    world: &World,
    robot: &Robot,
    plan: &PlanFile,
    margin: f64,
    cfg: &SimConfig,
    rec: &mut Recording,
    interrupt: &AtomicBool,
    json_out: bool,
    progress: &mut SimProgress,
) -> Result<ClimbReport> {
    let legs = ClimbLeg::from_plan(world, plan)?;
    let checkers =
        |k: usize| planner_verdict(robot, world, legs[k].base, legs[k].base_foothold, margin);
    let marks: Vec<String> = legs
        .iter()
        .map(|l| {
            format!(
                "{}; {} swings, {} holds {}",
                gait_of(world, l.base_foothold, l.step),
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
                let l = &legs[*index];
                let base_frame = world.footholds[l.base_foothold].frame;
                let path: Vec<nalgebra::Point3<f64>> = l
                    .step
                    .samples
                    .iter()
                    .map(|s| {
                        (base_frame * robot.swing_pose(l.base, &s.q))
                            .translation
                            .vector
                            .into()
                    })
                    .collect();
                (leg_start, sim_step, switch_pass) = (*time, 0, true);
                progress.bar.set_message(l.step.id.clone());
                rec.offset = *time;
                rec.step_start(*index, l.step, &marks[*index], &path);
            }
            ClimbEvent::Switch { report, .. } => {
                switch_pass = report.pass;
                if !json_out {
                    progress.print(|| print_switch(report));
                }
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
                progress.step();
            }
            ClimbEvent::LegEnd {
                index,
                time,
                report,
            } => {
                rec.offset = leg_start;
                let pass = report.pass && switch_pass;
                rec.step_end(
                    *index,
                    legs[*index].step,
                    &marks[*index],
                    pass,
                    time - leg_start,
                );
                if !json_out {
                    progress.print(|| print_report(report));
                }
            }
        }
        if interrupt.load(Ordering::SeqCst) || rec.failed() {
            ControlFlow::Break(())
        } else {
            ControlFlow::Continue(())
        }
    })?;
    Ok(report)
}

fn print_switch(s: &SwitchReport) {
    println!(
        "switch {} -> {} (base {}): links move {:.3} mm / {:.4}° (worst {}), dropped joint speed {:.3} rad/s; hold {} s: {} contacts, released gripper {:.2} mm off its foothold: {}",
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
    );
}

/// Simulated time as a progress bar on stderr (drawn only on a terminal, so CI logs and
/// pipes stay clean): a long step or climb shows how far it is. It advances every 100
/// physics steps, which keeps its cost far below a step's.
struct SimProgress {
    bar: ProgressBar,
    pending: u64,
}

impl SimProgress {
    const EVERY: u64 = 100;

    /// For `steps` of the plan, with `switches` base-switch holds between them.
    fn new(steps: &[&PlanStep], switches: usize, cfg: &SimConfig) -> SimProgress {
        let simulated_s: f64 = steps
            .iter()
            .map(|s| match (s.samples.first(), s.samples.last()) {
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
        SimProgress { bar, pending: 0 }
    }

    fn step(&mut self) {
        self.pending += 1;
        if self.pending == Self::EVERY {
            self.bar.inc(Self::EVERY);
            self.pending = 0;
        }
    }

    /// `f`'s output to stdout without the bar drawn through it.
    fn print(&self, f: impl FnOnce()) {
        self.bar.suspend(f);
    }
}

#[allow(clippy::too_many_arguments)]
pub fn run(
    world: &Option<String>,
    plan_path: Option<&Path>,
    import_args: &ImportArgs,
    select: &Select,
    args: &PlannerArgs,
    record: Option<&Path>,
    record_trees: bool,
    json_out: bool,
) -> Result<ExitCode> {
    let (world, robot) = load(world)?;
    let opts = args.options()?;
    let mut trees = std::collections::HashMap::new();
    if record_trees && plan_path.is_some() {
        eprintln!("note: --record-trees: a plan file carries no trees; recording the paths only");
    }
    let mut imported = None;
    let plan = match plan_path {
        Some(p) => match import(p, &world, &robot, select, import_args)? {
            Some((plan, note)) => {
                imported = Some((p, note));
                plan
            }
            None => read_plan(p, &robot)?,
        },
        None => {
            let sel = requests(&world, select)?;
            match plan_all(&world, &robot, &sel, &opts, args.seed) {
                Ok(plans) => {
                    if record_trees {
                        trees = plans
                            .iter()
                            .map(|p| (p.step.id.clone(), p.tree_edges_world.clone()))
                            .collect();
                    }
                    plan_file(&world, &robot, args.seed, sel.climb.clone(), &plans)
                }
                Err(e) => {
                    if json_out {
                        print_json(&json!({"pass": false, "error": e.to_string()}));
                    }
                    eprintln!("FAIL: {e}");
                    return Ok(ExitCode::from(1));
                }
            }
        }
    };
    let steps: Vec<&PlanStep> = match (&select.step, plan_path) {
        (Some(id), Some(_)) => {
            let s: Vec<_> = plan.steps.iter().filter(|s| &s.id == id).collect();
            if s.is_empty() {
                bail!("the plan has no step \"{id}\"");
            }
            s
        }
        _ => plan.steps.iter().collect(),
    };
    let cfg = SimConfig {
        accel_limit: opts.accel_limit,
        ..SimConfig::default()
    };
    if let (Some((p, note)), false) = (&imported, json_out) {
        println!("{}", describe(p, note));
    }
    let mut reports = Vec::new();
    let default_record = format!(
        "{}.mcap",
        plan.climb
            .clone()
            .unwrap_or_else(|| world.name.clone())
            .replace('/', "_")
    );
    let record_path = record
        .map(Path::to_path_buf)
        .unwrap_or_else(|| default_record.into());
    let interrupt = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupt.clone();
        // A second Ctrl-C (or a handler already installed by a test harness) is not an error.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let ids: Vec<String> = steps.iter().map(|s| s.id.clone()).collect();
    let mut rec = Recording::create(
        &record_path,
        &world,
        &robot,
        &serde_json::to_string_pretty(&without_wall_clock(&plan))?,
        plan.seed,
        &ids,
        interrupt.clone(),
    )?;
    rec.trees = trees;
    // A whole climb is one physics run; single steps (or a selection) start afresh each.
    let mut switches = None;
    let whole_climb = plan.climb.is_some() && steps.len() == plan.steps.len();
    let mut progress =
        SimProgress::new(&steps, if whole_climb { steps.len() - 1 } else { 0 }, &cfg);
    if whole_climb {
        let climb = run_climb(
            &world,
            &robot,
            &plan,
            opts.margin,
            &cfg,
            &mut rec,
            &interrupt,
            json_out,
            &mut progress,
        )?;
        reports = climb.steps;
        switches = Some(climb.switches);
    } else {
        for (index, step) in steps.into_iter().enumerate() {
            let base = base_of(step)?;
            let base_fh = foothold_at(&world, &step.base_pose, "base_pose", &step.id)?;
            let to_fh = foothold_at(&world, &step.to_pose, "to_pose", &step.id)?;
            let verdict = planner_verdict(&robot, &world, base, base_fh, opts.margin);
            let base_frame = world.footholds[base_fh].frame;
            let gait = gait_of(&world, base_fh, step);
            let path: Vec<nalgebra::Point3<f64>> = step
                .samples
                .iter()
                .map(|s| {
                    nalgebra::Point3::from(
                        (base_frame * robot.swing_pose(base, &s.q))
                            .translation
                            .vector,
                    )
                })
                .collect();
            rec.step_start(index, step, gait, &path);
            progress.bar.set_message(step.id.clone());
            let mut sim_step = 0u64;
            let report = verify_step(
                &robot,
                &world,
                step,
                base,
                base_fh,
                to_fh,
                &verdict,
                &cfg,
                &mut |f| {
                    sim_step += 1;
                    rec.frame(f, &step.id, sim_step, &robot, base, &base_frame);
                    progress.step();
                },
            )
            .with_context(|| format!("step \"{}\": cannot simulate", step.id))?;
            rec.step_end(index, step, gait, report.pass, report.sim_time_s);
            if interrupt.load(Ordering::SeqCst) || rec.failed() {
                reports.push(report);
                break;
            }
            if !json_out {
                progress.print(|| print_report(&report));
            }
            reports.push(report);
        }
    }
    progress.bar.finish_and_clear();
    let interrupted = interrupt.load(Ordering::SeqCst);
    let pass = !interrupted
        && reports.len() == ids.len()
        && reports.iter().all(|r| r.pass)
        && switches.iter().flatten().all(|s: &SwitchReport| s.pass);
    let mut summary = json!({"pass": pass, "world": world.path, "robot": robot.name, "seed": plan.seed,
        "climb": plan.climb, "interrupted": interrupted, "steps": reports});
    if let Some(sw) = &switches {
        summary["switches"] = json!(sw);
    }
    if let Some((_, note)) = &imported {
        summary["import"] = json!(note);
    }
    // The recording holds nothing wall-clock, so equal inputs give byte-identical files.
    let mut recorded_verdict = summary.clone();
    if let Some(steps) = recorded_verdict["steps"].as_array_mut() {
        for s in steps.iter_mut().filter_map(|s| s.as_object_mut()) {
            s.remove("wall_time_s");
            s.remove("realtime_factor");
        }
    }
    if let Some(sw) = recorded_verdict["switches"].as_array_mut() {
        for h in sw.iter_mut().filter_map(|s| s["hold"].as_object_mut()) {
            h.remove("wall_time_s");
            h.remove("realtime_factor");
        }
    }
    let recorded = rec.finish(&recorded_verdict);
    if interrupted {
        let what = match &recorded {
            Ok(p) => p.display().to_string(),
            Err(e) => format!("{e:#}"),
        };
        eprintln!("interrupted: {what}");
        return Ok(ExitCode::from(1));
    }
    let recorded = recorded?;
    if json_out {
        let mut doc = summary;
        doc["recording"] = json!(recorded.display().to_string());
        print_json(&doc);
    } else {
        println!(
            "{}: {} of {} steps pass; recorded {}",
            if pass { "PASS" } else { "FAIL" },
            reports.iter().filter(|r| r.pass).count(),
            reports.len(),
            recorded.display()
        );
    }
    Ok(if pass {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
