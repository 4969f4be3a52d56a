//! The URDF link tree rooted at either grasp frame: forward kinematics of every link and
//! re-rooting of the URDF itself (for rapier). One model, two roots — never a second model.

use nalgebra::{Isometry3, Unit, UnitQuaternion, Vector3};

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
            let local = match edge {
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
            };
            out[*link] = out[*parent] * local;
        }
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
