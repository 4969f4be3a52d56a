//! Reading contacts from rapier's narrow phase. `CollisionEvent::Started` fires at a positive
//! gap (prediction distance + skin), so a CONTACT is counted only where the narrow phase holds
//! a contact point at distance ≤ 0, or where the solver pushed (a contact-force event);
//! speculative points at a positive gap are near misses.

use super::convert::to_point;
use nalgebra::Point3;
use rapier3d::prelude::*;
use serde::Serialize;
use std::collections::HashMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What a collider belongs to: a robot body (index into the simulation's bodies) or a pole.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Owner {
    Body(usize),
    Pole(usize),
}

/// The other side of a contact.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Other {
    /// A pole, by id.
    Pole(String),
    /// Another robot link (self-contact), by URDF link name.
    Link(String),
}

/// A robot link touching a pole or another link during one step.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Contact {
    /// URDF link name of the robot body.
    pub link: String,
    pub other: Other,
    /// Penetration depth, metres (≥ 0; 0 for a force-carrying speculative contact).
    pub depth: f64,
    /// Deepest contact point on the link, world frame.
    pub point: Point3<f64>,
    /// Simulated time at the end of the step, seconds.
    pub time: f64,
    /// The solver applied a contact force on this pair during the step.
    pub force_event: bool,
}

/// A speculative contact at a positive gap (within rapier's prediction distance).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NearMiss {
    pub link: String,
    pub other: Other,
    /// Smallest contact-point distance, metres (> 0).
    pub gap: f64,
    pub time: f64,
}

/// Collects one step's events.
#[derive(Default)]
pub struct EventLog {
    forces: Mutex<Vec<(ColliderHandle, ColliderHandle)>>,
    started: AtomicUsize,
}

impl EventLog {
    pub fn started(&self) -> usize {
        self.started.load(Ordering::Relaxed)
    }

    pub fn forced_pairs(&self) -> Vec<(ColliderHandle, ColliderHandle)> {
        self.forces.lock().map(|v| v.clone()).unwrap_or_default()
    }
}

impl EventHandler for EventLog {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        if event.started() {
            self.started.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        contact_pair: &ContactPair,
        total_force_magnitude: Real,
    ) {
        if total_force_magnitude > 0.0
            && let Ok(mut v) = self.forces.lock()
        {
            v.push((contact_pair.collider1, contact_pair.collider2));
        }
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// Contacts and near misses of the narrow phase's current pairs, one per (link, other) with
/// the deepest point. Pairs of one rigid group or of groups joined by a joint are filtered
/// (`adjacent`), and so is the base gripper with the pole it holds.
#[allow(clippy::too_many_arguments)]
pub fn classify(
    narrow: &NarrowPhase,
    colliders: &ColliderSet,
    owners: &HashMap<ColliderHandle, Owner>,
    forced: &[(ColliderHandle, ColliderHandle)],
    adjacent: impl Fn(usize, usize) -> bool,
    in_base_gripper: impl Fn(usize) -> bool,
    held_pole: Option<usize>,
    name: impl Fn(Owner) -> Other,
    time: f64,
) -> (Vec<Contact>, Vec<NearMiss>) {
    let mut best: DeepestPoints = HashMap::new();
    for pair in narrow.contact_pairs() {
        let force = forced.iter().any(|&(a, b)| {
            (a, b) == (pair.collider1, pair.collider2) || (b, a) == (pair.collider1, pair.collider2)
        });
        // Most pairs are AABB neighbours without a single contact point: skip them cheaply.
        if !force && pair.manifolds().iter().all(|m| m.points.is_empty()) {
            continue;
        }
        let (Some(&o1), Some(&o2)) = (owners.get(&pair.collider1), owners.get(&pair.collider2))
        else {
            continue;
        };
        // Put the robot side first.
        let (body, other, body_is_1) = match (o1, o2) {
            (Owner::Body(a), b) => (a, b, true),
            (a, Owner::Body(b)) => (b, a, false),
            _ => continue,
        };
        let exempt = match other {
            Owner::Body(b) => adjacent(body, b),
            Owner::Pole(p) => in_base_gripper(body) && held_pole == Some(p),
        };
        if exempt {
            continue;
        }
        let (co1, co2) = (&colliders[pair.collider1], &colliders[pair.collider2]);
        for m in pair.manifolds() {
            for pt in &m.points {
                let p = if body_is_1 {
                    co1.position().transform_point(pt.local_p1)
                } else {
                    co2.position().transform_point(pt.local_p2)
                };
                // A self pair is stored once, with the lower body index as the key.
                let key = match other {
                    Owner::Body(b) if b < body => (b, Owner::Body(body)),
                    _ => (body, other),
                };
                let e = best
                    .entry(key)
                    .or_insert((f32::INFINITY, to_point(p), false));
                e.2 |= force;
                if pt.dist < e.0 {
                    e.0 = pt.dist;
                    e.1 = to_point(p);
                }
            }
        }
        if force && pair.manifolds().iter().all(|m| m.points.is_empty()) {
            best.insert((body, other), (f32::INFINITY, Point3::origin(), true));
        }
    }
    reports(best, name, time)
}

/// Per (body, other owner), the least distance of the pair's contact points, its world point,
/// and whether the pair raised a contact-force event.
type DeepestPoints = HashMap<(usize, Owner), (f32, Point3<f64>, bool)>;

/// The contacts (distance ≤ 0 or a force event) and near misses of `best`, in key order.
fn reports(
    best: DeepestPoints,
    name: impl Fn(Owner) -> Other,
    time: f64,
) -> (Vec<Contact>, Vec<NearMiss>) {
    let mut keys: Vec<_> = best.keys().copied().collect();
    keys.sort();
    let mut contacts = Vec::new();
    let mut near = Vec::new();
    for key in keys {
        let (d, point, force) = best[&key];
        let link = match name(Owner::Body(key.0)) {
            Other::Link(n) | Other::Pole(n) => n,
        };
        let other = name(key.1);
        if d <= 0.0 || force {
            let depth = if d.is_finite() {
                (-d).max(0.0) as f64
            } else {
                0.0
            };
            contacts.push(Contact {
                link,
                other,
                depth,
                point,
                time,
                force_event: force,
            });
        } else {
            near.push(NearMiss {
                link,
                other,
                gap: d as f64,
                time,
            });
        }
    }
    (contacts, near)
}
