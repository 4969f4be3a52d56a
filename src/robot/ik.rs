//! Analytic inverse kinematics of Climbot-5D (I–T–T–T–I) and Climbot-6D (I–T–T–I–T–I) with
//! a g1 base, in the product-of-exponentials form read off the URDF at zero configuration.
//!
//! At zero every joint axis lies on the base z axis (I-joints along it, T-joints across it,
//! parallel to x), so with physical angles θ_j = s_j·q_j (s_j = ±1 the axis sign)
//!   5D: R = Rz(θ1)·Rx(θ2+θ3+θ4)·Rz(θ5)·R0,   6D: R = Rz(θ1)·Rx(θ2+θ3)·Rz(θ4)·Rx(θ5)·Rz(θ6)·R0,
//! and the wrist point W (on the t3 axis) depends on θ1..θ3 only: a base rotation branch,
//! a planar two-link elbow, then the wrist (5D: one in-plane angle and the gripper roll;
//! 6D: a Z–X–Z spherical wrist with two branches). A g2 base is handled by the caller as the
//! inverse transform with this same solver.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Rotation3, Unit, Vector3};

use super::tree::{Edge, RootedTree, TreeChain};
use super::{Dims, JointInfo, RobotKind};

/// Most actuated joints of a supported robot.
pub const MAX_DOF: usize = 6;
/// Most IK solutions kept (a general 6R chain has at most 16).
pub(super) const MAX_SOLUTIONS: usize = 16;
/// A returned solution must reproduce the target within this (m, and per rotation-matrix
/// entry). Reachable targets are reproduced to ~1e-12; the slack accepts a 5D target that is
/// off the robot plane by rounding (a world file written with 4–5 decimals: 20 µm off gives
/// ~0.1 mm and ~0.02° at the grasp), never a real misalignment (5 mm off is rejected).
const ACCEPT_TOL: f64 = 1e-3;
const ACCEPT_TOL_ROT: f64 = 3.5e-3;

/// Up to [`MAX_SOLUTIONS`] IK solutions, without allocation.
#[derive(Clone, Debug)]
pub struct IkSolutions {
    pub dof: usize,
    pub n: usize,
    pub q: [[f64; MAX_DOF]; MAX_SOLUTIONS],
}

impl Default for IkSolutions {
    fn default() -> Self {
        IkSolutions {
            dof: 0,
            n: 0,
            q: [[0.0; MAX_DOF]; MAX_SOLUTIONS],
        }
    }
}

impl IkSolutions {
    pub fn len(&self) -> usize {
        self.n
    }
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }
    pub fn iter(&self) -> impl Iterator<Item = &[f64]> {
        self.q[..self.n].iter().map(move |q| &q[..self.dof])
    }
    pub fn get(&self, i: usize) -> &[f64] {
        &self.q[i][..self.dof]
    }
    pub(super) fn push(&mut self, q: &[f64]) {
        let dup = self
            .iter()
            .any(|s| s.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-9));
        if !dup && self.n < MAX_SOLUTIONS {
            self.q[self.n][..q.len()].copy_from_slice(q);
            self.n += 1;
        }
    }
}

/// One joint of the g1-rooted chain as a screw at zero configuration.
#[derive(Clone, Debug)]
struct Screw {
    /// Actuated joint index (URDF order).
    joint: usize,
    /// s_j: physical angle θ = s·q about the canonical axis (+z or +x).
    sign: f64,
}

/// What every shoulder branch of one target shares (see `IkModel::prepare`).
struct Prepared {
    r: Rotation3<f64>,
    w: Vector3<f64>,
    theta1: f64,
}

#[derive(Clone, Debug)]
pub struct IkModel {
    pub kind: RobotKind,
    pub dims: Dims,
    /// Chain order, base → tip.
    screws: Vec<Screw>,
    /// The tree's forward kinematics of the tip, which every solution must reproduce.
    tip_chain: TreeChain,
    /// R0ᵀ, the inverse of the tip's rotation at zero.
    tip0_rot_inv: Rotation3<f64>,
    /// Unit vector from the tip to the wrist point, in the tip frame.
    wrist_dir_tip: Vector3<f64>,
    /// Heights of t1, t2, t3 on the base z axis.
    h: [f64; 3],
}

fn wrap(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a; // what fmod gives too, without its cost
    }
    let mut x = a % std::f64::consts::TAU;
    if x > std::f64::consts::PI {
        x -= std::f64::consts::TAU;
    } else if x <= -std::f64::consts::PI {
        x += std::f64::consts::TAU;
    }
    x
}

impl IkModel {
    /// Reads the screws off the tree rooted at g1's grasp frame and checks the structure.
    pub fn from_tree(
        tree: &RootedTree,
        n_links: usize,
        dof: usize,
        tip_link: usize,
    ) -> Result<IkModel, String> {
        let zero = vec![0.0; dof];
        let mut poses = vec![Isometry3::identity(); n_links];
        tree.poses_into(&zero, &mut poses);
        let chain = chain_at_zero(tree, &poses, tip_link)?;
        if chain.len() != dof {
            return Err(format!(
                "{dof} actuated joints but {} between the grasp frames",
                chain.len()
            ));
        }
        let (kind, pattern): (RobotKind, &[u8]) = match dof {
            5 => (RobotKind::Climbot5D, b"ITTTI"),
            6 => (RobotKind::Climbot6D, b"ITTITI"),
            _ => {
                return Err(format!(
                    "{dof} actuated joints: only Climbot-5D (5) and Climbot-6D (6) are supported"
                ));
            }
        };
        let (screws, t_heights) = screws_of(&chain, pattern)?;
        let tip0 = poses[tip_link];
        let h = [t_heights[0], t_heights[1], t_heights[2]];
        let l4 = (tip0.translation.vector - Vector3::new(0.0, 0.0, h[2])).norm();
        let dims = Dims {
            l1: h[0],
            l2: h[1] - h[0],
            l3: h[2] - h[1],
            l4,
        };
        if !(dims.l2 > 1e-6 && dims.l3 > 1e-6 && dims.l4 > 1e-6) {
            return Err("the T-joints must be in order with positive link lengths".into());
        }
        let wrist_dir_tip =
            tip0.rotation.inverse() * (Vector3::new(0.0, 0.0, h[2]) - tip0.translation.vector) / l4;
        Ok(IkModel {
            kind,
            dims,
            screws,
            tip_chain: tree.chain(tip_link),
            tip0_rot_inv: tip0.rotation.to_rotation_matrix().inverse(),
            wrist_dir_tip,
            h,
        })
    }

    /// All solutions within limits that reproduce `target` (g1 base).
    pub fn solve(&self, target: &Isometry3<f64>, joints: &[JointInfo], out: &mut IkSolutions) {
        out.n = 0;
        out.dof = self.screws.len();
        self.each_candidate(target, joints, |q| {
            if self.reproduces(q, target) {
                out.push(q);
            }
        });
    }

    /// The solution of [`Self::solve`] nearest `near` (max-norm over the joints; the first of
    /// equals in branch order), verified by FK only where it is nearer than the best verified
    /// so far. A solution is at least as far from `near` as its first three joints are, so the
    /// shoulder branch (the first joint) and then the elbow (the first three) nearer `near`
    /// are solved first, and the others only where that bound leaves room for a nearer one.
    pub fn solve_nearest(
        &self,
        target: &Isometry3<f64>,
        joints: &[JointInfo],
        near: &[f64],
    ) -> Option<[f64; MAX_DOF]> {
        let dof = self.screws.len();
        let prep = self.prepare(target)?;
        let first = &self.screws[0];
        // Each branch's distance in the first joint (its solutions share it, to the clamp).
        let d1 =
            |b: usize| (wrap(first.sign * (prep.theta1 + b as f64 * PI)) - near[first.joint]).abs();
        let order = if d1(1) < d1(0) { [1, 0] } else { [0, 1] };
        // (distance, branch order key, q) of the best verified solution.
        let mut best: Option<(f64, usize, [f64; MAX_DOF])> = None;
        let beaten = |best: &Option<(f64, usize, [f64; MAX_DOF])>, d: f64, key: usize| {
            best.is_none_or(|(bd, bk, _)| (d, key) < (bd, bk))
        };
        for (i, &branch) in order.iter().enumerate() {
            if i == 1 && best.is_some_and(|(d, _, _)| d < d1(branch) - 1e-9) {
                break;
            }
            let Some((elbows, rz1_inv)) = self.elbows(&prep, branch) else {
                continue;
            };
            // The bound of each elbow: its first three joints' distance from `near`.
            let bound = |th: &[f64; 3]| {
                self.screws[..3]
                    .iter()
                    .zip(th)
                    .map(|(s, t)| (wrap(s.sign * t) - near[s.joint]).abs())
                    .fold(0.0, f64::max)
            };
            let bounds = elbows.map(|th| bound(&th));
            let elbow_order = if bounds[1] < bounds[0] {
                [1, 0]
            } else {
                [0, 1]
            };
            for e in elbow_order {
                if best.is_some_and(|(d, _, _)| bounds[e] > d) {
                    continue;
                }
                let mut cands = [(0.0, 0, [0.0; MAX_DOF]); 2];
                let mut n = 0;
                self.wrist_candidates(&prep, &rz1_inv, &elbows[e], joints, |w, q| {
                    let d = (0..dof).map(|j| (q[j] - near[j]).abs()).fold(0.0, f64::max);
                    cands[n] = (d, branch * MAX_SOLUTIONS + 2 * e + w, [0.0; MAX_DOF]);
                    cands[n].2[..dof].copy_from_slice(q);
                    n += 1;
                });
                let cands = &mut cands[..n];
                cands.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                for &(d, key, q) in cands.iter() {
                    if beaten(&best, d, key) && self.reproduces(&q[..dof], target) {
                        best = Some((d, key, q));
                        break;
                    }
                }
            }
        }
        best.map(|(_, _, q)| q)
    }

    /// The target's rotation matrix, its wrist point W and the base rotation θ1 of the first
    /// shoulder branch (the second is θ1 + π): the arm plane (y–z at zero) must contain W
    /// (and, 5D, the tip). `None` for a non-finite target.
    fn prepare(&self, target: &Isometry3<f64>) -> Option<Prepared> {
        let r = target.rotation.to_rotation_matrix();
        let p = target.translation.vector;
        if !p.iter().all(|v| v.is_finite()) || !r.matrix().iter().all(|v| v.is_finite()) {
            return None;
        }
        let w = p + r * self.wrist_dir_tip * self.dims.l4;
        let radial = (w.x * w.x + w.y * w.y).sqrt();
        let theta1 = if radial > 1e-12 {
            (-w.x).atan2(w.y)
        } else {
            let d = p - w;
            if (d.x * d.x + d.y * d.y).sqrt() > 1e-12 {
                (-d.x).atan2(d.y)
            } else {
                0.0
            }
        };
        Some(Prepared { r, w, theta1 })
    }

    /// Calls `f` with every analytic solution within the joint limits, in branch order, not
    /// yet verified by FK (see [`Self::reproduces`]).
    fn each_candidate(
        &self,
        target: &Isometry3<f64>,
        joints: &[JointInfo],
        mut f: impl FnMut(&[f64]),
    ) {
        if let Some(prep) = self.prepare(target) {
            for branch in 0..2 {
                self.branch_candidates(&prep, branch, joints, &mut f);
            }
        }
    }

    /// [`Self::each_candidate`] of one shoulder branch (base rotation θ1 + branch·π): the
    /// planar two-link elbow's two solutions, then the wrist.
    fn branch_candidates(
        &self,
        prep: &Prepared,
        branch: usize,
        joints: &[JointInfo],
        mut f: impl FnMut(&[f64]),
    ) {
        if let Some((elbows, rz1_inv)) = self.elbows(prep, branch) {
            for elbow in &elbows {
                self.wrist_candidates(prep, &rz1_inv, elbow, joints, |_, q| f(q));
            }
        }
    }

    /// θ1, θ2, θ3 of the shoulder branch's two elbow solutions (elbow up, then down) of the
    /// planar two-link arm reaching the wrist point, and Rz(−θ1) for the wrist; `None` where
    /// the wrist point is out of reach.
    fn elbows(
        &self,
        &Prepared { w, theta1, .. }: &Prepared,
        branch: usize,
    ) -> Option<([[f64; 3]; 2], Rotation3<f64>)> {
        let (l2, l3) = (self.dims.l2, self.dims.l3);
        let theta1 = theta1 + branch as f64 * PI;
        let rz1_inv = Rotation3::from_axis_angle(&Vector3::z_axis(), -theta1);
        let wp = rz1_inv * w; // in the arm plane: wp.x ≈ 0
        let (u, v) = (-wp.y, wp.z - self.h[0]);
        let c3 = (u * u + v * v - l2 * l2 - l3 * l3) / (2.0 * l2 * l3);
        if c3.abs() > 1.0 + 1e-12 {
            return None;
        }
        let c3 = c3.clamp(-1.0, 1.0);
        let (shoulder, elbow_angle) = (u.atan2(v), c3.acos());
        let elbows = [1.0, -1.0].map(|elbow: f64| {
            let theta3 = elbow * elbow_angle;
            let theta2 = shoulder - (l3 * theta3.sin()).atan2(l2 + l3 * theta3.cos());
            [theta1, theta2, theta3]
        });
        Some((elbows, rz1_inv))
    }

    /// Calls `f(wrist index, q)` with the wrist's solutions for one elbow solution that are
    /// within the joint limits (`rz1_inv` = Rz(−θ1) from [`Self::elbows`]).
    fn wrist_candidates(
        &self,
        &Prepared { r, .. }: &Prepared,
        rz1_inv: &Rotation3<f64>,
        &[theta1, theta2, theta3]: &[f64; 3],
        joints: &[JointInfo],
        mut f: impl FnMut(usize, &[f64]),
    ) {
        let mut accept = |w: usize, theta: &[f64]| {
            if let Some(q) = self.to_joints(theta, joints) {
                f(w, &q[..self.screws.len()]);
            }
        };
        let m = Rotation3::from_axis_angle(&Vector3::x_axis(), -(theta2 + theta3))
            * rz1_inv
            * r
            * self.tip0_rot_inv;
        let mut th = [theta1, theta2, theta3, 0.0, 0.0, 0.0];
        match self.kind {
            RobotKind::Climbot5D => {
                // m = Rx(θ4)·Rz(θ5): θ4 from the image of z, θ5 from the rest.
                let mz = m * Vector3::z();
                th[3] = (-mz.y).atan2(mz.z);
                // Rz(θ5) = Rx(−θ4)·m, whose first column is (m00, c·m10 + s·m20, ·) with
                // (c, s) = (mz.z, −mz.y)/r: θ5 without building Rx (r > 0 scales both).
                let r = mz.y.hypot(mz.z);
                th[4] = if r > 1e-12 {
                    (mz.z * m[(1, 0)] - mz.y * m[(2, 0)]).atan2(m[(0, 0)] * r)
                } else {
                    let rz = Rotation3::from_axis_angle(&Vector3::x_axis(), -th[3]) * m;
                    rz[(1, 0)].atan2(rz[(0, 0)])
                };
                accept(0, &th[..5]);
            }
            RobotKind::Climbot6D => {
                // m = Rz(a)·Rx(b)·Rz(c), the Z–X–Z spherical wrist.
                let cb = m[(2, 2)].clamp(-1.0, 1.0);
                let sb = (1.0 - cb * cb).sqrt();
                if sb < 1e-12 {
                    // Wrist singular (i2 ∥ i3): only a + c is defined; take a = 0.
                    th[3] = 0.0;
                    th[4] = if cb > 0.0 { 0.0 } else { std::f64::consts::PI };
                    th[5] = if cb > 0.0 {
                        m[(1, 0)].atan2(m[(0, 0)])
                    } else {
                        (-m[(1, 0)]).atan2(m[(0, 0)])
                    };
                    accept(0, &th);
                } else {
                    // sin b = ±sb; the mirror solution (−sb) turns a and c by π and negates b.
                    th[3] = m[(0, 2)].atan2(-m[(1, 2)]);
                    th[4] = sb.atan2(cb);
                    th[5] = m[(2, 0)].atan2(m[(2, 1)]);
                    accept(0, &th);
                    let opposite = |a: f64| if a > 0.0 { a - PI } else { a + PI };
                    th[3] = opposite(th[3]);
                    th[4] = -th[4];
                    th[5] = opposite(th[5]);
                    accept(1, &th);
                }
            }
        }
    }

    /// Physical angles to joint coordinates, `None` outside the limits.
    fn to_joints(&self, theta: &[f64], joints: &[JointInfo]) -> Option<[f64; MAX_DOF]> {
        let mut q = [0.0; MAX_DOF];
        for (s, th) in self.screws.iter().zip(theta) {
            let v = wrap(s.sign * th);
            let lim = &joints[s.joint];
            if v < lim.lower - 1e-12 || v > lim.upper + 1e-12 {
                return None;
            }
            q[s.joint] = v.clamp(lim.lower, lim.upper);
        }
        Some(q)
    }

    /// Whether FK of `q` reproduces `target` within the acceptance tolerances.
    fn reproduces(&self, q: &[f64], target: &Isometry3<f64>) -> bool {
        reproduces(&self.tip_chain.pose(q), target)
    }
}

/// Whether the tip pose `got` reproduces `target` within the acceptance tolerances (every IK
/// solution, analytic or numerical, is checked so by FK).
pub(super) fn reproduces(got: &Isometry3<f64>, target: &Isometry3<f64>) -> bool {
    let dp = (got.translation.vector - target.translation.vector).norm();
    let (rg, rt) = (
        got.rotation.to_rotation_matrix(),
        target.rotation.to_rotation_matrix(),
    );
    let dr = (rg.matrix() - rt.matrix()).abs().max();
    dp <= ACCEPT_TOL && dr <= ACCEPT_TOL_ROT
}

/// A joint of the chain at the zero configuration: its index, its axis and position in the
/// root's frame, and +1 or −1 as the tree walks it forward or reversed.
struct ChainJoint {
    joint: usize,
    axis: Vector3<f64>,
    at: Vector3<f64>,
    sign: f64,
}

/// The chain's actuated joints from the root to `tip_link`, in order, at the zero
/// configuration (`poses`).
fn chain_at_zero(
    tree: &RootedTree,
    poses: &[Isometry3<f64>],
    tip_link: usize,
) -> Result<Vec<ChainJoint>, String> {
    let parent_edge = |link: usize| tree.order.iter().find(|(l, ..)| *l == link);
    let mut chain = Vec::new();
    let mut link = tip_link;
    while let Some((l, parent, edge, _)) = parent_edge(link) {
        let (joint, pose, axis, sign) = match edge {
            Edge::Forward { axis, joint, .. } => (*joint, poses[*l], axis, 1.0),
            Edge::Reversed { axis, joint, .. } => (*joint, poses[*parent], axis, -1.0),
            _ => {
                link = *parent;
                continue;
            }
        };
        chain.push(ChainJoint {
            joint,
            axis: pose * axis.into_inner(),
            at: pose.translation.vector,
            sign,
        });
        link = *parent;
    }
    if link != tree.root {
        return Err("the grasp frames are not connected".into());
    }
    chain.reverse();
    Ok(chain)
}

/// Each joint's screw (joint index and the sign of its axis against the canonical one) for a
/// chain of the built-in `pattern` (`I`: along the link, z; `T`: across it, x), with every
/// joint on the base z axis at zero; and the heights of the T-joints.
fn screws_of(chain: &[ChainJoint], pattern: &[u8]) -> Result<(Vec<Screw>, Vec<f64>), String> {
    let mut screws = Vec::new();
    let mut t_heights = Vec::new();
    for (j, kind) in chain.iter().zip(pattern) {
        let axis = Unit::new_normalize(j.axis * j.sign);
        if j.at.x.abs() > 1e-9 || j.at.y.abs() > 1e-9 {
            return Err("at zero configuration every joint must lie on the base z axis".into());
        }
        let canonical = if *kind == b'I' {
            Vector3::z()
        } else {
            Vector3::x()
        };
        let c = axis.dot(&canonical);
        if (c.abs() - 1.0).abs() > 1e-9 {
            return Err(format!(
                "joint #{}: the {} pattern needs I-joints along the link (z) and T-joints along x",
                j.joint,
                std::str::from_utf8(pattern).unwrap_or("")
            ));
        }
        if *kind == b'T' {
            t_heights.push(j.at.z);
        }
        screws.push(Screw {
            joint: j.joint,
            sign: c.signum(),
        });
    }
    Ok((screws, t_heights))
}
