//! The page's data thinned to what the eye needs: plotted series at most
//! [`MAX_PLOT_POINTS`] points (every k-th message), the 3D replay at [`REPLAY_RATE_HZ`], contacts
//! merged into runs per link and other side. Numbers are rounded to the digits a person reads.

use std::collections::HashMap;

use serde::Serialize;

use super::clearance::ClearanceModel;
use super::decode::{Body, ContactMsg, Pose7};
use crate::record::TF_PERIOD_S;

/// At most this many points per plotted series: a plot a page wide shows no more.
pub const MAX_PLOT_POINTS: usize = 2000;
/// The 3D replay's pose rate (Hz): the page interpolates between samples.
pub const REPLAY_RATE_HZ: f64 = 25.0;
/// At most this many pose samples in the 3D replay (a long recording gets a lower rate).
pub const MAX_REPLAY_SAMPLES: usize = 3000;
/// Contacts of one (step, link, other) pair closer than this in time are one contact run.
pub const CONTACT_RUN_GAP_S: f64 = 0.05;
/// At most this many contact runs are listed (a summary line says how many were left out).
pub const MAX_CONTACT_RUNS: usize = 500;

/// The stride that keeps at most `max` of `n` samples (every stride-th, from the first).
pub fn stride(n: usize, max: usize) -> usize {
    n.div_ceil(max.max(1)).max(1)
}

/// Rounds to `decimals` decimal places, so that the JSON holds only the digits shown.
fn round(x: f64, decimals: i32) -> f64 {
    let s = 10f64.powi(decimals);
    (x * s).round() / s
}

/// Rounds a time to the millisecond (the recording's times are whole physics steps).
pub fn round3(x: f64) -> f64 {
    round(x, 3)
}

/// Rounds to 0.1 mm (a pose's or a point's coordinates, m) or 1e-4 (a quaternion's).
pub fn round4(x: f64) -> f64 {
    round(x, 4)
}

/// Rounds to 4 significant digits (errors span decades: 1e-6 to 1e-1).
fn sig4(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let d = 3 - x.abs().log10().floor() as i32;
    round(x, d)
}

/// The 3D replay's link poses: `pose[k]` holds link `frames[k]`'s poses, 7 numbers per time.
#[derive(Debug, Default, Serialize)]
pub struct Replay {
    pub t: Vec<f64>,
    pub frames: Vec<String>,
    pub pose: Vec<Vec<f64>>,
    pub stride: usize,
}

/// Series sampled on one time base `t`.
#[derive(Debug, Default, Serialize)]
pub struct Series {
    pub t: Vec<f64>,
    /// (label, values); `null` where a value is missing.
    pub series: Vec<(String, Vec<Option<f64>>)>,
    /// Every `stride`-th recorded message is kept.
    pub stride: usize,
    /// Messages recorded on the series' topic.
    pub recorded: usize,
}

/// A run of contacts of one link with one other side.
#[derive(Debug, Clone, Serialize)]
pub struct ContactRun {
    /// `/contacts` index of its first contact.
    pub index: u64,
    pub step: String,
    pub link: String,
    pub other: String,
    pub t0: f64,
    pub t1: f64,
    /// Contact messages in the run.
    pub count: usize,
    pub max_depth: f64,
    /// The point of its deepest contact (world, m; the last of equal depths), as the
    /// verdict's contact has it: where the marker is drawn.
    pub point: [f64; 3],
}

/// The recorded `/tf` samples: (time, every `world` → frame pose).
pub type TfSamples = [(f64, HashMap<String, Pose7>)];

/// The link poses of every stride-th `/tf` sample, for the links that have solids.
pub fn replay(tf: &TfSamples, links: &[Body]) -> Replay {
    let rate_stride = (1.0 / (REPLAY_RATE_HZ * TF_PERIOD_S)).round().max(1.0) as usize;
    let k = stride(tf.len(), MAX_REPLAY_SAMPLES).max(rate_stride);
    let kept: Vec<_> = tf.iter().step_by(k).collect();
    let frames: Vec<String> = links.iter().map(|b| b.id.clone()).collect();
    let pose = frames
        .iter()
        .map(|f| {
            let mut last = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
            let mut out = Vec::with_capacity(7 * kept.len());
            for (_, poses) in &kept {
                // A frame missing from a sample keeps its previous pose.
                last = poses.get(f).copied().unwrap_or(last);
                out.extend(last.iter().map(|v| round(*v, 4)));
            }
            out
        })
        .collect();
    Replay {
        t: kept.iter().map(|(t, _)| round(*t, 3)).collect(),
        frames,
        pose,
        stride: k,
    }
}

/// Minimum clearance to the truss (overall and per link) at every stride-th `/tf` sample.
pub fn clearance(tf: &TfSamples, truss: &[Body], robot: &[Body]) -> Series {
    let model = ClearanceModel::new(truss, robot);
    let names = model.link_names();
    let k = stride(tf.len(), MAX_PLOT_POINTS);
    let mut t = Vec::new();
    let mut min = Vec::new();
    let mut per: Vec<Vec<Option<f64>>> = vec![Vec::new(); names.len()];
    for (time, poses) in tf.iter().step_by(k) {
        let c = model.per_link(&|f: &str| poses.get(f).copied());
        t.push(round(*time, 3));
        let m = c.iter().flatten().copied().reduce(f64::min);
        min.push(m.map(|v| round(v, 5)));
        for (s, v) in per.iter_mut().zip(c) {
            s.push(v.map(|v| round(v, 5)));
        }
    }
    let mut series = vec![("min".to_string(), min)];
    series.extend(names.into_iter().zip(per));
    Series {
        t,
        series,
        stride: k,
        recorded: tf.len(),
    }
}

/// Planned and actual position of every joint at every stride-th `/joint_states` message.
pub fn joints(names: &[String], samples: &[(f64, Vec<f64>, Vec<f64>)]) -> Series {
    let k = stride(samples.len(), MAX_PLOT_POINTS);
    let kept: Vec<_> = samples.iter().step_by(k).collect();
    let mut series = Vec::new();
    for (j, name) in names.iter().enumerate() {
        for (label, pick) in [("planned", 1), ("actual", 2)] {
            let values = kept
                .iter()
                .map(|s| {
                    let v = if pick == 1 { &s.1 } else { &s.2 };
                    v.get(j).map(|x| round(*x, 4))
                })
                .collect();
            series.push((format!("{name} {label}"), values));
        }
    }
    Series {
        t: kept.iter().map(|s| round(s.0, 3)).collect(),
        series,
        stride: k,
        recorded: samples.len(),
    }
}

/// The tracking errors of every stride-th `/tracking_error` message.
pub fn tracking(samples: &[(f64, [f64; 3])]) -> Series {
    let k = stride(samples.len(), MAX_PLOT_POINTS);
    let kept: Vec<_> = samples.iter().step_by(k).collect();
    let labels = [
        "largest joint error (rad)",
        "grasp position error (m)",
        "grasp orientation error (rad)",
    ];
    let series = labels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            (
                l.to_string(),
                kept.iter().map(|s| Some(sig4(s.1[i]))).collect(),
            )
        })
        .collect();
    Series {
        t: kept.iter().map(|s| round(s.0, 3)).collect(),
        series,
        stride: k,
        recorded: samples.len(),
    }
}

/// Contacts merged into runs: one per step, link and other side, split where the pair went
/// [`CONTACT_RUN_GAP_S`] without a contact; at most [`MAX_CONTACT_RUNS`], by start time.
/// A run's point is its deepest contact's.
pub fn contact_runs(contacts: &[ContactMsg]) -> Vec<ContactRun> {
    let mut runs: Vec<ContactRun> = Vec::new();
    let mut open: HashMap<(&str, &str, &str), usize> = HashMap::new();
    for c in contacts {
        let key = (c.step.as_str(), c.link.as_str(), c.other.as_str());
        if let Some(&i) = open.get(&key)
            && c.time_s - runs[i].t1 <= CONTACT_RUN_GAP_S
        {
            let r = &mut runs[i];
            r.t1 = c.time_s;
            r.count += 1;
            if c.depth >= r.max_depth {
                r.max_depth = c.depth;
                r.point = [c.point.x, c.point.y, c.point.z].map(round4);
            }
            continue;
        }
        open.insert(key, runs.len());
        runs.push(ContactRun {
            index: c.index,
            step: c.step.clone(),
            link: c.link.clone(),
            other: c.other.clone(),
            t0: c.time_s,
            t1: c.time_s,
            count: 1,
            max_depth: c.depth,
            point: [c.point.x, c.point.y, c.point.z].map(round4),
        });
    }
    runs.truncate(MAX_CONTACT_RUNS);
    runs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stride_keeps_at_most_max_samples_and_every_sample_below_it() {
        assert_eq!(stride(0, 2000), 1);
        assert_eq!(stride(1500, 2000), 1);
        assert_eq!(stride(2000, 2000), 1);
        assert_eq!(stride(2001, 2000), 2);
        assert_eq!(3001usize.div_ceil(stride(3001, 2000)), 1501);
    }

    #[test]
    fn rounding_keeps_the_digits_a_person_reads() {
        assert_eq!(round(1.234_567, 4), 1.2346);
        assert_eq!(sig4(0.000_123_456), 0.000_123_5);
        assert_eq!(sig4(0.0), 0.0);
    }

    fn contact(index: u64, t: f64, link: &str) -> ContactMsg {
        ContactMsg {
            index,
            step: "S1".into(),
            time_s: t,
            link: link.into(),
            other: "pole B".into(),
            depth: 0.001 * index as f64,
            point: super::super::decode::Xyz {
                x: 1.0,
                y: 2.0,
                z: index as f64,
            },
        }
    }

    #[test]
    fn contacts_of_one_pair_close_in_time_are_one_run_at_the_deepest_point() {
        let c = [
            contact(0, 1.000, "m3"),
            contact(1, 1.001, "m3"),
            contact(2, 1.001, "m4"),
            contact(3, 1.020, "m3"),
            contact(4, 2.000, "m3"),
        ];
        let runs = contact_runs(&c);
        let summary: Vec<_> = runs
            .iter()
            .map(|r| (r.index, r.link.as_str(), r.count, r.t0, r.t1, r.point[2]))
            .collect();
        assert_eq!(
            summary,
            vec![
                (0, "m3", 3, 1.0, 1.02, 3.0),
                (2, "m4", 1, 1.001, 1.001, 2.0),
                (4, "m3", 1, 2.0, 2.0, 4.0),
            ]
        );
        assert_eq!(runs[0].max_depth, 0.003);
    }
}
