//! The hop estimate of the route search: the fewest moves from a grasp to the goal in a
//! relaxation of the route, a single gripper hopping from grasp to grasp wherever the arm's
//! elbow test admits the pair from either base ([`ReachSphere::admits`]; symmetric as a
//! relation: g1 as base at b reaching c is g2 as base at c reaching b). Every move of a route
//! is such a hop, so the hops of the nearer held grasp never overestimate the moves left.
//!
//! The hops are counted by a breadth-first search from the goal's grasps over the grasps of
//! a region, those within `radius` of the goal. A grasp of the region from which no goal is
//! reached inside it gets 1 + ⌈radius / span⌉: a route that leaves the region passes a grasp
//! farther than `radius` from the goal, at least ⌈radius / span⌉ hops from it. The bound is
//! consistent across the region's border with the distance bound ⌈d / span⌉ used outside.
//!
//! Climbot-6D's grasps do not depend on the base: the relaxed grasps are the candidates
//! themselves. Climbot-5D's are made per base at any γ: the relaxed grasps are every
//! station's γ in steps of [`PLANAR_STEP_DEG`] (clear or not), the elbow test widened by the
//! most that rounding a γ to that step moves the shoulder and the wrist, and a grasp takes
//! the hops of its rounded γ.

use std::collections::{HashMap, VecDeque};

use nalgebra::{Isometry3, Point3};

use super::grasps::{Grasp, Grasps, ReachSphere};
use crate::collision::grid::Grid;
use crate::collision::grips::pole_gammas;
use crate::world::{PoleShape, World, grasp_frame};

/// The γ step of Climbot-5D's relaxed grasps, degrees.
pub const PLANAR_STEP_DEG: f64 = 20.0;

/// A relaxed grasp's identity: member, station t bit for bit, flip, γ to a micro-degree.
type Key = (usize, u64, bool, i64);

fn key(pole: usize, t: f64, flip: bool, gamma_deg: f64) -> Key {
    let g = gamma_deg.rem_euclid(360.0);
    let g = if 360.0 - g < 1e-9 { 0.0 } else { g };
    (pole, t.to_bits(), flip, (g * 1e6).round() as i64)
}

/// The hop counts of the relaxed grasps of the region.
pub struct Hops {
    hops: HashMap<Key, u32>,
    /// The bound of a grasp of the region that reaches no goal inside it.
    cap: usize,
    planar: bool,
}

/// What the region and the goal are.
pub struct Region<'a> {
    pub within: &'a dyn Fn(&Point3<f64>) -> bool,
    pub is_goal: &'a dyn Fn(&Grasp) -> bool,
    /// 1 + ⌈radius / span⌉.
    pub cap: usize,
    /// The most relaxed grasps it may have.
    pub limit: usize,
}

impl Hops {
    /// `None` without an arm test (no closed-form chain) or above `region.limit` grasps.
    pub fn build(
        grasps: &mut Grasps,
        world: &World,
        reach: &[ReachSphere; 2],
        region: &Region,
    ) -> Option<Hops> {
        let (Some(mut a1), Some(mut a2)) = (reach[0].arm, reach[1].arm) else {
            return None;
        };
        let planar = grasps.planar();
        let relaxed = relaxed_grasps(grasps, world, region)?;
        if planar {
            // Rounding γ by up to half a step turns a point l off the pole's axis by
            // 2 l sin(step / 4); the shoulder and the wrist each.
            let half = (PLANAR_STEP_DEG / 4.0).to_radians().sin() * 2.0;
            for a in [&mut a1, &mut a2] {
                let slack = half * (a.shoulder.abs() + a.wrist.abs());
                a.min -= slack;
                a.max += slack;
            }
        }
        let at = |k: usize, z: f64| relaxed[k].1 * Point3::new(0.0, 0.0, z);
        let cell = a1.max.max(a2.max).max(0.05);
        let grids = [a1, a2].map(|a| {
            let pts: Vec<Point3<f64>> = (0..relaxed.len()).map(|k| at(k, a.shoulder)).collect();
            Grid::of_points(&pts, cell)
        });
        let mut hops = vec![u32::MAX; relaxed.len()];
        let mut queue = VecDeque::new();
        for (k, (_, _, goal)) in relaxed.iter().enumerate() {
            if *goal {
                hops[k] = 0;
                queue.push_back(k);
            }
        }
        while let Some(c) = queue.pop_front() {
            let next = hops[c] + 1;
            for (grid, arm) in grids.iter().zip([a1, a2]) {
                let w = at(c, arm.wrist);
                for b in grid.near(&w, arm.max) {
                    let b = b as usize;
                    let d = (at(b, arm.shoulder) - w).norm();
                    if hops[b] == u32::MAX && arm.min <= d && d <= arm.max {
                        hops[b] = next;
                        queue.push_back(b);
                    }
                }
            }
        }
        Some(Hops {
            hops: relaxed.iter().map(|r| r.0).zip(hops).collect(),
            cap: region.cap,
            planar,
        })
    }

    /// The hop bound of grasp `g`; `None` outside the region (the caller's distance bound).
    pub fn bound(&self, g: &Grasp) -> Option<usize> {
        let exact = self.hops.get(&key(g.pole, g.t, g.flip, g.gamma_deg));
        let h = match (exact, self.planar) {
            (Some(h), _) => *h,
            (None, true) => {
                let rounded = (g.gamma_deg / PLANAR_STEP_DEG).round() * PLANAR_STEP_DEG;
                *self.hops.get(&key(g.pole, g.t, g.flip, rounded))?
            }
            (None, false) => return None,
        };
        Some(if h == u32::MAX { self.cap } else { h as usize })
    }
}

/// The relaxed grasps of the region: key, frame, on the goal. Climbot-6D: the clear
/// candidates (interned as the search's own grasps); Climbot-5D: every station's γ in steps
/// of [`PLANAR_STEP_DEG`] and the square members' face-on γ. Both: the start and goal
/// footholds.
fn relaxed_grasps(
    grasps: &mut Grasps,
    world: &World,
    region: &Region,
) -> Option<Vec<(Key, Isometry3<f64>, bool)>> {
    let planar = grasps.planar();
    let step = if planar {
        PLANAR_STEP_DEG
    } else {
        grasps.options().gamma_step_deg
    };
    let stations: Vec<(usize, f64)> = grasps
        .stations()
        .iter()
        .copied()
        .filter(|&(k, t)| (region.within)(&world.poles[k].point(t)))
        .collect();
    let gammas: HashMap<usize, [Vec<f64>; 2]> = stations
        .iter()
        .map(|&(k, _)| {
            (
                k,
                [false, true].map(|f| pole_gammas(&world.poles[k], f, step)),
            )
        })
        .collect();
    let total: usize = stations
        .iter()
        .map(|(k, _)| gammas[k][0].len() + gammas[k][1].len())
        .sum();
    if total > region.limit {
        return None;
    }
    let mut out = Vec::with_capacity(total);
    for &g in grasps.fixed().to_vec().iter() {
        let x = &grasps.list[g as usize];
        out.push((
            key(x.pole, x.t, x.flip, x.gamma_deg),
            x.frame,
            (region.is_goal)(x),
        ));
    }
    for (pole, t) in stations {
        for flip in [false, true] {
            for &g in &gammas[&pole][flip as usize] {
                let x = if planar {
                    let p = &world.poles[pole];
                    let n = if flip { -p.dir } else { p.dir };
                    debug_assert!(p.shape == PoleShape::Square || g % PLANAR_STEP_DEG < 1e-6);
                    Grasp {
                        pole,
                        t,
                        gamma_deg: g,
                        flip,
                        frame: grasp_frame(&p.point(t), &n, g.to_radians()),
                        foothold: None,
                    }
                } else {
                    let id = grasps.grasp(world, pole, t, flip, g);
                    if !grasps.is_clear(id) {
                        continue;
                    }
                    grasps.list[id as usize].clone()
                };
                out.push((key(pole, t, flip, g), x.frame, (region.is_goal)(&x)));
            }
        }
    }
    Some(out)
}
