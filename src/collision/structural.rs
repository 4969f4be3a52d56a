//! Self pairs that cannot touch within the joint limits, proven once per robot by branch and
//! bound over the joints between the two links.
//!
//! Non-adjacent links that never come near each other (on Climbot, tubes two joints or
//! more apart along a straight stretch of the chain: m1–m3 are 8 cm apart at least) cost the
//! checker a row per check and the motion validator an entry per stride, for nothing. A pair
//! whose proven clearance exceeds the checker's margin can never be in collision, so the
//! checker leaves it out. The pairs that bound the most strides,
//! the first tube beyond a t-joint and the gripper before it (1 cm apart where plans go),
//! can touch within the limits (−3.4 mm at one of 40 000 random configurations) and stay.
//!
//! The bound: for a box of joint values, the far link's capsules, cut into pieces of at most
//! `PIECE_M`, are placed at the box's centre; a piece moves (relative to the near link) by at
//! most `Σ_j ρ_j·h_j` over the box, `h_j` the box's half-width in joint `j` and `ρ_j` a bound
//! over the box of the piece's distance from joint `j`'s axis. Joint `j`'s axis is rigid
//! with the links beyond it, so the last joint's `ρ` is exact and the others grow by what
//! the joints beyond them can move the piece: `ρ_j = d_j + Σ_{i beyond j} ρ_i·h_i` (`d_j` at
//! the centre; a distance from a line is convex along a segment, so the ends bound a piece).
//! The box's clearance is then at least the centre's piece clearances less those motions.
//! Boxes are split best first (lowest bound first) until the lowest bound is within
//! `TOLERANCE_M` of the lowest clearance seen, a clearance ≤ 0 is seen (the pair can touch),
//! or `MAX_BOXES` are spent; the lowest bound is the proven clearance either way. A pair
//! that touches at one of `SCREEN_SAMPLES` random configurations is not searched. The whole
//! robot is proven once per `Robot`.

use super::segment::segment_distance_squared;
use crate::robot::capsule::Capsule;
use crate::robot::{JointScrew, MAX_DOF, Robot};
use crate::world::Gripper;
use nalgebra::{Isometry3, Point3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Longest piece (m) of a far capsule's segment in the bound...
const PIECE_M: f64 = 0.01;
/// ...unless that makes more pieces than this (a URDF's link may be metres long: the bound
/// holds for pieces of any length, it only loosens).
const MAX_PIECES: usize = 256;
/// The search stops once the proven clearance is this close (m) to the lowest one seen.
const TOLERANCE_M: f64 = 0.001;
/// Box evaluations per pair before the search stops with what it has proven.
const MAX_BOXES: usize = 300;
/// Random configurations tried before a proof (`touches_at_random`).
const SCREEN_SAMPLES: usize = 256;

/// A proven lower bound of the clearance (distance less radii, m) of links `a` and `b` over
/// every configuration within the joint limits; `f64::NEG_INFINITY` where nothing is proven
/// (the same link, adjacent groups, links not on one chain, or a pair that can touch).
/// Computed for all pairs of the robot on first use.
pub fn proven_self_clearance(robot: &Robot, a: usize, b: usize) -> f64 {
    let n = robot.links.len();
    robot
        .self_clearances()
        .get_or_init(|| proven_self_clearances(robot))[a * n + b]
}

/// Proves every pair of `robot` now (else on the first [`proven_self_clearance`]).
pub fn prove_self_pairs(robot: &Robot) {
    robot
        .self_clearances()
        .get_or_init(|| proven_self_clearances(robot));
}

/// [`proven_self_clearance`] of every pair of links, row-major over `robot.links`.
fn proven_self_clearances(robot: &Robot) -> Vec<f64> {
    let n = robot.links.len();
    let mut out = vec![f64::NEG_INFINITY; n * n];
    let chains = robot.link_chains(Gripper::G1);
    // Fixed seed: the same bounds in every run.
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for a in 0..n {
        for b in a + 1..n {
            let (la, lb) = (&robot.links[a], &robot.links[b]);
            if la.capsules.is_empty()
                || lb.capsules.is_empty()
                || robot.groups_adjacent(la.group, lb.group)
            {
                continue;
            }
            let (near, far, joints) = if chains[b].starts_with(&chains[a]) {
                (a, b, chains[b][chains[a].len()..].to_vec())
            } else if chains[a].starts_with(&chains[b]) {
                (b, a, chains[a][chains[b].len()..].to_vec())
            } else {
                continue;
            };
            let bound = if touches_at_random(robot, near, far, &mut rng) {
                f64::NEG_INFINITY
            } else {
                prove(robot, near, far, &joints)
            };
            out[a * n + b] = bound;
            out[b * n + a] = bound;
        }
    }
    out
}

/// Whether links `near` and `far` touch (clearance ≤ 0) at one of `SCREEN_SAMPLES` random
/// configurations within the limits: such a pair is not worth a proof (most of the cost
/// otherwise: 0.3 s for Climbot-6D's g1–g2).
fn touches_at_random(robot: &Robot, near: usize, far: usize, rng: &mut ChaCha8Rng) -> bool {
    let mut poses = vec![Isometry3::identity(); robot.links.len()];
    (0..SCREEN_SAMPLES).any(|_| {
        let q: Vec<f64> = robot
            .joints
            .iter()
            .map(|j| {
                if j.lower.is_finite() && j.upper.is_finite() && j.lower < j.upper {
                    rng.gen_range(j.lower..=j.upper)
                } else {
                    0.0
                }
            })
            .collect();
        robot.link_poses_into(Gripper::G1, &q, &mut poses);
        link_clearance(robot, &poses, near, far) <= 0.0
    })
}

/// The exact clearance of links `a` and `b` of the capsule model at link poses `poses`.
fn link_clearance(robot: &Robot, poses: &[Isometry3<f64>], a: usize, b: usize) -> f64 {
    let mut best = f64::INFINITY;
    for x in &robot.links[a].capsules {
        let x = x.transformed(&poses[a]);
        for y in &robot.links[b].capsules {
            let y = y.transformed(&poses[b]);
            let d = segment_distance_squared(&x.a, &x.b, &y.a, &y.b).sqrt() - x.radius - y.radius;
            best = best.min(d);
        }
    }
    best
}

/// A box of joint values (only `joints` of the pair vary) and its proven clearance.
struct JointBox {
    lo: [f64; MAX_DOF],
    hi: [f64; MAX_DOF],
    bound: f64,
    /// The joint to split next: the one whose half-width moves the pieces most.
    split: usize,
}

impl PartialEq for JointBox {
    fn eq(&self, other: &Self) -> bool {
        self.bound == other.bound
    }
}
impl Eq for JointBox {}
impl PartialOrd for JointBox {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for JointBox {
    /// Lowest bound first out of the (max-)heap.
    fn cmp(&self, other: &Self) -> Ordering {
        other.bound.total_cmp(&self.bound)
    }
}

/// The pieces of link `far`'s capsules in its own frame: (a, b, radius).
fn pieces(robot: &Robot, far: usize) -> Vec<(Point3<f64>, Point3<f64>, f64)> {
    let mut out = Vec::new();
    for c in &robot.links[far].capsules {
        let k = ((c.b - c.a).norm() / PIECE_M)
            .ceil()
            .clamp(1.0, MAX_PIECES as f64) as usize;
        for i in 0..k {
            let (s, t) = (i as f64 / k as f64, (i + 1) as f64 / k as f64);
            out.push((c.a + (c.b - c.a) * s, c.a + (c.b - c.a) * t, c.radius));
        }
    }
    out
}

/// Distance from `p` to the line through `s.pivot` along `s.axis` (a unit vector).
fn axis_distance(p: &Point3<f64>, s: &JointScrew) -> f64 {
    let r = p.coords - s.pivot;
    (r - s.axis * r.dot(&s.axis)).norm()
}

/// The proven clearance of links `near` and `far`, moving relative to each other through
/// `joints` (nearest `near` first), over the joints' limits.
fn prove(robot: &Robot, near: usize, far: usize, joints: &[usize]) -> f64 {
    let mut lo = [0.0; MAX_DOF];
    let mut hi = [0.0; MAX_DOF];
    for (j, info) in robot.joints.iter().enumerate() {
        // Joints outside the pair's chain do not move one link relative to the other.
        let mid = if info.lower.is_finite() && info.upper.is_finite() {
            0.5 * (info.lower + info.upper)
        } else {
            0.0
        };
        (lo[j], hi[j]) = (mid, mid);
    }
    for &j in joints {
        let info = &robot.joints[j];
        // A rotation repeats itself after 2π: a wider range needs no more than one turn.
        let (l, u) = (
            info.lower,
            info.upper.min(info.lower + std::f64::consts::TAU),
        );
        if !(l.is_finite() && u.is_finite() && u >= l) {
            return f64::NEG_INFINITY;
        }
        (lo[j], hi[j]) = (l, u);
    }
    let pair = Pair {
        robot,
        near,
        far,
        joints,
        far_pieces: pieces(robot, far),
    };
    let mut scratch = Scratch {
        poses: vec![Isometry3::identity(); robot.links.len()],
        screws: [JointScrew::default(); MAX_DOF],
        near_caps: Vec::new(),
    };
    let (first, mut lowest_seen) = pair.evaluate(lo, hi, &mut scratch);
    let mut heap = BinaryHeap::from([first]);
    let mut evaluated = 1;
    while let Some(top) = heap.pop() {
        if top.bound >= lowest_seen - TOLERANCE_M || lowest_seen <= 0.0 || evaluated >= MAX_BOXES {
            return top.bound;
        }
        let j = top.split;
        let mid = 0.5 * (top.lo[j] + top.hi[j]);
        for (l, u) in [(top.lo[j], mid), (mid, top.hi[j])] {
            let (mut clo, mut chi) = (top.lo, top.hi);
            (clo[j], chi[j]) = (l, u);
            let (child, seen) = pair.evaluate(clo, chi, &mut scratch);
            lowest_seen = lowest_seen.min(seen);
            heap.push(child);
            evaluated += 1;
        }
    }
    f64::NEG_INFINITY
}

struct Scratch {
    poses: Vec<Isometry3<f64>>,
    screws: [JointScrew; MAX_DOF],
    /// The near link's capsules at the box's centre.
    near_caps: Vec<Capsule>,
}

/// One pair's fixed data: the links, the joints between them and the far link's pieces.
struct Pair<'a> {
    robot: &'a Robot,
    near: usize,
    far: usize,
    joints: &'a [usize],
    far_pieces: Vec<(Point3<f64>, Point3<f64>, f64)>,
}

impl Pair<'_> {
    /// The box `[lo, hi]` with its proven clearance, and the clearance at its centre.
    fn evaluate(&self, lo: [f64; MAX_DOF], hi: [f64; MAX_DOF], s: &mut Scratch) -> (JointBox, f64) {
        let dof = self.robot.dof();
        let mut q = [0.0; MAX_DOF];
        let mut half = [0.0; MAX_DOF];
        for j in 0..dof {
            q[j] = 0.5 * (lo[j] + hi[j]);
            half[j] = 0.5 * (hi[j] - lo[j]);
        }
        self.robot
            .link_poses_into(Gripper::G1, &q[..dof], &mut s.poses);
        self.robot
            .joint_screws_into(Gripper::G1, &s.poses, &mut s.screws);
        let (near_pose, far_pose) = (s.poses[self.near], s.poses[self.far]);
        let mut rho_max = [0.0_f64; MAX_DOF];
        // How far a point (in the base frame at the centre) can move over the box.
        let screws = &s.screws;
        let mut motion = |p: &Point3<f64>| {
            let mut beyond = 0.0; // Σ_{i beyond j} ρ_i·h_i
            for &j in self.joints.iter().rev() {
                let rho = axis_distance(p, &screws[j]) + beyond;
                rho_max[j] = rho_max[j].max(rho);
                beyond += rho * half[j];
            }
            beyond
        };
        s.near_caps.clear();
        s.near_caps.extend(
            self.robot.links[self.near]
                .capsules
                .iter()
                .map(|c| c.transformed(&near_pose)),
        );
        let (mut bound, mut centre) = (f64::INFINITY, f64::INFINITY);
        for &(a, b, r) in &self.far_pieces {
            let (a, b) = (far_pose * a, far_pose * b);
            let moved = motion(&a).max(motion(&b));
            for c in &s.near_caps {
                let d = segment_distance_squared(&a, &b, &c.a, &c.b).sqrt() - r - c.radius;
                centre = centre.min(d);
                bound = bound.min(d - moved);
            }
        }
        let split = self
            .joints
            .iter()
            .copied()
            .max_by(|&i, &j| (rho_max[i] * half[i]).total_cmp(&(rho_max[j] * half[j])))
            .unwrap_or(0);
        (
            JointBox {
                lo,
                hi,
                bound,
                split,
            },
            centre,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::DEFAULT_MARGIN;

    /// No random configuration within the limits (20 000 per robot, both bases) has a pair
    /// closer than its proven clearance; and some pairs are proven clear of the default
    /// margin (which the checker then leaves out).
    #[test]
    fn no_random_configuration_beats_a_proven_clearance() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for name in ["climbot5d", "climbot6d"] {
            let robot = Robot::builtin(name).unwrap();
            let n = robot.links.len();
            let bounds: Vec<f64> = (0..n * n)
                .map(|i| proven_self_clearance(&robot, i / n, i % n))
                .collect();
            let mut lowest = vec![f64::INFINITY; n * n];
            for _ in 0..20_000 {
                let q: Vec<f64> = robot
                    .joints
                    .iter()
                    .map(|j| rng.gen_range(j.lower..=j.upper))
                    .collect();
                for base in [Gripper::G1, Gripper::G2] {
                    let poses = robot.link_poses(base, &q);
                    for i in 0..n * n {
                        if bounds[i].is_finite() {
                            lowest[i] = lowest[i].min(link_clearance(&robot, &poses, i / n, i % n));
                        }
                    }
                }
            }
            for i in 0..n * n {
                if bounds[i].is_finite() && i / n < i % n {
                    eprintln!(
                        "{name} {}-{}: proven {:.4} lowest sampled {:.4}",
                        robot.links[i / n].name,
                        robot.links[i % n].name,
                        bounds[i],
                        lowest[i]
                    );
                    assert!(lowest[i] >= bounds[i] - 1e-12);
                }
            }
            let proven = bounds.iter().filter(|b| **b > DEFAULT_MARGIN).count() / 2;
            assert!(proven >= 2, "{name}: {proven} pairs proven");
        }
    }
}
