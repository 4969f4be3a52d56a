//! The planner's collision model for one climbing step: the paper's Algorithm 1 with its
//! comparison fixed, generalised to every link–pole pair and every non-adjacent link pair.
//!
//! Algorithm 1 in the paper reports a collision when the distance is *greater* than the sum
//! of radii and only checks l1–l4 for self-collision; what it means (and what this does) is:
//! collision iff `Seg2SegDist < r_link + r_pole + margin`, for every link capsule against
//! every filtered pole segment, and for every pair of rigid groups not joined by a joint.
//! The only excluded pair is the base gripper with the pole it holds.

use nalgebra::{Isometry3, Point3, Vector3};

use super::segment::segment_distance_squared;
use super::sphere_clip::clip_segment_to_sphere;
use super::structural::proven_self_clearance;
use crate::robot::capsule::Capsule;
use crate::robot::{JointScrew, MAX_DOF, Robot};
use crate::world::{Gripper, World};

/// Slack (m) added to every bound before it culls a pair: rounding in a bound or in an exact
/// distance is ~1e-15 m at metre scale, so a culled pair is never one whose exact clearance
/// would have lowered the result, and the culls change no result bit.
const CULL_SLACK: f64 = 1e-9;

/// How far (m) a link sphere's centre may move from where its pole distances were last
/// measured before they are measured again (`Checker::ref_clear`).
const REF_MOVE: f64 = 0.1;

/// Poles whose sphere clearance is below this at the reference centre are kept sorted
/// (`Checker::ref_order`): with the motion validator's cap (at most 5 cm) and `REF_MOVE`,
/// the others are never within reach of a check.
const REF_NEAR: f64 = 0.05 + REF_MOVE;

/// Whether a pair whose centres are `dist2` apart (squared) and whose bounding radii sum to
/// `radii` is certainly no closer than `best`: |c₁ − c₂| − radii ≥ best, compared squared.
#[inline]
fn culled(dist2: f64, radii: f64, best: f64) -> bool {
    let r = radii + best + CULL_SLACK;
    r <= 0.0 || dist2 >= r * r
}

/// A sphere around `caps`: the centre of their segment ends' box, the radius that contains
/// them (their radii included), and how far their segments alone reach from the centre.
fn bounding_sphere<'c>(caps: impl Iterator<Item = &'c Capsule> + Clone) -> (Point3<f64>, f64, f64) {
    let mut ends = caps.clone().flat_map(|c| [c.a.coords, c.b.coords]);
    let Some(first) = ends.next() else {
        return (Point3::origin(), 0.0, 0.0);
    };
    let (lo, hi) = ends.fold((first, first), |(lo, hi), p| (lo.inf(&p), hi.sup(&p)));
    let centre = Point3::from((lo + hi) / 2.0);
    let reach = |c: &Capsule| (c.a - centre).norm().max((c.b - centre).norm());
    let radius = caps
        .clone()
        .map(|c| reach(c) + c.radius)
        .fold(0.0, f64::max);
    let segment_radius = caps.map(reach).fold(0.0, f64::max);
    (centre, radius, segment_radius)
}

/// A pole segment prepared for the hot loop (origin, direction, 1/|b − a|², radius).
#[derive(Clone, Copy, Debug)]
struct PoleData {
    a: Point3<f64>,
    b: Point3<f64>,
    d: Vector3<f64>,
    inv_len2: f64,
    radius: f64,
}

impl PoleData {
    fn new(p: &PoleSegment) -> PoleData {
        let d = p.b - p.a;
        let len2 = d.norm_squared();
        PoleData {
            a: p.a,
            b: p.b,
            d,
            inv_len2: if len2 > 0.0 { 1.0 / len2 } else { 0.0 },
            radius: p.radius,
        }
    }

    /// Squared distance from `p` to the segment (a bound only: see `CULL_SLACK`).
    #[inline]
    fn distance_squared(&self, p: &Point3<f64>) -> f64 {
        let ap = p - self.a;
        let t = (ap.dot(&self.d) * self.inv_len2).clamp(0.0, 1.0);
        (ap - self.d * t).norm_squared()
    }
}

/// Default safety margin added to the sum of radii (m).
pub const DEFAULT_MARGIN: f64 = 0.005;

/// A pole as the planner sees it: the part inside the reach sphere, in the base frame.
#[derive(Clone, Copy, Debug)]
pub struct PoleSegment {
    pub a: Point3<f64>,
    pub b: Point3<f64>,
    /// Cylinder: D/2; square: circumscribed radius.
    pub radius: f64,
    /// Index into `world.poles`.
    pub pole: usize,
}

/// A robot capsule with the link and rigid group it belongs to.
#[derive(Clone, Copy, Debug)]
struct LinkCapsule {
    link: usize,
    group: usize,
    local: Capsule,
    /// Radius of its bounding sphere about the segment's midpoint: |b − a|/2 + radius.
    bound: f64,
}

/// A capsule placed in the base frame with its bounding sphere's centre.
#[derive(Clone, Copy, Debug, Default)]
struct PlacedCapsule {
    a: Point3<f64>,
    b: Point3<f64>,
    mid: Point3<f64>,
    radius: f64,
    bound: f64,
}

/// Per link with capsules: a sphere containing them (a cheap bound tested before exact
/// distances), the range of its capsules in `capsules`, and the pole it may not be tested
/// against (the held one, for the base gripper's links).
#[derive(Clone, Copy, Debug)]
struct LinkSphere {
    centre: Point3<f64>,
    radius: f64,
    /// How far its capsules' segments (without their radii) reach from `centre`.
    segment_radius: f64,
    start: usize,
    end: usize,
    link: usize,
    /// Index into `poles` of the held pole for the base gripper's links, else `usize::MAX`.
    skip_pole: usize,
}

/// What a check found first (for reports).
#[derive(Clone, Debug, PartialEq)]
pub enum Hit {
    Pole {
        link: usize,
        pole: usize,
        clearance: f64,
    },
    SelfContact {
        link_a: usize,
        link_b: usize,
        clearance: f64,
    },
}

/// Collision checker for one step: base gripper fixed on its foothold.
#[derive(Clone, Debug)]
pub struct Checker {
    pub base: Gripper,
    pub margin: f64,
    /// Base grasp frame in the world (the foothold's frame).
    pub base_frame: Isometry3<f64>,
    pub poles: Vec<PoleSegment>,
    capsules: Vec<LinkCapsule>,
    /// `poles` prepared for the hot loop, same order.
    pole_data: Vec<PoleData>,
    link_spheres: Vec<LinkSphere>,
    /// Capsule index pairs to check for self-collision (the exhaustive reference).
    self_pairs: Vec<(u16, u16)>,
    /// Pairs of `link_spheres` indices whose links are checked for self-collision.
    self_link_pairs: Vec<(u16, u16)>,
    /// World centres of `link_spheres` at the last placed configuration.
    centres: Vec<Point3<f64>>,
    /// Per link sphere: the centre at which `ref_clear` was measured.
    ref_centres: Vec<Point3<f64>>,
    /// Per link sphere and pole (row-major): the sphere's clearance to the pole with its centre
    /// at `ref_centres`. By the triangle inequality it bounds the clearance at a centre δ away
    /// from below by `ref_clear − δ`, which skips most sphere–pole distances of a check.
    ref_clear: Vec<f64>,
    /// Per link sphere: its poles with `ref_clear` below `REF_NEAR` in increasing
    /// `ref_clear`, so the pole loop of a check stops at the first whose bound clears the best
    /// clearance so far, then the others in any order (sorting them all would cost more than
    /// it saves: a random configuration moves the spheres far).
    ref_order: Vec<u16>,
    /// Per link sphere: how many poles the sorted head of `ref_order` holds.
    ref_near: Vec<u16>,
    /// Motion bounds, one row per link sphere (vs the poles) then per self link pair: row·|Δq|
    /// bounds how far that link moves (or the pair's links move relative to each other).
    rates: Vec<[f64; MAX_DOF]>,
    /// Clearance lower bounds in the same order as `rates` (`clearances`).
    clear: Vec<f64>,
    /// The base gripper's group and the pole it holds (the one exclusion).
    base_group: usize,
    held_pole: usize,
    n_links: usize,
    poses: Vec<Isometry3<f64>>,
    /// The configuration `poses` are at (its first `n_joints` values), if any.
    posed: Option<[f64; MAX_DOF]>,
    /// Per link sphere: the moving joints between the base and its link, nearest the base
    /// first (`motion_bound`).
    chains: Vec<Vec<usize>>,
    /// Per self link pair: its link sphere farther from the base and the joints between the
    /// two, nearest the base first (`None` where neither chain contains the other).
    pair_chains: Vec<Option<(usize, Vec<usize>)>>,
    /// `prepare_motion`'s configuration and direction: each joint's share of the velocity
    /// field, the direction, and the link sphere centres.
    motion_spin: [Vector3<f64>; MAX_DOF],
    motion_shift: [Vector3<f64>; MAX_DOF],
    motion_dq: [f64; MAX_DOF],
    motion_dof: usize,
    motion_centres: Vec<Point3<f64>>,
    /// The swinging gripper's capsules in its grasp frame (rigid), and a sphere around them
    /// (centre in that frame, radius): [`Self::swing_gripper_free`].
    swing_caps: Vec<Capsule>,
    swing_cap_spheres: Vec<(Point3<f64>, f64)>,
    swing_sphere: (Point3<f64>, f64),
    /// `capsules` in the base frame; a link's are placed only when a bound needs them.
    world_caps: Vec<PlacedCapsule>,
    /// Per link sphere: whether its `world_caps` are placed for the current configuration.
    placed: Vec<bool>,
}

/// Every capsule of the robot's links, in link order.
fn link_capsules(robot: &Robot) -> Vec<LinkCapsule> {
    let mut capsules = Vec::new();
    for (i, l) in robot.links.iter().enumerate() {
        for c in &l.capsules {
            capsules.push(LinkCapsule {
                link: i,
                group: l.group,
                local: *c,
                bound: (c.b - c.a).norm() / 2.0 + c.radius,
            });
        }
    }
    capsules
}

/// One bounding sphere per link with capsules, over its run of `capsules`.
fn link_spheres(capsules: &[LinkCapsule]) -> Vec<LinkSphere> {
    let mut link_spheres = Vec::new();
    let mut k = 0;
    while k < capsules.len() {
        let link = capsules[k].link;
        let end = k + capsules[k..].iter().take_while(|c| c.link == link).count();
        let (centre, radius, segment_radius) =
            bounding_sphere(capsules[k..end].iter().map(|c| &c.local));
        link_spheres.push(LinkSphere {
            centre,
            radius,
            segment_radius,
            start: k,
            end,
            link,
            skip_pole: usize::MAX,
        });
        k = end;
    }
    link_spheres
}

/// Every pair of capsules of non-adjacent groups (the exhaustive self-collision reference).
fn self_capsule_pairs(robot: &Robot, capsules: &[LinkCapsule]) -> Vec<(u16, u16)> {
    let mut self_pairs = Vec::new();
    for i in 0..capsules.len() {
        for j in i + 1..capsules.len() {
            if !robot.groups_adjacent(capsules[i].group, capsules[j].group) {
                self_pairs.push((i as u16, j as u16));
            }
        }
    }
    self_pairs
}

/// The pairs of link spheres whose links are checked for self-collision: non-adjacent, and
/// not proven clear of the margin in every configuration within the limits (`structural`:
/// such a pair is never in collision and, left out, no longer bounds the motion validator's
/// strides).
fn self_link_pairs(
    robot: &Robot,
    capsules: &[LinkCapsule],
    link_spheres: &[LinkSphere],
    margin: f64,
) -> Vec<(u16, u16)> {
    let mut self_link_pairs = Vec::new();
    for a in 0..link_spheres.len() {
        for b in a + 1..link_spheres.len() {
            let (ga, gb) = (
                capsules[link_spheres[a].start].group,
                capsules[link_spheres[b].start].group,
            );
            let (la, lb) = (link_spheres[a].link, link_spheres[b].link);
            if !robot.groups_adjacent(ga, gb)
                && proven_self_clearance(robot, la, lb) <= margin + CULL_SLACK
            {
                self_link_pairs.push((a as u16, b as u16));
            }
        }
    }
    self_link_pairs
}

/// Motion bounds (`Checker::rates`): a link moves through the joints between the base and
/// it; two links move relative to each other through the joints between them (the far
/// one's radii).
fn motion_rates(
    robot: &Robot,
    base: Gripper,
    link_spheres: &[LinkSphere],
    self_link_pairs: &[(u16, u16)],
) -> Vec<[f64; MAX_DOF]> {
    let per_link = robot.link_segment_rates(base);
    let mut rates: Vec<[f64; MAX_DOF]> = link_spheres.iter().map(|s| per_link[s.link]).collect();
    for &(a, b) in self_link_pairs {
        let (ra, rb) = (rates[a as usize], rates[b as usize]);
        // On a chain the far link's joint path contains the near one's.
        let path_len = |r: &[f64; MAX_DOF]| r.iter().filter(|v| **v > 0.0).count();
        let far_is_b = path_len(&rb) >= path_len(&ra);
        let (near, far) = if far_is_b { (ra, rb) } else { (rb, ra) };
        let mut row = [0.0; MAX_DOF];
        for j in 0..MAX_DOF {
            if near[j] == 0.0 {
                row[j] = far[j];
            }
        }
        rates.push(row);
    }
    rates
}

/// The swinging gripper's capsules in its grasp frame.
struct SwingGripper {
    caps: Vec<Capsule>,
    /// Their extent beyond the grasp origin.
    extent: f64,
    /// Their bounding sphere (centre, radius).
    sphere: (Point3<f64>, f64),
}

impl SwingGripper {
    fn new(robot: &Robot, base: Gripper, capsules: &[LinkCapsule]) -> SwingGripper {
        let swing = robot.grasp_link(base.other());
        let swing_group = robot.links[swing].group;
        let zero = vec![0.0; robot.dof()];
        let poses = robot.link_poses(base.other(), &zero);
        let caps: Vec<Capsule> = capsules
            .iter()
            .filter(|c| c.group == swing_group)
            .map(|c| c.local.transformed(&poses[c.link]))
            .collect();
        let extent = caps
            .iter()
            .map(|w| w.a.coords.norm().max(w.b.coords.norm()) + w.radius)
            .fold(0.0, f64::max);
        let (centre, radius, _) = bounding_sphere(caps.iter());
        SwingGripper {
            caps,
            extent,
            sphere: (centre, radius),
        }
    }
}

/// The workspace filter (eq. 8–12): the poles in the base frame, clipped to the sphere about
/// the shoulder of radius l234 plus the swing gripper's `extent`, the thickest pole's radius
/// and the margin.
fn filtered_poles(
    robot: &Robot,
    world: &World,
    base_frame: &Isometry3<f64>,
    extent: f64,
    margin: f64,
) -> Vec<PoleSegment> {
    let inv = base_frame.inverse();
    let centre = robot.reach_centre();
    let max_pole_radius = world
        .poles
        .iter()
        .map(|p| p.bounding_radius())
        .fold(0.0, f64::max);
    let filter_radius = robot.dims.l234() + extent + max_pole_radius + margin;
    let mut poles = Vec::new();
    for (k, pole) in world.poles.iter().enumerate() {
        let p0 = inv * pole.p0;
        let dir = inv.rotation * pole.dir;
        if let Some((t1, t2)) =
            clip_segment_to_sphere(&p0, &dir, pole.length, &centre, filter_radius)
        {
            poles.push(PoleSegment {
                a: p0 + dir.into_inner() * t1,
                b: p0 + dir.into_inner() * t2,
                radius: pole.bounding_radius(),
                pole: k,
            });
        }
    }
    poles
}

/// Per self link pair: its far link and the joints between the two, where one link's chain
/// from the base contains the other's (`None`: they are on different branches).
fn pair_chains(
    chains: &[Vec<usize>],
    self_link_pairs: &[(u16, u16)],
) -> Vec<Option<(usize, Vec<usize>)>> {
    self_link_pairs
        .iter()
        .map(|&(a, b)| {
            let (a, b) = (a as usize, b as usize);
            let (ca, cb) = (&chains[a], &chains[b]);
            if cb.starts_with(ca) {
                Some((b, cb[ca.len()..].to_vec()))
            } else if ca.starts_with(cb) {
                Some((a, ca[cb.len()..].to_vec()))
            } else {
                None
            }
        })
        .collect()
}

/// The sphere around a capsule's segment midpoint that contains it.
fn capsule_sphere(c: &Capsule) -> (Point3<f64>, f64) {
    (
        nalgebra::center(&c.a, &c.b),
        (c.b - c.a).norm() / 2.0 + c.radius,
    )
}

impl Checker {
    /// Builds the model for a step whose base gripper holds `world.footholds[base_foothold]`.
    /// The workspace filter (eq. 8–12, sphere at (0, 0, l1) of radius l234 plus the robot's
    /// extent beyond the grasp frame and the margin) is applied here, once per step.
    pub fn new(
        robot: &Robot,
        world: &World,
        base: Gripper,
        base_foothold: usize,
        margin: f64,
    ) -> Checker {
        let foothold = &world.footholds[base_foothold];
        let base_frame = foothold.frame;
        let capsules = link_capsules(robot);
        let mut link_spheres = link_spheres(&capsules);
        let self_pairs = self_capsule_pairs(robot, &capsules);
        let self_link_pairs = self_link_pairs(robot, &capsules, &link_spheres, margin);
        let rates = motion_rates(robot, base, &link_spheres, &self_link_pairs);
        let swing = SwingGripper::new(robot, base, &capsules);
        let poles = filtered_poles(robot, world, &base_frame, swing.extent, margin);
        let base_group = robot.links[robot.grasp_link(base)].group;
        let held = poles.iter().position(|p| p.pole == foothold.pole);
        for s in &mut link_spheres {
            if capsules[s.start].group == base_group {
                s.skip_pole = held.unwrap_or(usize::MAX);
            }
        }
        let (n, n_poles) = (capsules.len(), poles.len());
        let link_chains = robot.link_chains(base);
        let chains: Vec<Vec<usize>> = link_spheres
            .iter()
            .map(|s| link_chains[s.link].clone())
            .collect();
        let pair_chains = pair_chains(&chains, &self_link_pairs);
        Checker {
            swing_cap_spheres: swing.caps.iter().map(capsule_sphere).collect(),
            swing_caps: swing.caps,
            swing_sphere: swing.sphere,
            posed: None,
            pair_chains,
            chains,
            motion_spin: [Vector3::zeros(); MAX_DOF],
            motion_shift: [Vector3::zeros(); MAX_DOF],
            motion_dq: [0.0; MAX_DOF],
            motion_dof: 0,
            motion_centres: Vec::new(),
            base,
            margin,
            base_frame,
            pole_data: poles.iter().map(PoleData::new).collect(),
            poles,
            capsules,
            centres: vec![Point3::origin(); link_spheres.len()],
            ref_centres: vec![Point3::new(f64::NAN, f64::NAN, f64::NAN); link_spheres.len()],
            ref_clear: vec![0.0; link_spheres.len() * n_poles],
            ref_order: vec![0; link_spheres.len() * n_poles],
            ref_near: vec![0; link_spheres.len()],
            placed: vec![false; link_spheres.len()],
            clear: vec![0.0; rates.len()],
            rates,
            link_spheres,
            self_pairs,
            self_link_pairs,
            base_group,
            held_pole: foothold.pole,
            n_links: robot.links.len(),
            poses: vec![Isometry3::identity(); robot.links.len()],
            world_caps: vec![PlacedCapsule::default(); n],
        }
    }

    /// Link poses and link sphere centres for `q`; capsules are placed on demand
    /// (`place_link`, flagged in `placed`).
    fn place(&mut self, robot: &Robot, q: &[f64]) {
        debug_assert_eq!(self.poses.len(), self.n_links);
        robot.link_poses_into(self.base, q, &mut self.poses);
        let mut at = [0.0; MAX_DOF];
        at[..q.len()].copy_from_slice(q);
        self.posed = Some(at);
        for ((c, s), placed) in self
            .centres
            .iter_mut()
            .zip(&self.link_spheres)
            .zip(&mut self.placed)
        {
            *c = self.poses[s.link] * s.centre;
            *placed = false;
        }
    }

    /// Places link sphere `k`'s capsules in the base frame, once per configuration.
    #[inline]
    fn place_link(&mut self, k: usize) {
        if self.placed[k] {
            return;
        }
        self.placed[k] = true;
        let s = &self.link_spheres[k];
        let pose = &self.poses[s.link];
        // One quaternion-to-matrix conversion, then 9 multiply-adds a point (vs ~15 for a
        // quaternion rotation): links with many capsules place many points.
        let (m, t) = (pose.rotation.to_rotation_matrix(), pose.translation.vector);
        for (w, c) in self.world_caps[s.start..s.end]
            .iter_mut()
            .zip(&self.capsules[s.start..s.end])
        {
            let (a, b) = (m * c.local.a + t, m * c.local.b + t);
            *w = PlacedCapsule {
                a,
                b,
                mid: nalgebra::center(&a, &b),
                radius: c.local.radius,
                bound: c.bound,
            };
        }
    }

    /// Algorithm 1 (fixed): whether configuration `q` is in collision, with early exit.
    /// A link whose bounding sphere is clear of a pole segment skips its capsules' exact
    /// segment–segment distances for that pole.
    pub fn in_collision(&mut self, robot: &Robot, q: &[f64]) -> bool {
        // With the cap at the margin every pair whose bound clears the margin is skipped and
        // the first exact distance below it ends the check.
        let cap = self.margin;
        self.clearances(robot, q, cap).is_none()
    }

    /// Motion bounds of `clearances`' entries (see `rates`).
    pub fn rates(&self) -> &[[f64; MAX_DOF]] {
        &self.rates
    }

    /// Prepares [`Self::motion_bound`]: how far each of `clearances`' entries can move along
    /// the straight joint segment `q + σ·dq`, σ ∈ [0, s]: a path length of at most
    /// `s·v + s²·w/2` (and at most `s·rates()[k]·|dq|`, which this does not repeat).
    ///
    /// For a link (vs the poles), at `q` its rigid velocity field is `v(p) = v_c + ω × (p − c)`
    /// (c its sphere's centre), so its segments move at most `v = |v_c| + |ω|·ρ` (ρ their
    /// reach from c) at first. With the joint rates constant, a point's acceleration is
    /// `Σ_ij dq_i dq_j ∂²p/∂q_i∂q_j`, whose (i, j) term is bounded by the distance from the
    /// axis of whichever of i, j is farther from the base (an axis beyond joint i turns
    /// rigidly with it; `rates()` bounds those distances):
    /// `w = Σ_j |dq_j| R_j (|dq_j| + 2 Σ_{i before j} |dq_i|)`. The velocities cancel where
    /// joints turn against each other (a straight task-space line), which the static rate
    /// `Σ |dq_j| R_j` cannot see. A self pair: the same for its far link relative to the
    /// near one, through the joints between them.
    pub fn prepare_motion(&mut self, robot: &Robot, q: &[f64], dq: &[f64]) {
        if self.posed.is_none_or(|p| p[..q.len()] != *q) {
            self.place(robot, q);
        }
        let mut screws = [JointScrew::default(); MAX_DOF];
        robot.joint_screws_into(self.base, &self.poses, &mut screws);
        // Joint j's share of a rigid velocity field: ω_j = dq_j·axis_j, and v_j(p) = ω_j × p +
        // pivot_j × ω_j, so a set of joints moves p at (Σ ω_j) × p + Σ pivot_j × ω_j.
        for (j, &d) in dq.iter().enumerate() {
            self.motion_spin[j] = screws[j].axis * d;
            self.motion_shift[j] = screws[j].pivot.cross(&self.motion_spin[j]);
            self.motion_dq[j] = d;
        }
        self.motion_dof = q.len();
        self.motion_centres.clone_from(&self.centres);
    }

    /// Entry `k`'s `(v, w)` (see [`Self::prepare_motion`]) for the configuration and
    /// direction prepared last; checks since then do not disturb it.
    pub fn motion_bound(&self, k: usize) -> (f64, f64) {
        let dq = &self.motion_dq[..self.motion_dof];
        let n = self.link_spheres.len();
        // A link moves through its chain; a pair's far link relative to the near one through
        // the joints between them (its velocity less the near link's rigid velocity field at
        // the same point).
        let (far, joints) = if k < n {
            (k, &self.chains[k][..])
        } else {
            match &self.pair_chains[k - n] {
                Some((far, joints)) => (*far, &joints[..]),
                None => {
                    let row = &self.rates[k];
                    return ((0..dq.len()).map(|j| dq[j].abs() * row[j]).sum(), 0.0);
                }
            }
        };
        let (mut omega, mut offset) = (Vector3::zeros(), Vector3::zeros());
        let (mut before, mut accel) = (0.0, 0.0);
        for &j in joints {
            omega += self.motion_spin[j];
            offset += self.motion_shift[j];
            let a = dq[j].abs();
            accel += a * self.rates[far][j] * (a + 2.0 * before);
            before += a;
        }
        let vc = omega.cross(&self.motion_centres[far].coords) + offset;
        (
            vc.norm() + omega.norm() * self.link_spheres[far].segment_radius,
            accel,
        )
    }

    /// Lower bounds of the clearance of every link against the poles and of every self link
    /// pair, capped at `cap`, in the order of `rates()`; `None` when in collision. Bounds from
    /// the links' spheres stand in for exact distances when they already exceed the cap.
    pub fn clearances(&mut self, robot: &Robot, q: &[f64], cap: f64) -> Option<&[f64]> {
        self.place(robot, q);
        let n = self.link_spheres.len();
        for k in 0..n {
            self.clear[k] = self.link_pole_clearance(k, cap)?;
        }
        for i in 0..self.self_link_pairs.len() {
            self.clear[n + i] = self.self_pair_clearance(i, cap)?;
        }
        Some(&self.clear)
    }

    /// Re-measures link sphere `k`'s reference clearances to every pole (`ref_clear`, and
    /// `ref_order`'s sorted head of the near ones) at its current centre.
    fn refresh_reference(&mut self, k: usize) {
        let n_poles = self.pole_data.len();
        let (s, c) = (self.link_spheres[k], self.centres[k]);
        let row = &mut self.ref_clear[k * n_poles..(k + 1) * n_poles];
        for (g, p) in row.iter_mut().zip(&self.pole_data) {
            *g = p.distance_squared(&c).sqrt() - s.radius - p.radius;
        }
        let order = &mut self.ref_order[k * n_poles..(k + 1) * n_poles];
        let (mut near, mut far) = (0, n_poles);
        for (i, g) in row.iter().enumerate() {
            if *g < REF_NEAR {
                order[near] = i as u16;
                near += 1;
            } else {
                far -= 1;
                order[far] = i as u16;
            }
        }
        order[..near].sort_unstable_by(|a, b| row[*a as usize].total_cmp(&row[*b as usize]));
        self.ref_near[k] = near as u16;
        self.ref_centres[k] = c;
    }

    /// Link sphere `k`'s clearance to the poles, capped at `cap`; `None` below the margin.
    #[inline]
    fn link_pole_clearance(&mut self, k: usize, cap: f64) -> Option<f64> {
        let margin = self.margin;
        let n_poles = self.pole_data.len();
        let s = self.link_spheres[k];
        let c = self.centres[k];
        let many = s.end - s.start > 1;
        let mut moved = (c - self.ref_centres[k]).norm();
        if moved.is_nan() || moved > REF_MOVE {
            self.refresh_reference(k);
            moved = 0.0;
        }
        let mut best = cap;
        let near = self.ref_near[k] as usize;
        for o in 0..n_poles {
            if o == near && REF_NEAR - moved >= best + CULL_SLACK {
                break; // every pole after the sorted head is at least REF_NEAR away
            }
            let i = self.ref_order[k * n_poles + o] as usize;
            if self.ref_clear[k * n_poles + i] - moved >= best + CULL_SLACK {
                if o < near {
                    break; // and so do all the sorted poles after it, and the rest
                }
                continue;
            }
            let p = &self.pole_data[i];
            if i == s.skip_pole
                || (moved > 0.0 && culled(p.distance_squared(&c), s.radius + p.radius, best))
            {
                continue;
            }
            self.place_link(k);
            let p = &self.pole_data[i];
            for w in &self.world_caps[s.start..s.end] {
                if many && culled(p.distance_squared(&w.mid), w.bound + p.radius, best) {
                    continue;
                }
                let d =
                    segment_distance_squared(&w.a, &w.b, &p.a, &p.b).sqrt() - w.radius - p.radius;
                if d < best {
                    best = d;
                    if best < margin {
                        return None;
                    }
                }
            }
        }
        Some(best)
    }

    /// Self link pair `i`'s clearance, capped at `cap`; `None` below the margin.
    #[inline]
    fn self_pair_clearance(&mut self, i: usize, cap: f64) -> Option<f64> {
        let margin = self.margin;
        let (a, b) = self.self_link_pairs[i];
        let (a, b) = (a as usize, b as usize);
        let (sa, sb) = (self.link_spheres[a], self.link_spheres[b]);
        let (ca, cb) = (self.centres[a], self.centres[b]);
        let lb = (ca - cb).norm() - sa.radius - sb.radius;
        let mut best = cap;
        if lb >= cap {
            return Some(best);
        }
        self.place_link(a);
        self.place_link(b);
        let (many_a, many_b) = (sa.end - sa.start > 1, sb.end - sb.start > 1);
        for x in &self.world_caps[sa.start..sa.end] {
            if many_a && culled((x.mid - cb).norm_squared(), x.bound + sb.radius, best) {
                continue;
            }
            for y in &self.world_caps[sb.start..sb.end] {
                if many_b && culled((x.mid - y.mid).norm_squared(), x.bound + y.bound, best) {
                    continue;
                }
                let d =
                    segment_distance_squared(&x.a, &x.b, &y.a, &y.b).sqrt() - x.radius - y.radius;
                if d < best {
                    best = d;
                    if best < margin {
                        return None;
                    }
                }
            }
        }
        Some(best)
    }

    /// Whether the swinging gripper alone, with its grasp frame at `grasp` (base frame), is
    /// clear of every pole by the margin: the same pairs and distances as a full check of a
    /// configuration with that grasp pose, without its inverse kinematics, forward
    /// kinematics or the rest of the robot. `false` means any such configuration collides.
    pub fn swing_gripper_free(&self, grasp: &Isometry3<f64>) -> bool {
        let (centre, radius) = self.swing_sphere;
        let c = grasp * centre;
        for p in &self.pole_data {
            if culled(p.distance_squared(&c), radius + p.radius, self.margin) {
                continue;
            }
            for (cap, (mid, bound)) in self.swing_caps.iter().zip(&self.swing_cap_spheres) {
                if culled(
                    p.distance_squared(&(grasp * mid)),
                    bound + p.radius,
                    self.margin,
                ) {
                    continue;
                }
                let (a, b) = (grasp * cap.a, grasp * cap.b);
                let d = segment_distance_squared(&a, &b, &p.a, &p.b).sqrt() - cap.radius - p.radius;
                if d < self.margin {
                    return false;
                }
            }
        }
        true
    }

    /// Smallest clearance (distance minus radii, margin not subtracted) over every checked
    /// pair, and the pair that has it.
    pub fn clearance(&mut self, robot: &Robot, q: &[f64]) -> (f64, Option<Hit>) {
        let mut best = self.pole_clearance(robot, q);
        for &(i, j) in &self.self_pairs {
            let (a, b) = (&self.world_caps[i as usize], &self.world_caps[j as usize]);
            let d = segment_distance_squared(&a.a, &a.b, &b.a, &b.b).sqrt() - a.radius - b.radius;
            if d < best.0 {
                let (la, lb) = (
                    self.capsules[i as usize].link,
                    self.capsules[j as usize].link,
                );
                best = (
                    d,
                    Some(Hit::SelfContact {
                        link_a: la,
                        link_b: lb,
                        clearance: d,
                    }),
                );
            }
        }
        best
    }

    /// [`Self::clearance`] over the link–pole pairs only (the held pole excepted for the
    /// base gripper): how close the robot comes to the truss, without the structural self
    /// pairs that sit at a fixed small distance in any configuration.
    pub fn pole_clearance(&mut self, robot: &Robot, q: &[f64]) -> (f64, Option<Hit>) {
        self.place(robot, q);
        for k in 0..self.link_spheres.len() {
            self.place_link(k);
        }
        let mut best = (f64::INFINITY, None);
        for (c, lc) in self.world_caps.iter().zip(&self.capsules) {
            for p in &self.poles {
                if lc.group == self.base_group && p.pole == self.held_pole {
                    continue;
                }
                let d =
                    segment_distance_squared(&c.a, &c.b, &p.a, &p.b).sqrt() - c.radius - p.radius;
                if d < best.0 {
                    best = (
                        d,
                        Some(Hit::Pole {
                            link: lc.link,
                            pole: p.pole,
                            clearance: d,
                        }),
                    );
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A random configuration within the limits.
    fn random_q(r: &Robot, rng: &mut impl Rng) -> Vec<f64> {
        r.joints
            .iter()
            .map(|j| rng.gen_range(j.lower..j.upper))
            .collect()
    }

    /// A random configuration within the limits and a straight step from it of up to 0.3 rad
    /// a joint.
    fn random_segment(r: &Robot, rng: &mut impl Rng) -> (Vec<f64>, Vec<f64>) {
        let qa = random_q(r, rng);
        let dq = (0..r.dof()).map(|_| rng.gen_range(-0.3..0.3)).collect();
        (qa, dq)
    }

    /// Calls `f` for every step of both paper worlds with the world's name, its robot, the
    /// world, the step, a checker for it and a generator seeded with `seed` once per world.
    fn for_each_paper_step(
        seed: u64,
        mut f: impl FnMut(&str, &Robot, &World, &crate::world::Step, &mut Checker, &mut ChaCha8Rng),
    ) {
        for (world, robot) in [("paper-5d", "climbot5d"), ("paper-6d", "climbot6d")] {
            let w = World::load(world).unwrap();
            let r = Robot::builtin(robot).unwrap();
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            for s in &w.steps {
                let mut c = Checker::new(&r, &w, s.base_gripper, s.base, DEFAULT_MARGIN);
                f(world, &r, &w, s, &mut c, &mut rng);
            }
        }
    }

    /// `motion_bound` bounds the motion: along a straight joint segment from random
    /// configurations (in 100 steps), the path of every capsule segment end and midpoint of
    /// a link up to σ (of a self pair's far link, in the near link's frame) is at most
    /// `σ·v + σ²·w/2`, for every σ. On those segments the bound at σ = 1/4 is also well below
    /// the static rate's (the first-order term sees the joints' velocities cancel).
    #[test]
    fn motion_bounds_bound_every_capsule_path_on_random_straight_segments() {
        for (world, robot) in [("paper-5d", "climbot5d"), ("paper-6d", "climbot6d")] {
            let w = World::load(world).unwrap();
            let r = Robot::builtin(robot).unwrap();
            let dof = r.dof();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
            let mut ratios = Vec::new();
            for s in &w.steps {
                let mut c = Checker::new(&r, &w, s.base_gripper, s.base, DEFAULT_MARGIN);
                let n = c.link_spheres.len();
                let entries = motion_entries(&c);
                for _ in 0..100 {
                    let (qa, dq) = random_segment(&r, &mut rng);
                    c.prepare_motion(&r, &qa, &dq);
                    let (v, acc): (Vec<f64>, Vec<f64>) =
                        (0..entries.len()).map(|k| c.motion_bound(k)).unzip();
                    let steps = 100;
                    let points = |c: &mut Checker, i: usize| {
                        let q: Vec<f64> = (0..dof)
                            .map(|j| qa[j] + dq[j] * i as f64 / steps as f64)
                            .collect();
                        capsule_points(c, &r, &q)
                    };
                    let mut path = vec![vec![0.0; 3 * c.capsules.len()]; n + 1];
                    let mut before = points(&mut c, 0);
                    for i in 1..=steps {
                        let now = points(&mut c, i);
                        for (frame, lengths) in path.iter_mut().enumerate() {
                            for (l, (a, b)) in lengths
                                .iter_mut()
                                .zip(before[frame].iter().zip(&now[frame]))
                            {
                                *l += (b - a).norm();
                            }
                        }
                        before = now;
                        let sigma = i as f64 / steps as f64;
                        for (k, &(far, near)) in entries.iter().enumerate() {
                            let ls = c.link_spheres[far];
                            let frame = near.map_or(0, |x| x + 1);
                            let moved = path[frame][3 * ls.start..3 * ls.end]
                                .iter()
                                .fold(0.0, |m: f64, x| m.max(*x));
                            let bound = sigma * v[k] + 0.5 * sigma * sigma * acc[k];
                            assert!(
                                moved <= bound * (1.0 + 1e-9) + 1e-12,
                                "{world} {}: entry {k} moved {moved} > {bound} by σ = {sigma} (q {qa:?}, dq {dq:?})",
                                s.id
                            );
                            if i == steps / 4 {
                                let fixed: f64 =
                                    (0..dof).map(|j| dq[j].abs() * c.rates[k][j]).sum();
                                if fixed > 1e-9 {
                                    ratios.push(bound / (sigma * fixed));
                                }
                            }
                        }
                    }
                }
            }
            ratios.sort_by(f64::total_cmp);
            let median = ratios[ratios.len() / 2];
            eprintln!("{robot}: bound / static rate at σ = 1/4, median {median:.3}");
            assert!(median < 0.8, "{robot}: median ratio {median}");
        }
    }

    /// Entry k of the motion bounds: its moving link sphere and the link sphere its motion is
    /// seen from (`None`: the base frame).
    fn motion_entries(c: &Checker) -> Vec<(usize, Option<usize>)> {
        (0..c.link_spheres.len())
            .map(|k| (k, None))
            .chain(
                c.self_link_pairs
                    .iter()
                    .zip(&c.pair_chains)
                    .map(|(&(a, b), pc)| {
                        let far = pc.as_ref().unwrap().0;
                        let near = if far == a as usize { b } else { a };
                        (far, Some(near as usize))
                    }),
            )
            .collect()
    }

    /// Every capsule's segment ends and midpoint at `q`, in the base frame and in each link
    /// sphere's link frame.
    fn capsule_points(c: &mut Checker, r: &Robot, q: &[f64]) -> Vec<Vec<Point3<f64>>> {
        c.clearance(r, q); // places every capsule
        let base = Isometry3::identity();
        std::iter::once(&base)
            .chain(c.link_spheres.iter().map(|ls| &c.poses[ls.link]))
            .map(|frame| {
                let inv = frame.inverse();
                c.world_caps
                    .iter()
                    .flat_map(|w| [w.a, w.b, nalgebra::center(&w.a, &w.b)])
                    .map(|p| inv * p)
                    .collect()
            })
            .collect()
    }

    /// The motion rates bound the motion: between two configurations Δq apart (small, and
    /// along a straight joint segment in steps), no capsule segment end of a link moves more
    /// than `rates[k]·|Δq|`, and no end of a self pair's far link moves more than the pair's
    /// row relative to its near link's frame (a segment's farthest-moving point is an end).
    #[test]
    fn rates_bound_every_capsule_motion_on_random_straight_segments() {
        for (world, robot) in [("paper-5d", "climbot5d"), ("paper-6d", "climbot6d")] {
            let w = World::load(world).unwrap();
            let r = Robot::builtin(robot).unwrap();
            let dof = r.dof();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            for s in &w.steps {
                let mut c = Checker::new(&r, &w, s.base_gripper, s.base, DEFAULT_MARGIN);
                let ends =
                    |c: &mut Checker, q: &[f64]| -> (Vec<Isometry3<f64>>, Vec<[Point3<f64>; 2]>) {
                        c.clearance(&r, q); // places every capsule
                        let caps = c.world_caps.iter().map(|w| [w.a, w.b]).collect();
                        (c.poses.clone(), caps)
                    };
                let mut worst: f64 = 0.0;
                for _ in 0..300 {
                    let (qa, dq) = random_segment(&r, &mut rng);
                    // Along the segment in small steps: the bound is on the path, whose
                    // length is at least the end-to-end displacement.
                    let steps = 50;
                    let mut moved_link = vec![0.0; c.link_spheres.len()];
                    let mut moved_pair = vec![0.0; c.self_link_pairs.len()];
                    let at = |i: usize| -> Vec<f64> {
                        (0..dof)
                            .map(|j| qa[j] + dq[j] * i as f64 / steps as f64)
                            .collect()
                    };
                    let (mut poses0, mut caps0) = ends(&mut c, &at(0));
                    for i in 1..=steps {
                        let (poses1, caps1) = ends(&mut c, &at(i));
                        for (k, ls) in c.link_spheres.iter().enumerate() {
                            let m = (ls.start..ls.end)
                                .flat_map(|x| (0..2).map(move |e| (x, e)))
                                .map(|(x, e)| (caps1[x][e] - caps0[x][e]).norm())
                                .fold(0.0, f64::max);
                            moved_link[k] += m;
                        }
                        for (p, &(a, b)) in c.self_link_pairs.iter().enumerate() {
                            let (la, lb) = (c.link_spheres[a as usize], c.link_spheres[b as usize]);
                            // Relative to a's frame; the pair's row bounds the far link, so
                            // measure both ways and take the smaller (whichever is far).
                            let rel = |near: LinkSphere, far: LinkSphere| {
                                let (i0, i1) =
                                    (poses0[near.link].inverse(), poses1[near.link].inverse());
                                (far.start..far.end)
                                    .flat_map(|x| (0..2).map(move |e| (x, e)))
                                    .map(|(x, e)| ((i1 * caps1[x][e]) - (i0 * caps0[x][e])).norm())
                                    .fold(0.0, f64::max)
                            };
                            moved_pair[p] += rel(la, lb).min(rel(lb, la));
                        }
                        (poses0, caps0) = (poses1, caps1);
                    }
                    let n = c.link_spheres.len();
                    for (k, row) in c.rates.iter().enumerate() {
                        let bound: f64 = (0..dof).map(|j| dq[j].abs() * row[j]).sum();
                        let moved = if k < n {
                            moved_link[k]
                        } else {
                            moved_pair[k - n]
                        };
                        assert!(
                            moved <= bound * (1.0 + 1e-9) + 1e-12,
                            "{world} {}: entry {k} moved {moved} > bound {bound} (q {qa:?}, dq {dq:?})",
                            s.id
                        );
                        if bound > 1e-9 {
                            worst = worst.max(moved / bound);
                        }
                    }
                }
                eprintln!("{world} {}: largest motion / bound {worst:.3}", s.id);
            }
        }
    }

    /// Every entry of the culled `clearances` is bit for bit the capped minimum of the exact
    /// clearances of that row's capsule pairs, computed exhaustively, for several caps, on
    /// random configurations and on short random walks from them.
    #[test]
    fn culled_clearances_equal_exhaustive_row_minima_bit_for_bit() {
        for_each_paper_step(5, |world, r, _, s, c, rng| {
            let mut free = 0;
            let mut q: Vec<f64> = Vec::new();
            for k in 0..2000 {
                // Random configurations, each followed by a short random walk (small
                // moves exercise the bounds kept from earlier checks).
                q = if k % 4 == 0 {
                    random_q(r, rng)
                } else {
                    q.iter().map(|v| v + rng.gen_range(-0.02..0.02)).collect()
                };
                c.clearance(r, &q); // places every capsule
                let pair = |x: &PlacedCapsule, y: &Point3<f64>, z: &Point3<f64>, ry: f64| {
                    segment_distance_squared(&x.a, &x.b, y, z).sqrt() - x.radius - ry
                };
                let mut rows = Vec::new();
                for ls in &c.link_spheres {
                    let caps = &c.world_caps[ls.start..ls.end];
                    let skip = ls.skip_pole;
                    let row = (c.poles.iter().enumerate())
                        .filter(|(i, _)| *i != skip)
                        .flat_map(|(_, p)| caps.iter().map(|x| pair(x, &p.a, &p.b, p.radius)))
                        .fold(f64::INFINITY, f64::min);
                    rows.push(row);
                }
                for &(a, b) in &c.self_link_pairs {
                    let (sa, sb) = (c.link_spheres[a as usize], c.link_spheres[b as usize]);
                    let row = c.world_caps[sa.start..sa.end]
                        .iter()
                        .flat_map(|x| {
                            c.world_caps[sb.start..sb.end]
                                .iter()
                                .map(|y| pair(x, &y.a, &y.b, y.radius))
                        })
                        .fold(f64::INFINITY, f64::min);
                    rows.push(row);
                }
                let colliding = rows.iter().any(|v| *v < DEFAULT_MARGIN);
                free += usize::from(!colliding);
                for cap in [DEFAULT_MARGIN, 0.02, 0.05, 0.25, f64::INFINITY] {
                    let expected: Vec<f64> = rows.iter().map(|v| v.min(cap)).collect();
                    match c.clearances(r, &q, cap) {
                        None => assert!(colliding, "{world} {}: q = {q:?}", s.id),
                        Some(got) => {
                            assert!(!colliding, "{world} {}: q = {q:?}", s.id);
                            assert_eq!(got, &expected[..], "{world} {} cap {cap}", s.id);
                        }
                    }
                }
            }
            assert!(free > 0, "{world} {}: no free configuration", s.id);
        });
    }

    /// The swinging gripper's check at a configuration's grasp pose is exactly its capsules'
    /// pole clearance against the margin, computed exhaustively; where it fails, the whole
    /// configuration is in collision.
    #[test]
    fn swing_gripper_check_agrees_with_its_exhaustive_pole_clearance() {
        for_each_paper_step(5, |world, r, _, s, c, rng| {
            let swing_group = r.links[r.grasp_link(s.base_gripper.other())].group;
            let (mut hits, n) = (0, 3000);
            for _ in 0..n {
                let q = random_q(r, rng);
                let poses = r.link_poses(s.base_gripper, &q);
                let mut exhaustive = f64::INFINITY;
                for lc in c.capsules.iter().filter(|lc| lc.group == swing_group) {
                    let x = lc.local.transformed(&poses[lc.link]);
                    for p in &c.poles {
                        let d = segment_distance_squared(&x.a, &x.b, &p.a, &p.b).sqrt()
                            - x.radius
                            - p.radius;
                        exhaustive = exhaustive.min(d);
                    }
                }
                let free = c.swing_gripper_free(&r.swing_pose(s.base_gripper, &q));
                assert_eq!(
                    free,
                    exhaustive >= DEFAULT_MARGIN,
                    "{world} {}: {q:?}",
                    s.id
                );
                if !free {
                    hits += 1;
                    assert!(c.in_collision(r, &q), "{world} {}: {q:?}", s.id);
                }
            }
            assert!(hits > 0 && hits < n, "{world} {}: {hits}/{n}", s.id);
        });
    }

    /// The early-exit, sphere-culled check agrees with the exhaustive clearance over all pairs.
    #[test]
    fn culled_check_agrees_with_exhaustive_clearance_on_random_configurations() {
        for_each_paper_step(3, |world, r, _, s, c, rng| {
            let (mut hits, n) = (0, 3000);
            for _ in 0..n {
                let q = random_q(r, rng);
                let fast = c.in_collision(r, &q);
                let (clear, _) = c.clearance(r, &q);
                assert_eq!(
                    fast,
                    clear < DEFAULT_MARGIN,
                    "{world} {}: q = {q:?}, clearance {clear}",
                    s.id
                );
                hits += usize::from(fast);
            }
            assert!(
                hits > 0 && hits < n,
                "{world} {}: {hits}/{n} in collision",
                s.id
            );
        });
    }
}
