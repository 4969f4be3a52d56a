//! The state validity checker (OMPL's StateValidityChecker): one step's [`Checker`] with the
//! robot it checks, a count of the checks and their time, and the clearances of the last
//! free edge ends.

use std::time::{Duration, Instant};

use super::Checker;
use crate::robot::{MAX_DOF, Robot};

/// Checks configurations of one step, counting each check.
pub struct ValidityChecker<'a> {
    pub robot: &'a Robot,
    pub checker: Checker,
    /// The robot's joints (configurations are `[f64; MAX_DOF]`, the rest 0).
    pub dof: usize,
    /// Configurations checked (a cached clearance is not a check).
    pub checks: u64,
    /// Time spent checking, when `timed`.
    pub time: Duration,
    /// Measure `time` (costs two clock reads per check).
    pub timed: bool,
    cache: ClearanceCache,
}

impl<'a> ValidityChecker<'a> {
    pub fn new(robot: &'a Robot, checker: Checker) -> ValidityChecker<'a> {
        ValidityChecker {
            robot,
            checker,
            dof: robot.dof(),
            checks: 0,
            time: Duration::ZERO,
            timed: false,
            cache: ClearanceCache::default(),
        }
    }

    /// Whether configuration `q` is collision-free (with the margin).
    pub fn free(&mut self, q: &[f64]) -> bool {
        let t0 = self.timed.then(Instant::now);
        let free = !self.checker.in_collision(self.robot, q);
        self.count(t0);
        free
    }

    /// Checks `q` and puts its clearances (`Checker::clearances`, capped at `cap`) into
    /// `out`; false on collision.
    pub fn clearances_into(&mut self, q: &[f64; MAX_DOF], cap: f64, out: &mut Vec<f64>) -> bool {
        let t0 = self.timed.then(Instant::now);
        let free = match self.checker.clearances(self.robot, &q[..self.dof], cap) {
            Some(c) => {
                out.clear();
                out.extend_from_slice(c);
                true
            }
            None => false,
        };
        self.count(t0);
        free
    }

    /// [`Self::clearances_into`] for an edge's end. An edge starts where an earlier one ended
    /// (RRT-Connect's chain, the shortcut's repeated start, the spline's pieces), so the
    /// clearances of the last free ends are kept: they are a function of `q` and `cap` alone
    /// (exact distances, capped; the checker's culling only skips pairs that cannot be the
    /// minimum), so what is proven is the same.
    pub fn end_clearances_into(
        &mut self,
        q: &[f64; MAX_DOF],
        cap: f64,
        out: &mut Vec<f64>,
    ) -> bool {
        let key = ClearanceCache::key(q, cap);
        if let Some(c) = self.cache.get(&key) {
            out.clone_from(c);
            return true;
        }
        if !self.clearances_into(q, cap, out) {
            return false;
        }
        self.cache.put(key, out);
        true
    }

    fn count(&mut self, t0: Option<Instant>) {
        self.checks += 1;
        if let Some(t0) = t0 {
            self.time += t0.elapsed();
        }
    }
}

/// Clearances of the last `CLEARANCE_CACHE` free edge ends, by the bits of `q` and the cap
/// (unused joints are 0), replaced round-robin.
#[derive(Default)]
struct ClearanceCache {
    keys: Vec<[u64; MAX_DOF + 1]>,
    values: Vec<Vec<f64>>,
    next: usize,
}

const CLEARANCE_CACHE: usize = 8;

impl ClearanceCache {
    fn key(q: &[f64; MAX_DOF], cap: f64) -> [u64; MAX_DOF + 1] {
        let mut key = [cap.to_bits(); MAX_DOF + 1];
        for (k, x) in key.iter_mut().zip(q) {
            *k = x.to_bits();
        }
        key
    }

    fn get(&self, key: &[u64; MAX_DOF + 1]) -> Option<&Vec<f64>> {
        self.keys
            .iter()
            .position(|k| k == key)
            .map(|i| &self.values[i])
    }

    fn put(&mut self, key: [u64; MAX_DOF + 1], value: &[f64]) {
        if self.keys.len() < CLEARANCE_CACHE {
            self.keys.push(key);
            self.values.push(value.to_vec());
        } else {
            self.keys[self.next] = key;
            self.values[self.next].clear();
            self.values[self.next].extend_from_slice(value);
            self.next = (self.next + 1) % CLEARANCE_CACHE;
        }
    }
}
