//! Numerical inverse kinematics of any serial chain of revolute joints between the grasp
//! frames, where the analytic IK of `ik` does not apply: damped least squares
//! (Levenberg–Marquardt) from many seeds spread over the joint limits, the distinct
//! converged solutions kept, each checked by forward kinematics like the analytic ones.

use nalgebra::{Isometry3, Matrix6, Vector3, Vector6};

use super::ik::{IkSolutions, MAX_DOF, MAX_SOLUTIONS, reproduces};
use super::tree::{Edge, RootedTree, TreeChain};
use super::{JointInfo, LinkInfo};

/// Seeds tried by [`NumericIk::solve`] at most: points of a Halton sequence over the joint
/// limits, in batches; it stops after a batch that finds no new solution, once at least
/// [`MIN_SEEDS`] were tried.
const SEEDS: usize = 512;
const BATCH: usize = 64;
const MIN_SEEDS: usize = 128;
/// Iterations of one descent at most.
const MAX_ITERATIONS: usize = 80;
/// A descent has converged when the pose error is below this (m, and rad).
const CONVERGED: f64 = 1e-12;
/// A descent that gains less than this fraction of its error in an iteration is stuck.
const STALL: f64 = 1e-3;
/// A stalled descent is at a least-squares minimum when the cosine between the error and
/// every joint's motion is below this.
const STATIONARY: f64 = 1e-3;
/// Two solutions are the same when no joint differs by more than this (rad).
const DISTINCT_RAD: f64 = 1e-6;
/// Largest joint change of one iteration (rad): keeps a step inside the region where the
/// linearisation holds.
const MAX_STEP_RAD: f64 = 0.5;

/// The numerical IK of the swinging grasp frame in the base grasp frame (g1 base; a g2 base
/// is the caller's inverse transform, as for the analytic IK).
#[derive(Clone, Debug)]
pub struct NumericIk {
    /// Forward kinematics of the tip, with the joints' screws.
    chain: TreeChain,
    dof: usize,
    /// The seeds, within the joint limits.
    seeds: Vec<[f64; MAX_DOF]>,
}

/// The i-th point of the Halton sequence in base `b` (the radical inverse of i).
fn halton(mut i: usize, b: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= b as f64;
        r += f * (i % b) as f64;
        i /= b;
    }
    r
}

impl NumericIk {
    pub fn new(chain: TreeChain, joints: &[JointInfo]) -> NumericIk {
        const PRIMES: [usize; MAX_DOF] = [2, 3, 5, 7, 11, 13];
        let seeds = (1..=SEEDS)
            .map(|i| {
                let mut q = [0.0; MAX_DOF];
                for (k, j) in joints.iter().enumerate() {
                    q[k] = j.lower + (j.upper - j.lower) * halton(i, PRIMES[k]);
                }
                q
            })
            .collect();
        NumericIk {
            chain,
            dof: joints.len(),
            seeds,
        }
    }

    /// Every distinct solution within the joint limits that the descents from the seeds
    /// reach and that reproduces `target` (see [`reproduces`]).
    pub fn solve(&self, target: &Isometry3<f64>, joints: &[JointInfo], out: &mut IkSolutions) {
        out.n = 0;
        out.dof = self.dof;
        for (b, batch) in self.seeds.chunks(BATCH).enumerate() {
            let before = out.len();
            for seed in batch {
                let Some(q) = self.descend(target, seed, joints) else {
                    continue;
                };
                let q = &q[..self.dof];
                let known = out.iter().any(|s| same(s, q, joints));
                if !known && out.len() < MAX_SOLUTIONS {
                    out.push(q);
                }
            }
            if out.len() == before && (b + 1) * BATCH >= MIN_SEEDS {
                break;
            }
        }
    }

    /// The solution reached by descending from `near` (the nearest, where the chain is
    /// continuous there), else the solution of [`Self::solve`] nearest it.
    pub fn solve_nearest(
        &self,
        target: &Isometry3<f64>,
        joints: &[JointInfo],
        near: &[f64],
    ) -> Option<[f64; MAX_DOF]> {
        let mut start = [0.0; MAX_DOF];
        start[..self.dof].copy_from_slice(&near[..self.dof]);
        if let Some(q) = self.descend(target, &start, joints) {
            return Some(q);
        }
        let mut all = IkSolutions::default();
        self.solve(target, joints, &mut all);
        let q = super::nearest(all.iter(), near)?;
        let mut out = [0.0; MAX_DOF];
        out[..self.dof].copy_from_slice(q);
        Some(out)
    }

    /// The pose error of `q` (position, then rotation as a scaled axis, in the base frame)
    /// and the chain's geometric Jacobian there.
    fn error_and_jacobian(
        &self,
        target: &Isometry3<f64>,
        q: &[f64; MAX_DOF],
    ) -> (Vector6<f64>, [Vector6<f64>; MAX_DOF]) {
        let mut screws = [(Vector3::zeros(), Vector3::zeros()); MAX_DOF];
        let pose = self.chain.pose_and_screws(q, &mut screws);
        let tip = pose.translation.vector;
        let dp = target.translation.vector - tip;
        let dr = (target.rotation * pose.rotation.inverse()).scaled_axis();
        let mut jac = [Vector6::zeros(); MAX_DOF];
        for (k, joint) in self.chain.joints().enumerate() {
            let (pivot, axis) = screws[k];
            let v = axis.cross(&(tip - pivot));
            jac[joint] = Vector6::new(v.x, v.y, v.z, axis.x, axis.y, axis.z);
        }
        (Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z), jac)
    }

    /// Damped least squares from `seed` (each step [`step`]), λ lowered after a step that
    /// reduces the error and raised (the step undone) after one that does not. The result
    /// where the descent settles (converged, or at a least-squares minimum) and FK of it
    /// reproduces `target`.
    fn descend(
        &self,
        target: &Isometry3<f64>,
        seed: &[f64; MAX_DOF],
        joints: &[JointInfo],
    ) -> Option<[f64; MAX_DOF]> {
        let n = self.dof;
        let mut q = *seed;
        let (mut e, mut jac) = self.error_and_jacobian(target, &q);
        let mut lambda2 = 1e-4;
        let mut settled = false;
        for _ in 0..MAX_ITERATIONS {
            let err = e.norm();
            if err < CONVERGED {
                settled = true;
                break;
            }
            let next = step(&q, &e, &jac, lambda2, joints)?;
            let (e_next, jac_next) = self.error_and_jacobian(target, &next);
            let gained = err - e_next.norm();
            if gained > 0.0 {
                (q, e, jac) = (next, e_next, jac_next);
                lambda2 = (lambda2 * 0.1).max(1e-12);
                if gained < STALL * err && lambda2 <= 1e-12 {
                    // A least-squares minimum (the error normal to every joint's motion):
                    // the target, or off the chain's reach by the rounding of a world file
                    // (FK decides); not a joint held against its limit.
                    settled = jac[..n]
                        .iter()
                        .all(|c| c.dot(&e).abs() <= STATIONARY * c.norm() * e.norm());
                    break;
                }
            } else {
                lambda2 *= 10.0;
                if lambda2 > 1e2 {
                    break;
                }
            }
        }
        (settled && reproduces(&self.chain.pose(&q), target)).then_some(q)
    }
}

/// Whether a joint's limits span a full turn (its q and q ± 2π are one pose).
fn full_turn(joint: &JointInfo) -> bool {
    joint.upper - joint.lower >= std::f64::consts::TAU - 1e-9
}

/// Whether two solutions are one: every joint within [`DISTINCT_RAD`], a full-turn joint's
/// angles compared modulo 2π.
fn same(a: &[f64], b: &[f64], joints: &[JointInfo]) -> bool {
    a.iter().zip(b).zip(joints).all(|((x, y), j)| {
        let d = (x - y).abs();
        let d = if full_turn(j) {
            d.rem_euclid(std::f64::consts::TAU)
                .min(std::f64::consts::TAU - d.rem_euclid(std::f64::consts::TAU))
        } else {
            d
        };
        d < DISTINCT_RAD
    })
}

/// One damped least-squares step from `q`: Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e over the free joints,
/// scaled to at most [`MAX_STEP_RAD`]. A joint whose limits span a full turn wraps around;
/// one at a limit that the step pushes beyond is held there and the step solved again
/// without it (an active set), so the others go on reducing the error along the limit.
fn step(
    q: &[f64; MAX_DOF],
    e: &Vector6<f64>,
    jac: &[Vector6<f64>; MAX_DOF],
    lambda2: f64,
    joints: &[JointInfo],
) -> Option<[f64; MAX_DOF]> {
    let n = joints.len();
    let full_turn = |k: usize| full_turn(&joints[k]);
    let mut free = [true; MAX_DOF];
    let mut dq = [0.0; MAX_DOF];
    for _ in 0..=n {
        let jjt: Matrix6<f64> = (0..n)
            .filter(|&k| free[k])
            .map(|k| jac[k] * jac[k].transpose())
            .sum();
        let y = (jjt + Matrix6::identity() * lambda2).cholesky()?.solve(e);
        for k in 0..n {
            dq[k] = if free[k] { jac[k].dot(&y) } else { 0.0 };
        }
        let blocked = (0..n).filter(|&k| free[k] && !full_turn(k)).find(|&k| {
            let j = &joints[k];
            (q[k] <= j.lower && dq[k] < 0.0) || (q[k] >= j.upper && dq[k] > 0.0)
        });
        match blocked {
            Some(k) => free[k] = false,
            None => break,
        }
    }
    let largest = dq[..n].iter().fold(0.0_f64, |m, d| m.max(d.abs()));
    let scale = (MAX_STEP_RAD / largest.max(1e-300)).min(1.0);
    let mut next = *q;
    for k in 0..n {
        let (lower, upper) = (joints[k].lower, joints[k].upper);
        let v = q[k] + dq[k] * scale;
        next[k] = if full_turn(k) {
            lower
                + (v - lower)
                    .rem_euclid(std::f64::consts::TAU)
                    .min(upper - lower)
        } else {
            v.clamp(lower, upper)
        };
    }
    Some(next)
}

/// A bound on how far any point of any link's capsules can be from the root's origin, in
/// every configuration: for a link beyond the joints k1..km (root first), the distance from
/// the root to k1's pivot, plus the pivots' distances from each other, plus the capsule's
/// farthest point from km's pivot. Each term is fixed: consecutive pivots lie on one rigid
/// body. Measured at zero configuration, where the poses are the tree's.
pub fn reach_bound(tree: &RootedTree, links: &[LinkInfo]) -> f64 {
    let mut poses = vec![Isometry3::identity(); links.len()];
    tree.poses_into(&[0.0; MAX_DOF], &mut poses);
    // Per link: (last pivot on the way from the root, chain length up to it).
    let mut reach = vec![(Vector3::zeros(), 0.0); links.len()];
    for (link, parent, edge, _) in &tree.order {
        let (pivot, length) = reach[*parent];
        reach[*link] = match edge {
            Edge::Forward { .. } | Edge::Reversed { .. } => {
                let at = match edge {
                    Edge::Forward { .. } => poses[*link].translation.vector,
                    _ => poses[*parent].translation.vector,
                };
                (at, length + (at - pivot).norm())
            }
            _ => (pivot, length),
        };
    }
    links
        .iter()
        .enumerate()
        .flat_map(|(i, l)| {
            let (pivot, length) = reach[i];
            let pose = poses[i];
            l.capsules.iter().map(move |c| {
                let w = c.transformed(&pose);
                let far = (w.a.coords - pivot).norm().max((w.b.coords - pivot).norm());
                length + far + w.radius
            })
        })
        .fold(0.0, f64::max)
}
