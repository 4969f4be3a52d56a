//! The truss world: poles (given as such, or as the members between nodes), footholds
//! (eq. 2–3), steps and climbs, loaded from TOML with errors that name the file, the line
//! and the item (the format: docs/world-format.md).

mod frame;
mod parse;
mod truss;

pub use frame::{grasp_frame, grasp_rotation};
pub use truss::COINCIDENT_M;

use nalgebra::{Isometry3, Point3, Rotation3, Translation3, Unit, UnitQuaternion, Vector3};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// The world used when the command line names none.
pub const DEFAULT_WORLD: &str = "paper-5d";

/// Worlds embedded in the binary, by name.
const BUILTINS: [(&str, &str); 4] = [
    ("paper-5d", include_str!("../../worlds/paper-5d.toml")),
    ("paper-6d", include_str!("../../worlds/paper-6d.toml")),
    ("climb-5d", include_str!("../../worlds/climb-5d.toml")),
    ("climb-6d", include_str!("../../worlds/climb-6d.toml")),
];

/// Names accepted by [`World::load`] without a file.
pub fn builtin_names() -> &'static [&'static str] {
    &["paper-5d", "paper-6d", "climb-5d", "climb-6d"]
}

/// Cross-section of a pole.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum PoleShape {
    /// Round, `size` is the diameter.
    Cylinder,
    /// Square, `size` is the side; faces follow [`Pole::section_rotation`].
    Square,
}

/// One of the robot's two grippers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Gripper {
    G1,
    G2,
}

impl Gripper {
    /// The gripper that is not `self`.
    pub fn other(self) -> Gripper {
        match self {
            Gripper::G1 => Gripper::G2,
            Gripper::G2 => Gripper::G1,
        }
    }

    /// The name used in world files: "g1" or "g2".
    pub fn name(self) -> &'static str {
        match self {
            Gripper::G1 => "g1",
            Gripper::G2 => "g2",
        }
    }

    /// The default URDF frame at the grasp centre of this gripper (a world may name others,
    /// see [`RobotConfig`]).
    pub fn grasp_link(self) -> &'static str {
        match self {
            Gripper::G1 => "g1_grasp",
            Gripper::G2 => "g2_grasp",
        }
    }
}

/// A straight pole: points p0 + t·dir, t ∈ [0, length] (eq. 2).
#[derive(Debug, Clone)]
pub struct Pole {
    pub id: String,
    pub shape: PoleShape,
    pub p0: Point3<f64>,
    pub dir: Unit<Vector3<f64>>,
    pub length: f64,
    /// Diameter (cylinder) or side (square), metres.
    pub size: f64,
    /// Roll of a square's section about `dir`, radians (0 for a cylinder).
    pub roll: f64,
    /// 1-based line of the pole in its world file.
    pub line: usize,
}

impl Pole {
    /// Eq. (2): the point at distance `t` from `p0` along the axis.
    pub fn point(&self, t: f64) -> Point3<f64> {
        self.p0 + self.dir.into_inner() * t
    }

    /// The far end, at t = length.
    pub fn end(&self) -> Point3<f64> {
        self.point(self.length)
    }

    /// The section frame Rz(α) Ry(β) Rx(roll) with α, β of eq. (3) for n = dir; for a square
    /// its y and z axes are the face normals.
    pub fn section_rotation(&self) -> Rotation3<f64> {
        grasp_rotation(&self.dir, self.roll)
    }

    /// The frame that places the pole as a solid: the section frame at the middle of the
    /// axis, so the solid spans x ∈ [−length/2, length/2] with its cross-section in y–z. The
    /// physics colliders and the recording's primitives are both placed by it.
    pub fn solid_frame(&self) -> Isometry3<f64> {
        let mid = self.point(self.length / 2.0);
        Isometry3::from_parts(
            Translation3::from(mid.coords),
            UnitQuaternion::from_rotation_matrix(&self.section_rotation()),
        )
    }

    /// Radius of the smallest cylinder about the axis that contains the pole.
    pub fn bounding_radius(&self) -> f64 {
        match self.shape {
            PoleShape::Cylinder => self.size / 2.0,
            PoleShape::Square => self.size * std::f64::consts::FRAC_1_SQRT_2,
        }
    }
}

/// A grasp on a pole: position t, grasp direction gamma, and the resulting frame.
#[derive(Debug, Clone)]
pub struct Foothold {
    pub id: String,
    /// Index into [`World::poles`].
    pub pole: usize,
    pub t: f64,
    /// Grasp direction about the pole, radians.
    pub gamma: f64,
    /// The frame's x runs along −dir instead of dir.
    pub flip: bool,
    /// The grasp frame in {W} (eq. 2–3): x along the pole, z from the pole into the robot.
    pub frame: Isometry3<f64>,
    pub line: usize,
}

/// One single-step planning problem (eq. 4); indices into [`World::footholds`].
#[derive(Debug, Clone)]
pub struct Step {
    pub id: String,
    pub base: usize,
    pub from: usize,
    pub to: usize,
    pub base_gripper: Gripper,
    pub line: usize,
}

/// One step of a climb; indices into [`World::footholds`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClimbStep {
    pub base: usize,
    pub from: usize,
    pub to: usize,
}

/// Several steps in a row; `base_gripper` is the first step's base gripper. The base after
/// that is the gripper that arrived where a step's base is the foothold just grasped, else
/// the same gripper ([`World::check_sequence`]).
#[derive(Debug, Clone)]
pub struct Climb {
    pub id: String,
    pub base_gripper: Gripper,
    pub steps: Vec<ClimbStep>,
    pub line: usize,
}

/// Where the robot model comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum RobotSource {
    /// "climbot5d" or "climbot6d", embedded in the binary.
    Builtin(String),
    /// A URDF file, resolved against the world file's folder.
    File(PathBuf),
}

/// The world's `[robot]` settings beyond the model: which URDF links are the grasp frames
/// of g1 and g2, and where the joints off the path between them are held.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotConfig {
    /// The grasp frames of g1 and g2 (default `g1_grasp`, `g2_grasp`).
    pub grasp_frames: [String; 2],
    /// Held joints and their positions as written: degrees for a revolute or continuous
    /// joint, metres for a prismatic one. Joints not named are held at their default.
    pub hold: Vec<(String, f64)>,
}

impl Default for RobotConfig {
    fn default() -> Self {
        RobotConfig {
            grasp_frames: [Gripper::G1, Gripper::G2].map(|g| g.grasp_link().to_string()),
            hold: Vec::new(),
        }
    }
}

/// A loaded, validated world.
#[derive(Debug, Clone)]
pub struct World {
    pub name: String,
    pub robot: RobotSource,
    /// The `[robot]` table's grasp frames and held joints (defaults for `robot = "…"`).
    pub robot_config: RobotConfig,
    pub poles: Vec<Pole>,
    pub footholds: Vec<Foothold>,
    pub steps: Vec<Step>,
    pub climbs: Vec<Climb>,
    /// The file as given (a path or a built-in name), for messages.
    pub path: String,
    /// The TOML source.
    pub text: String,
}

/// A problem in a world file: `{file}:{line}: {item}: {message}`.
///
/// `item` is e.g. `foothold "F3"`, or `world` for the whole file; `line` is 1-based, 0 when
/// the file could not be read.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
#[error("{file}:{line}: {item}: {message}")]
pub struct WorldError {
    pub file: String,
    pub line: usize,
    pub item: String,
    pub message: String,
}

impl World {
    /// Loads a built-in world by name (see [`builtin_names`]) or else the file at `spec`.
    pub fn load(spec: &str) -> Result<World, WorldError> {
        if let Some((_, text)) = BUILTINS.iter().find(|(name, _)| *name == spec) {
            return World::from_str(text, spec, Path::new("worlds"));
        }
        let text = std::fs::read_to_string(spec).map_err(|e| WorldError {
            file: spec.to_string(),
            line: 0,
            item: "world".to_string(),
            message: format!(
                "cannot read the world file: {e} (built-in worlds: {})",
                builtin_names().join(", ")
            ),
        })?;
        let base_dir = Path::new(spec).parent().unwrap_or(Path::new("."));
        World::from_str(&text, spec, base_dir)
    }

    /// Parses and validates world TOML; `path` names it in errors and relative robot paths
    /// are resolved against `base_dir`.
    pub fn from_str(text: &str, path: &str, base_dir: &Path) -> Result<World, WorldError> {
        parse::parse(text, path, base_dir)
    }

    pub fn pole_index(&self, id: &str) -> Option<usize> {
        self.poles.iter().position(|p| p.id == id)
    }

    pub fn foothold_index(&self, id: &str) -> Option<usize> {
        self.footholds.iter().position(|f| f.id == id)
    }

    pub fn step(&self, id: &str) -> Option<&Step> {
        self.steps.iter().find(|s| s.id == id)
    }

    pub fn climb(&self, id: &str) -> Option<&Climb> {
        self.climbs.iter().find(|c| c.id == id)
    }

    /// Checks a climb's chaining: each step holds on with one of the two grippers that held at
    /// the end of the step before it and swings the other. Either the gripper that just
    /// arrived becomes the base (step k+1's base is step k's `to`, its `from` step k's base),
    /// or the same gripper swings again (step k+1's base is step k's base, its `from` step
    /// k's `to`).
    pub fn check_sequence(&self, climb: &Climb) -> Result<(), WorldError> {
        let name = |i: usize| {
            self.footholds
                .get(i)
                .map_or_else(|| format!("#{i}"), |f| format!("{:?}", f.id))
        };
        for (k, pair) in climb.steps.windows(2).enumerate() {
            let (prev, next) = (pair[0], pair[1]);
            let message = if next.base == prev.to && next.from != prev.base {
                format!(
                    "from {} is not the previous base ({})",
                    name(next.from),
                    name(prev.base)
                )
            } else if next.base == prev.base && next.from != prev.to {
                format!(
                    "from {} is not the foothold just grasped ({})",
                    name(next.from),
                    name(prev.to)
                )
            } else if next.base != prev.to && next.base != prev.base {
                format!(
                    "base {} is neither the foothold just grasped ({}) nor the previous base ({})",
                    name(next.base),
                    name(prev.to),
                    name(prev.base)
                )
            } else {
                continue;
            };
            return Err(WorldError {
                file: self.path.clone(),
                line: climb.line,
                item: format!("climb {:?} step {}", climb.id, k + 2),
                message,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world_files() -> Vec<PathBuf> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("worlds");
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.sort();
        files
    }

    #[test]
    fn every_foothold_in_worlds_has_x_along_its_pole_and_sits_on_it() {
        let files = world_files();
        assert!(files.len() >= 4);
        for file in files {
            let world = World::load(file.to_str().unwrap()).unwrap();
            assert!(!world.footholds.is_empty());
            for f in &world.footholds {
                let pole = &world.poles[f.pole];
                let x = f.frame.rotation * Vector3::x();
                let sign = if f.flip { -1.0 } else { 1.0 };
                assert!(
                    (x - pole.dir.into_inner() * sign).norm() < 1e-12,
                    "{}",
                    f.id
                );
                let p = Point3::from(f.frame.translation.vector);
                let along = (p - pole.p0).dot(&pole.dir);
                let off_axis = ((p - pole.p0) - pole.dir.into_inner() * along).norm();
                assert!(off_axis < 1e-12 && (along - f.t).abs() < 1e-12, "{}", f.id);
                assert!((0.0..=pole.length).contains(&along), "{}", f.id);
            }
        }
    }

    #[test]
    fn builtin_worlds_load_with_their_robot_and_chained_climbs() {
        for name in builtin_names() {
            let world = World::load(name).unwrap();
            assert_eq!(world.name, *name);
            assert_eq!(world.path, *name);
            let file = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("worlds/{name}.toml"));
            assert_eq!(world.text, std::fs::read_to_string(file).unwrap());
            let robot = if name.ends_with("5d") {
                "climbot5d"
            } else {
                "climbot6d"
            };
            assert_eq!(world.robot, RobotSource::Builtin(robot.into()));
            assert!(!world.steps.is_empty());
            assert!(!world.climbs.is_empty());
            assert!(world.climbs[0].steps.len() >= 2);
            world.check_sequence(&world.climbs[0]).unwrap();
            let shapes = |s| world.poles.iter().filter(|p| p.shape == s).count();
            assert!(shapes(PoleShape::Cylinder) >= 1 && shapes(PoleShape::Square) >= 1);
        }
        assert!(builtin_names().contains(&DEFAULT_WORLD));
    }

    const CHAIN: &str = r#"
name = "chain"
robot = "climbot6d"
[[poles]]
id = "A"
shape = "square"
p0 = [1.0, 2.0, 3.0]
dir = [0.0, 3.0, 4.0]
length = 2.0
size = 0.1
roll_deg = 30.0
[[footholds]]
id = "F0"
pole = "A"
t = 0.0
gamma_deg = 90.0
[[footholds]]
id = "F1"
pole = "A"
t = 1.0
gamma_deg = 0.0
flip = true
[[footholds]]
id = "F2"
pole = "A"
t = 2.0
gamma_deg = 0.0
[[climbs]]
id = "C1"
base_gripper = "g2"
steps = [["F1", "F0", "F2"], ["F0", "F1", "F2"]]
"#;

    #[test]
    fn parsed_values_are_normalised_converted_and_located() {
        let world = World::from_str(CHAIN, "chain.toml", Path::new(".")).unwrap();
        let a = &world.poles[0];
        assert_eq!(
            (a.line, world.footholds[1].line, world.climbs[0].line),
            (4, 17, 28)
        );
        assert!((a.dir.into_inner() - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-15);
        assert!((a.roll - 30f64.to_radians()).abs() < 1e-15);
        assert!((a.end() - Point3::new(1.0, 3.2, 4.6)).norm() < 1e-12);
        assert_eq!(world.footholds[1].gamma, 0.0);
        assert!((world.footholds[0].gamma - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        assert_eq!(world.climbs[0].base_gripper, Gripper::G2);
        assert_eq!(world.foothold_index("F2"), Some(2));
        assert_eq!(world.pole_index("A"), Some(0));
        assert!(world.climb("C1").is_some() && world.step("C1").is_none());
    }

    #[test]
    fn check_sequence_names_the_first_unchained_step() {
        let world = World::from_str(CHAIN, "chain.toml", Path::new(".")).unwrap();
        let err = world.check_sequence(&world.climbs[0]).unwrap_err();
        assert_eq!(err.item, r#"climb "C1" step 2"#);
        assert_eq!(err.line, 28);
        assert!(err.message.contains(
            r#"base "F0" is neither the foothold just grasped ("F2") nor the previous base ("F1")"#
        ));
        let mut climb = world.climbs[0].clone();
        climb.steps[1] = ClimbStep {
            base: 2,
            from: 0,
            to: 1,
        };
        let err = world.check_sequence(&climb).unwrap_err();
        assert!(
            err.message
                .contains(r#"from "F0" is not the previous base ("F1")"#),
            "{err}"
        );
        climb.steps[1].from = 1;
        climb.steps[1].to = 0;
        world.check_sequence(&climb).unwrap();
        // The same gripper may swing again: base F1 kept, leaving F2 just grasped.
        climb.steps[1] = ClimbStep {
            base: 1,
            from: 2,
            to: 0,
        };
        world.check_sequence(&climb).unwrap();
        climb.steps[1].from = 0;
        climb.steps[1].to = 2;
        let err = world.check_sequence(&climb).unwrap_err();
        assert!(
            err.message
                .contains(r#"from "F0" is not the foothold just grasped ("F2")"#),
            "{err}"
        );
    }

    #[test]
    fn square_section_faces_follow_roll_and_bound_the_corners() {
        let world = World::from_str(CHAIN, "chain.toml", Path::new(".")).unwrap();
        let a = &world.poles[0];
        let r = a.section_rotation();
        assert!((r * Vector3::x() - a.dir.into_inner()).norm() < 1e-12);
        // A foothold with gamma = roll grasps face-on: its z is a face normal of the section.
        let face_on = grasp_rotation(&a.dir, a.roll) * Vector3::z();
        assert!((face_on - r * Vector3::z()).norm() < 1e-12);
        let corners = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
        let farthest = corners
            .iter()
            .map(|(y, z)| (r * Vector3::new(0.0, y * a.size / 2.0, z * a.size / 2.0)).norm())
            .fold(0.0, f64::max);
        assert!((a.bounding_radius() - farthest).abs() < 1e-12);
    }

    #[test]
    fn robot_path_is_resolved_against_the_world_folder() {
        let text = CHAIN.replace("climbot6d", "urdf/climbot5d.urdf");
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let world = World::from_str(&text, "chain.toml", root).unwrap();
        assert_eq!(
            world.robot,
            RobotSource::File(root.join("urdf/climbot5d.urdf"))
        );
        let err = World::from_str(&text, "chain.toml", &root.join("worlds")).unwrap_err();
        assert_eq!((err.line, err.item.as_str()), (3, "world"));
    }

    #[test]
    fn grippers_alternate_and_name_their_frames() {
        assert_eq!(Gripper::G1.other(), Gripper::G2);
        assert_eq!(Gripper::G2.other(), Gripper::G1);
        assert_eq!((Gripper::G1.name(), Gripper::G2.name()), ("g1", "g2"));
        assert_eq!(Gripper::G2.grasp_link(), "g2_grasp");
        assert_eq!(Gripper::G1.grasp_link(), "g1_grasp");
    }
}
