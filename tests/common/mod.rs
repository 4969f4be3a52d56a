//! Shared by the integration tests: loading worlds, the swing test world, and the parry
//! (f64) form of the URDF shapes and poles used as the independent collision reference.
#![allow(dead_code)] // each test crate uses a different part

use nalgebra::{Isometry3, Vector3};
use parry3d_f64::math::{Pose as PPose, Rotation as PRot, Vector as PVec};
use parry3d_f64::shape::{Ball, ConvexPolyhedron, Cuboid, Cylinder, Shape as PShape};
use trussclimb::robot::Robot;
use trussclimb::robot::capsule::Shape;
use trussclimb::world::{Pole, PoleShape, World};

/// A configuration drawn uniformly within the URDF joint limits.
pub fn random_q(robot: &Robot, rng: &mut impl rand::Rng) -> Vec<f64> {
    robot
        .joints
        .iter()
        .map(|j| rng.gen_range(j.lower..j.upper))
        .collect()
}

/// A world (built-in name or path) with its robot, its `[robot]` settings applied.
pub fn load(name: &str) -> (World, Robot) {
    let w = World::load(name).unwrap();
    let r = Robot::load(&w.robot, &w.robot_config, &[]).unwrap();
    (w, r)
}

/// Base on the horizontal pole H (along x at z = 1), approach axis −y: t1 (joint 1) swings
/// the arm upwards for t1 < 0, towards the square pole X running along x 0.5 m from the t1
/// axis.
pub const SWING_WORLD: &str = r#"
name = "swing"
robot = "climbot5d"

[[poles]]
id = "H"
shape = "cylinder"
p0 = [-1.0, 0.0, 1.0]
dir = [1.0, 0.0, 0.0]
length = 2.0
size = 0.06

[[poles]]
id = "X"
shape = "square"
p0 = [-1.0, -0.6888, 1.2397]
dir = [1.0, 0.0, 0.0]
length = 2.0
size = 0.06
roll_deg = 30.0

[[footholds]]
id = "B"
pole = "H"
t = 1.0
gamma_deg = 90.0
"#;

pub fn to_ppose(iso: &Isometry3<f64>) -> PPose {
    let t = iso.translation.vector;
    let q = iso.rotation.coords;
    PPose::from_parts(
        PVec::new(t.x, t.y, t.z),
        PRot::from_xyzw(q.x, q.y, q.z, q.w),
    )
}

/// URDF collision shapes in parry form: (link, shape, pose in the link frame). URDF cylinders
/// run along z, parry's along y; a mesh is the convex hull of its vertices (parry's own hull
/// of the file's vertices, not the one the robot module computed), as the physics has it.
pub fn robot_shapes(r: &Robot) -> Vec<(usize, Box<dyn PShape>, Isometry3<f64>)> {
    let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
    let mut out: Vec<(usize, Box<dyn PShape>, Isometry3<f64>)> = Vec::new();
    for (i, l) in r.links.iter().enumerate() {
        for (s, o) in &l.shapes {
            let (shape, pose): (Box<dyn PShape>, Isometry3<f64>) = match s {
                Shape::Box { half } => {
                    (Box::new(Cuboid::new(PVec::new(half.x, half.y, half.z))), *o)
                }
                Shape::Cylinder { radius, length } => {
                    (Box::new(Cylinder::new(length / 2.0, *radius)), o * y_to_z)
                }
                Shape::Sphere { radius } => (Box::new(Ball::new(*radius)), *o),
                Shape::Mesh(mesh) => {
                    let points: Vec<PVec> = mesh
                        .vertices
                        .iter()
                        .map(|p| PVec::new(p.x, p.y, p.z))
                        .collect();
                    let hull = ConvexPolyhedron::from_convex_hull(&points).expect("a solid mesh");
                    (Box::new(hull), *o)
                }
            };
            out.push((i, shape, pose));
        }
    }
    out
}

/// A pole as a parry solid in the world, from the world module's section frame.
pub fn pole_shape(p: &Pole) -> (Box<dyn PShape>, Isometry3<f64>) {
    let rot = nalgebra::UnitQuaternion::from_rotation_matrix(&p.section_rotation());
    let pose = Isometry3::from_parts(p.point(p.length / 2.0).coords.into(), rot);
    match p.shape {
        PoleShape::Square => (
            Box::new(Cuboid::new(PVec::new(
                p.length / 2.0,
                p.size / 2.0,
                p.size / 2.0,
            ))),
            pose,
        ),
        // parry's cylinder axis is y: turn y onto the section's x.
        PoleShape::Cylinder => (
            Box::new(Cylinder::new(p.length / 2.0, p.size / 2.0)),
            pose * Isometry3::rotation(Vector3::z() * -std::f64::consts::FRAC_PI_2),
        ),
    }
}

/// Plans paper-5d's S1 (seed 2) into `dir/plan.json` and writes `dir/straight.json`: the
/// same plan moving in a straight joint-space line from its first to its last sample over
/// 8 s, which the world is built to make hit a pole.
pub fn straight_plan(dir: &std::path::Path) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trussclimb"))
        .args(["plan", "paper-5d", "--step", "S1", "--seed", "2"])
        .args(["--out", "plan.json"])
        .current_dir(dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{stderr}");
    let text = std::fs::read_to_string(dir.join("plan.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let samples = v["steps"][0]["samples"].as_array().unwrap().clone();
    let q = |s: &serde_json::Value| -> Vec<f64> { serde_json::from_value(s["q"].clone()).unwrap() };
    let (q0, q1) = (q(&samples[0]), q(&samples[samples.len() - 1]));
    let n = 400;
    let straight: Vec<serde_json::Value> = (0..=n)
        .map(|k| {
            let f = k as f64 / n as f64;
            let q: Vec<f64> = q0
                .iter()
                .zip(&q1)
                .map(|(a, b)| a * (1.0 - f) + b * f)
                .collect();
            serde_json::json!({"t": 8.0 * f, "q": q})
        })
        .collect();
    v["steps"][0]["samples"] = straight.into();
    std::fs::write(dir.join("straight.json"), v.to_string()).unwrap();
}

/// Equal JSON structure and strings, numbers within `tol` (absolute); `at` names the place
/// in failures.
pub fn assert_json_close(a: &serde_json::Value, b: &serde_json::Value, tol: f64, at: &str) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= tol, "{at}: {x} vs {y}");
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{at}");
            for (i, (x, y)) in x.iter().zip(y).enumerate() {
                assert_json_close(x, y, tol, &format!("{at}[{i}]"));
            }
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(
                x.keys().collect::<Vec<_>>(),
                y.keys().collect::<Vec<_>>(),
                "{at}"
            );
            for (k, v) in x {
                assert_json_close(v, &y[k], tol, &format!("{at}.{k}"));
            }
        }
        _ => assert_eq!(a, b, "{at}"),
    }
}
