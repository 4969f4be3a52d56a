//! Planning (OMPL's decomposition): state spaces that sample, measure and interpolate
//! (`space`, `sampling`, `metric`), a motion validator (`motion`), the Bi-RRT (`birrt`),
//! a simplifier (`simplify`, `spline`), time parameterisation (`timing`), one step end to end
//! (`step`) and the plan file (`file`).
pub mod birrt;
pub mod climb;
pub mod file;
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
