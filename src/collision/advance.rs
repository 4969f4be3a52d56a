//! Conservative advancement along a joint polyline: a proof that the robot's capsule model
//! stays collision-free along the whole motion, not only at samples.
//!
//! **Entries.** [`Checker::clearances`] gives one clearance lower bound per *entry*: each link
//! against the poles, then each self link pair checked. [`Checker::rates`] bounds how far an
//! entry can move along a straight joint segment: its points travel at most `rates[k]·|Δq|`
//! (a pair: its far link relative to its near one). Where that static bound would end a stride
//! or fail a proof, [`Checker::motion_bound`] gives a sharper one at the last checked
//! configuration for the rest of its segment: over a fraction Δ of it, entry k moves at most
//! `Δ·v + Δ²·w/2`. The checker's tests hold both bounds against sampled link motion.
//!
//! **The proof.** Let A and B be two checked configurations on the polyline with clearances
//! `c_A`, `c_B` (per entry k, at least the margin m when free), and let entry k's points
//! travel a path length of at most `L` between them. At a configuration a path length `s`
//! beyond A, every point of the entry is within `s` of where it was at A and within `L − s`
//! of where it is at B, so its clearance is at least `max(c_A − s, c_B − (L − s)) ≥
//! (c_A + c_B − L)/2`. Hence `L ≤ c_A + c_B` for every entry proves the stretch from A to B
//! free (clearance ≥ 0 throughout), whatever lies between the checks.
//!
//! **The strides.** From A, the next check B is placed where some entry has moved
//! `c_A + m + (c_A − m)/2` (as if B were half as far beyond the margin as A). Where B turns
//! out nearer an obstacle than that and the proof fails, B is placed where some entry has
//! moved `c_A + m` instead, which a free B always proves (`c_B ≥ m`). In open space strides
//! are long; near obstacles they shrink to 2m of motion. The polyline's end and its sweep's
//! middle are checked first, where collisions are likely.

use super::Checker;
use super::validity::ValidityChecker;
use crate::robot::{MAX_DOF, Robot};
use crate::world::Gripper;

/// Clearances are computed up to this (m): beyond it the sphere bounds suffice, and a stride
/// is bounded by the motion budget anyway.
pub const CLEARANCE_CAP: f64 = 0.04;

/// A walk position: a segment of the polyline and a fraction along it.
type At = (usize, f64);

/// Scratch of the advancement, kept between calls to spare allocations.
#[derive(Default)]
struct Scratch {
    /// Clearances at the last check (A), the next (B) and the polyline's end.
    clear_a: Vec<f64>,
    clear_b: Vec<f64>,
    clear_end: Vec<f64>,
    /// Each entry's allowed motion in the stride being placed, and what is left of it.
    allow: Vec<f64>,
    left: Vec<f64>,
    /// Each entry's motion along each whole segment (segment-major), and each segment's
    /// sweep bound.
    seg_motion: Vec<f64>,
    seg_sweep: Vec<f64>,
    /// `Checker::motion_bound` at the walk's last checked position for the rest of its
    /// segment, per entry (NaN until needed).
    near: Vec<(f64, f64)>,
}

/// Conservative advancement for one step's checker (see the module doc).
pub struct Advancement {
    /// Per joint, how far any robot point can be from its axis (`Robot::joint_sweep_radii`).
    sweep_radii: [f64; MAX_DOF],
    s: Scratch,
}

impl Advancement {
    pub fn new(robot: &Robot, base: Gripper) -> Advancement {
        Advancement {
            sweep_radii: robot.joint_sweep_radii(base),
            s: Scratch::default(),
        }
    }

    /// Checks an edge's end `q` (its clearances cached for the edge's proof); false on
    /// collision.
    pub fn end_free(&mut self, v: &mut ValidityChecker<'_>, q: &[f64; MAX_DOF]) -> bool {
        v.end_clearances_into(q, CLEARANCE_CAP, &mut self.s.clear_b)
    }

    /// Proves the joint polyline `path` free (its first point known free); `Err(segment)`:
    /// the segment of `path` holding a colliding check.
    pub fn prove(
        &mut self,
        v: &mut ValidityChecker<'_>,
        path: &[[f64; MAX_DOF]],
        sweep: f64,
    ) -> Result<(), usize> {
        if path.len() < 2 {
            return Ok(());
        }
        self.walk(v, path).probe(1, sweep)?;
        self.walk(v, path).advance()
    }

    /// Checks the polyline's end, then, where it sweeps farther than `sweep`, the 2^depth − 1
    /// points that cut its sweep into equal parts, the middle first, then the quarters, and
    /// so on; no proof of what lies between. `Err(segment)` as [`Self::prove`].
    pub fn probe(
        &mut self,
        v: &mut ValidityChecker<'_>,
        path: &[[f64; MAX_DOF]],
        depth: u32,
        sweep: f64,
    ) -> Result<(), usize> {
        if path.len() < 2 {
            return Ok(());
        }
        self.walk(v, path).probe(depth, sweep)
    }

    fn walk<'w, 'a>(
        &'w mut self,
        v: &'w mut ValidityChecker<'a>,
        path: &'w [[f64; MAX_DOF]],
    ) -> Walk<'w, 'a> {
        Walk {
            dof: v.dof,
            entries: v.checker.rates().len(),
            v,
            path,
            sweep_radii: &self.sweep_radii,
            s: &mut self.s,
        }
    }
}

/// One advancement along `path` (at least two points).
struct Walk<'w, 'a> {
    v: &'w mut ValidityChecker<'a>,
    path: &'w [[f64; MAX_DOF]],
    sweep_radii: &'w [f64; MAX_DOF],
    dof: usize,
    /// How many entries the checker's clearances have (`Checker::rates().len()`).
    entries: usize,
    s: &'w mut Scratch,
}

impl Walk<'_, '_> {
    fn checker(&self) -> &Checker {
        &self.v.checker
    }

    /// The strides of the module doc, from the start (the end already checked into
    /// `clear_end` by [`Self::probe`]).
    fn advance(&mut self) -> Result<(), usize> {
        let first = self.path[0];
        if !self
            .v
            .end_clearances_into(&first, CLEARANCE_CAP, &mut self.s.clear_b)
        {
            return Err(0);
        }
        std::mem::swap(&mut self.s.clear_a, &mut self.s.clear_b);
        self.measure_segments();
        let mut at = (0usize, 0.0f64);
        self.measure_near(at);
        loop {
            let optimistic = self.reach_with(at, 0.5);
            let mut safe = None;
            let b = match optimistic {
                Some(b) => {
                    self.check_into_b(b)?;
                    b
                }
                None => {
                    // The end was checked first: reaching it within c_A + m needs no check.
                    match self.reach_with(at, 0.0) {
                        None => return Ok(()),
                        s => safe = s,
                    }
                    self.s.clear_b.clone_from(&self.s.clear_end);
                    self.end_point()
                }
            };
            if self.proves(at, b) {
                if optimistic.is_none() {
                    return Ok(());
                }
                at = self.advance_to(b);
                continue;
            }
            // B is nearer an obstacle than A: the safe stride c_A + m (never beyond B).
            let Some(s) = safe.or_else(|| self.reach_with(at, 0.0)) else {
                return Ok(()); // the checked end is within the safe stride
            };
            self.check_into_b(s)?;
            at = self.advance_to(s);
        }
    }

    /// Checks walk position `at` into `clear_b`; `Err(its segment)` on collision.
    fn check_into_b(&mut self, at: At) -> Result<(), usize> {
        let q = self.point_on(at);
        if self
            .v
            .clearances_into(&q, CLEARANCE_CAP, &mut self.s.clear_b)
        {
            Ok(())
        } else {
            Err(at.0)
        }
    }

    /// Makes the check at `b` (in `clear_b`) the walk's last checked position A.
    fn advance_to(&mut self, b: At) -> At {
        std::mem::swap(&mut self.s.clear_a, &mut self.s.clear_b);
        self.measure_near(b);
        b
    }

    /// The end (into `clear_end`), then the probes of [`Advancement::probe`].
    fn probe(&mut self, depth: u32, sweep: f64) -> Result<(), usize> {
        let n = self.path.len();
        let last = self.path[n - 1];
        if !self
            .v
            .end_clearances_into(&last, CLEARANCE_CAP, &mut self.s.clear_b)
        {
            return Err(n - 2);
        }
        std::mem::swap(&mut self.s.clear_end, &mut self.s.clear_b);
        let mut seg_sweep = std::mem::take(&mut self.s.seg_sweep);
        seg_sweep.clear();
        // Σ |Δq_j|·R_j: how far any robot point can move along each segment.
        seg_sweep.extend(self.path.windows(2).map(|w| {
            (0..self.dof)
                .map(|j| (w[0][j] - w[1][j]).abs() * self.sweep_radii[j])
                .sum::<f64>()
        }));
        let total: f64 = seg_sweep.iter().sum();
        let mut result = Ok(());
        if total > sweep {
            'probes: for level in 1..=depth {
                let parts = 1u32 << level;
                for k in (1..parts).step_by(2) {
                    let p = point_at(&seg_sweep, total * k as f64 / parts as f64);
                    if !self.v.free(&self.point_on(p)[..self.dof]) {
                        result = Err(p.0);
                        break 'probes;
                    }
                }
            }
        }
        self.s.seg_sweep = seg_sweep;
        result
    }

    /// [`Self::reach`] with every entry allowed c_A + m + boldness·(c_A − m) of motion
    /// (boldness 0: the stride a free next check always proves).
    fn reach_with(&mut self, at: At, boldness: f64) -> Option<At> {
        let margin = self.checker().margin;
        self.s.allow.clear();
        self.s.allow.extend(
            self.s
                .clear_a
                .iter()
                .map(|c| c + margin + boldness * (c - margin)),
        );
        self.reach(at)
    }

    /// Walking from `at`, the first position where some entry `k` has moved `allow[k]`, or
    /// `None` when the end comes first.
    fn reach(&mut self, (mut seg, mut f): At) -> Option<At> {
        let n_seg = self.path.len() - 1;
        let mut left = std::mem::take(&mut self.s.left);
        left.clear();
        left.extend_from_slice(&self.s.allow);
        let first = seg;
        let found = loop {
            let mut df = f64::INFINITY;
            for (k, &l) in left.iter().enumerate() {
                if seg == first {
                    // An entry whose static span is already longer than the shortest so
                    // far cannot end the stride: its bound is not needed.
                    df = df.min(self.near_span(seg, k, l, df));
                } else {
                    let m = self.segment_motion(seg, k);
                    if m > 0.0 {
                        df = df.min(l / m);
                    }
                }
            }
            if f + df < 1.0 {
                break Some((seg, f + df));
            }
            for (k, l) in left.iter_mut().enumerate() {
                *l -= if seg == first {
                    // The bound where it was computed (the entries that could end the stride).
                    self.near_motion(seg, k, 1.0 - f, f64::INFINITY)
                } else {
                    (1.0 - f) * self.segment_motion(seg, k)
                };
            }
            seg += 1;
            f = 0.0;
            if seg == n_seg {
                break None;
            }
        };
        self.s.left = left;
        found
    }

    /// Whether every entry moves at most `clear_a + clear_b` between walk positions `a` ≤ `b`.
    fn proves(&mut self, (sa, fa): At, (sb, fb): At) -> bool {
        for k in 0..self.s.clear_a.len() {
            let budget = self.s.clear_a[k] + self.s.clear_b[k];
            let (span, rest) = if sa == sb {
                (fb - fa, 0.0)
            } else {
                let whole: f64 = (sa + 1..sb).map(|s| self.segment_motion(s, k)).sum();
                (1.0 - fa, whole + fb * self.segment_motion(sb, k))
            };
            if self.near_motion(sa, k, span, budget - rest) + rest > budget {
                return false;
            }
        }
        true
    }

    /// Entry `k`'s motion over a fraction `span` of segment `seg` from the walk's last
    /// checked position in it: the static bound, or where it exceeds `enough` the smaller of
    /// it and the configuration-dependent one (computed then). `enough` = ∞: the smaller of
    /// the two where the latter is already computed, else the static one.
    fn near_motion(&mut self, seg: usize, k: usize, span: f64, enough: f64) -> f64 {
        let fixed = span * self.segment_motion(seg, k);
        if fixed <= enough && (enough.is_finite() || self.s.near[k].0.is_nan()) {
            return fixed;
        }
        let (v, w) = self.near_bound(k);
        (span * v + 0.5 * span * span * w).min(fixed)
    }

    /// The largest fraction of segment `seg` from the walk's last checked position over
    /// which entry `k` moves at most `allow` (the larger of the two bounds' spans, since the
    /// motion is the smaller of two increasing bounds); the static span alone where it is
    /// already `enough` (the configuration-dependent one can only be longer).
    fn near_span(&mut self, seg: usize, k: usize, allow: f64, enough: f64) -> f64 {
        let fixed = self.segment_motion(seg, k);
        let by_fixed = if fixed > 0.0 {
            allow / fixed
        } else {
            f64::INFINITY
        };
        if by_fixed >= enough {
            return by_fixed;
        }
        let (v, w) = self.near_bound(k);
        // The root of w·Δ²/2 + v·Δ = allow, in the form without cancellation.
        let by_near = if v > 0.0 || w > 0.0 {
            2.0 * allow / (v + (v * v + 2.0 * w * allow).sqrt())
        } else {
            f64::INFINITY
        };
        by_fixed.max(by_near)
    }

    /// The polyline's end as a walk position.
    fn end_point(&self) -> At {
        (self.path.len() - 2, 1.0)
    }

    /// The configuration at walk position `(segment, fraction)`.
    fn point_on(&self, (seg, f): At) -> [f64; MAX_DOF] {
        let (a, b) = (self.path[seg], self.path[seg + 1]);
        if f >= 1.0 {
            return b;
        }
        let mut q = [0.0; MAX_DOF];
        for j in 0..self.dof {
            q[j] = a[j] + (b[j] - a[j]) * f;
        }
        q
    }

    /// How far every entry moves along each whole segment of the polyline (its joints'
    /// rates), into `seg_motion` (segment-major).
    fn measure_segments(&mut self) {
        let rates = self.v.checker.rates();
        self.s.seg_motion.clear();
        for w in self.path.windows(2) {
            for row in rates {
                self.s.seg_motion.push(
                    (0..self.dof)
                        .map(|j| (w[1][j] - w[0][j]).abs() * row[j])
                        .sum(),
                );
            }
        }
    }

    /// Entry `k`'s motion along the whole of segment `seg`.
    fn segment_motion(&self, seg: usize, k: usize) -> f64 {
        self.s.seg_motion[seg * self.entries + k]
    }

    /// Prepares the configuration-dependent motion bounds at walk position `at`, just checked
    /// (its link poses are the checker's), for the rest of its segment; each entry's bound
    /// is computed only where its static one would end a stride or fail a proof.
    fn measure_near(&mut self, at: At) {
        let q = self.point_on(at);
        let (a, b) = (self.path[at.0], self.path[at.0 + 1]);
        let dof = self.dof;
        let mut dq = [0.0; MAX_DOF];
        for j in 0..dof {
            dq[j] = b[j] - a[j];
        }
        let robot = self.v.robot;
        self.v.checker.prepare_motion(robot, &q[..dof], &dq[..dof]);
        self.s.near.clear();
        self.s.near.resize(self.entries, (f64::NAN, f64::NAN));
    }

    /// Entry `k`'s configuration-dependent bound at the walk's last checked position.
    fn near_bound(&mut self, k: usize) -> (f64, f64) {
        if self.s.near[k].0.is_nan() {
            self.s.near[k] = self.v.checker.motion_bound(k);
        }
        self.s.near[k]
    }
}

/// The walk position `d` metres of sweep along a polyline whose segments sweep `seg_sweep`.
fn point_at(seg_sweep: &[f64], mut d: f64) -> At {
    for (i, s) in seg_sweep.iter().enumerate() {
        if d <= *s || i + 1 == seg_sweep.len() {
            let f = if *s > 0.0 {
                (d / s).clamp(0.0, 1.0)
            } else {
                1.0
            };
            return (i, f);
        }
        d -= s;
    }
    // Unreachable for a polyline of at least one segment (the last one takes any `d`).
    (seg_sweep.len().saturating_sub(1), 1.0)
}
