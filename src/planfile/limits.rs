//! A plan held to the robot's rate limits: every joint's velocity against its URDF velocity
//! limit and its acceleration against the acceleration limit, by finite differences in the
//! discrete model the planner times its plans in (`plan::timing`, docs/plan-format.md): the
//! velocity is constant on a segment, `v_i = (q_{i+1} − q_i)/(t_{i+1} − t_i)`, and the
//! acceleration at sample `i` is the change of velocity over the time between the middles of
//! its two segments, `a_i = (v_i − v_{i−1}) / ((Δt_{i−1} + Δt_i)/2)`, at rest before the
//! first sample and after the last.

use super::Sample;
use serde::Serialize;

/// Relative tolerance of the check: a value counts as over its limit when it exceeds the
/// limit by more than this fraction. It absorbs the rounding of re-written plans (times
/// rounded to whole nanoseconds in ROS formats, positions printed in degrees), which moves
/// the finite differences of a plan timed exactly at its limits by up to ~1e-6 of the limit
/// at its shortest segments; physically it is nothing (0.006°/s of a 60°/s limit).
pub const RATE_TOLERANCE: f64 = 1e-4;

/// Which rate of a joint went over its limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rate {
    Velocity,
    Acceleration,
}

impl Rate {
    pub fn name(self) -> &'static str {
        match self {
            Rate::Velocity => "velocity",
            Rate::Acceleration => "acceleration",
        }
    }
}

/// One joint's rate over its limit: where it first goes over and its worst value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RateViolation {
    pub joint: String,
    pub rate: Rate,
    /// rad/s or rad/s².
    pub limit: f64,
    /// The first sample (acceleration) or segment start (velocity) over the limit: its time,
    /// seconds from the first sample, and the value there (signed).
    pub first_time: f64,
    pub first_value: f64,
    /// The largest magnitude over the plan, and where.
    pub max_abs_value: f64,
    pub max_time: f64,
    /// How many segments (velocity) or samples (acceleration) are over the limit.
    pub count: usize,
}

/// The per-joint limits a plan is held to, one entry per joint in plan order.
pub struct RateLimits<'a> {
    pub names: &'a [String],
    /// URDF velocity limits, rad/s.
    pub velocity: &'a [f64],
    /// Acceleration limit, rad/s² (the same for every joint).
    pub acceleration: f64,
}

/// Every joint's velocity and acceleration violations of `samples` (at most one entry per
/// joint and rate), in joint order, velocity first. Samples must have one value per joint
/// and strictly increasing times (as `verify` requires of any plan). The accelerations are
/// those at the samples where the motion changes velocity ([`corners`]).
pub fn rate_violations(samples: &[Sample], limits: &RateLimits) -> Vec<RateViolation> {
    let t0 = samples.first().map_or(0.0, |s| s.t);
    let points: Vec<&Sample> = corners(samples, limits.velocity)
        .into_iter()
        .map(|i| &samples[i])
        .collect();
    // Segment start times and durations.
    let segments: Vec<(f64, f64)> = points
        .windows(2)
        .map(|w| (w[0].t - t0, w[1].t - w[0].t))
        .collect();
    let mut out = Vec::new();
    for (j, name) in limits.names.iter().enumerate() {
        let v: Vec<f64> = points
            .windows(2)
            .map(|w| (w[1].q[j] - w[0].q[j]) / (w[1].t - w[0].t))
            .collect();
        let velocity = segments.iter().zip(&v).map(|((t, _), v)| (*t, *v));
        out.extend(worst(name, Rate::Velocity, limits.velocity[j], velocity));
        // At rest before the first sample and after the last (a zero-length rest segment);
        // a single sample does not move.
        let n = points.len();
        let accel = (0..n).filter(|_| n > 1).map(|i| {
            let (v_before, dt_before) = match i {
                0 => (0.0, 0.0),
                _ => (v[i - 1], segments[i - 1].1),
            };
            let (v_after, dt_after) = match segments.get(i) {
                Some(s) => (v[i], s.1),
                None => (0.0, 0.0),
            };
            (
                points[i].t - t0,
                (v_after - v_before) / ((dt_before + dt_after) / 2.0),
            )
        });
        out.extend(worst(name, Rate::Acceleration, limits.acceleration, accel));
    }
    out
}

/// Largest change of a joint's velocity, as a fraction of its velocity limit, at a sample
/// that still counts as no change of motion (rounding of an interpolated sample is ~1e-13).
const SAME_VELOCITY: f64 = 1e-9;

/// Indices of the first and last samples and of those where the motion changes velocity. A
/// sample on the straight line in time and joint space between its neighbours (every joint's
/// velocity the same before and after it) is no change of motion; leaving it out makes the
/// accelerations independent of how finely a constant-velocity motion is sampled, so an
/// imported trajectory is judged the same before and after it is densified.
pub fn corners(samples: &[Sample], vmax: &[f64]) -> Vec<usize> {
    let velocity = |a: &Sample, b: &Sample, j: usize| (b.q[j] - a.q[j]) / (b.t - a.t);
    (0..samples.len())
        .filter(|&i| {
            i == 0
                || i + 1 == samples.len()
                || vmax.iter().enumerate().any(|(j, vm)| {
                    let before = velocity(&samples[i - 1], &samples[i], j);
                    let after = velocity(&samples[i], &samples[i + 1], j);
                    (after - before).abs() > SAME_VELOCITY * vm
                })
        })
        .collect()
}

/// The violation summarised from `(time, value)` pairs, if any value is over `limit`.
fn worst(
    joint: &str,
    rate: Rate,
    limit: f64,
    values: impl Iterator<Item = (f64, f64)>,
) -> Option<RateViolation> {
    let mut found: Option<RateViolation> = None;
    for (t, x) in values.filter(|(_, x)| x.abs() > limit * (1.0 + RATE_TOLERANCE)) {
        let v = found.get_or_insert(RateViolation {
            joint: joint.to_string(),
            rate,
            limit,
            first_time: t,
            first_value: x,
            max_abs_value: 0.0,
            max_time: t,
            count: 0,
        });
        v.count += 1;
        if x.abs() > v.max_abs_value {
            v.max_abs_value = x.abs();
            v.max_time = t;
        }
    }
    found
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(points: &[(f64, f64)]) -> Vec<Sample> {
        points
            .iter()
            .map(|&(t, q)| Sample { t, q: vec![q] })
            .collect()
    }

    #[test]
    fn rest_to_rest_at_the_limits_passes_and_faster_fails() {
        let names = ["j".to_string()];
        let limits = RateLimits {
            names: &names,
            velocity: &[1.0],
            acceleration: 2.0,
        };
        // 0 → 0.5 → 0.75 rad: v = 1 then 0.5 rad/s over 0.5 s segments; a = 1/0.25 = 4 at
        // the start, (0.5 − 1)/0.5 = −1 between, −0.5/0.25 = −2 at the end (rad/s²).
        let s = samples(&[(0.0, 0.0), (0.5, 0.5), (1.0, 0.75)]);
        let v = rate_violations(&s, &limits);
        assert_eq!(v.len(), 1);
        assert_eq!((v[0].rate, v[0].count), (Rate::Acceleration, 1));
        assert_eq!((v[0].first_time, v[0].first_value), (0.0, 4.0));
        assert_eq!((v[0].max_abs_value, v[0].max_time), (4.0, 0.0));
        let strict = RateLimits {
            acceleration: 0.9,
            ..limits
        };
        let v = rate_violations(&s, &strict);
        assert_eq!((v[0].count, v[0].max_abs_value), (3, 4.0));
        let loose = RateLimits {
            acceleration: 4.0,
            ..limits
        };
        assert!(rate_violations(&s, &loose).is_empty());
        // 2 rad/s on both segments: one straight segment over the velocity limit.
        let fast = samples(&[(0.0, 0.0), (0.25, 0.5), (0.5, 1.0)]);
        let v = rate_violations(&fast, &loose);
        assert_eq!(v[0].rate, Rate::Velocity);
        assert_eq!((v[0].first_value, v[0].count), (2.0, 1));
        assert_eq!(rate_violations(&samples(&[(0.0, 3.0)]), &loose), vec![]);
    }

    #[test]
    fn samples_inserted_at_constant_velocity_change_nothing() {
        let names = ["j".to_string()];
        let limits = RateLimits {
            names: &names,
            velocity: &[2.0],
            acceleration: 1.0,
        };
        // Rest → 1 rad/s for 2 s → rest: a = ±1 rad/s² at the ends over 1 s half-segments.
        let coarse = samples(&[(0.0, 0.0), (2.0, 2.0)]);
        let fine: Vec<Sample> = samples(
            &(0..=20)
                .map(|k| (k as f64 * 0.1, k as f64 * 0.1))
                .collect::<Vec<_>>(),
        );
        assert_eq!(corners(&fine, &[2.0]), vec![0, 20]);
        assert!(rate_violations(&coarse, &limits).is_empty());
        assert!(rate_violations(&fine, &limits).is_empty());
        let strict = RateLimits {
            acceleration: 0.99,
            ..limits
        };
        let (a, b) = (
            rate_violations(&coarse, &strict),
            rate_violations(&fine, &strict),
        );
        assert_eq!(a.len(), 1);
        assert_eq!(
            (a[0].count, b[0].count, b[0].max_abs_value),
            (2, 2, a[0].max_abs_value)
        );
    }
}
