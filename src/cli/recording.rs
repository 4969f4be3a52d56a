//! The MCAP recording of a `verify` run: what the simulation produces, mapped onto the
//! `record` module's topics. One recording for all steps; step k's time follows step k−1's.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result};
use nalgebra::{Isometry3, Point3};

use trussclimb::planfile::PlanStep;
use trussclimb::record::{
    ClimbStepEvent, ContactEvent, FramePose, JointSample, LinkGeometry, LinkShape, PlanTrees,
    Recorder, RecordingMeta, ShapeKind, StepPhase, TrackingSample,
};
use trussclimb::robot::Robot;
use trussclimb::robot::capsule::Shape;
use trussclimb::sim::contacts::Other;
use trussclimb::sim::verify::StepFrame;
use trussclimb::world::{Gripper, World};

pub struct Recording {
    rec: Option<Recorder>,
    /// Time offset of the current step in the recording (s).
    pub offset: f64,
    joint_names: Vec<String>,
    error: Option<anyhow::Error>,
    /// The Bi-RRT trees (start, goal) of each planned step, by step id (`--record-trees`).
    pub trees: std::collections::HashMap<String, Trees>,
}

/// A step's two trees as world segments of the swinging gripper's path.
pub type Trees = [Vec<(Point3<f64>, Point3<f64>)>; 2];

fn link_geometry(robot: &Robot) -> Vec<LinkGeometry> {
    robot
        .links
        .iter()
        .map(|l| LinkGeometry {
            name: l.name.clone(),
            shapes: l
                .shapes
                .iter()
                .map(|(s, o)| LinkShape {
                    kind: match s {
                        Shape::Box { half } => ShapeKind::Box { size: half * 2.0 },
                        Shape::Cylinder { radius, length } => ShapeKind::Cylinder {
                            radius: *radius,
                            length: *length,
                        },
                        Shape::Sphere { radius } => ShapeKind::Sphere { radius: *radius },
                        Shape::Mesh(m) => ShapeKind::Triangles {
                            points: m.hull.clone(),
                            triangles: m.hull_triangles.clone(),
                        },
                    },
                    origin: *o,
                })
                .collect(),
        })
        .collect()
}

impl Recording {
    /// Opens the recording and writes the static topics and attachments.
    pub fn create(
        path: &Path,
        world: &World,
        robot: &Robot,
        plan_json: &str,
        seed: u64,
        steps: &[String],
        interrupt: Arc<AtomicBool>,
    ) -> Result<Recording> {
        let meta = RecordingMeta {
            command_line: std::env::args().collect::<Vec<_>>().join(" "),
            seed,
            world: world.path.clone(),
            robot: robot.name.clone(),
            steps: steps.to_vec(),
        };
        let mut rec = Recorder::create(path, &meta)
            .with_context(|| format!("cannot record to {}", path.display()))?;
        rec.set_interrupt(interrupt);
        rec.log_truss(&world.poles)?;
        rec.log_robot_description(&robot.urdf_text)?;
        rec.log_robot_geometry(&link_geometry(robot))?;
        rec.attach("robot.urdf", "application/xml", robot.urdf_text.as_bytes())?;
        rec.attach("world.toml", "application/toml", world.text.as_bytes())?;
        rec.attach("plan.json", "application/json", plan_json.as_bytes())?;
        Ok(Recording {
            rec: Some(rec),
            offset: 0.0,
            joint_names: robot.joints.iter().map(|j| j.name.clone()).collect(),
            error: None,
            trees: Default::default(),
        })
    }

    /// A recording that writes nothing: a suite case without `--record-dir`.
    pub fn disabled(robot: &Robot) -> Recording {
        Recording {
            rec: None,
            offset: 0.0,
            joint_names: robot.joints.iter().map(|j| j.name.clone()).collect(),
            error: None,
            trees: Default::default(),
        }
    }

    /// Closes the recording and deletes its file: a suite case that passed is recorded only
    /// with `--record-all`, and the file never had its final name.
    pub fn discard(mut self) -> Result<()> {
        if let Some(rec) = self.rec.take() {
            let partial = rec.abandon();
            std::fs::remove_file(&partial)
                .with_context(|| format!("cannot remove {}", partial.display()))?;
        }
        Ok(())
    }

    fn with(
        &mut self,
        f: impl FnOnce(&mut Recorder) -> Result<(), trussclimb::record::RecordError>,
    ) {
        if self.error.is_some() {
            return;
        }
        if let Some(r) = self.rec.as_mut()
            && let Err(e) = f(r)
        {
            self.error = Some(anyhow::Error::new(e));
        }
    }

    /// Whether recording stopped (Ctrl-C or a write error).
    pub fn failed(&self) -> bool {
        self.error.is_some()
    }

    /// Marks a step's start on `/climb/step` and shows its planned swing path.
    pub fn step_start(&mut self, index: usize, step: &PlanStep, gait: &str, path: &[Point3<f64>]) {
        let t = self.offset;
        let trees = self.trees.remove(&step.id);
        let view = trees.as_ref().map(|[a, b]| PlanTrees { start: a, goal: b });
        self.with(|r| r.log_plan_path(t, path, view));
        let ev = ClimbStepEvent {
            step: step.id.clone(),
            index,
            phase: StepPhase::Start,
            gait: gait.into(),
            verdict: None,
        };
        self.with(|r| r.log_climb_step(t, &ev));
    }

    pub fn step_end(
        &mut self,
        index: usize,
        step: &PlanStep,
        gait: &str,
        pass: bool,
        duration: f64,
    ) {
        self.offset += duration;
        let t = self.offset;
        let ev = ClimbStepEvent {
            step: step.id.clone(),
            index,
            phase: StepPhase::End,
            gait: gait.into(),
            verdict: Some(if pass { "PASS" } else { "FAIL" }.into()),
        };
        self.with(|r| r.log_climb_step(t, &ev));
    }

    /// Logs one physics step (tf, joints and tracking at the recorder's rate; every contact).
    pub fn frame(
        &mut self,
        f: &StepFrame,
        step_id: &str,
        sim_step: u64,
        robot: &Robot,
        base: Gripper,
        base_frame: &Isometry3<f64>,
    ) {
        let t = self.offset + f.time;
        let due = self.rec.as_ref().is_some_and(|r| r.tf_due(t));
        if due {
            let names = self.joint_names.clone();
            let link_names = f.link_names();
            let link_poses = f.link_poses();
            let frames: Vec<FramePose> = link_names
                .iter()
                .zip(&link_poses)
                .map(|(n, p)| FramePose {
                    parent: "world",
                    child: n.as_str(),
                    pose: *p,
                })
                .collect();
            self.with(|r| r.log_tf(t, &frames));
            let (qd, effort) = (f.qd(), f.effort());
            let js = JointSample {
                names: &names,
                planned: f.q_planned,
                actual: f.q,
                velocity: &qd,
                effort: &effort,
            };
            self.with(|r| r.log_joint_states(t, &js));
            let err: Vec<f64> = f.q_planned.iter().zip(f.q).map(|(a, b)| a - b).collect();
            let swing = base.other().grasp_link();
            let planned = base_frame * robot.swing_pose(base, f.q_planned);
            let actual = link_names
                .iter()
                .position(|n| n == swing)
                .map(|i| link_poses[i])
                .unwrap_or(planned);
            let ts = TrackingSample {
                names: &names,
                joint_error: &err,
                grasp_frame: swing,
                position_error: actual.translation.vector - planned.translation.vector,
                orientation_error_rad: actual.rotation.angle_to(&planned.rotation),
            };
            self.with(|r| r.log_tracking(t, &ts));
        }
        for c in f.contacts {
            let ev = ContactEvent {
                step: step_id.into(),
                sim_step,
                link: c.link.clone(),
                other: match &c.other {
                    Other::Pole(id) => format!("pole {id}"),
                    Other::Link(l) => format!("link {l}"),
                },
                depth: c.depth,
                point: c.point,
            };
            self.with(|r| r.log_contact(t, &ev));
        }
    }

    /// Writes the verdict and closes the file (renamed into place), or keeps the partial one.
    pub fn finish(mut self, verdict: &serde_json::Value) -> Result<std::path::PathBuf> {
        let t = self.offset;
        self.with(|r| r.log_verdict(t, verdict));
        let rec = self.rec.take().context("recording already closed")?;
        if let Some(e) = self.error.take() {
            let partial = rec.abandon();
            return Err(e.context(format!(
                "recording stopped; partial recording kept at {}",
                partial.display()
            )));
        }
        Ok(rec.finish()?)
    }
}
