//! Plans in other tools' formats: `verify --plan` reading a ROS 2 bag, CSV or JSON
//! `JointTrajectory` as a step of the world, and `plan --format` writing them.

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use clap::{Args, ValueEnum};

use super::plan::Selection;
use super::{Select, number};
use trussclimb::planfile::PlanFile;
use trussclimb::planfile::limits::{Rate, RateViolation};
use trussclimb::robot::Robot;
use trussclimb::trajectory::{self, Format, Import, Units, bag, csv, json};
use trussclimb::world::World;

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq)]
pub enum FormatArg {
    /// trussclimb.plan/1 JSON
    Trussclimb,
    /// `time,<joint names…>` header, one row per sample
    Csv,
    /// JSON shaped like trajectory_msgs/msg/JointTrajectory
    JointTrajectoryJson,
    /// ROS 2 bag (MCAP) with CDR trajectory_msgs/msg/JointTrajectory messages
    Ros2Bag,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq)]
pub enum UnitsArg {
    Rad,
    Deg,
}

/// How `verify --plan` reads a plan that trussclimb did not write.
#[derive(Args, Debug, Clone)]
pub struct ImportArgs {
    /// The plan file's format [default: told from its content]. Any but trussclimb is one
    /// step, executed as the world's step given by --step.
    #[arg(long, value_enum, value_name = "FORMAT")]
    pub plan_format: Option<FormatArg>,
    /// The bag topic to read [default: the bag's only JointTrajectory or DisplayTrajectory topic].
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
    /// Units of the joint positions in a CSV plan.
    #[arg(long, value_enum, default_value_t = UnitsArg::Rad)]
    pub units: UnitsArg,
}

/// How `plan --out` writes the plan.
#[derive(Args, Debug, Clone)]
pub struct ExportArgs {
    /// Format of --out: trussclimb (the plan file), or one step as csv,
    /// joint-trajectory-json or ros2-bag.
    #[arg(long, value_enum, default_value_t = FormatArg::Trussclimb)]
    pub format: FormatArg,
    /// Topic of the ros2-bag message.
    #[arg(long, value_name = "TOPIC", default_value = bag::DEFAULT_TOPIC)]
    pub topic: String,
    /// Units of the joint positions in a CSV plan.
    #[arg(long, value_enum, default_value_t = UnitsArg::Rad)]
    pub units: UnitsArg,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Format {
        match f {
            FormatArg::Trussclimb => Format::Trussclimb,
            FormatArg::Csv => Format::Csv,
            FormatArg::JointTrajectoryJson => Format::JointTrajectoryJson,
            FormatArg::Ros2Bag => Format::Ros2Bag,
        }
    }
}

impl From<UnitsArg> for Units {
    fn from(u: UnitsArg) -> Units {
        match u {
            UnitsArg::Rad => Units::Rad,
            UnitsArg::Deg => Units::Deg,
        }
    }
}

/// The plan at `path` as a one-step plan of the world's `--step`, if it is in another
/// tool's format; `None` for a trussclimb plan (read as before).
pub fn import(
    path: &Path,
    world: &World,
    robot: &Robot,
    select: &Select,
    args: &ImportArgs,
) -> Result<Option<(PlanFile, Import)>> {
    let bytes =
        std::fs::read(path).with_context(|| format!("cannot read plan {}", path.display()))?;
    let format = match args.plan_format {
        Some(f) => f.into(),
        None => trajectory::sniff(&bytes).with_context(|| {
            format!(
                "{}: cannot tell the plan's format (trussclimb JSON, JointTrajectory JSON, CSV with a `time,…` header, or an MCAP bag); name it with --plan-format",
                path.display()
            )
        })?,
    };
    let at = |e: trajectory::TrajectoryError| anyhow!("{}: {e}", path.display());
    let text = || {
        std::str::from_utf8(&bytes).map_err(|e| anyhow!("{}: not UTF-8 text: {e}", path.display()))
    };
    let traj = match format {
        Format::Trussclimb => return Ok(None),
        Format::Csv => csv::read(text()?, args.units.into()).map_err(at)?,
        Format::JointTrajectoryJson => json::read(text()?).map_err(at)?,
        Format::Ros2Bag => bag::read(&bytes, args.topic.as_deref()).map_err(at)?,
    };
    let Some(id) = &select.step else {
        bail!(
            "{}: a {} plan is one step: name the world's step it executes with --step ID",
            path.display(),
            format.name()
        );
    };
    let step = world.step(id).with_context(|| {
        let ids: Vec<_> = world.steps.iter().map(|s| s.id.as_str()).collect();
        format!(
            "{}: no step \"{id}\" (steps: {})",
            world.path,
            ids.join(", ")
        )
    })?;
    let (plan, import) = trajectory::to_plan(&traj, format, world, robot, step).map_err(at)?;
    Ok(Some((plan, import)))
}

/// What the import did, for the human report.
pub fn describe(path: &Path, i: &Import) -> String {
    let origin = i
        .origin
        .as_ref()
        .map(|o| format!(" ({o})"))
        .unwrap_or_default();
    let density = if i.segments_split == 0 {
        "no segment longer than 1° per joint or 10 mm of the swinging grasp frame".to_string()
    } else {
        format!(
            "{} segments longer than 1° per joint or 10 mm of the swinging grasp frame (up to {:.2}° / {:.1} mm) densified by joint interpolation",
            i.segments_split,
            i.max_joint_step_rad.to_degrees(),
            i.max_grasp_step_m * 1e3
        )
    };
    format!(
        "plan {} ({}){origin}: {} points, {} samples; {density}",
        path.display(),
        i.format,
        i.points,
        i.samples
    )
}

impl ExportArgs {
    /// Every format but trussclimb holds one step: refused before planning otherwise.
    pub fn check(&self, sel: &Selection) -> Result<()> {
        if self.format != FormatArg::Trussclimb && (sel.climb.is_some() || sel.reqs.len() != 1) {
            bail!(
                "--format {}: the file holds one step; select one with --step ID",
                Format::from(self.format).name()
            );
        }
        Ok(())
    }

    /// The plan's bytes in the chosen format.
    pub fn bytes(&self, plan: &PlanFile) -> Result<Vec<u8>> {
        let one = || match plan.steps.as_slice() {
            [step] => Ok(step),
            _ => Err(anyhow!("the file holds one step")),
        };
        Ok(match self.format {
            FormatArg::Trussclimb => serde_json::to_string_pretty(plan)?.into_bytes(),
            FormatArg::Csv => csv::write(one()?, self.units.into()).into_bytes(),
            FormatArg::JointTrajectoryJson => json::write(one()?)?.into_bytes(),
            FormatArg::Ros2Bag => bag::write(one()?, &self.topic)?,
        })
    }
}

/// `VELOCITY LIMIT t2: 300.00°/s at t = 0.475 s, limit 60.00°/s (40 segments over, worst
/// 300.00°/s at t = 1.200 s)`.
pub fn rate_violation_line(v: &RateViolation) -> String {
    let unit = match v.rate {
        Rate::Velocity => "°/s",
        Rate::Acceleration => "°/s²",
    };
    let what = match v.rate {
        Rate::Velocity => "segments",
        Rate::Acceleration => "samples",
    };
    format!(
        "{} LIMIT {}: {}{unit} at t = {:.3} s, limit {:.2}{unit} ({} {what} over, worst {}{unit} at t = {:.3} s)",
        v.rate.name().to_uppercase(),
        v.joint,
        number(v.first_value.to_degrees(), 2),
        v.first_time,
        v.limit.to_degrees(),
        v.count,
        number(v.max_abs_value.to_degrees(), 2),
        v.max_time
    )
}
