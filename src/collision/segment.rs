//! Minimum distance between two 3-D line segments: the paper's `Seg2SegDist` (Algorithm 1).
//!
//! The method is Ericson, *Real-Time Collision Detection*, §5.1.9 ("ClosestPtSegmentSegment"):
//! minimise |P(s) − Q(t)|² with P(s) = p0 + s·(p1 − p0), Q(t) = q0 + t·(q1 − q0) over
//! (s, t) ∈ [0, 1]², taking the unconstrained line–line minimiser for s, clamping it, then
//! the best t for that s, clamping it and re-solving s when t was clamped. Parallel segments
//! (the 2×2 system is singular) take s = 0 and let the clamping pick a minimiser of the
//! overlap. That fallback is exact only for exactly parallel segments: nearly parallel ones
//! (sin²θ below 1e-6) also try the four endpoint–segment candidates, one of which is the
//! minimum whenever the minimum is not interior to both. Zero-length segments fall back to
//! point–segment or point–point distance.
//! The squared distance is measured between the two returned points, not from the normal
//! equations, so it never loses accuracy to cancellation.

use nalgebra::Point3;

/// Below this sin²θ between the segments the near-parallel candidates are also tried.
const NEAR_PARALLEL_SIN2: f64 = 1e-6;

/// Ericson's clamped solve for segments of non-zero length: s from the line–line normal
/// equations (s = 0 when they are singular), t from s, s again when t was clamped.
#[inline]
fn ericson(a: f64, b: f64, c: f64, e: f64, f: f64, denom: f64) -> (f64, f64) {
    let mut s = if denom > f64::EPSILON * a * e {
        ((b * f - c * e) / denom).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

/// Closest points between segments [p0, p1] and [q0, q1] (Ericson §5.1.9).
///
/// Returns `(s, t, d²)`: the closest points are p0 + s·(p1 − p0) and q0 + t·(q1 − q0),
/// with s, t ∈ [0, 1], and d² is their squared distance. When the minimiser is not unique
/// (parallel overlapping segments) one minimiser is returned. No allocation, no branches
/// that can divide by zero.
#[inline]
pub fn closest_points(
    p0: &Point3<f64>,
    p1: &Point3<f64>,
    q0: &Point3<f64>,
    q1: &Point3<f64>,
) -> (f64, f64, f64) {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    let f = d2.dot(&r);

    let (s, t) = if a == 0.0 && e == 0.0 {
        (0.0, 0.0)
    } else if a == 0.0 {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e == 0.0 {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let (s, t) = ericson(a, b, c, e, f, denom);
            // denom = |d1|²|d2|² sin²θ. Nearly parallel, the clamped line–line step may
            // settle on a non-optimal end of the overlap, and the minimum is then at an
            // endpoint: take the best of those candidates as well (rare branch).
            if denom > NEAR_PARALLEL_SIN2 * a * e {
                (s, t)
            } else {
                let candidates = [
                    (s, t),
                    (0.0, (f / e).clamp(0.0, 1.0)),
                    (1.0, ((b + f) / e).clamp(0.0, 1.0)),
                    ((-c / a).clamp(0.0, 1.0), 0.0),
                    (((b - c) / a).clamp(0.0, 1.0), 1.0),
                ];
                let dist2 = |(s, t): (f64, f64)| ((r + d1 * s) - d2 * t).norm_squared();
                candidates
                    .into_iter()
                    .map(|st| (dist2(st), st))
                    .min_by(|x, y| x.0.total_cmp(&y.0))
                    .map_or((s, t), |(_, st)| st)
            }
        }
    };
    let gap = (p0 + d1 * s) - (q0 + d2 * t);
    (s, t, gap.norm_squared())
}

/// Squared minimum distance between segments [p0, p1] and [q0, q1].
///
/// Compare it with the squared threshold (sum of radii, Algorithm 1) to skip the square root.
#[inline]
pub fn segment_distance_squared(
    p0: &Point3<f64>,
    p1: &Point3<f64>,
    q0: &Point3<f64>,
    q1: &Point3<f64>,
) -> f64 {
    closest_points(p0, p1, q0, q1).2
}

/// Minimum Euclidean distance between segments [p0, p1] and [q0, q1]: `Seg2SegDist` of
/// Algorithm 1 (Ericson §5.1.9).
#[inline]
pub fn segment_distance(
    p0: &Point3<f64>,
    p1: &Point3<f64>,
    q0: &Point3<f64>,
    q1: &Point3<f64>,
) -> f64 {
    segment_distance_squared(p0, p1, q0, q1).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_segments_have_zero_distance_at_their_midpoints() {
        let (s, t, d2) = closest_points(
            &Point3::new(-1.0, 0.0, 0.0),
            &Point3::new(1.0, 0.0, 0.0),
            &Point3::new(0.0, -1.0, 0.0),
            &Point3::new(0.0, 1.0, 0.0),
        );
        assert_eq!((s, t, d2), (0.5, 0.5, 0.0));
    }

    #[test]
    fn parallel_offset_segments_are_apart_by_the_offset() {
        let d = segment_distance(
            &Point3::new(0.0, 0.0, 0.0),
            &Point3::new(2.0, 0.0, 0.0),
            &Point3::new(1.0, 0.0, 0.3),
            &Point3::new(5.0, 0.0, 0.3),
        );
        assert!((d - 0.3).abs() < 1e-15);
    }

    #[test]
    fn two_points_are_apart_by_their_distance() {
        let p = Point3::new(1.0, 2.0, 3.0);
        let q = Point3::new(1.0, 2.0, 5.0);
        assert_eq!(segment_distance(&p, &p, &q, &q), 2.0);
    }
}
