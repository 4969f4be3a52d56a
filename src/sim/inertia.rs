//! A URDF link's mass properties as rapier takes them.

use super::convert::{to_pose, to_vector};
use crate::robot::capsule::isometry_from_urdf;
use nalgebra::{Isometry3, Matrix3, Rotation3, UnitQuaternion};
use rapier3d::prelude::MassProperties;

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

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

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
}
