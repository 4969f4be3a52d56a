//! The checker's verdict on a sequence of nearby configurations, such as the simulated joint
//! states of consecutive physics steps, without a full check at each one. A full check gives
//! a clearance lower bound c per link (against the poles) and per self pair; after a joint
//! displacement Δq that entry is still at least c − rate·|Δq| (`Checker::rates`), so while
//! every entry stays at or above the margin the configuration is free — the verdict a full
//! check would give. Otherwise the full check runs and becomes the new reference.

use super::Checker;
use crate::robot::{MAX_DOF, Robot};

/// Headroom for physics-rate verdicts: at the joint speed limits a link moves under 1 mm per
/// 1 ms step, so 2 cm lasts tens of steps, and a check capped there costs little more.
pub const DEFAULT_HEADROOM: f64 = 0.02;

/// [`Checker::in_collision`] with temporal coherence.
#[derive(Clone, Debug)]
pub struct CoherentChecker {
    pub checker: Checker,
    /// Clearance bounds are computed up to margin + headroom: more headroom, rarer checks.
    cap: f64,
    reference: Option<[f64; MAX_DOF]>,
    clear: Vec<f64>,
    full_checks: usize,
}

impl CoherentChecker {
    /// Full checks bound clearances up to `headroom` metres beyond the checker's margin.
    pub fn new(checker: Checker, headroom: f64) -> CoherentChecker {
        let cap = checker.margin + headroom;
        CoherentChecker {
            checker,
            cap,
            reference: None,
            clear: Vec::new(),
            full_checks: 0,
        }
    }

    /// Whether `q` is in collision in the checker's model.
    pub fn in_collision(&mut self, robot: &Robot, q: &[f64]) -> bool {
        let dof = q.len().min(MAX_DOF);
        if let Some(r) = &self.reference {
            let margin = self.checker.margin;
            let still_free = self
                .checker
                .rates()
                .iter()
                .zip(&self.clear)
                .all(|(row, c)| {
                    let moved: f64 = (0..dof).map(|j| (q[j] - r[j]).abs() * row[j]).sum();
                    c - moved >= margin
                });
            if still_free {
                return false;
            }
        }
        self.full_checks += 1;
        match self.checker.clearances(robot, q, self.cap) {
            Some(c) => {
                self.clear.clear();
                self.clear.extend_from_slice(c);
                let mut r = [0.0; MAX_DOF];
                r[..dof].copy_from_slice(&q[..dof]);
                self.reference = Some(r);
                false
            }
            None => {
                self.reference = None;
                true
            }
        }
    }

    /// Full checks made so far (the other verdicts came from the motion bounds).
    pub fn full_checks(&self) -> usize {
        self.full_checks
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::DEFAULT_MARGIN;
    use crate::world::World;
    use rand::{Rng, SeedableRng};

    /// Random walks with steps of up to 2 mrad per joint, in and out of collision: the
    /// coherent verdict equals the full check's at every configuration, with fewer checks.
    #[test]
    fn coherent_verdict_equals_the_full_check_along_random_walks() {
        let (mut hits, mut total, mut full_checks) = (0, 0, 0);
        for (world, robot) in [("paper-5d", "climbot5d"), ("paper-6d", "climbot6d")] {
            let w = World::load(world).unwrap();
            let r = Robot::builtin(robot).unwrap();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
            for s in &w.steps {
                let checker = Checker::new(&r, &w, s.base_gripper, s.base, DEFAULT_MARGIN);
                let mut full = checker.clone();
                let mut coherent = CoherentChecker::new(checker, DEFAULT_HEADROOM);
                let n = 4000;
                // From a free configuration, so that the walk goes in and out of collision.
                let mut q: Vec<f64> = Vec::new();
                while q.is_empty() || full.in_collision(&r, &q) {
                    q = r
                        .joints
                        .iter()
                        .map(|j| rng.gen_range(j.lower..j.upper))
                        .collect();
                }
                for _ in 0..n {
                    for (x, j) in q.iter_mut().zip(&r.joints) {
                        *x = (*x + rng.gen_range(-2e-3..2e-3)).clamp(j.lower, j.upper);
                    }
                    let expected = full.in_collision(&r, &q);
                    assert_eq!(coherent.in_collision(&r, &q), expected, "{world} {}", s.id);
                    hits += usize::from(expected);
                    total += 1;
                }
                full_checks += coherent.full_checks();
                println!(
                    "{world} {}: {} full checks of {n}",
                    s.id,
                    coherent.full_checks()
                );
            }
        }
        println!("{hits} of {total} in collision, {full_checks} full checks");
        assert!(hits > 0 && hits < total, "{hits} of {total} in collision");
        assert!(full_checks < total / 2, "{full_checks} of {total}");
    }
}
