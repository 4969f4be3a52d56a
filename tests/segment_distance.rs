//! Segment–segment distance (Algorithm 1's Seg2SegDist) against two references: a brute-force
//! minimisation that shares no code or formula with it, and parry's f64 segment distance.

use nalgebra::{Point3, Vector3};
use parry3d_f64::math::{Pose, Vector};
use parry3d_f64::shape::Segment;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use trussclimb::collision::segment::{closest_points, segment_distance, segment_distance_squared};

type Pair = [Point3<f64>; 4];

const TOL: f64 = 1e-9;

fn random_point(rng: &mut ChaCha8Rng, scale: f64) -> Point3<f64> {
    Point3::from(Vector3::from_fn(|_, _| rng.gen_range(-scale..scale)))
}

fn random_vector(rng: &mut ChaCha8Rng, scale: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.gen_range(-scale..scale))
}

/// The family of `random_pair_in` whose segments are nearly (not exactly) parallel.
const NEARLY_PARALLEL: usize = 6;

/// A random pair of segments, unit scale, from one of the hard families or generic.
fn random_pair(rng: &mut ChaCha8Rng) -> Pair {
    let family = rng.gen_range(0..9);
    random_pair_in(rng, family)
}

fn random_pair_in(rng: &mut ChaCha8Rng, family: usize) -> Pair {
    let p0 = random_point(rng, 1.0);
    let d1 = random_vector(rng, 1.0);
    let p1 = p0 + d1;
    match family {
        // Exactly parallel or anti-parallel, offset, overlapping or not.
        0 => {
            let q0 = p0 + random_vector(rng, 0.5);
            let k = rng.gen_range(-2.0..2.0);
            [p0, p1, q0, q0 + d1 * k]
        }
        // Collinear, overlapping or disjoint, either orientation.
        1 => {
            let (u, v) = (rng.gen_range(-1.0..2.0), rng.gen_range(-1.0..2.0));
            [p0, p1, p0 + d1 * u, p0 + d1 * v]
        }
        // Crossing: both pass through one point.
        2 => {
            let x = p0 + d1 * rng.gen_range(0.0..1.0);
            let d2 = random_vector(rng, 1.0);
            let q0 = x - d2 * rng.gen_range(0.0..1.0);
            [p0, p1, q0, q0 + d2]
        }
        // Zero-length first, second or both.
        3 => [p0, p0, random_point(rng, 1.0), random_point(rng, 1.0)],
        4 => {
            let q = p1 + random_vector(rng, 0.5);
            [p0, p1, q, q]
        }
        5 => {
            let q = random_point(rng, 1.0);
            [p0, p0, q, q]
        }
        // Nearly parallel: angles from about 1e-10 to 0.1 rad.
        NEARLY_PARALLEL => {
            let q0 = p0 + random_vector(rng, 0.5);
            let tilt = 10f64.powf(rng.gen_range(-10.0..-1.0));
            let d2 = d1 * rng.gen_range(-2.0..2.0) + random_vector(rng, tilt);
            [p0, p1, q0, q0 + d2]
        }
        // Sharing an endpoint.
        7 => [p0, p1, p1, p1 + random_vector(rng, 1.0)],
        // Generic.
        _ => [p0, p1, random_point(rng, 1.0), random_point(rng, 1.0)],
    }
}

/// Every third pair at unit scale, at millimetre scale and at 100 m.
fn scale_of(k: usize) -> f64 {
    [1.0, 1e-3, 100.0][k % 3]
}

fn lerp(a: &Point3<f64>, b: &Point3<f64>, s: f64) -> Point3<f64> {
    a + (b - a) * s
}

/// Minimum of a convex function on [0, 1] by ternary search (the interval shrinks to 1e-15).
fn ternary_min(f: impl Fn(f64) -> f64) -> f64 {
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..90 {
        let m1 = lo + (hi - lo) / 3.0;
        let m2 = hi - (hi - lo) / 3.0;
        if f(m1) <= f(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    f(lo).min(f(hi)).min(f(0.0)).min(f(1.0))
}

/// Brute force: the minimum over a dense grid of (s, t) samples, and the minimum found by a
/// nested ternary search of |P(s) − Q(t)|², which is convex in (s, t), so min_t of it is
/// convex in s and each 1-D search finds the global minimum. Uses no closed form.
fn brute_force(pair: &Pair) -> (f64, f64) {
    let [p0, p1, q0, q1] = pair;
    let dist2 = |s: f64, t: f64| (lerp(p0, p1, s) - lerp(q0, q1, t)).norm_squared();
    const N: usize = 64;
    let mut grid = f64::INFINITY;
    for i in 0..=N {
        for j in 0..=N {
            grid = grid.min(dist2(i as f64 / N as f64, j as f64 / N as f64));
        }
    }
    let refined = ternary_min(|s| ternary_min(|t| dist2(s, t)));
    (grid.sqrt(), refined.sqrt())
}

fn parry_distance(pair: &Pair) -> f64 {
    let seg = |a: &Point3<f64>, b: &Point3<f64>| {
        Segment::new(Vector::new(a.x, a.y, a.z), Vector::new(b.x, b.y, b.z))
    };
    parry3d_f64::query::distance(
        &Pose::IDENTITY,
        &seg(&pair[0], &pair[1]),
        &Pose::IDENTITY,
        &seg(&pair[2], &pair[3]),
    )
    .map(|d| d.distance)
    .unwrap_or(f64::NAN)
}

/// Distances are compared relative to the scale of the pair (metres at unit scale).
/// Half of the pairs are nearly parallel, where Ericson's plain fallback is inexact.
#[test]
fn segment_distance_matches_brute_force_minimisation_on_20k_pairs() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut worst = 0.0_f64;
    for k in 0..20_000 {
        let scale = scale_of(k);
        let pair = if k % 2 == 0 {
            random_pair(&mut rng)
        } else {
            random_pair_in(&mut rng, NEARLY_PARALLEL)
        };
        let pair = pair.map(|p| p * scale);
        let [p0, p1, q0, q1] = &pair;
        let d = segment_distance(p0, p1, q0, q1);
        let (grid, refined) = brute_force(&pair);
        assert!(
            d <= grid + 1e-15 * scale,
            "pair {k} {pair:?}: {d} above a grid sample {grid}"
        );
        let err = (d - refined).abs() / scale;
        worst = worst.max(err);
        assert!(
            err <= TOL,
            "pair {k} {pair:?}: {d} vs brute force {refined}"
        );
    }
    eprintln!("worst relative disagreement with brute force: {worst:e}");
}

/// Whether parry's segment distance takes its parallel fallback on a pair that is not parallel
/// to rounding (sin²θ > 1e-24). parry is Ericson's algorithm with an absolute test,
/// |d1|²|d2|² − (d1·d2)² ≤ f64::EPSILON or the two terms within 4 ulps, and then s = 0,
/// which is exact only for exactly parallel segments.
fn parry_fallback_is_inexact([p0, p1, q0, q1]: &Pair) -> bool {
    let (d1, d2) = (p1 - p0, q1 - q0);
    let (a, e, b) = (d1.norm_squared(), d2.norm_squared(), d1.dot(&d2));
    let (ae, bb) = (a * e, b * b);
    let ulps = (ae.to_bits() as i64 - bb.to_bits() as i64).abs();
    let fallback = a > f64::EPSILON && e > f64::EPSILON && (ae - bb <= f64::EPSILON || ulps <= 4);
    fallback && d1.cross(&d2).norm_squared() > 1e-24 * ae
}

/// Where parry takes its parallel fallback on segments that are not parallel it returns the distance of two points that are not closest (seen off by 1e-8 relative at
/// 100 m, by 7.6e-6 m at millimetre scale, both confirmed with exact rational arithmetic):
/// there this crate must be at least as close (the brute-force test checks it two-sided).
/// Everywhere else the two must agree.
#[test]
fn segment_distance_matches_parry_f64_on_200k_pairs() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut worst, mut one_sided, mut parry_farther) = (0.0_f64, 0, 0);
    for k in 0..200_000 {
        let scale = scale_of(k);
        let pair = random_pair(&mut rng).map(|p| p * scale);
        let [p0, p1, q0, q1] = &pair;
        let d = segment_distance(p0, p1, q0, q1);
        let reference = parry_distance(&pair);
        let msg = || format!("pair {k} {pair:?}: {d} vs parry {reference}");
        if parry_fallback_is_inexact(&pair) {
            one_sided += 1;
            parry_farther += usize::from(d < reference - TOL * scale);
            assert!(d <= reference + TOL * scale, "{}", msg());
        } else {
            let err = (d - reference).abs() / scale;
            worst = worst.max(err);
            assert!(err <= TOL, "{}", msg());
        }
    }
    eprintln!(
        "worst relative disagreement with parry: {worst:e}; {one_sided} pairs one-sided \
         (parry's inexact fallback), parry farther by more than 1e-9 on {parry_farther}"
    );
}

#[test]
fn segment_distance_is_symmetric_under_swapping_and_reversing() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..100_000 {
        let [p0, p1, q0, q1] = random_pair(&mut rng);
        let d = segment_distance(&p0, &p1, &q0, &q1);
        for other in [
            segment_distance(&q0, &q1, &p0, &p1),
            segment_distance(&p1, &p0, &q0, &q1),
            segment_distance(&p0, &p1, &q1, &q0),
            segment_distance(&q1, &q0, &p1, &p0),
        ] {
            assert!(
                (d - other).abs() <= TOL,
                "{:?}: {d} vs {other}",
                [p0, p1, q0, q1]
            );
        }
    }
}

#[test]
fn closest_points_parameters_reproduce_the_distance() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..100_000 {
        let [p0, p1, q0, q1] = random_pair(&mut rng);
        let (s, t, d2) = closest_points(&p0, &p1, &q0, &q1);
        assert!((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t));
        let between = (lerp(&p0, &p1, s) - lerp(&q0, &q1, t)).norm();
        assert!((between - d2.sqrt()).abs() <= 1e-12);
        assert_eq!(d2, segment_distance_squared(&p0, &p1, &q0, &q1));
    }
}

#[test]
fn crossing_segments_are_at_distance_zero() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..10_000 {
        let p0 = random_point(&mut rng, 1.0);
        let d1 = random_vector(&mut rng, 1.0);
        let x = p0 + d1 * rng.gen_range(0.0..1.0);
        let d2 = random_vector(&mut rng, 1.0);
        let q0 = x - d2 * rng.gen_range(0.0..1.0);
        let d = segment_distance(&p0, &(p0 + d1), &q0, &(q0 + d2));
        assert!(d <= 1e-12, "{d}");
    }
}

/// Nearly parallel pairs on which Ericson's s = 0 fallback (and parry) stop at a point that is
/// not closest; the expected distances were computed in exact rational arithmetic.
#[test]
fn nearly_parallel_pairs_match_exact_rational_distances() {
    let cases: [([[f64; 3]; 4], f64); 2] = [
        (
            [
                [
                    0.055392807401656086,
                    -0.4576548889175478,
                    0.9445688761766435,
                ],
                [-0.49409514172298596, 0.2078043921436188, 1.5322771728464657],
                [0.5097127595097295, -0.8782747224433372, 0.5074198421403895],
                [-0.43517102798608176, 0.2660300806078042, 1.5180262525638337],
            ],
            0.007061675504021978_f64.sqrt(),
        ),
        (
            [
                [-45.07626595859699, 88.22359012544072, 63.83311129984337],
                [-69.60166061359749, 45.62847973351802, 160.74114539150895],
                [-43.67532025817555, 70.71875800487008, 21.418505367327544],
                [-92.13948481887273, -13.452637025018365, 212.91664987563328],
            ],
            33.59829077414768,
        ),
    ];
    for (points, exact) in cases {
        let [p0, p1, q0, q1] = points.map(Point3::from);
        for d in [
            segment_distance(&p0, &p1, &q0, &q1),
            segment_distance(&p1, &p0, &q0, &q1),
            segment_distance(&q1, &q0, &p0, &p1),
        ] {
            assert!(
                (d - exact).abs() <= 1e-13 * exact.max(1.0),
                "{d} vs {exact}"
            );
        }
    }
}
