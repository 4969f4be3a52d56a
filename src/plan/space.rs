//! State spaces (OMPL-style: a space samples, measures and interpolates).
//!
//! - Climbot-5D task space: position + pole direction n, 6 numbers (the paper's state). The
//!   orientation follows from eq. 13: the approach axis a lies in the robot plane (normal m)
//!   and is perpendicular to n, so a = ±(m × n)/|m × n|; the sign is carried by continuity
//!   from the neighbouring state (a tree node or the previous edge sample). Degenerate case:
//!   when n ∥ m (the pole perpendicular to the robot plane) every in-plane a works, and the
//!   neighbour's a projected into the plane is kept.
//! - Climbot-6D task space: position + unit quaternion, 7 numbers.
//! - Joint space (the OMPL/MoveIt standard), selectable with `--space joint`.

use nalgebra::{Matrix3, Point3, Rotation3, Unit, UnitQuaternion, Vector3};
use rand::Rng;

use super::metric::{self, LERP_DOT_THRESHOLD, Metric};
use super::sampling::{HealpixSampler, sample_position, sample_rotation};
use crate::robot::{MAX_DOF, Robot, RobotKind};

/// Which space the planner grows its trees in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum SpaceKind {
    Task,
    Joint,
}

/// A planning state: the swinging grasp frame (in the base frame) and the joints that
/// realise it. In joint space the pose is FK of `q`; in task space `q` is the IK solution
/// chosen by continuity.
#[derive(Clone, Copy, Debug)]
pub struct State {
    pub p: Vector3<f64>,
    /// Full orientation of the swinging grasp frame.
    pub rot: UnitQuaternion<f64>,
    /// 5D state direction (the x axis of `rot`).
    pub n: Unit<Vector3<f64>>,
    pub q: [f64; MAX_DOF],
}

/// A sample to grow toward (no joints yet in task space).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    Pose {
        p: Vector3<f64>,
        n: Unit<Vector3<f64>>,
        rot: Option<UnitQuaternion<f64>>,
    },
    Joints([f64; MAX_DOF]),
}

/// The space of one planning query.
#[derive(Clone, Debug)]
pub struct Space {
    pub kind: SpaceKind,
    pub robot_kind: RobotKind,
    pub metric: Metric,
    pub dof: usize,
    r_min: f64,
    r_max: f64,
    l1: f64,
    healpix: HealpixSampler,
    lower: [f64; MAX_DOF],
    upper: [f64; MAX_DOF],
}

/// HEALPix depth of the direction sampler: 12·4^4 = 3072 pixels of ~3.7°.
const HEALPIX_DEPTH: u8 = 4;

impl Space {
    pub fn new(robot: &Robot, kind: SpaceKind) -> Space {
        let d = robot.dims;
        // Inner inaccessible sphere (eq. 15): the wrist cannot come closer to t1 than the
        // elbow limit allows (law of cosines), the gripper adds at most l4.
        let t_lim = robot
            .joints
            .get(2)
            .map(|j| j.upper.min(-j.lower))
            .unwrap_or(std::f64::consts::PI);
        let wrist_min = (d.l2 * d.l2 + d.l3 * d.l3 + 2.0 * d.l2 * d.l3 * t_lim.cos())
            .max(0.0)
            .sqrt();
        let mut lower = [0.0; MAX_DOF];
        let mut upper = [0.0; MAX_DOF];
        for (i, j) in robot.joints.iter().enumerate() {
            lower[i] = j.lower;
            upper[i] = j.upper;
        }
        Space {
            kind,
            robot_kind: robot.kind,
            metric: Metric { l234: d.l234() },
            dof: robot.dof(),
            r_min: (wrist_min - d.l4).max(0.0),
            r_max: d.l234(),
            l1: d.l1,
            healpix: HealpixSampler::new(HEALPIX_DEPTH).expect("valid HEALPix depth"),
            lower,
            upper,
        }
    }

    /// A uniform sample (eq. 14–16 for positions; HEALPix directions or uniform SO(3)).
    pub fn sample<R: Rng>(&self, rng: &mut R) -> Target {
        match self.kind {
            SpaceKind::Joint => {
                let mut q = [0.0; MAX_DOF];
                for (i, v) in q.iter_mut().enumerate().take(self.dof) {
                    *v = rng.gen_range(self.lower[i]..=self.upper[i]);
                }
                Target::Joints(q)
            }
            SpaceKind::Task => {
                let p = sample_position(rng, self.r_min, self.r_max, self.l1)
                    .unwrap_or_else(|| Vector3::new(0.0, 0.0, self.l1 + self.r_max));
                match self.robot_kind {
                    RobotKind::Climbot5D => Target::Pose {
                        p,
                        n: self.healpix.sample(rng),
                        rot: None,
                    },
                    RobotKind::Climbot6D => {
                        let rot = sample_rotation(rng);
                        Target::Pose {
                            p,
                            n: Unit::new_unchecked(rot * Vector3::x()),
                            rot: Some(rot),
                        }
                    }
                }
            }
        }
    }

    /// The target that is exactly this state.
    pub fn target_of(&self, s: &State) -> Target {
        match self.kind {
            SpaceKind::Joint => Target::Joints(s.q),
            SpaceKind::Task => Target::Pose {
                p: s.p,
                n: s.n,
                rot: Some(s.rot),
            },
        }
    }

    /// Normalised distance in [0, 1] (eq. 17–18; joint space: RMS of range-normalised
    /// differences).
    pub fn distance(&self, a: &State, b: &Target) -> f64 {
        match (self.kind, b) {
            (SpaceKind::Joint, Target::Joints(q)) => self.joint_distance(&a.q, q),
            (_, Target::Pose { p, n, rot }) => {
                let dp = (a.p - p).norm();
                let ang = match (self.robot_kind, rot) {
                    (RobotKind::Climbot6D, Some(r)) => metric::rotation_angle(&a.rot, r),
                    _ => metric::direction_angle(&a.n, n),
                };
                self.metric.distance(dp, ang)
            }
            (_, Target::Joints(q)) => self.joint_distance(&a.q, q),
        }
    }

    fn joint_distance(&self, a: &[f64; MAX_DOF], b: &[f64; MAX_DOF]) -> f64 {
        let mut s = 0.0;
        for i in 0..self.dof {
            let d = (a[i] - b[i]) / (self.upper[i] - self.lower[i]);
            s += d * d;
        }
        (s / self.dof as f64).sqrt()
    }

    /// Interpolated target between a state and a target at s ∈ [0, 1] (lerp for position,
    /// nlerp/slerp for orientation; linear for joints). Exact at both ends.
    pub fn interpolate(&self, a: &State, b: &Target, s: f64) -> Target {
        match b {
            Target::Joints(q) => {
                let mut out = a.q;
                for i in 0..self.dof {
                    out[i] = if s >= 1.0 {
                        q[i]
                    } else {
                        a.q[i] + (q[i] - a.q[i]) * s
                    };
                }
                Target::Joints(out)
            }
            Target::Pose { p, n, rot } => {
                let pp = if s >= 1.0 {
                    *p
                } else {
                    metric::lerp_position(&a.p, p, s)
                };
                match (self.robot_kind, rot) {
                    (RobotKind::Climbot6D, Some(r)) => {
                        let ri = if s >= 1.0 {
                            *r
                        } else {
                            metric::interpolate_rotation(&a.rot, r, s, LERP_DOT_THRESHOLD)
                        };
                        Target::Pose {
                            p: pp,
                            n: Unit::new_unchecked(ri * Vector3::x()),
                            rot: Some(ri),
                        }
                    }
                    _ => {
                        let ni = if s >= 1.0 {
                            *n
                        } else {
                            metric::interpolate_direction(&a.n, n, s, LERP_DOT_THRESHOLD)
                        };
                        // A 5D target keeps its full frame only at the very end (s = 1).
                        Target::Pose {
                            p: pp,
                            n: ni,
                            rot: if s >= 1.0 { *rot } else { None },
                        }
                    }
                }
            }
        }
    }
}

/// Eq. 13: the 5D grasp orientation for position `p` and pole direction `n` (base frame),
/// with the approach axis sign (and, when degenerate, the whole approach axis) taken from
/// `a_hint`. Returns `[n, a × n, a]`.
pub fn frame_5d(
    p: &Vector3<f64>,
    n: &Unit<Vector3<f64>>,
    a_hint: &Vector3<f64>,
    shoulder: &Point3<f64>,
) -> UnitQuaternion<f64> {
    let radial = Vector3::new(p.x, p.y, 0.0);
    // Robot-plane normal m = [−sin β, cos β, 0] with tan β = p_y / p_x.
    let m = if radial.norm() > 1e-9 {
        Vector3::z().cross(&radial).normalize()
    } else {
        // On the base axis the plane is free: keep the one containing the hint.
        let h = Vector3::new(a_hint.x, a_hint.y, 0.0);
        if h.norm() > 1e-9 {
            Vector3::z().cross(&h).normalize()
        } else {
            Vector3::y()
        }
    };
    let c = m.cross(n);
    let a = if c.norm() > 1e-6 {
        let a = c.normalize();
        if a.dot(a_hint) >= 0.0 { a } else { -a }
    } else {
        // n ∥ m: the pole is perpendicular to the robot plane; any in-plane a is valid.
        let h = a_hint - m * m.dot(a_hint);
        if h.norm() > 1e-9 {
            h.normalize()
        } else {
            let s = shoulder.coords - p;
            let s = s - m * m.dot(&s);
            if s.norm() > 1e-9 {
                s.normalize()
            } else {
                Vector3::z().cross(&m).normalize()
            }
        }
    };
    // Make x exactly ⊥ a (n is ⊥ a up to rounding, or exactly in the degenerate branch).
    let x = (n.into_inner() - a * a.dot(n)).normalize();
    let y = a.cross(&x);
    let r = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, a]));
    UnitQuaternion::from_rotation_matrix(&r)
}
