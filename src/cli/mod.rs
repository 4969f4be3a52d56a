//! Commands, their options and the shared loading/output helpers.
//!
//! Exit codes (README.md): 0 pass, 1 the check failed (contact, unsafe disagreement, no
//! plan found, an infeasible step end), 2 bad input or usage.

mod bench;
mod check;
mod grips;
mod html;
mod import;
mod plan;
mod recording;
mod replay;
mod report;
mod route;
mod shard;
mod suite;
mod trajectory;
mod verify;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand, ValueEnum};

use trussclimb::plan::{PlanOptions, SpaceKind};
use trussclimb::robot::Robot;
use trussclimb::world::World;

#[derive(Parser, Debug)]
#[command(
    name = "trussclimb",
    version,
    about = "Plan collision-free climbing steps for Climbot-5D/6D in spatial trusses, and verify them in physics.",
    long_about = "trussclimb plans the motion of a biped climbing robot (Climbot-5D or Climbot-6D) from one \
foothold to the next inside a spatial truss with the Bi-RRT method of Zhu, Guan et al., then executes the plan \
in a rapier physics world built from the same URDF and checks, at every physics step, that no link touches a \
pole and that the planner's collision model agrees with the physics engine.\n\n\
WORLD is a world TOML file or the name of a built-in world (paper-5d, paper-6d, climb-5d, climb-6d); it \
defaults to paper-5d.\n\n\
Exit codes: 0 pass, 1 the check failed (contact, unsafe disagreement, a plan sample outside the joint limits, a joint faster than its velocity or acceleration limit, no plan found, infeasible foothold), \
2 bad input or usage.",
    after_help = "Examples:\n  trussclimb check worlds/paper-6d.toml\n  trussclimb plan --step S1 --seed 7 --out plan.json\n  \
trussclimb verify                      # plan, simulate, record and judge the default world\n  \
trussclimb verify --plan plan.json --json"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// A folder searched for the ROS packages of `package://` mesh paths (repeatable; searched
    /// before ROS_PACKAGE_PATH and the package holding the URDF).
    #[arg(long, global = true, value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
}

/// Where `package://` meshes are searched: `--package-path`, then `ROS_PACKAGE_PATH`. Set
/// once from the command line before any command loads a world.
static PACKAGE_PATHS: std::sync::OnceLock<Vec<PathBuf>> = std::sync::OnceLock::new();

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Load a world and its robot; report reachability and collision of every step's footholds.
    Check {
        /// World TOML file or built-in world (paper-5d, paper-6d, climb-5d, climb-6d) [default: paper-5d]
        world: Option<String>,
        /// Print one JSON document on stdout instead of the human report.
        #[arg(long)]
        json: bool,
    },
    /// Plan steps (Bi-RRT + smoothing + timing) and write the plan JSON (trussclimb.plan/1).
    Plan {
        /// World TOML file or built-in world (paper-5d, paper-6d, climb-5d, climb-6d) [default: paper-5d]
        world: Option<String>,
        #[command(flatten)]
        select: Select,
        #[command(flatten)]
        planner: PlannerArgs,
        /// Write the plan here (atomically); default: print only the summary.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        #[command(flatten)]
        export: trajectory::ExportArgs,
        /// Print one JSON document on stdout instead of the human report.
        #[arg(long)]
        json: bool,
    },
    /// Plan (or load --plan), execute in rapier physics, cross-check contacts, record MCAP, judge.
    ///
    /// Exit 0 when every step passes (zero contacts, zero UNSAFE planner/physics
    /// disagreements, every plan sample within the URDF joint limits, target reached within
    /// 2 mm and 1°), 1 when one fails or cannot be planned, 2 on a malformed world or plan.
    /// Put it in CI as is. Several worlds (files, built-in names, directories, globs),
    /// `--seeds` or any suite option run a suite: each (world, step or climb, seed) one case,
    /// in parallel, with `--junit`, `--jsonl`, `--record-dir` and `--shard` (docs/ci.md).
    Verify(Box<verify::VerifyArgs>),
    /// Reproduce the paper's Table 1 and compare with the `rrt` crate, in one run.
    Bench {
        /// World TOML file or built-in world (paper-5d, paper-6d, climb-5d, climb-6d) [default: both paper worlds]
        world: Option<String>,
        /// Runs per robot and planner (the paper: 50).
        #[arg(long, default_value_t = 50)]
        runs: usize,
        /// Planner space to time: task (the paper's Bi-RRT), joint, or both; the `rrt` crate's
        /// joint-space baseline runs in every case.
        #[arg(long, value_enum, default_value_t = BenchSpace::All)]
        space: BenchSpace,
        /// Print one JSON document on stdout instead of the human report.
        #[arg(long)]
        json: bool,
    },
    /// Reports of suite runs: `report merge` joins the --jsonl files of a suite's shards.
    Report {
        #[command(subcommand)]
        command: ReportCommand,
    },
    /// Convert a structural model's node and member tables (CSV) into a world TOML.
    ///
    /// The world written holds the nodes and members (each member the pole between its two
    /// nodes) and loads with `check`; footholds and steps are added by hand.
    Import(import::CsvImportArgs),
    /// List the grasp candidates along every member: stations, grasp directions and flips
    /// where the open gripper keeps the margin from every other member.
    Grips(grips::GripsArgs),
    /// Find the fewest-move climb from a start to a goal member or foothold, and verify it.
    ///
    /// The search runs over the grasps along every member (as `grips` lists them) and plans
    /// in full only the moves of its best route so far (docs/route.md). The route is written
    /// as a plan (--out) and as the world plus its footholds and the climb ROUTE
    /// (--out-world); --verify runs it in physics. Exit 0 when a route is found (and, with
    /// --verify, passes), 1 when there is none within --max-moves or it fails in physics,
    /// 2 on bad input.
    #[command(
        after_help = "Examples:\n  trussclimb route worlds/tower-6d.toml --start S_A,S_B --goal LA11 --out-world route.toml --verify\n  \
trussclimb route worlds/bridge-5d.toml --start S_A,S_B --goal BCS9@0.2..0.6 --json\n  \
trussclimb verify route.toml --climb ROUTE     # the route again, from the world file"
    )]
    Route(Box<route::RouteArgs>),
    /// Summarise an MCAP recording (topics, counts, verdict); tolerates truncated files.
    Replay {
        file: PathBuf,
        /// Print one JSON document on stdout instead of the human report.
        #[arg(long)]
        json: bool,
        /// Also write the run's report page here: one self-contained HTML file (docs/report.md).
        #[arg(long, value_name = "OUT.html")]
        html: Option<PathBuf>,
    },
}

#[derive(Subcommand, Debug)]
pub enum ReportCommand {
    /// Merge the --jsonl files of every shard of a suite: each shard and each case exactly
    /// once (else exit 2), the summary, the worst case's exit code.
    Merge {
        /// The shards' JSON Lines files (`verify --jsonl`), in any order.
        #[arg(required = true, value_name = "SHARD.jsonl")]
        files: Vec<PathBuf>,
        /// Write the merged JUnit XML report here.
        #[arg(long, value_name = "FILE.xml")]
        junit: Option<PathBuf>,
        /// Print one JSON document on stdout instead of the summary table.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Args, Debug, Clone)]
pub struct Select {
    /// Only this step of the world (default: every step).
    #[arg(long, value_name = "ID", conflicts_with = "climb")]
    pub step: Option<String>,
    /// Plan this climb (a sequence of steps, each starting where the one before it ended).
    #[arg(long, value_name = "ID")]
    pub climb: Option<String>,
}

#[derive(Args, Debug, Clone)]
pub struct PlannerArgs {
    /// Planning space: task (the paper's state) or joint (OMPL/MoveIt style). A step that
    /// finds no path in task space is planned again in joint space, with a warning.
    #[arg(long, value_enum, default_value_t = SpaceArg::Task)]
    pub space: SpaceArg,
    /// Seed of the one RNG every random choice flows from (same seed, same plan).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Max nodes of the two trees together.
    #[arg(long, default_value_t = 500)]
    pub max_nodes: usize,
    /// Max Bi-RRT iterations per attempt (a deterministic bound; attempts restart at the
    /// node limit, 4 per start/goal IK branch pair).
    #[arg(long, default_value_t = 5000)]
    pub max_iterations: u64,
    /// Planning time limit per step (seconds): a safety net; a plan that hits it depends on
    /// the machine's speed, so it is not reproducible.
    #[arg(long, default_value_t = 30.0)]
    pub time_limit: f64,
    /// Safety margin added to the sum of radii (metres).
    #[arg(long, default_value_t = 0.005)]
    pub margin: f64,
    /// Retreat/approach distance along the gripper axis (metres, eq. 5).
    #[arg(long, default_value_t = 0.08)]
    pub retreat: f64,
    /// Joint acceleration limit (deg/s²): plans are timed within it, and `verify` holds every
    /// plan to it and to the URDF velocity limits.
    #[arg(long, default_value_t = 120.0)]
    pub accel_limit: f64,
}

#[derive(ValueEnum, Clone, Copy, Debug)]
pub enum SpaceArg {
    Task,
    Joint,
}

#[derive(ValueEnum, Clone, Copy, Debug, PartialEq)]
pub enum BenchSpace {
    Task,
    Joint,
    All,
}

impl PlannerArgs {
    pub fn options(&self) -> Result<PlanOptions> {
        let mut o = PlanOptions {
            space: match self.space {
                SpaceArg::Task => SpaceKind::Task,
                SpaceArg::Joint => SpaceKind::Joint,
            },
            ..PlanOptions::default()
        };
        if self.max_nodes < 2 {
            bail!("--max-nodes must be at least 2");
        }
        let Some(time_limit) = Duration::try_from_secs_f64(self.time_limit)
            .ok()
            .filter(|d| !d.is_zero())
        else {
            bail!("--time-limit must be a positive number of seconds below 1.8e19");
        };
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            bail!("--margin must be a non-negative number of metres");
        }
        if !(self.retreat.is_finite() && self.retreat >= 0.0) {
            bail!("--retreat must be a non-negative number of metres");
        }
        if !(self.accel_limit.is_finite() && self.accel_limit > 0.0) {
            bail!("--accel-limit must be positive");
        }
        o.rrt.max_nodes = self.max_nodes;
        o.rrt.max_iterations = self.max_iterations;
        o.rrt.time_limit = time_limit;
        o.margin = self.margin;
        o.motion.sweep = (2.0 * self.margin).clamp(0.002, 0.01);
        o.retreat_dz = self.retreat;
        o.accel_limit = self.accel_limit.to_radians();
        Ok(o)
    }
}

/// The world and its robot, loaded with errors that name file and line.
pub fn load(world: &Option<String>) -> Result<(World, Robot)> {
    let spec = world.as_deref().unwrap_or(trussclimb::world::DEFAULT_WORLD);
    let w = World::load(spec).map_err(anyhow::Error::new)?;
    let robot = load_robot(&w)?;
    // Once per robot, as part of loading it, not inside the first plan's time (12 ms for
    // Climbot-6D).
    trussclimb::collision::structural::prove_self_pairs(&robot);
    Ok((w, robot))
}

/// The robot a world names, its `package://` meshes searched in `--package-path` and
/// `ROS_PACKAGE_PATH`.
pub fn load_robot(world: &World) -> Result<Robot> {
    let packages = PACKAGE_PATHS.get().map_or(&[][..], Vec::as_slice);
    Ok(Robot::load(&world.robot, &world.robot_config, packages)?)
}

/// Writes `bytes` to `path` atomically: a temporary file in the same folder, then rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .context("output path has no file name")?
        .to_string_lossy()
        .to_string();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// `x` with `decimals` decimals, or in scientific notation where that would print hundreds
/// of digits (a hand-made plan's 1e300 rad).
pub fn number(x: f64, decimals: usize) -> String {
    if x.abs() < 1e9 {
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

pub fn print_json(v: &serde_json::Value) {
    println!(
        "{}",
        serde_json::to_string_pretty(v).unwrap_or_else(|_| "{}".into())
    );
}

pub fn run(cli: Cli) -> Result<ExitCode> {
    let ros = std::env::var_os("ROS_PACKAGE_PATH").unwrap_or_default();
    let mut packages = cli.package_path.clone();
    packages.extend(std::env::split_paths(&ros).filter(|p| !p.as_os_str().is_empty()));
    // The first call sets it; `run` runs once per process.
    let _ = PACKAGE_PATHS.set(packages);
    match cli.command {
        Command::Check { world, json } => check::run(&world, json),
        Command::Plan {
            world,
            select,
            planner,
            out,
            export,
            json,
        } => plan::run(&world, &select, &planner, out.as_deref(), &export, json),
        Command::Verify(args) => verify::run(&args),
        Command::Report {
            command: ReportCommand::Merge { files, junit, json },
        } => report::merge(&files, junit.as_deref(), json),
        Command::Bench {
            world,
            runs,
            space,
            json,
        } => bench::run(&world, runs, space, json),
        Command::Import(args) => import::run(&args),
        Command::Grips(args) => grips::run(&args),
        Command::Route(args) => route::run(&args),
        Command::Replay { file, json, html } => replay::run(&file, json, html.as_deref()),
    }
}
