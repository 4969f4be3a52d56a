//! Physics verification in rapier: the robot is loaded from the same URDF as a multibody
//! (reduced coordinates, no joint drift) with the base gripper fixed on its foothold, every
//! pole is a fixed collider of its true shape, the plan is executed by joint-position
//! tracking under gravity, and rapier's narrow phase and exact parry distances judge, step by
//! step, what the planner's collision checker claimed.
//!
//! rapier 0.36 speaks glam `f32` types; conversion happens in [`convert`] and nowhere else.

pub mod clearance;
pub mod climb;
pub mod contacts;
pub mod convert;
mod inertia;
pub mod scene;
pub mod verify;

pub use clearance::RunClearance;
pub use contacts::{Contact, NearMiss, Other};
pub use scene::{JointLimits, Simulation};
pub use verify::{StepFrame, VerifyReport, verify_samples, verify_samples_with, verify_step};

use crate::robot::Robot;
use crate::world::{Gripper, World};
use serde::Serialize;

/// Simulation parameters. Motor gains are acceleration-based (rapier's default motor model):
/// the motor asks for q̈ = k (q* − q) + c (q̇* − q̇), scaled by the joint's effective inertia,
/// and never more torque than the URDF effort limit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SimConfig {
    /// Physics step, seconds.
    pub dt: f64,
    /// Hold time of the final configuration, seconds.
    pub settle_s: f64,
    /// Motor stiffness k, 1/s².
    pub stiffness: f64,
    /// Motor damping c, 1/s.
    pub damping: f64,
    /// Factor on the URDF effort limits (1 = the URDF's).
    pub effort_scale: f64,
    /// Pairs whose AABBs are farther apart than this get the AABB gap (a lower bound) instead
    /// of an exact distance, metres.
    pub clearance_margin: f64,
    /// Below the margin, a pair whose shapes moved by at most this since its last exact
    /// distance gets that distance minus the motion bound (≤ exact, ≥ exact − tolerance)
    /// instead of a new query; near contact it is always exact. Metres, 0 = exact each step.
    pub clearance_tolerance: f64,
    /// Pass threshold on the final grasp-frame position error, metres.
    pub final_position_tol: f64,
    /// Pass threshold on the final grasp-frame orientation error, radians.
    pub final_orientation_tol: f64,
    /// rapier solver iterations per step.
    pub solver_iterations: usize,
    /// rapier's contact prediction distance, metres: pairs closer than this are in the narrow
    /// phase, and reported as near misses while apart. It must exceed a link's motion in one
    /// step (under 1 mm at the joint speed limits); below rapier's 2 cm default, fewer pairs
    /// that stay apart enter the narrow phase.
    pub prediction_distance: f64,
    /// The acceleration limit a plan is held to before it runs, rad/s² (every joint; the
    /// URDF has no field for it). The default is the planner's `--accel-limit` default.
    pub accel_limit: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dt: 1e-3,
            settle_s: 0.5,
            // Scaled by 1/(M⁻¹)ᵢᵢ, the inertia seen with the other joints free, which is
            // small: k = 1e5 sags 10 mm under gravity, k = 1e7 (c = 2√k) holds 0.2 mm.
            stiffness: 1.0e7,
            damping: 6300.0,
            effort_scale: 1.0,
            clearance_margin: 0.05,
            clearance_tolerance: 2e-4,
            final_position_tol: 2e-3,
            final_orientation_tol: 1f64.to_radians(),
            solver_iterations: 1,
            prediction_distance: 0.005,
            accel_limit: 120f64.to_radians(),
        }
    }
}

impl SimConfig {
    fn validate(&self) -> Result<(), SimError> {
        let positive = [
            self.dt,
            self.stiffness,
            self.effort_scale,
            self.prediction_distance,
            self.accel_limit,
        ];
        let non_negative = [
            self.settle_s,
            self.damping,
            self.clearance_margin,
            self.clearance_tolerance,
        ];
        if positive.iter().any(|v| !(v.is_finite() && *v > 0.0))
            || non_negative.iter().any(|v| !(v.is_finite() && *v >= 0.0))
            || self.solver_iterations == 0
        {
            return Err(SimError::Config(format!("{self:?}")));
        }
        Ok(())
    }
}

/// Why a simulation could not be set up or driven.
#[derive(thiserror::Error, Debug, Clone, PartialEq)]
pub enum SimError {
    #[error("robot model: {0}")]
    Model(String),
    #[error("invalid simulation settings: {0}")]
    Config(String),
    #[error("expected {expected} joint values, got {got}")]
    Dimension { expected: usize, got: usize },
    #[error("a joint value is not finite")]
    NotFinite,
    #[error("foothold index {0} out of range")]
    Foothold(usize),
    #[error("plan step has no samples or non-increasing sample times")]
    Samples,
    #[error("plan step lasts {0:.0} s; at most {MAX_STEP_DURATION_S} s are simulated")]
    Duration(f64),
    #[error(
        "step \"{step}\" does not start holding its from-foothold: its first sample puts the swinging grasp frame {:.1} mm / {:.2}° from from_pose (the simulation starts there as it is)",
        position_m * 1e3,
        orientation_rad.to_degrees()
    )]
    Start {
        step: String,
        position_m: f64,
        orientation_rad: f64,
    },
    #[error(
        "step \"{step}\" does not start where the climb's step before it ended: its first sample is {jump_rad:.2e} rad from that step's last"
    )]
    Continuity { step: String, jump_rad: f64 },
}

pub use crate::planfile::MAX_STEP_DURATION_S;

impl Simulation {
    /// The scene of a step: `robot` with `base` on foothold `base_foothold` of `world`, which
    /// also names the held pole.
    pub fn new(
        robot: &Robot,
        world: &World,
        base: Gripper,
        base_foothold: usize,
        cfg: &SimConfig,
    ) -> Result<Simulation, SimError> {
        let fh = world
            .footholds
            .get(base_foothold)
            .ok_or(SimError::Foothold(base_foothold))?;
        Simulation::build(robot, base, &world.poles, fh.frame, Some(fh.pole), cfg)
    }
}
