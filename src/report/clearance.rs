//! Clearance between the robot and the truss at recorded instants, measured from the
//! recording alone: parry's distance between each link's collision solids (from `/robot`,
//! placed by `/tf`) and each pole's solid (from `/truss`).
//!
//! A gripper is exempt from the pole it grasps: link `L` is not measured against a pole while
//! the origin of frame `L_grasp` lies inside that pole's solid (the base gripper all along,
//! the swinging one once it closes on its target), as the verifier exempts the base gripper.
//! Self clearance (link against link) is not measured here; self contacts are in `/contacts`.

use std::f32::consts::FRAC_PI_2;

use rapier3d::parry::math::{Pose, Rotation, Vector};
use rapier3d::parry::query;
use rapier3d::parry::shape::{Ball, Cuboid, Cylinder, SharedShape};

use super::decode::{Body, Pose7, Solid};

/// A solid ready for parry: its shape, its pose in its body's frame, a bounding radius.
struct Part {
    shape: SharedShape,
    local: Pose,
    radius: f32,
}

struct Pole {
    parts: Vec<Part>,
    /// The pole's solid as given, for the grasp test.
    solids: Vec<Solid>,
}

/// The truss and the robot's links, measured against each other.
pub struct ClearanceModel {
    poles: Vec<Pole>,
    /// (link name, its parts), in `/robot` order.
    links: Vec<(String, Vec<Part>)>,
}

fn pose(p: &Pose7) -> Pose {
    Pose::from_parts(
        Vector::new(p[0] as f32, p[1] as f32, p[2] as f32),
        Rotation::from_xyzw(p[3] as f32, p[4] as f32, p[5] as f32, p[6] as f32).normalize(),
    )
}

fn part(s: &Solid) -> Part {
    let [x, y, z] = s.size.map(|v| (v * 0.5) as f32);
    let (shape, local) = match s.kind {
        "cube" => (
            SharedShape::new(Cuboid::new(Vector::new(x, y, z))),
            pose(&s.pose),
        ),
        // foxglove cylinders run along z, parry's along y: turn y onto z.
        "cylinder" => (
            SharedShape::new(Cylinder::new(z, x.max(y))),
            pose(&s.pose) * Pose::from_parts(Vector::ZERO, Rotation::from_rotation_x(FRAC_PI_2)),
        ),
        _ => (SharedShape::new(Ball::new(x.max(y).max(z))), pose(&s.pose)),
    };
    Part {
        shape,
        local,
        radius: Vector::new(x, y, z).length(),
    }
}

/// Whether world point `p` lies inside a solid at pose `world` (a pole's, in `world`).
fn inside(s: &Solid, p: Vector) -> bool {
    let local = pose(&s.pose).inverse() * p;
    let h = s.size.map(|v| (v * 0.5) as f32);
    match s.kind {
        "cylinder" => local.z.abs() <= h[2] && local.x.hypot(local.y) <= h[0].max(h[1]),
        "cube" => local.x.abs() <= h[0] && local.y.abs() <= h[1] && local.z.abs() <= h[2],
        _ => local.length() <= h[0],
    }
}

impl ClearanceModel {
    pub fn new(truss: &[Body], robot: &[Body]) -> ClearanceModel {
        ClearanceModel {
            poles: truss
                .iter()
                .map(|b| Pole {
                    parts: b.solids.iter().map(part).collect(),
                    solids: b.solids.clone(),
                })
                .collect(),
            links: robot
                .iter()
                .filter(|b| !b.solids.is_empty())
                .map(|b| (b.id.clone(), b.solids.iter().map(part).collect()))
                .collect(),
        }
    }

    /// The link names measured, in the order [`per_link`](Self::per_link) returns them.
    pub fn link_names(&self) -> Vec<String> {
        self.links.iter().map(|(n, _)| n.clone()).collect()
    }

    /// Each link's clearance to the nearest pole (metres, 0 when touching; `None` without a
    /// pose in `frames` or without a pole to measure), with every frame's world pose.
    pub fn per_link(&self, frames: &dyn Fn(&str) -> Option<Pose7>) -> Vec<Option<f64>> {
        self.links
            .iter()
            .map(|(name, parts)| {
                let at = pose(&frames(name)?);
                let grasp = frames(&format!("{name}_grasp")).map(|g| pose(&g).translation);
                let mut best = f32::INFINITY;
                for pole in &self.poles {
                    if grasp.is_some_and(|g| pole.solids.iter().any(|s| inside(s, g))) {
                        continue;
                    }
                    best = best.min(distance(&at, parts, &pole.parts, best));
                }
                best.is_finite().then_some(best as f64)
            })
            .collect()
    }
}

/// The smallest distance between a link's parts at `at` and a pole's parts (world), or
/// `bound` when the bounding spheres show that none is below it.
fn distance(at: &Pose, link: &[Part], pole: &[Part], bound: f32) -> f32 {
    let mut best = bound;
    for a in link {
        let pa = *at * a.local;
        for b in pole {
            let gap = (pa.translation - b.local.translation).length() - a.radius - b.radius;
            if gap >= best {
                continue;
            }
            if let Ok(d) = query::distance(&pa, &*a.shape, &b.local, &*b.shape) {
                best = best.min(d.distance.max(0.0));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solid(kind: &'static str, at: [f64; 3], size: [f64; 3]) -> Solid {
        Solid {
            kind,
            pose: [at[0], at[1], at[2], 0.0, 0.0, 0.0, 1.0],
            size,
        }
    }

    #[test]
    fn a_ball_beside_a_z_cylinder_is_its_gap_away_and_a_grasping_link_is_exempt() {
        // A pole of diameter 0.1 along z through the origin; a link ball of radius 0.05
        // whose frame is 0.3 m along x: 0.3 − 0.05 − 0.05 = 0.2 m of clearance.
        let truss = [Body {
            id: "A".into(),
            solids: vec![solid("cylinder", [0.0; 3], [0.1, 0.1, 2.0])],
        }];
        let robot = [Body {
            id: "g1".into(),
            solids: vec![solid("sphere", [0.0; 3], [0.1, 0.1, 0.1])],
        }];
        let model = ClearanceModel::new(&truss, &robot);
        let at = |x: f64| [x, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let free = model.per_link(&|n: &str| (n == "g1").then_some(at(0.3)));
        assert!((free[0].unwrap() - 0.2).abs() < 1e-4, "{free:?}");
        // Its grasp frame on the pole's axis: the pole is the one it holds.
        let held = model.per_link(&|n: &str| match n {
            "g1" => Some(at(0.3)),
            "g1_grasp" => Some(at(0.0)),
            _ => None,
        });
        assert_eq!(held, vec![None]);
        // The cylinder's axis is z: 1.5 m up along z is past its end (length 2).
        let above =
            model.per_link(&|n: &str| (n == "g1").then_some([0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 1.0]));
        assert!((above[0].unwrap() - 0.45).abs() < 1e-4, "{above:?}");
    }
}
