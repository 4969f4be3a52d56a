//! Exact parry distances between the URDF collision shapes at the simulated poses, and
//! between them and the poles: the independent geometric judge of every step. Pairs whose
//! AABBs are farther apart than a margin are bounded below by the AABB gap instead.

use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query;
use rapier3d::prelude::*;
use serde::Serialize;

/// One collider pair to measure: robot collider `a` against robot collider or pole `b`.
#[derive(Clone, Copy)]
enum Pair {
    Pole { a: usize, pole: usize },
    Link { a: usize, b: usize },
}

/// The shapes and the candidate pairs, fixed at construction.
pub struct ClearanceModel {
    /// (body index, shape, pose in the body frame)
    robot: Vec<(usize, SharedShape, Pose)>,
    /// (pole index, shape, world pose)
    poles: Vec<(usize, SharedShape, Pose)>,
    pole_aabbs: Vec<Aabb>,
    pairs: Vec<Pair>,
    n_bodies: usize,
    margin: f32,
}

/// Minimum signed clearances of one configuration, metres (negative: penetration depth).
/// Exact where below the margin; otherwise a lower bound (the AABB gap, ≥ margin).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepClearance {
    /// Per robot body: min over poles and non-adjacent links.
    pub per_body: Vec<f64>,
    /// Per pole: min over robot bodies.
    pub per_pole: Vec<f64>,
    /// Min over everything (+∞ when there is nothing to measure).
    pub min: f64,
}

impl ClearanceModel {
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
                    pairs.push(Pair::Pole { a, pole: pi });
                }
            }
            for (b, (kb, _, _)) in robot.iter().enumerate().skip(a + 1) {
                if !adjacent[*ka][*kb] {
                    pairs.push(Pair::Link { a, b });
                }
            }
        }
        let pole_aabbs = poles.iter().map(|(_, s, p)| s.compute_aabb(p)).collect();
        ClearanceModel {
            robot,
            poles,
            pole_aabbs,
            pairs,
            n_bodies: adjacent.len(),
            margin: margin as f32,
        }
    }

    /// Clearances with the robot bodies at `body_poses` (world).
    pub fn compute(&self, body_poses: &[Pose]) -> StepClearance {
        let poses: Vec<Pose> = self
            .robot
            .iter()
            .map(|(k, _, l)| body_poses[*k] * *l)
            .collect();
        let aabbs: Vec<Aabb> = self
            .robot
            .iter()
            .zip(&poses)
            .map(|((_, s, _), p)| s.compute_aabb(p))
            .collect();
        let mut per_body = vec![f64::INFINITY; self.n_bodies];
        let mut per_pole = vec![f64::INFINITY; self.poles.len()];
        for pair in &self.pairs {
            let (a, shape_b, pose_b, aabb_b) = match *pair {
                Pair::Pole { a, pole } => {
                    let (_, s, p) = &self.poles[pole];
                    (a, s, p, &self.pole_aabbs[pole])
                }
                Pair::Link { a, b } => (a, &self.robot[b].1, &poses[b], &aabbs[b]),
            };
            let gap = aabb_gap(&aabbs[a], aabb_b);
            let d = if gap > self.margin {
                gap as f64
            } else {
                signed_distance(&poses[a], &*self.robot[a].1, pose_b, &**shape_b)
            };
            let ka = self.robot[a].0;
            per_body[ka] = per_body[ka].min(d);
            match *pair {
                Pair::Pole { pole, .. } => {
                    let p = self.poles[pole].0;
                    per_pole[p] = per_pole[p].min(d);
                }
                Pair::Link { b, .. } => {
                    let kb = self.robot[b].0;
                    per_body[kb] = per_body[kb].min(d);
                }
            }
        }
        let min = per_body.iter().copied().fold(f64::INFINITY, f64::min);
        StepClearance {
            per_body,
            per_pole,
            min,
        }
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
}
