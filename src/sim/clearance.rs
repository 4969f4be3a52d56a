//! Exact parry distances between the URDF collision shapes at the simulated poses, and
//! between them and the poles: the independent geometric judge of every step. An exact query
//! is made only where its answer matters: where the pair might touch (bound ≤ 0) or might
//! lower the minimum clearance of its link or pole over the run so far, below the margin.
//! Elsewhere a lower bound stands in: the pair's last value minus how far its shapes can have
//! moved since, or the AABB gap; and a pair that has barely moved since its last exact query
//! gets that distance minus the motion (temporal coherence, within a tolerance). A body's
//! clusters beyond the margin wait in a queue ordered by when their bound can next fall to
//! it, so each query looks only at the few within it and the few that come due.

use rapier3d::parry::bounding_volume::Aabb;
use rapier3d::parry::query;
use rapier3d::prelude::*;
use serde::Serialize;
use std::cell::RefCell;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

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

/// The other side of a cluster: a pole (index into the model's poles) or a robot body.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Side {
    Pole(usize),
    Body(usize),
}

/// The pairs of one robot body against one pole or one other body, `pairs[range]`: bounded
/// as a whole from the bodies' bounding spheres before any pair is looked at.
struct Cluster {
    body_a: usize,
    other: Side,
    range: std::ops::Range<usize>,
}

/// The clusters of one robot body against the poles, or against the other bodies,
/// `clusters[range]`: those far from the body are bounded as one.
struct Group {
    body: usize,
    /// Against bodies: their travel counts too, bounded by the summed travel of all bodies.
    links: bool,
    range: std::ops::Range<usize>,
}

/// The last exact distance of a pair and the pose of robot collider `a` in the frame of the
/// other side at that moment.
#[derive(Clone, Copy)]
struct Exact {
    distance: f32,
    relative: Pose,
}

/// A pair's last value (exact or a lower bound) and the summed travel of its bodies at
/// that moment (bound −∞: never measured).
#[derive(Clone, Copy)]
struct Last {
    bound: f64,
    travel: f64,
}

const UNKNOWN: Last = Last {
    bound: f64::NEG_INFINITY,
    travel: 0.0,
};

/// A cluster beyond the margin: its last value plus its group's travel at that moment. Its
/// bound now is `key` minus the group's travel now, so the smallest key is the next to fall
/// to the margin and, less the travel, the bound of every queued cluster.
#[derive(Clone, Copy)]
struct Due {
    key: f64,
    cluster: usize,
}

impl PartialEq for Due {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Due {}

impl PartialOrd for Due {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Reversed, so that `BinaryHeap` (a max-heap) pops the smallest key first.
impl Ord for Due {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .key
            .total_cmp(&self.key)
            .then(other.cluster.cmp(&self.cluster))
    }
}

/// Per-query scratch, kept to avoid allocations, and the per-pair caches.
#[derive(Default)]
struct State {
    bodies: Vec<Pose>,
    /// Per robot body: its pose at the previous query and the sum of its motion bounds (from
    /// its bounding sphere, so they bound every collider of the body) over the queries so far.
    body_previous: Vec<Pose>,
    body_travel: Vec<f64>,
    cluster_last: Vec<Last>,
    /// Per group: the clusters looked at each query (sorted), and the others, queued by
    /// when their bound can fall to the margin.
    group_near: Vec<Vec<usize>>,
    group_far: Vec<BinaryHeap<Due>>,
    /// The clusters looked at this query, with whether they come from the queue.
    looked_at: Vec<(usize, bool)>,
    /// Robot collider world poses and AABBs of this query, made when first needed.
    placed: Vec<Option<(Pose, Aabb)>>,
    exact: Vec<Option<Exact>>,
    last: Vec<Last>,
    /// Minimum clearance per body and per pole over the queries since the last reset.
    run_body: Vec<f64>,
    run_pole: Vec<f64>,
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
    /// Sorted by cluster.
    pairs: Vec<Pair>,
    clusters: Vec<Cluster>,
    groups: Vec<Group>,
    /// Bounding sphere of each body's colliders, in the body frame.
    body_spheres: Vec<(Vector, f32)>,
    margin: f32,
    tolerance: f32,
    state: RefCell<State>,
}

/// Minimum signed clearances over a run, metres (negative: penetration depth): exact below
/// the margin (within the tolerance), lower bounds above it.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RunClearance {
    /// Per robot body: min over poles and non-adjacent links.
    pub per_body: Vec<f64>,
    /// Per pole: min over robot bodies.
    pub per_pole: Vec<f64>,
}

/// Every pair whose clearance is measured: each robot collider against each pole (but the
/// base gripper's against the pole it holds) and against each non-adjacent robot collider.
fn pairs(
    robot: &[(usize, SharedShape, Pose)],
    poles: &[(usize, SharedShape, Pose)],
    adjacent: &[Vec<bool>],
    in_base: &[bool],
    held_pole: Option<usize>,
) -> Vec<Pair> {
    let mut pairs = Vec::new();
    for (a, (ka, _, _)) in robot.iter().enumerate() {
        for (pi, (pole, _, _)) in poles.iter().enumerate() {
            if !(in_base[*ka] && held_pole == Some(*pole)) {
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
    pairs.sort_by_key(side);
    pairs
}

/// The body and the other side of a pair.
fn side(p: &Pair) -> (usize, Side) {
    match *p {
        Pair::Pole {
            body_a, pole_id, ..
        } => (body_a, Side::Pole(pole_id)),
        Pair::Link { body_a, body_b, .. } => (body_a, Side::Body(body_b)),
    }
}

/// The runs of `pairs` (sorted by [`side`]) between one body and one other side.
fn clusters(pairs: &[Pair]) -> Vec<Cluster> {
    let mut clusters: Vec<Cluster> = Vec::new();
    for (k, p) in pairs.iter().enumerate() {
        let (body_a, other) = side(p);
        match clusters.last_mut() {
            Some(c) if c.body_a == body_a && c.other == other => c.range.end = k + 1,
            _ => clusters.push(Cluster {
                body_a,
                other,
                range: k..k + 1,
            }),
        }
    }
    clusters
}

/// The runs of `clusters` of one body against poles, or against links.
fn groups(clusters: &[Cluster]) -> Vec<Group> {
    let mut groups: Vec<Group> = Vec::new();
    for (ci, c) in clusters.iter().enumerate() {
        let links = matches!(c.other, Side::Body(_));
        match groups.last_mut() {
            Some(g) if g.body == c.body_a && g.links == links => g.range.end = ci + 1,
            _ => groups.push(Group {
                body: c.body_a,
                links,
                range: ci..ci + 1,
            }),
        }
    }
    groups
}

/// Per body, a sphere (body frame) containing the bounding spheres of its colliders.
fn body_spheres(
    robot: &[(usize, SharedShape, Pose)],
    spheres: &[(Vector, f32)],
    n_bodies: usize,
) -> Vec<(Vector, f32)> {
    (0..n_bodies)
        .map(|k| {
            let mine: Vec<(Vector, f32)> = robot
                .iter()
                .zip(spheres)
                .filter(|((body, _, _), _)| *body == k)
                .map(|((_, _, local), (c, r))| (local.transform_point(*c), *r))
                .collect();
            let n = mine.len().max(1) as f32;
            let centre = mine.iter().map(|(c, _)| *c).sum::<Vector>() / n;
            let radius = mine
                .iter()
                .map(|(c, r)| (*c - centre).length() + r)
                .fold(0.0, f32::max);
            (centre, radius)
        })
        .collect()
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
        let pairs = pairs(&robot, &poles, adjacent, in_base_gripper, held_pole);
        let clusters = clusters(&pairs);
        let groups = groups(&clusters);
        let pole_aabbs = poles.iter().map(|(_, s, p)| s.compute_aabb(p)).collect();
        let spheres: Vec<(Vector, f32)> = robot
            .iter()
            .map(|(_, s, _)| {
                let b = s.compute_local_bounding_sphere();
                (b.center(), b.radius())
            })
            .collect();
        let n_bodies = adjacent.len();
        let body_spheres = body_spheres(&robot, &spheres, n_bodies);
        let state = State {
            body_travel: vec![0.0; n_bodies],
            cluster_last: vec![UNKNOWN; clusters.len()],
            // Every cluster is looked at by the first query (its last value is unknown).
            group_near: groups.iter().map(|g| g.range.clone().collect()).collect(),
            group_far: vec![BinaryHeap::new(); groups.len()],
            exact: vec![None; pairs.len()],
            last: vec![UNKNOWN; pairs.len()],
            run_body: vec![f64::INFINITY; adjacent.len()],
            run_pole: vec![f64::INFINITY; poles.len()],
            ..State::default()
        };
        ClearanceModel {
            robot,
            spheres,
            poles,
            pole_aabbs,
            pairs,
            clusters,
            groups,
            body_spheres,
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

    /// Exact parry queries so far (the rest were AABB gaps or motion bounds).
    pub fn exact_queries(&self) -> usize {
        self.state.borrow().exact_queries
    }

    /// Starts a new run: the minima that decide which pairs need an exact query are forgotten.
    pub fn reset_minima(&self) {
        let mut s = self.state.borrow_mut();
        s.run_body.fill(f64::INFINITY);
        s.run_pole.fill(f64::INFINITY);
    }

    /// The minimum clearance with the robot bodies at `body_poses` (world): a lower bound,
    /// exact where ≤ 0 (+∞ when there is nothing to measure). A pair gets a lower bound — its
    /// last value minus how far its bodies can have travelled since, else its AABB gap — when
    /// that bound exceeds the margin, or is positive and not below the minima of the run so
    /// far of its link and of its pole or other link. Otherwise it gets its exact signed
    /// distance or, when collider `a` has moved by at most the tolerance relative to the other
    /// side since the pair's last exact query and the bound stays above the tolerance, that
    /// distance minus the motion bound (never above the exact one). No allocation once warm.
    pub fn compute(&self, body_poses: impl IntoIterator<Item = Pose>) -> f64 {
        let mut guard = self.state.borrow_mut();
        let s = &mut *guard;
        s.bodies.clear();
        s.bodies.extend(body_poses);
        if s.body_previous.len() == s.bodies.len() {
            for (k, (from, to)) in s.body_previous.iter().zip(&s.bodies).enumerate() {
                s.body_travel[k] += motion_bound(from, to, self.body_spheres[k]) as f64;
            }
        }
        s.body_previous.clone_from(&s.bodies);
        s.placed.clear();
        s.placed.resize(self.robot.len(), None);
        let margin = self.margin as f64;
        let all_travel: f64 = s.body_travel.iter().sum();
        // Over the clusters looked at and the bound of the queued ones.
        let mut min = f64::INFINITY;
        let mut looked_at = std::mem::take(&mut s.looked_at);
        for (gi, group) in self.groups.iter().enumerate() {
            let travelled = if group.links {
                all_travel
            } else {
                s.body_travel[group.body]
            };
            // The clusters within the margin at their last value, and the queued ones whose
            // bound has fallen to it: only these are looked at, not all of a body's clusters
            // (in a large truss some cluster beyond the margin comes within it at nearly
            // every query).
            looked_at.clear();
            looked_at.extend(s.group_near[gi].drain(..).map(|ci| (ci, false)));
            while let Some(due) = s.group_far[gi].peek() {
                if due.key - travelled > margin {
                    break;
                }
                looked_at.push((due.cluster, true));
                s.group_far[gi].pop();
            }
            let mut near = std::mem::take(&mut s.group_near[gi]);
            for &(ci, was_far) in &looked_at {
                let d = self.cluster(ci, was_far, s);
                min = min.min(d);
                if d <= margin {
                    near.push(ci);
                } else {
                    s.group_far[gi].push(Due {
                        key: d + travelled,
                        cluster: ci,
                    });
                }
            }
            near.sort_unstable();
            s.group_near[gi] = near;
            if let Some(due) = s.group_far[gi].peek() {
                min = min.min(due.key - travelled);
            }
        }
        s.looked_at = looked_at;
        min
    }

    /// The minima per body and per pole over the queries since [`Self::reset_minima`]. A
    /// queued cluster (beyond the margin at its last value) was above the margin all the time
    /// since, and above that value minus the travel since.
    pub fn run_minima(&self) -> RunClearance {
        let s = self.state.borrow();
        let mut out = RunClearance {
            per_body: s.run_body.clone(),
            per_pole: s.run_pole.clone(),
        };
        let margin = self.margin as f64;
        for (gi, group) in self.groups.iter().enumerate() {
            for ci in group.range.clone() {
                if s.group_near[gi].binary_search(&ci).is_ok() {
                    continue;
                }
                let c = &self.clusters[ci];
                let lb = s.cluster_last[ci].bound
                    - (self.travelled(c, &s.body_travel) - s.cluster_last[ci].travel);
                let other = match c.other {
                    Side::Pole(p) => &mut out.per_pole[p],
                    Side::Body(b) => &mut out.per_body[b],
                };
                *other = other.min(lb.max(margin));
                out.per_body[c.body_a] = out.per_body[c.body_a].min(lb.max(margin));
            }
        }
        out
    }

    /// The travel bound of a cluster's two sides so far.
    fn travelled(&self, c: &Cluster, body_travel: &[f64]) -> f64 {
        match c.other {
            Side::Pole(_) => body_travel[c.body_a],
            Side::Body(b) => body_travel[c.body_a] + body_travel[b],
        }
    }

    /// The value of pair `k` (its bodies placed by `s.bodies`, which travelled `travelled`):
    /// its AABB gap where `skip(gap)`, else its exact signed distance or, when collider `a`
    /// moved by at most the tolerance relative to the other side since the pair's last exact
    /// query, that distance minus the motion bound (see [`Self::compute`]).
    fn pair_value(
        &self,
        k: usize,
        travelled: f64,
        s: &mut State,
        skip: impl Fn(f64) -> bool,
    ) -> f64 {
        let pair = self.pairs[k];
        let a = match pair {
            Pair::Pole { a, .. } | Pair::Link { a, .. } => a,
        };
        let (bodies, placed) = (&s.bodies, &mut s.placed);
        let mut place = |i: usize| {
            *placed[i].get_or_insert_with(|| {
                let (body, shape, local) = &self.robot[i];
                let pose = bodies[*body] * *local;
                (pose, world_aabb(&**shape, &pose))
            })
        };
        let (pose_a, aabb_a) = place(a);
        let (shape_b, (pose_b, aabb_b)) = match pair {
            Pair::Pole { pole, .. } => {
                let (_, s, p) = &self.poles[pole];
                (s, (*p, self.pole_aabbs[pole]))
            }
            Pair::Link { b, .. } => (&self.robot[b].1, place(b)),
        };
        let gap = aabb_gap(&aabb_a, &aabb_b) as f64;
        let d = if skip(gap) {
            gap
        } else {
            let cached = &mut s.exact[k];
            let relative = pose_b.inv_mul(&pose_a);
            let bound = cached.and_then(|c| {
                let moved = motion_bound(&c.relative, &relative, self.spheres[a]);
                let lb = c.distance - moved;
                (moved <= self.tolerance && lb > self.tolerance).then_some(lb)
            });
            match bound {
                Some(lb) => (lb as f64).max(gap),
                None => {
                    s.exact_queries += 1;
                    let d = signed_distance(
                        &pose_a,
                        &*self.robot[a].1,
                        &pose_b,
                        &**shape_b,
                        self.margin,
                    );
                    *cached = Some(Exact {
                        distance: d as f32,
                        relative,
                    });
                    d
                }
            }
        };
        s.last[k] = Last {
            bound: d,
            travel: travelled,
        };
        d
    }

    /// The value of cluster `ci`: its last value minus the travel since, when that is neither
    /// a possible contact nor a possible new minimum of the run, else the minimum over its
    /// pairs (each bounded the same way before an AABB gap or an exact query). Folded into
    /// the run minima; for a cluster `was_far` (queued since its last value), so is the bound
    /// it has now, which held all that time, kept at the margin (which it exceeded while
    /// queued) so that exact minima below it stay exact.
    fn cluster(&self, ci: usize, was_far: bool, s: &mut State) -> f64 {
        let cluster = &self.clusters[ci];
        let margin = self.margin as f64;
        let body_a = cluster.body_a;
        let travelled = self.travelled(cluster, &s.body_travel);
        let run_other = match cluster.other {
            Side::Pole(p) => s.run_pole[p],
            Side::Body(b) => s.run_body[b],
        };
        let run_own = s.run_body[body_a];
        // Neither a possible contact nor a possible new minimum of the run.
        let skip = |lb: f64, best: f64| {
            lb > margin || (lb > 0.0 && lb >= run_other.min(best) && lb >= run_own.min(best))
        };
        let lb = s.cluster_last[ci].bound - (travelled - s.cluster_last[ci].travel);
        let d = if skip(lb, f64::INFINITY) {
            lb
        } else {
            let mut best = f64::INFINITY;
            for k in cluster.range.clone() {
                let lb = s.last[k].bound - (travelled - s.last[k].travel);
                let d = if skip(lb, best) {
                    lb
                } else {
                    self.pair_value(k, travelled, s, |gap| skip(gap, best))
                };
                best = best.min(d);
            }
            s.cluster_last[ci] = Last {
                bound: best,
                travel: travelled,
            };
            best
        };
        let folded = if was_far && lb > f64::NEG_INFINITY {
            d.min(lb.max(margin))
        } else {
            d
        };
        let run_other = match cluster.other {
            Side::Pole(p) => &mut s.run_pole[p],
            Side::Body(b) => &mut s.run_body[b],
        };
        *run_other = run_other.min(folded);
        s.run_body[body_a] = s.run_body[body_a].min(folded);
        d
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
/// penetration depth from the contact query. A zero distance is confirmed by the contact
/// query with `prediction`, whose distance (negative: the penetration depth) is taken; at
/// none the shapes are `prediction` apart at least. parry's f32 distance between a
/// cylinder and a cuboid 8.7 mm apart came out 0 (test
/// `a_zero_distance_of_separated_shapes_is_corrected_by_the_contact_query`), and the
/// judge failed a plan on it.
fn signed_distance(p1: &Pose, s1: &dyn Shape, p2: &Pose, s2: &dyn Shape, prediction: f32) -> f64 {
    match query::distance(p1, s1, p2, s2) {
        Ok(d) if d.distance > 0.0 => d.distance as f64,
        Ok(_) => match query::contact(p1, s1, p2, s2, prediction) {
            Ok(Some(c)) => c.dist as f64,
            Ok(None) => prediction as f64,
            Err(_) => 0.0,
        },
        // Unsupported shape pair: no exact answer, fall back to "touching".
        Err(_) => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zero_distance_of_separated_shapes_is_corrected_by_the_contact_query() {
        // Link m5 of Climbot-6D and a square pole of a generated truss, as simulated: parry's
        // f64 distance between them is 8.67 mm, its f32 distance 0.
        let cylinder = Cylinder::new(0.05, 0.045);
        let cuboid = Cuboid::new(Vector::new(1.1537585, 0.01875, 0.01875));
        let p1 = Pose::from_parts(
            Vector::new(-1.8962808, 1.7161281, 1.3408206),
            Rotation::from_xyzw(-0.17076674, -0.23638296, 0.93978894, 0.17820874),
        );
        let p2 = Pose::from_parts(
            Vector::new(-1.6108148, 1.9234062, 1.3242092),
            Rotation::from_xyzw(-0.05575087, 0.4269973, 0.8167132, -0.38411537),
        );
        let d = signed_distance(&p1, &cylinder, &p2, &cuboid, 0.05);
        assert!((d - 0.00867).abs() < 2e-4, "{d}");
        // Well apart, parry's distance is positive and stands as it is.
        let far = Pose::from_parts(p2.translation + Vector::new(0.0, 0.0, 1.0), p2.rotation);
        let d = signed_distance(&p1, &cylinder, &far, &cuboid, 0.05);
        assert!(d >= 0.05, "{d}");
    }

    #[test]
    fn signed_distance_of_balls_matches_centre_distance_minus_radii() {
        let (a, b) = (Ball::new(0.5), Ball::new(0.25));
        for &x in &[2.0f32, 1.0, 0.75, 0.5, 0.1] {
            let d = signed_distance(
                &Pose::IDENTITY,
                &a,
                &Pose::translation(x, 0.0, 0.0),
                &b,
                0.05,
            );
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
            let d = signed_distance(&p1, &c, &p2, &y, 1.0);
            assert!(gap <= d.max(0.0) + 1e-5, "{gap} > {d}");
        }
    }

    #[test]
    fn lazy_clearance_bounds_each_step_and_has_the_run_minima_of_brute_force_on_a_smooth_path() {
        // 1 ms steps of a ~0.3 m/s sweep with a turn of 0.8 rad/s.
        let n = 4000;
        let exact = against_brute_force(n, 0, |i| {
            let u = i as f32 / n as f32;
            Pose::new(
                Vector::new(0.2 * (3.0 * u).sin() + 0.1 * u, 0.05 + 0.15 * u, 0.02),
                Vector::new(0.0, 0.0, 3.2 * u),
            )
        });
        assert!(exact * 4 < n * 8, "{exact}");
    }

    /// A random walk of `n` poses from the origin in 2 mm / 0.01 rad steps, kept within the
    /// box `lo`–`hi`, with a jump of up to 0.4 m / 3 rad at a step with probability `jump`
    /// (as `set_configuration` teleports the robot).
    fn random_walk(seed: u64, n: usize, jump: f64, lo: Vector, hi: Vector) -> Vec<Pose> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut pose = Pose::IDENTITY;
        (0..n)
            .map(|_| {
                let (step, turn) = if rng.gen_bool(jump) {
                    (0.4, 3.0)
                } else {
                    (0.002, 0.01)
                };
                let mut v = || {
                    Vector::new(
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                        rng.gen_range(-1.0..1.0),
                    )
                };
                let (dp, dr) = (v() * step, v() * turn);
                let t = (pose.translation + dp).clamp(lo, hi);
                pose = Pose::from_parts(t, Pose::new(Vector::ZERO, dr).rotation * pose.rotation);
                pose
            })
            .collect()
    }

    #[test]
    fn lazy_clearance_bounds_each_step_and_has_the_run_minima_of_brute_force_through_jumps() {
        // A jump anywhere in the scene every ~50 queries, through contact and far from things:
        // never onto the far pole (x = 0.6), sometimes onto the near one (y = 0.3).
        let walk = random_walk(
            3,
            3000,
            0.02,
            Vector::splat(-0.3),
            Vector::new(0.45, 0.25, 0.3),
        );
        against_brute_force(walk.len(), 0, |i| walk[i]);
    }

    /// A walk among 60 more poles, near and far: the queue of clusters beyond the margin
    /// brings each back in time.
    #[test]
    fn lazy_clearance_among_many_poles_has_the_run_minima_of_brute_force() {
        let walk = random_walk(5, 2000, 0.01, Vector::splat(-0.4), Vector::splat(0.4));
        against_brute_force(walk.len(), 60, |i| walk[i]);
    }

    type Colliders = Vec<(usize, SharedShape, Pose)>;

    /// The robot's colliders and the poles of [`against_brute_force`].
    fn brute_force_scene(extra_poles: usize) -> (Colliders, Colliders) {
        // Balls and boxes, whose parry distances are exact to a few µm (GJK on a cylinder is
        // only to ~0.3 mm in f32): body 1, a ball and a box off its body origin, moves past body 0,
        // through contact, and past a near and a far pole.
        let robot = vec![
            (0, SharedShape::cuboid(0.05, 0.02, 0.1), Pose::IDENTITY),
            (
                1,
                SharedShape::ball(0.04),
                Pose::translation(0.05, 0.0, 0.0),
            ),
            (
                1,
                SharedShape::cuboid(0.02, 0.03, 0.01),
                Pose::new(Vector::new(-0.06, 0.02, 0.0), Vector::new(0.0, 0.0, 0.5)),
            ),
        ];
        let mut poles = vec![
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
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(9);
        for k in 0..extra_poles {
            use rand::Rng;
            let mut v = |r: f32| {
                Vector::new(
                    rng.gen_range(-r..r),
                    rng.gen_range(-r..r),
                    rng.gen_range(-r..r),
                )
            };
            let (at, turn) = (v(1.0), v(3.0));
            poles.push((
                2 + k,
                SharedShape::cuboid(0.3, 0.01, 0.01),
                Pose::new(at, turn),
            ));
        }
        (robot, poles)
    }

    /// Exact minimum distances per body and per pole, every pair queried.
    fn brute_force(robot: &Colliders, poles: &Colliders, body_poses: &[Pose; 2]) -> Vec<f64> {
        let pose = |k: usize| body_poses[robot[k].0] * robot[k].2;
        let mut per_body = [f64::INFINITY; 2];
        let mut per_pole = vec![f64::INFINITY; poles.len()];
        for (p, (_, s, pp)) in poles.iter().enumerate() {
            for (k, (body, sk, _)) in robot.iter().enumerate() {
                let d = signed_distance(&pose(k), &**sk, pp, &**s, 1.0);
                per_body[*body] = per_body[*body].min(d);
                per_pole[p] = per_pole[p].min(d);
            }
        }
        for k in 1..robot.len() {
            let d = signed_distance(&pose(0), &*robot[0].1, &pose(k), &*robot[k].1, 1.0);
            per_body = [per_body[0].min(d), per_body[1].min(d)];
        }
        per_body.iter().chain(&per_pole).copied().collect()
    }

    /// Runs the model over body 1 at `body1_at(i)` (body 0 fixed), with `extra_poles` more
    /// thin boxes scattered over 2 m, and checks each step's minimum and the run minima so
    /// far against brute-force exact distances; the number of exact queries it made.
    fn against_brute_force(
        n: usize,
        extra_poles: usize,
        body1_at: impl Fn(usize) -> Pose,
    ) -> usize {
        let (robot, poles) = brute_force_scene(extra_poles);
        let n_poles = poles.len();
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
        // Minima so far per body then per pole: brute force, and the model's.
        let (mut run_brute, mut run_got) = (
            vec![f64::INFINITY; 2 + n_poles],
            vec![f64::INFINITY; 2 + n_poles],
        );
        for i in 0..n {
            let body_poses = [Pose::IDENTITY, body1_at(i)];
            let got = model.compute(body_poses);
            let brute = brute_force(&robot, &poles, &body_poses);
            let brute_min = brute[0].min(brute[1]);
            worst_above = worst_above.max(got - brute_min);
            assert_eq!(brute_min <= 0.0, got <= 0.0, "step {i}: {got}");
            for (k, x) in brute.iter().enumerate() {
                run_brute[k] = run_brute[k].min(*x);
            }
            let run = model.run_minima();
            for (k, y) in run.per_body.iter().chain(&run.per_pole).enumerate() {
                let x = run_brute[k];
                worst_above = worst_above.max(y - x);
                if x < margin {
                    worst_below = worst_below.max(x - y);
                } else if *y < margin - 1e-6 {
                    far_below_margin += 1;
                }
                run_got[k] = *y;
            }
        }
        let pair_queries = n * (2 + 2 * n_poles);
        println!(
            "exact queries {} of {pair_queries} pair evaluations; run minima {run_brute:?}, \
             reported {run_got:?}: worst {worst_below:.2e} m below them, {worst_above:.2e} m above",
            model.exact_queries()
        );
        // parry's f32 distances here are good to a few µm: where the jump walk reads 1.6 µm
        // above, f64 parry puts the exact distance 0.1 µm under the model's value.
        assert!(worst_above <= 5e-6, "{worst_above}");
        assert!(worst_below <= tol + 5e-6, "{worst_below}");
        assert_eq!(far_below_margin, 0);
        model.exact_queries()
    }
}
