//! The proof cache: every joint segment that conservative advancement proved free in this
//! step, so that the final safety net (`Motion::proven_path_free`) and a polyline made of
//! proven edges need no new check.

use foldhash::fast::FixedState;
use std::collections::HashSet;

use crate::robot::MAX_DOF;

/// Joint segments proven free, by the exact bits of their endpoints, in either order.
#[derive(Default)]
pub struct ProofCache {
    proven: HashSet<SegmentKey, FixedState>,
}

/// A joint segment by the bits of its endpoints, the smaller end first.
type SegmentKey = [u64; 2 * MAX_DOF];

fn segment_key(a: &[f64; MAX_DOF], b: &[f64; MAX_DOF]) -> SegmentKey {
    let bits = |q: &[f64; MAX_DOF]| q.map(f64::to_bits);
    let (a, b) = (bits(a), bits(b));
    let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
    let mut key = [0; 2 * MAX_DOF];
    key[..MAX_DOF].copy_from_slice(&lo);
    key[MAX_DOF..].copy_from_slice(&hi);
    key
}

impl ProofCache {
    /// Records every segment of the polyline `path` as proven free.
    pub fn remember(&mut self, path: &[[f64; MAX_DOF]]) {
        for w in path.windows(2) {
            self.proven.insert(segment_key(&w[0], &w[1]));
        }
    }

    /// Whether the segment `a → b` is proven free (a point, `a == b`, needs no proof).
    pub fn is_proven(&self, a: &[f64; MAX_DOF], b: &[f64; MAX_DOF]) -> bool {
        a == b || self.proven.contains(&segment_key(a, b))
    }

    /// Whether every segment of the polyline `path` is proven free.
    pub fn all_proven(&self, path: &[[f64; MAX_DOF]]) -> bool {
        path.windows(2).all(|w| self.is_proven(&w[0], &w[1]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_segment_is_proven_in_either_direction_and_only_with_its_exact_ends() {
        let mut cache = ProofCache::default();
        let (a, b, c) = ([0.0; MAX_DOF], [0.1; MAX_DOF], [0.2; MAX_DOF]);
        cache.remember(&[a, b]);
        assert!(cache.is_proven(&a, &b) && cache.is_proven(&b, &a));
        assert!(!cache.is_proven(&b, &c));
        assert!(cache.is_proven(&c, &c));
        let mut off = b;
        off[0] = f64::from_bits(b[0].to_bits() + 1);
        assert!(!cache.is_proven(&a, &off));
        assert!(cache.all_proven(&[a, b, a]) && !cache.all_proven(&[a, b, c]));
    }
}
