//! The URDF link tree rooted at either grasp frame: forward kinematics of every link and
//! re-rooting of the URDF itself (for rapier), with the re-rooted file's zero frames and the
//! chain of one of its links. One model, two roots — never a second model.

use nalgebra::{Isometry3, Quaternion, Unit, UnitQuaternion, Vector3};

use super::capsule::isometry_from_urdf;

/// How a link's frame follows from its parent's in a rooted tree.
#[derive(Clone, Debug)]
pub enum Edge {
    /// A fixed joint traversed parent → child: `origin`.
    Fixed(Isometry3<f64>),
    /// A fixed joint traversed child → parent: `origin⁻¹`.
    FixedReversed(Isometry3<f64>),
    /// A revolute joint traversed parent → child: `origin · R(axis, q)`.
    Forward {
        origin: Isometry3<f64>,
        axis: Unit<Vector3<f64>>,
        joint: usize,
    },
    /// A revolute joint traversed child → parent: `R(axis, −q) · origin⁻¹`.
    Reversed {
        origin_inv: Isometry3<f64>,
        axis: Unit<Vector3<f64>>,
        joint: usize,
    },
}

impl Edge {
    /// The child's frame in the parent's at joint values `q`.
    fn local(&self, q: &[f64]) -> Isometry3<f64> {
        match self {
            Edge::Fixed(o) => *o,
            Edge::FixedReversed(o) => o.inverse(),
            Edge::Forward {
                origin,
                axis,
                joint,
            } => origin * UnitQuaternion::from_axis_angle(axis, q[*joint]),
            Edge::Reversed {
                origin_inv,
                axis,
                joint,
            } => UnitQuaternion::from_axis_angle(axis, -q[*joint]) * origin_inv,
        }
    }
}

/// One link's forward kinematics in a [`RootedTree`]: the tree's edges from the root down to
/// the link, with every fixed transform folded into its neighbours, as
/// `Π_k (A_k · R(axis_k, s_k q_k)) · B` (s_k = −1 for a joint traversed backwards). Each
/// factor is kept as A_k's translation and the rotation `cos(s q/2) r + sin(s q/2) p`, with r
/// A_k's rotation and p = r (0, axis) (the product of r and the axis–angle quaternion,
/// expanded once), so a pose costs one isometry product per joint.
#[derive(Clone, Debug)]
pub struct TreeChain {
    joints: Vec<ChainJoint>,
    /// B: the fixed transform after the last joint.
    tail: Isometry3<f64>,
}

#[derive(Clone, Debug)]
struct ChainJoint {
    translation: Vector3<f64>,
    rotation: Quaternion<f64>,
    p: Quaternion<f64>,
    /// The joint axis in A_k's frame.
    axis: Vector3<f64>,
    joint: usize,
    sign: f64,
}

impl TreeChain {
    fn new(edges: &[&Edge]) -> TreeChain {
        let mut joints = Vec::new();
        let mut acc = Isometry3::identity();
        let mut push = |a: Isometry3<f64>, axis: &Unit<Vector3<f64>>, joint: usize, sign: f64| {
            let rotation = *a.rotation.quaternion();
            joints.push(ChainJoint {
                translation: a.translation.vector,
                rotation,
                p: rotation * Quaternion::from_imag(axis.into_inner()),
                axis: axis.into_inner(),
                joint,
                sign,
            });
        };
        for edge in edges {
            match edge {
                Edge::Fixed(o) => acc *= o,
                Edge::FixedReversed(o) => acc *= o.inverse(),
                Edge::Forward {
                    origin,
                    axis,
                    joint,
                } => {
                    push(acc * origin, axis, *joint, 1.0);
                    acc = Isometry3::identity();
                }
                Edge::Reversed {
                    origin_inv,
                    axis,
                    joint,
                } => {
                    push(acc, axis, *joint, -1.0);
                    acc = *origin_inv;
                }
            }
        }
        TreeChain { joints, tail: acc }
    }

    /// The link's frame in the root link's frame at `q`.
    pub fn pose(&self, q: &[f64]) -> Isometry3<f64> {
        let frame = self.joints.iter().fold(Isometry3::identity(), |frame, j| {
            let (sin, cos) = (j.sign * q[j.joint] / 2.0).sin_cos();
            Isometry3::from_parts(
                (frame.translation.vector + frame.rotation * j.translation).into(),
                frame.rotation * UnitQuaternion::new_unchecked(j.rotation * cos + j.p * sin),
            )
        });
        frame * self.tail
    }

    /// The actuated joints of the chain, root first.
    pub fn joints(&self) -> impl Iterator<Item = usize> + '_ {
        self.joints.iter().map(|j| j.joint)
    }

    /// [`Self::pose`], and into `screws` (one per chain joint, root first) each joint's axis
    /// at `q` in the root frame: a point on it and its direction, signed so that a point p
    /// beyond the joint moves at `dq · axis × (p − point)`.
    pub fn pose_and_screws(
        &self,
        q: &[f64],
        screws: &mut [(Vector3<f64>, Vector3<f64>)],
    ) -> Isometry3<f64> {
        let mut frame = Isometry3::identity();
        for (j, screw) in self.joints.iter().zip(screws.iter_mut()) {
            let pivot = frame.translation.vector + frame.rotation * j.translation;
            let a_rot = frame.rotation * UnitQuaternion::new_unchecked(j.rotation);
            *screw = (pivot, a_rot * j.axis * j.sign);
            let (sin, cos) = (j.sign * q[j.joint] / 2.0).sin_cos();
            frame = Isometry3::from_parts(
                pivot.into(),
                frame.rotation * UnitQuaternion::new_unchecked(j.rotation * cos + j.p * sin),
            );
        }
        frame * self.tail
    }
}

/// The URDF link tree seen from one root link.
#[derive(Clone, Debug)]
pub struct RootedTree {
    pub root: usize,
    /// `(link, parent, edge, index into the joint list)` in breadth-first order from the
    /// root (the root excluded).
    pub order: Vec<(usize, usize, Edge, usize)>,
}

/// A URDF joint as the kinematics need it: `origin` in the parent frame, `axis` in the child's.
#[derive(Clone, Debug)]
pub struct TreeJoint {
    pub parent: usize,
    pub child: usize,
    pub origin: Isometry3<f64>,
    /// `None` for a fixed joint; otherwise the actuated joint index and its axis.
    pub actuated: Option<(usize, Unit<Vector3<f64>>)>,
}

impl RootedTree {
    /// Roots the undirected link tree at `root`.
    pub fn new(n_links: usize, joints: &[TreeJoint], root: usize) -> RootedTree {
        let mut order = Vec::with_capacity(n_links);
        let mut seen = vec![false; n_links];
        seen[root] = true;
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(link) = queue.pop_front() {
            for (ji, j) in joints.iter().enumerate() {
                let (next, edge) = if j.parent == link && !seen[j.child] {
                    let edge = match j.actuated {
                        None => Edge::Fixed(j.origin),
                        Some((joint, axis)) => Edge::Forward {
                            origin: j.origin,
                            axis,
                            joint,
                        },
                    };
                    (j.child, edge)
                } else if j.child == link && !seen[j.parent] {
                    let edge = match j.actuated {
                        None => Edge::FixedReversed(j.origin),
                        Some((joint, axis)) => Edge::Reversed {
                            origin_inv: j.origin.inverse(),
                            axis,
                            joint,
                        },
                    };
                    (j.parent, edge)
                } else {
                    continue;
                };
                seen[next] = true;
                order.push((next, link, edge, ji));
                queue.push_back(next);
            }
        }
        RootedTree { root, order }
    }

    /// Forward kinematics: the frame of every link in the root link's frame, into `out`
    /// (indexed by link; `out.len()` is the number of links).
    pub fn poses_into(&self, q: &[f64], out: &mut [Isometry3<f64>]) {
        out[self.root] = Isometry3::identity();
        for (link, parent, edge, _) in &self.order {
            out[*link] = out[*parent] * edge.local(q);
        }
    }

    /// The edges from the root down to `link`: the forward kinematics of that one link.
    pub fn chain(&self, link: usize) -> TreeChain {
        let mut edges = Vec::new();
        let mut at = link;
        while let Some((_, parent, edge, _)) = self.order.iter().find(|o| o.0 == at) {
            edges.push(edge);
            at = *parent;
        }
        edges.reverse();
        TreeChain::new(&edges)
    }

    /// The offset `O_L` of every link frame in the re-rooted URDF: new frame = URDF frame · O_L.
    ///
    /// A URDF joint rotates its child about an axis through the child's origin, so when a joint
    /// is traversed backwards the new child (the old parent) must move its frame onto that
    /// joint: `O_L` is the origin of the joint from `L` to its new parent (identity elsewhere).
    pub fn urdf_frame_offsets(&self, n_links: usize) -> Vec<Isometry3<f64>> {
        let mut offsets = vec![Isometry3::identity(); n_links];
        for (link, _, edge, _) in &self.order {
            if let Edge::FixedReversed(o) = edge {
                offsets[*link] = *o;
            } else if let Edge::Reversed { origin_inv, .. } = edge {
                offsets[*link] = origin_inv.inverse();
            }
        }
        offsets
    }
}

/// Converts an isometry back into a URDF pose.
pub fn isometry_to_urdf_pose(iso: &Isometry3<f64>) -> urdf_rs::Pose {
    let t = iso.translation.vector;
    let (r, p, y) = iso.rotation.euler_angles();
    urdf_rs::Pose {
        xyz: urdf_rs::Vec3([t.x, t.y, t.z]),
        rpy: urdf_rs::Vec3([r, p, y]),
    }
}

/// The URDF re-rooted at `tree.root`: every joint on the path to the old root is reversed
/// (same name, same joint coordinate, axis negated), link frames on that path move onto
/// their new parent joint (`urdf_frame_offsets`) and their inertial, visual and collision
/// origins are re-expressed, so the model is physically identical.
/// `tree` must have been built from `urdf`'s joints in file order.
pub fn reroot_urdf(urdf: &urdf_rs::Robot, tree: &RootedTree) -> urdf_rs::Robot {
    let offsets = tree.urdf_frame_offsets(urdf.links.len());
    let mut out = urdf.clone();
    for (i, link) in out.links.iter_mut().enumerate() {
        let inv = offsets[i].inverse();
        let fix = |pose: &mut urdf_rs::Pose| {
            *pose = isometry_to_urdf_pose(&(inv * isometry_from_urdf(pose)))
        };
        fix(&mut link.inertial.origin);
        for v in &mut link.visual {
            fix(&mut v.origin);
        }
        for c in &mut link.collision {
            fix(&mut c.origin);
        }
    }
    for (link, parent, edge, ji) in &tree.order {
        let j = &mut out.joints[*ji];
        let (new_parent, new_child) = (*parent, *link);
        let reversed = matches!(edge, Edge::Reversed { .. } | Edge::FixedReversed(_));
        let old_origin = isometry_from_urdf(&j.origin);
        // Pose of the new child's (moved) frame in the new parent's (moved) frame at q = 0.
        let origin = if reversed {
            offsets[new_parent].inverse() * old_origin.inverse() * offsets[new_child]
        } else {
            offsets[new_parent].inverse() * old_origin * offsets[new_child]
        };
        j.origin = isometry_to_urdf_pose(&origin);
        if reversed {
            let a = j.axis.xyz.0;
            j.axis.xyz = urdf_rs::Vec3([-a[0], -a[1], -a[2]]);
            j.parent.link = urdf.links[new_parent].name.clone();
            j.child.link = urdf.links[new_child].name.clone();
        }
    }
    out
}

/// The URDF re-rooted at a grasp link, as a simulator loads it ([`reroot_urdf`]), and its link
/// tree. Its links and joints are the original's, in the same order.
#[derive(Clone, Debug)]
pub struct RerootedUrdf {
    pub urdf: urdf_rs::Robot,
    /// Per link: its frame in the re-rooted URDF is its URDF frame · offset.
    pub offsets: Vec<Isometry3<f64>>,
    /// Per link: its parent link and the joint between them (`None` at the root).
    pub parent: Vec<Option<(usize, usize)>>,
    /// Per link: its re-rooted frame in the root link's frame at q = 0, the product of the
    /// re-rooted joint origins from the root down.
    pub zero: Vec<Isometry3<f64>>,
}

impl RerootedUrdf {
    /// `urdf` re-rooted at `tree.root`; `tree` built from `urdf`'s joints in file order.
    pub fn new(urdf: &urdf_rs::Robot, tree: &RootedTree) -> RerootedUrdf {
        let n = urdf.links.len();
        let urdf = reroot_urdf(urdf, tree);
        let mut parent = vec![None; n];
        for (link, p, _, joint) in &tree.order {
            parent[*link] = Some((*p, *joint));
        }
        let zero = (0..n)
            .map(|i| {
                let (mut frame, mut link) = (Isometry3::identity(), i);
                while let Some((p, j)) = parent[link] {
                    frame = isometry_from_urdf(&urdf.joints[j].origin) * frame;
                    link = p;
                }
                frame
            })
            .collect();
        RerootedUrdf {
            urdf,
            offsets: tree.urdf_frame_offsets(n),
            parent,
            zero,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Robot;
    use crate::world::Gripper;

    #[test]
    fn climbot5d_rerooted_zero_frames_and_swing_chain_match_the_design() {
        let robot = Robot::builtin("climbot5d").unwrap();
        let link = |n: &str| robot.link_index(n).unwrap();
        for base in [Gripper::G1, Gripper::G2] {
            let model = robot.rerooted_urdf(base);
            let (root, tip) = (robot.grasp_link(base), robot.grasp_link(base.other()));
            assert!(model.parent[root].is_none());
            // At zero the robot stands straight: the swinging grasp frame is the base's shifted
            // by l1+l2+l3+l4 = 1.1 along z and turned by pi about x.
            let rel = model.zero[tip];
            assert!((rel.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 1.1)).norm() < 1e-9);
            assert!((rel.rotation.angle() - std::f64::consts::PI).abs() < 1e-5);
            // The re-rooted file, evaluated joint by joint as a simulator does (origin ·
            // R(axis, q), axes as written in the file), agrees with the tree's kinematics.
            let q = [0.3, -0.7, 1.1, 0.4, -0.2];
            let (mut rerooted, mut at) = (Isometry3::identity(), tip);
            while let Some((parent, j)) = model.parent[at] {
                let joint = &model.urdf.joints[j];
                let mut local = isometry_from_urdf(&joint.origin);
                if let Some(k) = robot.joints.iter().position(|x| x.name == joint.name) {
                    let axis = Unit::new_normalize(Vector3::from(joint.axis.xyz.0));
                    local *= UnitQuaternion::from_axis_angle(&axis, q[k]);
                }
                (rerooted, at) = (local * rerooted, parent);
            }
            let rerooted = rerooted * model.offsets[tip].inverse();
            for fk in [robot.link_poses(base, &q)[tip], robot.swing_pose(base, &q)] {
                assert!((rerooted.translation.vector - fk.translation.vector).norm() < 1e-12);
                assert!(rerooted.rotation.angle_to(&fk.rotation) < 1e-12);
            }
        }
        let g = |n: &str| robot.links[link(n)].group;
        assert_eq!(g("g1"), g("g1_grasp"));
        assert_eq!(g("g2"), g("g2_grasp"));
        assert_ne!(g("g1"), g("m1"));
        assert!(robot.groups_adjacent(g("g1_grasp"), g("m1")));
        assert!(!robot.groups_adjacent(g("g1"), g("m2")));
        assert!(!robot.groups_adjacent(g("g1"), g("g2")));
    }
}
