//! MCAP recordings of a verification run that Foxglove opens as they are, and their reader
//! for `trussclimb replay`.
//!
//! The writer ([`Recorder`]) uses the Foxglove SDK with its own [`foxglove::Context`], so two
//! recordings in one process never mix. Well-known topics are foxglove protobuf schemas;
//! trussclimb's own topics are JSON with the hand-written JSON Schemas of [`schema`].
//! Every log time is simulation time on a fixed epoch ([`SIM_EPOCH_NS`]), and every message's
//! own `timestamp` equals its log time, so equal inputs give byte-identical files.
//!
//! Topics (a contract for readers written by others):
//! `/truss`, `/robot`, `/plan/path`, `/contacts/markers` (foxglove.SceneUpdate),
//! `/tf` (foxglove.FrameTransforms), `/log` (foxglove.Log),
//! `/joint_states/actual` (foxglove.JointStates),
//! `/robot_description` (ROS 2 std_msgs/msg/String, CDR),
//! `/joint_states`, `/tracking_error`, `/contacts`, `/climb/step`, `/verdict` (JSON).

mod error;
mod input;
mod reader;
mod scene;
pub mod schema;
mod time;
mod writer;

pub use error::RecordError;
pub use input::{
    ClimbStepEvent, ContactEvent, FramePose, JointSample, LinkGeometry, LinkShape, PlanTrees,
    RecordingMeta, ShapeKind, StepPhase, TrackingSample,
};
pub use reader::{
    AttachmentSummary, RecordedMessage, ReplaySummary, TopicSummary, read_recording,
    replay_summary, replay_summary_of,
};
pub use time::{SIM_EPOCH_NS, log_time_ns, sim_time_s};
pub use writer::{FLUSH_PERIOD_S, Recorder, TF_PERIOD_S, partial_path};

/// Topic names (a contract: readers written by others rely on them).
pub mod topic {
    /// The truss poles, once (foxglove.SceneUpdate).
    pub const TRUSS: &str = "/truss";
    /// `world` → every link frame (foxglove.FrameTransforms).
    pub const TF: &str = "/tf";
    /// URDF collision geometry locked to the link frames (foxglove.SceneUpdate).
    pub const ROBOT: &str = "/robot";
    /// The URDF text (ROS 2 std_msgs/msg/String, CDR).
    pub const ROBOT_DESCRIPTION: &str = "/robot_description";
    /// The swinging gripper's planned path and the RRT trees (foxglove.SceneUpdate).
    pub const PLAN_PATH: &str = "/plan/path";
    /// Planned and actual joint positions, velocities, efforts (JSON).
    pub const JOINT_STATES: &str = "/joint_states";
    /// Actual joint positions, velocities, efforts (foxglove.JointStates).
    pub const JOINT_STATES_ACTUAL: &str = "/joint_states/actual";
    /// Joint and grasp-frame tracking errors (JSON).
    pub const TRACKING_ERROR: &str = "/tracking_error";
    /// Every contact event (JSON).
    pub const CONTACTS: &str = "/contacts";
    /// A marker at each contact point (foxglove.SceneUpdate).
    pub const CONTACT_MARKERS: &str = "/contacts/markers";
    /// Human-readable log lines (foxglove.Log).
    pub const LOG: &str = "/log";
    /// Start and end of each step (JSON).
    pub const CLIMB_STEP: &str = "/climb/step";
    /// The final verdict (JSON).
    pub const VERDICT: &str = "/verdict";
}
