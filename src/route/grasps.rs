//! The grasps a route may use, made as the search asks for them: the stations along every
//! pole (`collision::grips::stations`), at each the grasp directions a gripper can hold
//! there, kept where the open gripper clears every other pole by the margin (the `grips`
//! rule). Climbot-6D holds a square pole face-on and a cylinder every `gamma_step_deg`;
//! Climbot-5D only at the two γ that put the new grasp's approach axis in the plane of its
//! links (eq. 13, [`planar_grasp_gammas`]), which depends on the base: its grasps are made
//! per base. Every grasp is interned once and named by its index.

use std::collections::HashMap;

use nalgebra::{Isometry3, Point3};

use crate::collision::grid::Grid;
use crate::collision::grips::{GripOptions, GripperModel, pole_gammas, stations};
use crate::robot::{Robot, planar_grasp_gammas};
use crate::world::{Foothold, Gripper, PoleShape, World, grasp_frame};

/// One grasp pose on a pole: a foothold of the world, or one the route may add.
#[derive(Clone, Debug)]
pub struct Grasp {
    pub pole: usize,
    pub t: f64,
    /// Degrees in [0, 360), as a foothold's `gamma_deg`.
    pub gamma_deg: f64,
    pub flip: bool,
    pub frame: Isometry3<f64>,
    /// The world foothold this grasp is (a start or goal foothold), if any.
    pub foothold: Option<usize>,
}

impl Grasp {
    pub fn point(&self) -> Point3<f64> {
        Point3::from(self.frame.translation.vector)
    }

    /// The grasp as a foothold named `id` (its frame exactly the grasp's).
    pub fn to_foothold(&self, id: String) -> Foothold {
        Foothold {
            id,
            pole: self.pole,
            t: self.t,
            gamma: self.gamma_deg.to_radians(),
            flip: self.flip,
            frame: self.frame,
            line: 0,
        }
    }
}

/// A grasp's identity: pole, station t and flip bit for bit, γ to a micro-degree.
type Key = (usize, u64, bool, i64);

/// Where a gripper's grasp can be, seen from a base: its point in a sphere (eq. 8–9) in the
/// base grasp frame, and for the closed-form chains the elbow's range.
#[derive(Clone, Copy, Debug)]
pub struct ReachSphere {
    pub centre: Point3<f64>,
    pub radius: f64,
    /// The shoulder (the first T-joint's axis point) and the wrist (the last T-joint's) lie
    /// on the approach axes of the base and of the swinging grasp, these distances from their
    /// grasp frames; with the elbow T-joint within its limits their distance lies in
    /// [min, max] (law of cosines on the two middle links).
    pub arm: Option<Arm>,
}

#[derive(Clone, Copy, Debug)]
pub struct Arm {
    pub shoulder: f64,
    pub wrist: f64,
    pub min: f64,
    pub max: f64,
}

impl ReachSphere {
    /// The simplified workspace of eq. 8–9: from base g1, the t1 axis point (0, 0, l1) and
    /// radius l2 + l3 + l4; from g2 the chain read backwards, (0, 0, l4) and l1 + l2 + l3. A
    /// robot without the closed-form model has its reach bound about the grasp origin.
    pub fn of(robot: &Robot, base: Gripper) -> ReachSphere {
        let d = robot.dims;
        let (centre, radius, far) = match (robot.has_analytic_ik(), base) {
            (false, _) => (0.0, d.l4, 0.0),
            (true, Gripper::G1) => (d.l1, d.l2 + d.l3 + d.l4, d.l4),
            (true, Gripper::G2) => (d.l4, d.l1 + d.l2 + d.l3, d.l1),
        };
        let arm = robot.has_analytic_ik().then(|| {
            let elbow = &robot.joints[2];
            // cos of the elbow angle is smallest at the limit nearest ±π.
            let cos_min =
                if elbow.lower <= -std::f64::consts::PI || elbow.upper >= std::f64::consts::PI {
                    -1.0
                } else {
                    elbow.lower.cos().min(elbow.upper.cos())
                };
            let dist = |c: f64| {
                (d.l2 * d.l2 + d.l3 * d.l3 + 2.0 * d.l2 * d.l3 * c)
                    .max(0.0)
                    .sqrt()
            };
            Arm {
                shoulder: centre,
                wrist: far,
                min: dist(cos_min) - 1e-9,
                max: d.l2 + d.l3 + 1e-9,
            }
        });
        ReachSphere {
            centre: Point3::new(0.0, 0.0, centre),
            radius: radius + 1e-9,
            arm,
        }
    }

    /// The largest distance between the two grasp points.
    pub fn span(&self) -> f64 {
        self.centre.coords.norm() + self.radius
    }

    /// Whether a grasp at `target` passes the arm's elbow test from a base at `base`.
    pub fn admits(&self, base: &Isometry3<f64>, target: &Isometry3<f64>) -> bool {
        let Some(a) = self.arm else { return true };
        let s = base * Point3::new(0.0, 0.0, a.shoulder);
        let w = target * Point3::new(0.0, 0.0, a.wrist);
        let d = (w - s).norm();
        a.min <= d && d <= a.max
    }
}

/// The interned grasps and what makes new ones.
pub struct Grasps {
    pub list: Vec<Grasp>,
    keys: HashMap<Key, u32>,
    /// Per grasp: the open gripper clears every other pole by the margin.
    clear: Vec<bool>,
    /// Every station: pole and t.
    stations: Vec<(usize, f64)>,
    station_grid: Grid,
    pole_grid: Grid,
    gripper: GripperModel,
    /// Poles within this distance of a grasp point are the ones its gripper can reach.
    near_radius: f64,
    opts: GripOptions,
    /// Climbot-5D's in-plane grasps (eq. 13).
    planar: bool,
    /// World footholds the search may use (start and goal), always offered when in reach.
    fixed: Vec<u32>,
}

impl Grasps {
    pub fn new(world: &World, robot: &Robot, opts: GripOptions) -> Grasps {
        let gripper = GripperModel::new(robot);
        let mut st = Vec::new();
        for (k, pole) in world.poles.iter().enumerate() {
            st.extend(
                stations(pole.length, gripper.half_width, opts.spacing)
                    .into_iter()
                    .map(|t| (k, t)),
            );
        }
        let points: Vec<Point3<f64>> = st.iter().map(|&(k, t)| world.poles[k].point(t)).collect();
        let max_pole_radius = world
            .poles
            .iter()
            .map(|p| p.bounding_radius())
            .fold(0.0, f64::max);
        Grasps {
            list: Vec::new(),
            keys: HashMap::new(),
            clear: Vec::new(),
            station_grid: Grid::of_points(&points, 0.25),
            stations: st,
            pole_grid: Grid::of_poles(&world.poles, 0.5),
            near_radius: gripper.extent() + max_pole_radius + opts.margin,
            gripper,
            opts,
            planar: robot.dof() == 5,
            fixed: Vec::new(),
        }
    }

    /// The number of stations along all poles.
    pub fn station_count(&self) -> usize {
        self.stations.len()
    }

    /// Interns world foothold `i` as a grasp the search may use wherever it is in reach.
    pub fn add_foothold(&mut self, world: &World, i: usize) -> u32 {
        let f = &world.footholds[i];
        let gamma_deg = f.gamma.to_degrees().rem_euclid(360.0);
        let id = self.intern(world, f.pole, f.t, f.flip, gamma_deg, Some(f.frame));
        self.list[id as usize].foothold = Some(i);
        if !self.fixed.contains(&id) {
            self.fixed.push(id);
        }
        id
    }

    /// Whether the open gripper at grasp `id` clears every other pole by the margin.
    pub fn is_clear(&self, id: u32) -> bool {
        self.clear[id as usize]
    }

    /// The stations of `pole` within `range` (t, m).
    pub fn stations_on(&self, pole: usize, (t0, t1): (f64, f64)) -> Vec<f64> {
        self.stations
            .iter()
            .filter(|&&(k, t)| k == pole && t >= t0 - 1e-9 && t <= t1 + 1e-9)
            .map(|&(_, t)| t)
            .collect()
    }

    /// The grasp at station `t` of `pole` with this flip and γ, interned.
    pub fn grasp(&mut self, world: &World, pole: usize, t: f64, flip: bool, gamma_deg: f64) -> u32 {
        self.intern(world, pole, t, flip, gamma_deg, None)
    }

    fn intern(
        &mut self,
        world: &World,
        pole: usize,
        t: f64,
        flip: bool,
        gamma_deg: f64,
        frame: Option<Isometry3<f64>>,
    ) -> u32 {
        let key = (pole, t.to_bits(), flip, (gamma_deg * 1e6).round() as i64);
        if let Some(&id) = self.keys.get(&key) {
            return id;
        }
        let p = &world.poles[pole];
        let n = if flip { -p.dir } else { p.dir };
        let frame = frame.unwrap_or_else(|| grasp_frame(&p.point(t), &n, gamma_deg.to_radians()));
        let point = Point3::from(frame.translation.vector);
        let near = self.pole_grid.near(&point, self.near_radius);
        let nearest =
            self.gripper
                .clearance_among(world, &frame, pole, near.iter().map(|&k| k as usize));
        let id = self.list.len() as u32;
        self.clear
            .push(nearest.is_none_or(|(d, _)| d >= self.opts.margin));
        self.list.push(Grasp {
            pole,
            t,
            gamma_deg,
            flip,
            frame,
            foothold: None,
        });
        self.keys.insert(key, id);
        id
    }

    /// Every clear grasp, and every start or goal foothold, whose point lies in the reach
    /// sphere `reach` of a base gripper holding grasp `base` (eq. 8–12) and that passes its
    /// elbow test ([`ReachSphere::admits`]), in index order.
    /// Climbot-5D's grasps here are the in-plane ones from this base.
    pub fn in_reach(&mut self, world: &World, base: u32, reach: &ReachSphere) -> Vec<u32> {
        let base_frame = self.list[base as usize].frame;
        let centre = base_frame * reach.centre;
        let inside = |p: &Point3<f64>| (p - centre).norm() <= reach.radius;
        let mut out = Vec::new();
        for s in self.station_grid.near(&centre, reach.radius) {
            let (pole, t) = self.stations[s as usize];
            let p = world.poles[pole].point(t);
            if !inside(&p) {
                continue;
            }
            for flip in [false, true] {
                for gamma_deg in self.gammas(world, &base_frame, pole, t, flip) {
                    let id = self.intern(world, pole, t, flip, gamma_deg, None);
                    if self.clear[id as usize]
                        && reach.admits(&base_frame, &self.list[id as usize].frame)
                    {
                        out.push(id);
                    }
                }
            }
        }
        out.extend(self.fixed.iter().filter(|&&g| {
            let frame = &self.list[g as usize].frame;
            inside(&self.list[g as usize].point()) && reach.admits(&base_frame, frame)
        }));
        out.retain(|&g| g != base);
        out.sort_unstable();
        out.dedup();
        out
    }

    /// The grasp directions (degrees) at station `t` of `pole` with this flip: the pole's
    /// face-on or stepped γ; for Climbot-5D those of them (a square pole) or the two (a
    /// cylinder) in the plane through the base's approach axis and the station.
    fn gammas(
        &self,
        world: &World,
        base_frame: &Isometry3<f64>,
        pole: usize,
        t: f64,
        flip: bool,
    ) -> Vec<f64> {
        let p = &world.poles[pole];
        let all = pole_gammas(p, flip, self.opts.gamma_step_deg);
        if !self.planar {
            return all;
        }
        let n = if flip { -p.dir } else { p.dir };
        let Some(planar) = planar_grasp_gammas(base_frame, &p.point(t), &n) else {
            return all;
        };
        let planar = planar.map(|g| g.to_degrees().rem_euclid(360.0));
        match p.shape {
            PoleShape::Cylinder => planar.to_vec(),
            PoleShape::Square => all
                .into_iter()
                .filter(|g| planar.iter().any(|q| angle_between_deg(*g, *q) < 1e-6))
                .collect(),
        }
    }

    /// Every station: member and t.
    pub fn stations(&self) -> &[(usize, f64)] {
        &self.stations
    }

    /// The start and goal footholds interned.
    pub fn fixed(&self) -> &[u32] {
        &self.fixed
    }

    /// Climbot-5D's grasps are made per base (in-plane γ).
    pub fn planar(&self) -> bool {
        self.planar
    }

    pub fn options(&self) -> &GripOptions {
        &self.opts
    }

    /// The straight distance between grasps `a` and `b` (a lower bound of a swing between
    /// them).
    pub fn distance(&self, a: u32, b: u32) -> f64 {
        (self.list[a as usize].point() - self.list[b as usize].point()).norm()
    }
}

/// |a − b| on the circle, degrees.
fn angle_between_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The distance from point `p` to the axis segment t ∈ [t0, t1] of pole `k`.
pub fn distance_to_pole_range(
    world: &World,
    k: usize,
    (t0, t1): (f64, f64),
    p: &Point3<f64>,
) -> f64 {
    let pole = &world.poles[k];
    let t = (p - pole.p0).dot(&pole.dir).clamp(t0, t1);
    (p - pole.point(t)).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// The reach tests are necessary: every grasp pose forward kinematics puts the swinging
    /// gripper at, within the joint limits, passes them from either base (independent
    /// reference: FK of random configurations).
    #[test]
    fn every_pose_the_robot_reaches_passes_the_reach_tests() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for name in ["climbot5d", "climbot6d"] {
            let robot = Robot::builtin(name).unwrap();
            for base in [Gripper::G1, Gripper::G2] {
                let reach = ReachSphere::of(&robot, base);
                assert!(reach.arm.is_some());
                let mut inside_margin = f64::INFINITY;
                for _ in 0..20_000 {
                    let q: Vec<f64> = robot
                        .joints
                        .iter()
                        .map(|j| rng.gen_range(j.lower..=j.upper))
                        .collect();
                    let target = robot.swing_pose(base, &q);
                    let p = Point3::from(target.translation.vector);
                    let d = (p - reach.centre).norm();
                    assert!(d <= reach.radius, "{name} {base:?}: {d} > {}", reach.radius);
                    inside_margin = inside_margin.min(reach.radius - d);
                    assert!(
                        reach.admits(&Isometry3::identity(), &target),
                        "{name} {base:?} {q:?}"
                    );
                }
                assert!(inside_margin < 0.05, "{name}: the sphere is far from tight");
            }
        }
    }
}
