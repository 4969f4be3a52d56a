//! The pre-process retreat P → P′ and post-process approach Q′ → Q of a step (eq. 5–7):
//! straight task-space segments along the gripper's z axis (and Δx along the pole), shortened
//! or turned toward the pole's axis where the requested one is blocked, planned per IK branch
//! of each foothold when a branch pair first needs them.

use nalgebra::{Isometry3, Rotation3, Translation3, Vector3};

use super::motion::Motion;
use super::space::{Space, State, Target};
use super::step::{PlanOptions, StepRequest};
use crate::collision::Checker;
use crate::robot::{MAX_DOF, Robot};
use crate::world::World;

/// The offset pose (eq. 5–6) of `at` by `fraction` of `offset`, its direction turned by
/// `tilt_deg` about the gripper's y axis (from z toward x, along the pole).
fn offset_target(
    at: &State,
    offset: &Isometry3<f64>,
    fraction: f64,
    tilt_deg: f64,
) -> Isometry3<f64> {
    let tilt = Rotation3::from_axis_angle(&Vector3::y_axis(), tilt_deg.to_radians());
    let d = tilt * offset.translation.vector * fraction;
    Isometry3::from_parts(Translation3::from(at.p), at.rot) * Translation3::from(d)
}

/// The straight pre/post-process segment from the foothold state to its offset pose
/// (eq. 5–7), validated like any edge: the longest of `OFFSET_FRACTIONS` that is free, in
/// the first direction of `OFFSET_TILTS_DEG` that is free at that length.
pub fn offset_segment(
    motion: &mut Motion<'_>,
    at: &State,
    offset: &Isometry3<f64>,
) -> Option<Offset> {
    let target = |f: f64, tilt_deg: f64| {
        let frame = offset_target(at, offset, f, tilt_deg);
        Target::Pose {
            p: frame.translation.vector,
            n: nalgebra::Unit::new_unchecked(frame.rotation * Vector3::x()),
            rot: Some(frame.rotation),
        }
    };
    // At length 0 there is no direction to turn.
    let mut tries = OFFSET_FRACTIONS.iter().flat_map(|&f| {
        let tilts: &[f64] = if f == 0.0 { &[0.0] } else { &OFFSET_TILTS_DEG };
        tilts.iter().map(move |&t| (f, t))
    });
    let mut cut = None;
    tries.find_map(|(f, tilt_deg)| {
        if f == 0.0 {
            // No offset: IK would only add rounding.
            return Some(Offset {
                state: *at,
                waypoints: vec![at.q],
                length_m: 0.0,
                tilt_deg,
                cut,
            });
        }
        let t = target(f, tilt_deg);
        let mut waypoints = vec![at.q];
        let Some(state) = motion.edge(at, &t, &mut waypoints) else {
            if cut.is_none() {
                cut = Some(if motion.realizer.realize(&t, at).is_none() {
                    let (joint, margin_rad) = motion.robot.nearest_limit(&at.q[..motion.space.dof]);
                    OffsetCut::OutOfReach { joint, margin_rad }
                } else {
                    OffsetCut::Blocked
                });
            }
            return None;
        };
        Some(Offset {
            state,
            waypoints,
            length_m: offset.translation.vector.norm() * f,
            tilt_deg,
            cut,
        })
    })
}

/// The state of IK solution `q` at a foothold whose grasp frame (in the base frame) is
/// `frame`: the frame itself rather than the FK of `q`, which differs in the last bits.
pub fn foothold_state(motion: &Motion<'_>, frame: &Isometry3<f64>, q: &[f64]) -> State {
    State {
        rot: frame.rotation,
        p: frame.translation.vector,
        ..motion.realizer.state_from_q(q)
    }
}

/// The retreat or approach `plan_step` would take at a foothold, as `check` reports it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OffsetUsed {
    /// Its length (m).
    pub length_m: f64,
    /// Its direction's turn from the requested one toward the pole's axis (degrees).
    pub tilt_deg: f64,
    /// Why the requested straight one was not used (`None`: it was).
    pub cut: Option<OffsetCut>,
}

/// The longest retreat (`end` 0, at `req.from`) or approach (`end` 1, at `req.to`) over the
/// collision-free IK branches of that foothold, each planned as `plan_step` plans it;
/// `None` where no branch is free.
pub fn longest_offset(
    robot: &Robot,
    world: &World,
    req: &StepRequest,
    opts: &PlanOptions,
    end: usize,
) -> Option<OffsetUsed> {
    let checker = Checker::new(robot, world, req.base, req.base_foothold, opts.margin);
    let mut motion = Motion::new(robot, checker, Space::new(robot, opts.space), opts.motion);
    let offset = Isometry3::translation(opts.retreat_dx, 0.0, opts.retreat_dz);
    let fh = if end == 0 { req.from } else { req.to };
    let frame = world.footholds[req.base_foothold].frame.inverse() * world.footholds[fh].frame;
    robot
        .ik_all(req.base, &frame)
        .iter()
        .filter_map(|q| {
            if !motion.validity.free(q) {
                return None;
            }
            let at = foothold_state(&motion, &frame, q);
            offset_segment(&mut motion, &at, &offset)
        })
        .max_by(Offset::cmp_usefulness)
        .map(|o| OffsetUsed {
            length_m: o.length_m,
            tilt_deg: o.tilt_deg,
            cut: o.cut,
        })
}

/// A retreat or approach (eq. 5–7): the offset state, the waypoints from the foothold to it.
#[derive(Clone)]
pub struct Offset {
    pub state: State,
    pub waypoints: Vec<[f64; MAX_DOF]>,
    /// Its length (m).
    pub length_m: f64,
    /// Its direction's turn from the requested one toward the pole's axis (degrees).
    pub tilt_deg: f64,
    /// Why the requested straight one was not used (`None`: it was).
    pub cut: Option<OffsetCut>,
}

impl Offset {
    /// Longer first, then the requested straight one before a turned one of that length.
    pub fn cmp_usefulness(a: &Offset, b: &Offset) -> std::cmp::Ordering {
        a.length_m
            .total_cmp(&b.length_m)
            .then(a.cut.is_none().cmp(&b.cut.is_none()))
    }
}

/// Why the requested straight retreat or approach of an IK branch was not used.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OffsetCut {
    /// Its end pose has no IK solution within the joint limits. `joint` is the one nearest
    /// its limit at the foothold, `margin_rad` how far it is from it there: a foothold held
    /// at a joint's limit cannot be left along the gripper axis.
    OutOfReach { joint: usize, margin_rad: f64 },
    /// It collides, or its IK chain breaks, on the way.
    Blocked,
}

/// A joint within this of its limit at the foothold is named as the likely reason an offset
/// is out of reach (degrees).
const LIMIT_NOTE_DEG: f64 = 5.0;

impl OffsetCut {
    /// `"out of reach: joint t2 is 0.2° from its limit at the foothold"`, `"out of reach"`
    /// or `"blocked"`.
    pub fn describe(&self, robot: &Robot) -> String {
        match *self {
            OffsetCut::OutOfReach { joint, margin_rad } => {
                let deg = margin_rad.to_degrees();
                if deg < LIMIT_NOTE_DEG {
                    format!(
                        "out of reach: joint {} is {deg:.1}° from its limit at the foothold",
                        robot.joints[joint].name
                    )
                } else {
                    "out of reach".into()
                }
            }
            OffsetCut::Blocked => "blocked".into(),
        }
    }
}

/// Fractions of the requested retreat/approach tried in turn. Where the full straight offset
/// is blocked (a folded arm, the workspace's edge, or a pole within Δz of the gripper), a
/// shorter one still guides the gripper off its pole, and at 0 the Bi-RRT starts at the
/// foothold itself (no pre-process). Everything after the offset is checked like any
/// motion, the swing gripper against its own pole included, so a shorter offset is no less
/// safe; it only gives the search less of a head start (the paper's reason for eq. 5–7).
const OFFSET_FRACTIONS: [f64; 4] = [1.0, 0.5, 0.25, 0.0];

/// Directions tried at each length of `OFFSET_FRACTIONS`: the requested one, then turned
/// toward either end of the pole (about the gripper's y axis). A gripper leaves its pole
/// along any direction in its x–z half-plane: z comes out of the jaw, x slides along the
/// pole, and only y runs the fingers into it. A tree rooted at the foothold itself rarely
/// grows (its random extensions run the jaw into the pole), and a turned offset often leaves
/// where the straight one is blocked.
const OFFSET_TILTS_DEG: [f64; 5] = [0.0, 30.0, -30.0, 60.0, -60.0];

/// Every IK branch at the two footholds (end 0: initial, end 1: target), whether it is
/// collision-free, and its retreat (end 0) or approach (end 1), each checked or planned when
/// a branch pair first needs it (`None`: not yet).
pub struct Offsets {
    pub ends: [Vec<State>; 2],
    free: [Vec<Option<bool>>; 2],
    segments: [Vec<Option<Option<Offset>>>; 2],
    offset: Isometry3<f64>,
}

impl Offsets {
    /// No branches yet; `offset` is the requested retreat and approach (eq. 5).
    pub fn new(offset: Isometry3<f64>) -> Offsets {
        Offsets {
            ends: [Vec::new(), Vec::new()],
            free: [Vec::new(), Vec::new()],
            segments: [Vec::new(), Vec::new()],
            offset,
        }
    }

    /// Sets the IK branches of end `k`, none checked or planned yet.
    pub fn set_end(&mut self, k: usize, states: Vec<State>) {
        self.free[k] = vec![None; states.len()];
        self.segments[k] = vec![None; states.len()];
        self.ends[k] = states;
    }

    /// The requested retreat and approach's length (m).
    pub fn offset_length_m(&self) -> f64 {
        self.offset.translation.vector.norm()
    }

    /// The offsets of end `k` planned so far (free ones only).
    pub fn planned_at(&self, k: usize) -> impl Iterator<Item = &Offset> {
        self.segments[k].iter().flatten().flatten()
    }

    /// Whether branch `i` of end `k` is collision-free (checked once).
    pub fn is_free(&mut self, motion: &mut Motion<'_>, k: usize, i: usize) -> bool {
        let q = self.ends[k][i].q;
        *self.free[k][i].get_or_insert_with(|| motion.validity.free(&q[..motion.space.dof]))
    }

    /// Branch `i` of end `k`: its offset state and waypoints, or `None` if it collides or its
    /// offset is blocked.
    pub fn get(&mut self, motion: &mut Motion<'_>, k: usize, i: usize) -> Option<&Offset> {
        if !self.is_free(motion, k, i) {
            return None;
        }
        let (offset, end) = (&self.offset, &self.ends[k][i]);
        self.segments[k][i]
            .get_or_insert_with(|| offset_segment(motion, end, offset))
            .as_ref()
    }

    /// The offset of a branch already planned free by [`Self::get`].
    pub fn planned(&self, k: usize, i: usize) -> &Offset {
        match &self.segments[k][i] {
            Some(Some(o)) => o,
            _ => unreachable!("a branch pair is planned only after both of its offsets"),
        }
    }
}
