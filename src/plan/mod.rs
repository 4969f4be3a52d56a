//! Planning, along OMPL's lines:
//! - state spaces that sample, measure and interpolate: `space`, `sampling`, `metric`;
//! - state realisation, task state ↔ configuration by IK and FK: `realize`;
//! - the motion validator, edges at a resolution, IK-continuous and proven free by
//!   conservative advancement (`collision::advance`): `motion`, with the segments it proved
//!   kept in the proof cache: `proof`;
//! - the planner, Bi-RRT (RRT-Connect): `birrt`;
//! - path simplification, shortcut and rational B-spline: `simplify`, `spline`;
//! - time parameterisation: `timing`;
//! - one step end to end, a pipeline of named stages: `step`, with its retreat and approach
//!   (`offset`) and the gait of a step (`gait`);
//! - a climb, steps in a row with backtracking and the task→joint fallback: `climb`.
//!
//! Plans are written as `crate::planfile`.
pub mod birrt;
pub mod climb;
pub mod gait;
pub mod metric;
pub mod motion;
pub mod offset;
pub mod proof;
pub mod realize;
pub mod sampling;
pub mod simplify;
pub mod space;
pub mod spline;
pub mod step;
pub mod timing;

pub use space::SpaceKind;
pub use step::{PlanError, PlanOptions, StepPlan, StepRequest, plan_step};
