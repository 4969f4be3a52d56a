//! Geometry → foxglove scene primitives (poles, link shapes, paths, contact markers).

use foxglove::schemas::{
    Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3 as FgPoint3, Pose, Quaternion,
    SceneEntity, SpherePrimitive, Timestamp, TriangleListPrimitive, Vector3 as FgVector3,
    line_primitive,
};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::input::{LinkGeometry, ShapeKind};
use crate::world::{Pole, PoleShape};

/// The world frame id of every world-fixed entity.
pub(crate) const WORLD_FRAME: &str = "world";

const POLE_COLOR: Color = rgba(0.62, 0.62, 0.66, 1.0);
const LINK_COLOR: Color = rgba(0.25, 0.45, 0.80, 0.85);
const PATH_COLOR: Color = rgba(0.10, 0.85, 0.30, 1.0);
const START_TREE_COLOR: Color = rgba(0.95, 0.65, 0.10, 0.35);
const GOAL_TREE_COLOR: Color = rgba(0.60, 0.30, 0.95, 0.35);
const CONTACT_COLOR: Color = rgba(1.0, 0.1, 0.1, 1.0);
/// Diameter of a contact marker sphere, metres.
const CONTACT_MARKER_M: f64 = 0.02;

const fn rgba(r: f64, g: f64, b: f64, a: f64) -> Color {
    Color { r, g, b, a }
}

pub(crate) fn vector(v: &Vector3<f64>) -> FgVector3 {
    FgVector3 {
        x: v.x,
        y: v.y,
        z: v.z,
    }
}

pub(crate) fn quaternion(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

fn point(p: &Point3<f64>) -> FgPoint3 {
    FgPoint3 {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

pub(crate) fn pose(iso: &Isometry3<f64>) -> Pose {
    Pose {
        position: Some(vector(&iso.translation.vector)),
        orientation: Some(quaternion(&iso.rotation)),
    }
}

/// An entity without primitives yet.
fn entity(id: &str, frame_id: &str, frame_locked: bool, stamp: Timestamp) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: frame_id.to_string(),
        id: id.to_string(),
        frame_locked,
        ..Default::default()
    }
}

/// A pole as a cylinder or cube placed by its solid frame ([`Pole::solid_frame`]).
/// Foxglove cylinders have their axis along z, so the cylinder is turned by Ry(π/2) (z → x).
pub(crate) fn pole_entity(pole: &Pole, stamp: Timestamp) -> SceneEntity {
    let frame = pole.solid_frame();
    let mut e = entity(&pole.id, WORLD_FRAME, false, stamp);
    match pole.shape {
        PoleShape::Cylinder => {
            let z_to_x =
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), 0.5 * std::f64::consts::PI);
            e.cylinders.push(CylinderPrimitive {
                pose: Some(pose(&(frame * z_to_x))),
                size: Some(vector(&Vector3::new(pole.size, pole.size, pole.length))),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color: Some(POLE_COLOR),
            })
        }
        PoleShape::Square => e.cubes.push(CubePrimitive {
            pose: Some(pose(&frame)),
            size: Some(vector(&Vector3::new(pole.length, pole.size, pole.size))),
            color: Some(POLE_COLOR),
        }),
    }
    e
}

/// A link's collision shapes locked to its frame (URDF cylinders, like foxglove's, run along z).
pub(crate) fn link_entity(link: &LinkGeometry, stamp: Timestamp) -> SceneEntity {
    let mut e = entity(&link.name, &link.name, true, stamp);
    for shape in &link.shapes {
        let pose = Some(pose(&shape.origin));
        let color = Some(LINK_COLOR);
        match &shape.kind {
            ShapeKind::Box { size } => e.cubes.push(CubePrimitive {
                pose,
                size: Some(vector(size)),
                color,
            }),
            ShapeKind::Cylinder { radius, length } => e.cylinders.push(CylinderPrimitive {
                pose,
                size: Some(vector(&Vector3::new(2.0 * radius, 2.0 * radius, *length))),
                bottom_scale: 1.0,
                top_scale: 1.0,
                color,
            }),
            ShapeKind::Sphere { radius } => e.spheres.push(SpherePrimitive {
                pose,
                size: Some(vector(&Vector3::repeat(2.0 * radius))),
                color,
            }),
            ShapeKind::Triangles { points, triangles } => e.triangles.push(TriangleListPrimitive {
                pose,
                points: points
                    .iter()
                    .map(|p| FgPoint3 {
                        x: p.x,
                        y: p.y,
                        z: p.z,
                    })
                    .collect(),
                color,
                colors: Vec::new(),
                indices: triangles.iter().flatten().copied().collect(),
            }),
        }
    }
    e
}

fn line(
    kind: line_primitive::Type,
    points: Vec<FgPoint3>,
    thickness: f64,
    color: Color,
) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: Some(pose(&Isometry3::identity())),
        thickness,
        scale_invariant: true,
        points,
        color: Some(color),
        ..Default::default()
    }
}

/// The planned path as a line strip (entity `path`).
pub(crate) fn path_entity(points: &[Point3<f64>], stamp: Timestamp) -> SceneEntity {
    let mut e = entity("path", WORLD_FRAME, false, stamp);
    e.lines.push(line(
        line_primitive::Type::LineStrip,
        points.iter().map(point).collect(),
        3.0,
        PATH_COLOR,
    ));
    e
}

/// Tree edges as a line list (entities `tree/start` and `tree/goal`).
pub(crate) fn tree_entity(
    id: &str,
    edges: &[(Point3<f64>, Point3<f64>)],
    goal: bool,
    stamp: Timestamp,
) -> SceneEntity {
    let mut e = entity(id, WORLD_FRAME, false, stamp);
    let color = if goal {
        GOAL_TREE_COLOR
    } else {
        START_TREE_COLOR
    };
    let points = edges
        .iter()
        .flat_map(|(a, b)| [point(a), point(b)])
        .collect();
    e.lines
        .push(line(line_primitive::Type::LineList, points, 1.0, color));
    e
}

/// A red sphere at a contact point (entity `contact/<n>`).
pub(crate) fn contact_entity(n: u64, at: &Point3<f64>, stamp: Timestamp) -> SceneEntity {
    let mut e = entity(&format!("contact/{n}"), WORLD_FRAME, false, stamp);
    e.spheres.push(SpherePrimitive {
        pose: Some(pose(&Isometry3::translation(at.x, at.y, at.z))),
        size: Some(vector(&Vector3::repeat(CONTACT_MARKER_M))),
        color: Some(CONTACT_COLOR),
    });
    e
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, Unit};

    fn to_na(p: &Pose) -> Isometry3<f64> {
        let t = p.position.unwrap();
        let q = p.orientation.unwrap();
        Isometry3::from_parts(
            Translation3::new(t.x, t.y, t.z),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)),
        )
    }

    fn pole(id: &str, shape: PoleShape, p0: Point3<f64>, dir: Vector3<f64>, length: f64) -> Pole {
        Pole {
            id: id.into(),
            shape,
            p0,
            dir: Unit::new_normalize(dir),
            length,
            size: 0.06,
            roll: if shape == PoleShape::Square { 0.3 } else { 0.0 },
            line: 1,
        }
    }

    #[test]
    fn cylinder_pole_spans_p0_to_p0_plus_length_along_its_axis() {
        let dir = Vector3::new(1.0, -2.0, 0.5);
        let pole = pole(
            "A",
            PoleShape::Cylinder,
            Point3::new(0.3, 0.1, -0.2),
            dir,
            2.0,
        );
        let e = pole_entity(&pole, Timestamp::new(0, 0));
        let c = &e.cylinders[0];
        let iso = to_na(c.pose.as_ref().unwrap());
        let h = c.size.as_ref().unwrap().z;
        // The cylinder's flat faces are at ±h/2 along its local z.
        let bottom = iso * Point3::new(0.0, 0.0, -0.5 * h);
        let top = iso * Point3::new(0.0, 0.0, 0.5 * h);
        assert!((bottom - pole.p0).norm() < 1e-12);
        assert!((top - pole.end()).norm() < 1e-12);
        assert_eq!(e.id, "A");
        assert_eq!(e.frame_id, WORLD_FRAME);
    }

    #[test]
    fn square_pole_is_a_cube_along_dir_with_faces_rolled() {
        let dir = Vector3::new(0.0, 1.0, 1.0);
        let pole = pole("S", PoleShape::Square, Point3::new(1.0, 2.0, 0.5), dir, 1.5);
        let e = pole_entity(&pole, Timestamp::new(0, 0));
        let iso = to_na(e.cubes[0].pose.as_ref().unwrap());
        assert!((iso.rotation * Vector3::x() - pole.dir.into_inner()).norm() < 1e-12);
        // The cube's local y face normal is the section frame's y.
        let face = pole.section_rotation() * Vector3::y();
        assert!((iso.rotation * Vector3::y() - face).norm() < 1e-12);
        let mid = pole.point(0.75);
        assert!((Point3::from(iso.translation.vector) - mid).norm() < 1e-12);
        let s = e.cubes[0].size.as_ref().unwrap();
        assert_eq!((s.x, s.y, s.z), (1.5, 0.06, 0.06));
    }
}
