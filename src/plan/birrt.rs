//! Bi-RRT (RRT-Connect, Kuffner & LaValle 2000), the paper's Algorithm 2.
//!
//! Algorithm 2 as printed puts `SWAP(T_a, T_b)` after `return true`, inside the success
//! branch, where it can never run; what it means (and what this does) is the standard
//! RRT-Connect: extend one tree toward the sample, greedily connect the other tree to the
//! new node, then swap the trees' roles every iteration.
//!
//! Line 4 of Algorithm 2 grows `T_a` by `Connect` too (Kuffner and LaValle's ConCon); this
//! extends it by one step (ExtCon): greedy branches toward random samples are validated and
//! then mostly unused, so ConCon costs more work per plan.
//!
//! In task space the trees' nodes are poses with their IK solutions, and the two trees can
//! grow on different IK branches; the connection then lands on the other tree's node
//! through a straight joint segment (`Motion::edge_onto`) instead of being trapped there.
//!
//! Tree edges are proven lazily in task space (`BiRrtConfig::lazy_edges`): an extension is
//! checked at its end and middle, where nearly every colliding one fails, and the
//! conservative advancement that proves the rest waits until a path keeps the edge: most tree
//! edges are replaced by the shortcut and never need it (`simplify::shortcut` proves the ones
//! it keeps, and a kept edge that collides sends the search back, eagerly).

use std::time::{Duration, Instant};

use rand::Rng;

use super::motion::Motion;
use super::space::{State, Target};
use crate::robot::MAX_DOF;

/// Planner limits (the paper: 500 nodes, goal bias 0.05).
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct BiRrtConfig {
    /// Max nodes in the two trees together.
    pub max_nodes: usize,
    /// Max main-loop iterations of one attempt: a deterministic bound on the work (the time
    /// limit is only a safety net, since hitting it makes the outcome depend on the machine).
    pub max_iterations: u64,
    pub time_limit: Duration,
    /// Probability of sampling the other tree's root.
    pub goal_bias: f64,
    /// Max metric distance of one extension (normalised metric).
    pub range: f64,
    /// Check tree edges at their end and middle only, leaving the rest of their proof to
    /// the edges a path keeps (module doc).
    pub lazy_edges: bool,
}

impl Default for BiRrtConfig {
    fn default() -> Self {
        BiRrtConfig {
            max_nodes: 500,
            max_iterations: 5_000,
            time_limit: Duration::from_secs(30),
            goal_bias: 0.05,
            range: 0.08,
            lazy_edges: true,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    state: State,
    parent: u32,
    /// Joint waypoints of the edge from the parent (range into `Tree::edges`).
    edge_start: u32,
    edge_len: u32,
}

#[derive(Default)]
struct Tree {
    nodes: Vec<Node>,
    edges: Vec<[f64; MAX_DOF]>,
}

impl Tree {
    fn rooted(s: State) -> Tree {
        Tree {
            nodes: vec![Node {
                state: s,
                parent: u32::MAX,
                edge_start: 0,
                edge_len: 0,
            }],
            edges: Vec::new(),
        }
    }

    /// Joint path from the root to node `i` (root first) and where each tree vertex on it
    /// sits in that path.
    fn path_to(&self, mut i: usize) -> (Vec<[f64; MAX_DOF]>, Vec<usize>) {
        let mut rev: Vec<[f64; MAX_DOF]> = Vec::new();
        let mut marks = Vec::new();
        loop {
            let n = &self.nodes[i];
            // The node's own configuration is the next one pushed (its edge's last waypoint).
            marks.push(rev.len());
            if n.parent == u32::MAX {
                rev.push(n.state.q);
                break;
            }
            let e = &self.edges[n.edge_start as usize..(n.edge_start + n.edge_len) as usize];
            rev.extend(e.iter().rev());
            i = n.parent as usize;
        }
        let len = rev.len();
        rev.reverse();
        let positions = marks.iter().rev().map(|m| len - 1 - m).collect();
        (rev, positions)
    }

    /// States (tree vertices) from the root to node `i`.
    fn states_to(&self, mut i: usize) -> Vec<State> {
        let mut rev = vec![self.nodes[i].state];
        while self.nodes[i].parent != u32::MAX {
            i = self.nodes[i].parent as usize;
            rev.push(self.nodes[i].state);
        }
        rev.reverse();
        rev
    }
}

enum Extend {
    Trapped,
    Advanced(usize),
    Reached(usize),
}

/// A Bi-RRT solution.
pub struct BiRrtResult {
    /// Dense joint path from the start root to the goal root (every edge's waypoints).
    pub joint_path: Vec<[f64; MAX_DOF]>,
    /// The tree vertices along the path, start to goal.
    pub vertices: Vec<State>,
    /// Where each vertex sits in `joint_path`.
    pub vertex_path_index: Vec<usize>,
    pub stats: BiRrtStats,
    /// Swing-gripper positions of the start and the goal tree's edges (base frame), for
    /// recording (`[parent, child]` pairs).
    pub tree_edges: [Vec<[nalgebra::Vector3<f64>; 2]>; 2],
}

/// The paper's Table 1 counters.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub struct BiRrtStats {
    pub iterations: u64,
    pub tree_nodes: u64,
    /// The largest start and goal trees grown (nodes): a tree that stays at a few nodes while
    /// the other fills the limit has its root hemmed in.
    pub largest_trees: [u64; 2],
    pub sampling_time_s: f64,
    pub nearest_time_s: f64,
}

/// Why the planner stopped without a path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BiRrtFailure {
    NodeLimit,
    IterationLimit,
    TimeLimit,
}

struct Grower<'m, 'a> {
    motion: &'m mut Motion<'a>,
    cfg: BiRrtConfig,
    scratch: Vec<[f64; MAX_DOF]>,
    nearest_time: Duration,
}

impl Grower<'_, '_> {
    fn nearest(&mut self, tree: &Tree, t: &Target) -> usize {
        let t0 = Instant::now();
        let space = &self.motion.space;
        let mut best = (f64::INFINITY, 0);
        for (i, n) in tree.nodes.iter().enumerate() {
            let d = space.distance(&n.state, t);
            if d < best.0 {
                best = (d, i);
            }
        }
        self.nearest_time += t0.elapsed();
        best.1
    }

    /// One RRT extension of `tree` toward `t`. `exact`: the other tree's node that reaching
    /// `t` must land on, joints included (connecting the trees).
    fn extend(&mut self, tree: &mut Tree, t: &Target, exact: Option<&State>) -> Extend {
        let near = self.nearest(tree, t);
        let from = tree.nodes[near].state;
        let d = self.motion.space.distance(&from, t);
        let reach = d <= self.cfg.range;
        let goal = if reach {
            *t
        } else {
            self.motion.space.interpolate(&from, t, self.cfg.range / d)
        };
        self.scratch.clear();
        // A tree edge is checked at its end and middle; the rest of its proof waits until a
        // path keeps it (module doc).
        let scratch = &mut self.scratch;
        let edge = self
            .motion
            .with_edge_probes(u32::from(self.cfg.lazy_edges), |m| match exact {
                Some(e) if reach => m.edge_onto(&from, e, scratch),
                _ => m.edge(&from, &goal, scratch),
            });
        let Some(st) = edge else {
            return Extend::Trapped;
        };
        let edge_start = tree.edges.len() as u32;
        tree.edges.extend_from_slice(&self.scratch);
        tree.nodes.push(Node {
            state: st,
            parent: near as u32,
            edge_start,
            edge_len: self.scratch.len() as u32,
        });
        let i = tree.nodes.len() - 1;
        if reach {
            Extend::Reached(i)
        } else {
            Extend::Advanced(i)
        }
    }

    /// Connect (RRT-Connect): extends `tb` toward `ta`'s node `ia` until it reaches it (its
    /// node on `ia`, returned) or is trapped, within the node limit.
    fn connect(&mut self, ta: &Tree, tb: &mut Tree, ia: usize) -> Option<usize> {
        let target_state = ta.nodes[ia].state;
        let target = self.motion.space.target_of(&target_state);
        while ta.nodes.len() + tb.nodes.len() < self.cfg.max_nodes {
            match self.extend(tb, &target, Some(&target_state)) {
                Extend::Trapped => return None,
                Extend::Advanced(_) => continue,
                Extend::Reached(ib) => return Some(ib),
            }
        }
        None
    }
}

/// Grows trees from `start` and `goal` until they connect.
pub fn plan<R: Rng>(
    motion: &mut Motion<'_>,
    start: State,
    goal: State,
    cfg: &BiRrtConfig,
    rng: &mut R,
) -> Result<BiRrtResult, (BiRrtFailure, BiRrtStats)> {
    let t0 = Instant::now();
    let mut g = Grower {
        motion,
        cfg: *cfg,
        scratch: Vec::new(),
        nearest_time: Duration::ZERO,
    };
    if let Some(result) = straight_edge(&mut g, start, goal) {
        return Ok(result);
    }
    let mut trees = [Tree::rooted(start), Tree::rooted(goal)];
    // `a` is the index of the tree extended toward the sample this iteration.
    let mut a = 0usize;
    let mut stats = BiRrtStats::default();
    let mut sampling = Duration::ZERO;
    loop {
        record(&trees, g.nearest_time, sampling, &mut stats);
        let nodes = stats.tree_nodes as usize;
        if nodes >= cfg.max_nodes {
            return Err((BiRrtFailure::NodeLimit, stats));
        }
        if stats.iterations >= cfg.max_iterations {
            return Err((BiRrtFailure::IterationLimit, stats));
        }
        if t0.elapsed() > cfg.time_limit {
            return Err((BiRrtFailure::TimeLimit, stats));
        }
        stats.iterations += 1;
        let ts = Instant::now();
        let sample = if rng.gen_bool(cfg.goal_bias) {
            g.motion.space.target_of(&trees[1 - a].nodes[0].state)
        } else {
            g.motion.space.sample(rng)
        };
        sampling += ts.elapsed();
        let [t0_, t1_] = &mut trees;
        let (ta, tb) = if a == 0 { (t0_, t1_) } else { (t1_, t0_) };
        if let Extend::Advanced(ia) | Extend::Reached(ia) = g.extend(ta, &sample, None)
            && let Some(ib) = g.connect(ta, tb, ia)
        {
            let (is, ig) = if a == 0 { (ia, ib) } else { (ib, ia) };
            record(&trees, g.nearest_time, sampling, &mut stats);
            return Ok(join(&trees[0], &trees[1], is, ig, stats));
        }
        a = 1 - a;
    }
}

/// The straight edge between the roots, tried first: where it is free no tree is grown, and
/// the path is the one the shortcut would have reduced any tree path to. Where it is not, it
/// usually fails at its end or middle check, cheaply.
fn straight_edge(g: &mut Grower<'_, '_>, start: State, goal: State) -> Option<BiRrtResult> {
    let reached = g.motion.edge_onto(&start, &goal, &mut g.scratch)?;
    let mut joint_path = vec![start.q];
    joint_path.extend_from_slice(&g.scratch);
    let stats = BiRrtStats {
        tree_nodes: 2,
        largest_trees: [1, 1],
        ..BiRrtStats::default()
    };
    Some(BiRrtResult {
        vertex_path_index: vec![0, joint_path.len() - 1],
        joint_path,
        vertices: vec![start, reached],
        stats,
        tree_edges: [vec![[start.p, goal.p]], Vec::new()],
    })
}

/// The trees' sizes and the time split so far into `stats`.
fn record(trees: &[Tree; 2], nearest: Duration, sampling: Duration, stats: &mut BiRrtStats) {
    stats.tree_nodes = (trees[0].nodes.len() + trees[1].nodes.len()) as u64;
    stats.largest_trees = trees.each_ref().map(|t| t.nodes.len() as u64);
    stats.nearest_time_s = nearest.as_secs_f64();
    stats.sampling_time_s = sampling.as_secs_f64();
}

/// The path from the start tree's root through its node `is`, joined to the goal tree's
/// node `ig`, to the goal tree's root.
fn join(
    start_tree: &Tree,
    goal_tree: &Tree,
    is: usize,
    ig: usize,
    stats: BiRrtStats,
) -> BiRrtResult {
    let (mut joint_path, mut vertex_path_index) = start_tree.path_to(is);
    let (mut back, back_index) = goal_tree.path_to(ig);
    back.reverse();
    let offset = joint_path.len() - 1;
    let last = back.len() - 1;
    vertex_path_index.extend(back_index.iter().rev().skip(1).map(|k| offset + last - k));
    joint_path.extend(back.into_iter().skip(1));
    let mut vertices = start_tree.states_to(is);
    let mut vb = goal_tree.states_to(ig);
    vb.reverse();
    vertices.extend(vb.into_iter().skip(1));
    let edges_of = |t: &Tree| -> Vec<[nalgebra::Vector3<f64>; 2]> {
        t.nodes
            .iter()
            .skip(1)
            .map(|n| [t.nodes[n.parent as usize].state.p, n.state.p])
            .collect()
    };
    let tree_edges = [edges_of(start_tree), edges_of(goal_tree)];
    debug_assert_eq!(vertex_path_index.len(), vertices.len());
    BiRrtResult {
        joint_path,
        vertex_path_index,
        vertices,
        stats,
        tree_edges,
    }
}
