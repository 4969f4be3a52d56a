//! Conversions at the rapier boundary: rapier 0.36 speaks glam `f32` types (glamx `Pose3`),
//! the rest of the crate nalgebra `f64`.

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Pose, Rotation, Vector};

/// nalgebra isometry → rapier pose (rounded to `f32`).
pub fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords; // (x, y, z, w)
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.x as f32, q.y as f32, q.z as f32, q.w as f32).normalize(),
    )
}

/// rapier pose → nalgebra isometry.
pub fn to_isometry(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let q = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(
            q.w as f64, q.x as f64, q.y as f64, q.z as f64,
        )),
    )
}

/// rapier vector → nalgebra point.
pub fn to_point(v: Vector) -> Point3<f64> {
    Point3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// nalgebra vector → rapier vector.
pub fn to_vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pose_round_trip_is_exact_to_f32_precision() {
        let iso = Isometry3::new(Vector3::new(0.3, -1.2, 2.5), Vector3::new(0.4, -0.7, 1.9));
        let back = to_isometry(&to_pose(&iso));
        assert!((back.translation.vector - iso.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&iso.rotation) < 1e-6);
        let p = nalgebra::Point3::new(0.1, 0.2, -0.3);
        let q = to_pose(&iso).transform_point(Vector::new(0.1, 0.2, -0.3));
        assert!((to_point(q) - iso * p).norm() < 1e-6);
    }
}
