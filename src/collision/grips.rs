//! Grasp candidates along the poles: every station and grasp direction at which the open
//! gripper, its grasp frame on the pole, keeps the margin from every other pole.
//!
//! The gripper is the rigid group of each grasp link (the links fixed to it), as capsules
//! placed by the link tree rooted at that grasp frame; both grippers are tested, so a kept
//! candidate can be held by either. Distances are the planner's: capsule segment against
//! pole axis segment (`segment::segment_distance`) minus the radii, the pole's radius its
//! bounding radius.

use nalgebra::{Isometry3, Vector3};

use super::segment::segment_distance;
use crate::robot::Robot;
use crate::robot::capsule::Capsule;
use crate::world::{Gripper, Pole, PoleShape, World, grasp_frame, grasp_rotation};

/// What is generated and the clearance a candidate must keep.
#[derive(Clone, Copy, Debug)]
pub struct GripOptions {
    /// Distance between stations along a pole (m).
    pub spacing: f64,
    /// Step between grasp directions on a cylinder (degrees).
    pub gamma_step_deg: f64,
    /// Clearance every other pole must keep from the gripper (m).
    pub margin: f64,
}

impl Default for GripOptions {
    fn default() -> Self {
        GripOptions {
            spacing: 0.05,
            gamma_step_deg: 30.0,
            margin: super::DEFAULT_MARGIN,
        }
    }
}

/// Why a candidate was kept or not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    Kept,
    /// The gripper's capsules reach into another pole (clearance < 0).
    Overlap,
    /// Clear of the other poles, but by less than the margin.
    WithinMargin,
}

/// One grasp pose on a pole.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// Index into `world.poles`.
    pub pole: usize,
    pub t: f64,
    /// Degrees, in [0, 360): the frame is the one of a foothold with this `gamma_deg`.
    pub gamma_deg: f64,
    pub flip: bool,
    /// The grasp frame (eq. 2–3), as a foothold with these values has it.
    pub frame: Isometry3<f64>,
    /// The clearance to the nearest other pole and its index (`None`: no other pole).
    pub nearest: Option<(f64, usize)>,
    pub verdict: Verdict,
}

/// How many candidates were generated, kept and rejected (per reason), and how many poles
/// were too short to hold a gripper.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GripCounts {
    pub generated: usize,
    pub kept: usize,
    pub overlap: usize,
    pub within_margin: usize,
    pub short_poles: usize,
}

/// Both grippers' rigid groups as capsules in their own grasp frames.
#[derive(Clone, Debug)]
pub struct GripperModel {
    pub capsules: Vec<Capsule>,
    /// How far the capsules reach along the grasp frame's x (the pole axis) from its origin.
    pub half_width: f64,
}

impl GripperModel {
    pub fn new(robot: &Robot) -> GripperModel {
        let zero = vec![0.0; robot.dof()];
        let mut capsules = Vec::new();
        for g in [Gripper::G1, Gripper::G2] {
            let group = robot.links[robot.grasp_link(g)].group;
            let poses = robot.link_poses(g, &zero);
            for (link, l) in robot.links.iter().enumerate() {
                if l.group == group {
                    capsules.extend(l.capsules.iter().map(|c| c.transformed(&poses[link])));
                }
            }
        }
        let half_width = capsules
            .iter()
            .map(|c| c.a.x.abs().max(c.b.x.abs()) + c.radius)
            .fold(0.0, f64::max);
        GripperModel {
            capsules,
            half_width,
        }
    }

    /// The smallest clearance between the gripper at `grasp` (world frame) and any pole but
    /// `held`, with that pole's index.
    pub fn clearance(
        &self,
        world: &World,
        grasp: &Isometry3<f64>,
        held: usize,
    ) -> Option<(f64, usize)> {
        self.clearance_among(world, grasp, held, 0..world.poles.len())
    }

    /// [`GripperModel::clearance`] over the poles `among` only (e.g. those a grid lists
    /// within [`GripperModel::extent`] plus their radius and the margin of the grasp).
    pub fn clearance_among(
        &self,
        world: &World,
        grasp: &Isometry3<f64>,
        held: usize,
        among: impl IntoIterator<Item = usize>,
    ) -> Option<(f64, usize)> {
        let placed: Vec<Capsule> = self.capsules.iter().map(|c| c.transformed(grasp)).collect();
        let mut best: Option<(f64, usize)> = None;
        for k in among.into_iter().filter(|k| *k != held) {
            let pole = &world.poles[k];
            let (p0, p1, r) = (pole.p0, pole.end(), pole.bounding_radius());
            for c in &placed {
                let d = segment_distance(&c.a, &c.b, &p0, &p1) - c.radius - r;
                if best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, k));
                }
            }
        }
        best
    }

    /// The largest distance from the grasp frame's origin to a point of the capsules.
    pub fn extent(&self) -> f64 {
        self.capsules
            .iter()
            .map(|c| c.a.coords.norm().max(c.b.coords.norm()) + c.radius)
            .fold(0.0, f64::max)
    }
}

/// Stations along a pole of `length`: from `half_width` every `spacing` up to
/// `length − half_width` (none where the pole is shorter than the gripper).
pub fn stations(length: f64, half_width: f64, spacing: f64) -> Vec<f64> {
    let span = length - 2.0 * half_width;
    if !(span >= 0.0 && spacing > 0.0) {
        return Vec::new();
    }
    let n = (span / spacing + 1e-9).floor() as usize;
    let last = length - half_width;
    (0..=n)
        .map(|k| (half_width + k as f64 * spacing).min(last))
        .collect()
}

/// The grasp directions a gripper can hold `pole` at with this flip: on a square pole the
/// four that put the grasp's approach axis on a face normal, on a cylinder every
/// `gamma_step_deg` from 0. Degrees in [0, 360).
pub fn pole_gammas(pole: &Pole, flip: bool, gamma_step_deg: f64) -> Vec<f64> {
    let wrap = |g: f64| {
        let g = g.rem_euclid(360.0);
        if 360.0 - g < 1e-9 { 0.0 } else { g }
    };
    match pole.shape {
        PoleShape::Square => {
            let n = if flip { -pole.dir } else { pole.dir };
            let r0 = grasp_rotation(&n, 0.0);
            let face = pole.section_rotation() * Vector3::z();
            let g0 = (-face.dot(&(r0 * Vector3::y())))
                .atan2(face.dot(&(r0 * Vector3::z())))
                .to_degrees();
            let mut g: Vec<f64> = (0..4).map(|k| wrap(g0 + k as f64 * 90.0)).collect();
            g.sort_by(f64::total_cmp);
            g
        }
        PoleShape::Cylinder => {
            let n = (360.0 / gamma_step_deg - 1e-9).ceil().max(1.0) as usize;
            (0..n).map(|k| k as f64 * gamma_step_deg).collect()
        }
    }
}

/// How many candidates `candidates` would generate on these poles (to refuse a request
/// before allocating it).
pub fn candidate_count(world: &World, poles: &[usize], half_width: f64, o: &GripOptions) -> f64 {
    poles
        .iter()
        .map(|&k| {
            let pole = &world.poles[k];
            let span = (pole.length - 2.0 * half_width).max(0.0);
            let gammas = match pole.shape {
                PoleShape::Square => 4.0,
                PoleShape::Cylinder => (360.0 / o.gamma_step_deg).ceil(),
            };
            2.0 * gammas * (span / o.spacing + 1.0)
        })
        .sum()
}

/// Every candidate on `poles` (indices into `world.poles`), kept or not, in pole, station,
/// flip and γ order.
pub fn candidates(
    world: &World,
    gripper: &GripperModel,
    poles: &[usize],
    o: &GripOptions,
) -> Vec<Candidate> {
    let mut out = Vec::new();
    for &k in poles {
        let pole = &world.poles[k];
        for t in stations(pole.length, gripper.half_width, o.spacing) {
            for flip in [false, true] {
                let n = if flip { -pole.dir } else { pole.dir };
                for gamma_deg in pole_gammas(pole, flip, o.gamma_step_deg) {
                    let frame = grasp_frame(&pole.point(t), &n, gamma_deg.to_radians());
                    let nearest = gripper.clearance(world, &frame, k);
                    let verdict = match nearest {
                        Some((d, _)) if d < 0.0 => Verdict::Overlap,
                        Some((d, _)) if d < o.margin => Verdict::WithinMargin,
                        _ => Verdict::Kept,
                    };
                    out.push(Candidate {
                        pole: k,
                        t,
                        gamma_deg,
                        flip,
                        frame,
                        nearest,
                        verdict,
                    });
                }
            }
        }
    }
    out
}

/// The counts of `cands`, generated on `poles`.
pub fn counts(
    world: &World,
    gripper: &GripperModel,
    poles: &[usize],
    cands: &[Candidate],
) -> GripCounts {
    let n = |v: Verdict| cands.iter().filter(|c| c.verdict == v).count();
    GripCounts {
        generated: cands.len(),
        kept: n(Verdict::Kept),
        overlap: n(Verdict::Overlap),
        within_margin: n(Verdict::WithinMargin),
        short_poles: poles
            .iter()
            .filter(|&&k| world.poles[k].length < 2.0 * gripper.half_width)
            .count(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stations_skip_the_ends_and_keep_the_spacing() {
        let s = stations(1.0, 0.05, 0.1);
        assert_eq!(s.len(), 10);
        assert!((s[0] - 0.05).abs() < 1e-15 && (s[9] - 0.95).abs() < 1e-12);
        assert!(stations(0.09, 0.05, 0.01).is_empty());
        assert_eq!(stations(0.1, 0.05, 0.01).len(), 1);
        // Rounding never puts the last station beyond the pole (a foothold's t ≤ length).
        let s = stations(0.3, 0.0, 0.1);
        assert_eq!(s.len(), 4);
        assert!(s[3] <= 0.3);
    }

    #[test]
    fn square_gammas_face_the_section_for_both_flips() {
        let w = World::load("paper-6d").unwrap();
        for pole in w.poles.iter().filter(|p| p.shape == PoleShape::Square) {
            let faces = pole.section_rotation();
            for flip in [false, true] {
                let n = if flip { -pole.dir } else { pole.dir };
                let gammas = pole_gammas(pole, flip, 1.0);
                assert_eq!(gammas.len(), 4);
                for g in gammas {
                    let z = grasp_rotation(&n, g.to_radians()) * Vector3::z();
                    let on_face = [Vector3::y(), Vector3::z()]
                        .iter()
                        .any(|a| (faces * a).dot(&z).abs() > 1.0 - 1e-12);
                    assert!(on_face, "{} flip {flip} γ {g}", pole.id);
                }
            }
        }
    }

    #[test]
    fn cylinder_gammas_cover_the_turn_once() {
        let w = World::load("paper-6d").unwrap();
        let pole = w
            .poles
            .iter()
            .find(|p| p.shape == PoleShape::Cylinder)
            .unwrap();
        assert_eq!(pole_gammas(pole, false, 30.0).len(), 12);
        assert_eq!(pole_gammas(pole, true, 7.0).len(), 52);
        assert_eq!(pole_gammas(pole, false, 360.0).len(), 1);
    }
}
