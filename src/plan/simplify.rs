//! Path simplification (the paper's Fig. 6): a linear shortcut of the piecewise-linear
//! Bi-RRT path, then a rational cubic B-spline through the shortcut vertices (positions),
//! orientations interpolated per polyline edge. The curve is re-validated at the planning
//! resolution; where it is invalid, the weights of the nearby vertices are raised so the
//! curve moves toward the (valid) polyline, which it reaches in the limit — after a bounded
//! number of rounds the shortcut polyline itself is used.

use super::motion::Motion;
use super::space::{Space, SpaceKind, State, Target};
use super::spline::RationalCubicBSpline;
use crate::robot::{MAX_DOF, RobotKind};

/// Weight rounds before falling back to the polyline.
const MAX_WEIGHT_ROUNDS: usize = 6;
const WEIGHT_FACTOR: f64 = 8.0;

/// A shortcut path: vertices, the executed joint polyline through them, and the swing
/// gripper's arc along it (m, `Realizer::tip_arc`, from the edges' arcs as they were measured).
pub struct Shortcut {
    pub vertices: Vec<State>,
    pub joint_path: Vec<[f64; MAX_DOF]>,
    pub arc_m: f64,
}

/// Greedy shortcut: from each kept vertex, jump to the farthest later vertex reachable by a
/// valid straight edge (in the planning space) that lands on the same joints and does not
/// swing the gripper farther than the path it replaces (by the executed arc: an edge that
/// falls back to a joint segment can be short between its ends yet swing the gripper
/// metres). Where no shortcut exists, the tree edge (`joint_path` between the two vertices,
/// found by `vertex_path_index`) is kept as it is, proven free first where the search left it
/// unproven (`Motion::with_edge_probes`); `None` when such an edge collides. With `probes` > 0
/// the candidates are only probed (`Motion::with_edge_probes`), not proven: the caller proves the
/// polyline where it keeps it. `arc` is `motion.realizer.tip_arc_cumulative(joint_path)`.
/// `ends_refuted`: the straight edge from the first to the last vertex is known to fail, so it
/// is not tried again.
pub fn shortcut(
    motion: &mut Motion<'_>,
    vertices: &[State],
    joint_path: &[[f64; MAX_DOF]],
    vertex_path_index: &[usize],
    arc: &[f64],
    ends_refuted: bool,
    probes: u32,
) -> Option<Shortcut> {
    let mut kept = vec![vertices[0]];
    let mut out = vec![vertices[0].q];
    let mut i = 0;
    let mut buf = Vec::new();
    let mut arc_m = 0.0;
    while i + 1 < vertices.len() {
        let mut found = None;
        for j in (i + 2..vertices.len()).rev() {
            if ends_refuted && i == 0 && j + 1 == vertices.len() {
                continue;
            }
            let t = motion.space.target_of(&vertices[j]);
            let budget = arc[vertex_path_index[j]] - arc[vertex_path_index[i]] + 1e-9;
            // A joint-space edge's arc is known before its checks (6D joint space: a quarter
            // of the shortcut's checks went to edges that then swung too far).
            let joint_arc = match &t {
                Target::Joints(q) => Some(motion.joint_segment_arc(&vertices[i].q, q, &mut buf)),
                Target::Pose { .. } => None,
            };
            if joint_arc.is_some_and(|a| a > budget) {
                continue;
            }
            buf.clear();
            buf.push(vertices[i].q);
            let reached = motion.with_edge_probes(probes, |m| m.edge(&vertices[i], &t, &mut buf));
            if let Some(st) = reached
                && same_q(&st.q, &vertices[j].q, motion.space.dof)
            {
                let edge_arc = joint_arc.unwrap_or_else(|| motion.realizer.tip_arc(&buf));
                if edge_arc <= budget {
                    found = Some((j, edge_arc));
                    break;
                }
            }
        }
        let next = match found {
            Some((j, edge_arc)) => {
                out.extend_from_slice(&buf[1..]);
                arc_m += edge_arc;
                j
            }
            None => {
                let (a, b) = (vertex_path_index[i], vertex_path_index[i + 1]);
                if !motion.prove_polyline(&joint_path[a..=b]) {
                    return None;
                }
                out.extend_from_slice(&joint_path[a + 1..=b]);
                arc_m += arc[b] - arc[a];
                i + 1
            }
        };
        if let Some(l) = out.last_mut() {
            *l = vertices[next].q;
        }
        kept.push(vertices[next]);
        i = next;
    }
    Some(Shortcut {
        vertices: kept,
        joint_path: out,
        arc_m,
    })
}

fn same_q(a: &[f64; MAX_DOF], b: &[f64; MAX_DOF], dof: usize) -> bool {
    (0..dof).all(|k| (a[k] - b[k]).abs() <= 1e-6)
}

/// The number of pieces the spline is validated in: the shortcut's length and turn at the
/// planning resolution, like every edge, and at least 8.
fn spline_pieces(motion: &Motion<'_>, sc: &Shortcut) -> usize {
    let length: f64 = sc
        .vertices
        .windows(2)
        .map(|w| (w[1].p - w[0].p).norm())
        .sum();
    let angle: f64 = sc
        .vertices
        .windows(2)
        .map(|w| w[0].rot.angle_to(&w[1].rot))
        .sum();
    (length / motion.cfg.task_step)
        .max(angle / motion.cfg.angle_step)
        .ceil()
        .max(8.0) as usize
}

/// The B-spline smoothing of a task-space shortcut; `None` when the spline cannot be made
/// valid (the caller keeps the polyline). Joint space paths are not splined (shortcut only).
pub fn smooth(motion: &mut Motion<'_>, sc: &Shortcut) -> Option<Vec<[f64; MAX_DOF]>> {
    if motion.space.kind != SpaceKind::Task || sc.vertices.len() < 3 {
        return None;
    }
    let positions: Vec<_> = sc.vertices.iter().map(|v| v.p).collect();
    let mut spline = RationalCubicBSpline::new(&positions).ok()?;
    let n = spline_pieces(motion, sc);
    let start = sc.vertices[0];
    let goal = *sc.vertices.last()?;
    let mut targets = Vec::with_capacity(n);
    let mut previous: Vec<Target> = Vec::with_capacity(n);
    // After each piece's IK in the last round: the length of `buf` and the state.
    let mut validated: Vec<(usize, State)> = Vec::with_capacity(n);
    let mut buf = vec![start.q];
    let mut last_failure = None;
    for _round in 0..MAX_WEIGHT_ROUNDS {
        std::mem::swap(&mut previous, &mut targets);
        spline_targets(&motion.space, &spline, sc, n, &mut targets);
        // Raised weights move the curve only near them (a B-spline's local support): the
        // pieces before the first changed target are the same edges from the same states as
        // in the last round, so their IK is kept, not repeated.
        let same = targets
            .iter()
            .zip(&previous)
            .take_while(|(a, b)| a == b)
            .count();
        validated.truncate(same);
        let mut prev = match validated.last() {
            Some(&(len, st)) => {
                buf.truncate(len);
                st
            }
            None => {
                buf.truncate(1);
                start
            }
        };
        // Every piece's IK waypoints first, then one conservative advancement along all of
        // them, the checks spaced by clearance along the whole curve instead of at least one
        // per piece. A pose on the curve that IK cannot reach at all (a piece that cannot
        // even fall back to a joint segment) ends the smoothing without a check: raised
        // weights pull the curve toward the polyline, whose edge there is then usually a
        // joint-space fallback, unreachable along the line too; such a spline is rarely
        // made valid by later rounds.
        for t in targets.iter().skip(validated.len()) {
            prev = motion.edge_waypoints(&prev, t, &mut buf)?;
            validated.push((buf.len(), prev));
        }
        // Piece k holds the segments from its first waypoint's predecessor on.
        let failed = motion
            .chain_free(&buf)
            .err()
            .map(|segment| validated.partition_point(|(len, _)| len - 1 <= segment));
        match failed {
            None if same_q(&prev.q, &goal.q, motion.space.dof) => {
                if let Some(l) = buf.last_mut() {
                    *l = goal.q;
                }
                return Some(buf);
            }
            None => return None,
            // The raised weights did not move the failure: it is not the curve's distance
            // from the polyline (typically the IK branch, where the polyline's edge was a
            // joint-space fallback), which another round rarely cures.
            Some(k) if last_failure == Some(k) => return None,
            Some(k) => {
                last_failure = Some(k);
                raise_weights(&mut spline, sc.vertices.len(), (k + 1) as f64 / n as f64)?;
            }
        }
    }
    None
}

/// The `n` targets along the spline, `u = k/n` for `k = 1..=n` (the last is the shortcut's
/// goal itself), into `targets`: the curve's position, and the orientation interpolated
/// between the two vertices of its segment (a 5D target leaves its frame to eq. 13).
fn spline_targets(
    space: &Space,
    spline: &RationalCubicBSpline,
    sc: &Shortcut,
    n: usize,
    targets: &mut Vec<Target>,
) {
    targets.clear();
    let last = sc.vertices.len() - 1;
    for k in 1..n {
        let u = k as f64 / n as f64;
        let p = spline.evaluate(u);
        let (seg, s) = spline.segment_at(u);
        let (a, b) = (&sc.vertices[seg], &sc.vertices[(seg + 1).min(last)]);
        let orient = space.interpolate(a, &space.target_of(b), s);
        let t = match orient {
            Target::Pose { n, rot, .. } => match space.robot_kind {
                RobotKind::Climbot6D => Target::Pose { p, n, rot },
                RobotKind::Climbot5D => Target::Pose { p, n, rot: None },
            },
            j => j,
        };
        targets.push(t);
    }
    targets.push(space.target_of(&sc.vertices[last]));
}

/// Raises the weights of the vertices that shape the curve at parameter `u` by
/// `WEIGHT_FACTOR`, pulling it toward the polyline there; `None` if a weight is refused.
fn raise_weights(spline: &mut RationalCubicBSpline, vertices: usize, u: f64) -> Option<()> {
    let (seg, _) = spline.segment_at(u);
    for v in seg.saturating_sub(1)..=(seg + 2).min(vertices - 1) {
        let w = spline.weight(v).unwrap_or(1.0) * WEIGHT_FACTOR;
        spline.set_weight(v, w).ok()?;
    }
    Some(())
}
