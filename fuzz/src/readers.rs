//! What each fuzz harness feeds its bytes to: the readers of user input, exactly as the tool
//! calls them. The AFL binaries (src/bin) and the main crate's corpus replay
//! (tests/fuzz_corpus.rs) both use these, so `cargo test` runs what the fuzzers ran. Each
//! returns nothing: a reader passes when it returns its value or its error without panicking.

use std::path::Path;

use trussclimb::planfile::PlanFile;
use trussclimb::robot::Robot;
use trussclimb::trajectory::{self, Format, Units, bag, csv, json};
use trussclimb::world::{Step, World};

/// The world TOML reader (poles, or nodes and members, and the robot it names).
pub fn world(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = World::from_str(text, "fuzz.toml", Path::new("."));
    }
}

/// The URDF reader, with everything a robot is checked for.
pub fn urdf(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = Robot::from_urdf_str(text, "fuzz.urdf");
    }
}

/// The MCAP reader of `trussclimb replay`.
pub fn recording(data: &[u8]) {
    let _ = trussclimb::record::replay_summary_of(data, Path::new("fuzz.mcap"));
}

/// Every reader of `verify --plan`, with the world and robot a plan is read against.
pub struct PlanReaders {
    world: World,
    robot: Robot,
    step: Step,
}

impl PlanReaders {
    /// paper-5d and its step S1, the step an imported trajectory is read as.
    pub fn new() -> PlanReaders {
        let world = World::load("paper-5d").expect("the built-in world loads");
        let robot = Robot::builtin("climbot5d").expect("the built-in robot loads");
        let step = world.step("S1").expect("paper-5d has S1").clone();
        PlanReaders { world, robot, step }
    }

    /// The format told from the bytes, then the trussclimb plan file, or the CSV,
    /// JointTrajectory JSON or ROS 2 bag reader and the trajectory made the step (joint
    /// matching, timing, densification, the start check).
    pub fn read(&self, data: &[u8]) {
        let Some(format) = trajectory::sniff(data) else {
            return;
        };
        let traj = match (format, std::str::from_utf8(data)) {
            (Format::Ros2Bag, _) => bag::read(data, None),
            (Format::Trussclimb, Ok(t)) => {
                let _ = PlanFile::from_json(t, &self.robot);
                return;
            }
            (Format::JointTrajectoryJson, Ok(t)) => json::read(t),
            (Format::Csv, Ok(t)) => csv::read(t, Units::Deg),
            _ => return,
        };
        if let Ok(traj) = traj {
            let _ = trajectory::to_plan(&traj, format, &self.world, &self.robot, &self.step);
        }
    }
}

impl Default for PlanReaders {
    fn default() -> Self {
        Self::new()
    }
}
