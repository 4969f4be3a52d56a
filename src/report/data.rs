//! Everything a report page shows, read from a recording in one pass ([`Collected`]) and then
//! thinned to what the eye needs ([`ReportData`], serialised as the page's JSON).

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use serde::Serialize;

use super::decode::{self, Body, ContactMsg, Pose7};
use super::series::{self, ContactRun, Replay, Series, round3, round4};
use crate::record::{
    RecordError, RecordedMessage, ReplaySummary, read_recording, sim_time_s, topic,
};

/// What one pass over the recording collects, at full rate.
#[derive(Default)]
struct Collected {
    truss: Vec<Body>,
    robot: Vec<Body>,
    /// (time, every `world` → frame pose).
    tf: Vec<(f64, HashMap<String, Pose7>)>,
    paths: Vec<Path3>,
    joint_names: Vec<String>,
    joints: Vec<(f64, Vec<f64>, Vec<f64>)>,
    tracking: Vec<(f64, [f64; 3])>,
    contacts: Vec<ContactMsg>,
    steps: Vec<StepSpan>,
    verdict: Option<serde_json::Value>,
}

/// The planned path of the swinging grasp frame from time `t` on.
#[derive(Debug, Clone, Serialize)]
pub struct Path3 {
    pub t: f64,
    pub points: Vec<[f64; 3]>,
}

/// A step's span on the recording's time line.
#[derive(Debug, Clone, Serialize)]
pub struct StepSpan {
    pub id: String,
    pub index: u64,
    pub gait: String,
    pub start: f64,
    /// `None` when the recording stops before the step ended.
    pub end: Option<f64>,
    pub verdict: Option<String>,
}

impl Collected {
    fn apply(&mut self, m: RecordedMessage<'_>) -> Result<(), String> {
        let (t, d, name) = (sim_time_s(m.log_time_ns), m.data, m.topic);
        match name {
            topic::TRUSS => self.truss = decode::bodies(name, d)?,
            topic::ROBOT => self.robot = decode::bodies(name, d)?,
            topic::TF => self
                .tf
                .push((t, decode::transforms(name, d)?.into_iter().collect())),
            topic::PLAN_PATH => {
                if let Some(points) = decode::path(name, d)? {
                    let points = points.iter().map(|p| p.map(round4)).collect();
                    self.paths.push(Path3 { t, points });
                }
            }
            topic::JOINT_STATES => {
                let j = decode::joint_states(name, d)?;
                if self.joint_names.is_empty() {
                    self.joint_names = j.name;
                } else if j.name != self.joint_names {
                    return Err(format!("{name} at {t:.3} s: the joint names changed"));
                }
                self.joints.push((t, j.planned, j.actual));
            }
            topic::TRACKING_ERROR => {
                let e = decode::tracking(name, d)?;
                let v = [
                    e.max_abs_joint_error,
                    e.position_error_norm,
                    e.orientation_error,
                ];
                self.tracking.push((t, v));
            }
            topic::CONTACTS => self.contacts.push(decode::contact(name, d)?),
            topic::CLIMB_STEP => self.step_event(t, decode::climb_step(name, d)?),
            topic::VERDICT => self.verdict = Some(decode::verdict(name, d)?),
            _ => {}
        }
        Ok(())
    }

    fn step_event(&mut self, t: f64, e: decode::ClimbStepMsg) {
        if e.phase == "start" {
            self.steps.push(StepSpan {
                id: e.step,
                index: e.index,
                gait: e.gait,
                start: round3(t),
                end: None,
                verdict: None,
            });
        } else if let Some(s) = self.steps.iter_mut().rev().find(|s| s.id == e.step) {
            s.end = Some(round3(t));
            s.verdict = e.verdict;
        }
    }
}

/// The page's data (its JSON): see docs/report.md.
#[derive(Debug, Serialize)]
pub struct ReportData {
    pub source: String,
    pub complete: bool,
    pub truncated: bool,
    pub stopped_by: Option<String>,
    pub metadata: BTreeMap<String, String>,
    pub verdict: Option<serde_json::Value>,
    /// The last log time of the recording (s).
    pub t_end: f64,
    pub steps: Vec<StepSpan>,
    pub truss: Vec<Body>,
    pub links: Vec<Body>,
    pub replay: Replay,
    pub paths: Vec<Path3>,
    pub contacts: Vec<ContactRun>,
    pub contact_messages: usize,
    /// Minimum clearance to the truss: `min`, then one series per link.
    pub clearance: Series,
    /// Per joint: `<joint> planned` and `<joint> actual` (rad).
    pub joints: Series,
    /// Largest joint error (rad), grasp position error (m), grasp orientation error (rad).
    pub tracking: Series,
}

/// Reads `path` and gathers the page's data. A cut recording yields what it holds up to its
/// last complete chunk (`truncated`), as `trussclimb replay` reads it.
pub fn report_data(path: &Path) -> Result<ReportData, RecordError> {
    let bytes = std::fs::read(path).map_err(|error| RecordError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    let mut c = Collected::default();
    let summary = read_recording(&bytes, path, |m| c.apply(m))?;
    Ok(thin(c, &summary))
}

fn thin(c: Collected, s: &ReplaySummary) -> ReportData {
    let clearance = series::clearance(&c.tf, &c.truss, &c.robot);
    let joints = series::joints(&c.joint_names, &c.joints);
    let tracking = series::tracking(&c.tracking);
    let links: Vec<Body> = c
        .robot
        .iter()
        .filter(|b| !b.solids.is_empty())
        .cloned()
        .collect();
    let (contacts, contact_messages) = (series::contact_runs(&c.contacts), c.contacts.len());
    let t_end = round3(s.topics.iter().map(|t| t.last_time_s).fold(0.0, f64::max));
    ReportData {
        source: s
            .path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into()),
        complete: s.complete && !s.truncated,
        truncated: s.truncated,
        stopped_by: s.stopped_by.clone(),
        metadata: s.metadata.get("trussclimb").cloned().unwrap_or_default(),
        verdict: c.verdict.clone(),
        t_end,
        steps: c.steps.clone(),
        replay: series::replay(&c.tf, &links),
        truss: c.truss,
        links,
        paths: c.paths,
        contacts,
        contact_messages,
        clearance,
        joints,
        tracking,
    }
}
