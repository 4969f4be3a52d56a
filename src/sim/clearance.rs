//! Exact parry distances between the URDF collision shapes at the simulated poses, and
//! between them and the poles: the independent geometric judge of every step. Pairs whose
//! AABBs are farther apart than a margin are bounded below by the AABB gap instead, and a pair
//! that has barely moved since its last exact query is bounded below by that distance minus
//! how far the shape can have moved (temporal coherence, within a tolerance).

use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query;
use rapier3d::prelude::*;
use serde::Serialize;
use std::cell::RefCell;

/// One collider pair to measure: robot collider `a` (of body `body_a`) against a pole (index
/// into the model's poles, reported as `pole_id`) or robot collider `b` (of body `body_b`).
#[derive(Clone, Copy)]
enum Pair {
    Pole {
        a: usize,
        body_a: usize,
        pole: usize,
        pole_id: usize,
    },
    Link {
        a: usize,
        body_a: usize,
        b: usize,
        body_b: usize,
    },
}

/// The last exact distance of a pair and the pose of robot collider `a` in the frame of the
/// other side at that moment.
#[derive(Clone, Copy)]
struct Exact {
    distance: f32,
    relative: Pose,
}

/// A pair last found farther apart than the margin: that lower bound and the summed travel
/// of its colliders at that moment (bound −∞: not known to be far).
#[derive(Clone, Copy)]
struct Far {
    bound: f64,
    travel: f64,
}

const NOT_FAR: Far = Far {
    bound: f64::NEG_INFINITY,
    travel: 0.0,
};

/// Per-query scratch, kept to avoid allocations, and the per-pair caches.
#[derive(Default)]
struct State {
    bodies: Vec<Pose>,
    poses: Vec<Pose>,
    /// Robot collider poses of the previous query.
    previous: Vec<Pose>,
    /// Per robot collider: the sum of its motion bounds over the queries so far, metres.
    travel: Vec<f64>,
    aabbs: Vec<Option<Aabb>>,
    exact: Vec<Option<Exact>>,
    far: Vec<Far>,
    exact_queries: usize,
}

/// The shapes and the candidate pairs, fixed at construction.
pub struct ClearanceModel {
    /// (body index, shape, pose in the body frame)
    robot: Vec<(usize, SharedShape, Pose)>,
    /// Bounding sphere of each robot collider, in its shape frame: (centre, radius).
    spheres: Vec<(Vector, f32)>,
    /// (pole index, shape, world pose)
    poles: Vec<(usize, SharedShape, Pose)>,
    pole_aabbs: Vec<Aabb>,
    pairs: Vec<Pair>,
    n_bodies: usize,
    margin: f32,
    tolerance: f32,
    state: RefCell<State>,
}

/// Minimum signed clearances of one configuration, metres (negative: penetration depth).
/// Exact where below the margin; otherwise a lower bound (the AABB gap, ≥ margin).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StepClearance {
    /// Per robot body: min over poles and non-adjacent links.
    pub per_body: Vec<f64>,
    /// Per pole: min over robot bodies.
    pub per_pole: Vec<f64>,
    /// Min over everything (+∞ when there is nothing to measure).
    pub min: f64,
}

impl ClearanceModel {
    /// The model with exact distances below the margin (tolerance 0).
    pub fn new(
        robot: Vec<(usize, SharedShape, Pose)>,
        poles: Vec<(usize, SharedShape, Pose)>,
        adjacent: &[Vec<bool>],
        in_base_gripper: &[bool],
        held_pole: Option<usize>,
        margin: f64,
    ) -> ClearanceModel {
        let in_base = |k: usize| in_base_gripper[k];
        let mut pairs = Vec::new();
        for (a, (ka, _, _)) in robot.iter().enumerate() {
            for (pi, (pole, _, _)) in poles.iter().enumerate() {
                if !(in_base(*ka) && held_pole == Some(*pole)) {
                    pairs.push(Pair::Pole {
                        a,
                        body_a: *ka,
                        pole: pi,
                        pole_id: *pole,
                    });
                }
            }
            for (b, (kb, _, _)) in robot.iter().enumerate().skip(a + 1) {
                if !adjacent[*ka][*kb] {
                    pairs.push(Pair::Link {
                        a,
                        body_a: *ka,
                        b,
                        body_b: *kb,
                    });
                }
            }
        }
        let pole_aabbs = poles.iter().map(|(_, s, p)| s.compute_aabb(p)).collect();
        let spheres = robot
            .iter()
            .map(|(_, s, _)| {
                let b = s.compute_local_bounding_sphere();
                (b.center(), b.radius())
            })
            .collect();
        let state = State {
            travel: vec![0.0; robot.len()],
            exact: vec![None; pairs.len()],
            far: vec![NOT_FAR; pairs.len()],
            ..State::default()
        };
        ClearanceModel {
            robot,
            spheres,
            poles,
            pole_aabbs,
            pairs,
            n_bodies: adjacent.len(),
            margin: margin as f32,
            tolerance: 0.0,
            state: RefCell::new(state),
        }
    }

    /// Allows motion bounds within `tolerance` metres of the exact distance (see
    /// [`Self::compute`]).
    pub fn with_tolerance(mut self, tolerance: f64) -> ClearanceModel {
        self.tolerance = tolerance as f32;
        self
    }

    /// Exact parry queries so far (the rest were AABB gaps or coherence bounds).
    pub fn exact_queries(&self) -> usize {
        self.state.borrow().exact_queries
    }

    /// Clearances with the robot bodies at `body_poses` (world). A pair beyond the margin
    /// gets a lower bound ≥ margin: its AABB gap, or its last such bound minus how far both
    /// colliders can have travelled since. Below the margin a pair gets its exact signed
    /// distance, or, when collider `a` has moved by at most the tolerance relative to the
    /// other side since the pair's last exact query and the bound stays above the tolerance,
    /// that distance minus the motion bound (never above the exact one).
    pub fn compute(&self, body_poses: &[Pose]) -> StepClearance {
        let mut out = StepClearance::default();
        self.compute_into(body_poses.iter().copied(), &mut out);
        out
    }

    /// [`Self::compute`] into `out`, with the body poses from an iterator (no allocation once
    /// `out` has its size).
    pub fn compute_into(&self, body_poses: impl Iterator<Item = Pose>, out: &mut StepClearance) {
        let mut guard = self.state.borrow_mut();
        let State {
            bodies,
            poses,
            previous,
            travel,
            aabbs,
            exact,
            far,
            exact_queries,
        } = &mut *guard;
        bodies.clear();
        bodies.extend(body_poses);
        poses.clear();
        poses.extend(self.robot.iter().map(|(k, _, l)| bodies[*k] * *l));
        if previous.len() == poses.len() {
            for (i, (from, to)) in previous.iter().zip(poses.iter()).enumerate() {
                travel[i] += motion_bound(from, to, self.spheres[i]) as f64;
            }
        }
        previous.clone_from(poses);
        aabbs.clear();
        aabbs.resize(poses.len(), None);
        let StepClearance {
            per_body, per_pole, ..
        } = out;
        per_body.clear();
        per_body.resize(self.n_bodies, f64::INFINITY);
        per_pole.clear();
        per_pole.resize(self.poles.len(), f64::INFINITY);
        let margin = self.margin as f64;
        for (k, pair) in self.pairs.iter().enumerate() {
            let (a, travelled) = match *pair {
                Pair::Pole { a, .. } => (a, travel[a]),
                Pair::Link { a, b, .. } => (a, travel[a] + travel[b]),
            };
            let lb = far[k].bound - (travelled - far[k].travel);
            let d = if lb > margin {
                lb
            } else {
                let mut aabb = |i: usize| {
                    *aabbs[i].get_or_insert_with(|| world_aabb(&*self.robot[i].1, &poses[i]))
                };
                let aabb_a = aabb(a);
                let (shape_b, pose_b, aabb_b) = match *pair {
                    Pair::Pole { pole, .. } => {
                        let (_, s, p) = &self.poles[pole];
                        (s, p, self.pole_aabbs[pole])
                    }
                    Pair::Link { b, .. } => (&self.robot[b].1, &poses[b], aabb(b)),
                };
                let gap = aabb_gap(&aabb_a, &aabb_b);
                if gap > self.margin {
                    far[k] = Far {
                        bound: gap as f64,
                        travel: travelled,
                    };
                    gap as f64
                } else {
                    far[k] = NOT_FAR;
                    let cached = &mut exact[k];
                    let relative = pose_b.inv_mul(&poses[a]);
                    let bound = cached.and_then(|c| {
                        let moved = motion_bound(&c.relative, &relative, self.spheres[a]);
                        let lb = c.distance - moved;
                        (moved <= self.tolerance && lb > self.tolerance).then_some(lb)
                    });
                    match bound {
                        Some(lb) => lb.max(gap) as f64,
                        None => {
                            *exact_queries += 1;
                            let d =
                                signed_distance(&poses[a], &*self.robot[a].1, pose_b, &**shape_b);
                            *cached = Some(Exact {
                                distance: d as f32,
                                relative,
                            });
                            d
                        }
                    }
                }
            };
            let (body_a, other) = match *pair {
                Pair::Pole {
                    body_a, pole_id, ..
                } => (body_a, &mut per_pole[pole_id]),
                Pair::Link { body_a, body_b, .. } => (body_a, &mut per_body[body_b]),
            };
            if d < *other {
                *other = d;
            }
            if d < per_body[body_a] {
                per_body[body_a] = d;
            }
        }
        out.min = out.per_body.iter().copied().fold(f64::INFINITY, f64::min);
    }
}

/// How far any point of a shape with bounding sphere (centre c, radius r) in its own frame
/// moves between the relative poses `from` and `to`: |to·c − from·c| + 2 sin(θ/2) r, with θ
/// the rotation between them (|xyz| of the unit quaternion to·from⁻¹ is sin(θ/2)).
fn motion_bound(from: &Pose, to: &Pose, (c, r): (Vector, f32)) -> f32 {
    let dq = to.rotation * from.rotation.inverse();
    (to.transform_point(c) - from.transform_point(c)).length() + 2.0 * dq.xyz().length() * r
}

/// The world AABB of a shape; a cylinder's in closed form (half extent along world axis i:
/// h |aᵢ| + r √(1 − aᵢ²) for the unit axis a), not by six support-map queries.
fn world_aabb(shape: &dyn Shape, pose: &Pose) -> Aabb {
    match shape.as_cylinder() {
        Some(c) => {
            let axis = pose.rotation * Vector::Y;
            let half = axis.abs() * c.half_height
                + (Vector::ONE - axis * axis).max(Vector::ZERO).sqrt() * c.radius;
            Aabb::new(pose.translation - half, pose.translation + half)
        }
        None => shape.compute_aabb(pose),
    }
}

/// Euclidean distance between two AABBs (0 when they overlap): a lower bound on the
/// distance between anything they contain.
fn aabb_gap(a: &Aabb, b: &Aabb) -> f32 {
    let lo = (a.mins - b.maxs).max(Vector::ZERO);
    let hi = (b.mins - a.maxs).max(Vector::ZERO);
    (lo + hi).length()
}

/// parry's exact distance, made signed: when the shapes touch or overlap, minus the
/// penetration depth from the contact query.
fn signed_distance(p1: &Pose, s1: &dyn Shape, p2: &Pose, s2: &dyn Shape) -> f64 {
    match query::distance(p1, s1, p2, s2) {
        Ok(d) if d.distance > 0.0 => d.distance as f64,
        Ok(_) => match query::contact(p1, s1, p2, s2, 0.0) {
            Ok(Some(c)) => (c.dist as f64).min(0.0),
            _ => 0.0,
        },
        // Unsupported shape pair: no exact answer, fall back to "touching".
        Err(_) => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_distance_of_balls_matches_centre_distance_minus_radii() {
        let (a, b) = (Ball::new(0.5), Ball::new(0.25));
        for &x in &[2.0f32, 1.0, 0.75, 0.5, 0.1] {
            let d = signed_distance(&Pose::IDENTITY, &a, &Pose::translation(x, 0.0, 0.0), &b);
            assert!((d - (x as f64 - 0.75)).abs() < 1e-5, "x = {x}: {d}");
        }
    }

    #[test]
    fn closed_form_cylinder_aabb_matches_parrys_support_map_aabb() {
        let y = Cylinder::new(0.15, 0.045);
        for i in 0..500 {
            let f = i as f32 * 0.173;
            let p = Pose::new(
                Vector::new(f.sin(), f.cos(), 0.3 * f),
                Vector::new(1.3 * f, 0.5 - f, 0.7 * f.cos()),
            );
            let (a, b) = (world_aabb(&y, &p), y.compute_aabb(&p));
            assert!((a.mins - b.mins).abs().max_element() < 1e-5, "{a:?} {b:?}");
            assert!((a.maxs - b.maxs).abs().max_element() < 1e-5, "{a:?} {b:?}");
        }
    }

    #[test]
    fn aabb_gap_is_a_lower_bound_of_the_exact_distance() {
        let c = Cuboid::new(Vector::new(0.3, 0.1, 0.2));
        let y = Cylinder::new(0.4, 0.05);
        for i in 0..200 {
            let f = i as f32 * 0.37;
            let p1 = Pose::new(
                Vector::new(f.sin(), f.cos(), 0.3 * f.sin()),
                Vector::new(f, 0.5, -f),
            );
            let p2 = Pose::new(
                Vector::new(0.2, -f.sin(), f.cos()),
                Vector::new(0.1, f, 0.7),
            );
            let gap = aabb_gap(&c.compute_aabb(&p1), &y.compute_aabb(&p2)) as f64;
            let d = signed_distance(&p1, &c, &p2, &y);
            assert!(gap <= d.max(0.0) + 1e-5, "{gap} > {d}");
        }
    }

    #[test]
    fn coherent_clearance_is_a_lower_bound_within_tolerance_of_brute_force_on_a_smooth_path() {
        // Balls and boxes, whose parry distances are exact (GJK on a cylinder is not, to
        // ~0.3 mm in f32): body 1, a ball off its body origin, turns and sweeps past body 0,
        // through contact, and past a near and a far pole.
        let robot = vec![
            (0, SharedShape::cuboid(0.05, 0.02, 0.1), Pose::IDENTITY),
            (
                1,
                SharedShape::ball(0.04),
                Pose::translation(0.05, 0.0, 0.0),
            ),
        ];
        let poles = vec![
            (
                0,
                SharedShape::cuboid(1.0, 0.03, 0.03),
                Pose::translation(0.0, 0.3, 0.0),
            ),
            (
                1,
                SharedShape::cuboid(0.03, 1.0, 0.03),
                Pose::new(Vector::new(0.6, 0.0, 0.1), Vector::new(0.3, 0.0, 0.2)),
            ),
        ];
        let adjacent = vec![vec![true, false], vec![false, true]];
        let (margin, tol) = (0.05, 2e-4);
        let model = ClearanceModel::new(
            robot.clone(),
            poles.clone(),
            &adjacent,
            &[true, false],
            None,
            margin,
        )
        .with_tolerance(tol);
        let (mut worst_above, mut worst_below, mut far_below_margin) = (0.0f64, 0.0f64, 0);
        let n = 4000;
        for i in 0..n {
            let u = i as f32 / n as f32;
            // 1 ms steps of a ~0.3 m/s sweep with a turn of 0.8 rad/s.
            let body1 = Pose::new(
                Vector::new(0.2 * (3.0 * u).sin() + 0.1 * u, 0.05 + 0.15 * u, 0.02),
                Vector::new(0.0, 0.0, 3.2 * u),
            );
            let body_poses = [Pose::IDENTITY, body1];
            let got = model.compute(&body_poses);
            // Brute force: every pair, exact.
            let pose = |k: usize| body_poses[robot[k].0] * robot[k].2;
            let mut per_body = [f64::INFINITY; 2];
            let mut per_pole = [f64::INFINITY; 2];
            for (p, (_, s, pp)) in poles.iter().enumerate() {
                for (k, (body, sk, _)) in robot.iter().enumerate() {
                    let d = signed_distance(&pose(k), &**sk, pp, &**s);
                    per_body[*body] = per_body[*body].min(d);
                    per_pole[p] = per_pole[p].min(d);
                }
            }
            let d = signed_distance(&pose(0), &*robot[0].1, &pose(1), &*robot[1].1);
            per_body = [per_body[0].min(d), per_body[1].min(d)];
            for (x, y) in per_body
                .iter()
                .zip(&got.per_body)
                .chain(per_pole.iter().zip(&got.per_pole))
            {
                worst_above = worst_above.max(y - x);
                if *x < margin {
                    worst_below = worst_below.max(x - y);
                } else if *y < margin - 1e-6 {
                    far_below_margin += 1;
                }
            }
            let brute_min = per_body[0].min(per_body[1]);
            assert_eq!(brute_min <= 0.0, got.min <= 0.0, "step {i}: {got:?}");
        }
        let pair_queries = n * 5;
        println!(
            "exact queries {} of {pair_queries} pair evaluations, worst {worst_below:.2e} m \
             below, {worst_above:.2e} m above",
            model.exact_queries()
        );
        assert!(worst_above <= 1e-6, "{worst_above}");
        assert!(worst_below <= tol + 1e-6, "{worst_below}");
        assert_eq!(far_below_margin, 0);
        assert!(
            model.exact_queries() * 4 < pair_queries,
            "{}",
            model.exact_queries()
        );
    }
}
