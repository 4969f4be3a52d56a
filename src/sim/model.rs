//! What `sim` needs to know about a URDF besides what rapier3d-urdf builds from it: the
//! zero-configuration frame of every link, its rigid group (links joined by fixed joints) and
//! which groups a moving joint joins directly (the self-contact filter of DESIGN.md).

use super::SimError;
use super::convert::{to_pose, to_vector};
use crate::robot::capsule::isometry_from_urdf;
use nalgebra::{Isometry3, Matrix3, Quaternion, Rotation3, Unit, UnitQuaternion, Vector3};
use rapier3d::prelude::MassProperties;

/// The URDF tree at q = 0.
pub struct UrdfTree {
    /// Link names in URDF order.
    pub names: Vec<String>,
    /// Each link's frame in the root link's frame at q = 0.
    pub zero: Vec<Isometry3<f64>>,
    /// Rigid group of each link (links joined only by fixed joints share one).
    pub group: Vec<usize>,
    /// `adjacent[a][b]`: groups a and b are the same or joined directly by a moving joint.
    pub adjacent: Vec<Vec<bool>>,
    /// Per link: its parent link and the URDF joint between them (`None` at the root).
    pub parent: Vec<Option<(usize, usize)>>,
}

impl UrdfTree {
    pub fn new(urdf: &urdf_rs::Robot) -> Result<UrdfTree, SimError> {
        let names: Vec<String> = urdf.links.iter().map(|l| l.name.clone()).collect();
        let index = |name: &str| {
            names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| SimError::Model(format!("joint refers to unknown link `{name}`")))
        };
        let n = names.len();
        // parent[child] = (parent link, joint index)
        let mut parent: Vec<Option<(usize, usize)>> = vec![None; n];
        for (j, joint) in urdf.joints.iter().enumerate() {
            let (p, c) = (index(&joint.parent.link)?, index(&joint.child.link)?);
            if parent[c].is_some() {
                return Err(SimError::Model(format!(
                    "link `{}` has two parents",
                    names[c]
                )));
            }
            parent[c] = Some((p, j));
        }
        let roots: Vec<usize> = (0..n).filter(|&i| parent[i].is_none()).collect();
        if roots.len() != 1 {
            return Err(SimError::Model(format!(
                "URDF has {} roots, expected one",
                roots.len()
            )));
        }
        // Zero frames by walking up to the root (the tree is small).
        let mut zero = Vec::with_capacity(n);
        for i in 0..n {
            let (mut frame, mut link, mut hops) = (Isometry3::identity(), i, 0);
            while let Some((p, j)) = parent[link] {
                frame = isometry_from_urdf(&urdf.joints[j].origin) * frame;
                link = p;
                hops += 1;
                if hops > n {
                    return Err(SimError::Model("URDF joints form a loop".into()));
                }
            }
            zero.push(frame);
        }
        // Union-find over fixed joints.
        let mut group: Vec<usize> = (0..n).collect();
        fn find(g: &mut [usize], i: usize) -> usize {
            let mut r = i;
            while g[r] != r {
                r = g[r];
            }
            g[i] = r;
            r
        }
        for joint in &urdf.joints {
            if joint.joint_type == urdf_rs::JointType::Fixed {
                let (a, b) = (index(&joint.parent.link)?, index(&joint.child.link)?);
                let (ra, rb) = (find(&mut group, a), find(&mut group, b));
                group[ra.max(rb)] = ra.min(rb);
            }
        }
        let roots_of: Vec<usize> = (0..n).map(|i| find(&mut group, i)).collect();
        let mut ids: Vec<usize> = roots_of.clone();
        ids.sort_unstable();
        ids.dedup();
        let group: Vec<usize> = roots_of
            .iter()
            .map(|r| ids.binary_search(r).unwrap_or_default())
            .collect();
        let ng = ids.len();
        let mut adjacent = vec![vec![false; ng]; ng];
        for (g, row) in adjacent.iter_mut().enumerate() {
            row[g] = true;
        }
        for joint in &urdf.joints {
            let (a, b) = (
                group[index(&joint.parent.link)?],
                group[index(&joint.child.link)?],
            );
            adjacent[a][b] = true;
            adjacent[b][a] = true;
        }
        Ok(UrdfTree {
            names,
            zero,
            group,
            adjacent,
            parent,
        })
    }

    pub fn link(&self, name: &str) -> Result<usize, SimError> {
        self.names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| SimError::Model(format!("URDF has no link `{name}`")))
    }
}

/// A link's URDF `<inertial>` as rapier mass properties in the link frame. Not left to
/// rapier3d-urdf 0.36: it drops the inertial origin's rotation (which the re-rooted URDF gives
/// the links of reversed joints), and parry 0.31's `with_inertia_matrix` returns a wrong
/// principal frame for some tensors with two equal moments (the grippers' diag(0.01, 0.00545,
/// 0.00545) came back as diag(0.00545, 0.01, 0.00545)). Diagonalised in f64 by nalgebra.
/// `inertial` is checked finite and positive semi-definite where the robot is loaded.
pub fn mass_properties(inertial: &urdf_rs::Inertial) -> MassProperties {
    let origin = isometry_from_urdf(&inertial.origin);
    let i = &inertial.inertia;
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let eigen = tensor.symmetric_eigen();
    let mut axes = eigen.eigenvectors;
    if axes.determinant() < 0.0 {
        axes.column_mut(2).neg_mut();
    }
    let axes = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(axes));
    let principal = to_pose(&Isometry3::from_parts(
        origin.translation,
        origin.rotation * axes,
    ));
    MassProperties::with_principal_inertia_frame(
        principal.translation,
        inertial.mass.value as f32,
        to_vector(&eigen.eigenvalues.map(|e| e.max(0.0))),
        principal.rotation,
    )
}

/// Forward kinematics of one link of a URDF from its root: `origin · R(axis, q)` per joint
/// on the path (fixed joints: `origin`), with q in the plan's joint order. About 10× cheaper
/// than rapier's multibody FK, and it is evaluated at every simulated step.
pub struct LinkChain {
    /// Root to link, one per joint.
    joints: Vec<ChainJoint>,
}

/// A joint of a [`LinkChain`]: `origin · R(axis, q)` as its origin's translation and the
/// rotation `cos(q/2) r + sin(q/2) p`, with r the origin's rotation and p = r (0, axis) (the
/// product of r and the axis–angle quaternion, expanded once).
struct ChainJoint {
    translation: Vector3<f64>,
    rotation: Quaternion<f64>,
    /// A moving joint's index in the plan's joint order, and its p.
    turned_by: Option<(usize, Quaternion<f64>)>,
}

impl LinkChain {
    /// The chain to `link` (index into `urdf.links`) in `tree` (of `urdf`); `joint_names` are
    /// the moving joints in plan order.
    pub fn new(
        urdf: &urdf_rs::Robot,
        tree: &UrdfTree,
        link: usize,
        joint_names: &[String],
    ) -> Result<LinkChain, SimError> {
        let mut joints = Vec::new();
        let mut at = link;
        while let Some((parent, j)) = tree.parent[at] {
            let j = &urdf.joints[j];
            let moving = match j.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    let index = joint_names
                        .iter()
                        .position(|n| n == &j.name)
                        .ok_or_else(|| {
                            SimError::Model(format!("moving joint `{}` is not planned", j.name))
                        })?;
                    let [x, y, z] = j.axis.xyz.0;
                    let axis = Unit::try_new(Vector3::new(x, y, z), 1e-9).ok_or_else(|| {
                        SimError::Model(format!("joint `{}` has a zero axis", j.name))
                    })?;
                    Some((index, axis))
                }
                ref other => {
                    return Err(SimError::Model(format!(
                        "joint `{}`: type {other:?} is not supported",
                        j.name
                    )));
                }
            };
            let origin = isometry_from_urdf(&j.origin);
            let rotation = *origin.rotation.quaternion();
            joints.push(ChainJoint {
                translation: origin.translation.vector,
                rotation,
                turned_by: moving.map(|(index, axis): (usize, Unit<Vector3<f64>>)| {
                    (index, rotation * Quaternion::from_imag(axis.into_inner()))
                }),
            });
            at = parent;
        }
        joints.reverse();
        Ok(LinkChain { joints })
    }

    /// The link's frame in the root link's frame at `q`.
    pub fn pose(&self, q: &[f64]) -> Isometry3<f64> {
        self.joints
            .iter()
            .fold(Isometry3::identity(), |frame, joint| {
                let rotation = match joint.turned_by {
                    Some((j, p)) => {
                        let (sin, cos) = (q[j] / 2.0).sin_cos();
                        joint.rotation * cos + p * sin
                    }
                    None => joint.rotation,
                };
                Isometry3::from_parts(
                    (frame.translation.vector + frame.rotation * joint.translation).into(),
                    frame.rotation * UnitQuaternion::new_unchecked(rotation),
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tensor back from the mass properties, in the link frame.
    fn tensor_of(mp: &MassProperties) -> Matrix3<f64> {
        let r = mp.principal_inertia_local_frame;
        let r = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        ))
        .to_rotation_matrix();
        let d = mp.principal_inertia();
        let d = Matrix3::from_diagonal(&Vector3::new(d.x as f64, d.y as f64, d.z as f64));
        r.matrix() * d * r.matrix().transpose()
    }

    #[test]
    fn urdf_inertials_keep_their_tensor_and_their_origin_rotation() {
        let inertial = |rpy: [f64; 3], d: [f64; 3], ixy: f64| urdf_rs::Inertial {
            origin: urdf_rs::Pose {
                xyz: urdf_rs::Vec3([0.0, 0.0, -0.01]),
                rpy: urdf_rs::Vec3(rpy),
            },
            mass: urdf_rs::Mass { value: 1.5 },
            inertia: urdf_rs::Inertia {
                ixx: d[0],
                ixy,
                ixz: 0.0,
                iyy: d[1],
                iyz: 0.0,
                izz: d[2],
            },
        };
        // The gripper's tensor (two equal moments), which parry's `with_inertia_matrix` turns
        // by 90°; a general one; and both under an origin rotation.
        for (rpy, d, ixy) in [
            ([0.0, 0.0, 0.0], [0.01, 0.00545, 0.00545], 0.0),
            ([0.0, 0.0, 0.0], [0.004, 0.006, 0.009], 0.001),
            (
                [std::f64::consts::PI, 0.0, 0.0],
                [0.01, 0.00545, 0.00545],
                0.0,
            ),
            ([0.3, -1.1, 2.0], [0.004, 0.006, 0.009], 0.001),
        ] {
            let i = inertial(rpy, d, ixy);
            let mp = mass_properties(&i);
            let r = isometry_from_urdf(&i.origin).rotation.to_rotation_matrix();
            let local = Matrix3::new(d[0], ixy, 0.0, ixy, d[1], 0.0, 0.0, 0.0, d[2]);
            let expected = r.matrix() * local * r.matrix().transpose();
            let err = (tensor_of(&mp) - expected).norm() / expected.norm();
            assert!(err < 1e-6, "rpy {rpy:?} {d:?}: relative error {err:.2e}");
            assert!((mp.mass() - 1.5).abs() < 1e-6);
            assert!((mp.local_com.z + 0.01).abs() < 1e-7);
        }
    }

    #[test]
    fn climbot5d_zero_frames_groups_and_adjacency_match_the_design() {
        let urdf = urdf_rs::read_file("urdf/climbot5d.urdf").unwrap();
        let tree = UrdfTree::new(&urdf).unwrap();
        let f = |n: &str| tree.zero[tree.link(n).unwrap()];
        // At zero the robot stands straight: g2_grasp is g1_grasp shifted by l1+l2+l3+l4 = 1.1
        // along z and turned by pi about x (DESIGN.md, "Zero configuration").
        let rel = f("g1_grasp").inverse() * f("g2_grasp");
        assert!((rel.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 1.1)).norm() < 1e-9);
        assert!((rel.rotation.angle() - std::f64::consts::PI).abs() < 1e-5);
        let g = |n: &str| tree.group[tree.link(n).unwrap()];
        assert_eq!(g("g1"), g("g1_grasp"));
        assert_eq!(g("g2"), g("g2_grasp"));
        assert_ne!(g("g1"), g("m1"));
        assert!(tree.adjacent[g("g1_grasp")][g("m1")]);
        assert!(!tree.adjacent[g("g1")][g("m2")]);
        assert!(!tree.adjacent[g("g1")][g("g2")]);
    }
}
