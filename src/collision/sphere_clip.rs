//! The part of a pole inside the simplified reachable workspace (a ball): eq. (12), Step 2 of
//! the paper's collision detection.
//!
//! Segment–sphere intersection as in Ericson, *Real-Time Collision Detection*, §5.3.2: the
//! line p0 + t·d meets the sphere |x − c| = ρ at t = t_c ∓ h, where t_c = (c − p0)·d is the
//! foot of the perpendicular from c and h² = ρ² − |p0 + t_c·d − c|². h² is computed from the
//! perpendicular itself rather than as b² − (|m|² − ρ²), which cancels badly for far poles.

use nalgebra::{Point3, Unit, Vector3};

/// Eq. (12): parameters [t1, t2] ⊂ [0, length] of the part of the segment p0 + t·dir,
/// t ∈ [0, length], that lies inside the closed ball (centre, radius).
///
/// `None` when the segment misses the ball, or for a negative or non-finite length or
/// radius. A segment that only touches the ball returns t1 = t2.
#[inline]
pub fn clip_segment_to_sphere(
    p0: &Point3<f64>,
    dir: &Unit<Vector3<f64>>,
    length: f64,
    centre: &Point3<f64>,
    radius: f64,
) -> Option<(f64, f64)> {
    if !(length >= 0.0 && radius >= 0.0 && length.is_finite() && radius.is_finite()) {
        return None;
    }
    let t_c = (centre - p0).dot(dir);
    let foot = p0 + dir.into_inner() * t_c;
    let h2 = radius * radius - (foot - centre).norm_squared();
    if h2.is_nan() || h2 < 0.0 {
        return None;
    }
    let h = h2.sqrt();
    let (t1, t2) = ((t_c - h).max(0.0), (t_c + h).min(length));
    (t1 <= t2).then_some((t1, t2))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn axis_through_the_centre_is_clipped_at_the_radius() {
        let got = clip_segment_to_sphere(
            &Point3::new(0.0, 0.0, -3.0),
            &Vector3::z_axis(),
            10.0,
            &Point3::origin(),
            1.0,
        );
        assert_eq!(got, Some((2.0, 4.0)));
    }

    #[test]
    fn invalid_length_or_radius_is_rejected() {
        let (p0, dir, c) = (Point3::origin(), Vector3::x_axis(), Point3::origin());
        for (length, radius) in [
            (-1.0, 1.0),
            (1.0, -1.0),
            (f64::NAN, 1.0),
            (1.0, f64::INFINITY),
        ] {
            assert_eq!(clip_segment_to_sphere(&p0, &dir, length, &c, radius), None);
        }
    }

    /// Brute force: sample t densely; the samples inside the ball must lie in [t1, t2], which
    /// may exceed them by at most one sample step; the ends are inside the ball, and an end
    /// strictly inside (0, length) is on the sphere.
    #[test]
    fn clip_matches_dense_sampling_of_t_on_20k_segments() {
        const N: usize = 2000;
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (mut hits, mut misses) = (0, 0);
        for _ in 0..20_000 {
            let p0 = Point3::from(Vector3::from_fn(|_, _| rng.gen_range(-2.0..2.0)));
            let dir = Unit::new_normalize(Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0)));
            let length = rng.gen_range(0.0..4.0);
            let centre = Point3::from(Vector3::from_fn(|_, _| rng.gen_range(-1.0..1.0)));
            let radius = rng.gen_range(0.0..1.5);
            let at = |t: f64| p0 + dir.into_inner() * t;
            let inside = |t: f64| (at(t) - centre).norm() <= radius;
            let step = length / N as f64;
            let sampled: Vec<f64> = (0..=N)
                .map(|i| i as f64 * step)
                .filter(|&t| inside(t))
                .collect();
            match clip_segment_to_sphere(&p0, &dir, length, &centre, radius) {
                None => {
                    assert!(sampled.is_empty(), "missed samples {sampled:?}");
                    misses += 1;
                }
                Some((t1, t2)) => {
                    assert!(0.0 <= t1 && t1 <= t2 && t2 <= length);
                    for t in [t1, t2] {
                        assert!((at(t) - centre).norm() <= radius * (1.0 + 1e-12) + 1e-15);
                        if t > 0.0 && t < length {
                            assert!(((at(t) - centre).norm() - radius).abs() <= 1e-12);
                        }
                    }
                    if let (Some(&lo), Some(&hi)) = (sampled.first(), sampled.last()) {
                        assert!(t1 <= lo + 1e-12 && hi <= t2 + 1e-12);
                        assert!(lo - t1 <= step + 1e-12 && t2 - hi <= step + 1e-12);
                        hits += 1;
                    } else {
                        assert!(t2 - t1 <= step + 1e-12, "[{t1}, {t2}] between samples");
                    }
                }
            }
        }
        assert!(hits > 1000 && misses > 1000, "{hits} hits, {misses} misses");
    }
}
