//! Routes: from a start (two footholds held) to any state in which a gripper holds the goal
//! (a member, or a part of one, or a foothold), in the fewest moves whose single steps
//! plan, found by lazy search (`search`) over the grasps along the members (`grasps`), and
//! written back as a world with the route as a climb (`output`). The method and its
//! guarantees: docs/route.md.

pub mod grasps;
pub mod hops;
pub mod output;
pub mod search;

use serde::Serialize;

use crate::collision::{Checker, grips::GripOptions, grips::pole_gammas};
use crate::plan::{PlanOptions, StepPlan};
use crate::robot::Robot;
use crate::world::{Gripper, World};
use grasps::Grasps;
pub use search::{Mode, Observer, Search};

/// Where the route must end: a gripper on `pole` between t0 and t1 (m along its axis), or
/// on a foothold of the world.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Goal {
    Member { pole: usize, t0: f64, t1: f64 },
    Foothold(usize),
}

/// A routing problem.
pub struct Problem<'a> {
    pub world: &'a World,
    pub robot: &'a Robot,
    /// The footholds (indices into `world.footholds`) held by g1 and g2 at the start.
    pub start: [usize; 2],
    /// The base gripper of the first move (`None`: either).
    pub first_base: Option<Gripper>,
    pub goal: Goal,
    pub max_moves: usize,
    /// States one A* pass may expand before it gives up.
    pub max_states: usize,
    pub opts: PlanOptions,
    pub grips: GripOptions,
    pub seed: u64,
}

/// One move of a route: `base` holds grasp `base_grasp`, the other gripper swings from
/// grasp `from` to `to` (indices into the search's grasps).
#[derive(Clone, Debug)]
pub struct Move {
    pub base: Gripper,
    pub base_grasp: u32,
    pub from: u32,
    pub to: u32,
    /// The swing gripper's path length (m).
    pub swing_m: f64,
    pub plan: StepPlan,
}

/// A route found: its moves, planned, and what the search did.
#[derive(Clone, Debug)]
pub struct Route {
    pub moves: Vec<Move>,
    pub stats: RouteStats,
}

impl Route {
    pub fn swing_m(&self) -> f64 {
        self.moves.iter().map(|m| m.swing_m).sum()
    }
}

/// What the search cost.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct RouteStats {
    /// A* passes (one more after every pass whose best route had an unplanned move).
    pub passes: usize,
    /// States expanded over all passes.
    pub states_expanded: usize,
    /// Grasps listed in a base's reach sphere (eq. 8–12), over every base.
    pub reach_tests: usize,
    /// Moves given the IK and collision test.
    pub cheap_evaluations: usize,
    /// Moves planned in full (Bi-RRT, smoothing, timing), and how many of them failed.
    pub full_evaluations: usize,
    pub full_failed: usize,
    /// Wall clock.
    pub planning_time_s: f64,
}

/// Bad input to a route (exit 2).
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
#[error("{0}")]
pub struct RouteInputError(pub String);

/// Why the input is fine but there is no route (exit 1), as a user can act on it.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum NoRoute {
    #[error(
        "the goal {goal} has no grasp the gripper can take: every station on it is within the \
         margin of another member, or the member is shorter than the gripper (a finer \
         --grasp-spacing or --gamma-step may find one)"
    )]
    GoalUnholdable { goal: String },
    #[error(
        "the start is hemmed in: no grasp in reach of {which} has a collision-free IK solution \
         (a finer --grasp-spacing or --gamma-step may find one)"
    )]
    HemmedIn { which: String },
    #[error(
        "no route within {max_moves} moves: the search expanded every state it could reach \
         ({states}), and {full_failed} planned moves failed; the nearest it got was member {} at \
         {:.3} m from the goal \
         (a larger --max-moves, or a finer --grasp-spacing or --gamma-step, may find one){last_failure}",
        nearest.0, nearest.1
    )]
    Exhausted {
        max_moves: usize,
        states: usize,
        full_failed: usize,
        nearest: (String, f64),
        /// Empty, or "; the last move that failed to plan: …".
        last_failure: String,
    },
    #[error(
        "the search reached its limit of {states} states in one pass (--max-states); the nearest \
         it got was member {} at {:.3} m from the goal",
        nearest.0, nearest.1
    )]
    StateLimit {
        states: usize,
        nearest: (String, f64),
    },
}

/// Why `find` returned no route.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum RouteError {
    #[error(transparent)]
    Input(#[from] RouteInputError),
    #[error(transparent)]
    NoRoute(#[from] NoRoute),
}

fn input(message: String) -> RouteError {
    RouteError::Input(RouteInputError(message))
}

/// The search for `p`, its input checked: the move limit, the start (two distinct footholds,
/// the second in reach of the first with a collision-free IK solution), the goal (in the
/// world, not held at the start, with a grasp the gripper can take).
pub fn prepare<'a>(p: &'a Problem<'a>) -> Result<Search<'a>, RouteError> {
    let (world, robot) = (p.world, p.robot);
    if p.max_moves == 0 {
        return Err(input("--max-moves must be at least 1".into()));
    }
    let [a, b] = p.start;
    let f = &world.footholds;
    if a == b {
        return Err(input(format!(
            "the start holds foothold {:?} with both grippers",
            f[a].id
        )));
    }
    check_start(world, robot, p)?;
    let mut grasps = Grasps::new(world, robot, p.grips);
    let start = [grasps.add_foothold(world, a), grasps.add_foothold(world, b)];
    let goal_name = match p.goal {
        Goal::Member { pole, t0, t1 } => {
            let len = world.poles[pole].length;
            if !(0.0 <= t0 && t0 <= t1 && t1 <= len + 1e-9) {
                return Err(input(format!(
                    "the goal range {t0}..{t1} is not within member {:?} (0..{len})",
                    world.poles[pole].id
                )));
            }
            format!("member {:?}", world.poles[pole].id)
        }
        Goal::Foothold(i) => {
            grasps.add_foothold(world, i);
            format!("foothold {:?}", f[i].id)
        }
    };
    let mut search = Search::new(p, grasps, start);
    if search.holds_goal_at_start() {
        return Err(input(format!(
            "the start already holds the goal {goal_name}"
        )));
    }
    if let Goal::Member { pole, t0, t1 } = p.goal
        && !goal_holdable(world, &mut search.grasps, p, pole, (t0, t1))
    {
        return Err(NoRoute::GoalUnholdable { goal: goal_name }.into());
    }
    Ok(search)
}

/// The start state: g2's foothold has a collision-free IK solution from g1's.
fn check_start(world: &World, robot: &Robot, p: &Problem) -> Result<(), RouteError> {
    let [a, b] = p.start;
    let f = &world.footholds;
    let target = f[a].frame.inverse() * f[b].frame;
    let sols = robot.ik_all(Gripper::G1, &target);
    if sols.is_empty() {
        return Err(input(format!(
            "the start is not a state of the robot: foothold {:?} (g2) is out of reach of {:?} \
             (g1), no IK solution within the joint limits",
            f[b].id, f[a].id
        )));
    }
    let mut checker = Checker::new(robot, world, Gripper::G1, a, p.opts.margin);
    if sols.iter().all(|q| checker.in_collision(robot, q)) {
        let (d, _) = checker.clearance(robot, &sols[0]);
        return Err(input(format!(
            "the start state is in collision: every IK solution holding {:?} (g1) and {:?} (g2) \
             hits the truss or itself (clearance {:.1} mm, the margin {:.1} mm)",
            f[a].id,
            f[b].id,
            d * 1e3,
            p.opts.margin * 1e3
        )));
    }
    Ok(())
}

/// The γ step at which a Climbot-5D goal member is tried for a clear grasp, degrees.
const GOAL_PLANAR_STEP_DEG: f64 = 2.0;

/// Whether some station of `pole` in `range` has a grasp whose open gripper clears the
/// other members (any flip, any of the pole's γ).
fn goal_holdable(
    world: &World,
    grasps: &mut Grasps,
    p: &Problem,
    pole: usize,
    range: (f64, f64),
) -> bool {
    // Climbot-5D holds a cylinder at whatever γ its base gives: try them finely.
    let step = if p.robot.dof() == 5 {
        p.grips.gamma_step_deg.min(GOAL_PLANAR_STEP_DEG)
    } else {
        p.grips.gamma_step_deg
    };
    grasps.stations_on(pole, range).into_iter().any(|t| {
        [false, true].into_iter().any(|flip| {
            pole_gammas(&world.poles[pole], flip, step)
                .into_iter()
                .any(|g| {
                    let id = grasps.grasp(world, pole, t, flip, g);
                    grasps.is_clear(id)
                })
        })
    })
}

/// The fewest-move route of `p` (docs/route.md), and the world text that holds it as a
/// climb.
pub fn find(
    p: &Problem,
    observer: &mut dyn Observer,
) -> Result<(Route, output::RouteWorld), RouteError> {
    let mut search = prepare(p)?;
    if let Some(which) = search.hemmed_in() {
        return Err(NoRoute::HemmedIn { which }.into());
    }
    let route = search.run(Mode::Lazy, observer)?;
    let world = output::route_world(p.world, &search, &route);
    Ok((route, world))
}
