//! Time parameterisation of a joint path under per-joint velocity and acceleration limits
//! (the paper's future work), and resampling to the plan file's resolution (docs/plan-format.md,
//! "Samples": at most 1° per joint and 10 mm of the tip between two samples).
//!
//! The discrete model, which is also how the limits are checked: waypoints `q_0 … q_N` at
//! times `t_0 … t_N`; segment velocity `v_i = (q_{i+1} − q_i)/(t_{i+1} − t_i)`; acceleration at
//! waypoint `i` the change of segment velocity over the time between segment midpoints,
//! `a_i = (v_i − v_{i−1}) / ((Δt_{i−1} + Δt_i)/2)`, with rest before the start and after the
//! end (`a_0 = v_0/(Δt_0/2)`, `a_N = −v_{N−1}/(Δt_{N−1}/2)`). It is exactly the piecewise
//! constant acceleration of the velocity profile that is linear between segment midpoints.

use nalgebra::Vector3;

/// Errors of [`time_parameterize`], [`densify`] and [`timed_samples`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimingError {
    #[error("waypoint {index} has {got} joints, expected {expected}")]
    WaypointSize {
        index: usize,
        got: usize,
        expected: usize,
    },
    #[error("waypoint {0} is not finite")]
    NonFiniteWaypoint(usize),
    #[error("{got} {what} limits for {expected} joints")]
    LimitCount {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("the {what} limit of joint {joint} is not positive and finite")]
    BadLimit { what: &'static str, joint: usize },
    #[error("{got} time stamps for {expected} waypoints")]
    TimeCount { got: usize, expected: usize },
    #[error("time stamp {0} is not finite, decreases, or does not leave time to move")]
    BadTime(usize),
    #[error("the step bounds must be positive and finite")]
    BadStep,
    #[error("the tip moves discontinuously between waypoints {0} and {next}", next = .0 + 1)]
    TipUnresolved(usize),
    #[error("no feasible rate at segment {0} (numerical breakdown)")]
    Numerical(usize),
}

/// Safety margin on the limits, so rounding in the root finding never lands above them.
const LIMIT_MARGIN: f64 = 1e-8;
/// Relative slack of the feasibility test (far below `LIMIT_MARGIN`).
const TEST_SLACK: f64 = 1e-11;
/// Adjacent segments' mean speeds `|Δq_i|/Δt_i` stay within this factor of each other.
/// Without it the discrete model would let one very slow segment absorb any deceleration
/// (its long duration dilutes the finite difference); consistent profiles need at most
/// `1 + √2` (rest-to-rest with full acceleration over equal segments).
const MAX_SPEED_RATIO: f64 = 3.0;

/// Time stamps for `path` (one per waypoint, from 0), as fast as the discrete model (module
/// docs) allows under `|v| ≤ vmax`, `|a| ≤ amax` per joint, at rest at both ends, with
/// adjacent segments' mean speeds within a factor 3 (`MAX_SPEED_RATIO`). For a dense path
/// this approximates the time-optimal parameterisation of the path.
///
/// Method: the discretised phase plane of the classic time-optimal path parameterisation, with
/// the rate `x_i = 1/Δt_i` of each segment as the path velocity. Its velocity-limit curve is
/// `x_i ≤ min_j vmax_j/|Δq_ij|`. A backward pass computes the largest rate `K_i` from which the
/// rest of the path can still decelerate to rest within the limits (maximal deceleration);
/// a forward pass then takes at each segment the largest rate that its acceleration from the
/// previous segment allows, capped by `K_i` (maximal acceleration), as in TOPP-RA. The
/// acceleration between rates `y` and `x` is `a = 2 x y (d x − e y)/(x + y)`, homogeneous of
/// degree 3 (scaling both rates by λ scales it by λ³), so the controllable rates form
/// intervals `[0, K_i]` (the speed-ratio bound is scale-free too) and the forward pass never
/// gets stuck: the limits always hold. Each segment's rate is then locally maximal (no single
/// segment can be sped up alone).
///
/// Repeated waypoints ([`is_repeat`]) share the time stamp of their predecessor; a
/// single waypoint gets `[0.0]`, an empty path no stamps.
pub fn time_parameterize(
    path: &[Vec<f64>],
    vmax: &[f64],
    amax: &[f64],
) -> Result<Vec<f64>, TimingError> {
    let Some(first) = path.first() else {
        return Ok(Vec::new());
    };
    let dof = first.len();
    validate_path(path, dof)?;
    validate_limits("velocity", vmax, dof)?;
    validate_limits("acceleration", amax, dof)?;
    let amax: Vec<f64> = amax.iter().map(|a| a * (1.0 - LIMIT_MARGIN)).collect();

    // The moving segments: the index of their first waypoint, and their Δq (`dof` values
    // each, in one buffer: one allocation, not one per segment).
    let starts: Vec<usize> = (0..path.len() - 1)
        .filter(|i| !is_repeat(path, i + 1))
        .collect();
    let deltas: Vec<f64> = starts
        .iter()
        .flat_map(|&i| path[i + 1].iter().zip(&path[i]).map(|(b, a)| b - a))
        .collect();
    let segments: Vec<(usize, &[f64])> = starts
        .iter()
        .zip(deltas.chunks_exact(dof.max(1)))
        .map(|(&i, d)| (i, d))
        .collect();
    let mut times = vec![0.0; path.len()];
    if segments.is_empty() {
        return Ok(times);
    }
    let m = segments.len();

    // Velocity-limit curve and the rest-to-rest caps of the first and last segments.
    let cap = |d: &[f64], limit: &dyn Fn(usize, f64) -> f64| {
        d.iter()
            .enumerate()
            .filter(|(_, dj)| **dj != 0.0)
            .map(|(j, dj)| limit(j, dj.abs()))
            .fold(f64::INFINITY, f64::min)
    };
    let velocity_cap: Vec<f64> = segments
        .iter()
        .map(|(_, d)| cap(d, &|j, dj| vmax[j] * (1.0 - LIMIT_MARGIN) / dj))
        .collect();
    let rest_cap = |d: &[f64]| cap(d, &|j, dj| (amax[j] / (2.0 * dj)).sqrt());

    let lengths: Vec<f64> = segments
        .iter()
        .map(|(_, d)| d.iter().map(|v| v * v).sum::<f64>().sqrt())
        .collect();
    let pair = |i: usize| Pair {
        e: segments[i - 1].1,
        d: segments[i].1,
        amax: &amax,
        length_ratio: lengths[i - 1] / lengths[i],
    };

    // Backward pass: controllable rates K_i.
    let mut k = velocity_cap.clone();
    k[m - 1] = k[m - 1].min(rest_cap(segments[m - 1].1));
    for i in (1..m).rev() {
        k[i - 1] = pair(i).largest_controllable(k[i], k[i - 1]);
    }
    k[0] = k[0].min(rest_cap(segments[0].1));

    // Forward pass: the largest admissible rate at each segment.
    let mut x = vec![0.0; m];
    x[0] = k[0];
    for i in 1..m {
        x[i] = pair(i)
            .largest_rate(x[i - 1], k[i])
            .ok_or(TimingError::Numerical(i))?;
    }

    stamp(&mut times, &segments, &x);
    Ok(times)
}

/// The time stamps of a path's waypoints from its moving segments' rates `1/Δt`: a repeated
/// waypoint (not the start of a moving segment) takes its predecessor's stamp.
fn stamp(times: &mut [f64], segments: &[(usize, &[f64])], rates: &[f64]) {
    let mut next = segments.iter().zip(rates).peekable();
    for i in 0..times.len() - 1 {
        let dt = match next.peek() {
            Some(((start, _), rate)) if *start == i => {
                let dt = 1.0 / **rate;
                next.next();
                dt
            }
            _ => 0.0,
        };
        times[i + 1] = times[i] + dt;
    }
}

/// The acceleration constraint at the waypoint between a segment `Δq = e` (rate `y`) and the
/// next `Δq = d` (rate `x`): per joint `|2 x y (d x − e y)| ≤ a (x + y)`, and the mean
/// speeds `x |d|`, `y |e|` within `MAX_SPEED_RATIO` of each other.
struct Pair<'a> {
    e: &'a [f64],
    d: &'a [f64],
    amax: &'a [f64],
    /// `|e| / |d|`.
    length_ratio: f64,
}

impl Pair<'_> {
    /// Joint `j`'s constraint `|2 x y (d x − e y)| ≤ a (x + y)`.
    fn joint_admissible(&self, j: usize, y: f64, x: f64) -> bool {
        let (e, d, a) = (self.e[j], self.d[j], self.amax[j]);
        (2.0 * x * y * (d * x - e * y)).abs() <= a * (x + y) * (1.0 + TEST_SLACK)
    }

    /// The largest `x ∈ (0, x_cap]` admissible after `y`: an end of the speed-ratio interval or
    /// a root of one joint's `2yd x² − (2ey² ± a) x ∓ a y = 0` (the boundaries `±amax_j`).
    fn largest_rate(&self, y: f64, x_cap: f64) -> Option<f64> {
        let x_lo = y * self.length_ratio / MAX_SPEED_RATIO;
        let x_hi = x_cap.min(y * self.length_ratio * MAX_SPEED_RATIO);
        largest_admissible(
            x_lo,
            x_hi,
            self.d.len(),
            |j, x| self.joint_admissible(j, y, x),
            |j| {
                let (e, d, a) = (self.e[j], self.d[j], self.amax[j]);
                [1.0, -1.0].map(|sign| (2.0 * y * d, -(2.0 * e * y * y + sign * a), -sign * a * y))
            },
        )
    }

    /// The largest `y ≤ y_cap` admissible with `x` itself: an end of the speed-ratio interval,
    /// `y_cap`, or a root of one joint's `−2xe y² + (2x²d ∓ a) y ∓ a x = 0` (the boundaries).
    fn largest_prev_rate(&self, x: f64, y_cap: f64) -> Option<f64> {
        let y_lo = x / (self.length_ratio * MAX_SPEED_RATIO);
        let y_hi = y_cap.min(x * MAX_SPEED_RATIO / self.length_ratio);
        largest_admissible(
            y_lo,
            y_hi,
            self.d.len(),
            |j, y| self.joint_admissible(j, y, x),
            |j| {
                let (e, d, a) = (self.e[j], self.d[j], self.amax[j]);
                [1.0, -1.0].map(|sign| (-2.0 * x * e, 2.0 * x * x * d - sign * a, -sign * a * x))
            },
        )
    }

    /// The largest `y` from which some `x ≤ x_cap` is admissible, in closed form. With `x =
    /// r·y`, the constraints divided by `y³` leave, per joint, `y² ≤ Y_j(r)² = a (1 + r) /
    /// (2 r |d r − e|)`, so at ratio `r` the admissible `y` are `[0, G(r)]`, `G = min(x_cap/r,
    /// min_j Y_j)`, and the answer is the peak of `G` over the speed-ratio interval. Neither
    /// `x_cap/r` nor a `Y_j` has an interior local maximum (each falls, or falls and rises
    /// between its poles at 0 and `e/d`), so the peak is at an end of the interval or where
    /// two of them cross: two joints where `a_j |d_k r − e_k| = a_k |d_j r − e_j|` (linear),
    /// a joint and the cap where `a r (1 + r) = 2 x_cap² |d r − e|` (quadratic).
    fn peak_controllable(&self, x_cap: f64) -> f64 {
        let (e, d, a) = (self.e, self.d, self.amax);
        let (lo, hi) = (
            self.length_ratio / MAX_SPEED_RATIO,
            self.length_ratio * MAX_SPEED_RATIO,
        );
        let g2 = |r: f64| {
            let mut g = (x_cap / r) * (x_cap / r);
            for j in 0..d.len() {
                let den = 2.0 * r * (d[j] * r - e[j]).abs();
                if den > 0.0 {
                    g = g.min(a[j] * (1.0 + r) / den);
                }
            }
            g
        };
        let mut best = g2(lo).max(g2(hi));
        // G ≤ x_cap/r: a crossing beyond the best so far by that bound alone is skipped.
        let mut consider = |r: f64| {
            if r > lo && r < hi && (x_cap / r) * (x_cap / r) > best {
                best = best.max(g2(r));
            }
        };
        let x2 = 2.0 * x_cap * x_cap;
        for j in 0..d.len() {
            for sign in [1.0, -1.0] {
                for k in j + 1..d.len() {
                    let den = a[j] * d[k] - sign * a[k] * d[j];
                    if den != 0.0 {
                        consider((a[j] * e[k] - sign * a[k] * e[j]) / den);
                    }
                }
                let roots = quadratic_roots(a[j], a[j] - sign * x2 * d[j], sign * x2 * e[j]);
                roots.into_iter().flatten().for_each(&mut consider);
            }
        }
        best.sqrt()
    }

    /// The largest `y ≤ y_cap` from which some `x ≤ x_cap` is admissible, from below (so
    /// always admissible). The admissible `y` form an interval `[0, ·]` (if `(y, x)` is
    /// admissible so is `(λy, λx)`, λ < 1). Usually its end is reached with `x = x_cap`, which
    /// [`Self::largest_prev_rate`] solves in closed form and a test just above confirms (to a
    /// relative 1e-7); else `y_cap` itself may be admissible with a smaller `x`; otherwise
    /// [`Self::peak_controllable`] gives it, taken 1e-9 below. The bisection remains for a
    /// peak that rounding left inadmissible.
    fn largest_controllable(&self, x_cap: f64, y_cap: f64) -> f64 {
        const REL: f64 = 1e-7;
        let ok = |y: f64| self.largest_rate(y, x_cap).is_some();
        let guess = self.largest_prev_rate(x_cap, y_cap);
        let mut lo = 0.0;
        // The guess is admissible with x = x_cap for every joint (`largest_admissible` tested
        // them); `largest_rate(y, x_cap)` tries x_cap first, so it succeeds exactly where x_cap
        // is within its speed-ratio bounds, as computed there: no call is needed for that.
        if let Some(y) = guess
            && x_cap <= y * self.length_ratio * MAX_SPEED_RATIO
            && x_cap >= y * self.length_ratio / MAX_SPEED_RATIO
        {
            if y >= y_cap {
                return y_cap;
            }
            if !ok(y * (1.0 + REL)) {
                // The end lies below y·(1 + REL): y unless it is y_cap itself.
                return if y * (1.0 + REL) > y_cap && ok(y_cap) {
                    y_cap
                } else {
                    y
                };
            }
            lo = y * (1.0 + REL);
        }
        if ok(y_cap) {
            return y_cap;
        }
        let y = self.peak_controllable(x_cap).min(y_cap) * (1.0 - 1e-9);
        if y >= lo && ok(y) {
            return y;
        }
        self.bisect_controllable(x_cap, y_cap, lo)
    }

    /// [`Self::largest_controllable`] by bisection from an admissible `lo`, to a relative 1e-7.
    fn bisect_controllable(&self, x_cap: f64, y_cap: f64, mut lo: f64) -> f64 {
        const REL: f64 = 1e-7;
        let mut hi = y_cap;
        while hi - lo > REL * hi {
            let mid = 0.5 * (lo + hi);
            if self.largest_rate(mid, x_cap).is_some() {
                lo = mid
            } else {
                hi = mid
            }
        }
        lo
    }
}

/// The largest `v ∈ [lo, hi]`, `v > 0`, where every joint's constraint `holds`, walking down
/// from `hi`: from a value where joint `j` fails, to the largest root below it of `j`'s two
/// boundary quadratics `(a, b, c)` (`boundaries(j)`) where `j` holds. A joint holds on an
/// interval `(0, ·]` minus at most one gap, bounded by those roots, so no value where all hold
/// is skipped (the same answer as testing every root, largest first, without computing and
/// sorting all 4·dof of them); each move goes to a strictly smaller root, so the walk ends.
/// `lo` itself is the last candidate (rounding at a root).
fn largest_admissible(
    lo: f64,
    hi: f64,
    dof: usize,
    holds: impl Fn(usize, f64) -> bool,
    boundaries: impl Fn(usize) -> [(f64, f64, f64); 2],
) -> Option<f64> {
    let all_hold = |v: f64| (0..dof).find(|&j| !holds(j, v));
    let mut v = hi;
    while v >= lo && v > 0.0 {
        let Some(j) = all_hold(v) else {
            return Some(v);
        };
        let mut below = f64::NEG_INFINITY;
        for (a, b, c) in boundaries(j) {
            for r in quadratic_roots(a, b, c).into_iter().flatten() {
                if r < v && r > below && holds(j, r) {
                    below = r;
                }
            }
        }
        v = below;
    }
    (lo > 0.0 && lo <= hi && all_hold(lo).is_none()).then_some(lo)
}

/// The real roots of `a x² + b x + c` (numerically stable form).
fn quadratic_roots(a: f64, b: f64, c: f64) -> [Option<f64>; 2] {
    if a == 0.0 {
        return [(b != 0.0).then(|| -c / b), None];
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return [None, None];
    }
    let q = -0.5 * (b + disc.sqrt().copysign(b));
    [Some(q / a), (q != 0.0).then(|| c / q)]
}

fn validate_path(path: &[Vec<f64>], dof: usize) -> Result<(), TimingError> {
    for (index, q) in path.iter().enumerate() {
        if q.len() != dof {
            return Err(TimingError::WaypointSize {
                index,
                got: q.len(),
                expected: dof,
            });
        }
        if !q.iter().all(|v| v.is_finite()) {
            return Err(TimingError::NonFiniteWaypoint(index));
        }
    }
    Ok(())
}

fn validate_limits(what: &'static str, limits: &[f64], dof: usize) -> Result<(), TimingError> {
    if limits.len() != dof {
        return Err(TimingError::LimitCount {
            what,
            got: limits.len(),
            expected: dof,
        });
    }
    match limits.iter().position(|l| !(l.is_finite() && *l > 0.0)) {
        Some(joint) => Err(TimingError::BadLimit { what, joint }),
        None => Ok(()),
    }
}

/// A path at the output resolution and the tip position of every waypoint.
#[derive(Debug, PartialEq)]
pub struct Densified {
    pub path: Vec<Vec<f64>>,
    /// `tip(q)` of each waypoint of `path` (computed by the subdivision anyway).
    pub tips: Vec<Vector3<f64>>,
}

/// The path with waypoints inserted on its straight joint-space segments so that between two
/// consecutive waypoints no joint moves more than `max_joint_step` (rad) and `tip(q)` moves at
/// most `max_tip_step` (m). Original waypoints are kept exactly. Use it before
/// [`time_parameterize`], so that the limits hold on the final samples (inserting samples
/// later splits segments at constant velocity, which keeps the velocity limit but sharpens
/// the acceleration at the original waypoints).
pub fn densify(
    path: &[Vec<f64>],
    max_joint_step: f64,
    max_tip_step: f64,
    tip: &dyn Fn(&[f64]) -> Vector3<f64>,
) -> Result<Densified, TimingError> {
    let Some(first) = path.first() else {
        return Ok(Densified {
            path: Vec::new(),
            tips: Vec::new(),
        });
    };
    validate_path(path, first.len())?;
    validate_steps(max_joint_step, max_tip_step)?;
    let mut out = Densified {
        path: vec![first.clone()],
        tips: vec![tip(first)],
    };
    for (i, w) in path.windows(2).enumerate() {
        let tip_a = out.tips[out.tips.len() - 1];
        for (q, p) in subdivide(i, &w[0], &w[1], tip_a, max_joint_step, max_tip_step, tip)? {
            out.path.push(q);
            out.tips.push(p);
        }
    }
    Ok(out)
}

/// The plan samples `(t, q)` of a path that [`densify`] has put at the resolution, timed by
/// [`time_parameterize`]: its waypoints, `t` from 0 and strictly increasing, a repeated
/// waypoint merged into its predecessor.
pub fn timed_samples(
    path: Vec<Vec<f64>>,
    times: &[f64],
) -> Result<Vec<(f64, Vec<f64>)>, TimingError> {
    if times.len() != path.len() {
        return Err(TimingError::TimeCount {
            got: times.len(),
            expected: path.len(),
        });
    }
    let repeat: Vec<bool> = (0..path.len()).map(|i| is_repeat(&path, i)).collect();
    let t0 = times.first().copied().unwrap_or(0.0);
    let mut out: Vec<(f64, Vec<f64>)> = Vec::with_capacity(path.len());
    for (i, (q, t)) in path.into_iter().zip(times).enumerate() {
        if !t.is_finite() {
            return Err(TimingError::BadTime(i));
        }
        if repeat[i] {
            continue;
        }
        if let Some((last_t, _)) = out.last()
            && t - t0 <= *last_t
        {
            return Err(TimingError::BadTime(i));
        }
        out.push((t - t0, q));
    }
    Ok(out)
}

/// Largest joint difference (rad) at which a waypoint counts as a repeat of its predecessor:
/// rounding (an IK solution of the same pose, say) differs by ~1e-15, and a segment that short
/// is no motion but would still have to start from rest, capping the speed that the next
/// segments can reach (measured: one 2e-15 rad first segment stretched a 6 s step to 59 h).
const REPEAT_TOLERANCE: f64 = 1e-9;

/// Whether waypoint `i` repeats its predecessor to `REPEAT_TOLERANCE` (merged into it by
/// [`timed_samples`]; the motion dropped is at most 1e-9 rad per joint).
pub fn is_repeat(path: &[Vec<f64>], i: usize) -> bool {
    i > 0
        && path[i]
            .iter()
            .zip(&path[i - 1])
            .all(|(a, b)| (a - b).abs() <= REPEAT_TOLERANCE)
}

/// Deepest bisection of a sub-interval before the tip is declared discontinuous.
const MAX_BISECTIONS: u32 = 40;

/// A waypoint and its tip.
type TipPoint = (Vec<f64>, Vector3<f64>);

/// The points `a + s (b − a)`, `s ∈ (0, 1]` (exactly `b` at `s = 1`), and their tips,
/// subdividing segment `index` from `a` (tip `tip_a`) to `b`: uniformly to the joint step and
/// the tip chord, then by bisection wherever the tip, being nonlinear in `q`, still moves too
/// far.
fn subdivide(
    index: usize,
    a: &[f64],
    b: &[f64],
    tip_a: Vector3<f64>,
    max_joint_step: f64,
    max_tip_step: f64,
    tip: &dyn Fn(&[f64]) -> Vector3<f64>,
) -> Result<Vec<TipPoint>, TimingError> {
    let at = |s: f64| -> Vec<f64> {
        if s == 1.0 {
            b.to_vec()
        } else {
            a.iter().zip(b).map(|(a, b)| a + s * (b - a)).collect()
        }
    };
    let joint = a
        .iter()
        .zip(b)
        .map(|(a, b)| (b - a).abs())
        .fold(0.0, f64::max);
    let tip_b = tip(b);
    let chord = (tip_b - tip_a).norm();
    let n = (joint / max_joint_step * (1.0 + 1e-12))
        .max(chord / max_tip_step * (1.0 + 1e-12))
        .ceil()
        .clamp(1.0, 1e9) as u64;
    let mut out = Vec::with_capacity(n as usize);
    let (mut s0, mut p0) = (0.0, tip_a);
    // Depth-first bisection of each (s0, s1): a stack of pending right ends.
    let mut pending = Vec::new();
    for k in 1..=n {
        let s1 = if k == n { 1.0 } else { k as f64 / n as f64 };
        pending.push((s1, at(s1), 0u32));
        while let Some((s, q, depth)) = pending.pop() {
            let p = if s == 1.0 { tip_b } else { tip(&q) };
            if (p - p0).norm() <= max_tip_step {
                out.push((q, p));
                (s0, p0) = (s, p);
                continue;
            }
            if depth >= MAX_BISECTIONS {
                return Err(TimingError::TipUnresolved(index));
            }
            let mid = 0.5 * (s0 + s);
            pending.push((s, q, depth + 1));
            pending.push((mid, at(mid), depth + 1));
        }
    }
    Ok(out)
}

fn validate_steps(max_joint_step: f64, max_tip_step: f64) -> Result<(), TimingError> {
    let ok = |s: f64| s.is_finite() && s > 0.0;
    if ok(max_joint_step) && ok(max_tip_step) {
        Ok(())
    } else {
        Err(TimingError::BadStep)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Worst ratios |v|/vmax and |a|/amax of the timed path in the discrete model (module
    /// docs), recomputed independently from the output (repeated waypoints must share their
    /// time), and the worst ratio of adjacent mean speeds over `MAX_SPEED_RATIO`.
    fn worst(path: &[Vec<f64>], times: &[f64], vmax: &[f64], amax: &[f64]) -> (f64, f64, f64) {
        let mut points: Vec<(f64, &Vec<f64>)> = vec![(times[0], &path[0])];
        for (q, t) in path.iter().zip(times).skip(1) {
            if q == points.last().unwrap().1 {
                assert_eq!(
                    *t,
                    points.last().unwrap().0,
                    "a repeated waypoint took time"
                );
            } else {
                points.push((*t, q));
            }
        }
        let dof = vmax.len();
        let vel: Vec<(f64, Vec<f64>)> = points
            .windows(2)
            .map(|w| {
                let dt = w[1].0 - w[0].0;
                assert!(dt > 0.0);
                (dt, (0..dof).map(|j| (w[1].1[j] - w[0].1[j]) / dt).collect())
            })
            .collect();
        let speed = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let speed_ratio = vel
            .windows(2)
            .map(|w| {
                let (a, b) = (speed(&w[0].1), speed(&w[1].1));
                a.max(b) / a.min(b) / MAX_SPEED_RATIO
            })
            .fold(0.0, f64::max);
        let (mut v_ratio, mut a_ratio): (f64, f64) = (0.0, 0.0);
        let zero = (0.0, vec![0.0; dof]);
        for i in 0..=vel.len() {
            let before = if i == 0 { &zero } else { &vel[i - 1] };
            let after = vel.get(i).unwrap_or(&zero);
            let span = (before.0 + after.0) / 2.0;
            for j in 0..dof {
                a_ratio = a_ratio.max((after.1[j] - before.1[j]).abs() / span / amax[j]);
                v_ratio = v_ratio.max(after.1[j].abs() / vmax[j]);
            }
        }
        (v_ratio, a_ratio, speed_ratio)
    }

    fn worst_ratios(path: &[Vec<f64>], times: &[f64], vmax: &[f64], amax: &[f64]) -> (f64, f64) {
        let (v, a, _) = worst(path, times, vmax, amax);
        (v, a)
    }

    fn random_path(rng: &mut ChaCha8Rng, kind: usize, dof: usize) -> Vec<Vec<f64>> {
        let n = rng.gen_range(2..400);
        let freq: Vec<f64> = (0..dof).map(|_| rng.gen_range(0.5..4.0)).collect();
        let mut q = vec![0.0; dof];
        (0..n)
            .map(|i| {
                let s = i as f64 / n as f64;
                match kind {
                    // Smooth.
                    0 => (0..dof).map(|j| (freq[j] * s * 6.0).sin() * 1.5).collect(),
                    // Jerky random walk with repeated waypoints.
                    1 => {
                        if rng.gen_bool(0.8) {
                            for v in q.iter_mut() {
                                *v += rng.gen_range(-0.05..0.05);
                            }
                        }
                        q.clone()
                    }
                    // Back and forth between two configurations.
                    _ => (0..dof)
                        .map(|j| if i % 2 == 0 { 0.0 } else { freq[j] * 0.1 })
                        .collect(),
                }
            })
            .collect()
    }

    #[test]
    fn timed_random_paths_never_exceed_the_limits() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        for case in 0..300 {
            let dof = rng.gen_range(1..7);
            let path = random_path(&mut rng, case % 3, dof);
            let vmax: Vec<f64> = (0..dof).map(|_| rng.gen_range(0.2..3.0)).collect();
            let amax: Vec<f64> = (0..dof).map(|_| rng.gen_range(0.2..5.0)).collect();
            let times = time_parameterize(&path, &vmax, &amax).unwrap();
            assert_eq!(times.len(), path.len());
            assert_eq!(times[0], 0.0);
            assert!(times.windows(2).all(|w| w[1] >= w[0]));
            let (v, a) = worst_ratios(&path, &times, &vmax, &amax);
            assert!(
                v <= 1.0 + 1e-6 && a <= 1.0 + 1e-6,
                "case {case}: v {v}, a {a}"
            );
        }
    }

    /// Along a straight line the optimum is the trapezoid (or triangle) profile:
    /// `T = D/v + v/a` if `D ≥ v²/a`, else `T = 2√(D/a)`.
    #[test]
    fn straight_lines_take_the_analytic_bang_bang_time() {
        for (distance, v, a) in [(2.0, 1.0, 2.0), (0.2, 1.0, 2.0), (3.0, 0.5, 0.3)] {
            let n = 2000;
            let path: Vec<Vec<f64>> = (0..=n)
                .map(|i| {
                    vec![
                        distance * i as f64 / n as f64,
                        -0.5 * distance * i as f64 / n as f64,
                    ]
                })
                .collect();
            // The second joint moves half as far with the same limits: joint 0 decides.
            let times = time_parameterize(&path, &[v, v], &[a, a]).unwrap();
            let exact = if distance >= v * v / a {
                distance / v + v / a
            } else {
                2.0 * (distance / a).sqrt()
            };
            let total = *times.last().unwrap();
            assert!((total - exact).abs() < 0.005 * exact, "{total} vs {exact}");
            assert!(total >= exact * (1.0 - 1e-3), "faster than the optimum");
        }
    }

    /// Waypoints that repeat their predecessor only to rounding (1e-15 rad, as an IK solution
    /// of the same pose) at either end or inside cost no time: before, a 2e-15 rad first
    /// segment had to start from rest and stretched a 6 s step to 59 h.
    #[test]
    fn rounding_repeats_cost_no_time() {
        let n = 100;
        let line: Vec<Vec<f64>> = (0..=n).map(|i| vec![i as f64 / n as f64, 0.0]).collect();
        let clean = *time_parameterize(&line, &[1.0, 1.0], &[2.0, 2.0])
            .unwrap()
            .last()
            .unwrap();
        let nudge = |q: &Vec<f64>| vec![q[0] + 2e-15, q[1] - 1e-15];
        let mut noisy = vec![line[0].clone(), nudge(&line[0])];
        noisy.extend(line[1..50].iter().cloned());
        noisy.push(nudge(&line[49]));
        noisy.extend(line[50..].iter().cloned());
        noisy.push(nudge(&line[n]));
        let times = time_parameterize(&noisy, &[1.0, 1.0], &[2.0, 2.0]).unwrap();
        assert!((times.last().unwrap() - clean).abs() < 1e-9 * clean);
        let samples = timed_samples(noisy.clone(), &times).unwrap();
        assert_eq!(samples.len(), line.len());
    }

    /// No segment can be sped up on its own: multiplying any one rate by 1 + 1e-4 breaks a
    /// limit or the speed-ratio bound (the greedy leaves no slack anywhere).
    #[test]
    fn every_segment_rate_is_locally_maximal() {
        let mut rng = ChaCha8Rng::seed_from_u64(32);
        for case in 0..30 {
            let dof = rng.gen_range(1..5);
            let path = random_path(&mut rng, case % 2, dof);
            let vmax: Vec<f64> = (0..dof).map(|_| rng.gen_range(0.2..3.0)).collect();
            let amax: Vec<f64> = (0..dof).map(|_| rng.gen_range(0.2..5.0)).collect();
            let times = time_parameterize(&path, &vmax, &amax).unwrap();
            for i in 0..path.len() - 1 {
                let dt = times[i + 1] - times[i];
                if dt == 0.0 {
                    continue;
                }
                let mut faster = times.clone();
                for t in &mut faster[i + 1..] {
                    *t -= dt * (1.0 - 1.0 / (1.0 + 1e-4));
                }
                let (v, a, r) = worst(&path, &faster, &vmax, &amax);
                assert!(
                    v > 1.0 || a > 1.0 || r > 1.0,
                    "case {case}: segment {i} can be faster"
                );
            }
        }
    }

    #[test]
    fn single_repeated_and_invalid_waypoints_are_handled() {
        let (v, a) = ([1.0, 1.0], [2.0, 2.0]);
        assert_eq!(time_parameterize(&[], &v, &a).unwrap(), Vec::<f64>::new());
        assert_eq!(
            time_parameterize(&[vec![0.3, 0.1]], &v, &a).unwrap(),
            vec![0.0]
        );
        let same = vec![vec![0.3, 0.1]; 4];
        assert_eq!(time_parameterize(&same, &v, &a).unwrap(), vec![0.0; 4]);
        let p = |x: f64| vec![x, -x];
        let path = [p(0.0), p(0.0), p(0.1), p(0.1), p(0.1), p(0.3), p(0.3)];
        let times = time_parameterize(&path, &v, &a).unwrap();
        assert_eq!(
            (times[0], times[1], times[3], times[4]),
            (0.0, 0.0, times[2], times[2])
        );
        assert_eq!(times[5], times[6]);
        let (vr, ar) = worst_ratios(&path, &times, &v, &a);
        assert!(vr <= 1.0 + 1e-6 && ar <= 1.0 + 1e-6);
        assert!(time_parameterize(&[p(0.0), vec![1.0]], &v, &a).is_err());
        assert!(time_parameterize(&[p(0.0), p(f64::NAN)], &v, &a).is_err());
        assert!(time_parameterize(&[p(0.0), p(1.0)], &[1.0], &a).is_err());
        assert!(time_parameterize(&[p(0.0), p(1.0)], &v, &[2.0, 0.0]).is_err());
    }

    /// Planar 3-link arm (link lengths 0.3, 0.3, 0.25): the tip is nonlinear in q.
    fn planar_tip(q: &[f64]) -> Vector3<f64> {
        let mut angle = 0.0;
        let mut p = Vector3::zeros();
        for (qi, l) in q.iter().zip([0.3, 0.3, 0.25]) {
            angle += qi;
            p += Vector3::new(angle.cos(), angle.sin(), 0.0) * l;
        }
        p
    }

    const JOINT_STEP: f64 = 0.01745;
    const TIP_STEP: f64 = 0.010;

    fn assert_resolution(samples: &[(f64, Vec<f64>)]) {
        for w in samples.windows(2) {
            assert!(w[1].0 > w[0].0, "times strictly increase");
            let joint = w[0]
                .1
                .iter()
                .zip(&w[1].1)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(joint <= JOINT_STEP * (1.0 + 1e-12), "joint step {joint}");
            let tip = (planar_tip(&w[1].1) - planar_tip(&w[0].1)).norm();
            assert!(tip <= TIP_STEP, "tip step {tip}");
        }
    }

    /// densify → time_parameterize → timed_samples: the final samples obey the resolution and
    /// the velocity and acceleration limits at once.
    #[test]
    fn timed_samples_merge_repeats_and_reject_bad_times_and_densify_a_jumping_tip() {
        let path = vec![
            vec![0.0, 0.0, 0.0],
            vec![0.0, 0.0, 0.0],
            vec![0.5, 0.0, 0.0],
        ];
        let samples = timed_samples(path.clone(), &[2.0, 2.0, 3.0]).unwrap();
        assert_eq!(
            samples,
            vec![(0.0, path[0].clone()), (1.0, path[2].clone())]
        );
        assert!(timed_samples(path.clone(), &[0.0, 1.0]).is_err());
        assert!(timed_samples(path.clone(), &[0.0, 0.0, 0.0]).is_err());
        assert!(timed_samples(path.clone(), &[0.0, 0.0, f64::NAN]).is_err());
        let jump = |q: &[f64]| Vector3::new(if q[0] > 0.25 { 1.0 } else { 0.0 }, 0.0, 0.0);
        assert_eq!(
            densify(&path[1..], JOINT_STEP, TIP_STEP, &jump),
            Err(TimingError::TipUnresolved(0))
        );
    }

    #[test]
    fn densified_timed_samples_obey_resolution_and_limits() {
        let mut rng = ChaCha8Rng::seed_from_u64(34);
        for _ in 0..20 {
            let path: Vec<Vec<f64>> = (0..5)
                .map(|_| (0..3).map(|_| rng.gen_range(-2.0..2.0)).collect())
                .collect();
            let dense = densify(&path, JOINT_STEP, TIP_STEP, &planar_tip)
                .unwrap()
                .path;
            for q in &path {
                assert!(dense.contains(q));
            }
            let (v, a) = ([1.0, 0.8, 1.2], [2.0, 1.5, 3.0]);
            let times = time_parameterize(&dense, &v, &a).unwrap();
            let samples = timed_samples(dense.clone(), &times).unwrap();
            assert_eq!(samples.len(), dense.len());
            assert_resolution(&samples);
            let (qs, ts): (Vec<Vec<f64>>, Vec<f64>) =
                samples.into_iter().map(|(t, q)| (q, t)).unzip();
            let (vr, ar) = worst_ratios(&qs, &ts, &v, &a);
            assert!(vr <= 1.0 + 1e-6 && ar <= 1.0 + 1e-6, "v {vr}, a {ar}");
        }
    }

    /// Random consecutive segments `e`, `d` (both signs, some joints at rest) and
    /// acceleration limits, for 1–6 joints; `None` where a segment does not move.
    fn random_motions(rng: &mut ChaCha8Rng) -> Option<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let dof = rng.gen_range(1..7);
        let mut motion = || {
            (0..dof)
                .map(|_| {
                    if rng.gen_bool(0.1) {
                        0.0
                    } else {
                        rng.gen_range(-0.02..0.02)
                    }
                })
                .collect::<Vec<f64>>()
        };
        let (e, d) = (motion(), motion());
        let amax: Vec<f64> = (0..dof).map(|_| rng.gen_range(0.2..5.0)).collect();
        let moving = |v: &[f64]| v.iter().any(|x| *x != 0.0);
        (moving(&e) && moving(&d)).then_some((e, d, amax))
    }

    fn pair_of<'a>(e: &'a [f64], d: &'a [f64], amax: &'a [f64]) -> Pair<'a> {
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        Pair {
            e,
            d,
            amax,
            length_ratio: norm(e) / norm(d),
        }
    }

    /// The closed-form peak of the controllable rates against bisection on `largest_rate`
    /// (itself tested against every candidate below), on random pairs as there.
    #[test]
    fn controllable_peak_equals_bisection() {
        let mut rng = ChaCha8Rng::seed_from_u64(34);
        let (mut capped, mut peaked) = (0, 0);
        for case in 0..20_000 {
            let Some((e, d, amax)) = random_motions(&mut rng) else {
                continue;
            };
            let pair = pair_of(&e, &d, &amax);
            let x_cap = 10f64.powf(rng.gen_range(0.0..3.0));
            let y_cap = 10f64.powf(rng.gen_range(0.0..3.0));
            let bisected = pair.bisect_controllable(x_cap, y_cap, 0.0);
            let peak = pair.peak_controllable(x_cap);
            if peak >= y_cap {
                capped += 1;
                assert!(bisected >= y_cap * (1.0 - 2e-7), "case {case}");
                continue;
            }
            peaked += 1;
            assert!(
                (peak - bisected).abs() <= 2e-7 * peak,
                "case {case}: peak {peak}, bisection {bisected}"
            );
            let y = peak * (1.0 - 1e-9);
            assert!(pair.largest_rate(y, x_cap).is_some(), "case {case}");
            let controllable = pair.largest_controllable(x_cap, y_cap);
            assert!(
                (controllable - bisected).abs() <= 2e-7 * peak,
                "case {case}"
            );
        }
        assert!(
            capped > 1000 && peaked > 1000,
            "{capped} capped, {peaked} peaked"
        );
    }

    /// The walk of `largest_admissible` against testing every candidate (both ends and every
    /// joint's boundary roots), largest first, on random pairs with both signs of motion,
    /// joints at rest, and rates far from and near the limits.
    #[test]
    fn largest_rate_equals_the_best_of_all_candidates() {
        let mut rng = ChaCha8Rng::seed_from_u64(33);
        let (mut at_cap, mut below_cap, mut none) = (0, 0, 0);
        for case in 0..20_000 {
            let Some((e, d, amax)) = random_motions(&mut rng) else {
                continue;
            };
            let pair = pair_of(&e, &d, &amax);
            let dof = e.len();
            let y = 10f64.powf(rng.gen_range(0.0..3.0));
            let x_cap = 10f64.powf(rng.gen_range(0.0..3.0));
            let admissible = |x: f64| (0..dof).all(|j| pair.joint_admissible(j, y, x));
            let x_lo = y * pair.length_ratio / MAX_SPEED_RATIO;
            let x_hi = x_cap.min(y * pair.length_ratio * MAX_SPEED_RATIO);
            let mut candidates = vec![x_lo, x_hi];
            for j in 0..dof {
                for sign in [1.0, -1.0] {
                    let (a, b, c) = (
                        2.0 * y * d[j],
                        -(2.0 * e[j] * y * y + sign * amax[j]),
                        -sign * amax[j] * y,
                    );
                    candidates.extend(quadratic_roots(a, b, c).into_iter().flatten());
                }
            }
            let best = candidates
                .into_iter()
                .filter(|x| *x > 0.0 && (x_lo..=x_hi).contains(x) && admissible(*x))
                .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
            assert_eq!(pair.largest_rate(y, x_cap), best, "case {case}");
            match best {
                Some(x) if x == x_hi => at_cap += 1,
                Some(_) => below_cap += 1,
                None => none += 1,
            }
        }
        assert!(
            at_cap > 1000 && below_cap > 1000 && none > 1000,
            "{at_cap} at the cap, {below_cap} below, {none} none"
        );
    }
}
