//! The configuration distance (eq. 17–18, "Distance metric") and the configuration
//! interpolation ("Configuration interpolation") of the task-space states: linear for the
//! position, normalised lerp or slerp for directions and unit quaternions. No allocation.

use std::f64::consts::PI;

use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3, Vector4};

/// The paper's "pre-defined threshold" on the inner product above which the orientation is
/// interpolated linearly (then renormalised) instead of by slerp.
pub const LERP_DOT_THRESHOLD: f64 = 0.9995;

/// Eq. (18) for directions: `ψ = arccos(a · b) ∈ [0, π]`, evaluated as the equivalent
/// `2 atan2(|a − b|, |a + b|)`, which stays accurate near 0 and π (where arccos loses half the
/// digits) and is exactly 0 for `a == b` and exactly symmetric.
pub fn direction_angle(a: &Unit<Vector3<f64>>, b: &Unit<Vector3<f64>>) -> f64 {
    2.0 * (a.into_inner() - b.into_inner())
        .norm()
        .atan2((a.into_inner() + b.into_inner()).norm())
}

/// Eq. (18) for unit quaternions, as the rotation angle between `a` and `b` in `[0, π]`:
/// `2 arccos |a · b|` (q and −q are the same rotation), evaluated as
/// `4 atan2(|a − s b|, |a + s b|)` with `s = sign(a · b)`, accurate at both ends, exactly 0 for
/// `a == b` (or `a == −b`) and exactly symmetric.
pub fn rotation_angle(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> f64 {
    let (a, b) = (a.coords, b.coords);
    let b = if a.dot(&b) < 0.0 { -b } else { b };
    4.0 * (a - b).norm().atan2((a + b).norm())
}

/// The normalised configuration distance of the paper (after eq. 18):
/// `ρ = (ω_p/2)|p0 − p1| + (ω_r/2) ψ`, with `ω_p = 1/(2 l234)` and `ω_r = 1/π`.
/// `l234` is the reach radius (m) and must be positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metric {
    pub l234: f64,
}

impl Metric {
    /// `ρ ∈ [0, 1]` from the position distance `dp = |p0 − p1|` (m, at most the reach
    /// diameter `2 l234`) and the orientation angle `angle` (rad, [`direction_angle`] or
    /// [`rotation_angle`], at most π in both cases). Each half is clamped to `[0, 1/2]`,
    /// which keeps ρ a metric (a truncated metric is a metric).
    pub fn distance(&self, dp: f64, angle: f64) -> f64 {
        let position = (dp / (4.0 * self.l234)).clamp(0.0, 0.5);
        let rotation = (angle / (2.0 * PI)).clamp(0.0, 0.5);
        position + rotation
    }
}

/// Linear interpolation of the position component, `(1 − s) a + s b` for `s ∈ [0, 1]`
/// (clamped); returns `a` at `s = 0` and `b` at `s = 1` bit for bit.
pub fn lerp_position(a: &Vector3<f64>, b: &Vector3<f64>, s: f64) -> Vector3<f64> {
    let s = s.clamp(0.0, 1.0);
    if s == 0.0 {
        *a
    } else if s == 1.0 {
        *b
    } else {
        a * (1.0 - s) + b * s
    }
}

/// Direction interpolation ("Configuration interpolation"): normalised lerp when
/// `a · b > dot_threshold`, else slerp along the great circle, written as
/// `cos(sψ) a + sin(sψ) u` with `u` the unit component of `b` orthogonal to `a`. For
/// (near-)antipodal `a = −b`, where the great circle is not unique, `u` is the deterministic
/// perpendicular [`any_perpendicular`]`(a)`. `s ∈ [0, 1]` (clamped); the ends are `a` and `b`
/// bit for bit.
pub fn interpolate_direction(
    a: &Unit<Vector3<f64>>,
    b: &Unit<Vector3<f64>>,
    s: f64,
    dot_threshold: f64,
) -> Unit<Vector3<f64>> {
    let s = s.clamp(0.0, 1.0);
    if s == 0.0 {
        return *a;
    }
    if s == 1.0 {
        return *b;
    }
    let (va, vb) = (a.into_inner(), b.into_inner());
    let dot = va.dot(&vb);
    if dot > dot_threshold {
        return Unit::new_normalize(va * (1.0 - s) + vb * s);
    }
    let angle = direction_angle(a, b);
    let perp = vb - va * dot;
    let norm = perp.norm();
    let u = if norm > PERPENDICULAR_EPS {
        perp / norm
    } else {
        any_perpendicular(a).into_inner()
    };
    let (sin, cos) = (s * angle).sin_cos();
    Unit::new_normalize(va * cos + u * sin)
}

/// Below this length the part of `b` orthogonal to `a` is noise and no longer picks a great
/// circle (then `a ≈ ±b`).
const PERPENDICULAR_EPS: f64 = 1e-9;

/// A unit vector perpendicular to `a`, chosen deterministically: `a × e_k` for the axis
/// `e_k` along which `a` has its smallest component (ties to the lowest index).
pub fn any_perpendicular(a: &Unit<Vector3<f64>>) -> Unit<Vector3<f64>> {
    let k = a.iamin();
    Unit::new_normalize(a.cross(&Vector3::ith(k, 1.0)))
}

/// Rotation interpolation along the shortest path ("Configuration interpolation"): `b` is
/// replaced by `−b` when `a · b < 0`; then normalised lerp when `|a · b| > dot_threshold`,
/// else slerp in the 4-D unit sphere. `s ∈ [0, 1]` (clamped); returns `a` at `s = 0` and
/// exactly `b` (never the flipped `−b`) at `s = 1`.
pub fn interpolate_rotation(
    a: &UnitQuaternion<f64>,
    b: &UnitQuaternion<f64>,
    s: f64,
    dot_threshold: f64,
) -> UnitQuaternion<f64> {
    let s = s.clamp(0.0, 1.0);
    if s == 0.0 {
        return *a;
    }
    if s == 1.0 {
        return *b;
    }
    let va = a.coords;
    let mut vb = b.coords;
    let mut dot = va.dot(&vb);
    if dot < 0.0 {
        vb = -vb;
        dot = -dot;
    }
    let v: Vector4<f64> = if dot > dot_threshold {
        va * (1.0 - s) + vb * s
    } else {
        // Half the rotation angle: the angle between the two 4-vectors, in [0, π/2].
        let half = 2.0 * (va - vb).norm().atan2((va + vb).norm());
        let perp = vb - va * dot;
        let norm = perp.norm();
        if norm == 0.0 {
            return *a;
        }
        let (sin, cos) = (s * half).sin_cos();
        va * cos + perp * (sin / norm)
    };
    UnitQuaternion::from_quaternion(Quaternion::from(v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::sampling::{HealpixSampler, sample_rotation};
    use nalgebra::Matrix3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_direction(rng: &mut ChaCha8Rng) -> Unit<Vector3<f64>> {
        HealpixSampler::new(4).unwrap().sample(rng)
    }

    /// A direction at exactly `angle` from `a` (rotation about a perpendicular axis).
    fn direction_at(
        rng: &mut ChaCha8Rng,
        a: &Unit<Vector3<f64>>,
        angle: f64,
    ) -> Unit<Vector3<f64>> {
        let r = random_direction(rng);
        let axis = Unit::new_normalize(a.cross(&r));
        Unit::new_normalize(UnitQuaternion::from_axis_angle(&axis, angle) * a.into_inner())
    }

    #[test]
    fn direction_angle_matches_arccos_and_is_accurate_near_zero_and_pi() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..10_000 {
            let (a, b) = (random_direction(&mut rng), random_direction(&mut rng));
            let reference = a.dot(&b).clamp(-1.0, 1.0).acos();
            assert!((direction_angle(&a, &b) - reference).abs() < 1e-7);
        }
        for &angle in &[1e-12, 1e-8, 1e-4, 1.0, PI - 1e-4, PI - 1e-8] {
            for _ in 0..100 {
                let a = random_direction(&mut rng);
                let b = direction_at(&mut rng, &a, angle);
                let err = (direction_angle(&a, &b) - angle).abs();
                assert!(
                    err <= 1e-15 + 1e-9 * angle.min(PI - angle),
                    "{angle}: {err}"
                );
            }
        }
    }

    #[test]
    fn rotation_angle_matches_trace_formula_and_treats_q_and_minus_q_alike() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..10_000 {
            let (a, b) = (sample_rotation(&mut rng), sample_rotation(&mut rng));
            let r: Matrix3<f64> =
                a.to_rotation_matrix().matrix().transpose() * b.to_rotation_matrix().matrix();
            let reference = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
            let angle = rotation_angle(&a, &b);
            assert!((angle - reference).abs() < 1e-6, "{angle} vs {reference}");
            let minus_b = UnitQuaternion::new_unchecked(-b.into_inner());
            assert_eq!(angle, rotation_angle(&a, &minus_b));
            assert!((0.0..=PI).contains(&angle));
        }
        for &angle in &[1e-12, 1e-6, 1.0, PI - 1e-6, PI] {
            let a = sample_rotation(&mut rng);
            let axis = random_direction(&mut rng);
            let b = a * UnitQuaternion::from_axis_angle(&axis, angle);
            assert!((rotation_angle(&a, &b) - angle).abs() <= 1e-15 + 1e-9 * angle);
        }
    }

    #[test]
    fn metric_is_a_normalised_metric_on_random_states() {
        let metric = Metric { l234: 0.85 };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let position = |rng: &mut ChaCha8Rng| {
            crate::plan::sampling::sample_position(rng, 0.1, 0.85, 0.25).unwrap()
        };
        for _ in 0..20_000 {
            let p: [Vector3<f64>; 3] = [position(&mut rng), position(&mut rng), position(&mut rng)];
            let n = [
                random_direction(&mut rng),
                random_direction(&mut rng),
                random_direction(&mut rng),
            ];
            let q = [
                sample_rotation(&mut rng),
                sample_rotation(&mut rng),
                sample_rotation(&mut rng),
            ];
            let d5 = |i: usize, j: usize| {
                metric.distance((p[i] - p[j]).norm(), direction_angle(&n[i], &n[j]))
            };
            let d6 = |i: usize, j: usize| {
                metric.distance((p[i] - p[j]).norm(), rotation_angle(&q[i], &q[j]))
            };
            for d in [&d5 as &dyn Fn(usize, usize) -> f64, &d6] {
                assert_eq!(d(0, 0), 0.0);
                assert_eq!(d(0, 1), d(1, 0));
                assert!((0.0..=1.0).contains(&d(0, 1)));
                assert!(d(0, 2) <= d(0, 1) + d(1, 2) + 1e-12);
                assert!(d(0, 1) > 0.0);
            }
        }
        // The bounds are reached: opposite ends of the reach sphere, opposite orientations.
        assert_eq!(metric.distance(2.0 * 0.85, PI), 1.0);
    }

    #[test]
    fn interpolation_hits_both_ends_bit_for_bit() {
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..2_000 {
            let (pa, pb) = (
                Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0)),
                Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0)),
            );
            assert_eq!(lerp_position(&pa, &pb, 0.0), pa);
            assert_eq!(lerp_position(&pa, &pb, 1.0), pb);
            let (a, b) = (random_direction(&mut rng), random_direction(&mut rng));
            let near = direction_at(&mut rng, &a, 1e-3);
            for b in [b, near, -a] {
                assert_eq!(interpolate_direction(&a, &b, 0.0, LERP_DOT_THRESHOLD), a);
                assert_eq!(interpolate_direction(&a, &b, 1.0, LERP_DOT_THRESHOLD), b);
            }
            let (qa, qb) = (sample_rotation(&mut rng), sample_rotation(&mut rng));
            let minus_a = UnitQuaternion::new_unchecked(-qa.into_inner());
            for qb in [qb, minus_a] {
                assert_eq!(interpolate_rotation(&qa, &qb, 0.0, LERP_DOT_THRESHOLD), qa);
                assert_eq!(interpolate_rotation(&qa, &qb, 1.0, LERP_DOT_THRESHOLD), qb);
            }
        }
    }

    /// Along the interpolation the angle from `a` grows and the angle to `b` shrinks
    /// monotonically, and every point lies on the geodesic (the two angles add up).
    #[test]
    fn direction_interpolation_is_unit_monotone_and_on_the_great_circle() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for case in 0..3_000 {
            let a = random_direction(&mut rng);
            let b = match case % 3 {
                0 => random_direction(&mut rng),
                1 => {
                    let angle = rng.gen_range(0.0..0.03); // lerp branch
                    direction_at(&mut rng, &a, angle)
                }
                _ => {
                    let angle = PI - rng.gen_range(0.0..1e-10); // antipodal
                    direction_at(&mut rng, &a, angle)
                }
            };
            let total = direction_angle(&a, &b);
            let (mut from_a, mut to_b) = (0.0, total);
            for k in 0..=100 {
                let s = k as f64 / 100.0;
                let n = interpolate_direction(&a, &b, s, LERP_DOT_THRESHOLD);
                assert!((n.norm() - 1.0).abs() < 1e-15);
                let (da, db) = (direction_angle(&a, &n), direction_angle(&n, &b));
                assert!(
                    da >= from_a - 1e-12 && db <= to_b + 1e-12,
                    "case {case} s {s}"
                );
                assert!(
                    (da + db - total).abs() < 1e-9,
                    "case {case} off the geodesic"
                );
                if a.dot(&b) <= LERP_DOT_THRESHOLD && total < PI - 1e-6 {
                    assert!((da - s * total).abs() < 1e-9, "slerp has constant speed");
                }
                (from_a, to_b) = (da, db);
            }
        }
        // Exactly antipodal: no NaN, deterministic, the midpoint is perpendicular to a.
        let a = Unit::new_normalize(Vector3::new(0.3, -0.5, 0.8));
        let mid = interpolate_direction(&a, &-a, 0.5, LERP_DOT_THRESHOLD);
        assert!(mid.dot(&a).abs() < 1e-15);
        assert_eq!(mid, interpolate_direction(&a, &-a, 0.5, LERP_DOT_THRESHOLD));
    }

    #[test]
    fn rotation_interpolation_is_unit_monotone_and_takes_the_shortest_path() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for case in 0..3_000 {
            let a = sample_rotation(&mut rng);
            let mut b = if case % 2 == 0 {
                sample_rotation(&mut rng)
            } else {
                let axis = random_direction(&mut rng);
                a * UnitQuaternion::from_axis_angle(&axis, rng.gen_range(0.0..0.06))
            };
            if case % 4 < 2 {
                b = UnitQuaternion::new_unchecked(-b.into_inner()); // same rotation
            }
            let total = rotation_angle(&a, &b);
            let (mut from_a, mut to_b) = (0.0, total);
            for k in 0..=100 {
                let s = k as f64 / 100.0;
                let q = interpolate_rotation(&a, &b, s, LERP_DOT_THRESHOLD);
                assert!((q.coords.norm() - 1.0).abs() < 1e-15);
                let (da, db) = (rotation_angle(&a, &q), rotation_angle(&q, &b));
                assert!(
                    da >= from_a - 1e-12 && db <= to_b + 1e-12,
                    "case {case} s {s}"
                );
                assert!(
                    (da + db - total).abs() < 1e-9,
                    "case {case}: not the shortest path"
                );
                (from_a, to_b) = (da, db);
            }
        }
    }
}
