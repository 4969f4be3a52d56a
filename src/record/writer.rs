//! [`Recorder`]: one MCAP recording, written to `<name>.partial.mcap` and renamed on success.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use foxglove::schemas::{
    FrameTransform, FrameTransforms, JointState, JointStates, Log, SceneEntityDeletion,
    SceneUpdate, log, scene_entity_deletion,
};
use foxglove::{
    Channel, Context, McapAttachment, McapCompression, McapWriteOptions, McapWriterHandle,
    PartialMetadata, RawChannel, Schema,
};
use nalgebra::Point3;
use serde::Serialize;

use super::input::{
    ClimbStepEvent, ContactEvent, FramePose, JointSample, LinkGeometry, PlanTrees, RecordingMeta,
    StepPhase, TrackingSample,
};
use super::scene;
use super::schema::{self as js, Time, Xyz};
use super::time::{SIM_EPOCH_NS, log_time_ns, sim_time_s, timestamp};
use super::{RecordError, topic};
use crate::world::Pole;

/// Simulated time between two flushes (end of chunk + write-out); a crash loses at most this.
pub const FLUSH_PERIOD_S: f64 = 1.0;
/// Period of `/tf` and `/joint_states` (100 Hz), see [`Recorder::tf_due`].
pub const TF_PERIOD_S: f64 = 0.01;

/// Name of the MCAP metadata record written at creation.
pub(crate) const META_NAME: &str = "trussclimb";
/// Name of the MCAP metadata record written at the end; its `status` is `complete` or
/// `abandoned`.
pub(crate) const END_META_NAME: &str = "trussclimb.end";
/// `status` of [`END_META_NAME`] when [`Recorder::finish`] closed the recording.
pub(crate) const STATUS_COMPLETE: &str = "complete";

/// Where a recording for `path` is written until it is finished: `<name>.partial.mcap`
/// next to it. It stays under that name when the run fails or is interrupted.
pub fn partial_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    let name = name.unwrap_or_default();
    let stem = name.strip_suffix(".mcap").unwrap_or(&name);
    path.with_file_name(format!("{stem}.partial.mcap"))
}

/// The [`TF_PERIOD_S`] slot of simulation time `time_s` (1 ns of slack for rounding).
fn tf_slot(time_s: f64) -> i64 {
    ((time_s + 1e-9) / TF_PERIOD_S).floor() as i64
}

/// The recording's channels, all on the recorder's own context.
struct Channels {
    truss: Channel<SceneUpdate>,
    robot: Channel<SceneUpdate>,
    plan_path: Channel<SceneUpdate>,
    contact_markers: Channel<SceneUpdate>,
    tf: Channel<FrameTransforms>,
    log: Channel<Log>,
    robot_description: Arc<RawChannel>,
    joint_states: Arc<RawChannel>,
    joint_states_actual: Channel<JointStates>,
    tracking_error: Arc<RawChannel>,
    contacts: Arc<RawChannel>,
    climb_step: Arc<RawChannel>,
    verdict: Arc<RawChannel>,
}

impl Channels {
    fn new(ctx: &Arc<Context>) -> Result<Self, RecordError> {
        let json = |topic: &str, name: &str, schema: &str| {
            ctx.channel_builder(topic)
                .message_encoding(js::JSON_ENCODING)
                .schema(Schema::new(
                    name,
                    js::JSON_SCHEMA_ENCODING,
                    schema.as_bytes().to_vec(),
                ))
                .build_raw()
        };
        Ok(Self {
            truss: ctx.channel_builder(topic::TRUSS).build(),
            robot: ctx.channel_builder(topic::ROBOT).build(),
            plan_path: ctx.channel_builder(topic::PLAN_PATH).build(),
            contact_markers: ctx.channel_builder(topic::CONTACT_MARKERS).build(),
            tf: ctx.channel_builder(topic::TF).build(),
            log: ctx.channel_builder(topic::LOG).build(),
            robot_description: ctx
                .channel_builder(topic::ROBOT_DESCRIPTION)
                .message_encoding(js::CDR_ENCODING)
                .schema(Schema::new(
                    js::ROS2_STRING_NAME,
                    js::ROS2MSG_SCHEMA_ENCODING,
                    js::ROS2_STRING_DEFINITION.as_bytes().to_vec(),
                ))
                .build_raw()?,
            joint_states_actual: ctx.channel_builder(topic::JOINT_STATES_ACTUAL).build(),
            joint_states: json(
                topic::JOINT_STATES,
                js::JOINT_STATES_NAME,
                js::JOINT_STATES_SCHEMA,
            )?,
            tracking_error: json(
                topic::TRACKING_ERROR,
                js::TRACKING_ERROR_NAME,
                js::TRACKING_ERROR_SCHEMA,
            )?,
            contacts: json(topic::CONTACTS, js::CONTACT_NAME, js::CONTACT_SCHEMA)?,
            climb_step: json(
                topic::CLIMB_STEP,
                js::CLIMB_STEP_NAME,
                js::CLIMB_STEP_SCHEMA,
            )?,
            verdict: json(topic::VERDICT, js::VERDICT_NAME, js::VERDICT_SCHEMA)?,
        })
    }
}

/// One MCAP recording of a run, owned by the command that makes it.
///
/// Every `log_*` takes simulation time in seconds; log times must not go back on a topic.
/// [`finish`](Self::finish) renames the file to its target; [`abandon`](Self::abandon) and
/// dropping without `finish` close it under its `.partial.mcap` name.
pub struct Recorder {
    handle: Option<McapWriterHandle<BufWriter<File>>>,
    channels: Channels,
    /// Owns the channels' registrations; dropping it would disconnect them from the writer.
    _context: Arc<Context>,
    target: PathBuf,
    partial: PathBuf,
    last_ns: BTreeMap<&'static str, u64>,
    next_flush_ns: u64,
    last_tf_slot: Option<i64>,
    contacts: u64,
    interrupt: Option<Arc<AtomicBool>>,
}

impl Recorder {
    /// Starts a recording for `path` (written as [`partial_path`] until finished) and writes
    /// the metadata record `trussclimb`: version, command line, seed, world, robot, steps.
    pub fn create(path: &Path, meta: &RecordingMeta) -> Result<Self, RecordError> {
        let partial = partial_path(path);
        let io = |error| RecordError::Io {
            path: partial.clone(),
            error,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = File::create(&partial).map_err(io)?;
        // Single-threaded zstd: multithreaded output would depend on the machine's core count.
        // Level 1, not the default 3: it is faster, and on these recordings it even compresses
        // a little better.
        let options = McapWriteOptions::new()
            .compression(Some(McapCompression::Zstd))
            .compression_level(1)
            .compression_threads(0)
            .profile("");
        let ctx = Context::new();
        let handle = ctx
            .mcap_writer_with_options(options)
            .create(BufWriter::new(file))?;
        let channels = Channels::new(&ctx)?;
        let info = BTreeMap::from([
            ("version".into(), env!("CARGO_PKG_VERSION").into()),
            ("command_line".into(), meta.command_line.clone()),
            ("seed".into(), meta.seed.to_string()),
            ("world".into(), meta.world.clone()),
            ("robot".into(), meta.robot.clone()),
            ("steps".into(), meta.steps.join(",")),
        ]);
        handle.write_metadata(META_NAME, info)?;
        Ok(Self {
            handle: Some(handle),
            channels,
            _context: ctx,
            target: path.to_path_buf(),
            partial,
            last_ns: BTreeMap::new(),
            next_flush_ns: SIM_EPOCH_NS + (FLUSH_PERIOD_S * 1e9) as u64,
            last_tf_slot: None,
            contacts: 0,
            interrupt: None,
        })
    }

    /// Watches `flag` (set by the integrator's Ctrl-C handler): once it is set, every `log_*`
    /// and `finish` return [`RecordError::Interrupted`] and the recording is kept as partial.
    pub fn set_interrupt(&mut self, flag: Arc<AtomicBool>) {
        self.interrupt = Some(flag);
    }

    /// True once the interrupt flag is set.
    pub fn interrupted(&self) -> bool {
        self.interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::Relaxed))
    }

    /// The file being written until `finish`.
    pub fn partial_path(&self) -> &Path {
        &self.partial
    }

    /// True when `/tf` (and `/joint_states`) should be logged at `time_s` to keep 100 Hz
    /// whatever the physics step: when no `/tf` was logged yet in its [`TF_PERIOD_S`] slot
    /// of simulation time. Called every physics step, it gives one `/tf` per 10 ms.
    pub fn tf_due(&self, time_s: f64) -> bool {
        self.last_tf_slot.is_none_or(|s| tf_slot(time_s) > s)
    }

    /// Checks the interrupt flag and the time, and claims log time `time_s` on `topics`.
    fn stamp(&mut self, topics: &[&'static str], time_s: f64) -> Result<u64, RecordError> {
        if self.interrupted() {
            return Err(RecordError::Interrupted {
                partial: self.partial.clone(),
            });
        }
        let ns = log_time_ns(time_s)?;
        for &t in topics {
            if let Some(&last) = self.last_ns.get(t).filter(|&&last| ns < last) {
                return Err(RecordError::TimeWentBack {
                    topic: t,
                    last_s: sim_time_s(last),
                    time_s,
                });
            }
        }
        for &t in topics {
            self.last_ns.insert(t, ns);
        }
        Ok(ns)
    }

    /// Flushes (ends the chunk, writes it out) about once per simulated second.
    fn after_log(&mut self, ns: u64) -> Result<(), RecordError> {
        if ns >= self.next_flush_ns {
            if let Some(h) = &self.handle {
                h.flush()?;
            }
            self.next_flush_ns = ns + (FLUSH_PERIOD_S * 1e9) as u64;
        }
        Ok(())
    }

    fn json<T: Serialize>(ch: &RawChannel, ns: u64, msg: &T) -> Result<(), RecordError> {
        let bytes = serde_json::to_vec(msg)?;
        ch.log_with_meta(&bytes, PartialMetadata::with_log_time(ns));
        Ok(())
    }

    fn line(&self, ns: u64, level: log::Level, message: String) {
        let msg = Log {
            timestamp: Some(timestamp(ns)),
            level: level as i32,
            message,
            name: "trussclimb".into(),
            ..Default::default()
        };
        self.channels.log.log_with_time(&msg, ns);
    }

    /// `/truss` at time 0: every pole as a cylinder or cube in `world`, entity id = pole id.
    pub fn log_truss(&mut self, poles: &[Pole]) -> Result<(), RecordError> {
        let ns = self.stamp(&[topic::TRUSS], 0.0)?;
        let entities = poles
            .iter()
            .map(|p| scene::pole_entity(p, timestamp(ns)))
            .collect();
        let msg = SceneUpdate {
            deletions: vec![],
            entities,
        };
        self.channels.truss.log_with_time(&msg, ns);
        self.after_log(ns)
    }

    /// `/robot_description` at time 0: the URDF text as a CDR `std_msgs/msg/String`.
    pub fn log_robot_description(&mut self, urdf: &str) -> Result<(), RecordError> {
        let ns = self.stamp(&[topic::ROBOT_DESCRIPTION], 0.0)?;
        let msg = js::StringMsg { data: urdf };
        let data = cdr::serialize::<_, _, cdr::CdrLe>(&msg, cdr::Infinite)
            .map_err(|e| RecordError::Input(format!("robot description: {e}")))?;
        self.channels
            .robot_description
            .log_with_meta(&data, PartialMetadata::with_log_time(ns));
        self.after_log(ns)
    }

    /// `/robot` at time 0: each link's collision shapes, locked to the frame of its name.
    pub fn log_robot_geometry(&mut self, links: &[LinkGeometry]) -> Result<(), RecordError> {
        let ns = self.stamp(&[topic::ROBOT], 0.0)?;
        let entities = links
            .iter()
            .map(|l| scene::link_entity(l, timestamp(ns)))
            .collect();
        let msg = SceneUpdate {
            deletions: vec![],
            entities,
        };
        self.channels.robot.log_with_time(&msg, ns);
        self.after_log(ns)
    }

    /// `/tf`: the given transforms (normally `world` → every link frame) at `time_s`.
    pub fn log_tf(&mut self, time_s: f64, frames: &[FramePose<'_>]) -> Result<(), RecordError> {
        let ns = self.stamp(&[topic::TF], time_s)?;
        let transforms = frames
            .iter()
            .map(|f| FrameTransform {
                timestamp: Some(timestamp(ns)),
                parent_frame_id: f.parent.to_string(),
                child_frame_id: f.child.to_string(),
                translation: Some(scene::vector(&f.pose.translation.vector)),
                rotation: Some(scene::quaternion(&f.pose.rotation)),
            })
            .collect();
        self.channels
            .tf
            .log_with_time(&FrameTransforms { transforms }, ns);
        self.last_tf_slot = Some(tf_slot(time_s));
        self.after_log(ns)
    }

    /// `/plan/path`: the swinging gripper's planned path as a line strip (entity `path`) and
    /// optionally the two trees (`tree/start`, `tree/goal`); replaces what was shown before.
    pub fn log_plan_path(
        &mut self,
        time_s: f64,
        points: &[Point3<f64>],
        trees: Option<PlanTrees<'_>>,
    ) -> Result<(), RecordError> {
        let ns = self.stamp(&[topic::PLAN_PATH], time_s)?;
        let stamp = timestamp(ns);
        let mut entities = vec![scene::path_entity(points, stamp)];
        if let Some(t) = trees {
            entities.push(scene::tree_entity("tree/start", t.start, false, stamp));
            entities.push(scene::tree_entity("tree/goal", t.goal, true, stamp));
        }
        let msg = SceneUpdate {
            deletions: vec![SceneEntityDeletion {
                timestamp: Some(stamp),
                r#type: scene_entity_deletion::Type::All as i32,
                id: String::new(),
            }],
            entities,
        };
        self.channels.plan_path.log_with_time(&msg, ns);
        self.after_log(ns)
    }

    /// `/joint_states`: planned and actual positions, velocities and efforts.
    pub fn log_joint_states(
        &mut self,
        time_s: f64,
        s: &JointSample<'_>,
    ) -> Result<(), RecordError> {
        let n = s.names.len();
        if [s.planned, s.actual, s.velocity, s.effort]
            .iter()
            .any(|v| v.len() != n)
        {
            return Err(RecordError::Input(format!(
                "joint states: {n} names but {}/{}/{}/{} planned/actual/velocity/effort values",
                s.planned.len(),
                s.actual.len(),
                s.velocity.len(),
                s.effort.len()
            )));
        }
        let ns = self.stamp(&[topic::JOINT_STATES, topic::JOINT_STATES_ACTUAL], time_s)?;
        let msg = js::JointStatesMsg {
            timestamp: Time::from_ns(ns),
            name: s.names,
            planned: s.planned,
            actual: s.actual,
            velocity: s.velocity,
            effort: s.effort,
        };
        Self::json(&self.channels.joint_states, ns, &msg)?;
        let joints = (0..n)
            .map(|k| JointState {
                name: s.names[k].clone(),
                position: Some(s.actual[k]),
                velocity: Some(s.velocity[k]),
                acceleration: None,
                effort: Some(s.effort[k]),
            })
            .collect();
        let actual = JointStates {
            timestamp: Some(timestamp(ns)),
            joints,
        };
        self.channels.joint_states_actual.log_with_time(&actual, ns);
        self.after_log(ns)
    }

    /// `/tracking_error`: per-joint and grasp-frame tracking errors.
    pub fn log_tracking(&mut self, time_s: f64, s: &TrackingSample<'_>) -> Result<(), RecordError> {
        if s.joint_error.len() != s.names.len() {
            return Err(RecordError::Input(format!(
                "tracking error: {} names but {} joint errors",
                s.names.len(),
                s.joint_error.len()
            )));
        }
        let ns = self.stamp(&[topic::TRACKING_ERROR], time_s)?;
        let e = &s.position_error;
        let msg = js::TrackingErrorMsg {
            timestamp: Time::from_ns(ns),
            name: s.names,
            joint_error: s.joint_error,
            max_abs_joint_error: s.joint_error.iter().fold(0.0, |m, x| x.abs().max(m)),
            grasp_frame: s.grasp_frame,
            position_error: Xyz {
                x: e.x,
                y: e.y,
                z: e.z,
            },
            position_error_norm: e.norm(),
            orientation_error: s.orientation_error_rad,
        };
        Self::json(&self.channels.tracking_error, ns, &msg)?;
        self.after_log(ns)
    }

    /// A contact event: `/contacts` (JSON), a marker on `/contacts/markers`, a line on `/log`.
    pub fn log_contact(&mut self, time_s: f64, c: &ContactEvent) -> Result<(), RecordError> {
        let ns = self.stamp(
            &[topic::CONTACTS, topic::CONTACT_MARKERS, topic::LOG],
            time_s,
        )?;
        let index = self.contacts;
        let msg = js::ContactMsg {
            timestamp: Time::from_ns(ns),
            index,
            step: &c.step,
            sim_step: c.sim_step,
            time_s,
            link: &c.link,
            other: &c.other,
            depth: c.depth,
            point: Xyz {
                x: c.point.x,
                y: c.point.y,
                z: c.point.z,
            },
        };
        Self::json(&self.channels.contacts, ns, &msg)?;
        let marker = SceneUpdate {
            deletions: vec![],
            entities: vec![scene::contact_entity(index, &c.point, timestamp(ns))],
        };
        self.channels.contact_markers.log_with_time(&marker, ns);
        self.line(
            ns,
            log::Level::Warning,
            format!(
                "contact #{index} in step {}: {} with {}, depth {:.2} mm at ({:.3}, {:.3}, {:.3}) m",
                c.step,
                c.link,
                c.other,
                c.depth * 1e3,
                c.point.x,
                c.point.y,
                c.point.z
            ),
        );
        self.contacts += 1;
        self.after_log(ns)
    }

    /// `/climb/step`: marks a step's start or end (with its verdict), and a line on `/log`.
    pub fn log_climb_step(&mut self, time_s: f64, e: &ClimbStepEvent) -> Result<(), RecordError> {
        let ns = self.stamp(&[topic::CLIMB_STEP, topic::LOG], time_s)?;
        let phase = match e.phase {
            StepPhase::Start => "start",
            StepPhase::End => "end",
        };
        let msg = js::ClimbStepMsg {
            timestamp: Time::from_ns(ns),
            step: &e.step,
            index: e.index,
            phase,
            gait: &e.gait,
            verdict: e.verdict.as_deref(),
        };
        Self::json(&self.channels.climb_step, ns, &msg)?;
        let verdict = e.verdict.as_deref().map(|v| format!(": {v}"));
        self.line(
            ns,
            log::Level::Info,
            format!(
                "step {} ({}) {phase}{}",
                e.step,
                e.gait,
                verdict.unwrap_or_default()
            ),
        );
        self.after_log(ns)
    }

    /// `/verdict`: `{"timestamp", "verdict": <verdict>}`, and a line on `/log`. The verdict's
    /// boolean `pass`, when present, sets the line's level.
    pub fn log_verdict(
        &mut self,
        time_s: f64,
        verdict: &serde_json::Value,
    ) -> Result<(), RecordError> {
        let ns = self.stamp(&[topic::VERDICT, topic::LOG], time_s)?;
        let msg = js::VerdictMsg {
            timestamp: Time::from_ns(ns),
            verdict,
        };
        Self::json(&self.channels.verdict, ns, &msg)?;
        let (level, text) = match verdict.get("pass").and_then(|p| p.as_bool()) {
            Some(true) => (log::Level::Info, "verdict: PASS"),
            Some(false) => (log::Level::Error, "verdict: FAIL"),
            None => (log::Level::Info, "verdict"),
        };
        self.line(ns, level, text.to_string());
        self.after_log(ns)
    }

    /// A free line on `/log`.
    pub fn log_message(
        &mut self,
        time_s: f64,
        level: log::Level,
        text: &str,
    ) -> Result<(), RecordError> {
        let ns = self.stamp(&[topic::LOG], time_s)?;
        self.line(ns, level, text.to_string());
        self.after_log(ns)
    }

    /// An attachment (e.g. the URDF, the world TOML, the plan JSON), stamped at time 0.
    pub fn attach(&mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), RecordError> {
        let Some(h) = &self.handle else {
            return Ok(());
        };
        h.attach(&McapAttachment {
            log_time: SIM_EPOCH_NS,
            create_time: SIM_EPOCH_NS,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(data),
        })?;
        Ok(())
    }

    /// Writes the end record with `status`, closes the MCAP (summary, footer) and syncs.
    fn close(&mut self, status: &str) -> Result<(), RecordError> {
        let Some(handle) = self.handle.take() else {
            return Ok(());
        };
        let end = BTreeMap::from([
            ("status".to_string(), status.to_string()),
            ("contacts".to_string(), self.contacts.to_string()),
        ]);
        handle.write_metadata(END_META_NAME, end)?;
        let file = handle.close()?.into_inner().map_err(|e| RecordError::Io {
            path: self.partial.clone(),
            error: e.into_error(),
        })?;
        file.sync_all().map_err(|error| RecordError::Io {
            path: self.partial.clone(),
            error,
        })
    }

    /// Closes the recording and renames it to its target path. If the interrupt flag is set,
    /// keeps it as partial instead and returns [`RecordError::Interrupted`].
    pub fn finish(mut self) -> Result<PathBuf, RecordError> {
        if self.interrupted() {
            return Err(RecordError::Interrupted {
                partial: self.abandon_in_place(),
            });
        }
        self.close(STATUS_COMPLETE)?;
        std::fs::rename(&self.partial, &self.target).map_err(|error| RecordError::Io {
            path: self.target.clone(),
            error,
        })?;
        Ok(self.target.clone())
    }

    /// Closes the recording as `<name>.partial.mcap` (for a failed or interrupted run) and
    /// returns its path. The file is readable; if closing fails it is still readable up to
    /// the last flushed chunk.
    pub fn abandon(mut self) -> PathBuf {
        self.abandon_in_place()
    }

    fn abandon_in_place(&mut self) -> PathBuf {
        // Best effort: a failure here leaves the file readable up to the last flushed chunk.
        let _ = self.close("abandoned");
        self.partial.clone()
    }
}

/// Dropping an unfinished recorder (error path, panic) behaves like [`Recorder::abandon`].
impl Drop for Recorder {
    fn drop(&mut self) {
        self.abandon_in_place();
    }
}
