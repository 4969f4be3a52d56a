//! The gait of a climbing step (the paper's footnote 1 and its ref. [4]).
//!
//! Inchworm keeps the order of the two grippers, so the base foothold is at an end of the
//! three footholds (from, base, to). Flipping-over and turning-around swap the order, so the
//! base is in the middle: flipping-over swings the gripper over the base in the robot plane
//! and it lands with the heading it left with; turning-around turns the body about the base
//! gripper's approach axis, so the target frame is the initial one turned by π about it.

use nalgebra::{Isometry3, Rotation3, UnitQuaternion, Vector3};

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Gait {
    Inchworm,
    FlippingOver,
    TurningAround,
}

impl Gait {
    pub fn name(self) -> &'static str {
        match self {
            Gait::Inchworm => "inchworm",
            Gait::FlippingOver => "flipping-over",
            Gait::TurningAround => "turning-around",
        }
    }
}

/// Classifies a step from the world frames of its three footholds.
pub fn classify(base: &Isometry3<f64>, from: &Isometry3<f64>, to: &Isometry3<f64>) -> Gait {
    let (b, f, t) = (
        base.translation.vector,
        from.translation.vector,
        to.translation.vector,
    );
    if (t - f).norm() < (b - f).norm().max((t - b).norm()) {
        return Gait::Inchworm;
    }
    // In the base frame: is `to` closer to `from` itself or to `from` turned by π about z?
    let inv = base.inverse();
    let (rf, rt) = ((inv * from).rotation, (inv * to).rotation);
    let turned = UnitQuaternion::from_rotation_matrix(&Rotation3::from_axis_angle(
        &Vector3::z_axis(),
        std::f64::consts::PI,
    )) * rf;
    if rt.angle_to(&rf) <= rt.angle_to(&turned) {
        Gait::FlippingOver
    } else {
        Gait::TurningAround
    }
}
