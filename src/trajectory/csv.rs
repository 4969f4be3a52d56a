//! CSV trajectories: a header `time,<joint names…>`, then one row per point: the time in
//! seconds and one position per joint, in radians or degrees (`--units`).

use super::{Point, Trajectory, TrajectoryError, Units, bad};
use crate::planfile::PlanStep;

/// Reads a CSV trajectory; positions in `units` are returned in radians.
pub fn read(text: &str, units: Units) -> Result<Trajectory, TrajectoryError> {
    let mut reader = ::csv::ReaderBuilder::new()
        .trim(::csv::Trim::All)
        .from_reader(text.as_bytes());
    let header = reader
        .headers()
        .map_err(|e| bad(format!("line 1: not a CSV header: {e}")))?
        .clone();
    if header.get(0) != Some("time") {
        return Err(bad(format!(
            "line 1: the header must start with `time`, then the joint names (found `{}`)",
            header.get(0).unwrap_or("")
        )));
    }
    let joint_names: Vec<String> = header.iter().skip(1).map(str::to_string).collect();
    let mut points = Vec::new();
    for record in reader.records() {
        let record = record.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line());
            bad(format!("line {line}: {e}"))
        })?;
        let line = record.position().map_or(0, |p| p.line());
        let field = |k: usize| -> Result<f64, TrajectoryError> {
            let cell = record.get(k).unwrap_or("");
            cell.parse::<f64>().map_err(|_| {
                let column = header.get(k).unwrap_or("?");
                bad(format!(
                    "line {line}: `{cell}` in column `{column}` is not a number"
                ))
            })
        };
        let t = field(0)?;
        let q = (1..record.len())
            .map(|k| field(k).map(|v| to_rad(v, units)))
            .collect::<Result<Vec<f64>, _>>()?;
        points.push(Point {
            t,
            q,
            place: format!("line {line}"),
        });
    }
    Ok(Trajectory {
        joint_names,
        points,
        origin: None,
    })
}

fn to_rad(v: f64, units: Units) -> f64 {
    match units {
        Units::Rad => v,
        Units::Deg => v.to_radians(),
    }
}

/// The step as CSV, every number in Rust's shortest form that reads back to the same `f64`
/// (so a plan written in radians reads back bit for bit).
pub fn write(step: &PlanStep, units: Units) -> String {
    let mut out = String::from("time");
    for n in &step.joint_names {
        out.push(',');
        out.push_str(n);
    }
    out.push('\n');
    for s in &step.samples {
        out.push_str(&s.t.to_string());
        for q in &s.q {
            out.push(',');
            let v = match units {
                Units::Rad => *q,
                Units::Deg => q.to_degrees(),
            };
            out.push_str(&v.to_string());
        }
        out.push('\n');
    }
    out
}
