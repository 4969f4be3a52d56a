//! The fewest-move route: A* over climbing states with lazily evaluated moves (LazySP:
//! Dellin and Srinivasa, ICAPS 2016).
//!
//! A state is the two grasps held and the robot's configuration. A move keeps one gripper
//! as the base and places the other on a grasp in the base's reach; its full evaluation is
//! the single-step plan a climb would make there (`plan::climb::plan_step_in_either_space`:
//! from the state's configuration, with the RNG stream of the move's place in the route),
//! which ends in a known configuration or fails. Before a move is planned, the search knows
//! only its cheap tests — the new grasp lies in the base's workspace sphere (eq. 8–12) and
//! has a collision-free IK solution from the base — and assumes it plans, into a *predicted*
//! state whose configuration is unknown (every move out of a predicted state is unplanned).
//!
//! The optimistic graph has every planned move with its outcome and every unplanned move
//! that passes the cheap tests, with the straight distance between the grasps as its swing.
//! A* finds its best route (fewest moves, then shortest swing); the route's moves are planned
//! in order until one fails; a failed move leaves the graph, and A* runs again, until its
//! best route consists of moves planned before that pass.
//!
//! Why that route has the fewest moves among routes whose steps plan (and, among those, the
//! shortest swing): the cheap tests are necessary for a move to plan (a target outside the
//! sphere has no IK solution, and a step whose target has no collision-free IK solution
//! fails), and the straight distance is no longer than any swing between the two grasps.
//! Take any route R whose steps all plan. Follow it in the optimistic graph: its moves that
//! were planned lead to the same states as in R; from its first unplanned move on, the
//! graph has the same moves into predicted states, since the cheap tests do not depend on
//! the configuration. So the optimistic graph holds a route with R's moves and no longer
//! swing, and A*'s best (the heuristic is admissible) is at least as good as R. The route
//! returned is planned through, so it is such an R itself: it is the best.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap, HashSet};
use std::time::Instant;

use nalgebra::Point3;

use super::grasps::{Grasps, ReachSphere, distance_to_pole_range};
use super::hops::{Hops, Region};
use super::{Goal, Move, NoRoute, Problem, Route, RouteStats};
use crate::collision::Checker;
use crate::plan::climb::{Warnings, plan_step_in_either_space};
use crate::plan::{StepPlan, StepRequest};
use crate::world::{Gripper, World};

/// The robot's configuration in a state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Config {
    /// The start: the first move's planner chooses among the IK solutions, as a climb's does.
    Start,
    /// Reached by planned moves: configuration `q` (an interned joint vector) after `depth`
    /// moves (a move's RNG stream is its place in the route).
    Known { q: u32, depth: u32 },
    /// Reached through an unplanned move.
    Predicted,
}

/// A climbing state: the grasps held by g1 and g2, and the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
struct State {
    held: [u32; 2],
    config: Config,
}

/// A move out of a state: the gripper that swings and the grasp it goes to.
type MoveKey = (State, Gripper, u32);

/// What planning a move gave.
enum Outcome {
    Failed,
    Planned {
        end: u32,
        swing_m: f64,
        plan: Box<StepPlan>,
    },
}

/// Fewest moves, then the shortest swing (m).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cost(usize, f64);

/// An open entry of A*.
struct Open {
    f: Cost,
    g: Cost,
    seq: u64,
    state: State,
    /// Index into the pass's closed list of the state it came from, and the move.
    came: Option<(usize, Gripper, u32)>,
    /// The cheap tests this entry's move still needs: base gripper, base grasp, target.
    check: Option<(Gripper, u32, u32)>,
}

impl PartialEq for Open {
    fn eq(&self, o: &Open) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Open {}
impl PartialOrd for Open {
    fn partial_cmp(&self, o: &Open) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Open {
    /// Reversed for the max-heap: the fewest moves estimated first, then the deepest, then
    /// the shortest swing estimated, then the oldest.
    fn cmp(&self, o: &Open) -> Ordering {
        o.f.0
            .cmp(&self.f.0)
            .then(self.g.0.cmp(&o.g.0))
            .then(o.f.1.total_cmp(&self.f.1))
            .then(o.seq.cmp(&self.seq))
    }
}

/// How moves are evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Cheap tests first, plans only along A*'s best route.
    Lazy,
    /// The reference: breadth first in moves without a heuristic, every move out of every
    /// state expanded that passes the cheap tests (necessary conditions) planned at once;
    /// the first goal state planned ends it.
    Exhaustive,
}

/// What the search reports as it goes (the command line's progress).
pub trait Observer {
    fn progress(&mut self, _stats: &RouteStats, _best_moves: Option<usize>) {}
}

impl Observer for () {}

pub struct Search<'a> {
    p: &'a Problem<'a>,
    pub grasps: Grasps,
    /// The world with the three footholds of the move being planned.
    work: World,
    reach: [ReachSphere; 2],
    span: f64,
    in_reach: HashMap<(Gripper, u32), std::rc::Rc<Vec<u32>>>,
    cheap: HashMap<(Gripper, u32, u32), bool>,
    checkers: HashMap<(Gripper, u32), Checker>,
    outcomes: HashMap<MoveKey, Outcome>,
    configs: Vec<Vec<f64>>,
    config_ids: HashMap<Vec<u64>, u32>,
    start: State,
    pub stats: RouteStats,
    /// The state expanded nearest the goal: its distance (m) and the pole of that grasp.
    nearest: Option<(f64, usize)>,
    /// Why the last move planned in vain failed.
    last_failure: Option<String>,
    /// The hop estimate (`hops`), where computed.
    hops: Option<Hops>,
}

/// The hop region: grasps within the start's distance to the goal plus this many spans.
const HOP_REGION_SPANS: f64 = 2.0;

/// Relaxed grasps beyond which the hop estimate is not computed (it makes them all).
const MAX_HOP_GRASPS: usize = 250_000;

/// Checkers kept at once (each holds its base's filtered poles).
const MAX_CHECKERS: usize = 512;

fn gi(g: Gripper) -> usize {
    match g {
        Gripper::G1 => 0,
        Gripper::G2 => 1,
    }
}

impl<'a> Search<'a> {
    /// The search on `p`, its start and goal checked by the caller (`route::check`).
    pub fn new(p: &'a Problem<'a>, grasps: Grasps, start: [u32; 2]) -> Search<'a> {
        let mut work = p.world.clone();
        work.footholds.clear();
        work.steps.clear();
        work.climbs.clear();
        work.text.clear();
        let reach = [Gripper::G1, Gripper::G2].map(|g| ReachSphere::of(p.robot, g));
        let mut grasps = grasps;
        let span = reach[0].span().max(reach[1].span());
        let goal = p.goal;
        let world = p.world;
        let goal_distance = |x: &Point3<f64>| distance_to_goal(world, &goal, x);
        let start_distance = start
            .iter()
            .map(|&g| goal_distance(&grasps.list[g as usize].point()))
            .fold(f64::INFINITY, f64::min);
        let radius = start_distance + HOP_REGION_SPANS * span;
        let hops = Hops::build(
            &mut grasps,
            world,
            &reach,
            &Region {
                within: &|x| goal_distance(x) <= radius,
                is_goal: &|x| is_goal_grasp(&goal, x),
                cap: (radius / span).ceil() as usize + 1,
                limit: MAX_HOP_GRASPS,
            },
        );
        Search {
            hops,
            span,
            reach,
            p,
            grasps,
            work,
            in_reach: HashMap::new(),
            cheap: HashMap::new(),
            checkers: HashMap::new(),
            outcomes: HashMap::new(),
            configs: Vec::new(),
            config_ids: HashMap::new(),
            start: State {
                held: start,
                config: Config::Start,
            },
            stats: RouteStats::default(),
            nearest: None,
            last_failure: None,
        }
    }

    /// The route, or why there is none.
    pub fn run(&mut self, mode: Mode, observer: &mut dyn Observer) -> Result<Route, NoRoute> {
        let t0 = Instant::now();
        loop {
            self.stats.passes += 1;
            let moves = self.best_route(mode)?;
            observer.progress(&self.stats, Some(moves.len()));
            let mut state = self.start;
            let mut planned_before = true;
            let mut failed = false;
            for &(swing, target) in &moves {
                let key = (state, swing, target);
                if !self.outcomes.contains_key(&key) {
                    planned_before = false;
                    self.evaluate(key);
                    observer.progress(&self.stats, Some(moves.len()));
                }
                match self.successor(key) {
                    Some(next) => state = next,
                    None => {
                        failed = true;
                        break;
                    }
                }
            }
            if !failed && planned_before {
                self.stats.planning_time_s = t0.elapsed().as_secs_f64();
                return Ok(self.route(&moves));
            }
        }
    }

    /// Whether a gripper holds the goal at the start.
    pub fn holds_goal_at_start(&self) -> bool {
        self.holds_goal(&self.start)
    }

    /// `Some(which grippers)` where no move out of the start passes the cheap tests.
    pub fn hemmed_in(&mut self) -> Option<String> {
        let start = self.start;
        let mut bases = Vec::new();
        for swing in [Gripper::G1, Gripper::G2] {
            let base = swing.other();
            if self.p.first_base.is_some_and(|b| b != base) {
                continue;
            }
            let b = start.held[gi(base)];
            let s = start.held[gi(swing)];
            let targets = self.targets(base, b);
            if targets.iter().any(|&c| c != s && self.cheap_ok(base, b, c)) {
                return None;
            }
            bases.push(format!("{} (base {})", swing.name(), base.name()));
        }
        Some(bases.join(" or "))
    }

    /// The planned successor of a move (`None`: not planned, or failed).
    fn successor(&self, (state, swing, target): MoveKey) -> Option<State> {
        let Some(Outcome::Planned { end, .. }) = self.outcomes.get(&(state, swing, target)) else {
            return None;
        };
        let mut held = state.held;
        held[gi(swing)] = target;
        Some(State {
            held,
            config: Config::Known {
                q: *end,
                depth: depth(state) + 1,
            },
        })
    }

    /// One A* pass over the optimistic graph: the moves of its best route to the goal.
    fn best_route(&mut self, mode: Mode) -> Result<Vec<(Gripper, u32)>, NoRoute> {
        let mut open = BinaryHeap::new();
        let mut closed: HashSet<State> = HashSet::new();
        let mut trail: Vec<Option<(usize, Gripper, u32)>> = Vec::new();
        let mut seq = 0u64;
        let h0 = self.heuristic(&self.start, mode);
        open.push(Open {
            f: h0,
            g: Cost(0, 0.0),
            seq,
            state: self.start,
            came: None,
            check: None,
        });
        let mut expanded_this_pass = 0usize;
        while let Some(e) = open.pop() {
            if closed.contains(&e.state) {
                continue;
            }
            if let Some((base, b, c)) = e.check
                && !self.cheap_ok(base, b, c)
            {
                continue;
            }
            closed.insert(e.state);
            trail.push(e.came);
            let here = trail.len() - 1;
            self.stats.states_expanded += 1;
            expanded_this_pass += 1;
            self.note_nearest(&e.state);
            if self.holds_goal(&e.state) {
                return Ok(moves_to(&trail, here, None));
            }
            if expanded_this_pass >= self.p.max_states {
                return Err(self.exhausted(true, expanded_this_pass));
            }
            for (state, g, check, mv) in self.expand(&e.state, e.g, mode) {
                // Breadth first in moves, the first goal state planned has the fewest.
                if mode == Mode::Exhaustive && self.holds_goal(&state) {
                    return Ok(moves_to(&trail, here, Some(mv)));
                }
                let h = self.heuristic(&state, mode);
                let f = Cost(g.0 + h.0, g.1 + h.1);
                if f.0 > self.p.max_moves {
                    continue;
                }
                seq += 1;
                open.push(Open {
                    f,
                    g,
                    seq,
                    state,
                    came: Some((here, mv.0, mv.1)),
                    check,
                });
            }
        }
        Err(self.exhausted(false, expanded_this_pass))
    }

    /// The moves out of `state` in the optimistic graph: successor, cost so far, the cheap
    /// tests still due, and the move.
    #[allow(clippy::type_complexity)]
    fn expand(
        &mut self,
        state: &State,
        g: Cost,
        mode: Mode,
    ) -> Vec<(State, Cost, Option<(Gripper, u32, u32)>, (Gripper, u32))> {
        let mut out = Vec::new();
        for swing in [Gripper::G1, Gripper::G2] {
            let base = swing.other();
            if state.config == Config::Start && self.p.first_base.is_some_and(|b| b != base) {
                continue;
            }
            let (b, s) = (state.held[gi(base)], state.held[gi(swing)]);
            for &c in self.targets(base, b).iter() {
                if c == s {
                    continue;
                }
                let mut held = state.held;
                held[gi(swing)] = c;
                let key = (*state, swing, c);
                if mode == Mode::Exhaustive {
                    if !self.cheap_ok(base, b, c) {
                        continue;
                    }
                    self.evaluate(key);
                }
                let planned = match (state.config, self.outcomes.get(&key)) {
                    (Config::Predicted, _) => None,
                    (_, Some(Outcome::Failed)) => continue,
                    (_, Some(Outcome::Planned { end, .. })) => Some(*end),
                    (_, None) => None,
                };
                let mv = (swing, c);
                let chord = self.grasps.distance(s, c);
                match planned {
                    Some(end) => {
                        let next = State {
                            held,
                            config: Config::Known {
                                q: end,
                                depth: depth(*state) + 1,
                            },
                        };
                        out.push((next, Cost(g.0 + 1, g.1 + chord), None, mv));
                    }
                    None => {
                        let next = State {
                            held,
                            config: Config::Predicted,
                        };
                        out.push((next, Cost(g.0 + 1, g.1 + chord), Some((base, b, c)), mv));
                    }
                }
            }
        }
        out
    }

    /// The grasps in the reach sphere of `base` holding `b` (made and cached once).
    fn targets(&mut self, base: Gripper, b: u32) -> std::rc::Rc<Vec<u32>> {
        if let Some(t) = self.in_reach.get(&(base, b)) {
            return t.clone();
        }
        let t = std::rc::Rc::new(self.grasps.in_reach(self.p.world, b, &self.reach[gi(base)]));
        self.stats.reach_tests += t.len();
        self.in_reach.insert((base, b), t.clone());
        t
    }

    /// The cheap tests of a move: grasp `c` has a collision-free IK solution from `base`
    /// holding `b` (the reach sphere was applied when `c` was listed).
    fn cheap_ok(&mut self, base: Gripper, b: u32, c: u32) -> bool {
        if let Some(&ok) = self.cheap.get(&(base, b, c)) {
            return ok;
        }
        self.stats.cheap_evaluations += 1;
        let robot = self.p.robot;
        let target =
            self.grasps.list[b as usize].frame.inverse() * self.grasps.list[c as usize].frame;
        let sols = robot.ik_all(base, &target);
        let ok = !sols.is_empty() && {
            if self.checkers.len() >= MAX_CHECKERS {
                self.checkers.clear();
            }
            let grasps = &self.grasps;
            let work = &mut self.work;
            let checker = self.checkers.entry((base, b)).or_insert_with(|| {
                work.footholds = vec![grasps.list[b as usize].to_foothold("base".into())];
                Checker::new(robot, work, base, 0, self.p.opts.margin)
            });
            sols.iter().any(|q| !checker.in_collision(robot, q))
        };
        self.cheap.insert((base, b, c), ok);
        ok
    }

    /// Plans the move `key` (once) and files its outcome.
    fn evaluate(&mut self, key: MoveKey) {
        if self.outcomes.contains_key(&key) {
            return;
        }
        let (state, swing, target) = key;
        let base = swing.other();
        let (b, s) = (state.held[gi(base)], state.held[gi(swing)]);
        let names = [b, s, target].map(|g| self.grasp_name(g));
        self.work.footholds = [b, s, target]
            .iter()
            .zip(names)
            .map(|(&g, name)| self.grasps.list[g as usize].to_foothold(name))
            .collect();
        let k = depth(state);
        let req = StepRequest {
            id: format!("move {}", k + 1),
            base,
            base_foothold: 0,
            from: 1,
            to: 2,
            start_q: match state.config {
                Config::Known { q, .. } => Some(self.configs[q as usize].clone()),
                _ => None,
            },
            avoid_goal_q: Vec::new(),
        };
        self.stats.full_evaluations += 1;
        let planned = plan_step_in_either_space(
            &self.work,
            self.p.robot,
            &req,
            &self.p.opts,
            self.p.seed,
            k as usize,
            &mut Warnings::default(),
        );
        let outcome = match planned {
            Ok(plan) => {
                let q = plan
                    .step
                    .samples
                    .last()
                    .map(|s| s.q.clone())
                    .unwrap_or_default();
                Outcome::Planned {
                    end: self.config_id(q),
                    swing_m: plan.step.stats.path_length_m,
                    plan: Box::new(plan),
                }
            }
            Err(e) => {
                self.stats.full_failed += 1;
                self.last_failure = Some(e.to_string());
                Outcome::Failed
            }
        };
        self.outcomes.insert(key, outcome);
    }

    fn config_id(&mut self, q: Vec<f64>) -> u32 {
        let bits: Vec<u64> = q.iter().map(|x| x.to_bits()).collect();
        if let Some(&id) = self.config_ids.get(&bits) {
            return id;
        }
        let id = self.configs.len() as u32;
        self.configs.push(q);
        self.config_ids.insert(bits, id);
        id
    }

    /// A grasp's name in messages: its world foothold's id, or member@t γ flip.
    pub fn grasp_name(&self, g: u32) -> String {
        let x = &self.grasps.list[g as usize];
        match x.foothold {
            Some(i) => self.p.world.footholds[i].id.clone(),
            None => format!(
                "{}@{:.3}/{:.0}°{}",
                self.p.world.poles[x.pole].id,
                x.t,
                x.gamma_deg,
                if x.flip { "/flip" } else { "" }
            ),
        }
    }

    /// Whether either gripper of `state` holds the goal.
    fn holds_goal(&self, state: &State) -> bool {
        state.held.iter().any(|&g| self.is_goal(g))
    }

    fn is_goal(&self, g: u32) -> bool {
        is_goal_grasp(&self.p.goal, &self.grasps.list[g as usize])
    }

    /// The distance from grasp `g` to the goal (m).
    fn goal_distance(&self, g: u32) -> f64 {
        distance_to_goal(
            self.p.world,
            &self.p.goal,
            &self.grasps.list[g as usize].point(),
        )
    }

    /// An admissible, consistent estimate of the cost to the goal: one move brings a grasp
    /// at most the span of the reach (the largest grasp-to-grasp distance) from the base, so
    /// at least ⌈d / span⌉ moves remain while the nearest grasp is d from the goal; and the
    /// swinging grasps must cover d between them. Zero for the exhaustive reference.
    fn heuristic(&self, state: &State, mode: Mode) -> Cost {
        if mode == Mode::Exhaustive || self.holds_goal(state) {
            return Cost(0, 0.0);
        }
        let d = state
            .held
            .iter()
            .map(|&g| self.goal_distance(g))
            .fold(f64::INFINITY, f64::min);
        let mut moves = ((d - 1e-9) / self.span).ceil().max(1.0) as usize;
        if let Some(hops) = &self.hops {
            let bound = |g: u32| {
                hops.bound(&self.grasps.list[g as usize])
                    .unwrap_or_else(|| {
                        ((self.goal_distance(g) - 1e-9) / self.span).ceil().max(0.0) as usize
                    })
            };
            let h = state.held.iter().map(|&g| bound(g)).min().unwrap_or(0);
            moves = moves.max(h);
        }
        Cost(moves, d)
    }

    fn note_nearest(&mut self, state: &State) {
        for &g in &state.held {
            let d = self.goal_distance(g);
            if self.nearest.is_none_or(|(n, _)| d < n) {
                self.nearest = Some((d, self.grasps.list[g as usize].pole));
            }
        }
    }

    /// Why a pass that expanded `expanded` states found no route: the state limit (`limit`)
    /// or every state within the move limit expanded.
    fn exhausted(&self, limit: bool, expanded: usize) -> NoRoute {
        let (d, pole) = self.nearest.unwrap_or((f64::INFINITY, 0));
        let nearest = (self.p.world.poles[pole].id.clone(), d);
        if limit {
            NoRoute::StateLimit {
                states: self.p.max_states,
                nearest,
            }
        } else {
            NoRoute::Exhausted {
                max_moves: self.p.max_moves,
                states: expanded,
                full_failed: self.stats.full_failed,
                nearest,
                last_failure: self.last_failure.as_ref().map_or(String::new(), |f| {
                    format!("; the last move that failed to plan: {f}")
                }),
            }
        }
    }

    /// The route of `moves`, every one planned.
    fn route(&self, moves: &[(Gripper, u32)]) -> Route {
        let mut state = self.start;
        let mut out = Vec::new();
        for &(swing, target) in moves {
            let key = (state, swing, target);
            let Some(Outcome::Planned { plan, swing_m, .. }) = self.outcomes.get(&key) else {
                unreachable!("a route is returned planned through");
            };
            let base = swing.other();
            out.push(Move {
                base,
                base_grasp: state.held[gi(base)],
                from: state.held[gi(swing)],
                to: target,
                swing_m: *swing_m,
                plan: (**plan).clone(),
            });
            state = self.successor(key).unwrap_or(state);
        }
        Route {
            moves: out,
            stats: self.stats.clone(),
        }
    }
}

/// The moves from the start to closed state `at` of `trail`, and then `last`.
fn moves_to(
    trail: &[Option<(usize, Gripper, u32)>],
    mut at: usize,
    last: Option<(Gripper, u32)>,
) -> Vec<(Gripper, u32)> {
    let mut moves: Vec<(Gripper, u32)> = last.into_iter().collect();
    while let Some((from, swing, target)) = trail[at] {
        moves.push((swing, target));
        at = from;
    }
    moves.reverse();
    moves
}

/// The distance from point `p` to the goal (m).
fn distance_to_goal(world: &World, goal: &Goal, p: &Point3<f64>) -> f64 {
    match *goal {
        Goal::Member { pole, t0, t1 } => distance_to_pole_range(world, pole, (t0, t1), p),
        Goal::Foothold(i) => (world.footholds[i].frame.translation.vector - p.coords).norm(),
    }
}

/// Whether grasp `x` is on the goal.
fn is_goal_grasp(goal: &Goal, x: &super::grasps::Grasp) -> bool {
    match *goal {
        Goal::Member { pole, t0, t1 } => x.pole == pole && x.t >= t0 - 1e-9 && x.t <= t1 + 1e-9,
        Goal::Foothold(i) => x.foothold == Some(i),
    }
}

/// The number of moves that led to `state` (0 at the start and, unused, when predicted).
fn depth(state: State) -> u32 {
    match state.config {
        Config::Known { depth, .. } => depth,
        _ => 0,
    }
}
